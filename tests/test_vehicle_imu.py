"""Accelerometer (specific-force) drives, logger columns and units, and the car body's roll
and pitch (hn_drake.vehicle).

The reference motions are built here from closed forms: a vehicle attitude
R_WV = Rz(yaw) Ry(pitch) Rx(roll) with analytic angles, its body rates from the z-y-x Euler
kinematics, and an IMU's specific force f_V = R_WV^T (a_W - g_W) from the analytic a_W.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_vehicle import _rot  # the rotations written out once, in test_vehicle

from hn_drake import comfort
from hn_drake import vehicle as vh
from hn_drake.plant import rot_intrinsic_xyz, rpy_intrinsic_xyz

G = 9.81  # the model's gravity [m/s^2] (hn_drake.plant's default)
FS = 100.0


def _bump(t, t0, duration, order=0):
    """sin^4(pi (t - t0) / duration) on [t0, t0 + duration], zero outside, and its time
    derivatives (order 1-3); C3 at both ends, so the test motions are smooth."""
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    w = np.pi / duration
    s, c = np.sin(np.pi * u), np.cos(np.pi * u)
    values = (s**4, 4 * s**3 * c * w, (12 * s**2 * c**2 - 4 * s**4) * w**2,
              (24 * s * c**3 - 40 * s**3 * c) * w**3)
    return values[order]


def _step(t, t0, duration, order=0):
    """A smooth step from 0 to 1 whose derivative is the bump (normalised)."""
    if order:
        return _bump(t, t0, duration, order - 1) / (3 * duration / 8)
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    th = np.pi * u
    return (3 * u / 8 - np.sin(2 * th) / (4 * np.pi) + np.sin(4 * th) / (32 * np.pi)) / (3 / 8)


def _imu_lane_change(roll0_deg=2.0, pitch0_deg=1.0):
    """A 12 s drive: 1 s+ still (straight at 15 m/s on a road banked roll0, uphill pitch0),
    a lane change to the left (heading bump over 2-6 s, 3.5 m), braking by 5 m/s (7-10 s),
    with body roll (3 deg peak) following the yaw rate and pitch (1.5 deg peak) the
    deceleration.  Returns t, R_WV (n, 3, 3), a_W, the body rates w_V and v_W(0)."""
    t = np.arange(int(12 * FS) + 1) / FS
    A = 0.146  # heading bump [rad]: 15 m/s x 0.146 x 1.5 s = 3.3 m at the start's speed
    yaw = [A * _bump(t, 2.0, 4.0, k) for k in range(4)]
    v = [15.0 - 5.0 * _step(t, 7.0, 3.0, 0)] + [-5.0 * _step(t, 7.0, 3.0, k) for k in (1, 2, 3)]
    k_roll = math.radians(3.0) / np.max(np.abs(yaw[1]))
    k_pitch = math.radians(1.5) / np.max(np.abs(v[1]))
    roll = [math.radians(roll0_deg) + k_roll * yaw[1], k_roll * yaw[2], k_roll * yaw[3]]
    pitch = [math.radians(pitch0_deg) - k_pitch * v[1], -k_pitch * v[2], -k_pitch * v[3]]
    R = _rot(2, yaw[0]) @ _rot(1, pitch[0]) @ _rot(0, roll[0])
    cy, sy = np.cos(yaw[0]), np.sin(yaw[0])
    a_W = np.column_stack([v[1] * cy - v[0] * yaw[1] * sy, v[1] * sy + v[0] * yaw[1] * cy,
                           np.zeros_like(t)])
    sr, cr, sp, cp = np.sin(roll[0]), np.cos(roll[0]), np.sin(pitch[0]), np.cos(pitch[0])
    w_V = np.column_stack([roll[1] - yaw[1] * sp, pitch[1] * cr + yaw[1] * cp * sr,
                           -pitch[1] * sr + yaw[1] * cp * cr])
    return t, R, a_W, w_V, np.array([15.0, 0.0, 0.0])


def _to_V(R, x_W):
    return np.einsum("nji,nj->ni", R, x_W)


# ------------------------------------------------------------------ specific force


def test_imu_log_of_a_manoeuvre_gives_the_kinematic_t1_motion():
    t, R, a_W, w_V, v0_W = _imu_lane_change()
    f_V = _to_V(R, a_W - np.array([0.0, 0.0, -G]))  # f = a - g
    assert np.mean(f_V[:, 2]) > 9.7  # the log reads gravity
    kinematic = vh.Drive.from_arrays(t, acc_V=_to_V(R, a_W), w_V=w_V,
                                     attitude0_rad=(math.radians(2.0), math.radians(1.0)),
                                     v0_V=R[0].T @ v0_W)
    imu = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V, accel="specific_force")
    # the still start's tilt is the road's bank and slope (a level estimate would be off
    # by 2 deg and leave 0.34 m/s^2 of gravity in a_y)
    np.testing.assert_allclose(imu.attitude0_rad, np.radians([2.0, 1.0]), atol=1e-12)
    np.testing.assert_array_equal(imu.specific_force_V, f_V)
    _, X_kin = vh.drive_to_t1(kinematic)
    _, X_imu = vh.drive_to_t1(imu)
    # both integrate the same rates, so the attitudes are the same to rounding
    np.testing.assert_allclose(X_imu[:, 3:], X_kin[:, 3:], atol=1e-12)
    # gravity is removed along the integrated attitude, whose error eps (vs the closed
    # form) leaves g eps of acceleration: bounded by g eps T in velocity and g eps T^2 / 2
    # in position (eps = 1.1e-6 rad here: 2.4e-4 m and 5.9e-5 m/s measured, bounds 7.6e-4
    # and 1.3e-4)
    eps = np.max(np.linalg.norm(rot_intrinsic_xyz(X_kin[:, 3:]) - R, axis=(1, 2)))
    assert eps < 2e-6
    T = t[-1]
    dp = X_imu[:, :3] - X_kin[:, :3]
    assert np.max(np.abs(dp)) < G * eps * T**2 / 2
    assert np.max(np.abs(np.gradient(dp, t, axis=0))) < G * eps * T
    assert np.max(np.abs(X_kin[:, 1])) > 3.0  # a real lane change was compared
    # the kinematic drive also follows the closed form: T1's velocity in W (W moves with
    # the initial velocity for drift="detrend") equals v_W(t) - v_W(0)
    v_W = np.column_stack([np.cumsum(np.r_[0.0, (a_W[1:, i] + a_W[:-1, i]) / 2]) / FS
                           for i in range(3)])
    # the trapezoid of a_W and np.gradient of X are second order: 5e-5 m/s measured
    np.testing.assert_allclose(np.gradient(X_kin[:, :3], t, axis=0), v_W, atol=2e-4)


@pytest.mark.parametrize("roll_deg, pitch_deg", [(5.0, 0.0), (0.0, -5.0), (5.0, 3.0)])
def test_still_car_tilted_gives_no_motion(roll_deg, pitch_deg):
    t = np.arange(int(10 * FS) + 1) / FS
    R0 = (_rot(1, math.radians(pitch_deg)) @ _rot(0, math.radians(roll_deg)))[0]
    f_V = np.tile(R0.T @ [0.0, 0.0, G], (t.size, 1))  # a still IMU reads -g
    drive = vh.Drive.from_arrays(t, acc_V=f_V, accel="specific_force")
    _, X = vh.drive_to_t1(drive)
    # rounding only (ignoring the tilt leaves g sin 5 deg = 0.86 m/s^2: 43 m after 10 s)
    assert np.max(np.abs(X[:, :3])) < 1e-9
    assert np.max(np.abs(drive.acc_V)) < 1e-12
    # T1 rests tilted as the car is: the same rotation, constant
    np.testing.assert_allclose(rot_intrinsic_xyz(X[:, 3:]), np.broadcast_to(R0, (t.size, 3, 3)),
                               atol=1e-12)
    # given explicitly, the attitude is used as given (and gravity is G)
    given = vh.Drive.from_arrays(t, acc_V=f_V, accel="specific_force",
                                 attitude0_rad=np.radians([roll_deg, pitch_deg]))
    assert np.max(np.abs(vh.drive_to_t1(given)[1][:, :3])) < 1e-9


def test_a_tilted_still_start_begins_settled():
    # A car standing on a road banked 5 deg and sloped 3 deg (what a specific-force log's
    # still start reports) tilts T1: the neck must start at its passive equilibrium under
    # that gravity, so that a drive's metrics show the drive, not the settling.
    import dataclasses

    from hn_drake import Scenario, simulate
    from hn_drake.plant import NECK_JOINTS

    t = np.arange(int(2 * FS) + 1) / FS
    R0 = (_rot(1, math.radians(3.0)) @ _rot(0, math.radians(5.0)))[0]
    tilted = vh.Drive.from_arrays(t, acc_V=np.tile(R0.T @ [0.0, 0.0, G], (t.size, 1)),
                                  accel="specific_force")
    level = vh.Drive.from_arrays(t, w_V=np.zeros((t.size, 3)))
    sc = Scenario.vehicle(tilted, config="passive")
    sc_level = Scenario.vehicle(level, config="passive")
    names = [f"q_{j}" for j in NECK_JOINTS]
    q = simulate(sc).signals[names].to_numpy()
    # settled: no motion beyond the 1 ms plant's rounding (measured 9e-18 rad)
    assert np.max(np.abs(q - q[0])) < 1e-8
    # started from the level equilibrium instead, the tilted neck moves (a sign error in
    # the tilt, or the level gravity, would do this too)
    wrong = sc.replace(plant=dataclasses.replace(sc.plant,
                                                 q_initial_rad=sc_level.plant.q_initial_rad))
    q_wrong = simulate(wrong).signals[names].to_numpy()
    assert np.max(np.abs(q_wrong - q_wrong[0])) > 1e-3
    # the banked road bends the roll joints (lower 2.8 deg, upper 0.11 deg), the slope
    # the pitch joints (lower 1.7 deg)
    dq = np.subtract(sc.plant.q_initial_rad, sc_level.plant.q_initial_rad)
    roll = [i for i, j in enumerate(NECK_JOINTS) if "roll" in j]
    assert np.min(np.abs(dq[roll])) > 1e-3


def test_explicit_attitude_that_is_wrong_drifts():
    # the gravity removal follows the attitude it is given: 1 deg wrong leaves g sin 1 deg
    t = np.arange(int(10 * FS) + 1) / FS
    f_V = np.tile([0.0, 0.0, G], (t.size, 1))
    drive = vh.Drive.from_arrays(t, acc_V=f_V, accel="specific_force",
                                 attitude0_rad=(math.radians(1.0), 0.0))
    _, X = vh.drive_to_t1(drive)
    # the car thinks it is rolled right, so gravity's removal pushes it to the right
    assert X[-1, 1] == pytest.approx(-0.5 * G * math.sin(math.radians(1.0)) * 10.0**2,
                                     rel=1e-6)


@pytest.mark.parametrize("mean_az", [G, -G, 0.97 * G])
def test_kinematic_drive_reading_gravity_is_refused(mean_az):
    t = np.arange(500) / FS
    acc = np.zeros((t.size, 3))
    acc[:, 2] = mean_az
    with pytest.raises(ValueError, match="--accel specific_force") as err:
        vh.Drive.from_arrays(t, acc_V=acc)
    assert str(err.value).count("kinematic") >= 1
    # a real vertical motion (a bump of 3 m/s^2 peaks) is not refused
    acc[:, 2] = 3.0 * np.sin(2 * np.pi * t)
    vh.Drive.from_arrays(t, acc_V=acc)


def test_still_start_that_is_not_one_g_names_the_units():
    t = np.arange(500) / FS
    f_in_g = np.tile([0.0, 0.0, 1.0], (t.size, 1))  # a log in g read as m/s^2
    with pytest.raises(ValueError, match="--accel-units"):
        vh.Drive.from_arrays(t, acc_V=f_in_g, accel="specific_force")
    with pytest.raises(ValueError, match="accel must be one of"):
        vh.Drive.from_arrays(t, acc_V=f_in_g, accel="imu")
    with pytest.raises(ValueError, match="attitude0_rad"):
        vh.Drive.from_arrays(t, acc_V=f_in_g * G, accel="specific_force", attitude0_rad=(0.1,))


# ------------------------------------------------------------------ logger files


def _logger_csv(path, f_V, w_V, t, acc_unit, rate_unit):
    """A logger's file: its own names, its units, an extra temperature column."""
    rows = ["Time,AccX,AccY,AccZ,GyroX,GyroY,GyroZ,Temp"]
    for k in range(t.size):
        values = [t[k] + 100.0, *(f_V[k] / acc_unit), *(w_V[k] / rate_unit), 21.5]
        rows.append(",".join(f"{v:.17g}" for v in values))
    path.write_text("\n".join(rows) + "\n")
    return path


