"""The head's response to trunk yaw, and what is known of the human's: for VALIDATION only.

``YAW_FACTS`` holds the human head-neck yaw facts, each with its source (none of them is
used in any fit: the fitted sets of ``hn_drake.analysis.human_fit`` are roll and pitch
sets).  ``yaw_response`` runs a T1 yaw multisine (``Scenario.yaw``) and estimates the
head-in-space yaw per trunk yaw FRF with the project's estimator
(``hn_drake.analysis.frf.multisine_frf``), its peak (frequency and height) and its
low-frequency gain; ``yaw_report`` tabulates them for several configurations beside the
facts.

**Which signal.**  The FRF is the head's angular velocity about the earth vertical per
T1's (``head_wz`` / ``t1_wz``, world frame): for rigid rotation it equals head yaw angle
per trunk yaw angle, the quantity the human studies report (head-in-space per trunk).
The Euler yaw angle ``head_yaw`` is not that: with the head pitched by theta (about 16 deg
at the paper's posture) the intrinsic roll-pitch-yaw yaw of a rotation psi about the
vertical is psi / cos(theta) to first order, 1.040 at 15.9 deg, so ``head_yaw / t1_yaw``
reads 1.04 where the head simply turns with the trunk (``euler_gain`` in the output, for
comparison; tested).

**Peak.**  The largest gain over the excited lines, refined by a parabola through the
three lines around it in (log f, dB); a peak on the band's first or last line is reported
with ``peak_in_band = False`` (the resonance lies outside the band).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hn_drake.analysis.frf import multisine_frf
from hn_drake.errors import InputError
from hn_drake.neck_rules import PENG_1996_PASSIVE_PEAK_DB, PENG_1996_PASSIVE_PEAK_HZ
from hn_drake.perturbation import MultisineSpec


@dataclass(frozen=True)
class YawFact:
    """One literature fact: value (None where only a statement was retrieved), unit,
    source (author, year, journal), what was measured or modelled."""

    value: float | tuple[float, float] | None
    unit: str
    source: str
    note: str


_PENG_1996 = "Peng, Hain & Peterson 1996, Biol Cybern 75:309-319"
_REVISITED = ("'Mechanisms controlling human head stabilization during random rotational "
              "perturbations in the horizontal plane revisited' (PMC4886158, about 2016; "
              "17 subjects; authors and journal not in the retrieved text)")

#: Human head-neck yaw facts (validation only).  The 1996 numbers are those of a
#: homeomorphic model (parameters from anthropometric, biomechanical and physiological
#: studies) whose closed loop "closely fit[s] human data": model results, not measurements.
YAW_FACTS: dict[str, YawFact] = {
    "passive_resonance_hz": YawFact(
        PENG_1996_PASSIVE_PEAK_HZ, "Hz", _PENG_1996,
        "head-neck mechanics without reflexes under trunk yaw: second-order, underdamped; "
        "an INPUT since round 9: the fitted necks' yaw joint is calibrated to it "
        "(hn_drake.neck_rules.YAW_PASSIVE), so it no longer validates them"),
    "passive_peak_db": YawFact(PENG_1996_PASSIVE_PEAK_DB, "dB", _PENG_1996,
                               "the resonant peak of the same (an input too, as above)"),
    "ccr_damping_fraction": YawFact(
        0.07, "1", _PENG_1996, "the cervicocollic reflex alone damps the response ~7 %"),
    "vcr_damping_fraction": YawFact(
        0.75, "1", _PENG_1996, "the vestibulocollic reflex alone damps head oscillations 75 %; "
        "it also raises the low-frequency compensation (phase minimum 0.1 Hz, phase peak "
        "1.1 Hz)"),
    "closed_loop_resonance_hz": YawFact(
        2.9, "Hz", _PENG_1996, "mechanics + VCR + CCR: the peak moves to 2.9 Hz"),
    "closed_loop_peak_db": YawFact(1.1, "dB", _PENG_1996, "and falls to 1.1 dB"),
    "vcr_to_ccr_strength": YawFact(
        10.0, "1", "Peng, Hain & Peterson 1999, IEEE Trans Biomed Eng 46:1269-1280",
        "the VCR about ten times stronger than the CCR in yaw in normal humans (model "
        "study); VCR and CCR reduce the head wobble (resonances) around 2 Hz"),
    "unity_gain_band_hz": YawFact(
        (1.0, 2.0), "Hz", _REVISITED,
        "head-in-space per trunk gain ~1 between 1 and 2 Hz, above 1 above 2 Hz (the head "
        "moves more than the trunk); seated, actuated chair, pseudorandom yaw, the protocol "
        "of Keshner & Peterson 1995 (J Neurophysiol; not itself retrieved)"),
    "low_frequency_his_gain": YawFact(
        None, "1", _REVISITED + "; Goldberg & Cullen 2011, Exp Brain Res 210:331-345",
        "no number retrieved: the head is held fairly steady in space below 1 Hz only with "
        "vision; compensation deteriorates with eyes closed and further with a mental task "
        "(so the gain tends to 1, head with trunk); in humans and monkeys head "
        "stabilisation is ineffective during low-frequency yaw body movements"),
    "c0_c2_yaw_to_roll_stiffness": YawFact(
        0.380, "1", "Oda et al. 1992, Clin Biomech 7:201-207 (derived)",
        "C0-C1-C2 in vitro at +-1.5 N m: axial rotation 75.6 deg, lateral bending 28.8 deg "
        "(derived from the reported increases 5.9 deg = 7.8 % and 2.3 deg = 8.0 % after "
        "tectorial-membrane transection): secant stiffness ratio yaw/roll 28.8/75.6"),
    "c1_c2_axial_rotation_deg": YawFact(
        56.7, "deg", "Panjabi et al. 2001, Spine 26:2692-2700",
        "in vitro C0-C7, 1.0 N m: axial rotation largest at C1-C2; lateral bending 7.9 deg "
        "a level on average (so C1-C2 alone is ~7x softer in yaw than a level in roll)"),
    "c1_c2_axial_rotation_in_vivo_deg": YawFact(
        36.2, "deg", "Ishii et al. 2004, Spine 29:E139-E144",
        "in vivo MRI, 15 volunteers, maximal head rotation: C1-C2 36.2 +- 4.5 deg, Oc-C1 "
        "1.7 +- 1.5 deg to each side"),
    "upper_share_of_axial_rotation": YawFact(
        0.713, "1", "J Biomech 2021, 'In vivo primary and coupled segmental motions of the "
        "healthy female head-neck complex during dynamic head axial rotation'",
        "8 women, dual fluoroscopy: C0-C2 39.7 deg of C0-T1 55.5 deg (71.3 %), C2-T1 10.0 "
        "deg (18.6 %): most axial rotation is at C0-C2 (mostly C1-C2)"),
}

#: The human's passive resonance as a frequency band for a check: Peng et al.'s 2.1 Hz
#: (passive) to 2.9 Hz (with reflexes); the model's "passive" configuration is compared with
#: the passive value, a closed-loop configuration with the closed-loop one.
HUMAN_PASSIVE_RESONANCE_HZ = YAW_FACTS["passive_resonance_hz"].value
HUMAN_CLOSED_LOOP_RESONANCE_HZ = YAW_FACTS["closed_loop_resonance_hz"].value

#: The yaw experiment simulated here (assumption, no source's numbers: none retrieved):
#: flat angular-acceleration multisine 0.2-25 Hz on a 5 s period (0.2 Hz lines, 30 after
#: rounding), 0.5 rad/s^2 RMS (the default of ``Scenario.yaw``: T1 yaw within +-6 deg),
#: 3 periods with the first discarded.  The band reaches past the "paper" neck's yaw mode
#: (~17 Hz held-joint) so that its peak is inside; the issue's 0.2-4.2 Hz band is
#: ``ISSUE_SPEC``.
YAW_SPEC = MultisineSpec(f_min_hz=0.2, f_max_hz=25.0, num_lines=40, period_s=5.0, rms=0.5)
YAW_PERIODS = 3
ISSUE_SPEC = MultisineSpec(f_min_hz=0.2, f_max_hz=4.2, num_lines=20, period_s=5.0, rms=0.5)
#: The low-frequency gain is read at the lowest line at or below this [Hz].
LOW_FREQUENCY_HZ = 0.3


@dataclass
class YawResponse:
    """``yaw_response``'s result.  frf: freq, gain, phase_deg, coherence (head-in-space
    yaw rate per T1 yaw rate) and euler_gain (head_yaw / t1_yaw, for comparison);
    peak_hz, peak_db (20 log10 of the peak gain), peak_in_band; low_frequency_gain at
    low_frequency_hz; max_tau_yaw_nm: the largest active yaw torque of the run."""

    config: str
    frf: pd.DataFrame
    peak_hz: float
    peak_db: float
    peak_in_band: bool
    low_frequency_gain: float
    low_frequency_hz: float
    max_tau_yaw_nm: float
    solver_failures: int


def yaw_frf(signals: pd.DataFrame, spec: MultisineSpec,
            transient_periods: int = 1) -> pd.DataFrame:
    """Head-in-space yaw per T1 yaw FRF from a yaw run's signals (module docstring)."""
    t = signals["t"].to_numpy()
    fs = 1.0 / float(np.median(np.diff(t)))
    f = spec.lines_hz()
    out = multisine_frf(signals["t1_wz"].to_numpy(), signals["head_wz"].to_numpy(), fs, f,
                        spec.period_s, transient_periods)
    euler = multisine_frf(signals["t1_yaw"].to_numpy(), signals["head_yaw"].to_numpy(), fs, f,
                          spec.period_s, transient_periods)
    out["euler_gain"] = euler["gain"].to_numpy()
    return out


