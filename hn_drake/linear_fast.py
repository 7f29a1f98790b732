"""The fast linearisation of the head-neck loop (``linearize(..., method="fast")``).

Three things make it fast against the full one (``method="full"``), each exact to its
stated tolerance and tested against the full one:

1. **The MPC's plan is reduced to the subspace it moves in.**  The plan (551 numbers for
   the paper's horizon) is read by nothing but the controller's next update, and what that
   update makes of it dies out at once: measured (``muscle``), the plan's effect on the
   next held torque through one more update is 1e-7 of the direct one and 1e-13 through
   two (its own Jacobian is nilpotent to round-off).  Every plan deviation a tick can
   produce lies in the range of the plan rows of the other states' and the inputs'
   columns (rank 10: the estimate the MPC starts from); the Krylov subspace of that range
   under the plan's own Jacobian (``krylov_subspace``, ``PLAN_RTOL``) is reached in two
   levels (~20 directions), each a controller update per difference: ~40 updates
   instead of 1102.  The model's state is then [the other states; c] with plan = Q c
   (``LinearLoop.expand``); the plan's dropped directions are unreachable, their poles 0.
2. **One tick per column gives both A's column and C's** (the full method runs them
   twice), T1's motion enters as the coefficients of a polynomial in the tick's time
   (``InputBasis.taylor``: 14 directions an axis at 10 Hz instead of the 39 phase x
   quantity samples), and a warm linearisation runs one tick per colour of the last
   Jacobian's sparsity (Curtis-Powell-Reid over the state and the input columns
   together: the lateral and fore-aft inputs move different rows; the pattern without
   the differences' noise, ``linear_core.significant_pattern``; checked by one random
   directional difference): ``muscle`` with two input axes 35 ticks instead of 87.
3. **The frequency sweep is a batched dense solve on ~80 states** instead of a Hessenberg
   reduction of 609 (``FrequencySolver``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import hn_drake.linear_probe as L  # REL_STEP read at call time (tests change it)
from hn_drake.linear_core import (
    colour_columns,
    coloured_difference_columns,
    difference_columns,
    krylov_subspace,
    newton_fixed_point,
    significant_pattern,
)
from hn_drake.linear_model import InputBasis, LinearLoop
from hn_drake.linear_probe import (
    FIXED_POINT_TOL,
    PLAN_RTOL,
    LoopProbe,
    plan_slice,
    signal_jacobian,
)

#: Krylov levels at most for the plan's subspace: 2 suffice for ``muscle`` (the plan's own
#: Jacobian is nilpotent to round-off); with the head-in-space conflict in the MPC's cost
#: (``muscle_uneck_his``, ``his_hot_all``) its eigenvalues reach 0.04 and 13-14 levels
#: (~250 directions) close the subspace.
PLAN_MAX_LEVELS = 20


class _Jacobian:
    """The reduced one-tick Jacobian at the state ``groups``: A (n, n) on the model state
    [other states (N); plan coordinates c], optionally B, D per direction, C_raw, and the
    expansion T (n_full, n)."""

    def __init__(self, probe: LoopProbe, groups, scheme: str, directions=None,
                 basis: InputBasis | None = None, pattern: np.ndarray | None = None,
                 pattern_columns: tuple | None = None):
        self.probe, self.groups, self.scheme = probe, groups, scheme
        x = probe.pack(groups)
        self.x = x
        n_full = len(x)
        plan = plan_slice(probe)
        self.P = np.arange(n_full)[plan] if plan is not None else np.zeros(0, int)
        self.N = np.setdiff1d(np.arange(n_full), self.P)
        st0, raw0 = probe.tick(groups)
        self.raw0 = raw0
        f0 = np.concatenate([probe.pack(st0), raw0])
        self.nominal_next = probe.pack(st0)
        h = L.REL_STEP * np.maximum(1.0, np.abs(x))

        directions = dict(directions or {})
        inputs = self._input_rows(directions, basis) if directions else {}
        names = list(inputs)
        n_u = basis.n_u if inputs else 0
        n_state = len(self.N)
        # the columns: the N states', then per direction its n_u input coefficients'
        steps = np.concatenate([h[self.N]] + [L.REL_STEP / inputs[d][1] for d in names])
        self.columns = column_signature(n_state, directions, n_u)
        if pattern is not None and pattern_columns != self.columns:
            # another input set: the state columns' pattern alone, if the states are alike
            same = pattern_columns is not None and pattern_columns[0] == n_state
            pattern = pattern[:, :n_state] if same else None
        times = probe.t_ref + basis.tau_s if inputs else ()

        def tick_cols(idx, s):
            """f with the columns ``idx`` displaced by ``s`` at once (states and inputs)."""
            idx, s = np.atleast_1d(idx), np.broadcast_to(s, np.shape(np.atleast_1d(idx)))
            xs = x.copy()
            values = None
            for i, si in zip(idx, s, strict=True):
                if i < n_state:
                    xs[self.N[i]] += si
                else:
                    d, j = divmod(int(i) - n_state, n_u)
                    v = si * inputs[names[d]][0][j]
                    values = v if values is None else values + v
            st, raw = probe.tick(probe.unpack(xs, groups), times if values is not None
                                 else (), values)
            return np.concatenate([probe.pack(st), raw])

        self.colouring = "none"
        J = None
        if pattern is not None and scheme == "forward":
            # a pattern of the state columns alone (inputs changed): inputs one by one
            k = len(steps) if pattern.shape[1] == len(steps) else n_state
            colours = _colours(pattern[:, :k])
            J, ok = coloured_difference_columns(tick_cols, steps[:k], pattern[:, :k], f0,
                                                colours)
            n_col = len(colours)
            self.colouring = (f"{n_col} colours for {k} columns, checked" if ok
                              else f"{n_col} colours failed the check: every column")
            if not ok:
                J = None
            elif k < len(steps):
                J = np.hstack([J, difference_columns(lambda i, s: tick_cols(k + i, s),
                                                     steps[k:], scheme, f0)])
        if J is None:
            J = difference_columns(tick_cols, steps, scheme, f0)
            self.pattern = significant_pattern(J, steps)
        else:
            self.pattern = (pattern if pattern.shape[1] == len(steps)
                            else significant_pattern(J, steps))
        self.A_N, self.C_N = J[:n_full, :n_state], J[n_full:, :n_state]
        self.B_full, self.D = {}, {}
        for d, name in enumerate(names):
            cols = slice(n_state + d * n_u, n_state + (d + 1) * n_u)
            self.B_full[name], self.D[name] = J[:n_full, cols], J[n_full:, cols]
        self._reduce_plan()

    @staticmethod
    def _input_rows(directions: dict, basis: InputBasis) -> dict:
        """Per direction: (its n_u input coefficients as T1 samples (n_tau, 18): q, v, a of
        the six coordinates per unit, their scales: the largest sample, at least 1)."""
        out = {}
        for name, e in directions.items():
            rows = []
            for j in range(basis.n_u):
                s = basis.samples(j)  # (n_tau, 3): q, v, a per unit
                rows.append(np.concatenate([s[:, k:k + 1] * e[None, :] for k in range(3)],
                                           1))
            # steps L.REL_STEP of the largest sample (m, m/s or m/s^2 per unit of c_j)
            out[name] = (rows, np.array([max(1.0, np.max(np.abs(r))) for r in rows]))
        return out

    def _reduce_plan(self) -> None:
        N, P = self.N, self.P
        nN = len(N)
        if len(P) == 0:
            self.Q = np.zeros((0, 0))
            self.A = self.A_N[N]
            self.B = {k: b for k, b in self.B_full.items()}
            self.C_raw = self.C_N
            self.levels = 0
            return
        probe, groups, x = self.probe, self.groups, self.x
        hp = L.REL_STEP * max(1.0, float(np.max(np.abs(x[P]))))
        cols: list[np.ndarray] = []

        def apply(V: np.ndarray) -> np.ndarray:
            base = None
            if self.scheme == "forward":
                base = probe.pack(probe.controller_update(groups))

            def ev(i, s):
                xs = x.copy()
                xs[P] += s * V[:, i]
                return probe.pack(probe.controller_update(probe.unpack(xs, groups)))

            G = difference_columns(ev, np.full(V.shape[1], hp), self.scheme, base)
            cols.append(G)
            return G[P]

        start = np.hstack([self.A_N[P]] + [b[P] for b in self.B_full.values()])
        Q, PQ, self.levels = krylov_subspace(apply, start, PLAN_RTOL, PLAN_MAX_LEVELS)
        G = np.hstack(cols) if cols else np.zeros((len(x), 0))
        r = Q.shape[1]
        A = np.zeros((nN + r, nN + r))
        A[:nN, :nN] = self.A_N[N]
        A[nN:, :nN] = Q.T @ self.A_N[P]
        # the update alone changes the controller's states only (plan, held torque)
        A[:nN, nN:] = G[N]
        A[nN:, nN:] = Q.T @ PQ
        self.Q, self.A = Q, A
        self.B = {k: np.vstack([b[N], Q.T @ b[P]]) for k, b in self.B_full.items()}
        # nothing reads the plan before the controller's next update (after the logger)
        self.C_raw = np.hstack([self.C_N, np.zeros((len(self.C_N), r))])

    def chord(self) -> _Chord:
        """The reduced Jacobian alone (no probe): a Newton chord for this state layout."""
        return _Chord(self.A, self.N, self.P, self.Q)


@dataclass
class _Chord:
    """A reduced Jacobian on the model state [other states N; plan coordinates c]."""

    A: np.ndarray
    N: np.ndarray
    P: np.ndarray
    Q: np.ndarray

    @property
    def expand(self) -> np.ndarray:
        """T (n_full, n): the model state's deviation as the Context's (plan = Q c)."""
        n_full = len(self.N) + len(self.P)
        nN, r = len(self.N), self.Q.shape[1]
        T = np.zeros((n_full, nN + r))
        T[self.N, np.arange(nN)] = 1.0
        if r:
            T[np.ix_(self.P, np.arange(nN, nN + r))] = self.Q
        return T

    def newton_step(self, x: np.ndarray, r: np.ndarray, solve) -> np.ndarray:
        """x - T (A - I)^-1 [r_N; Q' r_P], the plan's part of r outside Q's span taken
        as a fixed-point step (the plan forgets it within two updates)."""
        N, P, Q = self.N, self.P, self.Q
        r_red = np.concatenate([r[N], Q.T @ r[P]]) if len(P) else r[N]
        out = x - self.expand @ solve(r_red)
        if len(P):
            out[P] += r[P] - Q @ (Q.T @ r[P])
        return out


@dataclass
class _Warm:
    """What the last linearisation of a state layout leaves the next: its Newton chord,
    its fixed point (None where the fixed point is not isolated), and its Jacobian's
    sparsity pattern (the state and input columns', ``column_signature``; for the
    colouring)."""

    chord: _Chord
    x_star: np.ndarray | None
    pattern: np.ndarray
    columns: tuple


#: The last fast Jacobian and fixed point per state layout (``reuse``): the next
#: linearisation's Newton chord and start, so that a fit's thousands of candidates skip the
#: chord's own differences and the settling run.
_CHORDS: dict[tuple, _Warm] = {}


_COLOURS: dict[bytes, list[np.ndarray]] = {}


def _colours(pattern: np.ndarray) -> list[np.ndarray]:
    """``colour_columns(pattern)``, the last few patterns' kept (a fit's candidates share
    one; ~9 ms to colour)."""
    key = np.array(pattern.shape, np.int64).tobytes() + np.packbits(pattern).tobytes()
    if key not in _COLOURS:
        if len(_COLOURS) > 8:
            _COLOURS.clear()
        _COLOURS[key] = colour_columns(pattern)
    return _COLOURS[key]


def column_signature(n_state: int, directions: dict, n_u: int) -> tuple:
    """What a Jacobian's columns are: the state count, then each input direction's name and
    T1 direction (6,) with its n_u Taylor coefficients; a cached sparsity pattern colours
    the inputs only where this is the same."""
    return (n_state, n_u) + tuple((k, tuple(float(v) for v in e))
                                  for k, e in directions.items())


def _layout_key(probe: LoopProbe) -> tuple:
    return (tuple(probe.layout.groups), tuple(probe.layout.sizes),
            tuple(bool(v) for v in probe.layout.live))


#: |eigenvalue - 1| below which a mode of the one-tick map is marginal (a continuum of
#: fixed points; ``_isolated_fixed_point``).  The slowest decaying modes of the loops here
#: sit at >= 4e-4 from 1 (``muscle_uneck_his_human``'s 0.99981 at the most); the marginal
#: ones at 1e-11 (round-off of the differences).
MARGINAL_TOL = 1e-7


def _isolated_fixed_point(A: np.ndarray) -> bool:
    """Whether the one-tick map's fixed point is isolated: no marginal mode (eigenvalue 1)
    but the frozen states' (rows e_i, constants of the run, held by the Newton step).
    Otherwise the loop has a continuum of fixed points (e.g. ``pid``'s integrals on the
    redundant neck, ``muscle_uneck_his``'s upper-neck integral against the MPC's held
    torque), and the point on it is the one the settling run from the initial posture
    reaches, not a warm start's: where it lies moves the FRF (0.4 decade measured for
    ``muscle_uneck_his``)."""
    from hn_drake.linear_core import FROZEN_ROW_TOL

    M = A - np.eye(len(A))
    frozen = int(np.sum(np.max(np.abs(M), axis=1) <= FROZEN_ROW_TOL))
    marginal = int(np.sum(np.abs(np.linalg.eigvals(A) - 1.0) < MARGINAL_TOL))
    return marginal <= frozen


#: Newton-chord steps at most with a reused chord (``_solve_fixed_point``).
REUSED_CHORD_ITER = 16


def _solve_fixed_point(probe: LoopProbe, groups0, x0: np.ndarray, chord: _Chord | None,
                       chord_from: str, pattern: np.ndarray | None = None,
                       pattern_columns: tuple | None = None
                       ) -> tuple[np.ndarray, list[float], str]:
    """Newton-chord from ``x0`` with ``chord`` (None: forward differences at x0); a
    reused chord that diverges or stalls is recomputed once (coloured by the last
    Jacobian's ``pattern`` where given: a loop with slow modes, ``muscle_uneck_his``,
    stalls its reused chord at every candidate).  Returns (x, residuals, where the chord
    came from); the residual may still exceed FIXED_POINT_TOL."""
    if chord is None:
        chord = _Jacobian(probe, groups0, "forward").chord()

    def phi(x):
        return probe.pack(probe.tick(probe.unpack(x, groups0))[0])

    reused = chord_from.startswith("reused")
    # a reused chord is dropped as soon as it stalls (its convergence rate > 1/2); while it
    # converges it may take REUSED_CHORD_ITER steps: a tick each, against ~25 ticks and
    # the plan's Krylov subspace for a new chord (``muscle_uneck_his``: 0.1 a step from a
    # start 0.1-0.2 off, 10 steps to 1e-9)
    try:
        x, residuals = newton_fixed_point(phi, x0, chord.A, FIXED_POINT_TOL,
                                          correct=chord.newton_step,
                                          max_iter=REUSED_CHORD_ITER if reused else 8,
                                          stall_ratio=0.5 if reused else None)
        diverged = not np.all(np.isfinite(x))
    except RuntimeError:  # a reused chord far from this loop's: its step blew up (NaN)
        if not chord_from.startswith("reused"):
            raise
        x, residuals, diverged = x0, [np.inf], True
    if reused and (diverged or residuals[-1] > FIXED_POINT_TOL):
        # recompute where the reused chord got (if it got anywhere), else at the start
        start = x if not diverged and residuals[-1] < residuals[0] else x0
        chord = _Jacobian(probe, probe.unpack(start, groups0), "forward",
                          pattern=pattern, pattern_columns=pattern_columns).chord()
        chord_from += (", diverged: recomputed at the start" if diverged
                       else ", then the state it stalled at")
        # the chord of this map near its fixed point: linear convergence at ~0.05-0.1 an
        # iteration from a start 1e-1 off (measured, muscle_uneck_his), so 16 iterations
        x, more = newton_fixed_point(phi, start, chord.A, FIXED_POINT_TOL,
                                     correct=chord.newton_step, max_iter=16)
        residuals += more
    return x, residuals, chord_from


def linearize_fast(probe: LoopProbe, directions: dict, settle_s: float, scheme: str,
                   max_freq_hz: float, reuse: bool = True, colour: bool = True
                   ) -> LinearLoop:
    """The fast method (module docstring) on a built probe.  ``reuse``: the Newton chord
    and the fixed point of the last linearisation of the same state layout in this
    process are the start (no settling run; if Newton from there fails to reach
    FIXED_POINT_TOL, the loop is settled for ``settle_s`` and solved from there), else the
    loop settled for ``settle_s`` and a chord by forward differences there.  The fixed
    point is the same to FIXED_POINT_TOL either way (the results agree to ~1e-9 relative,
    not bit for bit; tested).  ``colour`` (with ``reuse``): the state columns of A and C
    one forward difference per colour of the last Jacobian's sparsity pattern
    (``linear_core.coloured_difference_columns``: ~half the ticks), checked by one
    directional difference and computed column by column where the check fails."""
    key = _layout_key(probe)
    cached = _CHORDS.get(key) if reuse else None
    chord = cached.chord if cached is not None else None
    pattern = cached.pattern if cached is not None else None
    pattern_columns = cached.columns if cached is not None else None
    x, beyond = None, False
    if cached is not None and cached.x_star is None:
        cached, start = None, f"settled for {settle_s} s (a continuum of fixed points)"
    if cached is not None:  # warm: Newton from the last fixed point, no settling run
        probe.settle(0.0)  # the clock at 0: the one-tick map is time-invariant (T1 at rest)
        groups0 = probe.get_full()
        x0 = cached.x_star

        try:  # a stalled chord is recomputed once where it stalled (_solve_fixed_point)
            x, residuals, chord_from = _solve_fixed_point(probe, groups0, x0, chord,
                                                          "reused", pattern, pattern_columns)
        except RuntimeError:  # a step left the plant's domain (NaN): settle instead
            x = None
        if x is not None and np.all(np.isfinite(x)) and residuals[-1] <= FIXED_POINT_TOL:
            start = "the last fixed point of this layout (warm)"
            # another equilibrium of the nonlinear loop (the head at a joint limit) is a
            # fixed point too, but not the one the run from the initial posture reaches
            if not probe.neck_within_limits(probe.unpack(x, groups0)):
                x, beyond = None, True
        else:
            x = None
    if x is None:
        if chord is None:
            start = f"settled for {settle_s} s"
        elif cached is not None:
            start = (f"settled for {settle_s} s (the warm start reached a fixed point "
                     "beyond the neck's SDF limits)" if beyond else
                     f"settled for {settle_s} s (the warm start did not converge)")
        probe.settle(settle_s)
        groups0 = probe.get_full()
        x0 = probe.pack(groups0)
        try:
            x, residuals, chord_from = _solve_fixed_point(
                probe, groups0, x0, chord, "reused" if chord is not None else "settled state",
                pattern, pattern_columns)
        except RuntimeError:  # a reused chord's step left the plant's domain: a fresh one
            if chord is None:
                raise
            x, residuals, chord_from = _solve_fixed_point(probe, groups0, x0, None,
                                                          "settled state")
    groups = probe.unpack(x, groups0)
    moved_by = float(np.max(np.abs(x - x0)))
    tau = probe.sample_phases(groups)
    basis = InputBasis.taylor(tau, max_freq_hz)
    jac = _Jacobian(probe, groups, scheme, directions, basis,
                    pattern if colour else None, pattern_columns)
    if reuse:
        _CHORDS[key] = _Warm(jac.chord(), x if _isolated_fixed_point(jac.A) else None,
                             jac.pattern, jac.columns)
    names, J, nominal = signal_jacobian(probe, jac.raw0)
    labels = probe.layout.labels
    N = jac.N
    r = jac.Q.shape[1]
    slices_full = probe.group_slices()
    state_labels = [labels[i] for i in N]
    group_slices, pos = {}, 0
    for name, sl in slices_full.items():
        if jac.P.size and sl.start == jac.P[0]:
            group_slices[name] = slice(len(N), len(N) + r)
            state_labels += [f"{name}:basis{k}" for k in range(r)]
        else:
            group_slices[name] = slice(pos, pos + sl.stop - sl.start)
            pos += sl.stop - sl.start
    info = {"fixed_point_residual": residuals[-1], "newton_residuals": residuals,
            "fixed_point_moved": moved_by, "scheme": scheme, "plan_basis": r,
            "plan_levels": jac.levels, "input_basis_order": basis.order,
            "max_freq_hz": max_freq_hz, "chord": chord_from, "start": start,
            "neck_q_rad": probe.neck_angles_rad(groups).tolist(),
            "neck_q_limits_rad": [probe.hns.hn.neck_q_lower.tolist(),
                                  probe.hns.hn.neck_q_upper.tolist()],
            "colouring": jac.colouring}
    return LinearLoop(scenario=probe.scenario, A=jac.A, B=jac.B, C_raw=jac.C_raw,
                      D_raw=jac.D, basis=basis, directions=directions, signal_names=names,
                      signal_jacobian=J, signal_nominal=nominal, x_star=x,
                      state_labels=state_labels, group_slices=group_slices,
                      full_labels=labels, full_slices=slices_full,
                      expand=jac.chord().expand if r else None, info=info,
                      controller=probe.hns.controller)
