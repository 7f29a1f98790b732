"""The sourced neck rules (hn_drake.neck_rules): the yaw-from-roll rule and the exact
rest-angle reparametrisation that keeps the paper's posture while the pitch stiffness
moves."""

import dataclasses
import math

import numpy as np
import pytest

from hn_drake import Scenario, simulate
from hn_drake.analysis.posture import summarize
from hn_drake.model import NeckModel
from hn_drake.neck_rules import (
    ODA_1992_C0_C2_INTACT_ROM_DEG,
    PITCH_BOUNDS,
    PITCH_REST_OFFSET_BOUNDS_RAD,
    YAW_RULE,
    gravity_torques_nm,
    passive_posture_rad,
    rest_angles_for_posture,
    rest_offsets_within_bounds,
    rule_plant,
    with_pitch_stiffness,
    yaw_from_roll,
    yaw_inertia_kg_m2,
    yaw_natural_frequency_hz,
)
from hn_drake.neck_sets import NECK_JOINTS
from hn_drake.plant import Q_INITIAL_RAD, PlantConfig, add_head_neck_plant

J = {n: i for i, n in enumerate(NECK_JOINTS)}


def test_rule_ratio_follows_from_its_sources():
    # Oda et al. 1992: 5.9 deg = 7.8 % (axial), 2.3 deg = 8.0 % (lateral) -> 75.6, 28.75 deg
    assert ODA_1992_C0_C2_INTACT_ROM_DEG["axial_rotation"] == pytest.approx(75.64, abs=0.01)
    assert ODA_1992_C0_C2_INTACT_ROM_DEG["lateral_bending"] == pytest.approx(28.75, abs=0.01)
    assert YAW_RULE.upper_complex_ratio == pytest.approx(28.75 / 75.64, rel=1e-3)
    assert YAW_RULE.upper_share == pytest.approx(39.7 / 49.7, rel=1e-9)
    assert YAW_RULE.ratio == pytest.approx(0.3036, abs=1e-4)


def test_yaw_rule_reads_the_upper_roll_joint_and_sets_only_yaw():
    k = (24.0, 23.0, 100.0, 138.0, 999.0)
    c = (1.0, 2.0, 3.0, 4.0, 9.0)
    k2, c2 = yaw_from_roll(k, c)
    assert k2[J["upper_yaw"]] == pytest.approx(YAW_RULE.ratio * 100.0)
    assert c2[J["upper_yaw"]] == pytest.approx(YAW_RULE.ratio * 3.0)
    assert k2[:4] == k[:4] and c2[:4] == c[:4]
    # the lower roll or the pitch joints do not move the yaw (a swapped joint would)
    for j in ("lower_roll", "lower_pitch", "upper_pitch"):
        kk = list(k)
        kk[J[j]] *= 10.0
        assert yaw_from_roll(kk, c)[0][J["upper_yaw"]] == k2[J["upper_yaw"]]


def test_rule_plant_keeps_the_fitted_neck_name_and_other_joints():
    base = PlantConfig(neck="muscle_human")
    ruled = rule_plant(base)
    assert ruled.neck == "muscle_human"
    assert ruled.stiffness()[:4] == base.stiffness()[:4]
    assert ruled.stiffness()[J["upper_yaw"]] == pytest.approx(
        YAW_RULE.ratio * base.stiffness()[J["upper_roll"]])


def test_yaw_inertia_is_the_heads_inertia_about_the_yaw_axis():
    # Independent of the mass matrix: the head body's spatial inertia about a point of the
    # yaw axis, projected on the axis (the only massive body outboard of upper_yaw).
    from pydrake.systems.framework import DiagramBuilder

    plant_cfg = PlantConfig()
    q = passive_posture_rad(plant_cfg)
    builder = DiagramBuilder()
    hn = add_head_neck_plant(builder, dataclasses.replace(plant_cfg, trunk="welded",
                                                          time_step_s=0.0))
    plant = hn.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    joint = hn.neck_joints[J["upper_yaw"]]
    frame = joint.frame_on_child()
    M = plant.CalcSpatialInertia(ctx, frame, [joint.child_body().index()])
    axis = np.asarray(joint.revolute_axis(), float)
    I_axis = float(axis @ M.CalcRotationalInertia().CopyToFullMatrix3() @ axis)
    assert yaw_inertia_kg_m2(plant_cfg, q) == pytest.approx(I_axis, rel=1e-9)
    # data/README.md: head inertia about its CG in yaw 0.0120 kg m^2, mass 3.847 kg, CG
    # 16.4 mm anterior of the head's yaw axis (through C0-C1): 0.0120 + m d^2 (the roll
    # joint's diagonal, about 0.028, would fail this)
    assert I_axis == pytest.approx(0.0120 + 3.847 * 0.0164**2, rel=5e-3)
    # the paper neck's yaw mode with the joints held: ~17 Hz (issue 28: "near 15 Hz")
    assert yaw_natural_frequency_hz(plant_cfg) == pytest.approx(
        math.sqrt(144.4917 / I_axis) / (2 * math.pi), rel=1e-9)


