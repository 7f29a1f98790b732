"""The yaw analysis (hn_drake.analysis.yaw): the head-in-space yaw FRF under a T1 yaw
multisine, its peak against the physics of the yaw mode, the Euler-angle artefact, and
the cited facts."""

import math
import re

import numpy as np
import pandas as pd
import pytest

from hn_drake.analysis.yaw import (
    YAW_FACTS,
    YAW_SPEC,
    frf_peak,
    low_frequency_gain,
    yaw_report,
)
from hn_drake.neck_rules import passive_posture_rad, rule_plant, yaw_damping_ratio
from hn_drake.neck_rules import yaw_natural_frequency_hz as f_held
from hn_drake.plant import PlantConfig


def _transmissibility(f, fn, zeta):
    """|theta_head / theta_trunk| of a base-driven rotational spring-damper-inertia."""
    r = np.asarray(f) / fn
    return np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2))


def _sdof_peak(fn, zeta):
    r = math.sqrt(math.sqrt(1 + 8 * zeta**2) - 1) / (2 * zeta)
    return fn * r, 20 * math.log10(float(_transmissibility(fn * r, fn, zeta)))


def test_peak_estimate_on_an_exact_transmissibility():
    f = YAW_SPEC.lines_hz()
    for fn, zeta in ((3.05, 0.44), (9.23, 0.32), (9.37, 0.05)):
        frf = pd.DataFrame({"freq": f, "gain": _transmissibility(f, fn, zeta)})
        f_pk, db_pk, inside = frf_peak(frf)
        f_true, db_true = _sdof_peak(fn, zeta)
        assert inside
        # three lines, log-spaced ~13 % apart, parabola in (log f, dB): a few % / 0.5 dB
        # for a broad peak; a sharp one (zeta 0.05, +-5 % half-power band) falls between
        # lines and is underestimated (reported as measured, not corrected)
        tol_f, tol_db = (0.03, 0.3) if zeta > 0.2 else (0.06, 6.0)
        assert f_pk == pytest.approx(f_true, rel=tol_f)
        assert db_pk == pytest.approx(db_true, abs=tol_db)
    # a peak beyond the band: reported on the last line, flagged
    frf = pd.DataFrame({"freq": f, "gain": _transmissibility(f, 40.0, 0.3)})
    assert frf_peak(frf)[2] is False
    assert low_frequency_gain(frf) == (pytest.approx(1.0, abs=1e-3), 0.2)


@pytest.fixture(scope="module")
def passive_report():
    # Two passive runs, 2 periods of the 5 s, 0.2-25 Hz multisine (10 s each, ~1.3 s wall):
    # the paper neck and the paper neck under the yaw rule.
    paper = PlantConfig()
    return yaw_report([("paper", "passive", paper), ("rule", "passive", rule_plant(paper))],
                      periods=2)


def test_yaw_peak_is_the_yaw_mode_of_the_plant(passive_report):
    # Under the rule the paper neck's yaw joint has k = 43.9 N m/rad, zeta = 0.32: the
    # measured head-in-space peak sits where the base-driven yaw mode puts it.  Tolerances:
    # 4 % and 1 dB, the held-joint mode leaving out the coupling to the upper roll (mass
    # matrix 1e-3 kg m^2 against 0.013) and the estimator's line spacing (previous test).
    row = passive_report.set_index("label").loc["rule"]
    plant = rule_plant(PlantConfig())
    f_true, db_true = _sdof_peak(f_held(plant), yaw_damping_ratio(plant))
    assert row["peak_in_band"]
    assert row["peak_hz"] == pytest.approx(f_true, rel=0.04)
    assert row["peak_db"] == pytest.approx(db_true, abs=1.0)
    # the paper neck's stiffer yaw joint (144.5 N m/rad) resonates higher
    paper = passive_report.set_index("label").loc["paper"]
    assert paper["peak_hz"] > 1.3 * row["peak_hz"]
    assert paper["k_yaw_nm_per_rad"] == pytest.approx(144.4917)
    assert row["max_tau_yaw_nm"] == 0.0  # passive: no active torque


def test_low_frequency_head_turns_with_the_trunk_and_the_euler_artefact(passive_report):
    # Below the mode the head follows the trunk: rate gain 1 (to 1e-3: 0.2 Hz is 1/40 of
    # the mode).  The Euler yaw reads 1/cos(head pitch) (module docstring): the head is
    # pitched by the lower + upper pitch of the passive posture, 15.9 deg.
    q = passive_posture_rad(PlantConfig())
    theta = q[1] + q[3]
    for _, row in passive_report.iterrows():
        assert row["low_frequency_gain"] == pytest.approx(1.0, abs=1e-3)
        assert row["low_frequency_euler_gain"] == pytest.approx(1 / math.cos(theta), abs=2e-3)
    assert 1 / math.cos(theta) == pytest.approx(1.040, abs=1e-3)


