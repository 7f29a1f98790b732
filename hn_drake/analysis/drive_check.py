"""The built-in drives through a candidate's linearised closed loop: will its neck stay
inside its joint limits? (issue 28, "stable by construction").

A fitted candidate can be stable (every pole inside the unit circle) and still let the
head drift under a sustained acceleration: a slow mode with a large gain (measured,
``muscle_uneck_his`` seed 3 of the joint fit: 61 deg of lower-neck roll per m/s^2 of
lateral acceleration at 0.01 Hz, against 6.5 for ``muscle_human``) takes the neck past
its SDF limits on the double lane change, which the human points (small multisines) never
show.  The linear loop predicts that in milliseconds: each built-in drive's T1
acceleration (``hn_drake.vehicle.MANOEUVRES``, turned into T1's own frame by the
vehicle's yaw), periodically extended with ``PAD_S`` of rest, through the loop's FRF
from T1's acceleration to every neck angle (lines up to ``MAX_HZ``), added to the
settled posture.  The fit (``human_fit.candidate_evaluation``) rejects a candidate whose
predicted deflection on any drive exceeds ``REJECT_RATIO`` of its room to a joint limit
(below); the time-domain standard experiments (``standard_experiments``) remain the
shipping test.

**Two baselines.**  A drive starts the neck at its passive equilibrium
(``Scenario.vehicle(start_settled=True)``), the loop is linearised about its settled
posture, and where the loop has a slow mode the two differ for the whole drive (measured:
``muscle_uneck_his`` candidates' upper pitch 11.9 deg at the start, 8.1 deg settled, a 53
s mode; the simulated stop-and-go is the linear response shifted by the 3.8 deg between
them, to within 0.5 deg).  The deflection is checked from both (``drive_margins``): the
slow mode moves the neck between them, so the worse of the two bounds it.

What the prediction leaves out: the drive's yaw rotation of T1 (the head turns with the
trunk; the linear loop is linearised upright and at rest) and the loop's nonlinearity at
the drives' 0.1-0.5 g (``bench/drive_check.md`` compares the prediction with the
simulated drives): where the neck nears its limits the linear deflection exceeds the
simulated one by up to 1.5x, so the fit rejects only a prediction beyond
``REJECT_RATIO`` of the room to the limit (a loop that drifts, not one that nears it).
It is a screen, not the test: a fit presses its best against the bound, and where the
linear loop under-predicts a joint the candidate at the bound leaves that limit in the
simulation (measured: ``muscle_uneck_his`` seed 1 of round 9, fitted with a bound of 1.0,
predicted 0.997 from the start posture; its simulated stop-and-go upper pitch runs up to
2.2 deg above the prediction while the lower pitch swings by 25 deg, and reaches the 20
deg limit).  ``shipping.ship_within_drives`` then ships the best archive candidate under
a tighter bound that passes the simulated drives.
"""

from __future__ import annotations

import functools

import numpy as np

from hn_drake.linear_model import TICK_S

#: Rest appended to a drive before its periodic extension [s]: the slowest settled mode
#: of the shipped loops has a 5.7 s time constant (the canals); 30 s is five of them.
PAD_S = 30.0
#: Highest line of the drive's spectrum used [Hz]: above it lies at most 5e-4 of the
#: energy of a built-in drive's main T1 acceleration (measured: the double lane change's
#: lateral; 1e-5 the stop-and-go's fore-aft).
MAX_HZ = 3.0
#: A candidate is rejected where a drive's predicted deflection from the settled or the
#: start posture exceeds this multiple of the room from that posture to the joint's SDF
#: limit.  Calibrated on ``bench/drive_check.md`` and the joint fits of round 8 (both
#: baselines): the linear deflection exceeds the simulated one by up to 1.53x near the
#: lower pitch and roll limits (``muscle_human``'s stop-and-go lower pitch, 40 vs 26 deg),
#: and the shipped configurations, all inside their limits in the simulation, predict at
#: most 1.08x their room; every ``muscle_uneck_his`` candidate that leaves a limit in the
#: simulated drives predicts >= 1.44x (its upper pitch on the stop-and-go, from the start
#: posture; 2.2-2.9x for the four seeds' bests).  1.25 lies between.  Where the linear
#: deflection is accurate (the upper pitch: within 0.5 deg of the simulation once the
#: baseline is right) a fit may ask for 1.0 (``FitSpec.drive_room_ratio``).
REJECT_RATIO = 1.25


