"""Exactness of the linearised loop: every named configuration x 5 planes, and the
amplitude study.

Part 1: for each named configuration (``muscle_visual`` with an earth view) and each
plane (lateral, fore-aft, roll, pitch, yaw: ``Scenario.lateral``, ``.anterior_posterior``,
``.roll``, ``.pitch``, ``.yaw``) on the human experiment's multisine (``HUMAN_SPEC``:
0.2-8 Hz lines on a 5 s period, two periods, the first discarded; its default RMS), the
linear FRF against the time-domain multisine FRF (``simulate`` + ``multisine_frf``) at
every line 0.2-8 Hz: the worst |log10 gain ratio| and |phase difference| per signal; the
poles per configuration.  Part 2 (``muscle``, lateral): the same difference as the RMS
grows to past the RMS where the linear model says the first bound is reached.
Writes bench/linear_exactness.json/.md, bench/linear_poles.md, bench/linear_amplitude.png.

    python bench/linear_exactness.py            # ~1 h on one core

The per-configuration table runs at each of ``--rms-scales`` (default the default RMS,
the nonlinearity's measurement, and a tenth of it, the linearisation's exactness).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
CONFIGS = ["muscle", "muscle_uneck_his", "his_hot_all", "pid", "pid_joint", "passive",
           "muscle_visual", "muscle_human", "muscle_uneck_his_human", "pid_human"]
#: plane -> (Scenario constructor, signals "OUTPUT/INPUT")
PLANES = {
    "lateral": ("lateral", ["head_wx/t1_vy", "head_vy/t1_vy", "head_wz/t1_vy"]),
    "fore_aft": ("anterior_posterior", ["head_wy/t1_vx", "head_vx/t1_vx"]),
    "roll": ("roll", ["head_wx/t1_wx", "head_vy/t1_wx"]),
    "pitch": ("pitch", ["head_wy/t1_wy", "head_vx/t1_wy"]),
    "yaw": ("yaw", ["head_wz/t1_wz"]),
}


def scenarios(config: str, spec, periods: int = 2, rms_scale: float = 1.0) -> dict:
    from hn_drake import Scenario
    from hn_drake.scenario import sensors_for_view

    kw = {"sensors": sensors_for_view("earth")} if config == "muscle_visual" else {}
    out = {}
    for plane, (ctor, _) in PLANES.items():
        base = getattr(Scenario, ctor)(config=config, duration=periods * spec.period_s,
                                       spec=spec, **kw)
        sp = dataclasses.replace(base.trunk.multisine, rms=base.trunk.multisine.rms
                                 * rms_scale)
        out[plane] = dataclasses.replace(base, trunk=dataclasses.replace(base.trunk,
                                                                         multisine=sp))
    return out


def spec_for(plane: str, human_spec):
    """The human spec on a translation; on a rotation the same lines at the rotation's
    default 0.5 rad/s^2 RMS."""
    return human_spec if plane in ("lateral", "fore_aft") else dataclasses.replace(
        human_spec, rms=0.5)


def part1(human_spec, rms_scales=(1.0,)) -> tuple[list, dict]:
    from hn_drake.analysis.linear_frf import (
        compare_frfs,
        linear_model_frfs,
        linear_regime,
        pole_summary,
        time_frf,
        with_rms,
    )
    from hn_drake.linear import linearize, scenario_direction

    rows, poles = [], {}
    for config in CONFIGS:
        t0 = time.perf_counter()
        scs = scenarios(config, human_spec)
        scs = {p: dataclasses.replace(sc, trunk=dataclasses.replace(
            sc.trunk, multisine=dataclasses.replace(spec_for(p, human_spec),
                                                     seed=sc.trunk.multisine.seed)))
               for p, sc in scs.items()}
        dirs = {scenario_direction(sc)[0]: scenario_direction(sc)[1] for sc in scs.values()}
        lin = linearize(scs["lateral"], dirs)
        t_lin = time.perf_counter() - t0
        label = "muscle_visual (earth)" if config == "muscle_visual" else config
        poles[label] = pole_summary(lin)
        for (plane, sc0), k in itertools.product(scs.items(), rms_scales):
            sc = with_rms(sc0, sc0.trunk.multisine.rms * k)
            sigs = PLANES[plane][1]
            d = compare_frfs(linear_model_frfs(sc, sigs, lin=lin), time_frf(sc, sigs))
            reg = linear_regime(lin, sc)
            for sig, g in d.groupby("signal", sort=False):
                rows.append({"configuration": label, "plane": plane, "signal": sig,
                             "rms_scale": k, "lines": len(g), "rms": sc.trunk.multisine.rms,
                             "max_abs_dlog10": float(g["dlog10_gain"].abs().max()),
                             "max_abs_dphase_deg": float(g["dphase_deg"].abs().max()),
                             "bounds_active": reg["active"],
                             "linear_limit_rms": reg["linear_limit_rms"]})
        print(f"{label}: linearised in {t_lin:.1f} s, all planes in "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
    return rows, poles


def part3(human_spec, rows: list, scale: float = 0.1, periods: int = 8) -> list:
    """The curves outside 0.01 decade / 1 deg at ``scale`` x the default RMS, again with
    ``periods`` periods (the first ``periods`` - 1 discarded): where a loop's slow modes
    (time constants of 14-54 s, ``linear_poles.md``) have not settled in the 5 s the
    two-period experiment discards, the time domain's FRF carries the settling, which the
    steady-state linear FRF has not."""
    bad = sorted({(r["configuration"], r["plane"]) for r in rows
                  if r["rms_scale"] == scale and (r["max_abs_dlog10"] > 0.01
                                                  or r["max_abs_dphase_deg"] > 1.0)})
    out = []
    for label, plane in bad:
        out += long_rows(label, plane, human_spec, scale, periods)[0]
    return out


def long_rows(label: str, plane: str, human_spec, scale: float, periods: int, lin=None
              ) -> tuple[list[dict], object]:
    """The linear FRF against the time domain on ``label``'s ``plane`` at ``scale`` x the
    plane's RMS with ``periods`` periods (all but the last discarded): a row per signal,
    and the linear loop (``lin``, or made here about the settled posture)."""
    from hn_drake.analysis.linear_frf import (
        compare_frfs,
        linear_model_frfs,
        time_frf,
        with_rms,
    )
    from hn_drake.linear import linearize

    sc0 = scenarios(label.split(" ")[0], human_spec, periods=periods)[plane]
    sc0 = dataclasses.replace(sc0, trunk=dataclasses.replace(
        sc0.trunk, multisine=dataclasses.replace(spec_for(plane, human_spec),
                                                 seed=sc0.trunk.multisine.seed)))
    sc = with_rms(sc0, sc0.trunk.multisine.rms * scale)
    sigs = PLANES[plane][1]
    lin = lin or linearize(sc)
    t0 = time.perf_counter()
    d = compare_frfs(linear_model_frfs(sc, sigs, lin=lin),
                     time_frf(sc, sigs, transient_periods=periods - 1))
    rows = []
    for sig, g in d.groupby("signal", sort=False):
        rows.append({"configuration": label, "plane": plane, "signal": sig,
                     "rms_scale": scale, "periods": periods,
                     "max_abs_dlog10": float(g["dlog10_gain"].abs().max()),
                     "max_abs_dphase_deg": float(g["dphase_deg"].abs().max()),
                     "start": lin.info["start"], "chord": lin.info["chord"],
                     "neck_q_rad": lin.info["neck_q_rad"],
                     "wall_s": time.perf_counter() - t0})
        print(rows[-1], flush=True)
    return rows, lin


def part2(human_spec, factors=(1, 2, 4, 8, 12, 16, 20, 24, 32)) -> list:
    from hn_drake import Scenario
    from hn_drake.analysis.linear_frf import (
        compare_frfs,
        linear_model_frfs,
        linear_regime,
        time_frf,
    )
    from hn_drake.linear import linearize
    from hn_drake.simulate import simulate

    sc0 = Scenario.lateral(config="muscle", duration=2 * human_spec.period_s, spec=human_spec)
    lin = linearize(sc0)
    sigs = ["head_wx/t1_vy", "head_vy/t1_vy"]
    lf = linear_model_frfs(sc0, sigs, lin=lin)
    out = []
    for k in factors:
        sp = dataclasses.replace(human_spec, rms=human_spec.rms * k)
        sc = Scenario.lateral(config="muscle", duration=2 * sp.period_s, spec=sp)
        res = simulate(sc)
        d = compare_frfs(lf, time_frf(sc, sigs, res.signals))
        reg = linear_regime(lin, sc)
        out.append({"rms": sp.rms, "max_abs_dlog10": float(d["dlog10_gain"].abs().max()),
                    "max_abs_dphase_deg": float(d["dphase_deg"].abs().max()),
                    "bounds_active_linear": reg["active"],
                    "torque_margin_linear": reg["torque_margin"],
                    "linear_limit_rms": reg["linear_limit_rms"],
                    "program_solves": int(res.solver_stats.get("program_solves", 0)),
                    "failures": int(res.solver_stats.get("failures", 0))})
        print(out[-1], flush=True)
    return out


def figure(amp: list, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = np.array([a["rms"] for a in amp])
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].loglog(r, [max(a["max_abs_dlog10"], 1e-6) for a in amp], "o-")
    ax[0].axhline(0.01, color="C3", ls="--", label="goal 0.01 decade")
    ax[1].loglog(r, [max(a["max_abs_dphase_deg"], 1e-4) for a in amp], "o-")
    ax[1].axhline(1.0, color="C3", ls="--", label="goal 1 deg")
    lim = amp[0]["linear_limit_rms"]
    for a_ in ax:
        a_.axvline(lim, color="0.4", ls=":", label=f"first bound (linear): {lim:.2f}")
        a_.set_xlabel("lateral multisine RMS [m/s^2]")
        a_.grid(True, which="both", alpha=0.3)
        a_.legend(fontsize=7)
    ax[0].set_ylabel("max |log10 linear / time| [decade]")
    ax[1].set_ylabel("max |phase linear - time| [deg]")
    fig.suptitle("muscle, lateral, 0.2-8 Hz: linear FRF against the simulated one", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _table(df, title: str) -> list[str]:
    worst = df.groupby(["configuration", "plane"], sort=False).agg(
        dlog10=("max_abs_dlog10", "max"), dphase=("max_abs_dphase_deg", "max")).reset_index()
    t = worst.pivot(index="configuration", columns="plane", values=["dlog10", "dphase"])
    lines = [title, "", "| configuration | " + " | ".join(PLANES) + " |",
             "|---|" + "---|" * len(PLANES)]
    for c in t.index:
        cells = [f"{t.loc[c, ('dlog10', p)]:.1e} / {t.loc[c, ('dphase', p)]:.2g}"
                 for p in PLANES]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    ok = (df["max_abs_dlog10"] <= 0.01) & (df["max_abs_dphase_deg"] <= 1.0)
    return lines + ["", f"Within 0.01 decade and 1 deg: {int(ok.sum())} of {len(df)} "
                    "(configuration, plane, signal) curves.", ""]


def markdown(rows: list, amp: list, long: list | None = None) -> str:
    import pandas as pd

    df = pd.DataFrame(rows)
    if "rms_scale" not in df:
        df["rms_scale"] = 1.0
    lines = []
    for k, g in df.groupby("rms_scale", sort=False):
        what = ("the default amplitude: the real model's nonlinearity measured"
                if k == 1.0 else f"{k:g} x the default RMS: the linearisation's exactness "
                "(nonlinear distortion ~RMS^2 down by ~%d)" % round(1 / k ** 2))
        lines += _table(g, f"**At {what}.** Worst |log10 gain ratio| [decade] / |phase "
                           "difference| [deg] over every line 0.2-8 Hz and every signal of "
                           "the plane, linear (fast method) vs time domain:")
    if long:
        n_ok = sum(r["max_abs_dlog10"] <= 0.01 and r["max_abs_dphase_deg"] <= 1.0
                   for r in long)
        lines += [f"**The curves outside the goal at 0.1 x RMS, again with "
                  f"{long[0]['periods']} periods ({long[0]['periods'] - 1} discarded: the "
                  "slow modes settled).** Worst |log10 gain ratio| [decade] / |phase "
                  "difference| [deg] (and the linearisation's start: the last fixed "
                  "point of the layout, or the settled loop):", "",
                  "| configuration | plane | signal | worst | start |", "|---|---|---|---|---|"]
        lines += [f"| {r['configuration']} | {r['plane']} | {r['signal']} | "
                  f"{r['max_abs_dlog10']:.1e} / {r['max_abs_dphase_deg']:.2g} | "
                  f"{'warm' if 'warm' in r.get('start', '') else 'settled'} |"
                  for r in long]
        lines += ["", f"Within 0.01 decade and 1 deg: {n_ok} of {len(long)}.", ""]
    lines += ["Amplitude (muscle, lateral):", "",
              "| RMS [m/s^2] | max dlog10 | max dphase [deg] | bounds active (linear) | "
              "torque margin [N m] | OSQP solves (time domain) |", "|---|---|---|---|---|---|"]
    for a in amp:
        lines.append(f"| {a['rms']:.2f} | {a['max_abs_dlog10']:.2e} | "
                     f"{a['max_abs_dphase_deg']:.3f} | {a['bounds_active_linear']} | "
                     f"{a['torque_margin_linear']:.2f} | {a['program_solves']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--skip-amplitude", action="store_true")
    ap.add_argument("--long-periods", type=int, default=8,
                    help="periods of the rerun of the curves outside the goal at 0.1 x "
                         "RMS (0: no rerun)")
    ap.add_argument("--rms-scales", default="1,0.1",
                    help="multiples of the default RMS for the per-configuration table")
    args = ap.parse_args()
    CONFIGS[:] = args.configs.split(",")

    from hn_drake.analysis.human_fit import HUMAN_SPEC
    from hn_drake.analysis.linear_frf import pole_table_markdown
    from hn_drake.simulate import prepare

    prepare()
    t0 = time.perf_counter()
    rows, poles = part1(HUMAN_SPEC, [float(k) for k in args.rms_scales.split(",")])
    amp = [] if args.skip_amplitude else part2(HUMAN_SPEC)
    long = part3(HUMAN_SPEC, rows) if args.long_periods else []
    (HERE / "linear_exactness.json").write_text(json.dumps(
        {"spec": dataclasses.asdict(HUMAN_SPEC), "periods": 2, "transient_periods": 1,
         "rows": rows, "amplitude": amp, "poles": poles, "long": long,
         "wall_s": time.perf_counter() - t0}, indent=2, default=float) + "\n")
    (HERE / "linear_exactness.md").write_text(markdown(rows, amp, long))
    (HERE / "linear_poles.md").write_text(pole_table_markdown(poles))
    if amp:
        figure(amp, HERE / "linear_amplitude.png")
    print((HERE / "linear_exactness.md").read_text())


if __name__ == "__main__":
    main()
