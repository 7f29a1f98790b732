"""Vehicle motion in: from a vehicle's seat motion to the T1 trajectory of the head-neck model.

A drive is the motion of the seat reference point: its kinematic acceleration and the
vehicle's angular velocity, both in vehicle axes, sampled on a uniform time grid.  It comes
from a log (:meth:`Drive.from_csv`: kinematic accelerations or an IMU's specific force,
logger column names and units mapped) or from a built-in manoeuvre
(:func:`single_lane_change`, :func:`double_lane_change`, :func:`slalom`,
:func:`stop_and_go`).  :func:`add_body_motion` adds the sprung mass's roll and pitch
(:class:`BodyMotionConfig`) to a drive without them.  :func:`drive_to_t1` integrates a
drive to the T1 coordinates that the prescribed-trunk plant follows.

Frames
------
V (vehicle axes): x forward, y left, z up (the ISO 8855 vehicle axis system).
W (the model's world frame): inertial, z up (gravity (0, 0, -9.81) m/s^2), x along the
    vehicle's heading at t = 0, y left.  The vehicle's initial attitude R_WV(0) is
    Ry(pitch0) Rx(roll0) (ISO 8855 z-y-x angles with zero yaw) from ``Drive.attitude0_rad``:
    zero (level ground, the default for kinematic drives) or, for an IMU log, the tilt its
    still start implies.  For ``drift="detrend"`` and ``"highpass"`` W translates with the
    vehicle's initial velocity v0.  A frame in uniform translation is inertial, and the
    head-neck dynamics depend only on accelerations and relative positions (Galilean
    invariance), so removing v0 t changes nothing the model feels while it keeps the
    positions of steady driving bounded.  Its origin is T1's position at t = 0, so X's
    position starts at zero, where the plant puts T1.

T1 coordinates: X (n, 6) = [x, y, z (m), roll, pitch, yaw (rad)] with
R_WT = Rx(roll) Ry(pitch) Rz(yaw) (intrinsic x-y-z, :func:`hn_drake.plant.rot_intrinsic_xyz`),
the order of :data:`hn_drake.plant.TRUNK_COORDS`.

Assumption (default, as in the lab experiment where the torso is strapped to the seat):
T1 is carried rigidly by the seat, i.e. R_WT = R_WV and T1 sits at a fixed offset from
the seat reference point; ``seat_to_t1_tf`` lets a user put a seat-to-T1 transmissibility
in between.  The occupant faces forward (T1 axes = vehicle axes at rest).
"""

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import InitVar, dataclass, field
from pathlib import Path

import numpy as np
from scipy import signal

from hn_drake.csv_input import check_time, read_columns
from hn_drake.plant import TRUNK_COORDS, rpy_intrinsic_xyz

# X's columns follow the plant's trunk coordinates; fail loudly if that contract changes.
assert TRUNK_COORDS == ("x", "y", "z", "roll", "pitch", "yaw"), TRUNK_COORDS

#: Standard gravity [m/s^2], the plant's default |g|.
G_MPS2 = 9.81
#: A drive needs at least this many samples and this duration [s].  Assumption: shorter
#: files are almost always truncated logs, and a 1 s drive is already shorter than the
#: head-neck model's settling time.
MIN_SAMPLES = 10
MIN_DURATION_S = 1.0
ACC_COLUMNS: tuple[str, ...] = ("ax", "ay", "az")
RATE_COLUMNS: tuple[str, ...] = ("wx", "wy", "wz")
CSV_COLUMNS: tuple[str, ...] = ("t", *ACC_COLUMNS, *RATE_COLUMNS)
#: Order of the Butterworth high-pass of ``drift="highpass"`` (run forward and backward).
HIGHPASS_ORDER = 2
DRIFT_METHODS: tuple[str, ...] = ("detrend", "highpass", "none")

#: How a drive's accelerations are to be read: ``"kinematic"`` (a = d2p/dt2, a vehicle at
#: rest reads 0) or ``"specific_force"`` (what an accelerometer measures, f = a - g: a
#: level vehicle at rest reads +9.81 m/s^2 on z).
ACCEL_KINDS: tuple[str, ...] = ("kinematic", "specific_force")
#: Standard gravity [m/s^2], the value of the unit "g" (3rd CGPM 1901; ISO 80000-3), by
#: which logs in g are converted.  Gravity itself is removed with the log's own reading of
#: it (see :class:`Drive`) or with :data:`G_MPS2`.
STANDARD_GRAVITY_MPS2 = 9.80665
#: Acceleration units of a log and their factor to m/s^2.
ACCEL_UNITS: dict[str, float] = {"m/s2": 1.0, "m/s^2": 1.0, "g": STANDARD_GRAVITY_MPS2}
#: Angular-rate units of a log and their factor to rad/s.
RATE_UNITS: dict[str, float] = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
#: A specific-force log without a given initial attitude must start still (standing or
#: driving straight at constant speed) for this long [s]: its mean specific force over
#: it gives the direction and size of gravity in vehicle axes.
STILL_START_S = 1.0
#: How a drive's gyroscope bias is handled: ``"none"`` (the rates as logged) or
#: ``"still_start"`` (the mean rate of the first :data:`STILL_START_S` s, when the vehicle
#: does not turn, is the bias, and is subtracted from every sample).  A MEMS gyroscope's
#: uncalibrated zero-rate offset of even 0.1 deg/s tilts the integrated attitude by 6 deg
#: a minute, which leaks g sin(6 deg) = 1 m/s^2 of gravity into the horizontal
#: acceleration of a specific-force log.
GYRO_BIAS_METHODS: tuple[str, ...] = ("none", "still_start")
#: Relative tolerance on |mean specific force| of the still start against G_MPS2.
#: Assumption: accelerometer scale errors are ~1 %; 10 % means wrong units or a start
#: that is not still (a sustained 0.46 g).
STILL_GRAVITY_RTOL = 0.10
#: A drive declared kinematic whose mean a_z lies in this band [g] is refused: a road
#: vehicle's mean vertical kinematic acceleration over a drive is ~0 (it starts and ends on
#: the road), so a mean near +-1 g is gravity in an accelerometer's specific force.
KINEMATIC_GUARD_G: tuple[float, float] = (0.5, 1.5)

#: ISO 3888-1 (double lane change) section lengths [m]: entry lane, transition, offset
#: lane, transition, exit lane (two sections; total 125 m).  Lane widths: see
#: :func:`iso3888_gates`.
ISO3888_1_SECTIONS_M: tuple[float, ...] = (15.0, 30.0, 25.0, 25.0, 15.0, 15.0)
#: ISO 3888-2 (obstacle avoidance) section lengths [m] (total 61 m, the length the
#: standard's text states).
ISO3888_2_SECTIONS_M: tuple[float, ...] = (12.0, 13.5, 11.0, 12.5, 12.0)
#: Width of the car the ISO 3888 lanes are laid out for [m].  Assumption: a mid-size
#: passenger car's body width (without mirrors).
ISO3888_VEHICLE_WIDTH_M = 1.8
#: Slalom cone spacing [m]: the default of the MathWorks Simscape Vehicle Templates
#: slalom (sm_car_scenedata_slalom.m / sm_car_maneuverdata_slalom.m: 18 m, 8 cones).
SLALOM_CONE_SPACING_M = 18.0


# --------------------------------------------------------------------------- the drive


