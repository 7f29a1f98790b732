"""The polish of a finished fit (``hn_drake.analysis.polish``): never worse than the
CMA-ES best, the CMA-ES record kept, a second polish a no-op, a time-domain fit refused."""

import json

import numpy as np
import pytest

from hn_drake.analysis.human_fit import FitRun, FitSpec
from hn_drake.analysis.polish import polish_fit
from hn_drake.errors import InputError


def test_a_polished_fit_is_never_worse_and_keeps_the_cma_record(tmp_path):
    out = tmp_path / "fit"
    FitRun(FitSpec(config="muscle", sets=["latec"]), out, budget=3, popsize=2).run()
    cma_best = json.loads((out / "best.json").read_text())
    assert cma_best["evaluator"] == "linear"
    rec = polish_fit(out, max_iter=2)
    best = json.loads((out / "best.json").read_text())
    assert rec["objective"] <= rec["start_objective"] == cma_best["objective"]
    assert best["objective"] == pytest.approx(min(rec["objective"], cma_best["objective"]))
    assert best["polish"]["iterations"] <= 2
    if rec["objective"] < cma_best["objective"]:  # improved: the CMA-ES record kept
        assert json.loads((out / "best_cma.json").read_text()) == cma_best
        assert "time_domain_check" in best and best["parameters"] != cma_best["parameters"]
    assert polish_fit(out, max_iter=2) == best["polish"]  # done once
    # muscle's linear objective is reproducible whatever ran before: the fine step
    assert rec["evaluator_noise_rtol"] <= 1e-6 and "0.0001 decade" in rec["method"]
    again = polish_fit(out, max_iter=1, again=True)
    assert again["previous"]["objective"] == rec["objective"]
    if (out / "best_cma.json").exists():
        assert json.loads((out / "best_cma.json").read_text()) == cma_best


def test_the_residuals_squared_norm_is_the_objective():
    from hn_drake.analysis.human import load_point_set
    from hn_drake.analysis.human_fit import evaluate, objective_residuals, scalar_objective

    err = evaluate("muscle", None, [load_point_set("latec"), load_point_set("b8ec")],
                   evaluator="linear")["errors"]
    r = objective_residuals(err)
    assert r.size == 2 * 5 + 2 * 2 * 6  # LatEC 5 roll points, B8EC 6 x 2 fitted signals
    assert float(r @ r) == pytest.approx(scalar_objective(err), rel=1e-12)


def test_the_lbfgsb_polish_is_kept_as_an_option(tmp_path):
    out = tmp_path / "fit"
    FitRun(FitSpec(config="muscle", sets=["latec"]), out, budget=2, popsize=2).run()
    rec = polish_fit(out, max_iter=1, method="lbfgsb")
    assert rec["method"].startswith("L-BFGS-B") and rec["objective"] <= rec["start_objective"]
    with pytest.raises(InputError, match="polish method"):
        polish_fit(out, method="newton")


def test_the_polish_needs_a_finished_linear_fit(tmp_path):
    with pytest.raises(InputError, match="no best.json"):
        polish_fit(tmp_path)
    (tmp_path / "best.json").write_text(json.dumps({"evaluator": "time"}))
    with pytest.raises(InputError, match="needs the linear"):
        polish_fit(tmp_path)


def _two_tiny_fits(tmp_path) -> list:
    """Two 2-evaluation LatEC fits of ``muscle`` (seeds 1, 2) in tmp_path/muscle_s<seed>."""
    dirs = []
    for seed in (1, 2):
        d = tmp_path / f"muscle_s{seed}"
        FitRun(FitSpec(config="muscle", sets=["latec"]), d, budget=2, popsize=2,
               seed=seed).run()
        dirs.append(d)
    return dirs


