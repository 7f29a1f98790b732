"""Tuning throughput: evaluations per hour with 1 and 2 local process workers and
with a local Dask cluster of 2 workers (not a test).

    python bench/tuning_throughput.py [--duration 10] [--evals 8]

Each evaluation simulates ``--duration`` s of a 4 s-period lateral multisine
(fast mode) against a SYNTHETIC twin made for it, and computes the 12 Fevals;
the rate for the 60 s experiment is scaled by simulated time (the cost is
proportional to it).  Parallel efficiency = rate(n workers) / (n x rate(1)).
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from hn_drake.analysis.tuning import (
    TuningSpec,
    WeightTuningProblem,
    dask_mapper,
    process_pool_mapper,
)
from hn_drake.analysis.twin import make_synthetic_twin
from hn_drake.perturbation import MultisineSpec

SPEC = MultisineSpec(f_min_hz=0.25, f_max_hz=8.0, num_lines=25, period_s=4.0, rms=0.35)


def rate(mapper, spec, n_evals, seed=0) -> float:
    problem = WeightTuningProblem(spec, mapper)
    rng = np.random.default_rng(seed)
    xl, xu = spec.xl_xu()
    warm = rng.uniform(xl, xu, (2, len(xl)))
    problem.evaluate_population(warm)  # start-up of workers and compiled kernels
    X = rng.uniform(xl, xu, (n_evals, len(xl)))
    t = time.perf_counter()
    _, errors = problem.evaluate_population(X)
    dt = time.perf_counter() - t
    assert not any(errors), errors
    return n_evals / dt * 3600.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--evals", type=int, default=8)
    ap.add_argument("--out", type=Path, default=Path("bench/tuning_throughput.json"))
    args = ap.parse_args()
    import tempfile

    ref = Path(tempfile.mkdtemp()) / "twin"
    make_synthetic_twin(duration=args.duration, mode="fast", spec=SPEC).save(ref)
    spec = TuningSpec(references={"lateral": str(ref)}, duration=args.duration)
    out = {"duration_s": args.duration, "evals": args.evals}
    out["serial_per_h"] = rate(None, spec, args.evals)
    pool = process_pool_mapper(2)
    try:
        out["pool2_per_h"] = rate(pool, spec, args.evals)
    finally:
        pool.close()
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        m = dask_mapper(cluster.scheduler_address)
        try:
            out["dask2_per_h"] = rate(m, spec, args.evals)
        finally:
            m.close()
    out["pool2_efficiency"] = out["pool2_per_h"] / (2 * out["serial_per_h"])
    out["dask2_efficiency"] = out["dask2_per_h"] / (2 * out["serial_per_h"])
    # Scale to the 60 s experiment (cost ~ proportional to simulated time).
    out["pool2_per_h_at_60s"] = out["pool2_per_h"] * args.duration / 60.0
    out["hours_for_5000_at_60s_pool2"] = 5000 / out["pool2_per_h_at_60s"]
    args.out.write_text(json.dumps(out, indent=2))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
