"""Sourced rules for the passive-neck parameters that the human data do not inform.

Rules and the ranges a fit may search:

0. **Yaw from the human's passive yaw resonance** (``YAW_PASSIVE``, the default
   ``YAW_SOURCE``): the yaw joint's stiffness and damping that give the model's head
   Peng et al. 1996's passive peak (5.2 dB at 2.1 Hz) on its own yaw inertia.  It replaced
   rule 1 as the default in round 9: rule 1 put ``muscle_human``'s yaw resonance at 4.65
   Hz (6.3 dB) and ``muscle_uneck_his_human``'s at 11.6 Hz, where the human's passive neck
   resonates near 2 Hz; rule 1 stays an option (``YAW_SOURCES``).

1. **Yaw from roll** (``yaw_from_roll``, ``rule_plant``).  The human FRF sets fit the roll
   and pitch planes only (``hn_drake.analysis.human_fit``); the yaw joint kept the "paper"
   set's 144.5 N m/rad while ``muscle_human``'s upper roll fell to 15.8 N m/rad, so the
   fitted neck was not one neck.  The rule sets the yaw stiffness from the upper roll
   stiffness with a ratio taken from cadaveric and in-vivo kinematics (``YAW_RULE``), and
   the yaw damping so that the yaw joint keeps the roll joint's damping/stiffness ratio
   (an assumption, below).  The yaw facts of ``hn_drake.analysis.yaw`` (resonance, peak)
   are **not** used: they stay for validation.

2. **Posture kept while the pitch stiffness moves** (``rest_angles_for_posture``).  The
   passive equilibrium satisfies K (q_eq - q_rest) = tau_g(q_eq) (the plant's
   ``RevoluteSpring`` torque -K (q - q_rest) balancing the gravity generalized force, v =
   0, no active torque: the steady state of ``muscle``, whose effort cost drives the MPC
   torque to zero, ``hn_drake.analysis.calibration.static_posture``).  For a target posture
   and new stiffnesses the rest angles q_rest = q_eq - K^-1 tau_g(q_eq) keep that
   equilibrium exactly (K is diagonal: one spring a joint).  tau_g comes from the
   MultibodyPlant itself (``CalcGravityGeneralizedForces``, T1 welded upright).

Ranges (``PITCH_STIFFNESS_BOUNDS_NM_PER_RAD``, ``PITCH_REST_OFFSET_BOUNDS_RAD``): sourced
ends, or stated assumptions, for a fit that moves the pitch stiffness together with its
rest angle.

Units: stiffness N m/rad, damping N m s/rad, angles rad unless a name says deg.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hn_drake.neck_sets import NECK_JOINTS
from hn_drake.plant import PlantConfig

_J = {name: i for i, name in enumerate(NECK_JOINTS)}

# ---------------------------------------------------------------------------------------
# Sources of the yaw rule
# ---------------------------------------------------------------------------------------

#: Oda, Panjabi, Crisco et al. 1992, Clin Biomech 7:201-207 (five cadaveric occiput-C3
#: specimens, flexibility protocol, moments up to 1.5 N m): transecting the tectorial
#: membrane increased the C0-C1-C2 complex's axial rotation by 5.9 deg (7.8 %) and its
#: lateral bending by 2.3 deg (8.0 %), flexion by 6.7 deg (28.4 %), extension by 0.7 deg
#: (3.5 %).  The intact ranges of motion [deg] follow as increase / fraction (derived here
#: from the abstract's two numbers per direction; the same loading for every direction).
ODA_1992_C0_C2_INTACT_ROM_DEG: dict[str, float] = {
    "axial_rotation": 5.9 / 0.078,   # 75.6
    "lateral_bending": 2.3 / 0.080,  # 28.8
    "flexion": 6.7 / 0.284,          # 23.6
    "extension": 0.7 / 0.035,        # 20.0
}
#: Load of those ranges: +-1.5 N m (Oda et al. 1992).
ODA_1992_MOMENT_NM = 1.5

#: In-vivo share of the head's axial rotation in the upper (C0-C2) and lower (C2-T1)
#: cervical spine: one-sided head rotation, 8 asymptomatic women, dual fluoroscopy,
#: "In vivo primary and coupled segmental motions of the healthy female head-neck complex
#: during dynamic head axial rotation", J Biomech 2021 (authors not in the retrieved
#: abstract): C0-T1 55.5 +- 10.8 deg, C0-C2 39.7 +- 9.6 deg (71.3 %), C2-T1 10.0 +- 3.7
#: deg (18.6 %).  Cross-check: Ishii et al. 2004, Spine 29:E139-E144 (in-vivo MRI, 15
#: volunteers): Oc-C1 1.7 +- 1.5 deg and C1-C2 36.2 +- 4.5 deg to each side; Panjabi et al.
#: 2001, Spine 26:2692-2700 (16 cadaveric C0-C7 spines, 1.0 N m): axial rotation largest at
#: C1-C2 (56.7 deg), lateral bending 7.9 deg a level on average.
AXIAL_ROTATION_C0_C2_DEG = 39.7
AXIAL_ROTATION_C2_T1_DEG = 10.0


@dataclass(frozen=True)
class YawRule:
    """k_yaw = ratio * k_upper_roll, c_yaw = ratio * c_upper_roll.

    ratio = (C0-C2 lateral-bending ROM / C0-C2 axial-rotation ROM, same moment: the
    secant yaw/roll stiffness ratio of the upper complex, Oda et al. 1992)
          x (C0-C2 share of the C0-T1 axial rotation, in vivo, J Biomech 2021: the model's
    one yaw joint carries the whole neck's axial compliance, the lower neck's in series).

    Assumptions: the model's upper roll joint stands for the C0-C2 complex's lateral
    bending (the lower roll joint for C2-T1), and the tissue ratio holds for the lumped
    stiffness with muscle tone (the fitted roll stiffness includes tone); the in-vivo
    rotation shares reflect compliance shares under one axial torque (a series neck).
    Damping: the same damping/stiffness ratio as the reference roll joint (the same loss
    tangent c w / k at every frequency, as one viscoelastic tissue would have; an
    assumption: no in-vivo yaw damping was retrieved, and the yaw data stay for validation).
    """

    reference_joint: str = "upper_roll"
    yaw_joint: str = "upper_yaw"

    @property
    def upper_complex_ratio(self) -> float:
        """Secant yaw/roll stiffness ratio of C0-C2 (Oda et al. 1992): 0.380."""
        rom = ODA_1992_C0_C2_INTACT_ROM_DEG
        return rom["lateral_bending"] / rom["axial_rotation"]

    @property
    def upper_share(self) -> float:
        """C0-C2 share of the head's axial rotation, in vivo (J Biomech 2021): 0.799."""
        return AXIAL_ROTATION_C0_C2_DEG / (AXIAL_ROTATION_C0_C2_DEG + AXIAL_ROTATION_C2_T1_DEG)

    @property
    def ratio(self) -> float:
        """k_yaw / k_upper_roll of the rule: 0.380 x 0.799 = 0.304."""
        return self.upper_complex_ratio * self.upper_share


