"""What the human points determine: the Fisher information of a fitted configuration's
parameters at its values, with the digitisation accuracy of the points as their noise.

Residuals: at every fitted point of the sets (``human_fit.FITTED_SIGNALS``, in the compared
band), r = (log10 gain ratio / sigma_g, phase error / sigma_p), sigma_g = log10(1.05) =
0.0212 decade and sigma_p = 3 deg: the stated accuracy of the digitised curves (about 5 %
in gain and 3 deg in phase, data/README.md).  J = dr / d(log10 theta) by central
differences (``STEP_DECADES``); F = J^T J.  With r Gaussian of unit variance, F^-1 is the
covariance of the least-squares estimate of log10 theta (Cramer-Rao): sigma_theta
[decades] = sqrt(diag F^-1).  A parameter is "pinned" when sigma_theta <= PINNED_DECADES
(known to within about +-26 %), "loose" up to FREE_DECADES, "free" above (a factor 10
within the noise), and "not informed" when its column of J
is zero (the points do not see it: F singular along it, sigma infinite).  The
eigenvectors of F with the smallest eigenvalues are the combinations the points leave
free (a "sloppy" direction: a ratio of weights, say).  Local: a statement at the values,
not a profile likelihood.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from hn_drake.analysis.human import load_point_set
from hn_drake.errors import InputError

#: Noise of a point: the digitisation accuracy, 5 % in gain [decade] and 3 deg in phase.
SIGMA_GAIN_DECADES = math.log10(1.05)
SIGMA_PHASE_DEG = 3.0
#: Central-difference step in log10 of a parameter [decades]: the objective's curvature
#: is smooth on this scale (the fits' objective moves < 1e-3 for a 1e-4 relative change,
#: data/fitted/README.md), and 1e-2 decade keeps the difference well above the linear
#: evaluator's 1e-7 reproducibility.
STEP_DECADES = 0.01
#: A parameter whose residual column is below this fraction of the strongest one's is
#: "not informed" (the points do not see it beyond the evaluator's noise).
INFORMED_FRACTION = 1e-3
#: sigma_theta at or below which a parameter counts as pinned down by the points [decades].
PINNED_DECADES = 0.1
#: sigma_theta above which the points leave a parameter free [decades]: a factor-10
#: change of it is within the digitisation noise.
FREE_DECADES = 1.0


def residuals(config: str, params: dict[str, float], sets: list[str],
              evaluator: str = "linear") -> np.ndarray:
    """The points' normalised residuals (module docstring) of ``config`` with ``params``."""
    from hn_drake.analysis.human_fit import BAND_HZ, FITTED_SIGNALS, evaluate

    pss = [load_point_set(s) for s in sets]
    err = evaluate(config, params, pss, evaluator=evaluator)["errors"]
    keep = np.zeros(len(err), bool)
    for name in sets:
        keep |= ((err["set"] == name) & err["signal"].isin(FITTED_SIGNALS.get(name, ()))
                 & err["freq_hz"].between(*BAND_HZ)).to_numpy()
    e = err[keep]
    if e.empty:
        raise InputError(f"no fitted points of {sets} in the band {BAND_HZ} Hz")
    return np.concatenate([e["log10_ratio"].to_numpy() / SIGMA_GAIN_DECADES,
                           e["phase_err_deg"].to_numpy() / SIGMA_PHASE_DEG])


def fisher_information(config: str, sets: list[str], names: list[str] | None = None,
                       values: dict[str, float] | None = None, evaluator: str = "linear",
                       step_decades: float = STEP_DECADES) -> dict:
    """The Fisher information of ``names`` (default: what a fit of ``config`` on ``sets``
    with its neck varies, ``FitSpec(neck=True)``) at ``values`` (default: the
    configuration's own).  Returns {"names", "values", "F", "sigma_decades", "verdict",
    "correlation", "eigen": [(eigenvalue, {name: component})], "residual_rms",
    "evaluations"}."""
    from hn_drake.analysis.human_fit import FitSpec
    from hn_drake.resolve import resolve

    spec = FitSpec(config=config, sets=list(sets), neck=True, names=list(names or []))
    names = list(spec.names)  # checked against the configuration's parameters there
    # the configuration's own values, not FitSpec's start (clipped to the search bounds,
    # which a family may scale with the plant: pid_human's softer neck bounds its lower
    # pitch kd at 0.123 where its fitted value is 1.05)
    r = resolve(config)
    tun = r.cns.controller.tunable(r.plant)
    own = {n: (float(tun[n].value) if n in tun else spec.defaults[n]) for n in names}
    theta = {n: float((values or {}).get(n, own[n])) for n in names}
    r0 = residuals(config, theta, sets, evaluator)
    J = np.empty((r0.size, len(names)))
    for j, n in enumerate(names):
        up = {**theta, n: theta[n] * 10.0 ** step_decades}
        dn = {**theta, n: theta[n] * 10.0 ** -step_decades}
        J[:, j] = (residuals(config, up, sets, evaluator)
                   - residuals(config, dn, sets, evaluator)) / (2.0 * step_decades)
    F = J.T @ J
    # a column below INFORMED_FRACTION of the strongest is the evaluator's noise, not a
    # parameter the points see (the linear evaluator reproduces to ~1e-7 decade: over a
    # 2e-2 decade step that is ~1e-5 of a unit residual per decade)
    norms = np.linalg.norm(J, axis=0)
    informed = norms > INFORMED_FRACTION * max(float(np.max(norms)), 1e-300)
    sigma = np.full(len(names), np.inf)
    corr = np.full((len(names), len(names)), np.nan)
    if informed.any():
        idx = np.flatnonzero(informed)
        cov = np.linalg.pinv(F[np.ix_(idx, idx)], rcond=1e-14, hermitian=True)
        s = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        sigma[idx] = s
        with np.errstate(divide="ignore", invalid="ignore"):
            corr[np.ix_(idx, idx)] = cov / np.outer(s, s)
    verdict = ["not informed" if not informed[j] else
               "pinned" if sigma[j] <= PINNED_DECADES else
               "loose" if sigma[j] <= FREE_DECADES else "free" for j in range(len(names))]
    w, V = np.linalg.eigh(F)
    eigen = [(float(w[k]), {n: float(V[j, k]) for j, n in enumerate(names)})
             for k in range(len(names))]
    return {"config": config, "sets": list(sets), "names": names, "values": theta,
            "F": F, "sigma_decades": dict(zip(names, map(float, sigma), strict=True)),
            "verdict": dict(zip(names, verdict, strict=True)),
            "correlation": pd.DataFrame(corr, index=names, columns=names),
            "eigen": eigen, "residual_rms": float(np.sqrt(np.mean(r0 ** 2))),
            "evaluations": 1 + 2 * len(names), "evaluator": evaluator}


def identifiability_table(result: dict) -> pd.DataFrame:
    """One row a parameter: its value, sigma [decades], the factor 10^sigma and the
    verdict."""
    rows = []
    for n in result["names"]:
        s = result["sigma_decades"][n]
        rows.append({"parameter": n, "value": result["values"][n], "sigma_decades": s,
                     "factor": 10.0 ** s if np.isfinite(s) else np.inf,
                     "verdict": result["verdict"][n]})
    return pd.DataFrame(rows)
