"""Generic numerical linearisation of a sampled-data Drake diagram over one tick.

A diagram whose numeric discrete state is sampled once a tick (period T, at a phase
theta in it) defines the one-tick map x_{k+1} = Phi(x_k, u_k), y_k = Psi(x_k, u_k).  This
module linearises any such map about a fixed point, with no knowledge of what the systems
are:

- ``difference_columns``: central or forward differences of a vector function along a
  set of directions (the columns of A, B, C, D);
- ``newton_fixed_point``: Newton-chord iterations on Phi(x) - x with a given Jacobian
  (least squares where A - I is singular: a marginal mode such as an integrator);
- ``krylov_subspace``: the smallest subspace of a sub-state that its inputs reach and
  its own dynamics keep (for a large, fast-forgetting sub-state such as an MPC's plan);
- ``steady_states``: the states that matter in a steady state;
- ``FrequencySolver``: (zI - A) X = B for many z, reusing one factorisation;
- ``DiagramTick`` / ``linearize_diagram``: the one-tick map of a generic diagram with a
  vector input port held over the tick, and its linearisation (A, B, C, D, x*), used by
  the analytic test (a mass-spring-damper with a pure delay).

The head-neck loop (``hn_drake.linear``) builds on these with its own probe (T1's motion
sampled inside the tick as the input, the MPC's plan reduced).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Relative difference step (of max(1, |x_i|), SI units).
REL_STEP = 1e-6
#: Differences: "central" (error O(h^2)) or "forward" (O(h), half the evaluations).
SCHEMES = ("central", "forward")


def difference_steps(x: np.ndarray, rel_step: float = REL_STEP) -> np.ndarray:
    """Per-coordinate steps rel_step * max(1, |x_i|) (SI units of x)."""
    return rel_step * np.maximum(1.0, np.abs(np.asarray(x, float)))


def difference_columns(evaluate: Callable[[int, float], np.ndarray], steps: np.ndarray,
                       scheme: str = "central", nominal: np.ndarray | None = None
                       ) -> np.ndarray:
    """Columns (m, k) of a Jacobian by differences: column i is d f / d s_i where
    ``evaluate(i, s)`` returns f (m,) with direction i displaced by s.  ``scheme``
    "central": (f(+h) - f(-h)) / 2h; "forward": (f(+h) - f0) / h, f0 = ``nominal`` (or
    ``evaluate(0, 0.0)``)."""
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
    steps = np.asarray(steps, float)
    if scheme == "forward" and nominal is None:
        nominal = evaluate(0, 0.0)
    cols = []
    for i, h in enumerate(steps):
        if scheme == "central":
            cols.append((evaluate(i, h) - evaluate(i, -h)) / (2 * h))
        else:
            cols.append((evaluate(i, h) - nominal) / h)
    if not cols:
        return np.zeros((0 if nominal is None else len(nominal), 0))
    return np.stack(cols, axis=1)


def colour_columns(pattern: np.ndarray) -> list[np.ndarray]:
    """A greedy colouring of the columns of a sparsity ``pattern`` (m, k; True: may be
    nonzero): groups of columns no two of which share a row, so that one difference per
    group gives all its columns (Curtis, Powell & Reid 1974), the columns taken largest
    first (most rows first; Coleman & More 1983): ``muscle``'s 87 columns in 31 colours
    (measured), against 42 in their own order."""
    pattern = np.asarray(pattern, bool)
    groups: list[list[int]] = []
    rows: list[np.ndarray] = []
    for j in np.argsort(-pattern.sum(axis=0), kind="stable"):
        for g, r in zip(groups, rows, strict=True):
            if not np.any(r & pattern[:, j]):
                g.append(int(j))
                r |= pattern[:, j]
                break
        else:
            groups.append([int(j)])
            rows.append(pattern[:, j].copy())
    return [np.array(sorted(g), int) for g in groups]


#: An entry of a difference Jacobian whose change |J_ij h_j| is below this share of its
#: row's largest is no coupling for the sparsity pattern (``significant_pattern``): it is
#: below the forward difference's own error (O(h), h = 1e-6 relative) and round-off.
#: Measured (``muscle``, 87 columns): every row's entries are either >= 1e-2 or <= 1e-4 of
#: its largest for the input columns; the symmetric planes' couplings (lateral input into
#: pitch states) sit at 1e-7-1e-5, the curvature the forward step leaves.
PATTERN_RTOL = 1e-6


def significant_pattern(J: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The sparsity pattern (m, k) of a difference Jacobian: |J_ij h_j| above
    PATTERN_RTOL of max_j |J_ij h_j| (an entry below is the difference's noise)."""
    change = np.abs(J) * np.abs(np.asarray(steps, float))[None, :]
    return change > PATTERN_RTOL * np.max(change, axis=1, initial=0.0)[:, None]


