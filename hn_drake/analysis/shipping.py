"""Shipping a fitted configuration (data/fitted/<name>.json) from finished fits
(``hn_drake.analysis.human_fit``): the record with its provenance and the other seeds, what
the points determine at its values, the check on the standard experiments, and the in-
and out-of-sample comparison table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from hn_drake.analysis.human import load_point_set
from hn_drake.analysis.human_fit import (
    FITTED_DIR,
    FITTED_SIGNALS,
    HUMAN_CONFIGURATIONS,
    HUMAN_SPEC,
    FitSpec,
    evaluate,
    fitted_record,
)
from hn_drake.errors import InputError


def ship_fitted(name: str, fit_dirs: list[str | Path], out: Path = FITTED_DIR,
                identifiability: bool = True, seeds: list[str | Path] = ()) -> dict:
    """data/fitted/<name>.json from finished fits (their best.json): the parameters of
    every fit merged (a joint fit: one; plane fits: one a plane) with their provenance,
    the other seeds' results (``seeds``: their fit folders) and (``identifiability``) what
    the points determine at the values (``identifiability_record``)."""
    fits = [json.loads((Path(d) / "best.json").read_text()) for d in fit_dirs]
    data = fitted_record(name, HUMAN_CONFIGURATIONS[name], fits)
    if seeds:
        data["provenance"]["seeds"] = [
            {k: b.get(k) for k in ("seed", "objective", "evaluations", "stop")}
            | {"folder": Path(d).name}
            for d in seeds for b in [json.loads((Path(d) / "best.json").read_text())]]
    if identifiability:
        data["identifiability"] = identifiability_record(data)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(data, indent=2) + "\n")
    if Path(out).resolve() == FITTED_DIR.resolve():  # this process sees the new record too
        from hn_drake.fitted import FITTED

        FITTED.register(name, data, replace=True)
    return data


def ship_best(name: str, fit_dirs: list[str | Path], out: Path = FITTED_DIR,
              duration_s: float = 60.0) -> dict | None:
    """Ships (``ship_fitted``) the lowest-objective fit of ``fit_dirs`` (seeds of one
    configuration's fit) that runs every standard experiment bounded and without a
    joint-limit warning (``standard_experiments``); the record says which seeds were
    passed over and why.  None (and nothing written) where none passes."""
    from hn_drake.analysis.standard_experiments import standard_experiments
    from hn_drake.configurations import register_fitted, unregister_fitted

    fits = sorted(((json.loads((Path(d) / "best.json").read_text()), Path(d))
                   for d in fit_dirs), key=lambda fd: fd[0]["objective"])
    rejected = []
    for best, folder in fits:
        tmp = f"{name}__check_{folder.name}"
        register_fitted(tmp, fitted_record(tmp, HUMAN_CONFIGURATIONS[name], [best]))
        try:
            rows = standard_experiments(tmp, duration_s, stop_at_first_failure=True)
        finally:
            unregister_fitted(tmp)
        failed = [r for r in rows if not r["bounded"]]
        if failed:
            rejected.append({"folder": folder.name, "objective": best["objective"],
                             "experiment": failed[0]["experiment"],
                             "warnings": failed[0]["warnings"]})
            continue
        data = ship_fitted(name, [folder], out=out, seeds=[d for _, d in fits])
        data["provenance"]["standard_experiments"] = {
            "passed": [r["experiment"] for r in rows], "duration_s": duration_s,
            "rejected_seeds": rejected}
        (Path(out) / f"{name}.json").write_text(json.dumps(data, indent=2) + "\n")
        return data
    return {"name": name, "shipped": False, "rejected_seeds": rejected}


def select_within_drives(folder: str | Path, max_room_ratio: float, out: str | Path) -> dict:
    """A fit folder ``out`` holding the best candidate of ``folder``'s archive whose linear
    drive room ratio (``drive_check.drive_margins``, recorded a candidate as
    "drive_room_ratio") is at most ``max_room_ratio``, tighter than the fit's own check:
    where the fit's best leaves its limits in the simulated drives, the next candidates
    in objective order under a tighter bound.  Its best.json is the fit's with that
    candidate's parameters, objective and Fevals, a new time-domain re-check, and
    "selection" saying so.  The fit's own folder is not touched."""
    from hn_drake.analysis.human_fit import time_domain_check

    folder, out = Path(folder), Path(out)
    best = json.loads((folder / "best.json").read_text())
    arch = pd.read_csv(folder / "archive.csv", keep_default_na=False)
    arch = arch[arch["ok"] == 1].copy()
    arch["room"] = [json.loads(f).get("drive_room_ratio", np.inf) for f in arch["fevals"]]
    within = arch[arch["room"] <= max_room_ratio]
    if within.empty:
        raise InputError(f"{folder}: no candidate with a drive room ratio <= {max_room_ratio}")
    row = within.loc[within["objective"].idxmin()]
    params = {n: float(row[n]) for n in best["parameters"]}
    spec = FitSpec(config=best["config"], sets=list(best["sets"]),
                   neck=any(n.startswith("neck_") for n in params), evaluator="linear")
    sel = {k: v for k, v in best.items() if k != "polish"} | {
        "parameters": params, "objective": float(row["objective"]),
        "fevals": json.loads(row["fevals"]),
        "time_domain_check": time_domain_check(spec, params),
        "selection": {"from": folder.name, "eval": int(row["eval"]),
                      "max_drive_room_ratio": max_room_ratio,
                      "drive_room_ratio": float(row["room"]),
                      "fit_best_objective": best["objective"]},
        # a polish of the selection keeps within its bound (``polish`` reads it)
        "drive_room_ratio": min(max_room_ratio, best.get("drive_room_ratio", max_room_ratio))}
    out.mkdir(parents=True, exist_ok=False)  # never over a folder a user made
    (out / "best.json").write_text(json.dumps(sel, indent=2) + "\n")
    return sel


def ship_within_drives(name: str, fit_dirs: list[str | Path], room_ratios: list[float],
                       out: Path = FITTED_DIR, duration_s: float = 60.0) -> dict:
    """Where no seed's best runs every standard experiment (``ship_best``), the best
    candidates of the seeds' archives under ever tighter linear drive bounds
    (``select_within_drives``, each bound of ``room_ratios`` in turn, folders
    <seed>_room<ratio> beside the fits, reused where they exist): the first bound at which
    one passes ships it (``ship_best`` over that bound's selections), its record saying
    which bound and what each tighter step passed over.  The linear check is a screen and
    the simulation the test: a fit presses its best against the screen's bound, and where
    the linear loop under-predicts a joint (measured: ``muscle_uneck_his``'s upper pitch
    on the stop-and-go, up to 2.2 deg above the prediction when its lower pitch swings by
    25 deg) the candidate at the bound leaves its limit in the simulation."""
    fit_dirs = [Path(d) for d in fit_dirs]
    data = ship_best(name, fit_dirs, out=out, duration_s=duration_s)
    steps = [{"bound": "each fit's own", "rejected": data.get("rejected_seeds", [])}]
    for ratio in room_ratios:
        if data.get("shipped") is not False:
            break
        selections = []
        for d in fit_dirs:
            sel = d.parent / f"{d.name}_room{ratio:g}"
            try:
                if not (sel / "best.json").is_file():
                    select_within_drives(d, ratio, sel)
                selections.append(sel)
            except InputError:  # no candidate of this seed within the bound
                continue
        if not selections:
            continue
        data = ship_best(name, selections, out=out, duration_s=duration_s)
        steps.append({"bound": ratio, "rejected": data.get("rejected_seeds", [])})
    if data.get("shipped") is False:
        return {"name": name, "shipped": False, "steps": steps}
    if len(steps) == 1:  # a seed's own best passed: no selection to record
        return data
    data["provenance"]["drive_selection"] = {
        "why": "no seed's best ran every standard experiment within its joint limits; the "
               "best archive candidate under a tighter linear drive bound did "
               "(hn_drake.analysis.shipping.ship_within_drives)",
        "steps": steps, "seeds": [d.name for d in fit_dirs]}
    (Path(out) / f"{name}.json").write_text(json.dumps(data, indent=2) + "\n")
    return data


def identifiability_record(record: dict) -> dict:
    """What the fitted sets' points determine of a fitted configuration ``record`` at its
    values: the Fisher information with the digitisation accuracy as the noise
    (``hn_drake.analysis.identifiability``, linear evaluator), per parameter sigma
    [decades] and "pinned" / "loose" / "not informed".  An MPC's reference weight a
    plane (``ranking.RATIO_REFERENCE``) is held: the optimum sees only the weights'
    ratios, so that scale is the one direction no point informs (said in "held")."""
    from hn_drake.analysis.identifiability import (
        PINNED_DECADES,
        SIGMA_GAIN_DECADES,
        SIGMA_PHASE_DEG,
        fisher_information,
    )
    from hn_drake.analysis.ranking import RATIO_REFERENCE
    from hn_drake.configurations import register_fitted, unregister_fitted

    tmp = f"{record['name']}__identifiability"
    sets = record["provenance"]["sets"]
    register_fitted(tmp, {**record, "name": tmp})
    try:
        held = [r for r in RATIO_REFERENCE.values() if r in record["parameters"]]
        names = [n for n in FitSpec(config=tmp, sets=sets, neck=True).names
                 if n not in held]
        res = fisher_information(tmp, sets, names=names, evaluator="linear")
    finally:
        unregister_fitted(tmp)
    return {"sets": sets, "evaluator": "linear",
            "noise": {"gain_decades": SIGMA_GAIN_DECADES, "phase_deg": SIGMA_PHASE_DEG},
            "pinned_at_decades": PINNED_DECADES,
            "held": {n: "the MPC's weight scale of its plane: not seen by the points"
                     for n in held},
            "parameters": {n: {"sigma_decades": (res["sigma_decades"][n]
                                                 if np.isfinite(res["sigma_decades"][n])
                                                 else None),
                               "verdict": res["verdict"][n]} for n in names}}


def comparison_rows(label: str, config, params: dict | None, fitted_on: list[str],
                    sets=("latec", "b8ec", "b1ec"), mode: str = "fast") -> pd.DataFrame:
    """Per set and signal: RMS and worst gain (log10) and phase errors of ``config`` with
    ``params``, marked in-sample (a set it was fitted on) or out-of-sample."""
    res = evaluate(config, params, [load_point_set(s) for s in sets], mode=mode)
    rows = []
    for (name, sig), g in res["errors"].groupby(["set", "signal"], sort=False):
        rows.append({"configuration": label, "fitted_on": "+".join(fitted_on) or "-",
                     "set": name, "signal": sig,
                     "sample": ("in" if name in fitted_on else "out"),
                     "fitted_signal": sig in FITTED_SIGNALS.get(name, ()),
                     "rms_log10_gain": float(np.sqrt(np.mean(g["log10_ratio"] ** 2))),
                     "max_abs_log10_gain": float(np.max(np.abs(g["log10_ratio"]))),
                     "rms_phase_deg": float(np.sqrt(np.mean(g["phase_err_deg"] ** 2))),
                     "max_abs_phase_deg": float(np.max(np.abs(g["phase_err_deg"]))),
                     "points": len(g)})
    return pd.DataFrame(rows)


def sensitivity_to_rms(config: str = "muscle", rms_values=(0.2, 0.35, 0.6),
                       sets=("latec", "b8ec")) -> pd.DataFrame:
    """How much the model's FRF at the human points moves with the assumed RMS: per RMS,
    the point errors (columns of ``point_errors`` + ``rms``)."""
    import dataclasses

    rows = []
    pss = [load_point_set(s) for s in sets]
    for r in rms_values:
        res = evaluate(config, None, pss, dataclasses.replace(HUMAN_SPEC, rms=float(r)))
        rows.append(res["errors"].assign(rms=float(r)))
    return pd.concat(rows, ignore_index=True)