def test_halved_pitch_stiffness_with_computed_rest_angles_keeps_the_equilibrium():
    paper = PlantConfig()
    q_eq = passive_posture_rad(paper)
    k = list(paper.stiffness())
    k_half = [k[0], k[1] / 2, k[2], k[3] / 2, k[4]]
    rest = rest_angles_for_posture(paper, k_half, q_eq)
    halved = dataclasses.replace(paper, stiffness_nm_per_rad=k_half, q_rest_rad=list(rest))
    q_new = NeckModel(config=halved).passive_equilibrium(halved.q_initial_rad)
    assert np.max(np.abs(q_new - q_eq)) < 1e-9
    # exact identity: half the stiffness carries the same gravity torque over twice the
    # spring deflection
    for j in ("lower_pitch", "upper_pitch"):
        i = J[j]
        assert q_eq[i] - rest[i] == pytest.approx(2 * (q_eq[i] - Q_INITIAL_RAD[i]), abs=1e-12)
    # the plant itself (springs + gravity) is at rest there: no joint acceleration
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    hn = add_head_neck_plant(builder, dataclasses.replace(halved, trunk="welded",
                                                          time_step_s=0.0))
    ctx = hn.plant.CreateDefaultContext()
    hn.plant.SetPositions(ctx, q_eq)
    hn.plant.get_actuation_input_port().FixValue(ctx, np.zeros(hn.plant.num_actuators()))
    xdot = hn.plant.EvalTimeDerivatives(ctx).CopyToVector()
    assert np.max(np.abs(xdot)) < 1e-9
    # without the reparametrisation the posture falls away (by degrees)
    plain = dataclasses.replace(paper, stiffness_nm_per_rad=k_half)
    q_plain = NeckModel(config=plain).passive_equilibrium(plain.q_initial_rad)
    assert np.degrees(q_plain[J["lower_pitch"]] - q_eq[J["lower_pitch"]]) > 5.0
    assert rest_offsets_within_bounds(halved)


def test_gravity_torques_are_the_plants_and_zero_stiffness_needs_zero_gravity():
    paper = PlantConfig()
    q = passive_posture_rad(paper)
    tau_g = gravity_torques_nm(paper, q)
    # the springs carry it: K (q - q_rest) = tau_g at the paper's equilibrium
    k = np.asarray(paper.stiffness())
    assert np.allclose(k * (q - np.asarray(paper.q_rest_rad)), tau_g, atol=1e-9)
    assert tau_g[J["lower_pitch"]] > 1.0  # the head pulls the neck forward (flexion +)
    k0 = list(paper.stiffness())
    k0[J["upper_pitch"]] = 0.0
    with pytest.raises(ValueError, match="upper_pitch"):
        rest_angles_for_posture(paper, k0, q)


def test_pitch_bounds_contain_the_paper_neck_and_its_halving():
    k = PlantConfig().stiffness()
    for j in ("lower_pitch", "upper_pitch"):
        lo, hi = PITCH_BOUNDS[j]
        assert lo < k[J[j]] / 2 < k[J[j]] < hi
    assert PITCH_BOUNDS["upper_pitch"][0] == pytest.approx(1.5 / math.radians(21.8), rel=1e-2)
    assert PITCH_REST_OFFSET_BOUNDS_RAD == pytest.approx((-math.radians(13), math.radians(13)))


def test_muscle_posture_with_halved_pitch_stiffness_stays_at_the_papers():
    # The MPC's internal model is built from the same plant config (rest angles included),
    # so its effort cost drives the torque to zero at the passive equilibrium.  4 s: the
    # halved neck settles (0.1 deg band) in about 1.9 s (bench/yaw_report.md), and the final
    # posture is the mean of the last 0.5 s.  Tolerance 0.05 deg: the brief's; the paper
    # neck itself gives 4.00003 / 4.50003 deg.
    paper = PlantConfig()
    k = paper.stiffness()
    halved = with_pitch_stiffness(paper, k[1] / 2, k[3] / 2)
    res = simulate(Scenario.posture(config="muscle", duration=4.0, plant=halved))
    row = summarize("muscle", res.signals)
    assert row["ss_error_lower_pitch_deg"] == pytest.approx(4.0, abs=0.05)
    assert row["ss_error_head_t1_pitch_deg"] == pytest.approx(4.5, abs=0.05)
    assert row["head_cg_t1_anterior_mm"] == pytest.approx(39.86, abs=0.1)
    assert 0.5 < row["settle_time_s"] < 3.5
    print(f"settle time with halved pitch stiffness: {row['settle_time_s']:.2f} s")