def coloured_difference_columns(evaluate: Callable[[np.ndarray, np.ndarray], np.ndarray],
                                steps: np.ndarray, pattern: np.ndarray,
                                nominal: np.ndarray, colours: list[np.ndarray] | None = None
                                ) -> tuple[np.ndarray, bool]:
    """Forward-difference columns (m, k) as ``difference_columns`` gives them, one
    evaluation per colour of ``pattern`` (``colour_columns``): ``evaluate(idx, s)``
    returns f with the directions ``idx`` displaced by ``s`` at once.  Entries outside the
    pattern are 0.  The pattern is an assumption (the last Jacobian's zeros), so it is
    checked by one more evaluation along all directions at once with random weights:
    returns (J, whether that directional difference matches J v to CHECK_RTOL of the
    rows' scale).  A wrong zero (a coupling the pattern lost) shows in it unless it is
    below that tolerance.  ``colours``: ``colour_columns(pattern)`` if the caller has it."""
    steps = np.asarray(steps, float)
    pattern = np.asarray(pattern, bool)
    m, k = len(nominal), len(steps)
    J = np.zeros((m, k))
    for g in colour_columns(pattern) if colours is None else colours:
        d = evaluate(g, steps[g]) - nominal
        for j in g:
            rows = pattern[:, j]
            J[rows, j] = d[rows] / steps[j]
    w = np.random.default_rng(0).uniform(0.5, 1.0, k) * np.sign(
        np.random.default_rng(1).standard_normal(k))
    d = evaluate(np.arange(k), w * steps) - nominal
    pred = J @ (w * steps)
    scale = np.abs(J) @ np.abs(w * steps)
    ok = bool(np.all(np.abs(d - pred) <= CHECK_RTOL * scale + CHECK_ATOL * max(
        1e-300, float(np.max(np.abs(d))))))
    return J, ok


#: The coloured Jacobian's check (``coloured_difference_columns``): relative to each row's
#: scale |J| |v h|.  Forward differences are exact to O(h) ~1e-6 relative per column and
#: the joint displacement adds cross terms of the same order; a lost coupling of 1e-3 of
#: its row shows.
CHECK_RTOL = 1e-3
CHECK_ATOL = 1e-9


#: max |row of (Jacobian - I)| below which a state is frozen (``newton_fixed_point``): a
#: forward difference of an untouched state gives 1 to ~1e-10 (x + h - x rounded, h =
#: 1e-6), while the slowest real dynamics of the loops here move a state by >= 1e-5 of
#: another per tick.
FROZEN_ROW_TOL = 1e-8


