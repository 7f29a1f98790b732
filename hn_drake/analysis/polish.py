"""A finished fit polished to a local optimum, to tell "not converged" from "another
optimum" when seeds disagree.

CMA-ES stops on its budget or its stall rule with its best sample, not at a stationary
point of the objective.  From that best, a local method in the fit's log10 parameters
within its bounds, with forward differences of ``STEP_DECADES``, goes down to a
stationary point: by default the trust-region reflective least squares of scipy on the
objective's residuals (``human_fit.objective_residuals``: the objective is their squared
norm, so Gauss-Newton steps suit this ill-conditioned valley), else L-BFGS-B on the
objective (``method="lbfgsb"``; measured on ``muscle`` seed 2: 0.508 -> 0.378 in 60
iterations, 1141 evaluations, still creeping).  Two seeds that polish to the same
objective and parameters had not converged; two that stay apart sit at different local
optima.  Only the linear evaluator makes this affordable (a gradient is n + 1
evaluations).

The polished fit replaces the folder's best.json (the CMA-ES one kept as best_cma.json,
nothing deleted) only where it is better and its closed loop stable; its record says what
the polish did (``"polish"``) and is re-checked in the time domain like any fit's best.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from hn_drake.errors import InputError

#: Forward-difference step [decades of a parameter]: 1e-4 moves the objective by ~1e-4 of
#: its gradient, 1e3 above the linear evaluator's reproducibility (~1e-9 relative, warm
#: against cold starts, tests/test_linear.py), and small against the objective's curvature
#: (it moves < 1e-3 for a 1e-4 relative change, data/fitted/README.md).
STEP_DECADES = 1e-4
#: Where the evaluator is not reproducible to this (relative, objective), the step is
#: ``NOISY_STEP_DECADES``: measured, ``muscle_uneck_his``'s linear objective differs by
#: 2.6e-4 relative between a settled start and a warm one from another candidate (the
#: same fixed point to 5e-10; the fast and full methods differ by 1e-3 decade there),
#: against 1e-9 for ``muscle``; a 1e-4 step would difference that noise.
NOISE_RTOL = 1e-6
#: The step on a noisy evaluator: noise / step ~ 3e-2 of the objective per decade.
NOISY_STEP_DECADES = 1e-2
#: Projected-gradient tolerance [objective per decade]: a step of 0.01 decade along it
#: changes the objective by < 1e-5, far below the stall rule's 1e-3 relative.
GTOL = 1e-3
#: Relative tolerances of the least-squares polish (scipy's ftol, xtol): the objective's
#: relative change per step 1e-4 (ten times finer than the stall rule), the step 1e-4 of
#: the parameters' log10 norm.
FTOL = XTOL = 1e-4
METHODS = ("least_squares", "lbfgsb")
#: The least-squares polish meets the drive check as a smooth exterior penalty, one more
#: residual sqrt(DRIVE_PENALTY_WEIGHT) x (the deflection's excess over the bound less
#: DRIVE_PENALTY_MARGIN), not as a wall: at a wall the trust region only shrinks (round 9:
#: ``pid`` seeds 2 and 3 stopped on "xtol" with projected gradients 0.08 and 215).  The
#: penalised optimum lies outside the shifted bound by ~ (dJ/d ratio) / (2 x weight):
#: 5e-4 at a slope of 10 objective units per unit ratio, inside the 0.005 margin, so the
#: result passes the hard check it is held to (``candidate_objective``) unless the slope
#: exceeds 100.
DRIVE_PENALTY_WEIGHT = 1e4
DRIVE_PENALTY_MARGIN = 0.005


def drive_penalty(ratio: float | None, bound: float) -> float:
    """The least-squares polish's drive residual at a largest predicted deflection
    ``ratio`` (None: no drive check) against the fit's ``bound`` (docstring above)."""
    if ratio is None:
        return 0.0
    return float(np.sqrt(DRIVE_PENALTY_WEIGHT)
                 * max(0.0, ratio - (bound - DRIVE_PENALTY_MARGIN)))


