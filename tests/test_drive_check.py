"""The built-in drives through the linearised loop (hn_drake.analysis.drive_check): the
fit's check that a candidate does not drift out of its joint limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hn_drake import Scenario
from hn_drake.analysis.drive_check import (
    REJECT_RATIO,
    drive_accelerations,
    drive_margins,
    drive_names,
    loop_rejection,
    predicted_neck_angles,
    start_posture_rad,
)
from hn_drake.linear import input_direction, linearize
from hn_drake.plant import PlantConfig

AXES = {"x": input_direction("x"), "y": input_direction("y")}


def test_drive_accelerations_are_in_the_trunks_heading_frame():
    """The double lane change turns the car by 19 deg at constant speed: in T1's heading
    frame its fore-aft acceleration is nearly nil (turned by the wrong sign, 0.97 m/s^2
    of the world frame's would show as ~0.6 m/s^2); the stop-and-go is fore-aft alone."""
    dlc = drive_accelerations("double_lane_change")
    assert np.abs(dlc[:, 1]).max() > 4.0
    assert np.abs(dlc[:, 0]).max() < 0.02 * np.abs(dlc[:, 1]).max()
    sg = drive_accelerations("stop_and_go")
    assert np.abs(sg[:, 0]).max() > 2.0 and np.abs(sg[:, 1]).max() == 0.0


@pytest.fixture(scope="module")
def muscle_loop():
    return linearize(Scenario.lateral("muscle", duration=10.0), AXES)


def test_the_predicted_drive_is_the_simulated_one(muscle_loop):
    """``muscle`` on the single lane change (1.3 m/s^2, well inside the limits): the
    linear loop's lower-neck roll over time is the simulation's to 3 % of its range
    (measured 4.6 deg against 4.6), sign and timing included."""
    from hn_drake.neck_sets import NECK_JOINTS
    from hn_drake.simulate import simulate

    i = NECK_JOINTS.index("lower_roll")
    q_lin = predicted_neck_angles(muscle_loop, "single_lane_change")[:, i]
    s = simulate(Scenario.vehicle("single_lane_change", config="muscle")).signals
    q_sim = s["q_lower_roll"].to_numpy()
    n = min(len(q_sim), len(q_lin))
    span = np.ptp(q_sim)
    assert np.degrees(span) > 5.0
    assert np.max(np.abs(q_lin[:n] - q_sim[:n])) < 0.03 * span


def test_the_interpolated_frf_gives_the_drives_of_every_line_solved(muscle_loop):
    """The check solves the loop at GRID_LINES lines and interpolates onto the drives'
    few hundred: every drive's neck angles within 0.5 deg of solving every line
    (measured <= 0.36 deg on the shipped configurations)."""
    for name in drive_names():
        exact = predicted_neck_angles(muscle_loop, name, exact=True)
        fast = predicted_neck_angles(muscle_loop, name)
        assert np.degrees(np.max(np.abs(exact - fast))) < 0.5, name


def test_a_drifting_loop_is_rejected_and_the_default_is_not(muscle_loop):
    """The fit's check: ``muscle`` uses about half its room on the worst drive; a
    passive neck with 0.4 of the paper's roll stiffness (still stable against gravity:
    0.33 is not) has no controller to hold it and goes 3.0x its room on the double
    lane change: rejected, and said why."""
    from hn_drake.neck_sets import NECK_JOINTS

    flat = {}
    assert loop_rejection(muscle_loop, flat, 1.0 + 1e-6) == "", flat
    assert 0.2 < flat["drive_room_ratio"] < 1.0
    soft = PlantConfig(stiffness_nm_per_rad=[k * (0.4 if "roll" in j else 1.0) for j, k in
                                             zip(NECK_JOINTS, PlantConfig().stiffness(),
                                                 strict=True)])
    lin = linearize(Scenario.lateral("passive", duration=10.0, plant=soft), AXES)
    flat = {}
    reason = loop_rejection(lin, flat, 1.0 + 1e-6)
    assert flat["spectral_radius"] < 1.0 and flat["drive_room_ratio"] > 1.5 * REJECT_RATIO
    assert reason.startswith("drifts on the") and "joint limit" in reason
    assert loop_rejection(lin, {}, 1.0 + 1e-6, drive_check=False) == ""


def test_a_drive_starts_where_the_check_says(muscle_loop):
    """The start baseline is the posture a built-in drive's simulation starts from
    (``Scenario.vehicle``'s passive equilibrium), to 1e-9 rad."""
    from hn_drake.neck_sets import NECK_JOINTS
    from hn_drake.simulate import simulate

    q0 = start_posture_rad(muscle_loop)
    sc = Scenario.vehicle("stop_and_go", config="muscle")
    assert np.allclose(q0, sc.plant.q_initial_rad, atol=1e-9)
    s = simulate(dataclasses.replace(sc, duration=0.05)).signals
    first = s[[f"q_{j}" for j in NECK_JOINTS]].to_numpy()[0]
    assert np.allclose(first, q0, atol=1e-6)


def test_a_slow_mode_shifts_the_drive_by_the_start_posture():
    """``muscle_uneck_his`` (its head-in-space integrators, a ~53 s mode) settles its upper
    pitch at 7.7 deg where a drive starts it at 11.9: over the stop-and-go the simulated
    upper pitch is the linear response from the start posture (within 1 deg; measured 0.5
    on ``muscle_uneck_his_human``), 3+ deg off the one from the settled posture; the
    check takes its worst room ratio from the start, where the settled one alone would
    have missed that it reaches its limit sooner."""
    from hn_drake.neck_sets import NECK_JOINTS
    from hn_drake.simulate import simulate

    lin = linearize(Scenario.lateral("muscle_uneck_his", duration=10.0), AXES)
    j = NECK_JOINTS.index("upper_pitch")
    start = start_posture_rad(lin)
    assert np.degrees(start[j] - lin.info["neck_q_rad"][j]) > 3.0
    q_start = predicted_neck_angles(lin, "stop_and_go", baseline_rad=start)[:, j]
    q_settled = predicted_neck_angles(lin, "stop_and_go")[:, j]
    q_sim = simulate(Scenario.vehicle("stop_and_go", config="muscle_uneck_his")
                     ).signals["q_upper_pitch"].to_numpy()
    n = min(len(q_sim), len(q_start))
    assert np.degrees(np.max(np.abs(q_sim[:n] - q_start[:n]))) < 1.0
    assert np.degrees(np.max(np.abs(q_sim[:n] - q_settled[:n]))) > 3.0
    # the upper pitch's share of its room toward the limit (+20 deg): larger from the start
    hi = lin.info["neck_q_limits_rad"][1][j]
    settled = lin.info["neck_q_rad"][j]
    from_start = (q_start.max() - start[j]) / (hi - start[j])
    from_settled = (q_settled.max() - settled) / (hi - settled)
    assert from_start > 1.2 * from_settled
    sg, = drive_margins(lin, ["stop_and_go"])
    assert sg["room_ratio"] >= from_start - 1e-12
    # the reported margin is the start posture's, nearer the limit than the settled one's
    lo, hi_all = (np.asarray(v, float) for v in lin.info["neck_q_limits_rad"])

    def margin(q):
        return float(np.minimum(q - lo, hi_all - q).min())

    m_start = margin(predicted_neck_angles(lin, "stop_and_go", baseline_rad=start))
    m_settled = margin(predicted_neck_angles(lin, "stop_and_go"))
    assert m_start < m_settled and sg["margin_rad"] == pytest.approx(m_start, abs=1e-12)


def test_a_tighter_room_ratio_rejects_what_the_default_keeps(muscle_loop):
    """``FitSpec.drive_room_ratio``: ``muscle``'s worst drive uses about half its room, kept
    at the default, rejected at 0.1 (the reason names the bound)."""
    flat = {}
    assert loop_rejection(muscle_loop, flat, 1.0 + 1e-6) == ""
    reason = loop_rejection(muscle_loop, {}, 1.0 + 1e-6, reject_ratio=0.1)
    assert reason.startswith("drifts on the") and "> 0.1" in reason
    assert 0.1 < flat["drive_room_ratio"] < REJECT_RATIO


def test_a_drive_rejection_is_graded_and_ranked_after_every_feasible_candidate():
    """CMA-ES ranks what it is told: a candidate only the drive check rejects scores in
    [DRIVE_REJECTED_SCORE, PENALTY), rising with how far it exceeds the bound, so a less
    infeasible one ranks first and every feasible one before both; a failure keeps
    PENALTY.  ``muscle`` (its worst drive ~0.55 of its room) under bounds of 0.2 and 0.4:
    both rejected, the tighter scored higher, and the polish's residuals are still there
    for it (``keep_drive_rejected``)."""
    from hn_drake.analysis.drive_check import rejected_score as graded
    from hn_drake.analysis.human_fit import (
        DRIVE_REJECTED_SCORE,
        PENALTY,
        FitSpec,
        candidate_evaluation,
        candidate_objective,
    )

    def rejected_score(excess):
        return graded(excess, DRIVE_REJECTED_SCORE, PENALTY)

    assert rejected_score(1e-9) == pytest.approx(DRIVE_REJECTED_SCORE)
    assert rejected_score(0.1) < rejected_score(1.0) < rejected_score(1e6) < PENALTY
    scores = {}
    for bound in (REJECT_RATIO, 0.4, 0.2):
        spec = FitSpec(config="muscle", sets=["latec"], evaluator="linear",
                       drive_room_ratio=bound)
        scores[bound], err, flat = candidate_objective(spec, spec.decode(spec.x0()))
        if bound < 0.5:
            assert err.startswith("drifts on the"), err
            assert scores[bound] == pytest.approx(rejected_score(flat["drive_room_ratio"]
                                                                  - bound))
            kept, why, _ = candidate_evaluation(spec, spec.decode(spec.x0()),
                                                keep_drive_rejected=True)
            # the same objective as without the bound, to the linear evaluator's warm-start
            # reproducibility (measured 1.5e-9 relative; hn_drake.analysis.polish)
            assert why == err and kept == pytest.approx(scores[REJECT_RATIO], rel=1e-6)
            assert candidate_evaluation(spec, spec.decode(spec.x0()))[0] is None
    assert scores[REJECT_RATIO] < 50.0 < DRIVE_REJECTED_SCORE < scores[0.4] < scores[0.2]
    # the rule before round 10 kept as an option (fit --hard-drive-rule): no grading
    hard = FitSpec(config="muscle", sets=["latec"], evaluator="linear",
                   drive_room_ratio=0.4, drive_graded=False)
    J, err, _ = candidate_objective(hard, hard.decode(hard.x0()))
    assert J == PENALTY and err.startswith("drifts on the")
    spec = FitSpec(config="muscle", sets=["latec"], evaluator="linear")
    broken = spec.decode(spec.x0()) | {spec.names[0]: float("nan")}
    assert candidate_objective(spec, broken)[0] == PENALTY