def frf_peak(frf: pd.DataFrame) -> tuple[float, float, bool]:
    """(frequency [Hz], height [dB], inside the band) of the FRF's largest gain: a parabola
    through the largest line and its neighbours in (log10 f, dB); the line itself where the
    largest is the band's first or last (then inside = False)."""
    f = frf["freq"].to_numpy()
    db = 20.0 * np.log10(frf["gain"].to_numpy())
    i = int(np.argmax(db))
    if i == 0 or i == len(f) - 1:
        return float(f[i]), float(db[i]), False
    x = np.log10(f[i - 1:i + 2])
    a, b, c = np.polyfit(x, db[i - 1:i + 2], 2)
    if a >= 0:  # not a maximum (flat): the line
        return float(f[i]), float(db[i]), True
    x0 = -b / (2 * a)
    return float(10 ** x0), float(c - b * b / (4 * a)), True


def low_frequency_gain(frf: pd.DataFrame, f_max_hz: float = LOW_FREQUENCY_HZ) -> tuple[float,
                                                                                         float]:
    """(gain, frequency) at the lowest excited line (at most ``f_max_hz``)."""
    f = frf["freq"].to_numpy()
    if f[0] > f_max_hz + 1e-9:
        raise ValueError(f"the band starts at {f[0]} Hz, above {f_max_hz} Hz")
    return float(frf["gain"].iloc[0]), float(f[0])


