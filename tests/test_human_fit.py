"""Fitting to human data: the passive-neck parameters, the fitted neck by name, the fit on
a Dask cluster (``hn_drake.analysis.human_fit``)."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from hn_drake.analysis import human_fit
from hn_drake.analysis.human_fit import (
    FitRun,
    FitSpec,
    neck_record,
    plant_with_neck,
    split_parameters,
)
from hn_drake.plant import NECK_JOINTS, PlantConfig, fitted_neck_set


def test_neck_parameters_set_their_own_joints_only():
    ctrl, neck = split_parameters({"tx1": 3.0, "neck_k_lower_roll": 10.0, "neck_c_roll": 0.3})
    assert ctrl == {"tx1": 3.0} and set(neck) == {"neck_k_lower_roll", "neck_c_roll"}
    base = PlantConfig()
    p = plant_with_neck(base, neck)
    k, c = np.array(p.stiffness()), np.array(p.damping())
    k0, c0 = np.array(base.stiffness()), np.array(base.damping())
    roll = [NECK_JOINTS.index("lower_roll"), NECK_JOINTS.index("upper_roll")]
    assert k[roll[0]] == 10.0 and k[roll[1]] == k0[roll[1]]
    assert np.all(c[roll] == 0.3)
    pitch = [NECK_JOINTS.index("lower_pitch"), NECK_JOINTS.index("upper_pitch")]
    assert np.array_equal(c[pitch], c0[pitch])  # pitch untouched
    assert np.array_equal(k[pitch], k0[pitch])
    # one neck: the yaw joint from the human's passive yaw resonance (neck_rules)
    from hn_drake.neck_rules import YAW_PASSIVE, yaw_inertia_kg_m2

    yaw = NECK_JOINTS.index("upper_yaw")
    k_yaw, c_yaw = YAW_PASSIVE.joint(yaw_inertia_kg_m2(base))
    assert k[yaw] == pytest.approx(k_yaw, rel=1e-6) and c[yaw] == pytest.approx(c_yaw, rel=1e-6)
    # the shipped form of the same values gives the same neck
    fitted = fitted_neck_set("candidate", neck_record(neck))
    assert fitted.stiffness_nm_per_rad == tuple(k) and fitted.damping_nms_per_rad == tuple(c)


def test_fit_spec_adds_the_planes_neck_within_bounds():
    spec = FitSpec(config="muscle", sets=["latec"], neck=True)
    assert spec.names[-3:] == ["neck_k_lower_roll", "neck_k_upper_roll", "neck_c_roll"]
    for n in spec.names:
        lo, hi = spec.bounds[n]
        assert lo <= spec.defaults[n] <= hi
    # the fit starts from the plant's own neck (the "paper" set)
    assert spec.defaults["neck_k_lower_roll"] == PlantConfig().stiffness()[0]
    spec = FitSpec(config="pid", sets=["b8ec"], neck=True)
    # pitch: its damping and the stiffnesses (with the rest angles that hold the posture)
    assert spec.names[-3:] == ["neck_c_pitch", "neck_k_lower_pitch", "neck_k_upper_pitch"]


def test_roll_neck_leaves_the_sagittal_posture_and_pitch_damping_does_not():
    """A symmetric posture never excites roll, so the fitted roll parameters cannot move
    the paper's posture; pitch damping does (this fails if roll and pitch are swapped)."""
    from hn_drake.analysis.posture import run_posture

    def pitch(neck):
        plant = plant_with_neck(PlantConfig(), neck)
        _, sims = run_posture(["muscle"], duration=1.5, plant=plant)
        return sims["muscle"][["q_lower_pitch", "q_upper_pitch"]].to_numpy()

    base = pitch({})
    roll = pitch({"neck_k_lower_roll": 5.0, "neck_k_upper_roll": 40.0, "neck_c_roll": 0.2})
    # 1e-12 rad: round-off of the QP solve; the posture moves by ~1e-2 rad
    assert np.max(np.abs(roll - base)) < 1e-12
    damped = pitch({"neck_c_pitch": 0.3})
    assert np.max(np.abs(damped - base)) > 1e-3


def _cheap_objective(args):
    spec, params = args
    x = np.log10([params[n] for n in spec.names])
    return float(np.sum((x - 1.0) ** 2)), "", {"latec:x": float(x[0])}