@functools.cache
def drive_accelerations(name: str) -> np.ndarray:
    """T1's (fore-aft, lateral) acceleration (n, 2) [m/s^2] in T1's own heading frame,
    every 10 ms of the built-in drive ``name`` (``Scenario.vehicle(name)``'s T1 motion:
    the world-frame acceleration turned by minus the trunk's yaw)."""
    from hn_drake.scenario import Scenario

    motion = Scenario.vehicle(name, config="passive").trunk.motion()
    t = np.arange(0.0, motion.duration, TICK_S)
    X = motion.sample(t)
    a_w, yaw = X[:, 12:14], X[:, 5]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * a_w[:, 0] + s * a_w[:, 1], -s * a_w[:, 0] + c * a_w[:, 1]], 1)


@functools.cache
def _common_length() -> int:
    """Samples of the periodic extension shared by every drive: the longest plus PAD_S."""
    return max(len(drive_accelerations(m)) for m in drive_names()) + int(round(PAD_S /
                                                                                TICK_S))


def drive_names() -> list[str]:
    from hn_drake.vehicle import MANOEUVRES

    return list(MANOEUVRES.names())


#: Lines (log-spaced, lowest drive line to MAX_HZ) at which ``predicted_neck_angles``
#: solves the loop's FRF, interpolated (real and imaginary parts, linear in log f) onto
#: the drive's few hundred lines: the FRF is smooth there (its least damped mode has
#: zeta >= 0.07 above 1 Hz, the slow modes are real); one solve a line is the check's
#: cost (``exact=True``: every line solved; the two differ by < 0.5 deg, tested).
GRID_LINES = 48


def _frf(lin, axis: str, signals: tuple, f: np.ndarray, exact: bool) -> np.ndarray:
    if exact or len(f) <= GRID_LINES:
        return lin.frf(axis, list(signals), f, per="a")
    g = np.geomspace(f[0], f[-1], GRID_LINES)
    Hg = lin.frf(axis, list(signals), g, per="a")
    x, xg = np.log(f), np.log(g)
    return np.stack([np.interp(x, xg, Hg[:, i].real) + 1j * np.interp(x, xg, Hg[:, i].imag)
                     for i in range(Hg.shape[1])], axis=1)


def neck_frfs(lin, exact: bool = False) -> dict[str, np.ndarray]:
    """{axis: FRF (n_f, 5) from T1's acceleration along "x" / "y" to the neck angles
    (``NECK_JOINTS`` order) at the drives' lines (``_common_length``; 0 above MAX_HZ, the
    lowest line's real value at f = 0)}, for the axes ``lin`` has: one set for every
    drive."""
    from hn_drake.neck_sets import NECK_JOINTS

    f = np.fft.rfftfreq(_common_length(), TICK_S)
    keep = (f > 0) & (f <= MAX_HZ)
    signals = tuple(f"q_{j}" for j in NECK_JOINTS)
    out = {}
    for axis in ("x", "y"):
        if axis not in lin.B:
            continue
        H = np.zeros((len(f), len(signals)), complex)
        H[keep] = _frf(lin, axis, signals, f[keep], exact)
        # the lowest line's FRF for the mean (a drive's mean acceleration is near 0)
        H[0] = _frf(lin, axis, signals, f[1:2] / 100.0, True)[0].real
        out[axis] = H
    return out


def predicted_neck_angles(lin, name: str, exact: bool = False,
                          frfs: dict[str, np.ndarray] | None = None,
                          baseline_rad: np.ndarray | None = None) -> np.ndarray:
    """The neck angles (n, 5) [rad] (``NECK_JOINTS`` order) the linear loop ``lin``
    predicts over the built-in drive ``name`` (module docstring): the settled posture
    (or ``baseline_rad``, e.g. ``start_posture_rad``) plus the response to the drive's
    fore-aft (direction "x") and lateral ("y") acceleration, where ``lin`` has that
    direction (``frfs``: ``neck_frfs(lin, exact)`` if the caller has them)."""
    from hn_drake.neck_sets import NECK_JOINTS

    acc = drive_accelerations(name)
    n = _common_length()  # one set of lines for every drive: one solve a candidate
    frfs = neck_frfs(lin, exact) if frfs is None else frfs
    q0 = (lin.signal_nominal[[lin.signal_index(f"q_{j}") for j in NECK_JOINTS]]
          if baseline_rad is None else np.asarray(baseline_rad, float))
    dq = np.zeros((n, len(NECK_JOINTS)))
    for k, axis in enumerate(("x", "y")):
        if axis not in frfs or not np.any(acc[:, k]):
            continue
        A = np.fft.rfft(np.concatenate([acc[:, k], np.zeros(n - len(acc))]))
        dq += np.fft.irfft(A[:, None] * frfs[axis], n=n, axis=0)
    return q0[None, :] + dq[:len(acc) + int(round(10.0 / TICK_S))]


