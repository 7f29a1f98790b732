"""The paper's multi-collocation forecast horizon (Eq. 1): Radau IIA collocation.

T_H = {t0} U {t_k + Tsp tau_j | k < N, j = 1..d} U {t_N}, with tau_j in (0, 1]:
the right Radau points (tau_d = 1, so t_N is the last collocation point of the
last interval).  N = 10, Tsp = 40 ms, d = 4 gives 41 nodes over 0.4 s.
Order of the scheme: 2d - 1 (7 for d = 4).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre as L


def radau_points(d: int) -> np.ndarray:
    """Right Radau points on (0, 1]: roots of P_d(x) - P_{d-1}(x) mapped from [-1, 1]."""
    if d < 1:
        raise ValueError(f"collocation degree d must be >= 1, got {d}")
    c = np.zeros(d + 1)
    c[d] = 1.0
    c[d - 1] = -1.0
    x = np.sort(np.real(L.legroots(c)))
    return (x + 1.0) / 2.0


def _lagrange_basis(nodes: np.ndarray):
    """Polynomial coefficients (highest first) of each Lagrange basis polynomial."""
    polys = []
    for i, ti in enumerate(nodes):
        p = np.poly1d([1.0])
        for j, tj in enumerate(nodes):
            if j != i:
                p *= np.poly1d([1.0, -tj]) / (ti - tj)
        polys.append(p)
    return polys


@functools.cache
def _unit_basis(d: int) -> tuple:
    """The Lagrange basis on [0, tau_1..tau_d] (a pure function of d, built once: every
    MPC a fit builds needs it)."""
    return tuple(_lagrange_basis(np.concatenate([[0.0], radau_points(d)])))


@functools.cache
def _unit_matrices(d: int) -> tuple[np.ndarray, np.ndarray]:
    """(D (d, d+1), w (d,)) of ``CollocationScheme`` for degree d (copied out)."""
    basis, tau = _unit_basis(d), radau_points(d)
    D = np.array([[b.deriv()(t) for b in basis] for t in tau])
    w = np.array([b.integ()(1.0) - b.integ()(0.0) for b in basis])[1:]
    return D, w


@dataclass(frozen=True)
class CollocationScheme:
    """Radau IIA collocation on N intervals of length h with d points each.

    Attributes:
      tau: (d,) collocation points in (0, 1].
      D: (d, d+1) derivative matrix: dx/dtau at tau_j = sum_i D[j, i] x_i over the
         interval nodes [0, tau_1..tau_d].
      w: (d,) quadrature weights on [0, 1] at tau_j (sum to 1).
    """

    N: int = 10
    h: float = 0.04
    d: int = 4

    @property
    def tau(self) -> np.ndarray:
        return radau_points(self.d)

    @property
    def nodes_unit(self) -> np.ndarray:
        return np.concatenate([[0.0], self.tau])

    @property
    def D(self) -> np.ndarray:
        return _unit_matrices(self.d)[0].copy()

    @property
    def w(self) -> np.ndarray:
        return _unit_matrices(self.d)[1].copy()

    def forecast_times(self, t0: float = 0.0) -> np.ndarray:
        """T_H of Eq. 1: (N d + 1,) times."""
        k = np.arange(self.N)[:, None]
        inner = t0 + (k + self.tau[None, :]) * self.h
        return np.concatenate([[t0], inner.ravel()])

    def interpolation_matrix(self, times_rel: np.ndarray) -> np.ndarray:
        """Matrix P (len(times), N d + 1) evaluating the collocation polynomial.

        Node values X (N d + 1, n) -> P @ X at times relative to t0; times past the
        horizon extrapolate the last interval's polynomial.
        """
        basis = _unit_basis(self.d)
        P = np.zeros((len(times_rel), self.N * self.d + 1))
        for r, t in enumerate(times_rel):
            k = int(min(max(np.floor(t / self.h), 0), self.N - 1))
            s = t / self.h - k
            cols = [0 if k == 0 else k * self.d] + [k * self.d + j for j in range(1, self.d + 1)]
            for b, col in zip(basis, cols, strict=True):
                P[r, col] += b(s)
        return P

    def integrate_linear(self, A: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Collocation solution of xdot = A x from x0: (N d + 1, n) node values.

        Used to check the scheme against analytic solutions (tests).
        """
        n = len(x0)
        D = self.D
        X = [np.asarray(x0, float)]
        x_start = X[0]
        for _ in range(self.N):
            G = np.kron(D[:, 1:], np.eye(n)) - self.h * np.kron(np.eye(self.d), A)
            rhs = -np.kron(D[:, :1], np.eye(n)) @ x_start
            sol = np.linalg.solve(G, rhs).reshape(self.d, n)
            X.extend(sol)
            x_start = sol[-1]
        return np.array(X)
