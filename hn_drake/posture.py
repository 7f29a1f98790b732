"""Posture analysis (paper section "Model Posture", Fig. 2): no perturbation,
the configurations run from the initial posture to their steady state.

    python -m hn_drake.posture --out DIR [--duration S] [--configs a,b,c]

Writes DIR/posture.csv (settle time, steady-state errors, head CG - T1 anterior
displacement) and DIR/figures/posture.png ((a) transients, (b) final postures).
Settle time: the first time after which every joint angle stays within
``SETTLE_BAND_DEG`` of its final value (mean of the last 0.5 s).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hn_drake.plant import NECK_JOINTS, Q_INITIAL_RAD
from hn_drake.scenario import Scenario
from hn_drake.simulate import simulate

SETTLE_BAND_DEG = 0.1
DEFAULT_CONFIGS = ("his_hot_all", "muscle_uneck_his", "muscle")


def settle_time(t: np.ndarray, q: np.ndarray, band_rad: float) -> float:
    """First time after which all columns of q stay within band of their final value."""
    final = q[t >= t[-1] - 0.5].mean(axis=0)
    outside = np.any(np.abs(q - final) > band_rad, axis=1)
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    return float(t[min(last + 1, len(t) - 1)])


def summarize(config: str, signals: pd.DataFrame) -> dict:
    t = signals["t"].to_numpy()
    q = signals[[f"q_{j}" for j in NECK_JOINTS]].to_numpy()
    final = q[t >= t[-1] - 0.5].mean(axis=0)
    err = np.degrees(final - Q_INITIAL_RAD)
    head_t1 = signals["head_pitch"].to_numpy() - signals.get("t1_pitch", 0.0 * t)
    head_t1_0 = Q_INITIAL_RAD[1] + Q_INITIAL_RAD[3]
    row = {"config": config,
           "settle_time_s": settle_time(t, q, np.radians(SETTLE_BAND_DEG))}
    for j, e in zip(NECK_JOINTS, err, strict=True):
        row[f"ss_error_{j}_deg"] = float(e)
    row["ss_error_head_t1_pitch_deg"] = float(np.degrees(head_t1[-50:].mean() - head_t1_0))
    row["head_cg_t1_anterior_mm"] = float(1000 * signals["head_x"].iloc[-50:].mean())
    row["head_cg_t1_anterior_initial_mm"] = float(1000 * signals["head_x"].iloc[0])
    return row


def run_posture(configs=DEFAULT_CONFIGS, duration: float = 10.0, mode: str = "fast"):
    """Runs each configuration; returns (table, {config: signals})."""
    rows, sigs = [], {}
    for c in configs:
        res = simulate(Scenario.posture(config=c, duration=duration, mode=mode))
        sigs[c] = res.signals
        row = summarize(c, res.signals)
        row["solver_failures"] = res.solver_stats.get("failures", 0)
        rows.append(row)
    return pd.DataFrame(rows), sigs


def plot_posture(table: pd.DataFrame, sigs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 6))
    gs = fig.add_gridspec(3, 2, width_ratios=[1.6, 1])
    panels = [("q_lower_pitch", "lower neck pitch [deg]"),
              ("q_upper_pitch", "upper neck pitch [deg]"),
              ("head_pitch", "head-T1 pitch [deg]")]
    for r, (col, label) in enumerate(panels):
        ax = fig.add_subplot(gs[r, 0])
        for c, s in sigs.items():
            ax.plot(s["t"], np.degrees(s[col]), label=c)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if r == 0:
            ax.set_title("(a) transient and steady state (no perturbation)")
            ax.legend(fontsize=8)
    ax.set_xlabel("time [s]")
    ax = fig.add_subplot(gs[:, 1])
    ax.set_title("(b) final posture (sagittal plane)")
    for c, s in sigs.items():
        q = s[[f"q_{j}" for j in NECK_JOINTS]].iloc[-1].to_numpy()
        pts = _sagittal_points(q)
        ax.plot(pts[:, 0] * 1000, pts[:, 1] * 1000, "o-", label=c)
    pts0 = _sagittal_points(Q_INITIAL_RAD)
    ax.plot(pts0[:, 0] * 1000, pts0[:, 1] * 1000, "k--", alpha=0.5, label="initial")
    ax.axvline(0, color="grey", lw=0.5)
    ax.set_xlabel("x anterior of T1 [mm]")
    ax.set_ylabel("z above T1 [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _sagittal_points(q: np.ndarray) -> np.ndarray:
    """T1, upper joint and head CG (x, z) for joint angles q (model kinematics)."""
    from hn_drake.model import NeckModel

    model = _sagittal_points.__dict__.setdefault("model", NeckModel())
    res = model.evaluate(q[None], np.zeros((1, 5)), np.zeros((1, 5)))
    # upper joint: its offset in the neck frame, turned by the lower neck (roll, pitch)
    c0, s0, c1, s1 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    Rx = np.array([[1, 0, 0], [0, c0, -s0], [0, s0, c0]])
    Ry = np.array([[c1, 0, s1], [0, 1, 0], [-s1, 0, c1]])
    p_u = Rx @ Ry @ model.params.p_off[2]
    p_h = res["p_head"][0]
    return np.array([[0.0, 0.0], [p_u[0], p_u[2]], [p_h[0], p_h[2]]])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/posture"))
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    ap.add_argument("--configs", default=",".join(DEFAULT_CONFIGS))
    ap.add_argument("--mode", default="fast", choices=("fast", "reference"))
    args = ap.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    table, sigs = run_posture(configs, args.duration, args.mode)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "posture.csv", index=False)
    plot_posture(table, sigs, args.out / "figures" / "posture.png")
    (args.out / "posture.json").write_text(json.dumps(
        {"settle_band_deg": SETTLE_BAND_DEG, "duration_s": args.duration,
         "rows": table.to_dict(orient="records")}, indent=2))
    with pd.option_context("display.width", 160, "display.precision", 2):
        print(table.T.to_string(header=False))
    print(f"wrote {args.out / 'posture.csv'} and {args.out / 'figures' / 'posture.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