def test_logger_columns_and_units_are_mapped(tmp_path):
    t, R, a_W, w_V, _ = _imu_lane_change()
    f_V = _to_V(R, a_W + [0.0, 0.0, G])
    g_unit, deg = vh.STANDARD_GRAVITY_MPS2, math.pi / 180.0
    path = _logger_csv(tmp_path / "imu.csv", f_V, w_V, t, g_unit, deg)
    columns = {"t": "Time", "ax": "AccX", "ay": "accy", "az": "AccZ", "wx": "GyroX",
               "wy": "GyroY", "wz": "GyroZ"}
    drive = vh.Drive.from_csv(path, accel="specific_force", accel_units="g",
                              rate_units="deg/s", columns=columns)
    direct = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V, accel="specific_force")
    assert drive.t[0] == 0.0
    # 17 digits written, one unit conversion each way: a few ulp
    np.testing.assert_allclose(drive.specific_force_V, f_V, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(drive.w_V, w_V, rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(drive.acc_V, direct.acc_V, atol=1e-12)
    # the deg/s conversion matters: read as rad/s the rates are 57 times too large
    wrong = vh.Drive.from_csv(path, accel="specific_force", accel_units="g", columns=columns)
    assert np.max(np.abs(wrong.w_V)) == pytest.approx(np.max(np.abs(w_V)) / deg, rel=1e-12)
    # without the mapping the logger's names are unknown columns
    with pytest.raises(ValueError, match=r"unknown column\(s\).*--columns"):
        vh.Drive.from_csv(path)


@pytest.mark.parametrize("kw, message", [
    ({"columns": {"ax": "AccW"}}, r"mapped column\(s\) \['ax=accw'\] not in the file"),
    ({"columns": {"speed": "AccX"}}, "columns: unknown name 'speed'"),
    ({"columns": {"ax": "AccX", "ay": "AccX"}}, r"mapped twice"),
    ({"columns": {"ax": "AccX"}}, "missing time column 't'"),
    ({"columns": {"t": "Time", "ay": "Temp"}, "accel_units": "ft/s2"}, "accel_units must be"),
    ({"columns": {"t": "Time", "wz": "GyroZ"}, "rate_units": "rpm"}, "rate_units must be"),
])
def test_bad_column_mapping_or_unit(tmp_path, kw, message):
    t = np.arange(200) / FS
    path = _logger_csv(tmp_path / "imu.csv", np.zeros((t.size, 3)), np.zeros((t.size, 3)), t,
                       1.0, 1.0)
    with pytest.raises(ValueError, match=message):
        vh.Drive.from_csv(path, **kw)


def test_mapping_can_swap_axes_but_not_shadow_a_column(tmp_path):
    # an IMU mounted turned by 90 deg about z: its x is the car's y
    path = tmp_path / "imu.csv"
    path.write_text("t,ax,ay\n" + "".join(f"{k / FS},{k},{-k}\n" for k in range(200)))
    drive = vh.Drive.from_csv(path, columns={"ax": "ay", "ay": "ax"})
    np.testing.assert_array_equal(drive.acc_V[:, 0], -np.arange(200.0))
    np.testing.assert_array_equal(drive.acc_V[:, 1], np.arange(200.0))
    with pytest.raises(ValueError, match=r"column\(s\) \['ax'\] are in the file and also"):
        vh.Drive.from_csv(path, columns={"ax": "t"})


def test_a_mapped_column_with_text_is_named_with_both_names(tmp_path):
    path = tmp_path / "imu.csv"
    path.write_text("Time,AccY\n" + "".join(f"{k / FS},{'x' if k == 7 else 0}\n"
                                            for k in range(200)))
    with pytest.raises(ValueError, match=r"column 'accy' \(mapped to 'ay'\) has a non-numeric"):
        vh.Drive.from_csv(path, columns={"t": "Time", "ay": "AccY"})


def test_tilted_drive_round_trips_through_csv(tmp_path):
    t = np.arange(300) / FS
    f_V = np.tile(_rot(0, 0.1)[0].T @ [0.0, 0.0, G], (t.size, 1))
    drive = vh.Drive.from_arrays(t, acc_V=f_V, accel="specific_force")
    back = vh.Drive.from_csv(drive.to_csv(tmp_path / "d.csv"))
    np.testing.assert_array_equal(back.attitude0_rad, drive.attitude0_rad)
    np.testing.assert_array_equal(back.acc_V, drive.acc_V)
    np.testing.assert_array_equal(vh.drive_to_t1(back)[1], vh.drive_to_t1(drive)[1])


# --------------------------------------------------------------------------- CLI


def _cli_drive(argv, monkeypatch):
    """The drive the CLI builds from argv, caught before it simulates anything."""
    built = {}
    build = comfort.build_drive

    def catch(args):
        built["drive"] = build(args).drive()  # the spec the CLI builds, read
        raise SystemExit(0)

    monkeypatch.setattr(comfort, "build_drive", catch)
    with pytest.raises(SystemExit):
        comfort.main(argv)
    return built["drive"]


def test_cli_reads_an_imu_log(tmp_path, monkeypatch):
    t, R, a_W, w_V, _ = _imu_lane_change()
    f_V = _to_V(R, a_W + [0.0, 0.0, G])
    path = _logger_csv(tmp_path / "imu.csv", f_V, w_V, t, vh.STANDARD_GRAVITY_MPS2,
                       math.pi / 180.0)
    argv = ["--vehicle", str(path), "--accel", "specific_force", "--accel-units", "g",
            "--rate-units", "deg/s", "--columns",
            "t=Time,ax=AccX,ay=AccY,az=AccZ,wx=GyroX,wy=GyroY,wz=GyroZ",
            "--out", str(tmp_path / "run")]
    drive = _cli_drive(argv, monkeypatch)
    direct = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V, accel="specific_force")
    np.testing.assert_allclose(drive.acc_V, direct.acc_V, atol=1e-12)
    np.testing.assert_allclose(drive.attitude0_rad, np.radians([2.0, 1.0]), atol=1e-12)


def test_gyro_bias_of_the_still_start_is_removed(tmp_path, monkeypatch):
    # A MEMS gyroscope's uncalibrated zero-rate offsets (here 0.3, -0.5, 0.8 deg/s) tilt
    # the integrated attitude, and the gravity removed along it leaks into the horizontal
    # acceleration: T1 ends metres off.  The lane change starts still (w = 0 before 2 s),
    # so the mean rate of its first second is the bias itself, to rounding.
    t, R, a_W, w_V, _ = _imu_lane_change()
    f_V = _to_V(R, a_W + [0.0, 0.0, G])
    bias = np.radians([0.3, -0.5, 0.8])
    clean = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V, accel="specific_force")
    biased = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V + bias, accel="specific_force")
    fixed = vh.Drive.from_arrays(t, acc_V=f_V, w_V=w_V + bias, accel="specific_force",
                                 gyro_bias="still_start")
    np.testing.assert_allclose(fixed.gyro_bias_V, bias, rtol=1e-12)
    np.testing.assert_array_equal(clean.gyro_bias_V, np.zeros(3))
    assert "gyro bias (0.3, -0.5, 0.8) deg/s" in fixed.description
    X_clean, X_biased, X_fixed = (vh.drive_to_t1(d)[1] for d in (clean, biased, fixed))
    # the bias subtracted to ~1e-17 rad/s: the same T1 motion to rounding
    np.testing.assert_allclose(X_fixed, X_clean, atol=1e-9)
    assert np.max(np.abs(X_biased[:, :3] - X_clean[:, :3])) > 1.0  # kept: metres off
    # a kinematic drive's rates are corrected the same way (no attitude is integrated
    # for its gravity, but T1's orientation and the seat's rates come from them)
    kin = vh.Drive.from_arrays(t, acc_V=_to_V(R, a_W), w_V=w_V + bias,
                               attitude0_rad=np.radians([2.0, 1.0]), gyro_bias="still_start")
    np.testing.assert_allclose(kin.w_V, w_V, atol=1e-15)
    with pytest.raises(ValueError, match="gyro_bias must be one of"):
        vh.Drive.from_arrays(t, acc_V=f_V, accel="specific_force", gyro_bias="mean")
    # through the command: --gyro-bias still_start reaches the log's reading, and the
    # scenario's YAML keeps it (a re-run reads the log the same way)
    path = _logger_csv(tmp_path / "imu.csv", f_V, w_V + bias, t, 1.0, 1.0)
    argv = ["--vehicle", str(path), "--accel", "specific_force", "--gyro-bias",
            "still_start", "--columns",
            "t=Time,ax=AccX,ay=AccY,az=AccZ,wx=GyroX,wy=GyroY,wz=GyroZ",
            "--out", str(tmp_path / "run")]
    drive = _cli_drive(argv, monkeypatch)
    np.testing.assert_allclose(drive.gyro_bias_V, bias, rtol=1e-12)
    np.testing.assert_allclose(drive.acc_V, clean.acc_V, atol=1e-9)
    from hn_drake.scenario import Scenario

    sc = Scenario.vehicle(str(path), drive_options={
        "accel": "specific_force", "gyro_bias": "still_start", "columns": {
            "t": "Time", "ax": "AccX", "ay": "AccY", "az": "AccZ", "wx": "GyroX",
            "wy": "GyroY", "wz": "GyroZ"}})
    again = Scenario.from_yaml(sc.to_yaml())
    assert "gyro_bias: still_start" in sc.to_yaml()
    np.testing.assert_array_equal(again.drive.w_V, sc.drive.w_V)


