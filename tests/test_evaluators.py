"""The fit's and the GA's two evaluators: "time" (a simulation) and "linear" (the
linearised closed loop, hn_drake.linear), which must give the same human-point errors in
the small-motion regime, record which was used, reject unstable candidates by their poles
and re-check the shipped candidate in the time domain."""

import json

import pytest

from hn_drake.errors import InputError


def test_a_linear_fit_records_its_evaluator_poles_and_time_domain_check(tmp_path):
    from hn_drake.analysis.human_fit import UNSTABLE_RADIUS, FitRun, FitSpec

    spec = FitSpec(config="pid", sets=["latec"], evaluator="linear")
    res = FitRun(spec, tmp_path / "fit", budget=2, popsize=2).run()
    assert res["evaluator"] == "linear"
    rho = res["stability"]["spectral_radius"]
    assert 0.9 < rho <= UNSTABLE_RADIUS  # the canal high-pass and the PID's integrators
    # the same candidate simulated: the linear loop is exact for the experiment's small
    # motion (bench/linear_exactness.md: pid lateral within 7e-4 decade, 0.4 deg), so the
    # objectives agree to well under 1 %
    check = res["time_domain_check"]
    assert check["objective"] == pytest.approx(res["objective"], rel=0.01)
    archive = (tmp_path / "fit" / "archive.csv").read_text()
    assert "spectral_radius" in archive  # every candidate's poles on its row
    best = json.loads((tmp_path / "fit" / "best.json").read_text())
    assert best["evaluator"] == "linear"


def test_the_linear_evaluator_is_refused_where_it_does_not_apply():
    from hn_drake.analysis.human_fit import FitSpec
    from hn_drake.analysis.tuning import TuningSpec

    with pytest.raises(InputError, match="unknown evaluator 'fast'"):
        FitSpec(config="muscle", sets=["latec"], evaluator="fast")
    with pytest.raises(InputError, match="default plant"):
        FitSpec(config="muscle", sets=["latec"], evaluator="linear", neck_set="literature")
    from hn_drake.analysis.lateral import DEFAULT_REFERENCE

    with pytest.raises(InputError, match="human point-set references"):
        TuningSpec(references={"lateral": str(DEFAULT_REFERENCE)}, evaluator="linear")


def test_the_points_pin_what_they_see_and_nothing_else():
    """Fisher information at the points' digitisation accuracy: a roll weight is pinned by
    LatEC, a pitch weight is not seen at all (this fails if the planes are swapped or a
    parameter's column is lost)."""
    from hn_drake.analysis.identifiability import fisher_information

    r = fisher_information("muscle", ["latec"], names=["tx1", "ty1"])
    assert r["verdict"] == {"tx1": "pinned", "ty1": "not informed"}
    assert 0.0 < r["sigma_decades"]["tx1"] < 0.1 and r["evaluations"] == 5


def test_the_information_is_taken_at_the_configurations_own_values():
    """pid_human's search bounds scale with its (soft, fitted) neck, so a fit's start
    clips its lower-pitch kd (1.05) to 0.123; the information must be taken at the
    record's values, not at that start (last round's pid_human entry was)."""
    import json

    from hn_drake.analysis.human_fit import FITTED_DIR, FitSpec
    from hn_drake.analysis.identifiability import fisher_information

    rec = json.loads((FITTED_DIR / "pid_human.json").read_text())["parameters"]
    spec = FitSpec(config="pid_human", sets=["latec", "b8ec"], neck=True)
    clipped = [n for n in rec if spec.defaults[n] != pytest.approx(rec[n], rel=1e-9)]
    assert clipped, "no clipped start: the test no longer tests the difference"
    r = fisher_information("pid_human", ["latec", "b8ec"], names=clipped[:1],
                           step_decades=0.01)
    assert r["values"][clipped[0]] == pytest.approx(rec[clipped[0]], rel=1e-9)