def test_fit_on_a_dask_cluster_gives_the_serial_archive(tmp_path, monkeypatch):
    """The same CMA-ES run, mapped serially and on a Dask cluster, evaluates the same
    candidates (a cheap stand-in objective: the mapping is under test, not the model)."""
    distributed = pytest.importorskip("distributed")
    from hn_drake.analysis.tuning import dask_mapper

    monkeypatch.setattr(human_fit, "_objective", _cheap_objective)
    spec = FitSpec(config="muscle", sets=["latec"])
    serial = FitRun(spec, tmp_path / "serial", budget=16, popsize=4, seed=3).run()
    with distributed.LocalCluster(n_workers=1, processes=False,
                                  dashboard_address=None) as cluster:
        mapper = dask_mapper(cluster.scheduler_address)
        try:
            dask = FitRun(spec, tmp_path / "dask", budget=16, popsize=4, seed=3).run(
                mapper=mapper)
        finally:
            mapper.close()
    a = pd.read_csv(tmp_path / "serial" / "archive.csv")
    b = pd.read_csv(tmp_path / "dask" / "archive.csv")
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 17 and dask["parameters"] == serial["parameters"]  # defaults + 16


@pytest.fixture
def probe_fit():
    """A fitted configuration registered as a user's fit would be ("muscle" with a roll
    neck), taken out after the test through the public API."""
    from hn_drake.configurations import register_fitted, unregister_fitted

    rec = neck_record({"neck_k_lower_roll": 7.0, "neck_c_roll": 0.4}) | {"sets": ["latec"]}
    register_fitted("muscle_probe", {"base": "muscle", "parameters": {"tx1": 3.0},
                                     "neck": rec})
    yield "muscle_probe"
    unregister_fitted("muscle_probe")


def test_a_fitted_neck_travels_with_its_configuration_name(probe_fit):
    """A configuration fitted with its neck gets that neck by name; a neck chosen wins."""
    from hn_drake.neck_sets import neck_set_names
    from hn_drake.scenario import Scenario, fitted_plant

    assert probe_fit in neck_set_names()
    p = fitted_plant(probe_fit, PlantConfig())
    assert p.neck == probe_fit and p.stiffness()[0] == 7.0 and p.damping()[2] == 0.4
    assert p.stiffness()[1] == PlantConfig().stiffness()[1]
    sc = Scenario.lateral(probe_fit, duration=1.0)
    assert sc.plant.neck == probe_fit  # written in the scenario: its YAML is complete
    assert sc.controller.weights["tx1"] == 3.0
    lit = PlantConfig(neck="literature")
    assert fitted_plant(probe_fit, lit) is lit
    given = dataclasses.replace(PlantConfig(), damping_nms_per_rad=[1.0] * 5)
    assert fitted_plant(probe_fit, given) is given
    from hn_drake.errors import InputError
    with pytest.raises(InputError, match="m50 only"):
        PlantConfig(neck=probe_fit, occupant="f05").neck_set  # noqa: B018


def test_fit_command_takes_one_executor(tmp_path, capsys):
    from hn_drake import fit

    out = tmp_path / "fit"
    assert fit.main(["--config", "muscle", "--data", "latec", "--fit-neck", "--out", str(out),
                     "--workers", "2", "--dask", "tcp://127.0.0.1:1"]) == 2
    assert "choose one" in capsys.readouterr().err and not out.exists()