@pytest.mark.parametrize("extra, message", [
    ([], "--accel specific_force"),
    (["--accel", "specific_force", "--columns", "ax"], "--columns item 'ax'"),
    (["--accel", "specific_force", "--attitude0-deg", "2"], "--attitude0-deg '2'"),
])
def test_cli_imu_errors(tmp_path, capsys, extra, message):
    t = np.arange(300) / FS
    path = tmp_path / "imu.csv"
    path.write_text("t,az\n" + "".join(f"{x:.2f},9.81\n" for x in t))
    out = tmp_path / "run"
    assert comfort.main(["--vehicle", str(path), "--out", str(out), "--no-progress",
                         *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("error:") == 1
    assert not out.exists()  # refused before anything is written


def test_cli_log_options_are_refused_for_a_manoeuvre(tmp_path, capsys):
    assert comfort.main(["--manoeuvre", "slalom", "--accel-units", "g",
                         "--out", str(tmp_path / "run")]) == 2
    assert "--accel-units: only for a --vehicle log" in capsys.readouterr().err


# -------------------------------------------------------------------- body motion


def test_steady_roll_and_pitch_equal_gradient_times_acceleration():
    cfg = vh.BodyMotionConfig()
    # passenger-car defaults: 5 deg/g in roll and 2 deg/g in pitch (BodyMotionConfig)
    assert cfg.roll_gradient_deg_per_mps2 * G == pytest.approx(5.0)
    t = np.arange(int(10 * FS) + 1) / FS
    ramp = np.clip(t / 2.0, 0.0, 1.0)
    acc = np.column_stack([-3.0 * ramp, 4.0 * ramp, 0 * t])  # braking in a left turn
    roll, pitch = vh.body_angles(t, acc, cfg)
    # 8 s after the ramp: the transient is exp(-zeta wn 8 s) ~ 1e-13 of it
    assert roll[-1, 0] == pytest.approx(math.radians(5.0 / G * 4.0), rel=1e-9)
    assert pitch[-1, 0] == pytest.approx(math.radians(2.0 / G * 3.0), rel=1e-9)
    assert roll[-1, 0] > 0 and pitch[-1, 0] > 0  # right side down, nose down
    # the drive starts in a steady turn: the body starts rolled, not swinging
    roll, _ = vh.body_angles(t, np.tile([0.0, 4.0, 0.0], (t.size, 1)), cfg)
    np.testing.assert_allclose(roll[:, 0], math.radians(5.0 / G * 4.0), rtol=1e-12)


@pytest.mark.parametrize("f_hz", [0.5, 1.5, 3.0])
def test_roll_frequency_response_matches_its_transfer_function(f_hz):
    cfg = vh.BodyMotionConfig()
    fs = 1000.0  # lsim is exact for input linear between samples: at 1 kHz a sine is
    # within (2 pi f dt)^2 / 8 = 4e-4 of it at 3 Hz (and gain error sinc^2 ~ 3e-5)
    t = np.arange(int(20 * fs) + 1) / fs
    w = 2 * np.pi * f_hz
    acc = np.zeros((t.size, 3))
    acc[:, 1] = 2.0 * np.sin(w * t)
    roll, _ = vh.body_angles(t, acc, cfg)
    last = t >= 10.0  # the transient has decayed by exp(-zeta wn 10 s) ~ 1e-16
    basis = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last])])
    (s, c), *_ = np.linalg.lstsq(basis, roll[last, 0], rcond=None)
    K = math.radians(5.0 / G)
    wn, zeta = 2 * np.pi * 1.5, 0.4
    H = K * wn**2 / (wn**2 - w**2 + 2j * zeta * wn * w)
    assert math.hypot(s, c) / 2.0 == pytest.approx(abs(H), rel=1e-3)
    assert math.atan2(c, s) == pytest.approx(np.angle(H), abs=1e-3)
    # rate and acceleration outputs are the angle's derivatives: i w and -w^2 times it
    (s1, c1), *_ = np.linalg.lstsq(basis, roll[last, 1], rcond=None)
    assert math.hypot(s1, c1) == pytest.approx(w * math.hypot(s, c), rel=1e-3)