def test_every_fact_cites_a_year():
    for name, fact in YAW_FACTS.items():
        assert re.search(r"(19|20)\d\d", fact.source), name
        assert fact.note
    assert YAW_FACTS["passive_resonance_hz"].value == 2.1
    assert YAW_FACTS["passive_peak_db"].value == 5.2


def test_the_linear_yaw_response_is_the_simulated_one():
    """``linear_yaw_response`` (the linearised loop, 300 lines) against the simulated
    multisine (3 periods, the first discarded) on the neck with the passive-resonance yaw:
    ``pid`` (head-in-space feedback) and ``muscle_uneck_his`` (its integrators, the least
    linear of the families in yaw) agree within 0.01 decade and 1.5 deg at every line up to
    8 Hz (measured 1e-4 / 0.01 and 0.0052 / 0.88: the latter's settling transient), the
    peak within 0.03 Hz and 0.15 dB, the low-frequency gain within 0.005."""
    from hn_drake.analysis.fit_neck import plant_with_neck
    from hn_drake.analysis.yaw import linear_yaw_response, yaw_response

    plant = plant_with_neck(PlantConfig(), {"neck_c_roll": PlantConfig().damping()[2]})
    for cfg in ("pid", "muscle_uneck_his"):
        sim, lin = yaw_response(cfg, plant, periods=3), linear_yaw_response(cfg, plant)
        f = sim.frf["freq"].to_numpy()
        Gs = sim.frf["gain"].to_numpy() * np.exp(1j * np.radians(sim.frf["phase_deg"].to_numpy()))
        fl = lin.frf["freq"].to_numpy()
        Gl = lin.frf["gain"].to_numpy() * np.exp(1j * np.radians(lin.frf["phase_deg"].to_numpy()))
        Gi = np.interp(np.log(f), np.log(fl), Gl.real) + 1j * np.interp(np.log(f), np.log(fl),
                                                                         Gl.imag)
        band = f <= 8.0
        assert np.max(np.abs(np.log10(np.abs(Gs[band] / Gi[band])))) < 0.01, cfg
        assert np.max(np.abs(np.degrees(np.angle(Gs[band] / Gi[band])))) < 1.5, cfg
        assert lin.peak_hz == pytest.approx(sim.peak_hz, abs=0.03)
        assert lin.peak_db == pytest.approx(sim.peak_db, abs=0.15)
        assert lin.low_frequency_gain == pytest.approx(sim.low_frequency_gain, abs=0.005)


def test_the_mpcs_yaw_terms_move_its_resonance_the_way_their_physics_says():
    """``muscle_human``'s MPC lowers the passive yaw resonance (its torque partly cancels
    the spring: 1.11 Hz against the neck's passive 2.10): a heavier yaw angle weight
    ``tz2`` gives back the spring and the peak rises toward the passive one but not past
    it (measured 1.80 Hz at 200, 1.97 at 1,000), a vestibular yaw-rate weight ``vz``
    damps head-in-space yaw and the peak falls and flattens (0.81 Hz / 0.64 dB at 10).
    A sign error in either term (an anti-damping ``vz``, a ``tz2`` pulling away from the
    joint's rest) moves a peak the other way; the head follows the trunk at low
    frequency throughout (no head-in-space hold: eyes closed)."""
    from hn_drake.analysis.yaw import yaw_weight_sweep
    from hn_drake.errors import InputError
    from hn_drake.neck_rules import PENG_1996_PASSIVE_PEAK_HZ

    t = yaw_weight_sweep("muscle_human", {"tz2": [33.9, 1000.0], "vz": [10.0]})
    own, stiff, damped = (t.iloc[i] for i in range(3))
    assert own.peak_hz < 0.7 * PENG_1996_PASSIVE_PEAK_HZ
    assert own.peak_hz + 0.5 < stiff.peak_hz < PENG_1996_PASSIVE_PEAK_HZ + 0.05
    assert damped.peak_hz < own.peak_hz and damped.peak_db < own.peak_db - 0.3
    assert np.allclose(t.low_frequency_gain, 1.0, atol=0.05)
    with pytest.raises(InputError, match="unknown yaw weight"):
        yaw_weight_sweep("muscle_human", {"tx2": [1.0]})
    with pytest.raises(InputError, match="has no MPC"):
        yaw_weight_sweep("pid", {"tz2": [1.0]})