def polish_fit(folder: str | Path, max_iter: int = 60, progress=None,
               method: str = "least_squares", again: bool = False) -> dict:
    """Polishes the fit in ``folder`` (its best.json: a finished fit of the linear
    evaluator) and returns the polish record; writes it into best.json where the result
    is better (module docstring).  A polished fit is returned as it is unless ``again``
    (then polished from its polished best, the earlier record kept as "previous")."""
    from scipy.optimize import least_squares, minimize

    from hn_drake.analysis.drive_check import REJECT_RATIO
    from hn_drake.analysis.human_fit import (
        PENALTY,
        UNSTABLE_RADIUS,
        FitSpec,
        candidate_evaluation,
        candidate_objective,
        objective_residuals,
        time_domain_check,
    )

    if method not in METHODS:
        raise InputError(f"polish method must be one of {METHODS}, got {method!r}")
    folder = Path(folder)
    best_path = folder / "best.json"
    if not best_path.is_file():
        raise InputError(f"{folder}: no best.json (a finished fit) to polish")
    best = json.loads(best_path.read_text())
    if best.get("evaluator") != "linear":
        raise InputError(f"{folder}: the fit's evaluator is {best.get('evaluator')!r}; the "
                         "polish needs the linear one (a gradient costs n + 1 evaluations)")
    if "polish" in best and not again:
        return best["polish"]
    previous = best.get("polish", {})  # the whole chain of earlier polishes
    from hn_drake.neck_rules import YAW_SOURCE, recorded_yaw_source

    fit_yaw = recorded_yaw_source(best)
    if fit_yaw != YAW_SOURCE and any(n.startswith("neck_") for n in best["parameters"]):
        raise InputError(f"{folder}: the fit set its neck's yaw by {fit_yaw!r}, this code by "
                         f"{YAW_SOURCE!r} (hn_drake.neck_rules.YAW_SOURCE): its objective "
                         "would not compare; fit again")
    names = list(best["parameters"])
    spec = FitSpec(config=best["config"], sets=list(best["sets"]),
                   neck=any(n.startswith("neck_") for n in names), evaluator="linear",
                   drive_check=bool(best.get("drive_check", False)),  # as the fit did
                   drive_room_ratio=float(best.get("drive_room_ratio", REJECT_RATIO)))
    if spec.names != names:
        raise InputError(f"{folder}: the fit's parameters {names} are not FitSpec's "
                         f"{spec.names} today")
    lo, hi = spec.log_bounds()
    calls = {"n": 0, "failed": 0}

    def f(x):
        calls["n"] += 1
        J, err, flat = candidate_objective(spec, spec.decode(x))
        if err:
            calls["failed"] += 1
        return J

    t0 = time.time()
    x0 = np.log10([best["parameters"][n] for n in names])
    noise = evaluator_noise(spec, x0, hi[0])
    step = STEP_DECADES if noise <= NOISE_RTOL else NOISY_STEP_DECADES
    history = [float(best["objective"])]

    def cb(intermediate_result):  # scipy passes the iterate's objective: no re-evaluation
        history.append(float(intermediate_result.fun))
        if progress is not None:
            progress(len(history) - 1, history[-1])

    if method == "lbfgsb":
        res = minimize(f, x0, method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)),
                       callback=cb, options={"maxiter": max_iter, "eps": step,
                                             "gtol": GTOL})
        iterations, gradient = int(res.nit), _projected_gradient(res, lo, hi)
    else:
        def residuals(params):
            out, _, flat = candidate_evaluation(spec, params, score=objective_residuals,
                                                keep_drive_rejected=True)
            if out is None:
                return None
            ratio = flat.get("drive_room_ratio") if spec.drive_check else None
            return np.append(out, drive_penalty(ratio, spec.drive_room_ratio))

        start = residuals(best["parameters"])
        if start is None:
            raise InputError(f"{folder}: the fit's best does not evaluate today")
        size = start.size
        calls["n"] += 1

        def r(x):
            calls["n"] += 1
            out = residuals(spec.decode(x))
            # failed, unstable, or a point left the compared band: counted, and the
            # penalty's squared norm is PENALTY
            if out is None or out.size != size:
                calls["failed"] += 1
                return np.full(size, np.sqrt(PENALTY / size))
            return out

        res = least_squares(r, x0, bounds=(lo, hi), method="trf", diff_step=step,
                            ftol=FTOL, xtol=XTOL, gtol=None, max_nfev=max_iter)
        iterations, gradient = int(res.nfev), float(res.optimality)
        history.append(float(2.0 * res.cost))
    params = spec.decode(res.x)
    J, err, flat = candidate_objective(spec, params)
    record = {"method": ("L-BFGS-B on the objective" if method == "lbfgsb" else
                         "trust-region reflective least squares on the residuals")
                        + f" (scipy), log10 parameters within the fit's bounds, forward "
                        f"differences of {step} decade",
              "evaluator_noise_rtol": noise,
              "start_objective": float(best["objective"]), "objective": float(J),
              "iterations": iterations, "evaluations": calls["n"] + 4,
              "failed_evaluations": calls["failed"], "message": str(res.message),
              "converged": bool(res.success),
              "projected_gradient_inf": gradient,
              "history": history, "wall_s": round(time.time() - t0, 1),
              **({"previous": previous} if previous else {})}
    rho = flat.get("spectral_radius")
    if not err and J < best["objective"] and J < PENALTY and rho is not None \
            and rho <= UNSTABLE_RADIUS:
        new = best | {"parameters": params, "objective": float(J),
                      "fevals": {k: v for k, v in flat.items() if k != "spectral_radius"},
                      "stability": best.get("stability", {}) | {"spectral_radius": rho},
                      "time_domain_check": time_domain_check(spec, params),
                      "polish": record}
        if not (folder / "best_cma.json").exists():  # the CMA-ES record, kept once
            (folder / "best_cma.json").write_text(best_path.read_text())
        best_path.write_text(json.dumps(new, indent=2) + "\n")
    else:
        record["kept"] = "the CMA-ES best (the polish found nothing better and stable)"
        best_path.write_text(json.dumps(best | {"polish": record}, indent=2) + "\n")
    return record


