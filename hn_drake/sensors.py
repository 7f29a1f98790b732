"""Sensory systems (eyes closed): somatosensory (neck proprioception) and vestibular.

All sensors sample at the CNS tick (10 ms, the MPC period).  Filters are
discretised with the bilinear (Tustin) map so that each keeps its direct
feedthrough and adds no sample of delay.

Sources:
- Semicircular canals: high-pass (cupula) tau_c/(tau_c s + 1) * s, tau_c = 5.7 s
  (Merfeld/Newman observer; 4-7 s in common models, see shared/LITERATURE.md).
- Otoliths: H(s) = (tau_n s + 1) / ((0.5 s + 1)(0.016 s + 1)), tau_n = 1 s, the
  TU Delft motion-perception course model normalised to unit DC gain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem
from scipy.signal import cont2discrete, tf2ss

CANAL_TIME_CONSTANT_S = 5.7
OTOLITH_TAU_N_S = 1.0


@dataclass
class SensorConfig:
    """Sensor options (defaults: ideal proprioception, eyes closed)."""

    tick_s: float = 0.01
    soma_delay_ticks: int = 0
    soma_noise_std: float = 0.0  # rad and rad/s, white per tick
    vestibular_noise_std: float = 0.0  # rad/s and m/s^2
    canal_time_constant_s: float = CANAL_TIME_CONSTANT_S
    otolith_tau_n_s: float = OTOLITH_TAU_N_S
    vision: bool = False
    seed: int = 0

    def validate(self) -> None:
        if self.vision:
            raise ValueError(
                "vision=True: a visual channel is not modelled in hn_drake; the lab's "
                "experiments are eyes closed (use vision=False)"
            )
        if self.soma_delay_ticks < 0 or self.soma_noise_std < 0 or self.vestibular_noise_std < 0:
            raise ValueError("sensor delay and noise levels must be >= 0")
        if self.canal_time_constant_s <= 0 or self.otolith_tau_n_s <= 0:
            raise ValueError("sensor time constants must be > 0")


class DiscreteFilterBank:
    """The same SISO transfer function on ``channels`` parallel channels.

    State z (n_states * channels); y = C z + D u; z+ = A z + B u (Tustin, period dt).
    """

    def __init__(self, num, den, dt: float, channels: int = 3):
        A, B, C, D, _ = cont2discrete(tf2ss(num, den), dt, method="bilinear")
        self.A, self.B, self.C, self.D = A, B[:, 0], C[0], float(D[0, 0])
        self.n = A.shape[0]
        self.channels = channels

    @property
    def size(self) -> int:
        return self.n * self.channels

    def steady_state(self, u: np.ndarray) -> np.ndarray:
        z = np.linalg.solve(np.eye(self.n) - self.A, np.outer(self.B, u))  # (n, ch)
        return z.T.ravel()

    def output(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        Z = z.reshape(self.channels, self.n)
        return Z @ self.C + self.D * u

    def update(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        Z = z.reshape(self.channels, self.n)
        return (Z @ self.A.T + np.outer(u, self.B)).ravel()


def canal_filter(config: SensorConfig) -> DiscreteFilterBank:
    tc = config.canal_time_constant_s
    return DiscreteFilterBank([tc, 0.0], [tc, 1.0], config.tick_s)


def otolith_filter(config: SensorConfig) -> DiscreteFilterBank:
    den = np.polymul([0.5, 1.0], [0.016, 1.0])
    return DiscreteFilterBank([config.otolith_tau_n_s, 1.0], den, config.tick_s)


class VestibularFilters:
    """Canal and otolith filter banks on one stacked state (the sensor and the
    estimator's copy of it).  Input u = [w_WH_H (3); f_H (3)], output likewise."""

    def __init__(self, config: SensorConfig):
        self.canal = canal_filter(config)
        self.otolith = otolith_filter(config)
        self._nc = self.canal.size

    def initial_state(self, f_H: np.ndarray) -> np.ndarray:
        """Head at rest with specific force f_H: canals at zero, otoliths settled."""
        return np.concatenate([np.zeros(self._nc), self.otolith.steady_state(f_H)])

    def output(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        nc = self._nc
        return np.concatenate([self.canal.output(z[:nc], u[:3]),
                               self.otolith.output(z[nc:], u[3:])])

    def update(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        nc = self._nc
        return np.concatenate([self.canal.update(z[:nc], u[:3]),
                               self.otolith.update(z[nc:], u[3:])])


class Somatosensory(LeafSystem):
    """Neck proprioception: sensed joint angles and rates.

    Input ports:
      neck_state: [q (5, rad); v (5, rad/s)] true neck joint state.
    Output ports:
      sensed_state: same layout, after an optional delay of ``soma_delay_ticks``
        CNS ticks (10 ms each) and optional white noise (seeded).
    """

    def __init__(self, config: SensorConfig, x_initial: np.ndarray):
        super().__init__()
        config.validate()
        self._config = config
        self._in_port = self.DeclareVectorInputPort("neck_state", 10)
        n = config.soma_delay_ticks
        self._delay = n
        if n == 0:
            # Feedthrough (noise, if any, drawn per CNS tick from the seed).
            self._out_port = self.DeclareVectorOutputPort("sensed_state", 10, self._CalcDirect)
        else:
            # Ring of the last n samples; the output is the oldest: x(t - n tick).
            buf = np.tile(np.asarray(x_initial, float), n)
            self._buf_index = self.DeclareDiscreteState(BasicVector(buf))
            self._out_port = self.DeclareVectorOutputPort(
                "sensed_state", 10, self._CalcDelayed,
                prerequisites_of_calc={self.xd_ticket()})
            self.DeclarePeriodicDiscreteUpdateEvent(config.tick_s, 0.0, self._DoUpdate)

    def get_neck_state_input_port(self):
        return self._in_port

    def get_sensed_state_output_port(self):
        return self._out_port

    def _noisy(self, context, x) -> np.ndarray:
        if self._config.soma_noise_std == 0:
            return np.asarray(x)
        tick = int(round(context.get_time() / self._config.tick_s))
        rng = np.random.default_rng([self._config.seed, 1, tick])
        return x + rng.normal(0.0, self._config.soma_noise_std, 10)

    def _CalcDirect(self, context, output):
        output.SetFromVector(self._noisy(context, self._in_port.Eval(context)))

    def _CalcDelayed(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._buf_index).get_value()[:10])

    def _DoUpdate(self, context, discrete_state):
        x = self._noisy(context, np.array(self._in_port.Eval(context)))
        buf = discrete_state.get_vector(0).CopyToVector().reshape(-1, 10)
        discrete_state.get_mutable_vector(0).SetFromVector(np.vstack([buf[1:], x[None]]).ravel())


class Vestibular(LeafSystem):
    """Semicircular canals and otoliths of the head (eyes closed, no vision).

    Input ports:
      plant_state: the plant's state [q; v] (nx).
      plant_generalized_acceleration: the plant's vdot (nv), for the head's
        linear acceleration.
    Output ports:
      vestibular: [canal afferent (3, rad/s); otolith afferent (3, m/s^2)] in the
        head frame H: filtered w_WH_H and specific force f = a - g at the head CG.
      head_inertial: the unfiltered [w_WH_H (3); f_H (3)].
    """

    def __init__(self, plant, config: SensorConfig, f_initial_H: np.ndarray):
        super().__init__()
        config.validate()
        self._plant = plant
        self._config = config
        self._head = plant.GetBodyByName("head")
        self._plant_context = plant.CreateDefaultContext()
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_multibody_states())
        self._filters = VestibularFilters(config)
        self._z_index = self.DeclareDiscreteState(
            BasicVector(self._filters.initial_state(f_initial_H)))
        self.DeclarePeriodicDiscreteUpdateEvent(config.tick_s, 0.0, self._DoUpdate)
        self._out_port = self.DeclareVectorOutputPort("vestibular", 6, self._CalcOutput)
        self._raw_port = self.DeclareVectorOutputPort("head_inertial", 6, self._CalcRaw)
        self._accel_input = self.DeclareVectorInputPort("plant_generalized_acceleration",
                                                        plant.num_velocities())

    def get_plant_state_input_port(self):
        return self._state_port

    def get_generalized_acceleration_input_port(self):
        return self._accel_input

    def get_vestibular_output_port(self):
        return self._out_port

    def _raw(self, context) -> np.ndarray:
        x = self._state_port.Eval(context)
        vdot = self._accel_input.Eval(context)
        pc = self._plant_context
        self._plant.SetPositionsAndVelocities(pc, x)
        w_H, f_H = _inertial_from_vdot(self._plant, pc, self._head, vdot)
        return np.concatenate([w_H, f_H])

    def _noise(self, context) -> np.ndarray:
        if self._config.vestibular_noise_std == 0:
            return np.zeros(6)
        tick = int(round(context.get_time() / self._config.tick_s))
        rng = np.random.default_rng([self._config.seed, 2, tick])
        return rng.normal(0.0, self._config.vestibular_noise_std, 6)

    def _CalcRaw(self, context, output):
        output.SetFromVector(self._raw(context))

    def _CalcOutput(self, context, output):
        u = self._raw_port.Eval(context)  # cached: computed once per tick
        z = context.get_discrete_state(self._z_index).get_value()
        output.SetFromVector(self._filters.output(z, u) + self._noise(context))

    def _DoUpdate(self, context, discrete_state):
        u = self._raw_port.Eval(context)
        z = context.get_discrete_state(self._z_index).get_value()
        discrete_state.get_mutable_vector(self._z_index).SetFromVector(
            self._filters.update(z, u))


def _inertial_from_vdot(plant, plant_context, head_body, vdot):
    """w_WH_H and f_H from positions/velocities set in plant_context and vdot."""
    frame = head_body.body_frame()
    world = plant.world_frame()
    X_WH = plant.EvalBodyPoseInWorld(plant_context, head_body)
    R = X_WH.rotation().matrix()
    p_HoHcm_H = head_body.default_com()
    V = plant.EvalBodySpatialVelocityInWorld(plant_context, head_body)
    J = plant.CalcJacobianTranslationalVelocity(
        plant_context, JacobianWrtVariable.kV, frame, p_HoHcm_H, world, world)
    a_bias = plant.CalcBiasTranslationalAcceleration(
        plant_context, JacobianWrtVariable.kV, frame, p_HoHcm_H, world, world)[:, 0]
    a_cm = J @ vdot + a_bias
    g_W = plant.gravity_field().gravity_vector()
    return R.T @ V.rotational(), R.T @ (a_cm - g_W)