def _turning_and_braking_drive(duration_s=10.0):
    """A smooth planar drive: speed and yaw rate vary, so a_x, a_y, yaw rate and yaw
    acceleration are all non-zero."""
    t = np.arange(int(duration_s * FS) + 1) / FS
    v = 12.0 + 2.0 * np.sin(0.5 * t) ** 2
    r = 0.2 * np.sin(0.7 * t) ** 2
    acc = np.column_stack([np.sin(t), v * r, 0 * t])
    return vh.Drive.from_arrays(t, acc_V=acc, w_V=np.column_stack([0 * t, 0 * t, r]),
                                v0_V=(v[0], 0.0, 0.0))


def test_seat_motion_is_the_rigid_body_motion_of_the_seat_point():
    cfg = vh.BodyMotionConfig(seat_left_of_roll_axis_m=0.37, seat_ahead_of_pitch_axis_m=0.3,
                              seat_above_pitch_axis_m=0.55)
    base = _turning_and_braking_drive()
    body = vh.add_body_motion(base, cfg)
    _, X0 = vh.drive_to_t1(base, drift="none")
    _, X1 = vh.drive_to_t1(body, drift="none")
    R_WV0, R_WB = rot_intrinsic_xyz(X0[:, 3:]), rot_intrinsic_xyz(X1[:, 3:])
    # the body's attitude integrated from the new rates is the model's roll and pitch
    rel = rpy_intrinsic_xyz(np.einsum("nji,njk->nik", R_WV0, R_WB))  # Rx(phi) Ry(theta)
    roll, pitch = vh.body_angles(base.t, base.acc_V, cfg)
    np.testing.assert_allclose(rel[:, :2], np.column_stack([roll[:, 0], pitch[:, 0]]),
                               atol=1e-6)  # the attitude integrator's 2nd-order error
    np.testing.assert_allclose(rel[:, 2], 0.0, atol=1e-7)
    # the seat point, placed by geometry alone: roll axis 0.4 m below and 0.37 m right of
    # it, pitch axis 0.55 m below and 0.3 m behind, Delta = c_r + Rx (c_p - c_r + Ry (-c_p))
    c_r, c_p = np.array([0.0, -0.37, -0.4]), np.array([-0.3, 0.0, -0.55])
    phi, theta = rel[:, 0], rel[:, 1]
    inner = (c_p - c_r) + np.einsum("nij,j->ni", _rot(1, theta), -c_p)
    delta = c_r + np.einsum("nij,nj->ni", _rot(0, phi), inner)
    expected = X0[:, :3] + np.einsum("nij,nj->ni", R_WV0, delta)
    # the seat's accelerations integrated twice land on it: both integrations carry the
    # attitude integrator's error (~3e-7 rad) on ~3 m/s^2 over 10 s (< 1.5e-4 m);
    # 1.5e-5 m measured over 20 s, against seat excursions of 10 mm
    np.testing.assert_allclose(X1[:, :3], expected, atol=5e-5)
    assert np.max(np.abs(delta[:, 1])) > 5e-3 and np.max(np.abs(delta[:, 2])) > 5e-3