def evaluator_noise(spec, x0: np.ndarray, upper0: float = np.inf) -> float:
    """How reproducible the linear objective is at ``x0`` (relative): from a settled start
    (no warm chord) against a warm start after another candidate 0.05 decade away (along
    the first parameter, inside its upper bound ``upper0``)."""
    import hn_drake.linear_fast as LF
    from hn_drake.analysis.human_fit import candidate_objective

    LF._CHORDS.clear()
    cold = candidate_objective(spec, spec.decode(x0))[0]
    other = np.array(x0, float)
    other[0] += 0.05 if x0[0] + 0.05 <= upper0 else -0.05
    candidate_objective(spec, spec.decode(other))
    warm = candidate_objective(spec, spec.decode(x0))[0]
    return float(abs(warm - cold) / max(abs(cold), 1e-300))


def _projected_gradient(res, lo, hi) -> float | None:
    """|projected gradient|_inf at the result (a component pushing out of an active bound
    does not count)."""
    g = getattr(res, "jac", None)
    if g is None:
        return None
    x, g = np.asarray(res.x), np.asarray(g, float)
    at_lo = (x <= np.asarray(lo) + 1e-12) & (g > 0)
    at_hi = (x >= np.asarray(hi) - 1e-12) & (g < 0)
    return float(np.max(np.abs(np.where(at_lo | at_hi, 0.0, g)), initial=0.0))
