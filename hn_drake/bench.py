"""Benchmark: real-time factor of the closed loop (not a test).

    python -m hn_drake.bench [--duration 60] [--out bench/results.json]

RTF = wall-clock seconds / simulated seconds for the lateral multisine, per MPC
mode (and for the passive plant alone), with MPC solve times (median, p95) and
the time shares of linearisation, condensing + QP assembly, the OSQP solve
(through Drake) and everything else (plant step, sensors, estimator, logging).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

from hn_drake.plant import PlantConfig
from hn_drake.scenario import Scenario
from hn_drake.simulate import simulate


def bench(duration: float, modes=("fast", "reference"), config: str = "muscle",
          limits=(True, False)) -> list[dict]:
    rows = []
    simulate(Scenario.lateral(config=config, duration=0.2))  # warm the compiled kernels
    for lim in limits:
        plant = PlantConfig(joint_limits=lim)
        res = simulate(Scenario.lateral(config="passive", duration=duration, plant=plant))
        rows.append({"case": f"passive, limits {'on' if lim else 'off'}", "rtf": res.rtf})
    for mode, lim in [(m, lim) for lim in limits for m in modes]:
        res = simulate(Scenario.lateral(config=config, duration=duration, mode=mode,
                                        plant=PlantConfig(joint_limits=lim)))
        st = res.solver_stats
        mpc_wall = st["total_solve_s"]
        rows.append({
            "case": f"{config}, {mode}, limits {'on' if lim else 'off'}",
            "rtf": res.rtf,
            "solves": st["solves"],
            "failures": st["failures"],
            "not_converged": st["not_converged"],
            "sqp_iterations_mean": st["sqp_iterations_mean"],
            "median_solve_ms": st["median_solve_ms"],
            "p95_solve_ms": st["p95_solve_ms"],
            "share_linearize": st["share_linearize"] * mpc_wall / res.wall_s,
            "share_condense_assemble": st["share_condense"] * mpc_wall / res.wall_s,
            "share_qp_osqp_drake": st["share_qp"] * mpc_wall / res.wall_s,
            "share_plant_sensors_other": 1.0 - mpc_wall / res.wall_s,
        })
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--modes", default="fast,reference")
    ap.add_argument("--config", default="muscle")
    ap.add_argument("--joint-limits", default="on",
                    help="plant joint limits to bench: on, off or on,off")
    ap.add_argument("--out", type=Path, default=Path("bench/results.json"))
    args = ap.parse_args(argv)
    limits = tuple(x.strip() == "on" for x in args.joint_limits.split(","))
    rows = bench(args.duration, tuple(args.modes.split(",")), args.config, limits)
    info = {"duration_s": args.duration, "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "machine": platform.machine(), "rows": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(info, indent=2))
    print(f"lateral multisine, {args.duration:g} s simulated, plant step 1 ms, MPC every 10 ms")
    print(f"{'case':40s} {'RTF':>7s} {'med ms':>7s} {'p95 ms':>7s} {'iters':>6s} {'fail':>5s} "
          f"{'lin':>5s} {'cond':>5s} {'qp':>5s} {'other':>5s}")
    for r in rows:
        if "solves" not in r:
            print(f"{r['case']:40s} {r['rtf']:7.3f}")
            continue
        print(f"{r['case']:40s} {r['rtf']:7.3f} {r['median_solve_ms']:7.2f}"
              f" {r['p95_solve_ms']:7.2f}"
              f" {r['sqp_iterations_mean']:6.2f} {r['failures']:5d} {r['share_linearize']:5.2f}"
              f" {r['share_condense_assemble']:5.2f} {r['share_qp_osqp_drake']:5.2f}"
              f" {r['share_plant_sensors_other']:5.2f}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
