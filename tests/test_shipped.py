"""Every shipped fitted configuration is stable by construction: its linearised closed
loop (hn_drake.linear) has no pole outside the unit circle (a fitted configuration that
drifted to 25 deg over 60 s, muscle_uneck_his_human of the last round, had one at
|z| = 1.0034), and it keeps the paper's sagittal posture.  The long-run time-domain
check of the standard experiments is bench/shipped_stability.py."""

import numpy as np
import pytest

from hn_drake.analysis.human_fit import UNSTABLE_RADIUS
from hn_drake.fitted import FITTED


@pytest.mark.parametrize("name", FITTED.names())
def test_a_shipped_configuration_has_a_stable_closed_loop(name):
    from hn_drake.linear import linearize
    from hn_drake.scenario import Scenario

    rho = linearize(Scenario.lateral(name, duration=10.0)).spectral_radius
    assert rho <= UNSTABLE_RADIUS, f"{name}: spectral radius {rho:.6f}"


@pytest.mark.parametrize("name", FITTED.names())
def test_a_shipped_configuration_keeps_the_papers_passive_posture(name):
    """The fitted pitch stiffnesses come with rest angles that hold the paper neck's
    passive posture exactly (hn_drake.analysis.fit_neck)."""
    from hn_drake.neck_rules import passive_posture_rad
    from hn_drake.plant import PlantConfig
    from hn_drake.resolve import resolve

    q = passive_posture_rad(resolve(name).plant)
    assert np.max(np.abs(q - passive_posture_rad(PlantConfig()))) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", FITTED.names())
def test_a_shipped_configuration_runs_every_standard_experiment_bounded(name):
    """Stable by construction, in the time domain: the 60 s lateral, fore-aft, roll and yaw
    multisines, the posture and every built-in drive, each with every neck joint inside
    its SDF limits and no warning (``standard_experiments``; what ``shipping.ship_best``
    required of the seed it shipped), and no head drift over a multisine (the last 10 s'
    largest head roll and pitch within 2 deg of the first 10 s'; a slow mode that walks
    the head, as round 7's ``muscle_uneck_his_human`` did to 25 deg, shows here)."""
    from hn_drake.analysis.standard_experiments import EXPERIMENTS, standard_experiments

    rows = standard_experiments(name, duration_s=60.0)
    failed = [(r["experiment"], r["warnings"]) for r in rows if not r["bounded"]]
    assert not failed, f"{name}: {failed}"
    for r in rows:
        if r["experiment"] in EXPERIMENTS:
            assert r["head_roll_drift_deg"] < 2.0 and r["head_pitch_drift_deg"] < 2.0, r