YAW_RULE = YawRule()

# ---------------------------------------------------------------------------------------
# The yaw joint from the human's passive yaw resonance (the default since round 9)
# ---------------------------------------------------------------------------------------

#: Peng, Hain & Peterson 1996, Biol Cybern 75:309-319: the head-neck's passive mechanics in
#: yaw (their homeomorphic model without the reflexes, its parameters from anthropometric
#: and biomechanical studies) give head-in-space per trunk rotation a resonant peak of
#: 5.2 dB at 2.1 Hz.
PENG_1996_PASSIVE_PEAK_HZ = 2.1
PENG_1996_PASSIVE_PEAK_DB = 5.2


def transmissibility(r: float | np.ndarray, zeta: float) -> np.ndarray:
    """|head-in-space / trunk| of a base-driven mass-spring-damper at frequency ratio
    r = f / f_n: sqrt((1 + (2 zeta r)^2) / ((1 - r^2)^2 + (2 zeta r)^2))."""
    r = np.asarray(r, float)
    d = (2.0 * zeta * r) ** 2
    return np.sqrt((1.0 + d) / ((1.0 - r * r) ** 2 + d))


def transmissibility_peak_ratio(zeta: float) -> float:
    """The frequency ratio r = f_peak / f_n of ``transmissibility``'s maximum:
    r^2 = (sqrt(1 + 8 zeta^2) - 1) / (4 zeta^2) (d|T|^2/dr = 0; below 1: a damper passes
    force to the head above f_n)."""
    z2 = zeta * zeta
    return math.sqrt((math.sqrt(1.0 + 8.0 * z2) - 1.0) / (4.0 * z2))


