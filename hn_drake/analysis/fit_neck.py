"""The passive neck as fit parameters: which joints a parameter sets, its sourced range,
and the neck record (a fitted configuration's "neck", ``hn_drake.neck_sets``) that a set
of values makes.

One neck (issue 28): what the data fit sets its own joints, and what they do not inform
follows a sourced rule (``hn_drake.neck_rules``):

- roll (LatEC): the lower and upper roll stiffness and one roll damping;
- yaw (no data in any fit): the upper yaw joint of a fitted neck is set by
  ``neck_rules.YAW_SOURCE``: "passive_resonance" (default: the stiffness and damping that
  give the head the human's passive yaw peak, 5.2 dB at 2.1 Hz, Peng et al. 1996,
  ``neck_rules.YAW_PASSIVE``) or "roll_ratio" (rounds 6-8: the upper roll's stiffness and
  damping x 0.304, ``neck_rules.YAW_RULE``, only where the upper roll was fitted);
- pitch (B8EC): the pitch damping and, new, the two pitch stiffnesses, each with the
  springs' rest angles that keep the paper's passive posture exactly
  (``neck_rules.rest_angles_for_posture``: an exact reparametrisation of the static
  equilibrium K (q_eq - q_rest) = tau_g(q_eq) at the paper neck's posture q_eq, not a
  penalty), so a fore-aft fit may soften the neck without tilting the head.
"""

from __future__ import annotations

import functools

from hn_drake.errors import InputError
from hn_drake.neck_rules import PITCH_BOUNDS, YAW_PASSIVE, YAW_RULE, YAW_SOURCE, YAW_SOURCES

#: Passive-neck parameters a fit may tune, per plane: name -> (kind, the joints of
#: NECK_JOINTS it sets); kind "stiffness", "damping", or "posture_stiffness" (stiffness
#: with the rest angle that keeps the paper's posture).
NECK_PARAMETERS = {
    "roll": {"neck_k_lower_roll": ("stiffness", ("lower_roll",)),
             "neck_k_upper_roll": ("stiffness", ("upper_roll",)),
             "neck_c_roll": ("damping", ("lower_roll", "upper_roll"))},
    "pitch": {"neck_c_pitch": ("damping", ("lower_pitch", "upper_pitch")),
              "neck_k_lower_pitch": ("posture_stiffness", ("lower_pitch",)),
              "neck_k_upper_pitch": ("posture_stiffness", ("upper_pitch",))},
}
#: Each passive-neck parameter's (kind, joints), whatever its plane.
NECK_PARAMETER_JOINTS = {n: spec for plane in NECK_PARAMETERS.values() for n, spec in plane.items()}
#: Search range of each passive-neck parameter [N m/rad | N m s/rad].  Roll stiffness:
#: lower end, tissue only in vitro (lateral bending: Panjabi et al. 2001, Spine 26:2692,
#: 7.9 deg a level, 6 levels in series for the lower joint; Oda et al. 1992, Clin Biomech
#: 7:201, C0-C2 for the upper); upper end twice the "paper" set's roll value (an
#: assumption: no in-vivo roll stiffness with muscle tone was retrieved).  Damping: lower
#: end 0.05, the smallest of a damping ratio 0.1-0.35 on these stiffnesses and inertias
#: (an estimate: Peng, Hain & Peterson 1996, Biol Cybern 75:309, resonance of the
#: head-neck in yaw), upper end twice the "paper" calibration's 1.57 (assumption).  Pitch
#: stiffness: ``neck_rules.PITCH_BOUNDS`` (Panjabi 2001 and Oda 1992 lower ends, ten
#: times Voo et al. 1998 an assumed upper end).
NECK_BOUNDS = {
    "neck_k_lower_roll": (1.2, 50.0),
    "neck_k_upper_roll": (3.0, 290.0),
    "neck_c_roll": (0.05, 3.2),
    "neck_c_pitch": (0.05, 3.2),
    "neck_k_lower_pitch": PITCH_BOUNDS["lower_pitch"],
    "neck_k_upper_pitch": PITCH_BOUNDS["upper_pitch"],
}


def split_parameters(params: dict | None) -> tuple[dict, dict]:
    """(controller tunables, passive-neck parameters ``NECK_BOUNDS``) of a fit's values."""
    params = dict(params or {})
    neck = {k: params.pop(k) for k in list(params) if k in NECK_BOUNDS}
    return params, neck


@functools.cache
def _paper_posture() -> tuple[float, ...]:
    """The passive posture of the base ("paper") neck [rad]: what a pitch-stiffness
    candidate keeps."""
    from hn_drake.neck_rules import passive_posture_rad
    from hn_drake.plant import PlantConfig

    return tuple(float(q) for q in passive_posture_rad(PlantConfig()))


