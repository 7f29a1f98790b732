"""Builds the closed loop of Fig. 1 as a Drake Diagram.

    trunk source --> plant (PD-driven T1) --> somatosensory --+
                           |-> vestibular ------------------+--> estimator --> MPC --+
                           |                                        ^  efference     |
                           +-> HiS integrator ---------------------------------+     |
                           estimate -> HoT integrator -------------------------+-> Adder -> plant

Only the blocks at the CNS tick (10 ms) are Python; everything evaluated at the
plant's 1 ms step (trunk source, selectors, adder, held torques) is C++.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    MatrixGain,
    PassThrough,
    TrajectorySource,
)

from hn_drake.estimator import SensoryConflictEstimator
from hn_drake.integrators import HeadInSpaceIntegrator, HeadOnTrunkIntegrator
from hn_drake.model import NeckModel, effective_gravity_T1, neck_params_from_plant
from hn_drake.mpc import MpcController
from hn_drake.plant import HeadNeckPlant, add_head_neck_plant, rpy_intrinsic_xyz
from hn_drake.scenario import Scenario
from hn_drake.sensors import Somatosensory, Vestibular

HEAD_STATE_NAMES = ("head_x", "head_y", "head_z", "head_roll", "head_pitch", "head_yaw",
                    "head_vx", "head_vy", "head_vz", "head_wx", "head_wy", "head_wz")


def head_kinematics(plant, plant_context) -> np.ndarray:
    """[p_WHcm (3, m); rpy_WH (3, rad, intrinsic x-y-z); v_WHcm_W (3, m/s); w_WH_W (3, rad/s)]
    of the head for the state already set in ``plant_context``."""
    head = plant.GetBodyByName("head")
    X_WH = plant.EvalBodyPoseInWorld(plant_context, head)
    V_WH = plant.EvalBodySpatialVelocityInWorld(plant_context, head)
    R = X_WH.rotation().matrix()
    p_HoHcm_W = R @ head.default_com()
    w = V_WH.rotational()
    v_cm = V_WH.translational() + np.cross(w, p_HoHcm_W)
    return np.concatenate([X_WH.translation() + p_HoHcm_W, rpy_intrinsic_xyz(R), v_cm, w])


class HeadKinematics(LeafSystem):
    """Head CG position/velocity and orientation in W.

    Input ports:
      plant_state: plant [q; v].
    Output ports:
      head_state: see ``head_kinematics`` (12; names HEAD_STATE_NAMES).
    """

    def __init__(self, plant):
        super().__init__()
        self._plant = plant
        self._pc = plant.CreateDefaultContext()
        self._in = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self.DeclareVectorOutputPort("head_state", 12, self._Calc)

    def _Calc(self, context, output):
        self._plant.SetPositionsAndVelocities(self._pc, self._in.Eval(context))
        output.SetFromVector(head_kinematics(self._plant, self._pc))


@dataclass
class HeadNeckSystem:
    """What ``AddHeadNeck`` added: the systems and named output ports."""

    hn: HeadNeckPlant
    model: NeckModel
    controller: MpcController | None
    estimator: SensoryConflictEstimator
    integrators: list
    ports: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)

    @property
    def plant(self):
        return self.hn.plant


def _selector(builder, matrix: np.ndarray, name: str):
    gain = builder.AddSystem(MatrixGain(np.asarray(matrix, float)))
    gain.set_name(name)
    return gain


def AddHeadNeck(builder: DiagramBuilder, scenario: Scenario, *, include_controller: bool = True,
                include_trunk_source: bool = True) -> HeadNeckSystem:
    """Adds plant, trunk-motion source, sensors, estimator, MPC and integrators.

    include_controller=False leaves the MPC out and exposes its torque input as
    ``inputs["tau_controller"]`` (5, N m); include_trunk_source=False exposes
    ``inputs["trunk_state"]`` (18: T1 [q; v; a]) instead of the scenario's motion.
    """
    ctrl_cfg = scenario.controller
    hn = add_head_neck_plant(builder, scenario.plant)
    plant = hn.plant
    model = NeckModel(neck_params_from_plant(scenario.plant))
    x0_neck = np.concatenate([scenario.plant.q_initial_rad, np.zeros(5)])
    ports, inputs = {}, {}

    # Trunk hub: [q (6); v (6); a (6)] of T1 in the trunk-driver coordinates.
    trunk_hub = builder.AddSystem(PassThrough(18))
    trunk_hub.set_name("trunk_state")
    if include_trunk_source:
        src = builder.AddSystem(TrajectorySource(scenario.trunk.trajectory(), 2))
        src.set_name("trunk_motion")
        builder.Connect(src.get_output_port(), trunk_hub.get_input_port())
    else:
        inputs["trunk_state"] = trunk_hub.get_input_port()
    ports["trunk_state"] = trunk_hub.get_output_port()
    if hn.trunk_joints:
        desired = _selector(builder, hn.desired_state_from_trunk(), "trunk_desired_state")
        if include_trunk_source:
            # SAP's PD drives q_{n+1} to the desired value sampled at t_n: feed it the
            # trajectory one step ahead so that T1 is on the trajectory at every step.
            ahead = scenario.trunk.trajectory().Clone()
            ahead.shiftRight(-scenario.plant.time_step_s)
            lead = builder.AddSystem(TrajectorySource(ahead, 2))
            lead.set_name("trunk_motion_one_step_ahead")
            builder.Connect(lead.get_output_port(), desired.get_input_port())
        else:
            builder.Connect(trunk_hub.get_output_port(), desired.get_input_port())
        builder.Connect(desired.get_output_port(),
                        plant.get_desired_state_input_port(
                            plant.GetModelInstanceByName("trunk_driver")))

    state = plant.get_state_output_port()
    ports["plant_state"] = state
    neck_sel = _selector(builder, hn.neck_state_selector(), "neck_state")
    builder.Connect(state, neck_sel.get_input_port())
    ports["neck_state"] = neck_sel.get_output_port()
    head = builder.AddSystem(HeadKinematics(plant))
    builder.Connect(state, head.get_input_port())
    ports["head_state"] = head.get_output_port()

    # Sensors and the internal model.
    soma = builder.AddSystem(Somatosensory(scenario.sensors, x0_neck))
    builder.Connect(neck_sel.get_output_port(), soma.get_neck_state_input_port())
    estimator = builder.AddSystem(SensoryConflictEstimator(
        model, scenario.sensors, x0_neck, g0_T1=_initial_gravity_T1(scenario)))
    vest = builder.AddSystem(Vestibular(plant, scenario.sensors,
                                        estimator.initial_specific_force_H))
    builder.Connect(state, vest.get_plant_state_input_port())
    builder.Connect(plant.get_generalized_acceleration_output_port(),
                    vest.get_generalized_acceleration_input_port())
    builder.Connect(soma.get_sensed_state_output_port(), estimator.GetInputPort("sensed_state"))
    builder.Connect(vest.get_vestibular_output_port(), estimator.GetInputPort("vestibular"))
    builder.Connect(trunk_hub.get_output_port(), estimator.GetInputPort("trunk_state"))
    ports["sensed_state"] = soma.get_sensed_state_output_port()
    ports["vestibular"] = vest.get_vestibular_output_port()
    ports["estimated_state"] = estimator.get_estimated_state_output_port()
    ports["conflict"] = estimator.get_conflict_output_port()

    # Torque sum: controller + integrators + constant disturbance.
    terms = []
    controller = None
    if ctrl_cfg.mpc and include_controller:
        cfg = scenario.mpc_config()
        controller = builder.AddSystem(
            MpcController(model, cfg, hn.neck_q_lower, hn.neck_q_upper))
        controller.set_name("mpc")
        builder.Connect(estimator.get_estimated_state_output_port(),
                        controller.get_estimated_state_input_port())
        builder.Connect(trunk_hub.get_output_port(), controller.get_trunk_state_input_port())
        terms.append(controller.get_tau_output_port())
        ports["tau_mpc"] = controller.get_tau_output_port()
    elif ctrl_cfg.mpc:
        ext = builder.AddSystem(PassThrough(5))
        ext.set_name("tau_controller")
        inputs["tau_controller"] = ext.get_input_port()
        terms.append(ext.get_output_port())
    integ = ctrl_cfg.integrators
    integ.validate()
    integrators = []
    if integ.hot_levels:
        hot = builder.AddSystem(HeadOnTrunkIntegrator(
            integ.hot_levels, integ.hot_gain, scenario.plant.q_initial_rad, integ.tick_s,
            integ.offset_s))
        builder.Connect(estimator.get_estimated_state_output_port(), hot.get_input_port())
        terms.append(hot.get_output_port())
        integrators.append(hot)
    if integ.his_levels:
        rpy_ref = head_kinematics(plant, _initial_plant_context(hn, scenario))[3:6]
        his = builder.AddSystem(HeadInSpaceIntegrator(
            plant, integ.his_levels, integ.his_gain, rpy_ref, integ.tick_s, integ.offset_s))
        builder.Connect(state, his.get_input_port())
        terms.append(his.get_output_port())
        integrators.append(his)
    if scenario.tau_disturbance_nm is not None:
        dist = builder.AddSystem(ConstantVectorSource(np.asarray(scenario.tau_disturbance_nm)))
        terms.append(dist.get_output_port())
    if not terms:
        terms.append(builder.AddSystem(ConstantVectorSource(np.zeros(5))).get_output_port())
    adder = builder.AddSystem(Adder(len(terms), 5))
    adder.set_name("tau_active")
    for i, p in enumerate(terms):
        builder.Connect(p, adder.get_input_port(i))
    builder.Connect(adder.get_output_port(),
                    plant.get_actuation_input_port(plant.GetModelInstanceByName("head_neck")))
    builder.Connect(adder.get_output_port(), estimator.GetInputPort("efference_tau"))
    ports["tau_active"] = adder.get_output_port()
    return HeadNeckSystem(hn=hn, model=model, controller=controller, estimator=estimator,
                          integrators=integrators, ports=ports, inputs=inputs)


def _initial_gravity_T1(scenario: Scenario) -> np.ndarray:
    return effective_gravity_T1(scenario.trunk.sample(np.array([0.0]))[0], "none",
                                scenario.plant.gravity_W)


def _initial_plant_context(hn: HeadNeckPlant, scenario: Scenario):
    ctx = hn.plant.CreateDefaultContext()
    set_initial_plant_state(hn, scenario, ctx)
    return ctx


def set_initial_plant_state(hn: HeadNeckPlant, scenario: Scenario, plant_context) -> None:
    """Neck at the initial posture and at rest; T1 on its trajectory at t = 0."""
    trunk0 = scenario.trunk.sample(np.array([0.0]))[0]
    x = hn.default_state(trunk_q=trunk0[:6], trunk_v=trunk0[6:12])
    hn.plant.SetPositionsAndVelocities(plant_context, x)