def yaw_response(config="muscle", plant=None, spec: MultisineSpec = YAW_SPEC,
                 periods: int = YAW_PERIODS, mode: str = "fast", seed: int = 0,
                 **scenario_kw) -> YawResponse:
    """Runs ``Scenario.yaw(config, ...)`` for ``periods`` periods of ``spec`` (the first
    discarded) and returns the head-in-space yaw FRF, its peak and low-frequency gain.
    ``plant``: a ``PlantConfig`` (None: the scenario's default; a fitted configuration's
    name then runs on its fitted neck, ``hn_drake.scenario.fitted_plant``)."""
    from hn_drake import Scenario, simulate

    if plant is not None:
        scenario_kw["plant"] = plant
    duration = periods * spec.period_s
    sc = Scenario.yaw(config=config, duration=duration, mode=mode, seed=seed,
                      spec=dataclasses.replace(spec, seed=seed), **scenario_kw)
    res = simulate(sc)
    frf = yaw_frf(res.signals, spec)
    peak_hz, peak_db, inside = frf_peak(frf)
    g0, f0 = low_frequency_gain(frf)
    return YawResponse(
        config=config if isinstance(config, str) else getattr(config, "name", "custom"),
        frf=frf, peak_hz=peak_hz, peak_db=peak_db, peak_in_band=inside,
        low_frequency_gain=g0, low_frequency_hz=f0,
        max_tau_yaw_nm=float(res.signals["tau_upper_yaw"].abs().max()),
        solver_failures=int(res.solver_stats.get("failures", 0)))


