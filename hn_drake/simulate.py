"""Runs a Scenario's diagram, logs at 10 ms and returns tidy signals."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from hn_drake.diagram import (
    HEAD_STATE_NAMES,
    AddHeadNeck,
    head_kinematics,
    set_initial_plant_state,
)
from hn_drake.estimator import CONFLICT_NAMES
from hn_drake.plant import NECK_JOINTS, TRUNK_COORDS
from hn_drake.scenario import Scenario

LOG_PERIOD_S = 0.01


@dataclass
class SimulationResult:
    """Output of ``simulate``.

    signals: one row per 10 ms sample, SI units, world frame W (x anterior, y left,
      z up), angles in rad (columns: DESIGN.md A3, plus conflict_* columns).
    rtf: wall-clock seconds / simulated seconds of the closed loop (building the
      diagram excluded).
    solver_stats: MPC solves, failures, non-converged solves, median/p95 ms.
    """

    scenario: Scenario
    signals: pd.DataFrame
    rtf: float
    wall_s: float
    solver_stats: dict = field(default_factory=dict)
    #: problems worth a user's attention (e.g. a joint beyond its SDF limit while the
    #: plant did not enforce limits); empty when none.
    warnings: list = field(default_factory=list)


def build(scenario: Scenario, meshcat=None):
    """The diagram, its HeadNeckSystem and loggers (not yet simulated)."""
    builder = DiagramBuilder()
    hns = AddHeadNeck(builder, scenario)
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        MeshcatVisualizer.AddToBuilder(builder, hns.hn.scene_graph, meshcat)
    logs = {
        "state": LogVectorOutput(hns.ports["plant_state"], builder, LOG_PERIOD_S),
        "tau": LogVectorOutput(hns.ports["tau_active"], builder, LOG_PERIOD_S),
        "conflict": LogVectorOutput(hns.ports["conflict"], builder, LOG_PERIOD_S),
        "trunk": LogVectorOutput(hns.ports["trunk_state"], builder, LOG_PERIOD_S),
    }
    diagram = builder.Build()
    return diagram, hns, logs


def simulate(scenario: Scenario, progress: Callable[[float, float], None] | None = None,
             meshcat=None, chunk_s: float = 1.0) -> SimulationResult:
    """Simulates ``scenario``; ``progress(t_sim, rtf_so_far)`` is called every chunk_s."""
    diagram, hns, logs = build(scenario, meshcat)
    context = diagram.CreateDefaultContext()
    set_initial_plant_state(hns.hn, scenario, hns.plant.GetMyMutableContextFromRoot(context))
    sim = Simulator(diagram, context)
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    sim.Initialize()
    wall = 0.0
    t = 0.0
    while t < scenario.duration - 1e-12:
        t = min(t + chunk_s, scenario.duration)
        t0 = time.perf_counter()
        sim.AdvanceTo(t)
        wall += time.perf_counter() - t0
        if progress is not None:
            progress(t, wall / t)
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    signals = _signals(scenario, hns, {k: v.FindLog(context) for k, v in logs.items()})
    stats = hns.controller.stats.summary() if hns.controller is not None else {
        "solves": 0, "failures": 0, "not_converged": 0}
    warnings = []
    q = signals[[f"q_{j}" for j in NECK_JOINTS]].to_numpy()
    lo, hi = hns.hn.neck_q_lower, hns.hn.neck_q_upper
    beyond = [j for i, j in enumerate(NECK_JOINTS)
              if np.any(q[:, i] < lo[i]) or np.any(q[:, i] > hi[i])]
    if beyond:
        how = "enforced" if scenario.plant.joint_limits else "NOT enforced (joint_limits=False)"
        warnings.append(f"joint(s) {beyond} left their SDF limits; limits {how}")
    return SimulationResult(scenario=scenario, signals=signals, rtf=wall / scenario.duration,
                            wall_s=wall, solver_stats=stats, warnings=warnings)


def _signals(scenario: Scenario, hns, logs) -> pd.DataFrame:
    plant = hns.plant
    hn = hns.hn
    t = logs["state"].sample_times()
    X = logs["state"].data().T
    nq = plant.num_positions()
    pc = plant.CreateDefaultContext()
    head = np.empty((len(t), 12))
    w_T1 = np.zeros((len(t), 3))
    t1 = plant.GetBodyByName("t1")
    for i, x in enumerate(X):
        plant.SetPositionsAndVelocities(pc, x)
        head[i] = head_kinematics(plant, pc)
        w_T1[i] = plant.EvalBodySpatialVelocityInWorld(pc, t1).rotational()
    cols: dict[str, np.ndarray] = {"t": t}
    trunk_log = logs["trunk"].data().T
    moved = set(scenario.trunk.moved)
    for i, c in enumerate(TRUNK_COORDS):
        q_c = v_c = np.zeros(len(t))
        if i in hn.trunk_coord_index:
            k = int(np.flatnonzero(hn.trunk_coord_index == i)[0])
            q_c = X[:, hn.trunk_q_index[k]]
            v_c = X[:, nq + hn.trunk_v_index[k]]
        a_c = trunk_log[:, 12 + i]
        if c in ("y", "roll") or c in moved:
            if c in ("x", "y", "z"):
                cols[f"t1_{c}"], cols[f"t1_v{c}"], cols[f"t1_a{c}"] = q_c, v_c, a_c
            else:
                cols[f"t1_{c}"] = q_c
    cols["t1_wx"] = w_T1[:, 0]
    if "pitch" in moved:
        cols["t1_wy"] = w_T1[:, 1]
    if "yaw" in moved:
        cols["t1_wz"] = w_T1[:, 2]
    cols.update({n: head[:, i] for i, n in enumerate(HEAD_STATE_NAMES)})
    tau = logs["tau"].data().T
    cols.update({f"q_{j}": X[:, hn.neck_q_index[i]] for i, j in enumerate(NECK_JOINTS)})
    cols.update({f"v_{j}": X[:, nq + hn.neck_v_index[i]] for i, j in enumerate(NECK_JOINTS)})
    cols.update({f"tau_{j}": tau[:, i] for i, j in enumerate(NECK_JOINTS)})
    conf = logs["conflict"].data().T
    cols.update({n: conf[:, i] for i, n in enumerate(CONFLICT_NAMES)})
    return pd.DataFrame(cols)