@functools.cache
def _posture_gravity_nm(base: str) -> tuple[float, ...]:
    """The gravity torques [N m] at the paper posture of the base neck's plant (its masses
    alone: every pitch-stiffness candidate shares them; built once a process)."""
    from hn_drake.neck_rules import gravity_torques_nm
    from hn_drake.plant import PlantConfig

    return tuple(float(t) for t in gravity_torques_nm(PlantConfig(neck=base),
                                                      _paper_posture()))


@functools.cache
def _yaw_inertia_kg_m2(base: str) -> float:
    """The head's yaw inertia at the paper posture on the base neck's plant (its masses:
    every candidate shares it)."""
    from hn_drake.neck_rules import yaw_inertia_kg_m2
    from hn_drake.plant import PlantConfig

    return yaw_inertia_kg_m2(PlantConfig(neck=base), _paper_posture())


def neck_record(neck: dict, base: str = "paper", yaw_source: str = YAW_SOURCE) -> dict:
    """The "neck" record of a fitted configuration (``hn_drake.neck_sets.fitted_neck_set``)
    from passive-neck parameter values: their joints' stiffness [N m/rad] and damping
    [N m s/rad], the upper yaw by ``yaw_source`` (module docstring; "roll_ratio" only
    where the upper roll was fitted), and the pitch springs' rest angles [rad]
    ("q_rest_rad") where a pitch stiffness was."""
    from hn_drake.neck_sets import NECK_JOINTS, neck_parameter_set

    if yaw_source not in YAW_SOURCES:
        raise InputError(f"yaw source {yaw_source!r}: choose one of {list(YAW_SOURCES)}")

    rec = {"base": base, "stiffness_nm_per_rad": {}, "damping_nms_per_rad": {}}
    for name, value in neck.items():
        kind, joints = NECK_PARAMETER_JOINTS[name]
        key = "damping_nms_per_rad" if kind == "damping" else "stiffness_nm_per_rad"
        rec[key].update(dict.fromkeys(joints, float(value)))
    base_set = neck_parameter_set(base)
    k = dict(zip(NECK_JOINTS, base_set.stiffness_nm_per_rad, strict=True))
    c = dict(zip(NECK_JOINTS, base_set.damping_nms_per_rad, strict=True))
    k.update(rec["stiffness_nm_per_rad"])
    c.update(rec["damping_nms_per_rad"])
    ref, yaw = YAW_RULE.reference_joint, YAW_RULE.yaw_joint
    if yaw_source == "passive_resonance" and neck:
        kc = YAW_PASSIVE.joint(_yaw_inertia_kg_m2(base))
        rec["stiffness_nm_per_rad"][yaw], rec["damping_nms_per_rad"][yaw] = kc
        rec["rule"] = (f"{yaw}: the human's passive yaw peak, {YAW_PASSIVE.peak_db} dB at "
                       f"{YAW_PASSIVE.peak_hz} Hz (Peng, Hain & Peterson 1996), on the "
                       f"head's yaw inertia {_yaw_inertia_kg_m2(base):.5f} kg m^2: the "
                       f"joint's zeta {YAW_PASSIVE.joint_damping_ratio}, f_n "
                       f"{YAW_PASSIVE.joint_natural_frequency_hz} Hz, calibrated on the "
                       "whole passive plant (hn_drake.neck_rules.YAW_PASSIVE)")
    elif yaw_source == "roll_ratio" and (ref in rec["stiffness_nm_per_rad"]
                                         or ref in rec["damping_nms_per_rad"]):
        rec["stiffness_nm_per_rad"][yaw] = YAW_RULE.ratio * k[ref]
        rec["damping_nms_per_rad"][yaw] = YAW_RULE.ratio * c[ref]
        rec["rule"] = (f"{yaw} = {YAW_RULE.ratio:.3f} x {ref} (stiffness and damping; "
                       "hn_drake.neck_rules.YAW_RULE)")
    if any(NECK_PARAMETER_JOINTS[n][0] == "posture_stiffness" for n in neck):
        rec["q_rest_rad"] = _rest_angles(base, [k[j] for j in NECK_JOINTS])
    return rec


def _rest_angles(base: str, stiffness: list[float]) -> dict[str, float]:
    """The pitch springs' rest angles that keep the base neck's passive posture with
    ``stiffness`` (``neck_rules.rest_angles_for_posture``)."""
    from hn_drake.neck_rules import rest_angles_for_posture
    from hn_drake.neck_sets import NECK_JOINTS
    from hn_drake.plant import PlantConfig

    rest = rest_angles_for_posture(PlantConfig(neck=base), stiffness, _paper_posture(),
                                   _posture_gravity_nm(base))
    return {j: float(rest[NECK_JOINTS.index(j)]) for j in ("lower_pitch", "upper_pitch")}


def plant_with_neck(plant, neck: dict):
    """``plant`` with the passive-neck parameters ``neck`` set over its own stiffness,
    damping and rest angles (as overrides)."""
    from hn_drake.resolve import with_neck

    return with_neck(plant, neck_record(neck) if neck else None)