#: Lines of the linearised loop's yaw FRF (``linear_yaw_response``): log-spaced over the
#: multisine's band, dense enough that the peak's parabola is exact to < 0.01 dB.
LINEAR_LINES = 300


def linear_yaw_response(config="muscle", plant=None, spec: MultisineSpec = YAW_SPEC,
                        lines: int = LINEAR_LINES, **scenario_kw) -> YawResponse:
    """``yaw_response`` from the linearised closed loop (``hn_drake.linear``; exact for small
    motions, the simulated multisine's amplitude is 0.5 rad/s^2): head_wz / t1_wz on
    ``lines`` log-spaced lines over ``spec``'s band, in milliseconds a line against a
    simulation of the whole multisine.  ``euler_gain`` is head_yaw / t1_yaw; the active
    yaw torque and solver failures are the linear loop's nominal (0)."""
    from hn_drake import Scenario
    from hn_drake.linear import input_direction, linearize

    if plant is not None:
        scenario_kw["plant"] = plant
    sc = Scenario.yaw(config=config, duration=10.0, **scenario_kw)
    lin = linearize(sc, {"yaw": input_direction("yaw")}, max_freq_hz=max(spec.f_max_hz, 10.0))
    f = np.geomspace(spec.f_min_hz, spec.f_max_hz, lines)
    H = lin.frf("yaw", ["head_wz", "t1_wz", "head_yaw", "t1_yaw"], f)
    G = H[:, 0] / H[:, 1]
    frf = pd.DataFrame({"freq": f, "gain": np.abs(G), "phase_deg": np.degrees(np.angle(G)),
                        "coherence": 1.0, "euler_gain": np.abs(H[:, 2] / H[:, 3])})
    peak_hz, peak_db, inside = frf_peak(frf)
    g0, f0 = low_frequency_gain(frf, max(LOW_FREQUENCY_HZ, spec.f_min_hz))
    return YawResponse(
        config=config if isinstance(config, str) else getattr(config, "name", "custom"),
        frf=frf, peak_hz=peak_hz, peak_db=peak_db, peak_in_band=inside,
        low_frequency_gain=g0, low_frequency_hz=f0, max_tau_yaw_nm=0.0, solver_failures=0)


