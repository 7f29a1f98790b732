"""MPC postural controller: the CNS minimising muscle effort and sensory conflict.

Optimal control problem over the forecast horizon T_H of the paper's Eq. 1
(``hn_drake.collocation``: N = 10 intervals of Tsp = 40 ms, d = 4 Radau points,
41 nodes over 0.4 s), states x = [q; v] of the five neck joints a decision at
every node, torques tau_k per interval (piecewise constant), prediction model
= ``NeckModel`` (the same chain as the plant) with the trunk held still::

    min  sum_k h sum_j w_j [ sum_i W_t,i tau_k,i^2 + sum_i W_w,i v_kj,i^2
                             + sum_a W_vest,a omega_head,a(x_kj)^2 ]
    s.t. sum_i D_ji x_ki = h f(x_kj, tau_k)   (collocation, j = 1..d)
         x_00 = x_sensed,  tau_min <= tau_k <= tau_max,  q_min <= q_k,d <= q_max

Cost scaling: J approximates the time integral of W_t tau^2 [N^2 m^2] plus
W_w qdot^2 [rad^2/s^2] over the 0.4 s horizon (Radau quadrature weights w_j,
sum 1) with the paper's raw weights; no further normalisation.

Both modes share this formulation and one Gauss-Newton SQP step: the collocation
equations are linearised at the current guess, the node states are eliminated
interval by interval (condensing: exactly the same step as the sparse QP with
the states as decisions, since they enter only through equality constraints),
and the dense 50-variable QP is solved by OSQP through a MathematicalProgram
that is built once and updated in place.
- ``reference``: SQP iterated until the collocation defects are <= 1e-6 and the
  step is negligible (nonlinear collocation solved to convergence).
- ``fast``: real-time iteration (one SQP step per 10 ms update, warm-started
  from the previous plan shifted by 10 ms; converged at the first update).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numba
import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import BasicVector, LeafSystem

from hn_drake.collocation import CollocationScheme
from hn_drake.model import GRAVITY_W, NeckModel, effective_gravity_T1

WEIGHT_NAMES: tuple[str, ...] = (
    "tx1", "ty1", "tx2", "ty2", "tz2", "wx1", "wy1", "wx2", "wy2", "wz2",
)
#: The paper's optimal weight vector W (section "Results").
PAPER_WEIGHTS: dict[str, float] = dict(
    tx1=17.68, ty1=78.92, tx2=63.77, ty2=15.53, tz2=33.90,
    wx1=70.84, wy1=15.28, wx2=7.85, wy2=41.40, wz2=5.17,
)
VESTIBULAR_WEIGHT_NAMES: tuple[str, ...] = ("vx", "vy", "vz")

#: Torque bounds [N m] per joint (lower roll, lower pitch, upper roll, upper pitch,
#: upper yaw): maximum isometric neck moments of 9 males (Ann Biomed Eng 2015,
#: doi 10.1007/s10439-014-1046-0): lateral bending 32, flexion 30 (+pitch),
#: extension 51 (-pitch), axial rotation 13 N m.
TAU_MIN_NM = np.array([-32.0, -51.0, -32.0, -51.0, -13.0])
TAU_MAX_NM = np.array([32.0, 30.0, 32.0, 30.0, 13.0])


def validate_weights(weights: dict[str, float], names=WEIGHT_NAMES) -> dict[str, float]:
    """Checks weight names and values; returns a clean float dict (all names present)."""
    unknown = sorted(set(weights) - set(names))
    if unknown:
        raise ValueError(f"unknown MPC weight name(s) {unknown}; valid names: {list(names)}")
    missing = sorted(set(names) - set(weights))
    if missing:
        raise ValueError(f"missing MPC weight(s) {missing}; all of {list(names)} are needed")
    out = {}
    for k in names:
        v = float(weights[k])
        if not np.isfinite(v) or v < 0 or v > 1e6:
            raise ValueError(f"MPC weight {k}={weights[k]!r} out of range: need 0 <= W <= 1e6")
        out[k] = v
    return out


@dataclass
class MpcConfig:
    """Settings of the MPC (units in the names; defaults = the paper)."""

    mode: str = "fast"
    weights: dict[str, float] = field(default_factory=lambda: dict(PAPER_WEIGHTS))
    #: Optional vestibular-conflict weights on head angular velocity (x, y, z) in
    #: space [per (rad/s)^2], after the 2025 sagittal study's vestibular configuration.
    vestibular_weights: dict[str, float] | None = None
    num_intervals: int = 10
    interval_s: float = 0.04
    degree: int = 4
    update_period_s: float = 0.01
    #: The MPC event runs this long after the sensor/estimator tick (same 10 ms
    #: period) so that it uses this tick's estimate; the plant sees the new torque
    #: at its next 1 ms step.
    update_offset_s: float = 0.0005
    disturbance: str = "none"  # "none": trunk motion is a surprise; "hold": keep a_T1
    tau_min_nm: tuple[float, ...] = tuple(TAU_MIN_NM)
    tau_max_nm: tuple[float, ...] = tuple(TAU_MAX_NM)
    q_min_rad: tuple[float, ...] | None = None  # None: the plant's joint limits
    q_max_rad: tuple[float, ...] | None = None
    tol_defect: float = 1e-6
    tol_step: float = 1e-5  # N m: max |d tau| of the last SQP step
    max_sqp_iterations: int = 25
    osqp_max_iter: int = 10000
    osqp_eps: float = 1e-7
    fd_step: float = 1e-6
    #: Where the dynamics are linearised: "all" collocation points, or once per
    #: "interval"; None = "interval" in fast mode, "all" in reference mode.
    jacobians: str | None = None

    def validate(self) -> None:
        if self.mode not in ("fast", "reference"):
            raise ValueError(f"MPC mode must be 'fast' or 'reference', got {self.mode!r}")
        if self.jacobians not in (None, "all", "interval"):
            raise ValueError(f"MPC jacobians must be 'all' or 'interval', got {self.jacobians!r}")
        if self.disturbance not in ("none", "hold"):
            raise ValueError(f"MPC disturbance must be 'none' or 'hold', got {self.disturbance!r}")
        self.weights = validate_weights(self.weights)
        if self.vestibular_weights is not None:
            self.vestibular_weights = validate_weights(
                self.vestibular_weights, VESTIBULAR_WEIGHT_NAMES
            )


@dataclass
class SolverStats:
    """Counts and timings of the MPC solves of one simulation."""

    solves: int = 0
    failures: int = 0
    not_converged: int = 0
    sqp_iterations: int = 0
    solve_ms: list = field(default_factory=list)
    linearize_ms: list = field(default_factory=list)
    condense_ms: list = field(default_factory=list)
    qp_ms: list = field(default_factory=list)
    last_failure: str = ""

    def summary(self) -> dict:
        def q(x, p):
            return float(np.percentile(x, p)) if len(x) else float("nan")

        total = sum(self.solve_ms) or float("nan")
        return {
            "solves": self.solves,
            "failures": self.failures,
            "not_converged": self.not_converged,
            "sqp_iterations_mean": self.sqp_iterations / max(self.solves, 1),
            "median_solve_ms": q(self.solve_ms, 50),
            "p95_solve_ms": q(self.solve_ms, 95),
            "total_solve_s": sum(self.solve_ms) / 1e3,
            "share_linearize": sum(self.linearize_ms) / total,
            "share_condense": sum(self.condense_ms) / total,
            "share_qp": sum(self.qp_ms) / total,
            "last_failure": self.last_failure,
        }


class CollocationMpc:
    """The MPC problem and its SQP solver, independent of the systems framework."""

    nx = 10
    nu = 5

    def __init__(self, model: NeckModel, config: MpcConfig, q_min, q_max):
        config.validate()
        self.model = model
        self.config = config
        self.scheme = CollocationScheme(config.num_intervals, config.interval_s, config.degree)
        N = self.scheme.N
        self._D = self.scheme.D
        self._w = self.scheme.w
        self._jacobians = config.jacobians or ("interval" if config.mode == "fast" else "all")
        self.q_min = np.asarray(q_min, float)
        self.q_max = np.asarray(q_max, float)
        self.tau_min = np.asarray(config.tau_min_nm, float)
        self.tau_max = np.asarray(config.tau_max_nm, float)
        W = config.weights
        self._sqrt_wt = np.sqrt(np.array([W[k] for k in WEIGHT_NAMES[:5]]) * config.interval_s)
        ww = np.array([W[k] for k in WEIGHT_NAMES[5:]])
        # residual scale per node (j) and joint: sqrt(h w_j W_w,i)
        self._sqrt_ww = np.sqrt(config.interval_s * self._w[:, None] * ww[None, :])
        self._vest = None
        if config.vestibular_weights is not None:
            wv = np.array([config.vestibular_weights[k] for k in VESTIBULAR_WEIGHT_NAMES])
            self._vest = np.sqrt(config.interval_s * self._w[:, None] * wv[None, :])
        # Shift of the plan by one update period (warm start).
        node_t = self.scheme.forecast_times(0.0)
        self._shift = self.scheme.interpolation_matrix(node_t + config.update_period_s)
        # The QP over du (N nu), built once.
        self._nz = N * self.nu
        self.prog = MathematicalProgram()
        self._du = self.prog.NewContinuousVariables(self._nz, "du")
        self._cost = self.prog.AddQuadraticCost(
            np.eye(self._nz), np.zeros(self._nz), 0.0, self._du, is_convex=True
        )
        self._box = self.prog.AddBoundingBoxConstraint(
            -np.ones(self._nz), np.ones(self._nz), self._du
        )
        self._lin = self.prog.AddLinearConstraint(
            np.zeros((N * 5, self._nz)), -np.ones(N * 5), np.ones(N * 5), self._du
        )
        self.solver = OsqpSolver()
        self.options = SolverOptions()
        sid = self.solver.solver_id()
        self.options.SetOption(sid, "max_iter", int(config.osqp_max_iter))
        self.options.SetOption(sid, "eps_abs", float(config.osqp_eps))
        self.options.SetOption(sid, "eps_rel", float(config.osqp_eps))
        # Polishing off: it prints on every solve and the eps above already give
        # steps far below the SQP tolerance.
        self.options.SetOption(sid, "polishing", 0)
        # A fixed rho-update interval: OSQP's default (0) times its own setup, which
        # makes results depend on the machine's load (1e-9-level run-to-run noise).
        self.options.SetOption(sid, "adaptive_rho_interval", 25)
        self.stats = SolverStats()
        self.reset()

    # -- plan ----------------------------------------------------------------------
    def reset(self, x0=None) -> None:
        N, d = self.scheme.N, self.scheme.d
        x0 = np.zeros(self.nx) if x0 is None else np.asarray(x0, float)
        self.X = np.tile(x0, (N, d + 1, 1))
        self.U = np.zeros((N, self.nu))
        self._started = False
        self.stats = SolverStats()

    def node_states(self) -> np.ndarray:
        """Plan as (N d + 1, 10) node values (t0 first)."""
        return np.concatenate([self.X[0, :1], self.X[:, 1:].reshape(-1, self.nx)])

    def _set_nodes(self, nodes: np.ndarray) -> None:
        N, d = self.scheme.N, self.scheme.d
        self.X[:, 1:] = nodes[1:].reshape(N, d, self.nx)
        self.X[0, 0] = nodes[0]
        self.X[1:, 0] = self.X[:-1, d]

    def shift(self) -> None:
        """Moves the plan one update period ahead (warm start of the next solve)."""
        self._set_nodes(self._shift @ self.node_states())

    # -- one SQP step --------------------------------------------------------------
    def _linearize(self, g_T1):
        """f at the 40 collocation points; A, B (and vestibular rows) by forward
        differences at every point (``jacobians="all"``) or once per interval at its
        start node (``"interval"``, 3x cheaper; an inexact-Jacobian Newton step that
        converges to the same solution, since the defects are always exact)."""
        N, d, n = self.scheme.N, self.scheme.d, self.nx
        Xc = self.X[:, 1:].reshape(N * d, n)
        Uc = np.repeat(self.U, d, axis=0)
        P = N * d
        per_interval = self._jacobians == "interval"
        Xj, Uj = (self.X[:, 0], self.U) if per_interval else (Xc, Uc)
        L = len(Xj)
        eps = self.config.fd_step
        Xb = np.repeat(Xj[None], 11, axis=0)  # base + 10 perturbations
        for i in range(10):
            Xb[i + 1, :, i] += eps
        Xb = Xb.reshape(11 * L, n)
        Ub = np.tile(Uj, (11, 1))
        if per_interval:
            Xb = np.concatenate([Xc, Xb])
            Ub = np.concatenate([Uc, Ub])
        res = self.model.evaluate(Xb[:, :5], Xb[:, 5:], Ub, g_T1)
        off = P if per_interval else 0
        qdd = res["qdd"][off:].reshape(11, L, 5)
        f = np.concatenate([Xc[:, 5:], res["qdd"][:P]], axis=1)
        A = np.zeros((L, n, n))
        A[:, :5, 5:] = np.eye(5)
        A[:, 5:, :] = np.transpose((qdd[1:] - qdd[0][None]) / eps, (1, 2, 0))
        B = np.zeros((L, n, 5))
        B[:, 5:, :] = np.linalg.inv(res["M"][off:off + L])
        vest = None
        if self._vest is not None:
            wh = res["w_head"][off:].reshape(11, L, 3)
            Jw = np.transpose((wh[1:] - wh[0][None]) / eps, (1, 2, 0))  # (L, 3, 10)
            if per_interval:
                Jw = np.repeat(Jw, d, axis=0)
            vest = (res["w_head"][:P], Jw)
        if per_interval:
            A, B = np.repeat(A, d, axis=0), np.repeat(B, d, axis=0)
        return f, A, B, vest

    def defects(self, g_T1=GRAVITY_W) -> np.ndarray:
        """Collocation defects (N, d, 10) of the current plan."""
        N, d, n = self.scheme.N, self.scheme.d, self.nx
        Xc = self.X[:, 1:].reshape(N * d, n)
        f = self.model.xdot(Xc, np.repeat(self.U, d, axis=0), g_T1).reshape(N, d, n)
        return np.einsum("ji,kin->kjn", self._D, self.X) - self.scheme.h * f

    def sqp_step(self, x0: np.ndarray, g_T1) -> tuple[bool, float, float, str]:
        """One Gauss-Newton SQP step in place.  Returns (ok, max defect, max |du|, why)."""
        N, d, n, h = self.scheme.N, self.scheme.d, self.nx, self.scheme.h
        t0 = time.perf_counter()
        f, A, B, vest = self._linearize(g_T1)
        t1 = time.perf_counter()
        fk = f.reshape(N, d, n)
        r = np.einsum("ji,kin->kjn", self._D, self.X) - h * fk  # defects
        max_defect = float(np.max(np.abs(r)))
        nz = self._nz
        EX, eX = _condense(self._D, A, B, r, h, np.asarray(x0, float) - self.X[0, 0], nz)
        H, g, Aq, q_end = _assemble(EX, eX, self.X, self.U, self._sqrt_ww, self._sqrt_wt)
        if vest is not None:
            # Vestibular conflict: residual sqrt(h w_j W_v) (omega_head + J_w dx).
            EX4 = EX.reshape(N, d, n, nz)
            eX4 = eX.reshape(N, d, n)
            w0, Jw = vest
            Jw4 = Jw.reshape(N, d, 3, n)
            Fv = (np.einsum("kjan,kjnz->kjaz", Jw4, EX4) * self._vest[None, :, :, None])
            fv = (w0.reshape(N, d, 3) + np.einsum("kjan,kjn->kja", Jw4, eX4)) * self._vest[None]
            Fv = Fv.reshape(-1, nz)
            H += 2.0 * Fv.T @ Fv
            g += 2.0 * Fv.T @ fv.ravel()
        lb_q = np.tile(self.q_min, N) - q_end
        ub_q = np.tile(self.q_max, N) - q_end
        u_flat = self.U.ravel()
        t2 = time.perf_counter()
        self._cost.evaluator().UpdateCoefficients(H, g, 0.0, is_convex=True)
        self._box.evaluator().set_bounds(
            np.tile(self.tau_min, N) - u_flat, np.tile(self.tau_max, N) - u_flat
        )
        self._lin.evaluator().UpdateCoefficients(Aq, lb_q, ub_q)
        result = self.solver.Solve(self.prog, np.zeros(nz), self.options)
        t3 = time.perf_counter()
        self.stats.linearize_ms.append((t1 - t0) * 1e3)
        self.stats.condense_ms.append((t2 - t1) * 1e3)
        self.stats.qp_ms.append((t3 - t2) * 1e3)
        if not result.is_success():
            return False, max_defect, np.inf, f"OSQP: {result.get_solution_result()}"
        du = result.GetSolution(self._du)
        if not np.all(np.isfinite(du)):
            return False, max_defect, np.inf, "OSQP returned a non-finite step"
        dX = EX @ du + eX
        self.X[:, 1:] += dX.reshape(N, d, n)
        self.X[0, 0] = x0
        self.X[1:, 0] = self.X[:-1, d]
        self.U += du.reshape(N, 5)
        return True, max_defect, float(np.max(np.abs(du))), ""

    def solve(self, x0: np.ndarray, g_T1=GRAVITY_W) -> np.ndarray:
        """Runs the MPC at the sensed state x0; returns the first torque (5,) [N m].

        A failed QP is counted; the controller then keeps the shifted previous plan
        (its torque for this instant) and goes on.
        """
        t_start = time.perf_counter()
        x0 = np.asarray(x0, float)
        if not self._started:
            self.X[:] = x0
        iterate = self.config.mode == "reference" or not self._started
        max_iter = self.config.max_sqp_iterations if iterate else 1
        ok, converged, why = True, not iterate, ""
        for _ in range(max_iter):
            ok, max_defect, step, why = self.sqp_step(x0, g_T1)
            self.stats.sqp_iterations += 1
            if not ok:
                break
            if iterate and step < self.config.tol_step:
                converged = float(np.max(np.abs(self.defects(g_T1)))) <= self.config.tol_defect
                if converged:
                    break
        self.stats.solves += 1
        if not ok:
            self.stats.failures += 1
            self.stats.last_failure = why
        elif not converged:
            self.stats.not_converged += 1
        self._started = True
        tau = np.clip(self.U[0].copy(), self.tau_min, self.tau_max)
        self.shift()
        self.stats.solve_ms.append((time.perf_counter() - t_start) * 1e3)
        return tau


@numba.njit(cache=True)
def _condense(D, A, B, r, h, dx0, nz):
    """Eliminates the node states interval by interval.

    Linearised collocation in interval k (j = 1..d):
      sum_i D[j, i] dx_ki - h (A_kj dx_kj + B_kj du_k) = -r_kj,
    solved for the d node deviations given dx_k0 and du_k; chaining dx_{k+1,0} =
    dx_kd gives every node's deviation as EX du + eX (du: all N x 5 torque steps).
    """
    N, d, n = r.shape
    dn = d * n
    EX = np.zeros((N, dn, nz))
    eX = np.zeros((N, dn))
    E_start = np.zeros((n, nz))
    e_start = dx0.copy()
    G = np.empty((dn, dn))
    rhs = np.empty((dn, n + 6))
    for k in range(N):
        G[:, :] = 0.0
        rhs[:, :] = 0.0
        for j in range(d):
            for i in range(d):
                for a in range(n):
                    G[j * n + a, i * n + a] = D[j, i + 1]
            Akj = A[k * d + j]
            Bkj = B[k * d + j]
            for a in range(n):
                for b in range(n):
                    G[j * n + a, j * n + b] -= h * Akj[a, b]
                rhs[j * n + a, a] = -D[j, 0]
                for b in range(5):
                    rhs[j * n + a, n + b] = h * Bkj[a, b]
                rhs[j * n + a, n + 5] = -r[k, j, a]
        sol = np.linalg.solve(G, rhs)
        S = np.ascontiguousarray(sol[:, :n])
        EX[k] = S @ E_start
        for a in range(dn):
            for b in range(5):
                EX[k, a, 5 * k + b] += sol[a, n + b]
            acc = sol[a, n + 5]
            for b in range(n):
                acc += S[a, b] * e_start[b]
            eX[k, a] = acc
        E_start = EX[k, dn - n:].copy()
        e_start = eX[k, dn - n:].copy()
    return EX, eX


@numba.njit(cache=True)
def _assemble(EX, eX, X, U, sqrt_ww, sqrt_wt):
    """Dense QP in du: H, g of the Gauss-Newton cost and the joint-angle rows.

    Residuals (exact for these quadratic terms): sqrt(h w_j W_w,i) (v_kj,i + dv_kj,i)
    at every collocation point and sqrt(h W_t,i) (tau_k,i + dtau_k,i) per interval.
    Angle rows: q at the end node of every interval, q_end + Aq du.
    """
    N, dn, nz = EX.shape
    d = sqrt_ww.shape[0]
    n = dn // d
    F = np.empty((N * d * 5, nz))
    f0 = np.empty(N * d * 5)
    row = 0
    for k in range(N):
        for j in range(d):
            for i in range(5):
                s = sqrt_ww[j, i]
                rr = j * n + 5 + i
                for z in range(nz):
                    F[row, z] = s * EX[k, rr, z]
                f0[row] = s * (X[k, j + 1, 5 + i] + eX[k, rr])
                row += 1
    H = 2.0 * (F.T @ F)
    g = 2.0 * (F.T @ f0)
    for k in range(N):
        for i in range(5):
            w = sqrt_wt[i] * sqrt_wt[i]
            H[5 * k + i, 5 * k + i] += 2.0 * w
            g[5 * k + i] += 2.0 * w * U[k, i]
    Aq = np.empty((N * 5, nz))
    q_end = np.empty(N * 5)
    for k in range(N):
        for i in range(5):
            rr = (d - 1) * n + i
            for z in range(nz):
                Aq[5 * k + i, z] = EX[k, rr, z]
            q_end[5 * k + i] = X[k, d, i] + eX[k, rr]
    return H, g, Aq, q_end


class MpcController(LeafSystem):
    """Drake system around ``CollocationMpc``: periodic update, zero-order hold.

    Input ports:
      estimated_state: [q (5, rad); v (5, rad/s)] of the neck joints (NECK_JOINTS order),
        from the estimator (or the plant state).
      trunk_state (optional): [q_T1 (x, y, z m; roll, pitch, yaw rad); v (6); a (6)] of
        T1 in W; unconnected = T1 upright and still.
    Output ports:
      tau: active joint torques (5, N m), held between updates.
    The warm-start plan and solver statistics live on this object (one simulation
    per diagram; ``simulate`` builds a new diagram for each run).
    """

    def __init__(self, model: NeckModel, config: MpcConfig, q_min, q_max):
        super().__init__()
        self.mpc = CollocationMpc(model, config, q_min, q_max)
        self._config = config
        self._state_port = self.DeclareVectorInputPort("estimated_state", 10)
        self._trunk_port = self.DeclareVectorInputPort("trunk_state", 18)
        index = self.DeclareDiscreteState(BasicVector(np.zeros(5)))
        self._tau_port = self.DeclareStateOutputPort("tau", index)
        self.DeclarePeriodicDiscreteUpdateEvent(
            config.update_period_s, config.update_offset_s, self._DoUpdate
        )

    @property
    def stats(self) -> SolverStats:
        return self.mpc.stats

    def get_estimated_state_input_port(self):
        return self._state_port

    def get_trunk_state_input_port(self):
        return self._trunk_port

    def get_tau_output_port(self):
        return self._tau_port

    def _DoUpdate(self, context, discrete_state):
        x = self._state_port.Eval(context)
        trunk = self._trunk_port.Eval(context) if self._trunk_port.HasValue(context) else None
        g = effective_gravity_T1(trunk, self._config.disturbance,
                                 self.mpc.model.params.gravity_W)
        discrete_state.get_mutable_vector(0).SetFromVector(self.mpc.solve(x, g))