def start_posture_rad(lin) -> np.ndarray:
    """The neck angles (5,) [rad] a built-in drive starts from on ``lin``'s plant: its
    passive equilibrium (``Scenario.vehicle``'s ``start_settled``; the built-in drives
    start at rest, so T1's gravity is the plant's own)."""
    from hn_drake.neck_rules import passive_posture_rad

    return np.asarray(passive_posture_rad(lin.scenario.plant), float)


def drive_margins(lin, names=None) -> list[dict]:
    """Per built-in drive: the predicted neck angles' smallest distance to their SDF
    limits [rad] (negative: beyond), "within" (every joint inside), and the largest
    deflection as a multiple of the room to the limit on that side ("room_ratio", its
    joint, "room_baseline": "settled" or "start"), from the settled posture and from the
    drive's start posture alike (module docstring, *Two baselines*)."""
    from hn_drake.neck_sets import NECK_JOINTS

    lo, hi = (np.asarray(v, float) for v in lin.info["neck_q_limits_rad"])
    baselines = {"settled": np.asarray(lin.info["neck_q_rad"], float),
                 "start": start_posture_rad(lin)}
    frfs = neck_frfs(lin)
    out = []
    for name in drive_names() if names is None else names:
        worst = None
        for label, q0 in baselines.items():
            q = predicted_neck_angles(lin, name, frfs=frfs, baseline_rad=q0)
            margin = np.minimum(q - lo[None, :], hi[None, :] - q).min(axis=0)
            with np.errstate(divide="ignore"):
                ratio = np.maximum((q.max(0) - q0) / (hi - q0), (q0 - q.min(0)) / (q0 - lo))
            j, k = int(np.argmin(margin)), int(np.argmax(ratio))
            row = {"drive": name, "margin_rad": float(margin[j]), "joint": NECK_JOINTS[j],
                   "within": bool(margin[j] > 0.0), "room_ratio": float(ratio[k]),
                   "room_joint": NECK_JOINTS[k], "room_baseline": label}
            if worst is None:
                worst = row
                continue
            if row["margin_rad"] < worst["margin_rad"]:
                worst |= {k_: row[k_] for k_ in ("margin_rad", "joint", "within")}
            if row["room_ratio"] > worst["room_ratio"]:
                worst |= {k_: row[k_] for k_ in ("room_ratio", "room_joint", "room_baseline")}
        out.append(worst)
    return out


def loop_rejection(lin, flat: dict, unstable_radius: float, drive_check: bool = True,
                   reject_ratio: float = REJECT_RATIO) -> str:
    """Why a fit rejects the candidate whose linear loop is ``lin`` ("" where it does
    not): an unstable loop (spectral radius above ``unstable_radius``), or (with
    ``drive_check``) a built-in drive whose predicted deflection exceeds ``reject_ratio``
    of the room to a joint limit.  Writes the spectral radius and the largest room ratio
    into ``flat`` (the candidate's record in the archive)."""
    flat["spectral_radius"] = rho = float(lin.spectral_radius)
    if rho > unstable_radius:
        return f"unstable closed loop (spectral radius {rho:.6f})"
    if not drive_check:
        return ""
    worst = max(drive_margins(lin), key=lambda m: m["room_ratio"])
    flat["drive_room_ratio"] = worst["room_ratio"]
    if worst["room_ratio"] > reject_ratio:
        return (f"drifts on the {worst['drive']}: the linear loop's {worst['room_joint']} "
                f"deflection is {worst['room_ratio']:.2f} x its room to the joint limit "
                f"(> {reject_ratio}, hn_drake.analysis.drive_check)")
    return ""


def room_excess(flat: dict, bound: float) -> float | None:
    """How far a candidate's largest predicted deflection (``flat["drive_room_ratio"]``,
    written by ``loop_rejection``) exceeds ``bound`` [multiples of the room to a joint
    limit]: 0 within it, None where the check did not run (a failure, an unstable loop)."""
    ratio = flat.get("drive_room_ratio")
    return None if ratio is None else max(0.0, float(ratio) - bound)


def rejected_score(excess: float, floor: float, ceiling: float) -> float:
    """The fit's score of a candidate the drive check rejects by ``excess`` > 0: rising
    from ``floor`` towards ``ceiling`` (a failure's penalty), so CMA-ES ranks every such
    candidate after every feasible one and the less infeasible first: a search pressed
    against the drives is pushed back inside rather than told only "no"."""
    return floor + (ceiling - floor) * excess / (1.0 + excess)
