"""Twin experiment: tune against a SYNTHETIC twin made with known weights and
check which weights the GA recovers (identifiability).  Not human data.

    python analysis/twin_experiment.py --out runs/twin [--pop-size 16] [--generations 6]

A reduced version of the paper's study so that it fits a 2-core machine: a
4 s-period multisine (0.25-8 Hz), 12 s simulations (two periods after the
transient one), fast MPC mode.  Reports, for the compromise solution, the ratio
recovered / generating weight and the best-fitting archive member; a weight
counts as identified when the compromise is within 10 % of it.  ``ty1`` is held
at its generating value to fix the scale (the MPC's optimum depends on the
weights' ratios only).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import pandas as pd

from hn_drake.analysis.importance import feature_importance
from hn_drake.analysis.tuning import TuningRun, TuningSpec, process_pool_mapper, write_results
from hn_drake.analysis.twin import make_synthetic_twin
from hn_drake.controllers.mpc import PAPER_WEIGHTS
from hn_drake.perturbation import MultisineSpec

SPEC = MultisineSpec(f_min_hz=0.25, f_max_hz=8.0, num_lines=25, period_s=4.0, rms=0.35)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/twin"))
    ap.add_argument("--pop-size", type=int, default=16)
    ap.add_argument("--generations", type=int, default=6)
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args(argv)
    ref_dir = args.out / "reference_synthetic"
    if not (ref_dir / "meta.json").exists():
        make_synthetic_twin(duration=args.duration, mode="fast", spec=SPEC).save(ref_dir)
    # ty1 held at its generating value: the MPC's optimum is blind to the weights'
    # common scale, so only ratios to one weight can be recovered.
    spec = TuningSpec(references={"lateral": str(ref_dir)}, duration=args.duration,
                      fixed={"ty1": PAPER_WEIGHTS["ty1"]})
    run = TuningRun(spec, args.out, pop_size=args.pop_size, n_gen=args.generations, seed=1)
    mapper = process_pool_mapper(args.workers) if args.workers > 1 else None
    t0 = time.time()
    try:
        algo = run.run(mapper, resume=args.resume, progress=lambda g, n, e, b: print(
            f"generation {g}/{n}: {e} evaluations, {time.time() - t0:.0f} s", flush=True))
    finally:
        if mapper is not None:
            mapper.close()
    best = write_results(algo, spec, args.out)
    archive = pd.read_csv(args.out / "archive.csv", keep_default_na=False)
    objs = spec.objective_names
    norm = archive[objs] / archive[objs].median()
    i_fit = int(norm.sum(axis=1).idxmin())
    rows = []
    for k in spec.free_names:  # the fixed scale weight is not a result
        fit = float(archive.loc[i_fit, k])
        rows.append({"weight": k, "generating": PAPER_WEIGHTS[k],
                     "compromise": best["weights"][k],
                     "ratio": best["weights"][k] / PAPER_WEIGHTS[k],
                     "best_fit_member": fit,
                     "identified_10pct": abs(best["weights"][k] / PAPER_WEIGHTS[k] - 1) <= 0.1,
                     "best_fit_within_10pct": abs(fit / PAPER_WEIGHTS[k] - 1) <= 0.1})
    table = pd.DataFrame(rows)
    table.to_csv(args.out / "recovery.csv", index=False)
    imp = feature_importance(archive)
    imp.to_csv(args.out / "importance.csv")
    summary = {"evaluations": len(archive), "wall_s": time.time() - t0,
               "evaluations_per_hour": len(archive) / (time.time() - t0) * 3600,
               "compromise_objectives": best["objectives"],
               "identified": table.loc[table.identified_10pct, "weight"].tolist(),
               "best_fit_within_10pct": table.loc[table.best_fit_within_10pct,
                                                  "weight"].tolist()}
    (args.out / "twin_summary.json").write_text(json.dumps(summary, indent=2))
    with pd.option_context("display.width", 160, "display.precision", 3):
        print(table.to_string(index=False))
        print(imp.round(3).to_string())
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