def newton_fixed_point(phi: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
                       jacobian: np.ndarray, tol: float, max_iter: int = 8,
                       correct: Callable | None = None, stall_ratio: float | None = None
                       ) -> tuple[np.ndarray, list[float]]:
    """The fixed point x = phi(x) by Newton-chord from ``x0`` with the fixed Jacobian
    ``jacobian`` (of phi; least squares where jacobian - I is singular).  ``correct(x, r,
    solve)`` (optional) replaces the step x - solve(r) (r = phi(x) - x, solve(b) =
    (J - I)^-1 b), e.g. for a Jacobian on a reduced state.  A state whose Jacobian row
    is e_i (the map leaves it as it is) is held where ``x0`` has it.  Returns (x, max |r| per
    iteration); stops at max |r| <= ``tol`` (units of x), after ``max_iter`` residuals, or
    (``stall_ratio``) once a residual is above ``stall_ratio`` times the one before (from
    the third on: a chord too far from the map's Jacobian)."""
    x = np.array(x0, float)
    M = jacobian - np.eye(len(jacobian))
    # A state the map never changes (its Jacobian row is e_i: e.g. an integrator of a level
    # no error drives) is a constant of the run, not an unknown: its row of M is 0, and a
    # least-squares step would move it along that null direction to a fixed point the
    # dynamics never reach.  Its step is held at its residual (0) instead.
    frozen = np.flatnonzero(np.max(np.abs(M), axis=1) <= FROZEN_ROW_TOL)
    M[frozen, frozen] = 1.0
    try:
        import warnings

        import scipy.linalg as sla

        with warnings.catch_warnings():  # a singular M is handled below
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            lu = sla.lu_factor(M, check_finite=False)
        if not np.all(np.isfinite(lu[0])) or np.min(np.abs(np.diag(lu[0]))) < 1e-13 * max(
                1.0, np.max(np.abs(np.diag(lu[0])))):
            lu = None
    except (ValueError, np.linalg.LinAlgError):
        lu = None

    def solve(r: np.ndarray) -> np.ndarray:
        if lu is not None:
            import scipy.linalg as sla

            return sla.lu_solve(lu, r, check_finite=False)
        return np.linalg.lstsq(M, r, rcond=1e-12)[0]  # a marginal mode (eigenvalue 1)

    residuals = []
    for _ in range(max_iter):
        r = phi(x) - x
        residuals.append(float(np.max(np.abs(r))))
        if residuals[-1] <= tol:
            break
        if (stall_ratio is not None and len(residuals) >= 3
                and residuals[-1] > stall_ratio * residuals[-2]):
            break  # the chord is too far from this map's Jacobian: the caller recomputes
        x = correct(x, r, solve) if correct is not None else x - solve(r)
    return x, residuals


def orthonormal_basis(V: np.ndarray, rtol: float, scale: float | None = None) -> np.ndarray:
    """An orthonormal basis of the columns of V (p, k), dropping singular values below
    ``rtol`` * ``scale`` (default V's largest): the SVD of R of V's thin QR (as exact as
    V's own SVD, cheaper for p >> k)."""
    if V.size == 0:
        return np.zeros((V.shape[0], 0))
    Qv, R = np.linalg.qr(V)
    U, s, _ = np.linalg.svd(R)
    ref = s[0] if scale is None else scale
    return Qv @ U[:, s > rtol * ref]


def krylov_subspace(apply: Callable[[np.ndarray], np.ndarray], start: np.ndarray,
                    rtol: float, max_levels: int = 8) -> tuple[np.ndarray, np.ndarray, int]:
    """The smallest subspace S that contains the columns of ``start`` (p, m) and that the
    linear map ``apply`` (P: (p, k) -> (p, k)) keeps to ``rtol`` of start's scale:
    Q (p, r) orthonormal, PQ = apply(Q) (p, r), levels used.  Each level applies P only
    to the new basis vectors; it stops when P's output leaves S by less than rtol."""
    scale = float(np.linalg.svd(np.linalg.qr(start)[1], compute_uv=False)[0]
                  ) if start.size else 0.0
    Q = orthonormal_basis(start, rtol, scale)
    if Q.shape[1] == 0:
        return Q, Q.copy(), 0
    PQ = apply(Q)
    new, levels = PQ, 1
    while levels < max_levels:
        R = new - Q @ (Q.T @ new)
        R = R - Q @ (Q.T @ R)  # twice: orthogonal to machine precision
        Qn = orthonormal_basis(R, rtol, scale)
        if Qn.shape[1] == 0:
            break
        new = apply(Qn)
        Q, PQ = np.hstack([Q, Qn]), np.hstack([PQ, new])
        levels += 1
    return Q, PQ, levels