@functools.cache
def _damping_ratio_for_peak(peak_db: float) -> float:
    from scipy.optimize import brentq

    target = 10.0 ** (peak_db / 20.0)
    peak = lambda z: float(transmissibility(transmissibility_peak_ratio(z), z))  # noqa: E731
    return float(brentq(lambda z: peak(z) - target, 1e-3, 2.0, xtol=1e-12))


@dataclass(frozen=True)
class YawPassive:
    """The yaw joint's stiffness and damping that give the model's head the human's
    passive yaw resonance (Peng et al. 1996: ``peak_hz``, ``peak_db``).

    The joint with the others held is a base-driven mass-spring-damper on the head's yaw
    inertia I (the plant's mass matrix at the paper posture, ``yaw_inertia_kg_m2``): the
    damping ratio is the one whose transmissibility peak is ``peak_db`` high, the natural
    frequency f_n = peak_hz / r_peak(zeta), k = I (2 pi f_n)^2, c = 2 zeta sqrt(k I).  No
    yaw data enter: the resonance is a source's number for the passive neck, as the pitch
    ranges are (the closed-loop yaw facts, with the reflexes, stay for validation:
    ``hn_drake.analysis.yaw``).  Assumptions: the coupling of the yaw joint to the others
    is left out (measured on the plant: the passive peak of the whole neck lies within
    ``tests/test_neck_rules.py``'s tolerance of the held-joint one), and the model's one
    yaw joint carries the whole neck's axial compliance (the lower neck's yaw is locked).
    """

    peak_hz: float = PENG_1996_PASSIVE_PEAK_HZ
    peak_db: float = PENG_1996_PASSIVE_PEAK_DB
    yaw_joint: str = "upper_yaw"

    @property
    def damping_ratio(self) -> float:
        """zeta with max_r |T(r, zeta)| = 10^(peak_db / 20): 0.343 for 5.2 dB."""
        return _damping_ratio_for_peak(self.peak_db)

    @property
    def natural_frequency_hz(self) -> float:
        """f_n = peak_hz / r_peak(zeta): 2.30 Hz for 2.1 Hz, 5.2 dB."""
        return self.peak_hz / transmissibility_peak_ratio(self.damping_ratio)

    #: The yaw joint's own damping ratio and natural frequency [Hz] (held-joint terms)
    #: that give the whole passive plant (the "paper" neck, every joint free) that peak:
    #: its coupling to the other joints (the yaw axis tilted with the head's 16 deg of
    #: pitch, the mass matrix's roll-yaw entry) takes 1.1 dB off the held-joint peak
    #: (measured: 4.14 dB at 2.13 Hz with ``damping_ratio``, ``natural_frequency_hz``).
    #: Calibrated by ``calibrate_yaw_passive()`` (its result, rounded to 4 digits; the
    #: plant's peak is then within 0.02 Hz and 0.05 dB of Peng's, tests/test_neck_rules.py).
    joint_damping_ratio: float = 0.2795
    joint_natural_frequency_hz: float = 2.176

    def joint(self, inertia_kg_m2: float, zeta: float | None = None,
              f_n_hz: float | None = None) -> tuple[float, float]:
        """(stiffness [N m/rad], damping [N m s/rad]) of the yaw joint on a head of yaw
        inertia ``inertia_kg_m2`` (default: the calibrated joint terms)."""
        zeta = self.joint_damping_ratio if zeta is None else zeta
        f_n = self.joint_natural_frequency_hz if f_n_hz is None else f_n_hz
        w = 2.0 * math.pi * f_n
        k = inertia_kg_m2 * w * w
        return k, 2.0 * zeta * math.sqrt(k * inertia_kg_m2)


YAW_PASSIVE = YawPassive()


