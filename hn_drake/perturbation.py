"""Prescribed trunk (T1) motion: multisine generator, CSV loader, trajectories.

A ``TrunkMotion`` holds T1's six coordinates (x, y, z [m]; roll, pitch, yaw [rad],
intrinsic x-y-z) sampled on a uniform grid, and turns them into a C2 cubic
spline whose derivatives give the velocities and accelerations that the trunk
driver and the loggers need.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from pydrake.trajectories import PiecewisePolynomial

from hn_drake.plant import TRUNK_COORDS


@dataclass(frozen=True)
class MultisineSpec:
    """Random-phase multisine with lines on the period grid.

    Lines: ``num_lines`` frequencies log-spaced over [f_min_hz, f_max_hz], each
    rounded to a multiple of 1/period_s (duplicates dropped), equal amplitude in
    ``quantity`` ("acceleration": flat acceleration spectrum; the displacement
    follows by double integration, line by line).  ``rms`` is the RMS of that
    quantity over a whole period [m/s^2 or rad/s^2].  Phases uniform in [0, 2 pi)
    from ``seed``.
    """

    f_min_hz: float = 0.3
    f_max_hz: float = 8.0
    num_lines: int = 40
    period_s: float = 20.0
    rms: float = 0.35
    seed: int = 0
    quantity: str = "acceleration"

    def validate(self) -> None:
        if not (0 < self.f_min_hz < self.f_max_hz):
            raise ValueError(f"multisine band needs 0 < f_min < f_max, got "
                             f"{self.f_min_hz}, {self.f_max_hz}")
        if self.period_s <= 0 or self.num_lines < 1 or self.rms < 0:
            raise ValueError("multisine needs period_s > 0, num_lines >= 1, rms >= 0")
        if self.quantity != "acceleration":
            raise ValueError(f"multisine quantity {self.quantity!r} unknown; use 'acceleration'")
        if self.f_min_hz < 1.0 / self.period_s:
            raise ValueError(f"f_min_hz {self.f_min_hz} is below the period grid 1/period_s")

    def lines_hz(self) -> np.ndarray:
        self.validate()
        df = 1.0 / self.period_s
        f = np.geomspace(self.f_min_hz, self.f_max_hz, self.num_lines)
        k = np.unique(np.clip(np.round(f / df), 1, None).astype(int))
        return k * df

    def phases(self) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        return rng.uniform(0, 2 * np.pi, len(self.lines_hz()))

    def amplitude(self) -> float:
        """Amplitude per line of the multisine quantity (RMS = A sqrt(n/2))."""
        return self.rms * np.sqrt(2.0 / len(self.lines_hz()))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement, velocity, acceleration at times t (no fade-in)."""
        f = self.lines_hz()
        w = 2 * np.pi * f
        ph = self.phases()
        A = self.amplitude()
        arg = np.outer(t, w) + ph
        acc = A * np.sin(arg).sum(axis=1)
        vel = (-A / w * np.cos(arg)).sum(axis=1)
        pos = (-A / w**2 * np.sin(arg)).sum(axis=1)
        return pos, vel, acc


#: Default lateral perturbation; reasoning in data/README.md.
DEFAULT_LATERAL = MultisineSpec()


def _fade(t: np.ndarray, fade_s: float):
    """Raised-cosine fade-in window and its first two derivatives."""
    if fade_s <= 0:
        one = np.ones_like(t)
        return one, 0 * t, 0 * t
    s = np.clip(t / fade_s, 0, 1)
    inside = (t < fade_s).astype(float)
    w = 0.5 - 0.5 * np.cos(np.pi * s)
    dw = inside * 0.5 * np.pi / fade_s * np.sin(np.pi * s)
    ddw = inside * 0.5 * (np.pi / fade_s) ** 2 * np.cos(np.pi * s)
    return w, dw, ddw