def steady_states(A: np.ndarray, C: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Indices of the states that matter in a steady state: repeatedly drops the states
    no other state or output reads (zero off-diagonal column of A, zero column of C) and
    those nothing else drives (zero off-diagonal row of A, zero row of B).  Exact: the
    dropped states change no steady-state output."""
    keep = np.arange(A.shape[0])
    while True:
        Ak = A[np.ix_(keep, keep)].copy()
        np.fill_diagonal(Ak, 0.0)  # a state's own memory is no reader or driver
        read = np.any(Ak != 0, axis=0) | np.any(C[:, keep] != 0, axis=0)
        driven = np.any(Ak != 0, axis=1) | np.any(B[keep] != 0, axis=1)
        new = keep[read & driven]
        if len(new) == len(keep):
            return keep
        keep = new


class FrequencySolver:
    """Solves (z I - A) X = R for many z with one factorisation of A: a Hessenberg form
    (one O(m^2) banded solve a frequency) above ``dense_max`` states, batched dense LU
    below (cheaper for small m)."""

    def __init__(self, A: np.ndarray, dense_max: int = 250):
        self.A = np.asarray(A, float)
        self.m = self.A.shape[0]
        self._hess = None
        if self.m > dense_max:
            from scipy.linalg import hessenberg

            H, Q = hessenberg(self.A, calc_q=True)
            m = self.m
            # -H in banded storage (1 sub-diagonal, m - 1 super-diagonals)
            band = np.zeros((m + 1, m), complex)
            rows, cols = np.triu_indices(m, -1)
            band[m - 1 + rows - cols, cols] = -H[rows, cols]
            self._hess = (Q, band)

    def solve(self, z: np.ndarray, R: np.ndarray) -> np.ndarray:
        """X (n_f, m) with (z_i I - A) X_i = R_i for R (n_f, m)."""
        z = np.atleast_1d(z)
        if self._hess is None:
            M = z[:, None, None] * np.eye(self.m) - self.A[None]
            return np.linalg.solve(M, R[..., None])[..., 0]
        return self._solve_hess(z, R @ self._hess[0])  # Q' r per frequency

    def solve_columns(self, z: np.ndarray, R: np.ndarray) -> np.ndarray:
        """X (n_f, m, k) with (z_i I - A) X_i = R for R (m, k) at every z_i: the same
        right-hand sides at every z, one factorisation a z for all k of them."""
        return self._solve_columns(np.atleast_1d(z), np.asarray(R))

    def _solve_columns(self, z: np.ndarray, R: np.ndarray) -> np.ndarray:
        if self._hess is None:
            M = z[:, None, None] * np.eye(self.m) - self.A[None]
            return np.linalg.solve(M, np.broadcast_to(R, (len(z),) + R.shape))
        b = np.broadcast_to(self._hess[0].T @ R, (len(z),) + R.shape)
        return self._solve_hess(z, b)

    def _solve_hess(self, z: np.ndarray, b: np.ndarray) -> np.ndarray:
        from scipy.linalg import solve_banded

        Q, band = self._hess
        out = np.empty((len(z),) + b.shape[1:], complex)
        for i in range(len(z)):
            bi = band.copy()
            bi[self.m - 1] += z[i]
            out[i] = Q @ solve_banded((1, self.m - 1), bi, b[i], overwrite_ab=True,
                                      check_finite=False)
        return out


# -- a generic diagram -------------------------------------------------------------------
class DiagramTick:
    """The one-tick map of a diagram with numeric discrete state: from the state x at
    t_0 + ``phase_s`` with the input port ``input_port`` (of the diagram) held at u over
    the tick, the state a tick (``period_s``) later and the outputs ``output_ports`` at
    t_0 + period_s (before that instant's events, as Drake publishes)."""

    def __init__(self, diagram, input_port, output_ports, period_s: float,
                 phase_s: float = 0.0, t0_s: float = 0.0):
        from pydrake.systems.analysis import Simulator

        self.diagram = diagram
        self.context = diagram.CreateDefaultContext()
        self.input_port = input_port
        self.output_ports = list(output_ports)
        self.period_s, self.phase_s, self.t0_s = float(period_s), float(phase_s), float(t0_s)
        self.sim = Simulator(diagram, self.context)
        ds = self.context.get_discrete_state()
        self.sizes = [ds.get_vector(i).size() for i in range(ds.num_groups())]
        self.n = int(sum(self.sizes))
        self.n_u = input_port.size()
        self.ticks_run = 0

    def state(self) -> np.ndarray:
        ds = self.context.get_discrete_state()
        return np.concatenate([ds.get_vector(i).CopyToVector() for i in range(len(self.sizes))])

    def tick(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_{k+1}, y_k) from x_k and the held input u_k."""
        self.context.SetTime(self.t0_s + self.phase_s)
        i = 0
        for g, n in enumerate(self.sizes):
            self.context.SetDiscreteState(g, x[i:i + n])
            i += n
        self.input_port.FixValue(self.context, np.asarray(u, float))
        self.sim.Initialize()
        self.sim.AdvanceTo(self.t0_s + self.period_s)
        y = np.concatenate([p.Eval(self.context) for p in self.output_ports])
        self.sim.AdvanceTo(self.t0_s + self.period_s + self.phase_s)
        self.ticks_run += 1
        return self.state(), y


@dataclass
class LinearTick:
    """x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k about (x_star, u_star, y_star)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x_star: np.ndarray
    u_star: np.ndarray
    y_star: np.ndarray
    residuals: list[float]
    period_s: float

    def frf(self, freq_hz) -> np.ndarray:
        """H (n_f, n_y, n_u) = C (zI - A)^-1 B + D, z = e^{j w T}, of the held input."""
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(freq_hz, float)) * self.period_s)
        solver = FrequencySolver(self.A)
        cols = [solver.solve(z, np.broadcast_to(self.B[:, j], (len(z), len(self.A))))
                for j in range(self.B.shape[1])]
        X = np.stack(cols, axis=-1)  # (n_f, n, n_u)
        return np.einsum("yn,fnu->fyu", self.C, X) + self.D[None]