def yaw_report(configs: Sequence, plants: dict | None = None,
               spec: MultisineSpec = YAW_SPEC, periods: int = YAW_PERIODS,
               mode: str = "fast", method: str = "time") -> pd.DataFrame:
    """One row per configuration (a name, or a (label, config, plant) triple): peak
    frequency and height, low-frequency gain, the Euler-angle gain at the lowest line, the
    yaw joint's stiffness and held-joint natural frequency, and the peak frequency over
    the human's (``HUMAN_PASSIVE_RESONANCE_HZ`` 2.1 Hz, 5.2 dB; closed loop 2.9 Hz, 1.1 dB).
    ``plants``: {label: PlantConfig} for the configurations given by name.  ``method``:
    "time" (``yaw_response``, the simulated multisine) or "linear"
    (``linear_yaw_response``)."""
    from hn_drake.neck_rules import yaw_natural_frequency_hz

    if method not in ("time", "linear"):
        raise InputError(f"method must be 'time' or 'linear', got {method!r}")
    from hn_drake.plant import PlantConfig
    from hn_drake.scenario import fitted_plant

    rows = []
    for item in configs:
        label, config, plant = item if isinstance(item, tuple) else (
            item, item, (plants or {}).get(item))
        r = (yaw_response(config, plant, spec, periods, mode) if method == "time" else
             linear_yaw_response(config, plant, spec))
        used = fitted_plant(config, plant or PlantConfig())
        rows.append({
            "label": label, "config": r.config,
            "k_yaw_nm_per_rad": float(used.stiffness()[4]),
            "c_yaw_nms_per_rad": float(used.damping()[4]),
            "f_yaw_held_hz": yaw_natural_frequency_hz(used),
            "peak_hz": r.peak_hz, "peak_db": r.peak_db, "peak_in_band": r.peak_in_band,
            "peak_to_human_passive": r.peak_hz / HUMAN_PASSIVE_RESONANCE_HZ,
            "peak_to_human_closed_loop": r.peak_hz / HUMAN_CLOSED_LOOP_RESONANCE_HZ,
            "low_frequency_hz": r.low_frequency_hz,
            "low_frequency_gain": r.low_frequency_gain,
            "low_frequency_euler_gain": float(r.frf["euler_gain"].iloc[0]),
            "gain_at_2hz": float(np.interp(math.log10(2.0), np.log10(r.frf["freq"]),
                                           r.frf["gain"])),
            "max_tau_yaw_nm": r.max_tau_yaw_nm, "solver_failures": r.solver_failures,
        })
    return pd.DataFrame(rows)


#: The MPC's yaw terms a sweep may move: the upper neck's yaw angle and rate weights of W
#: (``tz2``, ``wz2``) and the vestibular head-in-space yaw-rate weight (``vz``).
YAW_WEIGHTS = ("tz2", "wz2", "vz")


def yaw_weight_sweep(config: str, values: dict[str, Sequence[float]],
                     spec: MultisineSpec = YAW_SPEC) -> pd.DataFrame:
    """The linearised head-in-space yaw of the MPC configuration ``config`` (on its own,
    fitted, neck) with one yaw weight at a time (``YAW_WEIGHTS``) set to each of
    ``values[name]``, the others the configuration's: a row each (weight, value, peak
    frequency and height, low-frequency gain).  What the MPC's yaw terms can do to the
    resonance (VALIDATION facts only: nothing here is fitted)."""
    from hn_drake.controllers.mpc import MpcConfig
    from hn_drake.resolve import resolve

    unknown = sorted(set(values) - set(YAW_WEIGHTS))
    if unknown:
        raise InputError(f"unknown yaw weight(s) {unknown}; valid: {list(YAW_WEIGHTS)}")
    r = resolve(config)
    mpc = r.cns.controller
    if not isinstance(mpc, MpcConfig):
        raise InputError(f"configuration {config!r} has no MPC ({type(mpc).__name__}): "
                         "its yaw weights cannot be swept")
    rows = []
    for name, vals in values.items():
        for v in vals:
            if name == "vz":  # (validated as a configuration's: names not given 0)
                vest = dict(mpc.vestibular_weights or {}) | {"vz": float(v)}
                c = dataclasses.replace(mpc, vestibular_weights=vest).normalized()
            else:
                c = mpc.with_tunables({name: float(v)})
            y = linear_yaw_response(dataclasses.replace(r.cns, controller=c), r.plant, spec)
            rows.append({"config": config, "weight": name, "value": float(v),
                         "peak_hz": y.peak_hz, "peak_db": y.peak_db,
                         "peak_in_band": y.peak_in_band,
                         "low_frequency_gain": y.low_frequency_gain})
    return pd.DataFrame(rows)