def test_shipped_fitted_necks_are_the_fits():
    """Each shipped configuration fitted with its neck runs by name on that neck: the
    fitted joints and rest angles as recorded, the yaw by the rule, and a pitch stiffness
    the paper's unless the record holds the rest angles that keep the posture
    (tests/test_shipped.py checks that posture)."""
    from hn_drake.fitted import fitted_necks
    from hn_drake.neck_rules import YAW_PASSIVE, YAW_RULE, yaw_inertia_kg_m2
    from hn_drake.plant import neck_parameter_set
    from hn_drake.scenario import Scenario

    FITTED_NECKS = fitted_necks()
    if not FITTED_NECKS:
        pytest.skip("no fitted neck shipped")
    paper = neck_parameter_set("paper")
    for name, rec in FITTED_NECKS.items():
        plant = Scenario.lateral(name, duration=1.0).plant
        assert plant.neck == name
        k, c = plant.stiffness(), plant.damping()
        for joint, v in rec["stiffness_nm_per_rad"].items():
            assert k[NECK_JOINTS.index(joint)] == v
        for joint, v in rec["damping_nms_per_rad"].items():
            assert c[NECK_JOINTS.index(joint)] == v
        for joint, v in rec.get("q_rest_rad", {}).items():
            assert plant.q_rest_rad[NECK_JOINTS.index(joint)] == v
        up, yaw = NECK_JOINTS.index("upper_roll"), NECK_JOINTS.index("upper_yaw")
        if "YAW_PASSIVE" in rec.get("rule", ""):  # the record's own yaw source
            k_yaw, c_yaw = YAW_PASSIVE.joint(yaw_inertia_kg_m2(PlantConfig()))
            assert k[yaw] == pytest.approx(k_yaw, rel=1e-9)
            assert c[yaw] == pytest.approx(c_yaw, rel=1e-9)
        else:
            assert k[yaw] == pytest.approx(YAW_RULE.ratio * k[up], rel=1e-12)
        for joint in ("lower_pitch", "upper_pitch"):
            i = NECK_JOINTS.index(joint)
            assert k[i] == paper.stiffness_nm_per_rad[i] or joint in rec.get("q_rest_rad", {})


def test_a_softer_pitch_keeps_the_papers_posture_exactly():
    """The pitch stiffness is a fit parameter with the rest angles that keep the paper
    neck's passive posture (an exact reparametrisation): halved, the posture moves by
    < 1e-9 rad; without the rest angles it would sag by degrees (this fails if the rest
    angles are dropped on the way to the plant)."""
    from hn_drake.neck_rules import passive_posture_rad
    from hn_drake.scenario import Scenario

    k0 = PlantConfig().stiffness()
    neck = {"neck_k_lower_pitch": 0.5 * k0[1], "neck_k_upper_pitch": 0.5 * k0[3]}
    q0 = passive_posture_rad(PlantConfig())
    sc = Scenario.posture("muscle", duration=0.1, neck_record=neck_record(neck))
    assert sc.plant.stiffness()[1] == 0.5 * k0[1]
    assert np.max(np.abs(passive_posture_rad(sc.plant) - q0)) < 1e-9
    sagged = dataclasses.replace(sc.plant, q_rest_rad=PlantConfig().q_rest_rad)
    assert np.max(np.abs(passive_posture_rad(sagged) - q0)) > np.radians(2.0)
    spec = FitSpec(config="muscle", sets=["b8ec"], neck=True)
    assert {"neck_k_lower_pitch", "neck_k_upper_pitch", "neck_c_pitch"} <= set(spec.names)


def test_the_stopping_rule_stops_a_stalled_fit_and_says_why(tmp_path, monkeypatch):
    """A nearly flat objective stalls at once: the rule stops after ``stall_generations`` + 1
    generations, long before the budget, and best.json says why; an improving history
    goes on."""
    from hn_drake.analysis.human_fit import stall_reason

    assert stall_reason([5.0, 4.0, 3.0, 2.0], 2, 1e-3) is None  # still improving
    assert "stalled" in stall_reason([5.0, 2.0, 2.0, 1.9999], 2, 1e-3)
    assert stall_reason([2.0, 2.0], 0, 1e-3) is None  # the rule off

    def flat(args):  # varies by ~1e-5: above CMA-ES's tolfun (1e-11), below the rule's
        spec, params = args
        x = np.log10([params[n] for n in spec.names])
        return 1.0 + 1e-5 * float(np.sum(x ** 2)), "", {"spectral_radius": 0.5}

    monkeypatch.setattr(human_fit, "_objective", flat)
    spec = FitSpec(config="muscle", sets=["latec"])
    # a contracted search (0.01 decade < STALL_MAX_SPREAD_DECADES) that stalls: stopped
    res = FitRun(spec, tmp_path / "fit", budget=400, popsize=4, seed=2, sigma0=0.01,
                 stall_generations=3).run()
    assert res["stop"]["reason"].startswith("stalled")
    assert "largest standard deviation" in res["stop"]["reason"]
    assert res["evaluations"] == 1 + 4 * 4  # the defaults + 4 generations of 4
    # the same stall with the search still wide (0.3 decade): a plateau, it goes on
    res = FitRun(spec, tmp_path / "wide", budget=40, popsize=4, seed=2, sigma0=0.3,
                 stall_generations=3).run()
    assert res["stop"]["reason"] == "budget"