def test_only_a_fit_that_runs_the_standard_experiments_is_shipped(tmp_path, monkeypatch):
    """ship_best passes over a seed whose drive leaves the joint limits, ships the next
    one with the reason in its record, and writes nothing where no seed passes."""
    import hn_drake.analysis.shipping as hf
    import hn_drake.analysis.standard_experiments as se

    dirs = _two_tiny_fits(tmp_path)
    best_first = min(dirs, key=lambda d: json.loads((d / "best.json").read_text())[
        "objective"])
    monkeypatch.setattr(hf, "identifiability_record", lambda record: {"stub": True})

    def fake(name, duration_s=60.0, stop_at_first_failure=False, bad=(best_first.name,)):
        fails = any(name.endswith(b) for b in bad)
        return [{"experiment": "lateral", "bounded": True, "warnings": ""},
                {"experiment": "stop_and_go", "bounded": not fails,
                 "warnings": "joint(s) ['upper_pitch'] left their SDF limits" * fails}]

    monkeypatch.setattr(se, "standard_experiments", fake)
    out = tmp_path / "fitted"
    data = hf.ship_best("muscle_human", dirs, out=out)
    other = next(d for d in dirs if d != best_first)
    assert data["provenance"]["fits"][0]["seed"] == int(other.name[-1])
    checks = data["provenance"]["standard_experiments"]
    assert checks["rejected_seeds"][0]["folder"] == best_first.name
    assert "upper_pitch" in checks["rejected_seeds"][0]["warnings"]
    assert json.loads((out / "muscle_human.json").read_text()) == data

    def all_fail(name, duration_s=60.0, stop_at_first_failure=False):
        return [{"experiment": "posture", "bounded": False, "warnings": "left"}]

    monkeypatch.setattr(se, "standard_experiments", all_fail)
    none = hf.ship_best("muscle_human", dirs, out=tmp_path / "none")
    assert none["shipped"] is False and len(none["rejected_seeds"]) == 2
    assert not (tmp_path / "none").exists()


def test_a_candidate_is_selected_within_a_tighter_drive_bound(tmp_path, monkeypatch):
    """``select_within_drives``: the best archive candidate whose recorded drive room
    ratio is within the bound (not the fit's best, which is outside it), its own
    objective and a new time-domain check; no candidate within: one clear error; an
    existing output folder is never written over."""
    import json

    import pandas as pd

    import hn_drake.analysis.human_fit as hf
    from hn_drake.analysis.shipping import select_within_drives
    from hn_drake.errors import InputError

    fit = tmp_path / "fit"
    fit.mkdir()
    names = ["wx1", "tx1"]
    (fit / "best.json").write_text(json.dumps({
        "config": "muscle", "sets": ["latec"], "parameters": {"wx1": 1.0, "tx1": 1.0},
        "objective": 0.5, "fevals": {}, "polish": {"objective": 0.49}}))
    rows = [(0, 0.5, 1.9, 1), (1, 0.7, 1.05, 1), (2, 0.6, 1.3, 1), (3, 0.1, 0.5, 0)]
    pd.DataFrame([{"eval": e, "wx1": 2.0 + e, "tx1": 3.0, "objective": J, "ok": ok,
                   "fevals": json.dumps({"drive_room_ratio": r}), "error": ""}
                  for e, J, r, ok in rows]).to_csv(fit / "archive.csv", index=False)
    monkeypatch.setattr(hf, "time_domain_check", lambda spec, p: {"objective": 0.71})
    sel = select_within_drives(fit, 1.1, tmp_path / "sel")
    assert sel["parameters"] == {"wx1": 3.0, "tx1": 3.0} and sel["objective"] == 0.7
    assert sel["selection"]["drive_room_ratio"] == 1.05 and "polish" not in sel
    assert json.loads((tmp_path / "sel" / "best.json").read_text())["objective"] == 0.7
    assert list(sel["parameters"]) == names
    with pytest.raises(InputError, match="no candidate"):
        select_within_drives(fit, 0.9, tmp_path / "none")
    with pytest.raises(FileExistsError):
        select_within_drives(fit, 1.1, tmp_path / "sel")


