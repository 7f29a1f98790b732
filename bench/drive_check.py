"""The linear drive check against the simulated drives: each built-in drive's largest
neck angle per joint as the linearised loop predicts it (``hn_drake.analysis.drive_check``)
and as the time domain gives it (``simulate``), for the shipped configurations, the
defaults and the joint fits' seeds in ``--fits`` (folders with a best.json).  Writes
bench/drive_check.md.

    python bench/drive_check.py [--configs muscle,muscle_human,pid_human] [--fits DIR ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def compare(config: str, label: str) -> list[dict]:
    from hn_drake.analysis.drive_check import (
        drive_margins,
        drive_names,
        predicted_neck_angles,
        start_posture_rad,
    )
    from hn_drake.linear import input_direction, linearize
    from hn_drake.neck_sets import NECK_JOINTS
    from hn_drake.scenario import Scenario
    from hn_drake.simulate import simulate

    lin = linearize(Scenario.lateral(config, duration=10.0),
                    {"x": input_direction("x"), "y": input_direction("y")})
    margins = {m["drive"]: m for m in drive_margins(lin)}
    lo, hi = (np.degrees(v) for v in lin.info["neck_q_limits_rad"])
    rows = []
    for name in drive_names():
        t0 = time.perf_counter()
        q_lin = np.degrees(predicted_neck_angles(lin, name))
        q_start = np.degrees(predicted_neck_angles(lin, name,
                                                   baseline_rad=start_posture_rad(lin)))
        res = simulate(Scenario.vehicle(name, config=config))
        q_sim = np.degrees(res.signals[[f"q_{j}" for j in NECK_JOINTS]].to_numpy())
        for i, j in enumerate(NECK_JOINTS):
            rows.append({"configuration": label, "drive": name, "joint": j,
                         "linear_min_deg": float(q_lin[:, i].min()),
                         "linear_max_deg": float(q_lin[:, i].max()),
                         "linear_start_min_deg": float(q_start[:, i].min()),
                         "linear_start_max_deg": float(q_start[:, i].max()),
                         "room_ratio": margins[name]["room_ratio"],
                         "room_joint": margins[name]["room_joint"],
                         "room_baseline": margins[name]["room_baseline"],
                         "time_min_deg": float(q_sim[:, i].min()),
                         "time_max_deg": float(q_sim[:, i].max()),
                         "limits_deg": (float(lo[i]), float(hi[i])),
                         "linear_within": margins[name]["within"],
                         "time_warnings": "; ".join(res.warnings),
                         "wall_s": time.perf_counter() - t0})
        print(label, name, margins[name], res.warnings, flush=True)
    return rows


def markdown(rows: list) -> str:
    lines = ["# The linear drive check against the simulated drives "
             "(`python bench/drive_check.py`)",
             "", "Each built-in drive's neck angle range [deg] per joint, the linearised loop's "
             "prediction (`hn_drake.analysis.drive_check`) from its settled posture and from "
             "the drive's start posture, against the simulation; the joints whose range "
             "reaches 2 deg or more in either. 'linear within' is every joint inside its SDF "
             "limits from both baselines; 'room' the drive's largest deflection as a multiple "
             "of the room to the limit (its joint, its baseline), which the fit rejects above "
             "`REJECT_RATIO`; 'time warnings' the simulation's.", "",
             "| configuration | drive | joint | linear, settled [deg] | linear, start [deg] | "
             "time [deg] | limits [deg] | linear within | room | time warnings |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if max(abs(r["linear_max_deg"] - r["linear_min_deg"]),
               abs(r["time_max_deg"] - r["time_min_deg"])) < 2.0:
            continue
        lines.append(f"| {r['configuration']} | {r['drive']} | {r['joint']} | "
                     f"{r['linear_min_deg']:.1f} .. {r['linear_max_deg']:.1f} | "
                     f"{r['linear_start_min_deg']:.1f} .. {r['linear_start_max_deg']:.1f} | "
                     f"{r['time_min_deg']:.1f} .. {r['time_max_deg']:.1f} | "
                     f"{r['limits_deg'][0]:.0f} .. {r['limits_deg'][1]:.0f} | "
                     f"{'yes' if r['linear_within'] else 'no'} | "
                     f"{r['room_ratio']:.2f} ({r['room_joint']}, {r['room_baseline']}) | "
                     f"{r['time_warnings'] or '-'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", default="muscle,muscle_human,pid_human,muscle_uneck_his_human")
    ap.add_argument("--fits", nargs="*", type=Path, default=[])
    args = ap.parse_args(argv)
    from hn_drake.analysis.human_fit import HUMAN_CONFIGURATIONS, fitted_record
    from hn_drake.configurations import register_fitted, unregister_fitted
    from hn_drake.simulate import prepare

    prepare()
    rows = []
    for c in args.configs.split(","):
        rows += compare(c, c)
    for d in args.fits:
        best = json.loads((d / "best.json").read_text())
        human = next(h for h, b in HUMAN_CONFIGURATIONS.items() if b == best["config"])
        tmp = f"{human}__drive_check_{d.name}"
        register_fitted(tmp, fitted_record(tmp, HUMAN_CONFIGURATIONS[human], [best]))
        try:
            rows += compare(tmp, f"{best['config']} ({d.name}, objective "
                                 f"{best['objective']:.3f})")
        finally:
            unregister_fitted(tmp)
    (HERE / "drive_check.json").write_text(json.dumps(rows, indent=2) + "\n")
    (HERE / "drive_check.md").write_text(markdown(rows))
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
