"""The fitted configurations (data/fitted/<name>.json, ``hn_drake.fitted.FITTED``): which
base each is a fit of, and the record a finished fit's best.json makes
(``fitted_record``); re-exported by ``hn_drake.analysis.human_fit``."""

from __future__ import annotations

from hn_drake.analysis.fit_neck import neck_record, split_parameters
from hn_drake.errors import InputError
from hn_drake.neck_rules import recorded_yaw_source

#: Fitted configuration -> (base configuration, fitted files in data/fitted merged in order)
HUMAN_CONFIGURATIONS = {
    "muscle_human": "muscle",
    "muscle_uneck_his_human": "muscle_uneck_his",
    "pid_human": "pid",
}


def fitted_parameters(name: str) -> dict:
    """The record of the fitted configuration ``name`` (``hn_drake.fitted.FITTED``: the
    shipped data/fitted/<name>.json or one registered)."""
    from hn_drake.fitted import FITTED

    return FITTED.get(name)


def human_configuration(name: str, plant=None):
    """The CnsConfig of a fitted configuration: its base configuration with the fitted
    parameters, resolved as every path resolves it (``hn_drake.resolve``: use ``resolve``
    itself to get its fitted neck too)."""
    from hn_drake.fitted import FITTED
    from hn_drake.resolve import resolve

    FITTED.check(name)
    return resolve(name, plant).cns


def fitted_record(name: str, base: str, fits: list[dict]) -> dict:
    """The fitted configuration ``name`` (the format of data/fitted/<name>.json, which
    ``hn_drake.configurations.register_fitted`` and ``--config FILE.json`` read) from
    finished fits of ``base`` (their best.json records)."""
    for f in fits:
        if f["config"] != base:
            raise InputError(f"{name}: fit of {f['config']!r}, expected {base!r}")
    params, neck = split_parameters({k: v for f in fits for k, v in f["parameters"].items()})
    # the yaw joint as the fit had it (a fit recorded before the choice: the roll ratio)
    yaw_sources = {recorded_yaw_source(f) for f in fits}
    if len(yaw_sources) > 1:
        raise InputError(f"{name}: fits made with different yaw sources {sorted(yaw_sources)}")
    yaw_source, = yaw_sources
    data = {"name": name, "base": base, "kind": "fitted to human data",
            "parameters": params,
            **({"neck": neck_record(neck, yaw_source=yaw_source) | {"sets": sorted(
                {s for f in fits for s in f["sets"]})}} if neck else {}),
            "provenance": {"sets": sorted({s for f in fits for s in f["sets"]}),
                           "algorithm": fits[0]["algorithm"],
                           "fits": [{k: f[k] for k in (
                               "sets", "seed", "budget_evals", "popsize", "sigma0_decades",
                               "evaluations", "wall_s", "mode", "experiment", "bounds",
                               "defaults", "objective", "objective_defaults", "fevals")}
                               | {k: f[k] for k in ("evaluator", "stop", "stability",
                                                    "time_domain_check", "polish")
                                  if k in f}
                               for f in fits]}}
    return data