def test_where_no_seed_passes_a_tighter_drive_bound_is_shipped(tmp_path, monkeypatch):
    """``ship_within_drives``: every seed's best fails a drive in the (faked) simulation;
    the archives' best candidates under the next bound pass and are shipped, the record
    saying which bound and what was passed over; where nothing passes, nothing is written
    and the steps are said."""
    import hn_drake.analysis.human_fit as hfit
    import hn_drake.analysis.shipping as hf
    import hn_drake.analysis.standard_experiments as se

    dirs = _two_tiny_fits(tmp_path)
    monkeypatch.setattr(hf, "identifiability_record", lambda record: {"stub": True})
    monkeypatch.setattr(hfit, "time_domain_check", lambda spec, p: {"objective": 1.0})

    def fake(name, duration_s=60.0, stop_at_first_failure=False):
        ok = "_room" in name  # a seed's own best fails, a selection passes
        return [{"experiment": "stop_and_go", "bounded": ok,
                 "warnings": "" if ok else "joint(s) ['upper_pitch'] left their SDF limits"}]

    monkeypatch.setattr(se, "standard_experiments", fake)
    data = hf.ship_within_drives("muscle_human", dirs, [10.0], out=tmp_path / "fitted")
    steps = data["provenance"]["drive_selection"]["steps"]
    assert [s["bound"] for s in steps] == ["each fit's own", 10.0]
    assert len(steps[0]["rejected"]) == 2 and steps[1]["rejected"] == []
    assert (tmp_path / "muscle_s1_room10" / "best.json").is_file()
    # a seed's own best passes: shipped as it is, no selection claimed in its record
    monkeypatch.setattr(se, "standard_experiments", lambda *a, **k: [
        {"experiment": "stop_and_go", "bounded": True, "warnings": ""}])
    direct = hf.ship_within_drives("muscle_human", dirs, [10.0], out=tmp_path / "direct")
    assert "drive_selection" not in direct["provenance"]
    assert "drive_selection" not in json.loads(
        (tmp_path / "direct" / "muscle_human.json").read_text())["provenance"]
    monkeypatch.setattr(se, "standard_experiments", lambda *a, **k: [
        {"experiment": "posture", "bounded": False, "warnings": "left"}])
    none = hf.ship_within_drives("muscle_human", dirs, [10.0], out=tmp_path / "none")
    assert none["shipped"] is False and len(none["steps"]) == 2
    assert not (tmp_path / "none").exists()


def test_the_polish_meets_the_drive_bound_as_a_smooth_penalty_inside_the_hard_one():
    """The least-squares polish's drive residual is nil up to the bound less its margin
    and rises linearly beyond (a wall would stop the trust region, round 9's ``pid``
    seeds 2 and 3); its optimum's excess, slope / (2 x weight), stays inside the margin
    for a slope up to 100 objective units per unit ratio, so the hard check passes it."""
    from hn_drake.analysis.polish import (
        DRIVE_PENALTY_MARGIN,
        DRIVE_PENALTY_WEIGHT,
        drive_penalty,
    )

    bound = 1.25
    assert drive_penalty(None, bound) == 0.0
    assert drive_penalty(bound - 2 * DRIVE_PENALTY_MARGIN, bound) == 0.0
    beyond = drive_penalty(bound, bound)
    assert beyond ** 2 == pytest.approx(DRIVE_PENALTY_WEIGHT * DRIVE_PENALTY_MARGIN ** 2)
    assert drive_penalty(bound + 0.1, bound) > beyond
    # a 1-D model: objective falling with slope s as the ratio rises, plus the penalty
    for s in (1.0, 10.0, 100.0):
        ratio = np.linspace(bound - 0.05, bound + 0.05, 200001)
        total = -s * ratio + np.array([drive_penalty(r, bound) ** 2 for r in ratio])
        assert ratio[np.argmin(total)] <= bound + 1e-9, s