@dataclass
class TrunkMotion:
    """T1 coordinates sampled uniformly: t (n,) [s], X (n, 6) [m, rad]."""

    t: np.ndarray
    X: np.ndarray
    description: str = ""

    def __post_init__(self):
        self.t = np.asarray(self.t, float)
        self.X = np.asarray(self.X, float)
        _check_time(self.t, "TrunkMotion")
        if self.X.shape != (len(self.t), 6) or not np.all(np.isfinite(self.X)):
            raise ValueError("TrunkMotion.X must be finite with shape (len(t), 6)")
        self._spline = None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def moved(self) -> list[str]:
        """Coordinates that move (beyond 1e-12)."""
        return [c for i, c in enumerate(TRUNK_COORDS) if np.ptp(self.X[:, i]) > 1e-12]

    def trajectory(self) -> PiecewisePolynomial:
        """C2 cubic spline of the six coordinates (zero end slopes are not imposed)."""
        if self._spline is None:
            self._spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                self.t, self.X.T, periodic_end_condition=False
            )
        return self._spline

    def sample(self, times: np.ndarray) -> np.ndarray:
        """(len(times), 18): [q, v, a] of T1 from the spline."""
        traj = self.trajectory()
        d1, d2 = traj.derivative(1), traj.derivative(2)
        tt = np.clip(times, self.t[0], self.t[-1])
        return np.array(
            [np.concatenate([traj.value(s)[:, 0], d1.value(s)[:, 0], d2.value(s)[:, 0]])
             for s in tt]
        )

    @staticmethod
    def still(duration: float, dt: float = 0.01) -> TrunkMotion:
        t = np.arange(0.0, duration + dt / 2, dt)
        return TrunkMotion(t, np.zeros((len(t), 6)), "no perturbation")

    @staticmethod
    def multisine(
        coord: str,
        spec: MultisineSpec,
        duration: float,
        dt: float = 0.002,
        fade_s: float = 1.0,
        sign: float = 1.0,
        axis_height_m: float = 0.0,
    ) -> TrunkMotion:
        """One coordinate driven by a multisine (faded in over ``fade_s``).

        For roll and pitch, ``axis_height_m`` puts the rotation axis that far above
        T1 (the paper's roll condition rotates about an axis aligned with the
        head), which adds the matching T1 translation.
        """
        if coord not in TRUNK_COORDS:
            raise ValueError(f"unknown trunk coordinate {coord!r}; use one of {TRUNK_COORDS}")
        t = np.arange(0.0, duration + dt / 2, dt)
        pos, _, _ = spec.evaluate(t)
        w, _, _ = _fade(t, fade_s)
        sig = sign * w * pos
        X = np.zeros((len(t), 6))
        i = TRUNK_COORDS.index(coord)
        X[:, i] = sig
        if coord in ("roll", "pitch") and axis_height_m != 0.0:
            # T1 = p_A + R (0 - p_A), p_A = (0, 0, H): a rotation about the raised axis.
            H = axis_height_m
            if coord == "roll":
                X[:, 1] = H * np.sin(sig)  # y
            else:
                X[:, 0] = -H * np.sin(sig)  # x
            X[:, 2] = H * (1 - np.cos(sig))
        return TrunkMotion(t, X, f"{coord} multisine {spec}")

    @staticmethod
    def from_csv(path: str | Path) -> TrunkMotion:
        """Reads a CSV with column ``t`` [s] and any of x y z [m], roll pitch yaw [rad]."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"trunk-motion CSV not found: {path}")
        df = pd.read_csv(path)
        cols = [c.strip() for c in df.columns]
        df.columns = cols
        if "t" not in cols:
            raise ValueError(f"{path}: missing time column 't' (columns: {cols})")
        unknown = [c for c in cols if c != "t" and c not in TRUNK_COORDS]
        if unknown:
            raise ValueError(
                f"{path}: unknown column(s) {unknown}; allowed: t, {', '.join(TRUNK_COORDS)}"
            )
        moving = [c for c in cols if c != "t"]
        if not moving:
            raise ValueError(f"{path}: no motion column; give any of {TRUNK_COORDS}")
        values = df[cols].apply(pd.to_numeric, errors="coerce")
        bad = values.isna().any()
        if bad.any():
            first = [c for c in cols if bad[c]]
            raise ValueError(f"{path}: NaN or non-numeric values in column(s) {first}")
        t = values["t"].to_numpy(float)
        _check_time(t, str(path))
        X = np.zeros((len(t), 6))
        for c in moving:
            X[:, TRUNK_COORDS.index(c)] = values[c].to_numpy(float)
        return TrunkMotion(t - t[0], X, f"from {path.name}")

    def to_csv(self, path: str | Path) -> None:
        df = pd.DataFrame(self.X, columns=list(TRUNK_COORDS))
        df.insert(0, "t", self.t)
        keep = ["t"] + (self.moved or ["y"])
        df[keep].to_csv(path, index=False, float_format="%.9g")


def _check_time(t: np.ndarray, where: str) -> None:
    if t.ndim != 1 or len(t) < 2:
        raise ValueError(f"{where}: time needs at least two samples")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: time column contains NaN or inf")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ValueError(f"{where}: time is not strictly increasing at sample {i + 1} "
                         f"(t={t[i]:.6g} -> {t[i + 1]:.6g})")
    # Uniform to 1e-6 relative: CSV rounding of a uniform grid stays well inside this.
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * max(dt.mean(), 1e-12) + 1e-9:
        raise ValueError(f"{where}: time is not uniformly sampled "
                         f"(steps from {dt.min():.6g} to {dt.max():.6g} s)")
