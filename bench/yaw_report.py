"""The head's yaw response against the human facts: every shipped configuration on its
fitted neck, the defaults on the "paper" neck and on the paper neck with the yaw joint
from the human's passive yaw resonance (``hn_drake.neck_rules.YAW_PASSIVE``, the default
yaw source of a fitted neck) or from the roll ratio (``YAW_RULE``, rounds 6-8); and the
posture kept while both pitch stiffnesses are halved (the exact rest-angle
reparametrisation).  Writes bench/yaw_report.md.

    python bench/yaw_report.py [--out bench] [--issue-band]

Every case from the linearised loop (``linear_yaw_response``, 300 lines) and the shipped
configurations also from the simulated multisine (``yaw_response``): about 2 min on a
2-core machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hn_drake import Scenario, prepare, simulate
from hn_drake.analysis.fit_neck import plant_with_neck
from hn_drake.analysis.posture import summarize
from hn_drake.analysis.yaw import (
    ISSUE_SPEC,
    YAW_FACTS,
    YAW_SPEC,
    yaw_report,
    yaw_weight_sweep,
)
from hn_drake.model import NeckModel
from hn_drake.neck_rules import (
    PITCH_BOUNDS,
    PITCH_REST_OFFSET_BOUNDS_RAD,
    YAW_PASSIVE,
    YAW_RULE,
    passive_posture_rad,
    rule_plant,
    with_pitch_stiffness,
    yaw_inertia_kg_m2,
)
from hn_drake.plant import Q_INITIAL_RAD, PlantConfig
from hn_drake.scenario import fitted_plant

SHIPPED = ("muscle_human", "pid_human", "muscle_uneck_his_human")
#: The MPC yaw weights swept on the shipped MPC configurations (one at a time; the
#: configuration's own values among them: tz2 33.9, wz2 5.17 the paper's, vz 0 none).
SWEEP = {"tz2": [33.9, 200.0, 1000.0, 3000.0], "wz2": [0.5, 5.17, 30.0],
         "vz": [0.0, 10.0, 100.0, 1000.0]}
DEFAULTS = ("passive", "muscle", "pid", "muscle_uneck_his", "his_hot_all")


def _passive_yaw(plant: PlantConfig) -> PlantConfig:
    """``plant`` with the yaw joint from the passive resonance (as a fitted neck has it)."""
    return plant_with_neck(plant, {"neck_c_roll": plant.damping()[2]})


def _cases() -> list[tuple[str, str, PlantConfig]]:
    paper = PlantConfig()
    out = [(f"{c} (its fitted neck)", c, fitted_plant(c, paper)) for c in SHIPPED]
    for c in DEFAULTS:
        out.append((f"{c} (paper neck)", c, paper))
        out.append((f"{c} (paper neck, passive-resonance yaw)", c, _passive_yaw(paper)))
    out.append(("muscle (paper neck, roll-ratio yaw)", "muscle", rule_plant(paper)))
    return out


def _posture(plant: PlantConfig, duration_s: float) -> dict:
    res = simulate(Scenario.posture(config="muscle", duration=duration_s, plant=plant))
    row = summarize("muscle", res.signals)
    return {"settle_time_s": row["settle_time_s"],
            "lower_pitch_error_deg": row["ss_error_lower_pitch_deg"],
            "head_t1_pitch_error_deg": row["ss_error_head_t1_pitch_deg"],
            "head_cg_t1_anterior_mm": row["head_cg_t1_anterior_mm"],
            "solver_failures": res.solver_stats.get("failures", 0)}


def _md_table(df: pd.DataFrame, floatfmt: str = "{:.3g}") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = [floatfmt.format(v) if isinstance(v, float) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent))
    ap.add_argument("--issue-band", action="store_true",
                    help="use the issue's 0.2-4.2 Hz band instead of 0.2-25 Hz")
    args = ap.parse_args(argv)
    out = Path(args.out)
    spec = ISSUE_SPEC if args.issue_band else YAW_SPEC
    prepare()
    t0 = time.time()
    cases = _cases()
    table = yaw_report(cases, spec=spec, method="linear")
    lin_wall = time.time() - t0
    t0 = time.time()
    timed = yaw_report(cases[:len(SHIPPED)], spec=spec, method="time")
    time_wall = time.time() - t0
    t0 = time.time()
    sweep = pd.concat([yaw_weight_sweep(c, SWEEP, spec) for c in SHIPPED if "pid" not in c],
                      ignore_index=True)
    sweep_wall = time.time() - t0

    paper = PlantConfig()
    q_eq = passive_posture_rad(paper)
    k = paper.stiffness()
    halved = with_pitch_stiffness(paper, k[1] / 2, k[3] / 2, q_eq)
    halved_plain = dataclasses.replace(paper, stiffness_nm_per_rad=[
        k[0], k[1] / 2, k[2], k[3] / 2, k[4]])
    eq_err = float(np.max(np.abs(
        NeckModel(config=halved).passive_equilibrium(halved.q_initial_rad) - q_eq)))
    t1 = time.time()
    post = {"paper neck": _posture(paper, 10.0),
            "pitch k halved, rest angles kept (no reparametrisation)": _posture(halved_plain, 10.0),
            "pitch k halved, rest angles from rest_angles_for_posture": _posture(halved, 10.0)}
    post_wall = time.time() - t1

    show = table[["label", "k_yaw_nm_per_rad", "c_yaw_nms_per_rad", "peak_hz", "peak_db",
                  "peak_in_band", "low_frequency_hz", "low_frequency_gain", "gain_at_2hz"]]
    check = pd.DataFrame({
        "label": timed["label"],
        "peak_hz linear / time": [f"{a:.3g} / {b:.3g}" for a, b in
                                  zip(table["peak_hz"][:len(SHIPPED)], timed["peak_hz"],
                                      strict=True)],
        "peak_db linear / time": [f"{a:.3g} / {b:.3g}" for a, b in
                                  zip(table["peak_db"][:len(SHIPPED)], timed["peak_db"],
                                      strict=True)],
        "low-frequency gain linear / time": [
            f"{a:.3g} / {b:.3g}" for a, b in zip(table["low_frequency_gain"][:len(SHIPPED)],
                                                 timed["low_frequency_gain"], strict=True)],
        "max_tau_yaw_nm (time)": timed["max_tau_yaw_nm"],
        "solver_failures (time)": timed["solver_failures"]})
    facts = pd.DataFrame([{"fact": n, "value": str(f.value), "unit": f.unit,
                           "source": f.source} for n, f in YAW_FACTS.items()])
    inertia = yaw_inertia_kg_m2(paper)
    k_yaw, c_yaw = YAW_PASSIVE.joint(inertia)
    posture = pd.DataFrame([{"case": c, **v} for c, v in post.items()])
    rest_deg = np.degrees(np.array(halved.q_rest_rad) - Q_INITIAL_RAD)
    text = f"""# Yaw response and the neck's yaw joint (bench/yaw_report.py)