def passive_yaw_peak(plant: PlantConfig, f_lo_hz: float = 0.5, f_hi_hz: float = 8.0,
                     lines: int = 300) -> tuple[float, float]:
    """(frequency [Hz], height [dB]) of the passive head-in-space yaw peak of ``plant``
    (the "passive" configuration, every joint free): the linearised loop's head_wz / t1_wz
    on ``lines`` log-spaced lines, refined by a parabola in (log f, dB)."""
    from hn_drake.linear import input_direction, linearize
    from hn_drake.scenario import Scenario

    f = np.geomspace(f_lo_hz, f_hi_hz, lines)
    lin = linearize(Scenario.yaw("passive", duration=10.0, plant=plant),
                    {"yaw": input_direction("yaw")})
    H = lin.frf("yaw", ["head_wz", "t1_wz"], f)
    db = 20.0 * np.log10(np.abs(H[:, 0] / H[:, 1]))
    i = int(np.argmax(db))
    if i in (0, len(f) - 1):
        raise ValueError(f"the passive yaw peak lies outside {f_lo_hz}-{f_hi_hz} Hz")
    a, b, c = np.polyfit(np.log10(f[i - 1:i + 2]), db[i - 1:i + 2], 2)
    x = -b / (2.0 * a)
    return float(10.0 ** x), float(c - b * b / (4.0 * a))


def calibrate_yaw_passive(plant: PlantConfig | None = None,
                          target: YawPassive = YAW_PASSIVE) -> tuple[float, float]:
    """The yaw joint's (damping ratio, natural frequency [Hz]) that put ``plant``'s (default
    the "paper" neck's) passive yaw peak at ``target.peak_hz`` and ``peak_db``: a Newton
    solve from the held-joint terms (a few linearisations, ~10 s)."""
    from scipy.optimize import least_squares

    plant = PlantConfig() if plant is None else plant
    inertia = yaw_inertia_kg_m2(plant)
    j = _J[target.yaw_joint]

    def residual(x):
        k, c = target.joint(inertia, x[0], x[1])
        kk, cc = list(plant.stiffness()), list(plant.damping())
        kk[j], cc[j] = k, c
        hz, db = passive_yaw_peak(dataclasses.replace(
            plant, stiffness_nm_per_rad=kk, damping_nms_per_rad=cc))
        return [np.log(hz / target.peak_hz) * 20.0, db - target.peak_db]

    res = least_squares(residual, [target.damping_ratio, target.natural_frequency_hz],
                        bounds=([0.01, 0.5], [1.5, 10.0]), xtol=1e-10, ftol=1e-10)
    return float(res.x[0]), float(res.x[1])

#: How a fitted neck's yaw joint is set (``hn_drake.analysis.fit_neck.neck_record``):
#: "passive_resonance" (``YAW_PASSIVE``, the default) or "roll_ratio" (``YAW_RULE``, the
#: rule of rounds 6-8: a fit recorded without a "yaw_source" used it).
YAW_SOURCES: tuple[str, ...] = ("passive_resonance", "roll_ratio")
YAW_SOURCE = "passive_resonance"


def recorded_yaw_source(record: dict) -> str:
    """The yaw source a fit's record (best.json, a checkpoint's settings) says it used; a
    record made before the choice used the roll ratio."""
    return record.get("yaw_source", "roll_ratio")


def yaw_from_roll(stiffness_nm_per_rad: Sequence[float], damping_nms_per_rad: Sequence[float],
                  rule: YawRule = YAW_RULE) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(stiffness, damping) per joint (``NECK_JOINTS`` order) with the yaw joint set by the
    rule from the reference (upper roll) joint; every other joint as given."""
    k, c = [float(x) for x in stiffness_nm_per_rad], [float(x) for x in damping_nms_per_rad]
    if len(k) != len(NECK_JOINTS) or len(c) != len(NECK_JOINTS):
        raise ValueError(f"need {len(NECK_JOINTS)} stiffness and damping values")
    ref, yaw = _J[rule.reference_joint], _J[rule.yaw_joint]
    k[yaw] = rule.ratio * k[ref]
    c[yaw] = rule.ratio * c[ref]
    return tuple(k), tuple(c)


def rule_plant(plant: PlantConfig, rule: YawRule = YAW_RULE) -> PlantConfig:
    """``plant`` with its yaw joint's stiffness and damping set by ``yaw_from_roll`` (as
    overrides over its neck set: ``PlantConfig(neck="muscle_human")`` keeps its name, so a
    scenario for a fitted configuration runs on this neck, ``scenario.fitted_plant``)."""
    k, c = yaw_from_roll(plant.stiffness(), plant.damping(), rule)
    return dataclasses.replace(plant, stiffness_nm_per_rad=list(k), damping_nms_per_rad=list(c))


def _welded(plant: PlantConfig) -> PlantConfig:
    return dataclasses.replace(plant, trunk="welded", time_step_s=0.0)


def _built(plant: PlantConfig):
    from pydrake.systems.framework import DiagramBuilder

    from hn_drake.plant import add_head_neck_plant

    builder = DiagramBuilder()
    hn = add_head_neck_plant(builder, _welded(plant))
    return hn, hn.plant.CreateDefaultContext()


def passive_posture_rad(plant: PlantConfig) -> np.ndarray:
    """The passive equilibrium (5,) [rad] of ``plant`` from its initial posture (the
    internal model ``NeckModel.passive_equilibrium``: gravity and springs balance)."""
    from hn_drake.model import NeckModel

    return NeckModel(config=plant).passive_equilibrium(plant.q_initial_rad)


def yaw_inertia_kg_m2(plant: PlantConfig, q_rad: Sequence[float] | None = None) -> float:
    """The yaw joint's mass-matrix diagonal [kg m^2] at ``q_rad`` (default: the passive
    equilibrium): the head's inertia about the upper yaw axis, the other joints held."""
    hn, ctx = _built(plant)
    q = passive_posture_rad(plant) if q_rad is None else np.asarray(q_rad, float)
    hn.plant.SetPositions(ctx, q)
    M = hn.plant.CalcMassMatrix(ctx)
    i = hn.neck_v_index[_J["upper_yaw"]]
    return float(M[i, i])