def test_a_resumed_fit_may_raise_its_budget_and_keeps_the_earlier_result(tmp_path,
                                                                        monkeypatch):
    import json

    monkeypatch.setattr(human_fit, "_objective", _cheap_objective)
    spec = FitSpec(config="muscle", sets=["latec"])
    first = FitRun(spec, tmp_path / "f", budget=8, popsize=4, seed=3).run()
    assert first["evaluations"] == 9 and first["stop"]["reason"] == "budget"
    more = FitRun(spec, tmp_path / "f", budget=16, popsize=4, seed=3).run(resume=True)
    assert more["evaluations"] == 17 and more["objective"] <= first["objective"]
    kept = json.loads((tmp_path / "f" / "best_at_9.json").read_text())
    assert kept["objective"] == first["objective"]
    # the same CMA-ES path as one 16-evaluation run (the budget is a cap, not a path)
    once = FitRun(spec, tmp_path / "g", budget=16, popsize=4, seed=3).run()
    assert once["objective"] == more["objective"]
    with pytest.raises(Exception, match="other settings"):
        FitRun(spec, tmp_path / "f", budget=16, popsize=6, seed=3).run(resume=True)


def _best(yaw_source=None, **kw) -> dict:
    """A minimal best.json of a neck fit (the keys ``fitted_record`` reads)."""
    b = {"config": "muscle", "sets": ["latec"], "algorithm": "CMA-ES", "seed": 1,
         "budget_evals": 10, "popsize": 4, "sigma0_decades": 0.3, "evaluations": 10,
         "wall_s": 1.0, "mode": "fast", "experiment": {}, "bounds": {}, "defaults": {},
         "objective": 1.0, "objective_defaults": 2.0, "fevals": {},
         "parameters": {"tx1": 5.0, "neck_k_upper_roll": 20.0}} | kw
    return b if yaw_source is None else b | {"yaw_source": yaw_source}


def test_a_shipped_record_has_the_yaw_its_fit_had():
    """A fit recorded before the yaw-source choice set its yaw by the roll ratio, and its
    record keeps that (shipping it today must not run it on another neck than it was
    fitted on); a new fit's record says passive_resonance; two fits of one record with
    different sources are refused."""
    from hn_drake.analysis.human_fit import fitted_record
    from hn_drake.errors import InputError
    from hn_drake.neck_rules import YAW_PASSIVE, YAW_RULE, yaw_inertia_kg_m2

    old = fitted_record("x", "muscle", [_best()])["neck"]
    assert old["stiffness_nm_per_rad"]["upper_yaw"] == pytest.approx(YAW_RULE.ratio * 20.0)
    new = fitted_record("x", "muscle", [_best("passive_resonance")])["neck"]
    k_yaw, _ = YAW_PASSIVE.joint(yaw_inertia_kg_m2(PlantConfig()))
    assert new["stiffness_nm_per_rad"]["upper_yaw"] == pytest.approx(k_yaw)
    with pytest.raises(InputError, match="yaw sources"):
        fitted_record("x", "muscle", [_best("passive_resonance"),
                                      _best(parameters={"neck_c_pitch": 0.3})])


def test_a_resume_refuses_a_checkpoint_fitted_with_another_yaw(tmp_path, monkeypatch):
    """The yaw source moves every neck fit's objective (measured: ``muscle``'s joint optimum
    0.376 with the roll ratio, 0.414 with the passive resonance): a checkpoint made with
    another, or before the choice (no "yaw_source"), is not resumed silently."""
    from hn_drake.analysis.human_fit import FitRun, FitSpec
    from hn_drake.errors import InputError

    spec = FitSpec(config="muscle", sets=["latec"], neck=True, evaluator="linear")
    run = FitRun(spec, tmp_path / "fit", budget=12, popsize=4)
    settings = run._settings()
    assert settings["yaw_source"] == "passive_resonance"
    saved = {k: v for k, v in settings.items() if k != "yaw_source"}  # before the choice
    (tmp_path / "fit").mkdir()
    from hn_drake.analysis.run_folder import RunFolder

    RunFolder(tmp_path / "fit").save({"es": None, "rows": 0, "wall_s": 0.0,
                                      "settings": saved})
    with pytest.raises(InputError, match="yaw"):
        run.run(resume=True)
