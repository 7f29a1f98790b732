"""The internal model of the neck (the CNS's "neural store"), vectorised in numpy.

``NeckModel`` evaluates the forward dynamics of the same 5-DoF chain as the
MultibodyPlant, for a whole batch of states at once, with T1 held still in its
own frame and an effective gravity ``g_T1`` (gravity minus any held T1
acceleration, expressed in the T1 frame).  Its parameters are read from the
plant, never retyped; ``tests/test_model.py`` checks it against
``MultibodyPlant.CalcTimeDerivatives`` to 1e-9.

Why not the plant itself: one AutoDiff derivative evaluation costs ~0.3 ms per
state, and the MPC needs ~440 per iteration; this batched model does them all in
about a millisecond.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from pydrake.systems.framework import DiagramBuilder

from hn_drake.plant import NECK_JOINTS, PlantConfig, add_head_neck_plant, rot_intrinsic_xyz


@dataclass
class NeckParams:
    """Chain parameters, all expressed relative to the T1 frame at q = 0."""

    R_off: np.ndarray  # (5, 3, 3) rotation of joint frame F_i in the previous child frame
    p_off: np.ndarray  # (5, 3) origin of F_i in the previous child frame [m]
    axis: np.ndarray  # (5, 3) unit axis in F_i
    body_joint: tuple[int, ...]  # joint index whose child carries each massive body
    mass: np.ndarray  # (nb,) [kg]
    com: np.ndarray  # (nb, 3) CG in the joint child frame [m]
    inertia: np.ndarray  # (nb, 3, 3) about CG, in the joint child frame [kg m^2]
    stiffness: np.ndarray  # (5,) [N m/rad]
    q_rest: np.ndarray  # (5,) [rad]
    damping: np.ndarray  # (5,) [N m s/rad]
    gravity_W: np.ndarray  # (3,) [m/s^2], gravity of the plant

    @property
    def head_body(self) -> int:
        return len(self.mass) - 1


def neck_params_from_plant(config: PlantConfig | None = None) -> NeckParams:
    """Reads the chain from a plant built with ``config`` (trunk welded at identity)."""
    config = config or PlantConfig()
    welded = PlantConfig(**{**config.__dict__, "trunk": "welded", "time_step_s": 0.0})
    builder = DiagramBuilder()
    hn = add_head_neck_plant(builder, welded)
    plant = hn.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.zeros(plant.num_positions()))
    t1_frame = plant.GetFrameByName("t1")
    X_prev = t1_frame.CalcPoseInWorld(ctx)
    R_off, p_off, axes, mass, com, inertia, body_joint = [], [], [], [], [], [], []
    for i, joint in enumerate(hn.neck_joints):
        X_WF = joint.frame_on_parent().CalcPoseInWorld(ctx)
        X_off = X_prev.inverse().multiply(X_WF)
        R_off.append(X_off.rotation().matrix())
        p_off.append(X_off.translation())
        axes.append(np.asarray(joint.revolute_axis(), float))
        X_WM = joint.frame_on_child().CalcPoseInWorld(ctx)
        body = joint.child_body()
        m = body.default_mass()
        if m > 0:
            X_MB = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
            M_BBo_B = body.default_spatial_inertia()
            p_BoBcm_B = M_BBo_B.get_com()
            I_BBcm_B = M_BBo_B.Shift(p_BoBcm_B).CalcRotationalInertia().CopyToFullMatrix3()
            R_MB = X_MB.rotation().matrix()
            mass.append(m)
            com.append(X_MB.multiply(p_BoBcm_B))
            inertia.append(R_MB @ I_BBcm_B @ R_MB.T)
            body_joint.append(i)
        X_prev = X_WM
    damping = [j.default_damping() for j in hn.neck_joints]
    return NeckParams(
        R_off=np.array(R_off),
        p_off=np.array(p_off),
        axis=np.array(axes),
        body_joint=tuple(body_joint),
        mass=np.array(mass),
        com=np.array(com),
        inertia=np.array(inertia),
        stiffness=np.array(config.stiffness_nm_per_rad, float),
        q_rest=np.array(config.q_rest_rad, float),
        damping=np.array(damping, float),
        gravity_W=np.array(config.gravity_W, float),
    )


GRAVITY_W = np.array([0.0, 0.0, -9.81])


@numba.njit(cache=True, inline="always")
def _cross_into(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True, inline="always")
def _mm33(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@numba.njit(cache=True, inline="always")
def _mv3(A, x, out):
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


@numba.njit(cache=True)
def _evaluate_batch(q, v, tau, g, R_off, p_off, axis, body_joint, mass, com, inertia,
                    stiffness, q_rest, damping, qdd, Mout, w_head, p_head, v_head,
                    a_head, R_head):
    """One pass of forward kinematics, mass matrix and bias per batch row.

    Recursion over joints i with child frames C_i (world = T1 frame):
      omega_i = omega_{i-1} + z_i v_i,   alpha_i = alpha_{i-1} + omega_{i-1} x z_i v_i,
      a(o_i) = a(o_{i-1}) + alpha_{i-1} x r + omega_{i-1} x (omega_{i-1} x r)
    (accelerations are the bias parts, qdd = 0); then M = sum m Jv'Jv + Jw' I Jw and
    h = sum Jv' m (a_c - g) + Jw' (I alpha + omega x I omega).  Written without
    temporaries in the inner loops: small allocations dominate otherwise.
    """
    nb = mass.shape[0]
    Z = np.empty((5, 3))
    Og = np.empty((5, 3))
    RC = np.empty((5, 3, 3))
    W = np.empty((5, 3))
    AL = np.empty((5, 3))
    AO = np.empty((5, 3))
    R_prev = np.empty((3, 3))
    R_F = np.empty((3, 3))
    Rq = np.empty((3, 3))
    t3 = np.empty(3)
    t4 = np.empty(3)
    o_i = np.empty(3)
    r = np.empty(3)
    c = np.empty(3)
    a_c = np.empty(3)
    Jw = np.empty((3, 5))
    Jv = np.empty((3, 5))
    I_W = np.empty((3, 3))
    tmp33 = np.empty((3, 3))
    M = np.empty((5, 5))
    h = np.empty(5)
    for n in range(q.shape[0]):
        for i in range(3):
            for j in range(3):
                R_prev[i, j] = 1.0 if i == j else 0.0
        o_prev0 = 0.0
        o_prev1 = 0.0
        o_prev2 = 0.0
        w0 = w1 = w2 = 0.0
        al0 = al1 = al2 = 0.0
        ao0 = ao1 = ao2 = 0.0
        for i in range(5):
            _mm33(R_prev, R_off[i], R_F)
            _mv3(R_prev, p_off[i], t3)
            o_i[0] = o_prev0 + t3[0]
            o_i[1] = o_prev1 + t3[1]
            o_i[2] = o_prev2 + t3[2]
            r[0] = t3[0]
            r[1] = t3[1]
            r[2] = t3[2]
            wv = np.array([w0, w1, w2])
            alv = np.array([al0, al1, al2])
            _cross_into(alv, r, t3)
            _cross_into(wv, r, t4)
            ao0 += t3[0]
            ao1 += t3[1]
            ao2 += t3[2]
            _cross_into(wv, t4, t3)
            ao0 += t3[0]
            ao1 += t3[1]
            ao2 += t3[2]
            _mv3(R_F, axis[i], t3)
            z0, z1, z2 = t3[0], t3[1], t3[2]
            vi = v[n, i]
            # alpha += omega x (z v)
            al0 += (w1 * z2 - w2 * z1) * vi
            al1 += (w2 * z0 - w0 * z2) * vi
            al2 += (w0 * z1 - w1 * z0) * vi
            w0 += z0 * vi
            w1 += z1 * vi
            w2 += z2 * vi
            # rotation about the joint axis (Rodrigues)
            k0, k1, k2 = axis[i, 0], axis[i, 1], axis[i, 2]
            cs, sn = np.cos(q[n, i]), np.sin(q[n, i])
            cc = 1.0 - cs
            Rq[0, 0] = cs + k0 * k0 * cc
            Rq[0, 1] = k0 * k1 * cc - k2 * sn
            Rq[0, 2] = k0 * k2 * cc + k1 * sn
            Rq[1, 0] = k1 * k0 * cc + k2 * sn
            Rq[1, 1] = cs + k1 * k1 * cc
            Rq[1, 2] = k1 * k2 * cc - k0 * sn
            Rq[2, 0] = k2 * k0 * cc - k1 * sn
            Rq[2, 1] = k2 * k1 * cc + k0 * sn
            Rq[2, 2] = cs + k2 * k2 * cc
            _mm33(R_F, Rq, RC[i])
            Z[i, 0], Z[i, 1], Z[i, 2] = z0, z1, z2
            Og[i, 0], Og[i, 1], Og[i, 2] = o_i[0], o_i[1], o_i[2]
            W[i, 0], W[i, 1], W[i, 2] = w0, w1, w2
            AL[i, 0], AL[i, 1], AL[i, 2] = al0, al1, al2
            AO[i, 0], AO[i, 1], AO[i, 2] = ao0, ao1, ao2
            for a in range(3):
                for bb in range(3):
                    R_prev[a, bb] = RC[i, a, bb]
            o_prev0, o_prev1, o_prev2 = o_i[0], o_i[1], o_i[2]
        M[:, :] = 0.0
        h[:] = 0.0
        for b in range(nb):
            k = body_joint[b]
            R = RC[k]
            _mv3(R, com[b], t3)
            for a in range(3):
                c[a] = Og[k, a] + t3[a]
                r[a] = t3[a]
            _cross_into(AL[k], r, t3)
            _cross_into(W[k], r, t4)
            _cross_into(W[k], t4, a_c)
            for a in range(3):
                a_c[a] += AO[k, a] + t3[a]
            Jw[:, :] = 0.0
            Jv[:, :] = 0.0
            for j in range(k + 1):
                for a in range(3):
                    Jw[a, j] = Z[j, a]
                    t4[a] = c[a] - Og[j, a]
                _cross_into(Z[j], t4, t3)
                for a in range(3):
                    Jv[a, j] = t3[a]
            _mm33(R, inertia[b], tmp33)
            for a in range(3):
                for bb in range(3):
                    I_W[a, bb] = (tmp33[a, 0] * R[bb, 0] + tmp33[a, 1] * R[bb, 1]
                                  + tmp33[a, 2] * R[bb, 2])
            m = mass[b]
            # f = m (a_c - g);  tq = I alpha + omega x I omega
            _mv3(I_W, W[k], t4)
            _cross_into(W[k], t4, t3)
            _mv3(I_W, AL[k], t4)
            for a in range(3):
                t4[a] += t3[a]
            for j1 in range(k + 1):
                fj = 0.0
                for a in range(3):
                    fj += Jv[a, j1] * m * (a_c[a] - g[n, a]) + Jw[a, j1] * t4[a]
                h[j1] += fj
                for j2 in range(k + 1):
                    s = 0.0
                    for a in range(3):
                        s += m * Jv[a, j1] * Jv[a, j2]
                        s += Jw[a, j1] * (I_W[a, 0] * Jw[0, j2] + I_W[a, 1] * Jw[1, j2]
                                          + I_W[a, 2] * Jw[2, j2])
                    M[j1, j2] += s
            if b == nb - 1:
                for a in range(3):
                    w_head[n, a] = W[k, a]
                    p_head[n, a] = c[a]
                    vh = 0.0
                    for j in range(5):
                        vh += Jv[a, j] * v[n, j]
                    v_head[n, a] = vh
                    for bb in range(3):
                        R_head[n, a, bb] = R[a, bb]
                    a_head[n, a] = a_c[a]
        for j in range(5):
            h[j] = tau[n, j] - stiffness[j] * (q[n, j] - q_rest[j]) - damping[j] * v[n, j] - h[j]
        acc = np.linalg.solve(M, h)
        for j in range(5):
            qdd[n, j] = acc[j]
            for jj in range(5):
                Mout[n, j, jj] = M[j, jj]
        for a in range(3):
            s = 0.0
            for j in range(5):
                s += Jv[a, j] * acc[j]
            a_head[n, a] += s


@numba.njit(cache=True)
def _rk4_kernel(x0, tau, g, dt, substeps, R_off, p_off, axis, body_joint, mass, com, inertia,
                stiffness, q_rest, damping):
    """Classic RK4 of one state (10,) with torque held; compiled to avoid per-stage
    Python overhead (the estimator integrates every CNS tick)."""
    q = np.empty((1, 5))
    v = np.empty((1, 5))
    tau2 = tau.reshape(1, 5)
    g2 = g.reshape(1, 3)
    qdd = np.empty((1, 5))
    Mo = np.empty((1, 5, 5))
    w3 = np.empty((1, 3))
    p3 = np.empty((1, 3))
    v3 = np.empty((1, 3))
    a3 = np.empty((1, 3))
    R3 = np.empty((1, 3, 3))
    x = x0.copy()
    k = np.empty((4, 10))
    hs = dt / substeps
    for _ in range(substeps):
        for s in range(4):
            c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
            for i in range(5):
                q[0, i] = x[i] + (c * hs * k[s - 1, i] if s > 0 else 0.0)
                v[0, i] = x[5 + i] + (c * hs * k[s - 1, 5 + i] if s > 0 else 0.0)
            _evaluate_batch(q, v, tau2, g2, R_off, p_off, axis, body_joint, mass, com,
                            inertia, stiffness, q_rest, damping, qdd, Mo, w3, p3, v3, a3, R3)
            for i in range(5):
                k[s, i] = v[0, i]
                k[s, 5 + i] = qdd[0, i]
        for i in range(10):
            x[i] += hs / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    return x


def effective_gravity_T1(trunk_state: np.ndarray | None, disturbance: str,
                         gravity_W=GRAVITY_W) -> np.ndarray:
    """Gravity (minus the held T1 acceleration for 'hold') in the T1 frame [m/s^2].

    trunk_state: [q (x y z roll pitch yaw); v (6); a (6)] of the trunk driver, or None
    (trunk upright and still).
    """
    g = np.array(gravity_W, float)
    if trunk_state is None:
        return g
    R_WT1 = rot_intrinsic_xyz(trunk_state[3:6])
    if disturbance == "hold":
        g = g - trunk_state[12:15]
    return R_WT1.T @ g


class NeckModel:
    """Batched forward dynamics of the neck chain in the (static) T1 frame.

    State x = [q (5, rad); v (5, rad/s)] in the order of ``NECK_JOINTS``;
    input tau (5, N m) active joint torques.  Compiled with numba: ~3 us a state.
    """

    joint_names = NECK_JOINTS

    def __init__(self, params: NeckParams | None = None, config: PlantConfig | None = None):
        self.params = params or neck_params_from_plant(config)
        P = self.params
        self._args = (
            np.ascontiguousarray(P.R_off), np.ascontiguousarray(P.p_off),
            np.ascontiguousarray(P.axis), np.array(P.body_joint, dtype=np.int64),
            np.ascontiguousarray(P.mass), np.ascontiguousarray(P.com),
            np.ascontiguousarray(P.inertia), P.stiffness.copy(), P.q_rest.copy(),
            P.damping.copy(),
        )

    def evaluate(self, q, v, tau, g_T1=GRAVITY_W) -> dict:
        """Dynamics and head kinematics for a batch.

        q, v, tau: (B, 5).  g_T1: (3,) or (B, 3) effective gravity in T1 [m/s^2].
        Returns dict with qdd (B,5), M (B,5,5), w_head (B,3) head angular velocity
        [rad/s], p_head (B,3) head CG position [m], v_head (B,3), a_head (B,3) head
        CG acceleration [m/s^2], R_head (B,3,3); all in the T1 frame.
        """
        q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
        v = np.ascontiguousarray(np.atleast_2d(v), dtype=float)
        tau = np.ascontiguousarray(np.atleast_2d(tau), dtype=float)
        B = q.shape[0]
        g = np.ascontiguousarray(np.broadcast_to(np.asarray(g_T1, float), (B, 3)))
        out = dict(
            qdd=np.empty((B, 5)), M=np.empty((B, 5, 5)), w_head=np.empty((B, 3)),
            p_head=np.empty((B, 3)), v_head=np.empty((B, 3)), a_head=np.empty((B, 3)),
            R_head=np.empty((B, 3, 3)),
        )
        _evaluate_batch(q, v, tau, g, *self._args, out["qdd"], out["M"], out["w_head"],
                        out["p_head"], out["v_head"], out["a_head"], out["R_head"])
        return out

    def xdot(self, x, tau, g_T1=GRAVITY_W) -> np.ndarray:
        """State derivative (B, 10) for states x (B, 10)."""
        x = np.atleast_2d(x)
        res = self.evaluate(x[:, :5], x[:, 5:], tau, g_T1)
        return np.concatenate([x[:, 5:], res["qdd"]], axis=1)

    def rk4(self, x, tau, dt: float, substeps: int = 2, g_T1=GRAVITY_W) -> np.ndarray:
        """Integrates one state (10,) over dt with torque held (classic RK4)."""
        return _rk4_kernel(np.asarray(x, float), np.ascontiguousarray(tau, dtype=float),
                           np.ascontiguousarray(g_T1, dtype=float), float(dt), int(substeps),
                           *self._args)