def test_body_motion_on_a_lane_change():
    plain = vh.single_lane_change()
    rolled = vh.single_lane_change(body=vh.BodyMotionConfig())
    np.testing.assert_array_equal(plain.w_V[:, 0], 0.0)
    peak_roll_rate = np.max(np.abs(rolled.w_V[:, 0]))
    # 1.26 m/s^2 over 4 s: roll ~0.64 deg and a few deg/s of roll rate at the seat
    assert 0.02 < peak_roll_rate < 0.1
    np.testing.assert_array_equal(vh.add_body_motion(plain, vh.BodyMotionConfig()).acc_V,
                                  rolled.acc_V)
    # at constant speed there is no pitch, and the yaw rate has no x component in the
    # rolled body (Rx(phi)^T (0, 0, r) = (0, r sin phi, r cos phi)): the seat's roll rate
    # is the model's
    roll, _ = vh.body_angles(plain.t, plain.acc_V, vh.BodyMotionConfig())
    np.testing.assert_allclose(rolled.w_V[:, 0], roll[:, 1], atol=1e-15)
    np.testing.assert_allclose(rolled.w_V[:, 1], plain.w_V[:, 2] * np.sin(roll[:, 0]),
                               atol=1e-15)
    with pytest.raises(ValueError, match="already has roll/pitch rates"):
        vh.add_body_motion(rolled)


@pytest.mark.parametrize("kw, message", [
    ({"roll_natural_hz": 0.0}, "roll_natural_hz must be > 0"),
    ({"pitch_gradient_deg_per_mps2": -1.0}, "pitch_gradient_deg_per_mps2 must be >= 0"),
    ({"seat_above_roll_axis_m": float("nan")}, "seat_above_roll_axis_m must be finite"),
])
def test_bad_body_config(kw, message):
    with pytest.raises(ValueError, match=message):
        vh.BodyMotionConfig(**kw)
