"""GA tuning (pool, Dask, kill/resume) and random-forest importance."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from hn_drake import tune_lateral
from hn_drake.analysis.metrics import FEVAL_NAMES, fevals
from hn_drake.analysis.reference import load_reference
from hn_drake.analysis.tuning import (
    TuningRun,
    TuningSpec,
    WeightTuningProblem,
    evaluate_weights,
    process_pool_mapper,
)
from hn_drake.analysis.twin import make_synthetic_twin
from hn_drake.importance import TABLE2_ORDER, feature_importance
from hn_drake.mpc import PAPER_WEIGHTS, WEIGHT_NAMES
from hn_drake.perturbation import MultisineSpec
from hn_drake.scenario import Scenario
from hn_drake.simulate import simulate

TINY_SPEC = MultisineSpec(f_min_hz=1.0, f_max_hz=8.0, num_lines=8, period_s=1.0, rms=0.35)
DURATION = 3.0


@pytest.fixture(scope="module")
def tiny_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tinyref")
    make_synthetic_twin(duration=DURATION, mode="fast", spec=TINY_SPEC).save(folder)
    return folder


def _spec(ref):
    return TuningSpec(references={"lateral": str(ref)}, duration=DURATION)


def test_problem_objectives_equal_the_metrics(tiny_reference):
    spec = _spec(tiny_reference)
    values, err = evaluate_weights(dict(PAPER_WEIGHTS), spec)
    assert err == ""
    ref = load_reference(tiny_reference)
    trunk, lines, period = ref.trunk_motion(DURATION)
    res = simulate(Scenario(name="lateral", trunk=trunk, duration=DURATION,
                            weights=dict(PAPER_WEIGHTS)))
    direct = fevals(res.signals, ref, lines, period)
    np.testing.assert_allclose(values, [direct[n] for n in FEVAL_NAMES], rtol=1e-12)
    problem = WeightTuningProblem(spec)
    F, errors = problem.evaluate_population(spec.encode(PAPER_WEIGHTS)[None])
    # Through the log10 encoding the weights change by ~1e-14 relative, which moves
    # the closed loop (300 sequential QPs) at the 1e-9 level.
    np.testing.assert_allclose(F[0], values, rtol=1e-6)
    assert errors == [""]


def test_bad_bounds_and_names_are_refused(tiny_reference):
    with pytest.raises(ValueError, match="unknown weight name"):
        TuningSpec(references={"lateral": str(tiny_reference)}, bounds={"tq1": (1, 2)})
    with pytest.raises(ValueError, match="lower < upper"):
        TuningSpec(references={"lateral": str(tiny_reference)}, bounds={"tx1": (5, 2)})
    with pytest.raises(ValueError, match="log-scale"):
        TuningSpec(references={"lateral": str(tiny_reference)}, bounds={"tx1": (0, 2)})
    with pytest.raises(ValueError, match="unknown tuning scenario"):
        TuningSpec(references={"sideways": str(tiny_reference)})
    assert tune_lateral.main(["--bounds", "tx1=3", "--out", "/tmp/x"]) == 2


def test_tiny_tuning_through_process_pool(tiny_reference, tmp_path):
    run = TuningRun(_spec(tiny_reference), tmp_path, pop_size=4, n_gen=2, seed=3)
    mapper = process_pool_mapper(2)
    try:
        algo = run.run(mapper)
    finally:
        mapper.close()
    archive = pd.read_csv(tmp_path / "archive.csv", keep_default_na=False)
    assert len(archive) == 8 and archive["ok"].all()
    assert set(WEIGHT_NAMES) <= set(archive.columns)
    assert len(algo.opt) >= 1


def test_tiny_tuning_through_local_dask_cluster(tiny_reference, tmp_path):
    from distributed import LocalCluster

    from hn_drake.analysis.tuning import dask_mapper

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        mapper = dask_mapper(cluster.scheduler_address)
        try:
            run = TuningRun(_spec(tiny_reference), tmp_path, pop_size=4, n_gen=1, seed=3)
            run.run(mapper)
        finally:
            mapper.close()
    archive = pd.read_csv(tmp_path / "archive.csv", keep_default_na=False)
    assert len(archive) == 4 and archive["ok"].all()


def test_killed_run_resumes_to_the_uninterrupted_result(tiny_reference, tmp_path):
    args = ["--reference", str(tiny_reference), "--duration", str(DURATION), "--pop-size", "4",
            "--generations", "3", "--workers", "1", "--seed", "5"]
    assert tune_lateral.main([*args, "--out", str(tmp_path / "full")]) == 0
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "hn_drake.tune_lateral", *args,
                             "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    try:
        while time.time() < deadline:  # kill once the first generation is checkpointed
            if (out / "checkpoint.pkl").exists():
                break
            time.sleep(0.2)
        time.sleep(1.0)  # ... and in the middle of the second generation
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert (out / "checkpoint.pkl").exists()
    assert not (out / "pareto.csv").exists()  # it really died before finishing
    assert tune_lateral.main([*args, "--out", str(out), "--resume"]) == 0
    full = pd.read_csv(tmp_path / "full" / "pareto.csv")
    resumed = pd.read_csv(out / "pareto.csv")
    pd.testing.assert_frame_equal(full, resumed)
    a = pd.read_csv(tmp_path / "full" / "archive.csv", keep_default_na=False)
    b = pd.read_csv(out / "archive.csv", keep_default_na=False)
    pd.testing.assert_frame_equal(a, b)


def test_importance_ranks_the_two_weights_that_matter():
    rng = np.random.default_rng(0)
    n = 300
    W = 10 ** rng.uniform(0, 2, (n, 10))
    df = pd.DataFrame(W, columns=WEIGHT_NAMES)
    lw = np.log10(df)
    df["roll"] = 3 * lw["wx1"] - 2 * lw["ty1"] ** 2 + 0.01 * rng.normal(size=n)
    table = feature_importance(df, objectives=["roll"], n_estimators=200)
    top2 = table.loc["roll", list(TABLE2_ORDER)].sort_values(ascending=False).index[:2]
    assert set(top2) == {"wx1", "ty1"}
    assert table.loc["roll", "oob_r2"] > 0.9


def test_fixed_weights_leave_the_search(tiny_reference):
    spec = TuningSpec(references={"lateral": str(tiny_reference)}, fixed={"ty1": 78.92})
    assert "ty1" not in spec.free_names and len(spec.free_names) == 9
    w = spec.decode(spec.encode(PAPER_WEIGHTS))
    assert w["ty1"] == 78.92 and w["tx1"] == pytest.approx(PAPER_WEIGHTS["tx1"])
    assert WeightTuningProblem(spec).n_var == 9
    with pytest.raises(ValueError, match="unknown weight name"):
        TuningSpec(references={"lateral": str(tiny_reference)}, fixed={"tyy": 1.0})


def test_mpc_optimum_is_blind_to_the_weights_scale():
    # Why one weight is fixed in the twin experiment: scaling all ten weights by 7
    # leaves the closed loop unchanged (up to solver tolerance).
    spec = MultisineSpec(f_min_hz=1.0, f_max_hz=8.0, num_lines=8, period_s=1.0, rms=0.35)
    a = simulate(Scenario.lateral(duration=1.0, spec=spec)).signals
    b = simulate(Scenario.lateral(duration=1.0, spec=spec,
                                  weights={k: 7 * v for k, v in PAPER_WEIGHTS.items()})).signals
    assert np.max(np.abs(a["head_roll"] - b["head_roll"])) < 1e-6 * np.ptp(a["head_roll"]) + 1e-9


def test_reduced_twin_experiment_recovers_a_known_weight(tmp_path):
    # Noise-free twin with the paper's W; one free weight (wx1, the most influential on
    # head roll), the others fixed at their generating values; bounds a factor 2 around.
    ref = tmp_path / "twin"
    short = MultisineSpec(f_min_hz=2.0, f_max_hz=8.0, num_lines=7, period_s=0.5, rms=0.35)
    make_synthetic_twin(duration=1.5, mode="fast", spec=short, noise_fraction=0.0).save(ref)
    fixed = {k: v for k, v in PAPER_WEIGHTS.items() if k != "wx1"}
    spec = TuningSpec(references={"lateral": str(ref)}, duration=1.5, fixed=fixed,
                      bounds={"wx1": (35.0, 140.0)})
    algo = TuningRun(spec, tmp_path / "run", pop_size=8, n_gen=6, seed=2).run()
    from hn_drake.analysis.tuning import write_results

    best = write_results(algo, spec, tmp_path / "run")
    assert best["weights"]["wx1"] == pytest.approx(PAPER_WEIGHTS["wx1"], rel=0.10)