@dataclass
class Drive:
    """Motion of the seat reference point, sampled on a uniform time grid.

    t: (n,) [s], uniform, starting at 0 (:meth:`from_arrays` and :meth:`from_csv` shift it).
    acc_V: (n, 3) [m/s^2] acceleration of the seat reference point in vehicle axes (x
        forward, y left, z up), read as ``accel`` says.  After construction it is always
        the kinematic acceleration: gravity NOT included, a vehicle standing still reads 0.
    w_V: (n, 3) [rad/s] angular velocity of the vehicle in vehicle axes (body-frame rates,
        what a gyroscope fixed to the vehicle reads).
    description: free text (where the drive came from).
    v0_V: (3,) [m/s] velocity of the seat reference point at t = 0 in vehicle axes.  Only
        ``drift="none"`` uses it (a measured log rarely knows it; leave it zero then).
    attitude0_rad: (roll, pitch) [rad] of the vehicle at t = 0 relative to level ground,
        ISO 8855 z-y-x angles with zero yaw: R_WV(0) = Ry(pitch) Rx(roll) (roll > 0: right
        side down, pitch > 0: nose down).  None: level (0, 0) for a kinematic drive, the
        still start's tilt for a specific-force one.  T1 starts with this attitude.
    accel: ``"kinematic"`` (default) or ``"specific_force"`` (:data:`ACCEL_KINDS`).
        Default kinematic because every built-in manoeuvre and every drive written by
        :meth:`to_csv` is kinematic, and a specific-force log given as kinematic is caught
        (below) while the reverse mistake could not be.  ``"specific_force"``: acc_V is
        an accelerometer's f = a - g (about +9.81 on z at rest); gravity is removed with
        the attitude R_WV(t) = R_WV(0) R(t) that :func:`drive_to_t1` integrates from w_V
        (the same function): a_V = f_V + R_WV^T g_W, g_W = (0, 0, -g).  Without
        ``attitude0_rad`` the drive must start still (unaccelerated: standing, or straight
        at constant speed) for :data:`STILL_START_S`: the mean specific force f0 of that
        second gives roll0 = atan2(f0y, f0z), pitch0 = atan2(-f0x, sqrt(f0y^2 + f0z^2)) and
        g = |f0| (the log's own reading of gravity, which absorbs the sensor's scale error
        and the local gravity; a tilt and a sustained acceleration cannot be told apart,
        hence the still start).  With ``attitude0_rad`` given, g = :data:`G_MPS2`.  The
        log as read stays in ``specific_force_V``.
    gyro_bias: ``"none"`` (default: a drive's rates are used as given; the built-in
        manoeuvres and simulated logs have no bias, and a log that does not start still
        would be corrupted) or ``"still_start"`` (:data:`GYRO_BIAS_METHODS`: the mean of
        w_V over the first :data:`STILL_START_S` s is subtracted, before any attitude is
        integrated; the drive must not turn then).  The bias removed is ``gyro_bias_V``
        [rad/s] (zeros for "none").

    At least :data:`MIN_SAMPLES` samples over :data:`MIN_DURATION_S` s; every value finite.
    A drive declared kinematic whose mean a_z is near +-1 g (:data:`KINEMATIC_GUARD_G`) is
    refused: that is an IMU's specific force (declare it ``accel="specific_force"``).
    """

    t: np.ndarray
    acc_V: np.ndarray
    w_V: np.ndarray
    description: str = ""
    v0_V: np.ndarray = field(default_factory=lambda: np.zeros(3))
    attitude0_rad: np.ndarray | None = None
    accel: InitVar[str] = "kinematic"
    gyro_bias: InitVar[str] = "none"
    specific_force_V: np.ndarray | None = field(default=None, init=False, repr=False)
    gyro_bias_V: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False,
                                    repr=False)

    def __post_init__(self, accel: str, gyro_bias: str) -> None:
        self.t = check_time(self.t, what="drive", min_samples=MIN_SAMPLES,
                            min_duration_s=MIN_DURATION_S)
        if self.t[0] != 0.0:
            raise ValueError(f"t must start at 0 s (got {self.t[0]:g} s); "
                             "Drive.from_arrays shifts it")
        n = self.t.size
        self.acc_V = _check_signal(self.acc_V, n, "acc_V", ACC_COLUMNS)
        self.w_V = _check_signal(self.w_V, n, "w_V", RATE_COLUMNS)
        v0 = np.asarray(self.v0_V, dtype=float)
        if v0.shape != (3,) or not np.all(np.isfinite(v0)):
            raise ValueError(f"v0_V must be 3 finite numbers [m/s], got {self.v0_V!r}")
        self.v0_V = v0
        if accel not in ACCEL_KINDS:
            raise ValueError(f"accel must be one of {ACCEL_KINDS}, got {accel!r}")
        if gyro_bias not in GYRO_BIAS_METHODS:
            raise ValueError(f"gyro_bias must be one of {GYRO_BIAS_METHODS}, got {gyro_bias!r}")
        if gyro_bias == "still_start":
            self.gyro_bias_V = _still_mean(self.t, self.w_V)
            self.w_V = self.w_V - self.gyro_bias_V
            bias = ", ".join(f"{b:.3g}" for b in np.degrees(self.gyro_bias_V))
            self.description += f" (gyro bias ({bias}) deg/s of the still start removed)"
        attitude = None if self.attitude0_rad is None else _check_attitude(self.attitude0_rad)
        if accel == "kinematic":
            _guard_kinematic(self.acc_V)
            self.attitude0_rad = np.zeros(2) if attitude is None else attitude
            return
        f = self.acc_V
        if attitude is None:
            attitude, g = _still_start(self.t, f)
        else:
            g = G_MPS2
        self.specific_force_V, self.attitude0_rad = f, attitude
        R = _attitude(self.w_V, self.dt, attitude)
        self.acc_V = f - g * R[:, 2, :]  # + R_VW (0, 0, -g): R_VW's last column is R_WV's row
        roll, pitch = np.degrees(attitude)
        self.description += (f" (specific force, {g:.4g} m/s^2 of gravity removed; initial "
                             f"roll {roll:.2f} deg, pitch {pitch:.2f} deg)")

    @property
    def dt(self) -> float:
        """Sample interval [s]."""
        return float(self.t[-1] / (self.t.size - 1))

    @property
    def fs_hz(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Duration t[-1] - t[0] [s]."""
        return float(self.t[-1])

    @classmethod
    def from_arrays(cls, t, acc_V=None, w_V=None, description: str = "",
                    v0_V=(0.0, 0.0, 0.0), attitude0_rad=None,
                    accel: str = "kinematic", gyro_bias: str = "none") -> "Drive":
        """A drive from arrays; a missing acc_V or w_V is zero, t is shifted to start at 0.

        A specific-force drive needs acc_V (gravity is in it)."""
        t = np.asarray(t, dtype=float)
        if acc_V is None and w_V is None:
            raise ValueError("no motion: give acc_V and/or w_V")
        if acc_V is None and accel == "specific_force":
            raise ValueError("accel='specific_force' needs acc_V (the specific force)")
        if t.ndim != 1:
            raise ValueError(f"t must be one-dimensional, got shape {t.shape}")
        zeros = np.zeros((t.size, 3))
        return cls(t - t[0] if t.size else t, zeros if acc_V is None else acc_V,
                   zeros if w_V is None else w_V, description, v0_V, attitude0_rad, accel,
                   gyro_bias)

    @classmethod
    def from_csv(cls, path: str | Path, accel: str = "kinematic", accel_units: str = "m/s2",
                 rate_units: str = "rad/s", columns: Mapping[str, str] | None = None,
                 attitude0_rad: Sequence[float] | None = None,
                 gyro_bias: str = "none") -> "Drive":
        """Read a drive log.

        Format: comma-separated, one header line naming the columns, then one row per
        sample.  Columns: ``t`` [s] (required) and any of ``ax ay az`` (acceleration, read
        as ``accel`` says: kinematic by default, or an IMU's specific force) and ``wx wy
        wz`` (angular velocity); at least one of these, missing ones are zero.  Names are
        case-insensitive, blank lines are skipped.  Lines starting with ``#`` are
        comments; ``# description: "..."`` (a JSON string), ``# v0_V_mps: vx, vy, vz``
        and ``# attitude0_rad: roll, pitch`` set those fields (:meth:`to_csv` writes them;
        an ``attitude0_rad`` argument overrides the file's; ``gyro_bias`` as in
        :class:`Drive`).  t is shifted to start at 0
        and must be strictly increasing and uniform to 1e-6 relative (resample a log onto
        a uniform grid first, and give the time since the log's start: absolute epoch
        seconds lose that precision in float64).

        accel_units: ``"m/s2"`` (or ``"m/s^2"``) or ``"g"`` (x :data:`STANDARD_GRAVITY_MPS2`).
        rate_units: ``"rad/s"`` or ``"deg/s"``.
        columns: {name: the logger's column} for names in ``t ax ay az wx wy wz``, e.g.
            ``{"ax": "AccX", "wz": "GyroZ", "t": "Time"}`` (matched case-insensitively).
            With a mapping, the file's other columns (temperature, magnetometer, ...) are
            ignored unless they already carry one of the names above; without one, an
            unknown column is an error.

        Raises FileNotFoundError for a missing file and one ValueError naming the problem
        for: no header, missing ``t``, unknown or duplicate column, a mapped column the
        file lacks, no motion column, a row with the wrong number of fields, a
        non-numeric or NaN/inf value (column and sample named), time not strictly
        increasing (sample named), non-uniform time, a drive shorter than
        :data:`MIN_SAMPLES` samples or :data:`MIN_DURATION_S` s, an unknown unit or
        ``accel``, and the checks of :class:`Drive` (a kinematic log reading +-1 g on z).
        """
        path = Path(path)
        where = f"{path}: "
        acc_scale = _unit(accel_units, ACCEL_UNITS, "accel_units")
        rate_scale = _unit(rate_units, RATE_UNITS, "rate_units")
        meta: dict[str, object] = {}
        cols = read_columns(path, CSV_COLUMNS, what="drive", columns=columns,
                            needs_one_of=ACC_COLUMNS + RATE_COLUMNS,
                            comment=lambda line, lineno: _parse_comment(line, meta, where,
                                                                         lineno),
                            min_samples=MIN_SAMPLES, min_duration_s=MIN_DURATION_S)
        t = cols["t"]
        n = t.size
        acc = np.column_stack([cols.get(c, np.zeros(n)) for c in ACC_COLUMNS])
        w = np.column_stack([cols.get(c, np.zeros(n)) for c in RATE_COLUMNS])
        if acc_scale != 1.0:
            acc = acc * acc_scale
        if rate_scale != 1.0:
            w = w * rate_scale
        if attitude0_rad is None:
            attitude0_rad = meta.get("attitude0_rad")
        try:
            return cls(t - t[0], acc, w, str(meta.get("description", f"log {path.name}")),
                       meta.get("v0_V", np.zeros(3)), attitude0_rad, accel, gyro_bias)
        except ValueError as e:
            raise ValueError(f"{where}{e}") from None

    def to_csv(self, path: str | Path) -> Path:
        """Write the drive in the format :meth:`from_csv` reads (17 significant digits,
        so the round trip is exact; the kinematic acceleration, with the initial attitude
        when it is not level).  Returns the path."""
        path = Path(path)
        data = np.column_stack([self.t, self.acc_V, self.w_V])
        lines = [f"# description: {json.dumps(self.description)}",
                 "# v0_V_mps: " + ", ".join(f"{v:.17g}" for v in self.v0_V)]
        if np.any(self.attitude0_rad != 0.0):
            lines.append("# attitude0_rad: " + ", ".join(f"{v:.17g}" for v in self.attitude0_rad))
        lines.append(",".join(CSV_COLUMNS))
        lines += [",".join(f"{v:.17g}" for v in row) for row in data]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path


def _unit(name: str, table: Mapping[str, float], what: str) -> float:
    if name not in table:
        raise ValueError(f"{what} must be one of {sorted(table)}, got {name!r}")
    return table[name]


def _check_attitude(attitude) -> np.ndarray:
    a = np.asarray(attitude, dtype=float)
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) >= np.pi / 2):
        raise ValueError("attitude0_rad must be (roll, pitch): 2 finite angles [rad] within "
                         f"+-pi/2, got {attitude!r}")
    return a


def _guard_kinematic(acc_V: np.ndarray) -> None:
    mean_az = float(np.mean(acc_V[:, 2]))
    low, high = KINEMATIC_GUARD_G
    if low * G_MPS2 <= abs(mean_az) <= high * G_MPS2:
        raise ValueError(
            f"the drive is declared kinematic but its mean a_z is {mean_az:+.2f} m/s^2, "
            f"about {'+' if mean_az > 0 else '-'}1 g: that is an accelerometer's specific "
            "force (f = a - g, +9.81 m/s^2 on z at rest), not a kinematic acceleration; "
            "declare it with --accel specific_force (accel='specific_force'), which "
            "removes gravity")


def _still_mean(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The mean of samples x (n, 3) over the drive's still start, t <= STILL_START_S."""
    return np.mean(x[t <= STILL_START_S], axis=0)


def _still_start(t: np.ndarray, f_V: np.ndarray) -> tuple[np.ndarray, float]:
    """Initial (roll, pitch) [rad] and |g| [m/s^2] from the mean specific force of the first
    :data:`STILL_START_S` s (a still vehicle reads f = -g)."""
    f0 = _still_mean(t, f_V)
    g = float(np.linalg.norm(f0))
    if abs(g - G_MPS2) > STILL_GRAVITY_RTOL * G_MPS2:
        raise ValueError(
            f"specific force: the first {STILL_START_S:g} s read a mean |f| of {g:.3g} m/s^2, "
            f"not ~{G_MPS2:g} (1 g at rest): check the acceleration units (--accel-units) or "
            "that the log starts still (standing, or straight at constant speed); otherwise "
            "give the initial attitude (attitude0_rad)")
    return np.array([math.atan2(f0[1], f0[2]), math.atan2(-f0[0], math.hypot(f0[1], f0[2]))]), g


def _check_signal(x, n: int, name: str, columns: Sequence[str]) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (n, 3):
        raise ValueError(f"{name} must have shape ({n}, 3), got {x.shape}")
    bad = np.argwhere(~np.isfinite(x))
    if bad.size:
        k, j = bad[0]
        raise ValueError(f"column '{columns[j]}' is NaN/inf at sample {k}")
    return x


def _parse_comment(line: str, meta: dict[str, object], where: str, lineno: int) -> None:
    key, _, value = line.lstrip("#").partition(":")
    key, value = key.strip().lower(), value.strip()
    if key == "description":
        try:
            meta["description"] = str(json.loads(value))
        except json.JSONDecodeError:
            meta["description"] = value  # plain text written by hand
    elif key in ("v0_v_mps", "attitude0_rad"):
        size, field_name = (3, "v0_V") if key == "v0_v_mps" else (2, "attitude0_rad")
        try:
            vector = np.array([float(v) for v in value.split(",")])
        except ValueError:
            vector = np.array([])
        if vector.shape != (size,) or not np.all(np.isfinite(vector)):
            raise ValueError(f"{where}line {lineno}: {line.lstrip('#').split(':')[0].strip()} "
                             f"needs {size} numbers, got {value!r}")
        meta[field_name] = vector


# ------------------------------------------------------------------- built-in manoeuvres


def _smoothstep5(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic blend 10u^3 - 15u^4 + 6u^5 from 0 to 1 on u in [0, 1] and its first two
    derivatives; slope and curvature vanish at both ends, so a path built from it is C2."""
    u = np.clip(u, 0.0, 1.0)
    return (u**3 * (10.0 - 15.0 * u + 6.0 * u**2), 30.0 * u**2 * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


Shape = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class _Path:
    """A planar path y(x) [m] on x in [0, length_x], straight along x beyond its end.

    shape(x) returns y, dy/dx, d2y/dx2; it must be C2 with y' = y'' = 0 at both ends.
    """

    shape: Shape
    length_x: float

    def arc_length(self, step_m: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
        """(x, s) on a fine grid: arc length s(x) = int sqrt(1 + y'^2) dx [m]."""
        x = np.linspace(0.0, self.length_x, max(int(self.length_x / step_m), 2) + 1)
        slope = self.shape(x)[1]
        return x, _cumint(np.sqrt(1.0 + slope**2), x[1] - x[0])


def _blend_path(transitions: Sequence[tuple[float, float, float]], length_x: float) -> _Path:
    """Sum of quintic lateral transitions (x_start [m], length [m], dy [m])."""

    def shape(x):
        y, y1, y2 = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
        for x0, length, dy in transitions:
            s, s1, s2 = _smoothstep5((x - x0) / length)
            y, y1, y2 = y + dy * s, y1 + dy * s1 / length, y2 + dy * s2 / length**2
        return y, y1, y2

    return _Path(shape, length_x)


def _follow_path(path: _Path, t: np.ndarray, s: np.ndarray, v: np.ndarray,
                 dvdt: np.ndarray, description: str) -> Drive:
    """The drive of a vehicle following ``path`` with no side-slip: arc length s(t) [m],
    speed v(t) [m/s] and dv/dt [m/s^2] at the samples t [s].

    With the vehicle's x axis tangent to the path the vehicle-axis quantities are exact:
    a_V = (dv/dt, v^2 kappa, 0), w_V = (0, 0, v kappa), kappa = y'' / (1 + y'^2)^1.5.
    """
    x_grid, s_grid = path.arc_length()
    x = np.where(s <= s_grid[-1], np.interp(s, s_grid, x_grid),
                 path.length_x + (s - s_grid[-1]))
    _, y1, y2 = path.shape(x)
    kappa = y2 / (1.0 + y1**2) ** 1.5
    zero = np.zeros_like(t)
    acc = np.column_stack([dvdt, v**2 * kappa, zero])
    w = np.column_stack([zero, zero, v * kappa])
    return Drive(t, acc, w, description, v0_V=(float(v[0]), 0.0, 0.0))


def _constant_speed(path: _Path, speed_mps: float, fs_hz: float, description: str) -> Drive:
    """Follow ``path`` from x = 0 to its end at constant speed."""
    _check_positive(speed_mps=speed_mps, fs_hz=fs_hz)
    s_total = path.arc_length()[1][-1]
    t = np.arange(int(math.floor(s_total / speed_mps * fs_hz)) + 1) / fs_hz
    v = np.full_like(t, speed_mps)
    return _follow_path(path, t, speed_mps * t, v, np.zeros_like(t), description)


def _check_positive(**values: float) -> None:
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be > 0, got {value!r}")


def _lead(speed_mps: float, lead_in_s: float, lead_out_s: float) -> tuple[float, float]:
    if lead_in_s < 0 or lead_out_s < 0:
        raise ValueError("lead_in_s and lead_out_s must be >= 0")
    return speed_mps * lead_in_s, speed_mps * lead_out_s


def _peaks(drive: Drive) -> str:
    return (f"peak |a_x| {np.max(np.abs(drive.acc_V[:, 0])):.2f} m/s^2, "
            f"|a_y| {np.max(np.abs(drive.acc_V[:, 1])):.2f} m/s^2, "
            f"|yaw rate| {np.max(np.abs(drive.w_V[:, 2])):.3f} rad/s")


def _with_peaks(drive: Drive) -> Drive:
    """Append the peaks to the description; warn (at the caller of the public
    manoeuvre function) past 1 g, beyond the grip of a road car's tyres."""
    drive.description += f" ({_peaks(drive)})"
    peak = float(np.max(np.abs(drive.acc_V[:, :2])))
    if peak > G_MPS2:
        warnings.warn(f"{drive.description}: peak horizontal acceleration {peak:.1f} m/s^2 "
                      "exceeds 1 g, beyond the tyre grip of a road car; lower the speed",
                      stacklevel=3)
    return drive


def single_lane_change(speed_mps: float = 25.0, lateral_offset_m: float = 3.5,
                       length_m: float = 100.0, fs_hz: float = 100.0, lead_in_s: float = 2.0,
                       lead_out_s: float = 2.0, body: "BodyMotionConfig | None" = None) -> Drive:
    """A lane change to the left (negative offset: to the right) at constant speed.

    Path: straight, then one quintic transition y = h (10u^3 - 15u^4 + 6u^5),
    u = x / length_m, then straight.  The quintic is the minimum-jerk profile (Flash &
    Hogan 1985, J. Neurosci. 5:1688); using it for the lane-change path is a design
    choice (assumption), the lowest-order blend that keeps the path C2.  Peak lateral acceleration
    ~ 5.77 h v^2 / L^2, peak lateral jerk 60 h v^3 / L^3.

    Defaults: 90 km/h, 3.5 m (one lane: the usual motorway lane width; assumption), over
    100 m = 4 s (UN R79 requires an automated lane change of an M1 car to finish within
    5 s).  Peak lateral acceleration 1.26 m/s^2 (comfortable: test-track passengers
    rated 2 m/s^2 in curves mostly "too slow" and 4 m/s^2 "too fast": "Optimal lateral
    acceleration for different levels of automated driving", PsyArXiv
    10.31234/osf.io/kcw2d), peak lateral jerk 3.3 m/s^3 (below UN R79's 0.5 g/s).
    Lead-in and lead-out straights [s] let the head-neck model settle.
    body: optional sprung-mass roll and pitch (:func:`add_body_motion`); default off.
    """
    _check_positive(length_m=length_m)
    d_in, d_out = _lead(speed_mps, lead_in_s, lead_out_s)
    path = _blend_path([(d_in, length_m, lateral_offset_m)], d_in + length_m + d_out)
    desc = (f"single lane change: {lateral_offset_m:g} m over {length_m:g} m "
            f"at {speed_mps:g} m/s")
    return _with_body(_with_peaks(_constant_speed(path, speed_mps, fs_hz, desc)), body)


@dataclass(frozen=True)
class Gate:
    """A lane of an ISO 3888 track, between cones: from x_start_m over length_m [m] along
    the track, centre line at lateral position centre_m [m] (y left, 0 the entry lane's
    centre line), width_m [m] between the cone lines."""

    x_start_m: float
    length_m: float
    centre_m: float
    width_m: float

    @property
    def x_end_m(self) -> float:
        return self.x_start_m + self.length_m


def iso3888_gates(standard: str = "3888-1",
                  vehicle_width_m: float = ISO3888_VEHICLE_WIDTH_M) -> tuple[Gate, ...]:
    """The lanes of an ISO 3888 double lane change for a car ``vehicle_width_m`` wide, for
    a change to the left (x from the entry lane's start, transitions between the lanes).

    ISO 3888-1:2018 (double lane change), sections 15, 30, 25, 25, 15, 15 m: entry lane
    1.1 b + 0.25 m wide, offset lane 1.2 b + 0.25 m, exit lane (two sections)
    1.3 b + 0.25 m, b the car's width; lateral offset 3.5 m.  The offset is read as
    Project Chrono does (R. Serban, R. Gericke, demo_VEH_HMMWV_DoubleLaneChange.cpp,
    ISO3888_Wrapper: ``ofsB = widthB / 2 + 3.5``, ``ofsC = (widthC - widthA) / 2``): the
    offset lane's near cone line lies 3.5 m from the entry lane's centre line, so the
    centre lines are 3.5 + (1.2 b + 0.25) / 2 m apart (4.705 m for b = 1.8 m), and the exit
    lane's outer (right) cone line continues the entry lane's.  The standard's own text
    was not available here to confirm it; the other common reading (3.5 m between the
    centre lines, e.g. the MathWorks Simscape Vehicle Templates trajectory, and this
    module before) gives a peak lateral acceleration of 3.92 m/s^2 instead of 5.00 m/s^2 on
    the centre-line path of :func:`double_lane_change` at 40 km/h.
    ISO 3888-2:2011 (obstacle avoidance), sections 12, 13.5, 11, 12.5, 12 m: entry lane
    1.1 b + 0.25 m, offset lane b + 1 m with a 1 m gap between the cone lines (the same
    Chrono file), exit lane with its right cone line in line with the entry lane's, 3 m
    wide in Chrono; here 1.3 b + 0.25 m but at least 3 m (assumption, after secondary
    quotes of the standard's "not less than 3 m"; the same as Chrono's for b < 2.11 m).
    """
    _check_positive(vehicle_width_m=vehicle_width_m)
    b = vehicle_width_m
    if standard == "3888-1":
        lengths = ISO3888_1_SECTIONS_M
        w_in, w_offset, w_out = 1.1 * b + 0.25, 1.2 * b + 0.25, 1.3 * b + 0.25
        offset = 3.5 + w_offset / 2.0
    elif standard == "3888-2":
        lengths = ISO3888_2_SECTIONS_M
        w_in, w_offset, w_out = 1.1 * b + 0.25, b + 1.0, max(3.0, 1.3 * b + 0.25)
        offset = w_in / 2.0 + 1.0 + w_offset / 2.0
    else:
        raise ValueError(f"standard must be '3888-1' or '3888-2', got {standard!r}")
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    exit_centre = (w_out - w_in) / 2.0
    lanes = [(0, 0.0, w_in), (2, offset, w_offset), (4, exit_centre, w_out)]
    if len(lengths) == 6:
        lanes.append((5, exit_centre, w_out))
    return tuple(Gate(float(starts[k]), lengths[k], centre, width) for k, centre, width in lanes)


def double_lane_change(speed_mps: float = 40.0 / 3.6, standard: str = "3888-1",
                       vehicle_width_m: float = ISO3888_VEHICLE_WIDTH_M, to_left: bool = True,
                       fs_hz: float = 100.0, lead_in_s: float = 2.0, lead_out_s: float = 2.0,
                       body: "BodyMotionConfig | None" = None) -> Drive:
    """An ISO 3888 double lane change at constant speed along the lanes' centre lines.

    The lanes are those of :func:`iso3888_gates` (ISO 3888-1, or ``standard="3888-2"``,
    the obstacle avoidance track; their sources there) for a car ``vehicle_width_m``
    wide, mirrored for ``to_left=False``.  The path runs straight along each lane's centre
    line and changes between them with a quintic transition over the whole transition
    section (the exit lane's small shift included).  A centre-line path cannot use the
    lane widths as a test driver does, so it is harsher than the real test at the same
    speed.

    Default 40 km/h and a 1.8 m wide car: peak lateral acceleration 5.00 m/s^2 (in the
    25 m return section; yaw rate 0.45 rad/s, lateral jerk steps of 23 m/s^3 where the
    quintic transitions begin and end), "aggressive" (test-track passengers rated 4 m/s^2
    in curves mostly "too fast", PsyArXiv 10.31234/osf.io/kcw2d), fitting a "severe lane
    change".  Higher speeds and ISO 3888-2's short sections soon pass 1 g, and a warning
    says so (ISO 3888-2 is 3.38 m/s^2 at 20 km/h; ISO 3888-1 at 80 km/h would need
    20 m/s^2).
    body: optional sprung-mass roll and pitch (:func:`add_body_motion`); default off.
    """
    gates = iso3888_gates(standard, vehicle_width_m)
    d_in, d_out = _lead(speed_mps, lead_in_s, lead_out_s)
    side = 1.0 if to_left else -1.0
    transitions = [(d_in + a.x_end_m, b.x_start_m - a.x_end_m, side * (b.centre_m - a.centre_m))
                   for a, b in zip(gates[:-1], gates[1:], strict=True)
                   if b.x_start_m > a.x_end_m]
    path = _blend_path(transitions, d_in + gates[-1].x_end_m + d_out)
    desc = (f"ISO {standard} double lane change to the {'left' if to_left else 'right'}, "
            f"{vehicle_width_m:g} m wide car, at {speed_mps:g} m/s")
    return _with_body(_with_peaks(_constant_speed(path, speed_mps, fs_hz, desc)), body)


def slalom(speed_mps: float = 10.0, cone_spacing_m: float = SLALOM_CONE_SPACING_M,
           amplitude_m: float = 1.0, n_cones: int = 8, fs_hz: float = 100.0,
           lead_in_s: float = 2.0, lead_out_s: float = 2.0,
           body: "BodyMotionConfig | None" = None) -> Drive:
    """A slalom through ``n_cones`` cones in a line, at constant speed.

    Path: between the first and the last cone the sine of the MathWorks Simscape Vehicle
    Templates 'sine' slalom, y = A sin(pi u) with u = (x - x_first) / cone_spacing_m + 1/2,
    so the path passes cone k (u = k + 1/2) at |A| beside it, alternately on its left and
    right (first cone on the vehicle's right for A > 0; A < 0 mirrors).  Entry and exit
    take one cone spacing each: a quintic from the straight (y = y' = y'' = 0) to the
    sine's value, slope and curvature at the first / last cone, so the path is C2.
    Between the cones the peak lateral acceleration is A (pi v / L)^2.

    Defaults: 18 m spacing and 8 cones (the MathWorks template's defaults), 36 km/h,
    1.0 m amplitude (assumption: the template's 2 m at 40 km/h gives ~7.5 m/s^2, a
    vehicle-handling test rather than a ride); peak lateral acceleration 3.05 m/s^2 at
    v / (2 L) = 0.28 Hz.
    body: optional sprung-mass roll and pitch (:func:`add_body_motion`); default off.
    """
    _check_positive(cone_spacing_m=cone_spacing_m)
    if int(n_cones) != n_cones or n_cones < 1:
        raise ValueError(f"n_cones must be a positive integer, got {n_cones!r}")
    d_in, d_out = _lead(speed_mps, lead_in_s, lead_out_s)
    n, length, a = int(n_cones), cone_spacing_m, amplitude_m
    last_sign = 1.0 if n % 2 else -1.0  # sin(pi (n - 1/2))

    def ramp(w):
        """Entry on w in [0, 1]: from the straight to (A, 0, -pi^2 A) at w = 1 (per L)."""
        s, s1, s2 = _smoothstep5(w)
        w = np.clip(w, 0.0, 1.0)
        # w^3 (1 - w)^2 / 2 has zero value, slope and curvature at 0 and 1 except y''(1) = 1
        h, h1, h2 = (w**3 * (1 - w) ** 2 / 2, w**2 * (1 - w) * (3 - 5 * w) / 2,
                     w * (3 - 12 * w + 10 * w**2))
        c = -np.pi**2
        return a * (s + c * h), a * (s1 + c * h1), a * (s2 + c * h2)

    def shape(x):
        u = (x - d_in) / length - 0.5  # the entry starts at u = -1/2, the first cone is at 1/2
        yi, yi1, yi2 = ramp(u + 0.5)
        yo, yo1, yo2 = ramp(n + 0.5 - u)
        sn, cs = np.sin(np.pi * u), np.cos(np.pi * u)
        entry, exit_ = u < 0.5, u > n - 0.5
        y = np.where(entry, yi, np.where(exit_, last_sign * yo, a * sn))
        y1 = np.where(entry, yi1, np.where(exit_, -last_sign * yo1, a * np.pi * cs))
        y2 = np.where(entry, yi2, np.where(exit_, last_sign * yo2, -a * np.pi**2 * sn))
        return y, y1 / length, y2 / length**2

    path = _Path(shape, d_in + (n + 1) * length + d_out)
    desc = (f"slalom: {n} cones {cone_spacing_m:g} m apart, {amplitude_m:g} m amplitude "
            f"at {speed_mps:g} m/s")
    return _with_body(_with_peaks(_constant_speed(path, speed_mps, fs_hz, desc)), body)


def _speed_change(dv: float, acc: float, jerk: float) -> list[tuple[float, float]]:
    """Jerk-limited speed change by dv [m/s]: (duration [s], jerk [m/s^3]) segments with
    |acceleration| <= acc, ramped at ``jerk`` (triangular if dv is too small to reach acc)."""
    sign, dv = math.copysign(1.0, dv), abs(dv)
    if dv >= acc**2 / jerk:
        ramp = acc / jerk
        return [(ramp, sign * jerk), (dv / acc - ramp, 0.0), (ramp, -sign * jerk)]
    ramp = math.sqrt(dv / jerk)
    return [(ramp, sign * jerk), (ramp, -sign * jerk)]


def _jerk_profile(segments: Sequence[tuple[float, float]], v0: float, t: np.ndarray):
    """Exact s [m], v [m/s], a [m/s^2] at t of piecewise-constant-jerk segments from
    (s, v, a) = (0, v0, 0)."""
    starts = np.concatenate([[0.0], np.cumsum([d for d, _ in segments])])
    state = [(0.0, v0, 0.0)]
    for duration, j in segments:
        s, v, a = state[-1]
        state.append((s + v * duration + a * duration**2 / 2 + j * duration**3 / 6,
                      v + a * duration + j * duration**2 / 2, a + j * duration))
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(segments) - 1)
    tau = t - starts[k]
    s0, v0_, a0 = (np.array(c)[k] for c in zip(*state[:-1], strict=True))
    j = np.array([jj for _, jj in segments])[k]
    return (s0 + v0_ * tau + a0 * tau**2 / 2 + j * tau**3 / 6,
            v0_ + a0 * tau + j * tau**2 / 2, a0 + j * tau)


def stop_and_go(cruise_speed_mps: float = 50.0 / 3.6, decel_mps2: float = 2.5,
                accel_mps2: float = 1.5, jerk_mps3: float = 2.0, stop_s: float = 2.0,
                cycles: int = 2, cruise_s: float = 3.0, fs_hz: float = 100.0,
                lead_in_s: float = 2.0, lead_out_s: float = 2.0,
                body: "BodyMotionConfig | None" = None) -> Drive:
    """Straight-line stop-and-go: from cruise, brake to a stop, wait, pull away to cruise,
    ``cycles`` times (``cruise_s`` of cruising between cycles).

    Speed changes are jerk-limited: the acceleration ramps at ``jerk_mps3`` to
    ``decel_mps2`` / ``accel_mps2`` (or less if the speed change is too small), so it is
    continuous.  Starts and ends at cruise speed with zero acceleration.

    Defaults: 50 km/h (the usual urban limit; assumption), braking 2.5 m/s^2 (passengers
    of an automated car preferred 1.5-2.5 m/s^2 and accepted 3.5 m/s^2 only for a sudden
    pedestrian: Carlowitz et al. 2026, Transp. Res. F 116:103289; routine stops at a stop
    sign peak at ~0.25 g: Roenitz et al., via swov.nl), pulling away 1.5 m/s^2 and jerk
    2 m/s^3 (assumptions inside the 0.4-2 m/s^2 and 0.5-15 m/s^3 ranges of typical car
    motions tested by de Winkel et al., "Standards for passenger comfort in automated
    vehicles: acceleration and jerk", TU Delft; below UN R157's 1.2 g/s reference-driver
    jerk).  Peak deceleration 2.5 m/s^2, peak acceleration 1.5 m/s^2.
    body: optional sprung-mass roll and pitch (:func:`add_body_motion`); default off.
    """
    _check_positive(cruise_speed_mps=cruise_speed_mps, decel_mps2=decel_mps2,
                    accel_mps2=accel_mps2, jerk_mps3=jerk_mps3, fs_hz=fs_hz)
    if int(cycles) != cycles or cycles < 1:
        raise ValueError(f"cycles must be a positive integer, got {cycles!r}")
    if min(stop_s, cruise_s, lead_in_s, lead_out_s) < 0:
        raise ValueError("stop_s, cruise_s, lead_in_s and lead_out_s must be >= 0")
    cycle = (_speed_change(-cruise_speed_mps, decel_mps2, jerk_mps3) + [(stop_s, 0.0)]
             + _speed_change(cruise_speed_mps, accel_mps2, jerk_mps3))
    segments = [(lead_in_s, 0.0)] + cycle
    for _ in range(int(cycles) - 1):
        segments += [(cruise_s, 0.0)] + cycle
    segments = [seg for seg in segments + [(lead_out_s, 0.0)] if seg[0] > 0]
    total = sum(d for d, _ in segments)
    t = np.arange(int(math.floor(total * fs_hz)) + 1) / fs_hz
    s, v, a = _jerk_profile(segments, cruise_speed_mps, t)
    a[np.abs(a) < 1e-12] = 0.0  # rounding of the ramps' ends: cruise reads exactly 0
    desc = (f"stop-and-go: {int(cycles)} x (cruise {cruise_speed_mps:g} m/s -> stop "
            f"{stop_s:g} s -> cruise), braking {decel_mps2:g} m/s^2, pulling away "
            f"{accel_mps2:g} m/s^2, jerk {jerk_mps3:g} m/s^3")
    straight = _blend_path([], float(s[-1]) + 1.0)
    return _with_body(_with_peaks(_follow_path(straight, t, s, np.maximum(v, 0.0), a, desc)),
                      body)


# ------------------------------------------------------------------ body roll and pitch


@dataclass
class BodyMotionConfig:
    """The sprung mass's roll and pitch relative to the road-following frame, each a
    second-order response to the acceleration (:func:`body_angles`), and where the seat
    sits relative to the axes they turn about (:func:`add_body_motion`).

    roll (about the roll axis, parallel to x): phi_ss = roll_gradient * a_y, rolling out
        of the turn (a_y > 0, a left turn, gives phi > 0: right side down);
    pitch (about the pitch axis, parallel to y): theta_ss = -pitch_gradient * a_x, nose
        down under braking (a_x < 0 gives theta > 0: ISO 8855's positive pitch);
    each with H(s) = K wn^2 / (s^2 + 2 zeta wn s + wn^2), wn = 2 pi f_n.

    Defaults for a passenger car.  Assumptions, inside the ranges quoted (in issue 17)
    from T. D. Gillespie, Fundamentals of Vehicle Dynamics, SAE 1992: roll gradient of
    passenger cars 3-7 deg/g (here 5 deg/g), sprung-mass natural frequencies ~1-2 Hz in
    roll and ~1-1.5 Hz in pitch, damping ratios ~0.3-0.5 (here 1.5 Hz, 1.2 Hz, 0.4).
    The book itself was not available here to check these ranges.  Pitch gradient
    2 deg/g (assumption: brake dive of a car with some anti-dive geometry).  Seat
    reference point 0.4 m above the roll and pitch axes (assumption: roll centres of
    passenger cars lie near the ground to ~0.3 m up, the seat reference point ~0.5 m
    above the ground), on the car's centre line and above the pitch axis (assumptions;
    a driver of a left-hand-drive car sits ~0.37 m left of the centre line:
    ``seat_left_of_roll_axis_m``).
    """

    roll_gradient_deg_per_mps2: float = 5.0 / G_MPS2
    roll_natural_hz: float = 1.5
    roll_damping_ratio: float = 0.4
    pitch_gradient_deg_per_mps2: float = 2.0 / G_MPS2
    pitch_natural_hz: float = 1.2
    pitch_damping_ratio: float = 0.4
    seat_above_roll_axis_m: float = 0.4
    seat_left_of_roll_axis_m: float = 0.0
    seat_above_pitch_axis_m: float = 0.4
    seat_ahead_of_pitch_axis_m: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        for name in ("roll_gradient_deg_per_mps2", "pitch_gradient_deg_per_mps2"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"BodyMotionConfig.{name} must be >= 0, got {value!r}")
        for name in ("roll_natural_hz", "roll_damping_ratio", "pitch_natural_hz",
                     "pitch_damping_ratio"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"BodyMotionConfig.{name} must be > 0, got {value!r}")
        for name in ("seat_above_roll_axis_m", "seat_left_of_roll_axis_m",
                     "seat_above_pitch_axis_m", "seat_ahead_of_pitch_axis_m"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"BodyMotionConfig.{name} must be finite")


def _second_order(t: np.ndarray, u: np.ndarray, gain: float, f_hz: float,
                  zeta: float) -> np.ndarray:
    """(n, 3) angle, rate, acceleration of x'' + 2 zeta wn x' + wn^2 x = wn^2 gain u(t), from
    the steady state of u(0) (scipy lsim: exact for u linear between samples)."""
    wn = 2.0 * math.pi * f_hz
    A = np.array([[0.0, 1.0], [-wn**2, -2.0 * zeta * wn]])
    B = np.array([[0.0], [wn**2 * gain]])
    _, y, _ = signal.lsim((A, B, np.eye(2), np.zeros((2, 1))), u, t, X0=[gain * u[0], 0.0])
    x, dx = y[:, 0], y[:, 1]
    return np.column_stack([x, dx, wn**2 * (gain * u - x) - 2.0 * zeta * wn * dx])


def body_angles(t: np.ndarray, acc_V: np.ndarray,
                config: BodyMotionConfig) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch of the sprung mass under the road-frame acceleration acc_V (n, 3)
    [m/s^2] at times t [s]: two (n, 3) arrays of angle [rad], rate [rad/s] and angular
    acceleration [rad/s^2] (:class:`BodyMotionConfig` gives the model and its signs)."""
    roll = _second_order(t, acc_V[:, 1], math.radians(config.roll_gradient_deg_per_mps2),
                         config.roll_natural_hz, config.roll_damping_ratio)
    pitch = _second_order(t, -acc_V[:, 0], math.radians(config.pitch_gradient_deg_per_mps2),
                          config.pitch_natural_hz, config.pitch_damping_ratio)
    return roll, pitch


def _axis_rotation(axis: int, angles: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations by ``angles`` about coordinate axis 0 (x) or 1 (y)."""
    c, s = np.cos(angles), np.sin(angles)
    R = np.zeros((angles.size, 3, 3))
    i, j = [k for k in range(3) if k != axis]
    R[:, axis, axis] = 1.0
    sign = 1.0 if axis == 0 else -1.0  # Ry has +sin above the diagonal, Rx below
    R[:, i, i], R[:, j, j], R[:, j, i], R[:, i, j] = c, c, sign * s, -sign * s
    return R


def _zyx_roll_pitch(R: np.ndarray) -> np.ndarray:
    """(roll, pitch) of R = Rz(yaw) Ry(pitch) Rx(roll), the yaw dropped."""
    return np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(float(np.clip(-R[2, 0], -1, 1)))])


def add_body_motion(drive: Drive, config: BodyMotionConfig | None = None) -> Drive:
    """The drive of the seat on a rolling and pitching car body.

    ``drive`` is the motion of the road-following frame V0 (what the built-in manoeuvres
    give, or a kinematic log without roll and pitch rates); the sprung mass B rolls by phi
    about the roll axis, fixed in V0 below the seat, and pitches by theta about the pitch
    axis, fixed in the rolled body (:func:`body_angles`, :class:`BodyMotionConfig`):
    R_V0B = Rx(phi) Ry(theta) and, with the seat's rest position as V0's origin and c_r,
    c_p the points of the two axes below it, the seat sits at
    Delta = c_r + Rx(phi) ((c_p - c_r) + Ry(theta) (-c_p)).  Rigid-body kinematics in the
    rotating frame V0 (rate w, angular acceleration dw/dt by finite differences) give the
    seat's acceleration a0 + dw/dt x Delta + w x (w x Delta) + 2 w x Delta' + Delta'', and
    its angular velocity R_V0B^T w + Ry(theta)^T (phi', 0, 0) + (0, theta', 0); both are
    returned in the body's (seat's) axes, the vehicle axes of the new drive.  The body
    starts in the steady state of the first sample (a drive starting in a turn starts
    rolled: its initial attitude includes the roll).

    Refuses a drive that already has roll or pitch rates (a log measured on the body
    already contains its motion).
    """
    cfg = BodyMotionConfig() if config is None else config
    if np.any(drive.w_V[:, :2] != 0.0):
        raise ValueError("the drive already has roll/pitch rates (max |wx| "
                         f"{np.max(np.abs(drive.w_V[:, 0])):.3g}, |wy| "
                         f"{np.max(np.abs(drive.w_V[:, 1])):.3g} rad/s): it contains the "
                         "body's motion already; add_body_motion is for drives without them")
    roll, pitch = body_angles(drive.t, drive.acc_V, cfg)
    A, B = _axis_rotation(0, roll[:, 0]), _axis_rotation(1, pitch[:, 0])
    Kx, Ky = _skew(np.array([1.0, 0.0, 0.0])), _skew(np.array([0.0, 1.0, 0.0]))
    c_r = np.array([0.0, -cfg.seat_left_of_roll_axis_m, -cfg.seat_above_roll_axis_m])
    c_p = np.array([-cfg.seat_ahead_of_pitch_axis_m, 0.0, -cfg.seat_above_pitch_axis_m])
    e = -c_p  # the seat from the pitch axis, body axes
    dth, ddth = pitch[:, 1:2], pitch[:, 2:3]
    dph, ddph = roll[:, 1:2], roll[:, 2:3]
    u = (c_p - c_r) + B @ e  # the seat from the roll axis, rolled-frame axes
    du = (B @ (Ky @ e)) * dth
    ddu = (B @ (Ky @ e)) * ddth + (B @ (Ky @ Ky @ e)) * dth**2
    Kxu, Kxdu, KxKxu = u @ Kx.T, du @ Kx.T, u @ (Kx @ Kx).T

    def rolled(v: np.ndarray) -> np.ndarray:
        return np.einsum("nij,nj->ni", A, v)

    delta = c_r + rolled(u)
    d_delta = rolled(Kxu * dph + du)
    dd_delta = rolled(Kxu * ddph + KxKxu * dph**2 + 2.0 * Kxdu * dph + ddu)
    w = drive.w_V
    alpha = np.gradient(w, drive.dt, axis=0, edge_order=2)
    acc_V0 = (drive.acc_V + np.cross(alpha, delta) + np.cross(w, np.cross(w, delta))
              + 2.0 * np.cross(w, d_delta) + dd_delta)
    R = A @ B
    to_body = lambda v: np.einsum("nji,nj->ni", R, v)  # noqa: E731
    w_rel = np.einsum("nji,j->ni", B, np.array([1.0, 0.0, 0.0])) * dph
    w_rel[:, 1] += pitch[:, 1]
    v0 = to_body((drive.v0_V + np.cross(w[0], delta[0]) + d_delta[0])[None, :])[0]
    attitude0 = _zyx_roll_pitch(_level_rotation(drive.attitude0_rad) @ R[0])
    desc = (f"{drive.description} + body roll {cfg.roll_gradient_deg_per_mps2:.3g} deg/(m/s^2)"
            f" at {cfg.roll_natural_hz:g} Hz, pitch {cfg.pitch_gradient_deg_per_mps2:.3g} "
            f"deg/(m/s^2) at {cfg.pitch_natural_hz:g} Hz")
    return Drive(drive.t.copy(), to_body(acc_V0), to_body(w) + w_rel, desc, v0, attitude0)


def _with_body(drive: Drive, body: BodyMotionConfig | None) -> Drive:
    return drive if body is None else add_body_motion(drive, body)


# ------------------------------------------------------------------ drive -> T1 motion


def _cumint(f: np.ndarray, dt: float) -> np.ndarray:
    """Cumulative integral along axis 0 from 0: trapezoid with the end correction
    -dt^2/12 (f'(t) - f'(0)) (Euler-Maclaurin), 4th-order accurate for smooth f."""
    f = np.asarray(f, dtype=float)
    out = np.zeros_like(f)
    out[1:] = np.cumsum(0.5 * dt * (f[1:] + f[:-1]), axis=0)
    if f.shape[0] >= 3:
        df = np.gradient(f, dt, axis=0, edge_order=2)
        out -= dt**2 / 12.0 * (df - df[0])
    return out


def _expmap(phi: np.ndarray) -> np.ndarray:
    """Rotation matrices exp([phi]x) for rotation vectors phi (m, 3) (Rodrigues)."""
    theta2 = np.sum(phi**2, axis=1)
    theta = np.sqrt(theta2)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    # Taylor series near 0, where sin(x)/x and (1 - cos x)/x^2 lose precision
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    K = np.zeros((phi.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -phi[:, 2], phi[:, 1], -phi[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = phi[:, 2], -phi[:, 1], phi[:, 0]
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


def _integrate_rotation(w_V: np.ndarray, dt: float) -> np.ndarray:
    """R_WV (n, 3, 3) from body-frame rates, R_WV(0) = I: R_{k+1} = R_k exp(phi_k), with
    phi_k the (4th-order) integral of w over the step.  Exact for a constant rate axis;
    for a moving axis the error is second order (coning, negligible for vehicle rates)."""
    phi = np.diff(_cumint(w_V, dt), axis=0)
    steps = _expmap(phi)
    R = np.empty((w_V.shape[0], 3, 3))
    R[0] = np.eye(3)
    for k, step in enumerate(steps):
        R[k + 1] = R[k] @ step
    return R


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x, the 3x3 matrix with [v]x u = v x u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _level_rotation(attitude0_rad: np.ndarray) -> np.ndarray:
    """R_WV(0) = Ry(pitch) Rx(roll) for (roll, pitch) [rad] (ISO 8855 angles, zero yaw)."""
    roll, pitch = np.asarray(attitude0_rad, dtype=float)
    return (_axis_rotation(1, np.array([pitch])) @ _axis_rotation(0, np.array([roll])))[0]


def _attitude(w_V: np.ndarray, dt: float, attitude0_rad: np.ndarray) -> np.ndarray:
    """R_WV (n, 3, 3): the initial attitude times the rotation integrated from the rates.
    The one attitude both gravity removal and :func:`drive_to_t1` use."""
    R = _integrate_rotation(w_V, dt)
    if np.any(attitude0_rad != 0.0):  # level: R exactly as integrated
        R = _level_rotation(attitude0_rad) @ R
    return R


def _transmit(acc_V: np.ndarray, t: np.ndarray,
              tf: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> np.ndarray:
    """Apply per-axis continuous transfer functions (num, den in s) to acc_V."""
    out = acc_V.copy()
    for axis, spec in tf.items():
        if axis not in ("x", "y", "z"):
            raise ValueError(f"seat_to_t1_tf: unknown axis {axis!r}; use 'x', 'y' or 'z'")
        try:
            num, den = (np.trim_zeros(np.atleast_1d(np.asarray(c, dtype=float)), "f")
                        for c in spec)
        except (TypeError, ValueError):
            raise ValueError(f"seat_to_t1_tf[{axis!r}] must be (num, den) coefficient "
                             "lists, highest power of s first") from None
        if den.size == 0 or num.size > den.size:
            raise ValueError(f"seat_to_t1_tf[{axis!r}] must be proper (deg num <= deg den)")
        if np.any(np.roots(den).real >= 0.0):
            raise ValueError(f"seat_to_t1_tf[{axis!r}] has a pole with Re >= 0; a "
                             "transmissibility must be stable")
        j = "xyz".index(axis)
        out[:, j] = signal.lsim((num, den), acc_V[:, j], t)[1]
    return out


def _highpass(x: np.ndarray, fs_hz: float, corner_hz: float) -> np.ndarray:
    """Zero-phase Butterworth high-pass along axis 0 (odd extension, which continues a
    ramp, over up to three corner periods, so a bias's ramp leaves no edge transient)."""
    sos = signal.butter(HIGHPASS_ORDER, corner_hz, btype="highpass", fs=fs_hz, output="sos")
    padlen = min(x.shape[0] - 2, int(round(3.0 * fs_hz / corner_hz)))
    return signal.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=padlen)


def drive_to_t1(drive: Drive, drift: str = "detrend", highpass_hz: float = 0.02,
                t1_offset_V_m: Sequence[float] = (0.0, 0.0, 0.0),
                seat_to_t1_tf: Mapping[str, tuple[Sequence[float], Sequence[float]]]
                | None = None) -> tuple[np.ndarray, np.ndarray]:
    """T1 trajectory (t [s] (n,), X (n, 6)) for the prescribed-trunk plant from a drive.

    Orientation: w_V is integrated to R_WV with the exact exponential map per step
    (body-frame rates), from the drive's initial attitude (``Drive.attitude0_rad``; level
    unless given or implied by a specific-force log's still start); T1's orientation is
    R_WV (torso harnessed to the seat).  Roll and yaw are unwrapped, so a full turn gives
    a continuous yaw.  No drift handling is applied to the orientation: remove a
    gyroscope's bias before (e.g. its mean over a stand-still period).

    Translation: a_W = R_WV a_V is integrated twice (trapezoid with end correction,
    4th order), with ``drift``:

    - ``"detrend"`` (default): removes only the constant initial-velocity term v0 t,
      i.e. integrates from rest in W, which translates with v0 (inertial, exact for the
      dynamics by Galilean invariance; needs no v0).  A drive that starts and ends at the
      same velocity (every built-in manoeuvre) stays at bounded positions; an
      accelerometer bias b still drifts as b t^2 / 2.
    - ``"highpass"``: "detrend" plus a zero-phase Butterworth high-pass (order
      :data:`HIGHPASS_ORDER`, corner ``highpass_hz``, run forward and backward) of the
      velocity and then of the position, which stops the drift of a biased sensor.  The
      acceleration the model then sees is a |H(f)|^4: components below the corner are
      removed (-12 dB at the corner, -49 dB at half of it), above three times the corner
      they pass within 2.5 %.  So sustained accelerations (a long steady turn, a long
      braking) and the net displacement of a lane change fade over ~1/corner seconds, and
      the zero-phase filter lets motion begin slightly before its cause.  Use it for
      measured logs longer than a few corner periods.
    - ``"none"``: plain double integration in the frame at rest at the vehicle's initial
      position, starting from drive.v0_V: positions include v0 t and grow without bound.

    t1_offset_V_m: T1's position relative to the seat reference point [m], vehicle axes:
        p_T1 = p_seat + R_WV r (minus its value at t = 0, so X starts at 0).  The default 0
        puts T1 on the seat reference point (T1 moves with the seat point).
    seat_to_t1_tf: optional {axis: (num, den)} with axis in 'x', 'y', 'z': a continuous
        transfer function in s (coefficients highest power first, proper and stable)
        applied to that vehicle-axis component of the seat acceleration before
        integration (a user-supplied seat-to-T1 transmissibility; scipy.signal.lsim, from
        zero initial state).  The orientation is not filtered.
    """
    if drift not in DRIFT_METHODS:
        raise ValueError(f"drift must be one of {DRIFT_METHODS}, got {drift!r}")
    r = np.asarray(t1_offset_V_m, dtype=float)
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ValueError(f"t1_offset_V_m must be 3 finite numbers [m], got {t1_offset_V_m!r}")
    fs, dt = drive.fs_hz, drive.dt
    if drift == "highpass" and not 0.0 < highpass_hz < fs / 2.0:
        raise ValueError(f"highpass_hz must be in (0, {fs / 2:g}) Hz, got {highpass_hz!r}")
    t = drive.t.copy()
    R = _attitude(drive.w_V, dt, drive.attitude0_rad)
    acc_V = drive.acc_V if seat_to_t1_tf is None else _transmit(drive.acc_V, t, seat_to_t1_tf)
    v = _cumint(np.einsum("nij,nj->ni", R, acc_V), dt)
    if drift == "none":
        v = v + R[0] @ drive.v0_V  # v0 in W
    elif drift == "highpass":
        v = _highpass(v, fs, highpass_hz)
    p = _cumint(v, dt)
    if drift == "highpass":
        p = _highpass(p, fs, highpass_hz)
    rpy = rpy_intrinsic_xyz(R)
    rpy[:, 0], rpy[:, 2] = np.unwrap(rpy[:, 0]), np.unwrap(rpy[:, 2])
    return t, np.column_stack([p + R @ r - R[0] @ r, rpy])


#: The built-in manoeuvres by name (their default parameters).
MANOEUVRES: dict[str, Callable[..., Drive]] = {
    "single_lane_change": single_lane_change,
    "double_lane_change": double_lane_change,
    "slalom": slalom,
    "stop_and_go": stop_and_go,
}


def drive_from(drive: Drive | str | Path, **kw) -> Drive:
    """A Drive from a Drive, a built-in manoeuvre's name (``kw``: its keyword arguments)
    or the path of a drive CSV (``kw``: those of ``Drive.from_csv``)."""
    if isinstance(drive, Drive):
        return drive
    if isinstance(drive, str) and drive in MANOEUVRES:
        return MANOEUVRES[drive](**kw)
    path = Path(drive)
    if not path.exists() and path.suffix.lower() != ".csv":
        raise ValueError(f"{drive!r} is neither a drive CSV nor a manoeuvre; manoeuvres: "
                         f"{sorted(MANOEUVRES)}")
    return Drive.from_csv(path, **kw)


# -- drives and the vehicle trunk motion as data (YAML round-trips them) ---------------------
@dataclass
class ManoeuvreDrive:
    """A built-in manoeuvre (:data:`MANOEUVRES`): its name, its keyword arguments
    (``params``, e.g. ``{"speed_mps": 20.0}``) and the car body's roll and pitch
    (``body_motion``; None: none)."""

    name: str = "single_lane_change"
    params: dict[str, float | str | bool] = field(default_factory=dict)
    body_motion: BodyMotionConfig | None = None

    def drive(self) -> Drive:
        if self.name not in MANOEUVRES:
            raise ValueError(f"unknown manoeuvre {self.name!r}; known: {sorted(MANOEUVRES)}")
        return MANOEUVRES[self.name](**self.params, body=self.body_motion)


@dataclass
class CsvDrive:
    """A drive log (:meth:`Drive.from_csv`: ``accel``, ``accel_units``, ``rate_units``,
    ``columns``, ``attitude0_rad``, ``gyro_bias`` as there) and, for a kinematic log
    without roll and pitch rates, the car body's roll and pitch to add (``body_motion``)."""

    path: str = ""
    accel: str = "kinematic"
    accel_units: str = "m/s2"
    rate_units: str = "rad/s"
    columns: dict[str, str] = field(default_factory=dict)
    attitude0_rad: list[float] | None = None
    body_motion: BodyMotionConfig | None = None
    gyro_bias: str = "none"

    def drive(self) -> Drive:
        d = Drive.from_csv(self.path, accel=self.accel, accel_units=self.accel_units,
                           rate_units=self.rate_units, columns=self.columns or None,
                           attitude0_rad=self.attitude0_rad, gyro_bias=self.gyro_bias)
        return d if self.body_motion is None else add_body_motion(d, self.body_motion)


@dataclass
class SampledDrive:
    """A drive given inline (:meth:`Drive.from_arrays`, kinematic): t_s (n,) [s],
    acc_V, w_V (n, 3) [m/s^2, rad/s], v0_V [m/s], attitude0_rad (roll, pitch) [rad]."""

    t_s: list[float] = field(default_factory=list)
    acc_V: list[list[float]] = field(default_factory=list)
    w_V: list[list[float]] = field(default_factory=list)
    description: str = ""
    v0_V: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    attitude0_rad: list[float] = field(default_factory=lambda: [0.0, 0.0])

    @staticmethod
    def of(drive: Drive) -> "SampledDrive":
        return SampledDrive(drive.t.tolist(), drive.acc_V.tolist(), drive.w_V.tolist(),
                            drive.description, drive.v0_V.tolist(),
                            np.asarray(drive.attitude0_rad, float).tolist())

    def drive(self) -> Drive:
        return Drive.from_arrays(self.t_s, self.acc_V, self.w_V, self.description,
                                 self.v0_V, self.attitude0_rad)


DriveSpec = ManoeuvreDrive | CsvDrive | SampledDrive


def drive_spec(drive: "Drive | DriveSpec | str | Path", **kw) -> DriveSpec:
    """The data that makes ``drive``: a spec as it is, a manoeuvre's name (``kw``: its
    keyword arguments), a drive CSV's path (``kw``: :class:`CsvDrive`'s options) or a
    :class:`Drive` (its samples)."""
    if isinstance(drive, ManoeuvreDrive | CsvDrive | SampledDrive):
        return drive
    if isinstance(drive, Drive):
        return SampledDrive.of(drive)
    if isinstance(drive, str) and drive in MANOEUVRES:
        body = kw.pop("body", None)
        return ManoeuvreDrive(drive, kw, body)
    path = Path(drive)
    if not path.exists() and path.suffix.lower() != ".csv":
        raise ValueError(f"{drive!r} is neither a drive CSV nor a manoeuvre; manoeuvres: "
                         f"{sorted(MANOEUVRES)}")
    if "columns" in kw and kw["columns"] is None:
        kw.pop("columns")
    if kw.get("attitude0_rad") is not None:
        kw["attitude0_rad"] = [float(a) for a in kw["attitude0_rad"]]
    return CsvDrive(str(path), **kw)


@dataclass
class VehicleTrunk:
    """T1 riding a vehicle: the seat's drive integrated to T1 (:func:`drive_to_t1` with
    ``drift``, ``highpass_hz``, ``t1_offset_V_m``, ``seat_to_t1_tf`` {axis: [num, den]}),
    or, when ``t1_csv`` is given, T1's motion from that trunk CSV while the drive still
    gives the seat-level metrics."""

    drive: DriveSpec = field(default_factory=ManoeuvreDrive)
    drift: str = "detrend"
    highpass_hz: float = 0.02
    t1_offset_V_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    seat_to_t1_tf: dict[str, list[list[float]]] | None = None
    t1_csv: str | None = None

    def motion(self):
        """T1's motion; its ``drive`` attribute is the seat's drive (read once: the
        seat-level metrics use it)."""
        from hn_drake.perturbation import TrunkMotion

        drive = self.drive.drive()
        if self.t1_csv is not None:
            motion = TrunkMotion.from_csv(self.t1_csv)
        else:
            tf = (None if self.seat_to_t1_tf is None
                  else {k: (v[0], v[1]) for k, v in self.seat_to_t1_tf.items()})
            t, X = drive_to_t1(drive, drift=self.drift, highpass_hz=self.highpass_hz,
                               t1_offset_V_m=self.t1_offset_V_m, seat_to_t1_tf=tf)
            motion = TrunkMotion.sampled(t, X, f"vehicle: {drive.description}")
        motion.spec = self  # the scenario keeps the drive, not only T1's file
        motion.drive = drive
        return motion