def yaw_natural_frequency_hz(plant: PlantConfig) -> float:
    """f = sqrt(k_yaw / I_yaw) / (2 pi) [Hz], I_yaw from the plant (``yaw_inertia_kg_m2``):
    the undamped yaw mode with the other joints held (the coupling to the upper roll, mass
    matrix entry about 1e-3 kg m^2 against 0.013 and 0.028 on the diagonal, is left out)."""
    k = float(plant.stiffness()[_J["upper_yaw"]])
    return math.sqrt(k / yaw_inertia_kg_m2(plant)) / (2.0 * math.pi)


def yaw_damping_ratio(plant: PlantConfig) -> float:
    """zeta = c / (2 sqrt(k I)) of the yaw joint (held-joint mode, as above)."""
    j = _J["upper_yaw"]
    k, c = float(plant.stiffness()[j]), float(plant.damping()[j])
    return c / (2.0 * math.sqrt(k * yaw_inertia_kg_m2(plant)))


# ---------------------------------------------------------------------------------------
# Posture kept while the stiffness moves
# ---------------------------------------------------------------------------------------

def gravity_torques_nm(plant: PlantConfig, q_rad: Sequence[float]) -> np.ndarray:
    """tau_g(q) (5,) [N m]: the gravity generalized forces of the neck joints at q (the
    MultibodyPlant's ``CalcGravityGeneralizedForces``, T1 welded upright, the plant's own
    gravity ``PlantConfig.gravity_W``)."""
    hn, ctx = _built(plant)
    hn.plant.SetPositions(ctx, np.asarray(q_rad, float))
    tau = hn.plant.CalcGravityGeneralizedForces(ctx)
    return np.asarray(tau, float)[hn.neck_v_index]


def rest_angles_for_posture(plant_config: PlantConfig, stiffness: Sequence[float],
                            target_q: Sequence[float],
                            tau_g_nm: Sequence[float] | None = None) -> tuple[float, ...]:
    """The springs' rest angles (5,) [rad] that make ``target_q`` the passive equilibrium of
    ``plant_config`` with the joint stiffnesses ``stiffness`` [N m/rad]:
    q_rest = target_q - tau_g(target_q) / k, exactly (K diagonal; the gravity torques from
    the plant itself: they do not depend on the springs).  A joint with k = 0 keeps the
    plant's rest angle, and needs tau_g = 0 there (else no rest angle can hold the posture:
    ValueError).  ``tau_g_nm``: ``gravity_torques_nm(plant_config, target_q)`` if the caller
    has it (a fit's candidates share it).  Use with ``dataclasses.replace(plant_config,
    stiffness_nm_per_rad=..., q_rest_rad=...)``."""
    k = np.asarray(stiffness, float)
    q = np.asarray(target_q, float)
    if k.shape != (len(NECK_JOINTS),) or q.shape != (len(NECK_JOINTS),):
        raise ValueError(f"need {len(NECK_JOINTS)} stiffnesses and target angles")
    tau_g = (gravity_torques_nm(plant_config, q) if tau_g_nm is None
             else np.asarray(tau_g_nm, float))
    rest = np.array(plant_config.q_rest_rad, float)
    for i in range(len(k)):
        if k[i] != 0.0:
            rest[i] = q[i] - tau_g[i] / k[i]
        elif abs(tau_g[i]) > 1e-12:
            raise ValueError(f"joint {NECK_JOINTS[i]} has no spring but carries "
                             f"{tau_g[i]:.3g} N m of gravity at the target posture")
    return tuple(float(x) for x in rest)