Written by `python bench/yaw_report.py{' --issue-band' if args.issue_band else ''}`; every
number below was measured by that run (linear yaw FRFs {lin_wall:.0f} s, simulated
{time_wall:.0f} s, the yaw weight sweep {sweep_wall:.0f} s, posture runs {post_wall:.0f} s
wall on the machine that ran it).

## Human yaw facts (`hn_drake.analysis.yaw.YAW_FACTS`)

The passive resonance and peak set the yaw joint of a fitted neck (below); every other
fact is for validation only, and no yaw data entered any fit.

{_md_table(facts)}

## The yaw joint of a fitted neck (`hn_drake.neck_rules.YAW_SOURCE`)

**passive_resonance** (default, `YAW_PASSIVE`): the stiffness and damping that give the
passive head-neck (every joint free, the "paper" neck) Peng et al.'s passive peak,
{YAW_PASSIVE.peak_db} dB at {YAW_PASSIVE.peak_hz} Hz. Held-joint oscillator on the head's
yaw inertia {inertia:.5f} kg m^2 (the plant's mass matrix at the paper posture): zeta
{YAW_PASSIVE.damping_ratio:.4f}, f_n {YAW_PASSIVE.natural_frequency_hz:.4f} Hz; calibrated
on the whole plant (`calibrate_yaw_passive`, the joint's coupling takes ~1 dB off the
held-joint peak): zeta {YAW_PASSIVE.joint_damping_ratio}, f_n
{YAW_PASSIVE.joint_natural_frequency_hz} Hz, so k_yaw = {k_yaw:.3f} N m/rad, c_yaw =
{c_yaw:.4f} N m s/rad.

**roll_ratio** (rounds 6-8, `YAW_RULE`): k_yaw = {YAW_RULE.ratio:.4f} x k_upper_roll (Oda
et al. 1992 x the in-vivo C0-C2 share of axial rotation), c_yaw the same ratio x
c_upper_roll: the yaw resonance moved with the fitted roll (4.65 Hz for round 8's
`muscle_human`, 11.6 Hz for `muscle_uneck_his_human`).

## Head-in-space yaw per trunk yaw, linearised loop ({spec.f_min_hz}-{spec.f_max_hz} Hz, 300 lines)

Gain = head_wz / t1_wz (earth-vertical rates). The human with the reflexes (Peng et al.
1996's model): 2.9 Hz, 1.1 dB; unity gain between 1 and 2 Hz, above 1 above 2 Hz
(PMC4886158); the low-frequency gain tends to 1 with the eyes closed (no number
retrieved).

{_md_table(show)}

## The shipped configurations: linear against the simulated multisine

({spec.period_s:g} s period, {spec.rms} rad/s^2 RMS, 3 periods, the first discarded)

{_md_table(check)}

## What the MPC's yaw terms can do (`yaw_weight_sweep`, linearised loop)

One weight at a time on the shipped MPC configurations (their own neck): the upper yaw
angle weight tz2 and rate weight wz2 of W, and the vestibular head-in-space yaw-rate
weight vz. The human's closed loop (2.9 Hz, above the passive 2.1 Hz) needs a reflex that
adds stiffness; an MPC term that could, would show a peak above the passive one here.

{_md_table(sweep)}

## Posture with both pitch stiffnesses halved (`muscle`, 10 s, `Scenario.posture`)

Paper's posture: settle ~0.8 s, lower-neck error 4.0 deg, head-T1 4.5 deg, 39.86 mm.
Passive equilibrium with the computed rest angles vs the paper neck's: max |dq| =
{eq_err:.2e} rad. Rest-angle offsets from the initial posture [deg]: lower pitch
{rest_deg[1]:.4f}, upper pitch {rest_deg[3]:.4f} (bounds {math.degrees(
PITCH_REST_OFFSET_BOUNDS_RAD[0]):.0f} to {math.degrees(PITCH_REST_OFFSET_BOUNDS_RAD[1]):.0f}).
Pitch stiffness bounds: {PITCH_BOUNDS}.

{_md_table(posture, "{:.4g}")}
"""
    (out / "yaw_report.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