def test_a_paired_bootstrap_tells_a_real_difference_from_the_digitisation():
    """Two hypotheses' point errors: one on the points, one 0.1 decade off everywhere, and
    a third equal to the first: the bootstrap within the points' accuracy calls the first
    pair and leaves the equal pair undecided."""
    import numpy as np
    import pandas as pd

    from hn_drake.analysis.ranking import bootstrap, paired_verdict

    f = np.linspace(0.3, 8.0, 12)

    def errors(offset):
        return pd.DataFrame({"signal": "roll_per_y", "freq_hz": f,
                             "log10_ratio": np.full(f.size, offset),
                             "phase_err_deg": np.zeros(f.size)})

    boot = bootstrap({("good", "latec"): errors(0.0), ("off", "latec"): errors(0.1),
                      ("twin", "latec"): errors(0.0)}, draws=500)
    assert paired_verdict(boot, "good", "off", "latec")["verdict"] == "good better"
    assert paired_verdict(boot, "good", "twin", "latec")["verdict"] == "undecided"


def test_auto_is_linear_where_the_linear_loop_applies_and_time_elsewhere():
    from hn_drake.analysis.human_fit import FitSpec, resolve_evaluator
    from hn_drake.analysis.lateral import DEFAULT_REFERENCE
    from hn_drake.analysis.tuning import TuningSpec

    assert FitSpec(config="muscle", sets=["latec"]).evaluator == "linear"
    assert FitSpec(config="muscle", sets=["latec"], neck_set="literature").evaluator == "time"
    assert FitSpec(config="muscle", sets=["latec"], evaluator="time").evaluator == "time"
    assert TuningSpec(references={"lateral": "human:latec"}).evaluator == "linear"
    assert TuningSpec(references={"lateral": str(DEFAULT_REFERENCE)}).evaluator == "time"
    assert TuningSpec(references={"lateral": "human:latec"}, config="muscle",
                      controller="pid").evaluator == "time"
    assert resolve_evaluator("auto", True, by_name=False) == "time"
    with pytest.raises(InputError, match="unknown evaluator"):
        resolve_evaluator("fast", True)


def test_seeds_are_compared_on_what_the_points_see():
    """Two optima that differ by the scale of one plane's MPC weights (which the MPC's
    optimum does not see) agree exactly; a changed ratio or neck parameter shows."""
    import pandas as pd

    from hn_drake.analysis.ranking import seed_agreement

    a = {"tx1": 2.0, "wx1": 8.0, "ty1": 5.0, "wy2": 1.0, "neck_c_roll": 0.5}
    b = {"tx1": 2.0, "wx1": 8.0, "ty1": 50.0, "wy2": 10.0, "neck_c_roll": 0.5}
    c = dict(b, wx1=80.0, neck_c_roll=5.0)
    fits = pd.DataFrame({"config": ["muscle"] * 2 + ["x"] * 2, "objective": [1, 2, 1, 2],
                         "parameters": [a, b, a, c]})
    agree = seed_agreement(fits).set_index(["config", "parameter"])["log10_spread_decades"]
    assert agree[("muscle", "wy2/ty1")] == 0.0 and agree[("muscle", "wx1/tx1")] == 0.0
    # one decade each, to rounding: log10(40) - log10(4) is 0.9999999999999999 in some
    # numpy builds' log10
    assert agree[("x", "wx1/tx1")] == pytest.approx(1.0, abs=1e-12)
    assert agree[("x", "neck_c_roll")] == pytest.approx(1.0, abs=1e-12)
    assert ("muscle", "ty1") not in agree.index  # the scale itself: not seen, not compared


def test_a_difference_within_the_seeds_spread_is_undecided():
    import pandas as pd

    from hn_drake.analysis.ranking import seed_verdict

    fits = pd.DataFrame({"config": ["a"] * 3 + ["b"] * 3 + ["c"] * 3,
                         "objective": [0.40, 0.41, 0.45, 0.43, 0.44, 0.50, 0.90, 0.91, 0.92]})
    # a - b = -0.03 against a spread of 0.07 (b's): the scatter could make it
    assert seed_verdict(fits, "a", "b")["verdict"].startswith("undecided")
    v = seed_verdict(fits, "a", "c")  # -0.50 against 0.05
    assert v["verdict"] == "a better" and abs(v["diff"] + 0.50) < 1e-12
    assert seed_verdict(fits.iloc[[0, 3, 4]], "a", "b")["verdict"].startswith("undecided")