def with_pitch_stiffness(plant: PlantConfig, k_lower_pitch_nm_per_rad: float,
                         k_upper_pitch_nm_per_rad: float,
                         target_q: Sequence[float] | None = None) -> PlantConfig:
    """``plant`` with new pitch stiffnesses and the rest angles that keep ``target_q``
    (default: ``plant``'s own passive equilibrium) as its passive equilibrium."""
    q = passive_posture_rad(plant) if target_q is None else np.asarray(target_q, float)
    k = list(plant.stiffness())
    k[_J["lower_pitch"]] = float(k_lower_pitch_nm_per_rad)
    k[_J["upper_pitch"]] = float(k_upper_pitch_nm_per_rad)
    rest = rest_angles_for_posture(plant, k, q)
    return dataclasses.replace(plant, stiffness_nm_per_rad=k, q_rest_rad=list(rest))


# ---------------------------------------------------------------------------------------
# Ranges for a fit of the pitch stiffness with its rest angle
# ---------------------------------------------------------------------------------------

#: Flexion-extension (pitch) stiffness range per lumped joint [N m/rad].
#: Lower ends, tissue only in vitro: lower joint 2.2 N m/rad (the low-load secant of Panjabi
#: et al. 2001, Spine 26:2692-2700, lumped per level: ``hn_drake.analysis.calibration.
#: CalibrationBounds``); upper joint 3.9 N m/rad (C0-C2 complex, Oda et al. 1992, Clin
#: Biomech 7:201-207: flexion 23.6 deg + extension 20.0 deg at +-1.5 N m, 21.8 deg a side on
#: average: 1.5 N m / 0.380 rad).  Upper end 590 N m/rad for both: ten times the
#: per-segment 59 N m/rad of Voo et al. 1998 (an assumption for muscle tone, as in the
#: "paper" calibration; no in-vivo pitch stiffness with tone retrieved).
PITCH_STIFFNESS_BOUNDS_NM_PER_RAD: dict[str, tuple[float, float]] = {
    "lower_pitch": (2.2, 590.0),
    "upper_pitch": (round(ODA_1992_MOMENT_NM / math.radians(
        0.5 * (ODA_1992_C0_C2_INTACT_ROM_DEG["flexion"]
               + ODA_1992_C0_C2_INTACT_ROM_DEG["extension"])), 2), 590.0),
}
#: Short name of the same bounds.
PITCH_BOUNDS = PITCH_STIFFNESS_BOUNDS_NM_PER_RAD

#: Range of a pitch joint's rest angle relative to the paper's initial posture
#: (``plant.Q_INITIAL_RAD``) [rad]: +-13 deg.  Source: Newell, Blouin, Street, Cripton &
#: Siegmund 2018, J Biomech ("The neutral posture of the human cervical spine is not
#: unique", 11 subjects, fluoroscopy): head postures 6-13 deg more extended while moving
#: through neutral than resting upright, vertebral angles 11 deg more extended to 10 deg
#: more flexed.  Reading that spread of "neutral" as the range where an unloaded spring
#: may sit is an assumption.
PITCH_REST_OFFSET_BOUNDS_RAD: tuple[float, float] = (math.radians(-13.0), math.radians(13.0))


def rest_offsets_within_bounds(plant: PlantConfig) -> bool:
    """Whether both pitch rest angles lie within ``PITCH_REST_OFFSET_BOUNDS_RAD`` of the
    paper's initial posture."""
    from hn_drake.plant import Q_INITIAL_RAD

    lo, hi = PITCH_REST_OFFSET_BOUNDS_RAD
    return all(lo <= plant.q_rest_rad[_J[j]] - Q_INITIAL_RAD[_J[j]] <= hi
               for j in ("lower_pitch", "upper_pitch"))
