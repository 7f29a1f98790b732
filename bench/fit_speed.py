"""A real joint fit's speed, this tree beside another (the former code in a git worktree).

    python bench/fit_speed.py [--budget 5000] [--former PATH --former-budget 1200]

Runs ``python -m hn_drake.fit --config muscle --data latec,b8ec --fit-neck --evaluator auto
--popsize 12 --workers 2 --stall-generations 0`` (the joint fit of issue 28 on two local
workers, CMA-ES's own tolerances the only early stop) in this tree and, with ``--former``,
in that tree (PYTHONPATH), one after the other on an otherwise idle machine; records each
run's wall time, evaluations (archive.csv rows), evaluations a second, the wall time a
5,000-evaluation fit takes at that rate, and the best objective (each tree's numba
kernels compiled first, untimed).  Writes
bench/fit_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
ARGS = ["--config", "muscle", "--data", "latec,b8ec", "--fit-neck", "--evaluator", "auto",
        "--popsize", "12", "--workers", "2", "--stall-generations", "0", "--seed", "1"]


def _env(tree: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1",
            "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def warm(tree: Path) -> None:
    """Compiles the tree's numba kernels (cached in the tree) before anything is timed."""
    subprocess.run([sys.executable, "-c", "from hn_drake.simulate import prepare; prepare()"],
                   check=True, env=_env(tree), cwd=tempfile.gettempdir())


def one(tree: Path, budget: int) -> dict:
    import pandas as pd

    warm(tree)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "fit"
        env = _env(tree)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hn_drake.fit", *ARGS, "--budget", str(budget),
                        "--out", str(out)], check=True, env=env, cwd=d,
                       stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        arch = pd.read_csv(out / "archive.csv")
        best = json.loads((out / "best.json").read_text())
    n = len(arch)
    return {"tree": str(tree), "budget": budget, "evaluations": n, "wall_s": wall,
            "evaluations_per_s": n / wall, "min_for_5000": 5000 / (n / wall) / 60,
            "best_objective": best.get("objective")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--budget", type=int, default=5000)
    ap.add_argument("--former", type=Path, help="the other tree's root")
    ap.add_argument("--former-budget", type=int, default=1200)
    ap.add_argument("--out", type=Path, default=HERE / "bench" / "fit_speed.json")
    args = ap.parse_args(argv)
    rows = [one(HERE, args.budget)]
    print(json.dumps(rows[-1]))
    if args.former is not None:
        rows.append(one(args.former.resolve(), args.former_budget))
        print(json.dumps(rows[-1]))
    args.out.write_text(json.dumps({"fit_args": ARGS, "cpus": os.cpu_count(), "rows": rows},
                                   indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