def linearize_diagram(tick: DiagramTick, x0: np.ndarray, u0: np.ndarray,
                      scheme: str = "central", rel_step: float = REL_STEP,
                      tol: float = 1e-12, max_rounds: int = 8) -> LinearTick:
    """A, B, C, D of a ``DiagramTick`` about the fixed point nearest ``x0`` for the held
    input ``u0``: Newton from x0 (rounds of up to 4 chord iterations, the Jacobian again
    at each round's start: ``max_rounds``; residual max |Phi(x) - x| <= ``tol``), then
    the Jacobians at the fixed point."""
    u0 = np.asarray(u0, float)

    def jac_state(x):
        f0 = np.concatenate(tick.tick(x, u0))

        def ev(i, s):
            xs = x.copy()
            xs[i] += s
            return np.concatenate(tick.tick(xs, u0))

        return difference_columns(ev, difference_steps(x, rel_step), scheme, f0), f0

    n = tick.n
    x, res = np.asarray(x0, float), []
    for _ in range(max_rounds):  # a chord round, then the Jacobian again where it stalled
        J, f0 = jac_state(x)
        x, more = newton_fixed_point(lambda x: tick.tick(x, u0)[0], x, J[:n], tol, 4)
        res += more
        if res[-1] <= tol:
            break
    J, f0 = jac_state(x)

    def ev_u(i, s):
        us = u0.copy()
        us[i] += s
        return np.concatenate(tick.tick(x, us))

    Ju = difference_columns(ev_u, difference_steps(u0, rel_step), scheme, f0)
    return LinearTick(A=J[:n], B=Ju[:n], C=J[n:], D=Ju[n:], x_star=x, u_star=u0,
                      y_star=f0[n:], residuals=res, period_s=tick.period_s)
