"""The linearised head-neck loop (``LinearLoop``, made by ``hn_drake.linear.linearize``).

x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k over one 10 ms tick (``hn_drake.linear``'s
docstring).  The model's state x is either the Context's whole numeric discrete state
(``method="full"``) or that state with the MPC's plan replaced by its coordinates c in an
orthonormal basis Q of the subspace the plan actually moves in (``method="fast"``: plan
deviation = Q c); ``full_state`` maps a model state to the Context's.  The input u_k is
T1's motion along a direction inside the tick, in one of two bases (``InputBasis``):

- "samples": u = [s(t_k + tau_j), s'(..), s''(..)] at every phase tau_j at which a system
  samples the motion (exact for any motion);
- "taylor": u = the coefficients c_m of s(t_k + tau) = sum_m c_m (tau / tau_s)^m, m <=
  order (exact for a sinusoid to ``TAYLOR_TOL`` up to ``max_freq_hz``; fewer inputs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hn_drake.errors import InputError
from hn_drake.linear_core import FrequencySolver, steady_states

#: The CNS tick [s] (the model's sample period).
TICK_S = 0.01
#: Truncation error accepted of the Taylor input basis (relative, of the input's samples):
#: 100x below the forward differences' own O(h) error (~1e-7 relative at the human
#: points, measured against central differences); order 12 at 10 Hz (1e-12 took 15).
TAYLOR_TOL = 1e-9
_PER = {"q": 0, "v": 1, "a": 2}


@dataclass
class InputBasis:
    """How the tick's input samples (q, v, a at the phases ``tau_s`` [s after t_k]) are
    parametrised: ``kind`` "samples" (n_u = 3 n_tau) or "taylor" (n_u = order + 1)."""

    kind: str
    tau_s: np.ndarray
    order: int = 0
    max_freq_hz: float = np.inf

    @property
    def tau_scale(self) -> float:
        return float(np.max(self.tau_s))

    @property
    def n_u(self) -> int:
        return 3 * len(self.tau_s) if self.kind == "samples" else self.order + 1

    @staticmethod
    def taylor(tau_s: np.ndarray, max_freq_hz: float) -> InputBasis:
        """The Taylor basis of the lowest order whose truncation error at
        ``max_freq_hz`` is below TAYLOR_TOL (of e^{x}, x = w tau_s: the acceleration's
        series, the shortest, decides)."""
        x = 2 * np.pi * float(max_freq_hz) * float(np.max(tau_s))
        order = 2
        while x ** (order - 1) / math.factorial(order - 1) * math.exp(x) > TAYLOR_TOL:
            order += 1
        return InputBasis("taylor", np.asarray(tau_s, float), order, float(max_freq_hz))

    def samples(self, j: int) -> np.ndarray:
        """Input j as the (n_tau, 3) samples (q, v, a per unit of the direction)."""
        out = np.zeros((len(self.tau_s), 3))
        if self.kind == "samples":
            out.reshape(-1)[j] = 1.0
            return out
        m, ts = j, self.tau_scale
        r = self.tau_s / ts
        out[:, 0] = r ** m
        out[:, 1] = m * r ** max(m - 1, 0) / ts if m >= 1 else 0.0
        out[:, 2] = m * (m - 1) * r ** max(m - 2, 0) / ts ** 2 if m >= 2 else 0.0
        return out

    def vector(self, freq_hz, per: str = "a") -> np.ndarray:
        """u (n_f, n_u): the input per unit complex amplitude of T1's driving quantity
        ``per`` ("a", "v", "q") at ``freq_hz`` [Hz], phase referred to t_k."""
        if per not in _PER:
            raise InputError(f"per must be one of {list(_PER)}, got {per!r}")
        f = np.atleast_1d(np.asarray(freq_hz, float))
        if np.any(np.abs(f) > self.max_freq_hz * (1 + 1e-12)):
            raise InputError(f"this linear loop's Taylor input basis is exact up to "
                             f"{self.max_freq_hz} Hz; linearise with max_freq_hz >= "
                             f"{np.max(np.abs(f))}")
        jw = 1j * 2 * np.pi * f[:, None]
        k = _PER[per]
        if self.kind == "samples":
            ph = np.exp(jw * self.tau_s[None, :])
            psi = np.stack([ph * jw ** (0 - k), ph * jw ** (1 - k), ph * jw ** (2 - k)],
                           axis=-1)
            return psi.reshape(len(f), -1)
        m = np.arange(self.order + 1)
        fact = np.array([math.factorial(i) for i in m], float)
        return (jw * self.tau_scale) ** m / fact * jw ** (-k)


@dataclass
class LinearLoop:
    """The linearised closed loop of a scenario (module docstring).

    A (n, n); B[dir] (n, n_u) and D_raw[dir] (n_raw, n_u) per input of ``basis`` (T1
    along the direction's unit [m or rad]); C_raw (n_raw, n) maps the state to the raw
    logged ports, ``signal_jacobian`` (n_signals, n_raw) the raw ports to the signals'
    columns ``signal_names``.  ``x_star`` is the Context's state at the fixed point (all
    live states; ``full_slices``, ``full_labels``); ``expand`` (n_full, n) maps a model
    state to it (None: identity, ``method="full"``).
    """

    scenario: object
    A: np.ndarray
    B: dict[str, np.ndarray]
    C_raw: np.ndarray
    D_raw: dict[str, np.ndarray]
    basis: InputBasis
    directions: dict[str, np.ndarray]
    signal_names: list[str]
    signal_jacobian: np.ndarray
    signal_nominal: np.ndarray
    x_star: np.ndarray
    state_labels: list[str]
    group_slices: dict[str, slice]
    full_labels: list[str]
    full_slices: dict[str, slice]
    expand: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    #: the controller system of the linearised diagram (its plan layout), or None
    controller: object = None
    _keep: np.ndarray | None = None
    _solver: FrequencySolver | None = None
    _transfers: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def tau_s(self) -> np.ndarray:
        """The phases [s after t_k] at which the systems sample T1's motion in a tick."""
        return self.basis.tau_s

    def full_state(self, X: np.ndarray) -> np.ndarray:
        """Model-state deviations (..., n) as deviations of the Context's state
        (..., n_full)."""
        return X if self.expand is None else X @ self.expand.T

    def signal_index(self, signal: str) -> int:
        if signal not in self.signal_names:
            raise InputError(f"unknown signal {signal!r}; the signals table has "
                             f"{self.signal_names}")
        return self.signal_names.index(signal)

    def C(self, signals: list[str] | None = None) -> np.ndarray:
        """Output matrix (n_y, n) of the signals named (all columns by default)."""
        return self._rows(signals) @ self.C_raw

    def D(self, direction: str, signals: list[str] | None = None) -> np.ndarray:
        """Feedthrough (n_y, n_u) of the signals named for ``direction``."""
        return self._rows(signals) @ self.D_raw[direction]

    def _rows(self, signals) -> np.ndarray:
        if signals is None:
            return self.signal_jacobian
        return self.signal_jacobian[[self.signal_index(s) for s in signals]]

    def input_vector(self, freq_hz, per: str = "a") -> np.ndarray:
        """u (n_f, n_u): the tick's input per unit complex amplitude of T1's driving
        quantity ``per`` ("a" acceleration, "v" velocity, "q" displacement) at
        ``freq_hz`` (s^-1), phase referred to t_k (``InputBasis.vector``)."""
        return self.basis.vector(freq_hz, per)

    def frf(self, direction: str, signals: list[str], freq_hz, per: str = "a") -> np.ndarray:
        """Complex FRF (n_f, n_y) of the 10 ms samples of ``signals`` per T1's driving
        quantity ``per`` along ``direction`` (a continuous sinusoid), at ``freq_hz``.

        Y = (C (zI - A)^-1 B u + D u) / z, z = e^{j w T}: the output sequence sampled at
        t_k (the logger's instants) of the loop driven by the sinusoid, as the multisine
        estimate (H1 over whole periods of the sampled signals) gives it at a line; it
        is the sum of the continuous output's aliases at the sampling instants, not the
        continuous output's own harmonic (they differ by the intra-tick ripple)."""
        self._check_direction(direction)
        f = np.atleast_1d(np.asarray(freq_hz, float))
        u = self.input_vector(f, per)
        keep = self.steady_states()
        Cy = self.C(signals)[:, keep]
        X = self.state_response(direction, f, u)
        z = np.exp(2j * np.pi * f * TICK_S)
        return (X[:, keep] @ Cy.T + u @ self.D(direction, signals).T) / z[:, None]

    def _check_direction(self, direction: str) -> None:
        if direction not in self.B:
            raise InputError(f"unknown input direction {direction!r}; linearised: "
                             f"{list(self.B)}")

    def state_response(self, direction: str, freq_hz, u) -> np.ndarray:
        """X (n_f, n): the model state's complex amplitude at t_k + THETA per input ``u``
        (``input_vector``) at ``freq_hz``, from (zI - A) X = B u on the states that
        matter in steady state (``steady_states``; the others are 0 there)."""
        self._check_direction(direction)
        f = np.atleast_1d(np.asarray(freq_hz, float))
        keep = self.steady_states()
        W = self._transfer(f)[direction]  # (n_f, n_keep, n_u)
        out = np.zeros((len(f), self.n), complex)
        out[:, keep] = np.einsum("fmk,fk->fm", W, np.asarray(u))
        return out

    def _transfer(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """{direction: (zI - A)^-1 B (n_f, n_keep, n_u)} on the steady states at
        ``freq_hz`` f: every direction's input columns in one factorisation a line (a fit
        asks the same lines for its FRFs and its regime check, of every axis)."""
        key = f.tobytes()
        if key not in self._transfers:
            keep = self.steady_states()
            if self._solver is None:
                self._solver = FrequencySolver(self.A[np.ix_(keep, keep)])
            names = list(self.B)
            R = np.hstack([self.B[d][keep] for d in names])
            W = self._solver.solve_columns(np.exp(2j * np.pi * f * TICK_S), R)
            if len(self._transfers) > 16:
                self._transfers.clear()
            k = np.cumsum([0] + [self.B[d].shape[1] for d in names])
            self._transfers[key] = {d: W[:, :, k[i]:k[i + 1]] for i, d in enumerate(names)}
        return self._transfers[key]

    def feedthrough(self, direction: str, u) -> np.ndarray:
        """D_raw u (n_f, n_raw): the raw ports' direct response to the input ``u``."""
        return np.asarray(u) @ self.D_raw[direction].T

    def steady_states(self) -> np.ndarray:
        """Indices of the states that matter in a steady state (``linear_core
        .steady_states``: e.g. the MPC's "started" flag, the PID's unused head-in-space
        integral are dropped).  Exact: the dropped states change no steady output."""
        if self._keep is None:
            Bs = np.concatenate(list(self.B.values()), axis=1)
            self._keep = steady_states(self.A, self.C_raw, Bs)
        return self._keep

    def poles(self, steady: bool = True) -> np.ndarray:
        """Eigenvalues of A (the closed-loop poles in z), largest magnitude first; of the
        steady states (``steady_states``) by default, else of the whole model state (with
        the dropped states' own memories, e.g. 1 for an unused integral).  The fast
        model's plan basis leaves out the plan's unreachable directions, whose poles are
        0 (its memory of its own past: nilpotent, tested)."""
        keep = self.steady_states() if steady else np.arange(self.n)
        lam = np.linalg.eigvals(self.A[np.ix_(keep, keep)])
        return lam[np.argsort(-np.abs(lam))]

    @property
    def spectral_radius(self) -> float:
        """max |pole| (steady states): < 1 for a stable loop; 1 - rho is the stability
        margin per tick."""
        return float(np.max(np.abs(self.poles())))