# --- the yaw joint from the human's passive yaw resonance (YAW_PASSIVE, the default) ---

def test_passive_yaw_held_joint_terms_give_the_sourced_peak():
    """The held-joint terms: the base-driven oscillator with YAW_PASSIVE's damping ratio
    and natural frequency peaks at 5.2 dB, 2.1 Hz (Peng et al. 1996), found here by brute
    force over a dense grid (a wrong peak-ratio formula or a swapped r would miss it)."""
    from hn_drake.neck_rules import YAW_PASSIVE, transmissibility

    zeta, f_n = YAW_PASSIVE.damping_ratio, YAW_PASSIVE.natural_frequency_hz
    f = np.linspace(0.5, 6.0, 200001)
    T = transmissibility(f / f_n, zeta)
    assert 20.0 * np.log10(T.max()) == pytest.approx(5.2, abs=1e-6)
    assert f[np.argmax(T)] == pytest.approx(2.1, abs=1e-4)
    assert zeta == pytest.approx(0.343, abs=1e-3) and f_n > 2.1  # a damper pulls the peak down


def test_the_passive_plant_has_the_sourced_yaw_peak():
    """The calibrated joint terms on the whole passive plant (every joint free): its head-in-
    space yaw peak is Peng et al.'s within 0.02 Hz and 0.05 dB (the calibration solves to
    1e-10; the tolerance covers the 4-digit rounding of the constants); the held-joint
    terms alone miss it by > 0.5 dB (the coupling the calibration is there for)."""
    from hn_drake.neck_rules import YAW_PASSIVE, passive_yaw_peak

    plant = PlantConfig()
    inertia = yaw_inertia_kg_m2(plant)

    def with_yaw(k_c):
        k, c = list(plant.stiffness()), list(plant.damping())
        k[J["upper_yaw"]], c[J["upper_yaw"]] = k_c
        return dataclasses.replace(plant, stiffness_nm_per_rad=k, damping_nms_per_rad=c)

    hz, db = passive_yaw_peak(with_yaw(YAW_PASSIVE.joint(inertia)))
    assert hz == pytest.approx(2.1, abs=0.02) and db == pytest.approx(5.2, abs=0.05)
    held = YAW_PASSIVE.joint(inertia, YAW_PASSIVE.damping_ratio,
                             YAW_PASSIVE.natural_frequency_hz)
    assert abs(passive_yaw_peak(with_yaw(held))[1] - 5.2) > 0.5


def test_a_fitted_neck_takes_its_yaw_from_the_chosen_source():
    """passive_resonance: the yaw joint of any fitted neck is the calibrated one, whatever
    the roll (no yaw data, no roll dependence); roll_ratio: the upper roll x 0.304, and
    only where the upper roll was fitted; an unknown source is one clear error."""
    from hn_drake.analysis.fit_neck import neck_record
    from hn_drake.errors import InputError
    from hn_drake.neck_rules import YAW_PASSIVE

    k_yaw, c_yaw = YAW_PASSIVE.joint(yaw_inertia_kg_m2(PlantConfig()))
    for neck in ({"neck_k_upper_roll": 20.0}, {"neck_k_upper_roll": 200.0},
                 {"neck_c_pitch": 0.3}):
        rec = neck_record(neck)
        assert rec["stiffness_nm_per_rad"]["upper_yaw"] == pytest.approx(k_yaw, rel=1e-9)
        assert rec["damping_nms_per_rad"]["upper_yaw"] == pytest.approx(c_yaw, rel=1e-9)
        assert "Peng" in rec["rule"]
    rec = neck_record({"neck_k_upper_roll": 20.0}, yaw_source="roll_ratio")
    assert rec["stiffness_nm_per_rad"]["upper_yaw"] == pytest.approx(YAW_RULE.ratio * 20.0)
    assert "upper_yaw" not in neck_record({"neck_c_pitch": 0.3},
                                          yaw_source="roll_ratio")["stiffness_nm_per_rad"]
    with pytest.raises(InputError, match="yaw source"):
        neck_record({"neck_c_pitch": 0.3}, yaw_source="from_yaw_data")
