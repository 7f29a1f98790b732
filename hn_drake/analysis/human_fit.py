"""Fitting a CNS hypothesis to human FRF point sets (``hn_drake.analysis.human``).

The human experiment as simulated (``human_scenario``): the point set's perturbation axis,
a flat-acceleration multisine (``HUMAN_SPEC``: 0.2-8 Hz on a 5 s period, 0.35 m/s^2 RMS,
two periods of which the first is discarded as transient; an assumption where the
source gives no band, RMS or duration, see the set's meta.json) and the fast MPC.  The
model's FRF is interpolated in log-frequency to the human points (``human.point_errors``).

Objective (``scalar_objective``): the mean over the fitted points of
(log10 gain ratio / g_tol)^2 + (wrapped phase error / p_tol)^2, with the goal's
tolerances per set (``TOLERANCES``), minimised by CMA-ES (the ``cma`` package) over the
family's parameters in log10 (``Family.fit_parameters`` of the controller registry: the
MPC weights of the perturbed plane, the PID's proportional and derivative gains of that
plane) and, with ``FitSpec(neck=True)``
(``fit --fit-neck``), the passive neck's parameters of that plane (``NECK_PARAMETERS``, in
the sourced ranges ``NECK_BOUNDS``, ``hn_drake.analysis.fit_neck``: roll stiffness and
damping, the yaw following by the sourced rule; pitch damping and the pitch stiffnesses
with the rest angles that keep the paper's posture).  The parameters of the other plane keep their
defaults: a lateral set carries no information about them.

``FitRun`` checkpoints the CMA-ES state (pickled, its random state included) and appends
every evaluation to ``archive.csv`` after each generation, so a killed fit resumes where
its last generation ended.  ``human_configuration`` builds a fitted configuration
(``data/fitted/<name>.json``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hn_drake.analysis.drive_check import (
    REJECT_RATIO,
    loop_rejection,
    rejected_score,
    room_excess,
)
from hn_drake.analysis.fit_neck import (  # noqa: F401 (re-exported)
    NECK_BOUNDS,
    NECK_PARAMETER_JOINTS,
    NECK_PARAMETERS,
    neck_record,
    plant_with_neck,
    split_parameters,
)
from hn_drake.analysis.fitted_records import (  # noqa: F401 (re-exported)
    HUMAN_CONFIGURATIONS,
    fitted_parameters,
    fitted_record,
    human_configuration,
)
from hn_drake.analysis.human import (
    SIGNALS,
    PointSet,
    load_point_set,
    model_frf,
    point_errors,
    point_fevals,
)
from hn_drake.analysis.human_experiment import (  # noqa: F401 (re-exported)
    BAND_HZ,
    HUMAN_PERIODS,
    HUMAN_SPEC,
    human_scenario,
)
from hn_drake.analysis.run_folder import RunFolder
from hn_drake.errors import InputError
from hn_drake.neck_rules import YAW_SOURCE, recorded_yaw_source
from hn_drake.neck_sets import FITTED_DIR  # noqa: F401 (re-exported: the shipped records)
from hn_drake.perturbation import MultisineSpec

#: Signals fitted per set (the others are reported only): the relative head velocity is
#: the same motion as the global one, so fitting both would count it twice.
FITTED_SIGNALS = {"latec": ("roll_per_y",), "b8ec": ("pitch_per_x", "vx_per_x")}
#: The goal's tolerances per set: (|log10 gain ratio|, phase [deg]).
TOLERANCES = {"latec": (0.1, 20.0), "b8ec": (0.15, 30.0)}
# The controller parameters fitted per plane are the family's (``Family.fit_parameters``
# in the controller registry: the MPC's weights, the PID's gains of that plane).
PLANE = {"y": "roll", "x": "pitch"}
PENALTY = 1e3
# The passive-neck parameters a fit may tune (``FitSpec(neck=True)``), their sourced
# ranges and the neck record they make: ``hn_drake.analysis.fit_neck``.


def fit_family(config: str, neck: bool = False):
    """The registered controller family of a configuration a fit can tune (one clear
    error for one with nothing to fit: no controller parameters and ``neck`` off)."""
    from hn_drake.controllers.base import family_of as controller_family
    from hn_drake.resolve import resolve

    c = resolve(config).cns.controller
    fam = controller_family(c)
    if not neck and fam.fit_parameters is not None and not any(fam.fit_parameters.values()):
        raise InputError(f"configuration {config!r}: nothing to fit (its controller is "
                         f"{type(c).__name__}; --fit-neck fits its passive neck)")
    return fam


def evaluate(config, params: dict | None, sets: list[PointSet],
             spec: MultisineSpec = HUMAN_SPEC, mode: str = "fast",
             signals_only: bool = False, plant=None, evaluator: str = "time") -> dict:
    """The model's FRFs at the sets' points: ``evaluator`` "time" simulates each axis the
    sets need once (``simulate`` + the multisine FRF); "linear" takes them from the
    linearised closed loop (``hn_drake.analysis.linear_frf.linear_evaluate``: refused, one
    line, where the experiment's amplitude leaves the linear regime).  Returns {"errors":
    DataFrame (every point of every signal, column ``set``), "fevals": {set:
    point_fevals}, "frfs": {set: {signal: DataFrame}}, "signals", "wall_s"}."""
    from hn_drake.simulate import simulate

    check_evaluator(evaluator)
    if evaluator == "linear":
        from hn_drake.analysis.linear_frf import linear_evaluate
        from hn_drake.plant import PlantConfig

        if plant is not None and plant != PlantConfig():
            raise InputError("the linear evaluator runs the default plant (a configuration's "
                             "own neck); use the time-domain evaluator for another plant")
        return linear_evaluate(config, params, sets, spec=spec, mode=mode, regime="raise")

    t0 = time.time()
    sims = {}
    rows, fev, frfs = [], {}, {}
    for ps in sets:
        if ps.axis not in sims:
            sims[ps.axis] = simulate(human_scenario(config, ps.axis, spec, params, mode,
                                                    plant)).signals
        s = sims[ps.axis]
        frfs[ps.name] = {sig: model_frf(s, sig, spec.lines_hz(), spec.period_s)
                         for sig in ps.curves}
        err = pd.concat([point_errors(frfs[ps.name][sig], c, BAND_HZ)
                         for sig, c in ps.curves.items()])
        err.insert(0, "set", ps.name)
        rows.append(err)
        fev[ps.name] = point_fevals(err)
    return {"errors": pd.concat(rows, ignore_index=True), "fevals": fev, "frfs": frfs,
            "signals": sims, "wall_s": time.time() - t0}


#: The model's FRF at the human points: "time" (a simulation), "linear" (the linearised
#: closed loop, ``hn_drake.linear``), or "auto" (``resolve_evaluator``: linear where it
#: applies).
EVALUATORS = ("auto", "time", "linear")
#: A candidate whose linearised closed loop has a pole beyond this |z| is unstable and
#: rejected (1 + 1e-6: the integrators' marginal poles at exactly 1 pass; the slowest
#: stable mode of the shipped loops, the canal high-pass, is at 0.998).
UNSTABLE_RADIUS = 1.0 + 1e-6


def check_evaluator(name: str) -> str:
    if name not in EVALUATORS:
        raise InputError(f"unknown evaluator {name!r}; choose one of {list(EVALUATORS)}")
    return name


def resolve_evaluator(name: str, default_plant: bool, only_human: bool = True,
                      by_name: bool = True) -> str:
    """The evaluator "auto" stands for: "linear" where the linear loop applies (the
    default plant, i.e. a configuration's own neck; human point sets only; the
    configuration by name, not a swapped controller), else "time".  Why linear there:
    it is the small-motion limit of the time domain (``bench/linear_exactness.md``), the
    steady state a human experiment measures where the 10 s simulation of a loop with
    slow modes is still settling, its poles reject an unstable candidate, and it costs a
    fraction of a simulation.  "time" / "linear" are returned as given (checked)."""
    check_evaluator(name)
    if name != "auto":
        return name
    return "linear" if default_plant and only_human and by_name else "time"


def _fitted_ratios(errors: pd.DataFrame) -> list[tuple[pd.Series, pd.Series]]:
    """Per set, the fitted points' (log10 ratio / g_tol, phase error / p_tol)."""
    out = []
    for name, g in errors.groupby("set"):
        gt, pt = TOLERANCES.get(name, (0.1, 20.0))
        g = g[g["signal"].isin(FITTED_SIGNALS.get(name, ()))]
        out.append((g["log10_ratio"] / gt, g["phase_err_deg"] / pt))
    return out


def scalar_objective(errors: pd.DataFrame) -> float:
    """Mean over the fitted points (FITTED_SIGNALS) of (log10 ratio / g_tol)^2 +
    (phase error / p_tol)^2: 2 at a point on both tolerances."""
    terms = []
    for rg, rp in _fitted_ratios(errors):
        terms.extend(rg ** 2 + rp ** 2)
    if not terms:
        raise InputError("no fitted points in the compared band")
    return float(np.mean(terms))


def objective_residuals(errors: pd.DataFrame) -> np.ndarray:
    """The residuals whose squared norm is ``scalar_objective``: per fitted point (log10
    ratio / g_tol, phase error / p_tol), over sqrt(points) (a least-squares polish's,
    ``hn_drake.analysis.polish``)."""
    parts = [np.column_stack([rg, rp]).ravel() for rg, rp in _fitted_ratios(errors)]
    r = np.concatenate(parts) if parts else np.empty(0)
    if r.size == 0:
        raise InputError("no fitted points in the compared band")
    return r / np.sqrt(r.size / 2)


def goal_status(errors: pd.DataFrame) -> dict:
    """Per set and fitted signal: worst |log10 ratio| and |phase error| and whether every
    point is within the goal's tolerances."""
    out = {}
    for (name, sig), g in errors.groupby(["set", "signal"]):
        gt, pt = TOLERANCES.get(name, (0.1, 20.0))
        mg, mp = float(np.max(np.abs(g["log10_ratio"]))), float(np.max(np.abs(
            g["phase_err_deg"])))
        out[f"{name}:{sig}"] = {"max_abs_log10_ratio": mg, "max_abs_phase_deg": mp,
                                "within_goal": bool(mg <= gt and mp <= pt),
                                "tolerance": [gt, pt]}
    return out


@dataclass
class FitSpec:
    """A fit (plain data): configuration, point sets, parameters and their log10 bounds."""

    config: str
    sets: list[str]
    mode: str = "fast"
    #: also fit the passive neck of the sets' planes (``NECK_PARAMETERS``)
    neck: bool = False
    names: list[str] = field(default_factory=list)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    defaults: dict[str, float] = field(default_factory=dict)
    #: the plant's passive neck set (``PlantConfig.neck``; "paper": a fitted
    #: configuration's own neck, as everywhere)
    neck_set: str = "paper"
    #: how a candidate's FRF is computed (``EVALUATORS``; "auto" is resolved here)
    evaluator: str = "auto"
    #: reject a candidate whose linear loop drifts out of its limits on a drive
    drive_check: bool = True  # (``drive_check.loop_rejection``; linear evaluator only)
    #: the deflection, as a multiple of the room to a joint limit, beyond which the drive
    #: check rejects (``drive_check.REJECT_RATIO`` a screen for drift; 1.0: within the
    #: limits as the linear loop predicts them, for a loop the screen lets through and
    #: the simulated drives do not)
    drive_room_ratio: float = REJECT_RATIO
    #: how CMA-ES scores a candidate only the drive check rejects: graded by its excess
    #: (``rejected_score``) or, False, PENALTY like any failure (the rule of the fits
    #: before round 10: the same feasible set and objective, another search)
    drive_graded: bool = True

    def plant(self):
        from hn_drake.plant import PlantConfig

        return PlantConfig(neck=self.neck_set)

    def __post_init__(self):
        from hn_drake.plant import NECK_JOINTS
        from hn_drake.resolve import resolve

        self.evaluator = resolve_evaluator(self.evaluator, self.neck_set == "paper")
        if self.evaluator == "linear" and self.neck_set != "paper":
            raise InputError("the linear evaluator runs the default plant (a configuration's "
                             "own neck): --neck paper, or --evaluator time")
        pss = [load_point_set(s) for s in self.sets]
        for ps in pss:
            if not ps.fit_allowed:
                raise InputError(f"point set {ps.name!r} is for validation only "
                                 f"({ps.meta.get('condition')}); it stays out of every fit")
        fam = fit_family(self.config, self.neck)
        planes = sorted({PLANE[ps.axis] for ps in pss})
        r = resolve(self.config, self.plant())
        plant = r.plant
        if not self.names:
            self.names = list(dict.fromkeys(n for p in planes
                                            for n in fam.parameters_to_fit(p, plant)))
            if self.neck:
                self.names += [n for p in planes for n in NECK_PARAMETERS[p]]
        tun = r.cns.controller.tunable(plant)
        unknown = sorted(set(self.names) - set(tun) - set(NECK_BOUNDS))
        if unknown:
            raise InputError(f"unknown parameter(s) {unknown} of {self.config!r}")
        for n in self.names:
            if n in NECK_BOUNDS:
                kind, joints = NECK_PARAMETER_JOINTS[n]
                vals = plant.stiffness() if kind != "damping" else plant.damping()
                lo, hi = NECK_BOUNDS[n]
                v0 = float(np.mean([vals[NECK_JOINTS.index(j)] for j in joints]))
                self.bounds.setdefault(n, (lo, hi))
                self.defaults.setdefault(n, float(min(max(v0, lo), hi)))
                continue
            g = tun[n]
            lo = g.low if g.low > 0 else 1e-3 * g.high
            self.bounds.setdefault(n, (float(lo), float(g.high)))
            self.defaults.setdefault(n, float(min(max(g.value, lo), g.high)))

    def point_sets(self) -> list[PointSet]:
        return [load_point_set(s) for s in self.sets]

    def decode(self, x) -> dict[str, float]:
        return {n: float(10.0 ** v) for n, v in zip(self.names, x, strict=True)}

    def x0(self) -> np.ndarray:
        return np.log10([self.defaults[n] for n in self.names])

    def log_bounds(self):
        return ([float(np.log10(self.bounds[n][0])) for n in self.names],
                [float(np.log10(self.bounds[n][1])) for n in self.names])


#: A candidate only the drive check rejects scores in [DRIVE_REJECTED_SCORE, PENALTY)
#: (``drive_check.rejected_score``; a feasible objective is below 50 at the defaults of
#: every hypothesis, measured); failed and unstable candidates keep PENALTY.
DRIVE_REJECTED_SCORE = 0.5 * PENALTY


def drive_excess(spec: FitSpec, flat: dict) -> float | None:
    """``drive_check.room_excess`` of a candidate's Fevals under ``spec``'s check."""
    return room_excess(flat, spec.drive_room_ratio) if spec.drive_check else None


def candidate_evaluation(spec: FitSpec, params: dict[str, float],
                         score=None, keep_drive_rejected: bool = False
                         ) -> tuple[object, str, dict]:
    """One candidate as the fit evaluates it: (``score`` of its point errors, default
    ``scalar_objective``, or None where it failed, scored non-finite, has an unstable
    linearised loop or (unless ``keep_drive_rejected``: the polish's penalty) the drive
    check rejects it; the reason; its flat Fevals with the spectral radius)."""
    score = scalar_objective if score is None else score
    try:
        res = evaluate(spec.config, params, spec.point_sets(), mode=spec.mode,
                       plant=spec.plant(), evaluator=spec.evaluator)
        value = score(res["errors"])
        if not np.all(np.isfinite(value)):
            return None, "non-finite objective", {}
        flat = {f"{s}:{k}": v for s, d in res["fevals"].items() for k, v in d.items()}
        lin = res["signals"].get("linear_loop") if spec.evaluator == "linear" else None
        reason = "" if lin is None else loop_rejection(lin, flat, UNSTABLE_RADIUS,
                                                       spec.drive_check, spec.drive_room_ratio)
        kept = not reason or (keep_drive_rejected and drive_excess(spec, flat))
        return (value if kept else None), reason, flat
    except Exception as e:  # noqa: BLE001 - a failed candidate is recorded, not hidden
        return None, f"{type(e).__name__}: {e}", {}


def _objective(args) -> tuple[float, str, dict]:
    J, err, flat = candidate_evaluation(*args)
    if J is not None:
        return J, "", flat
    excess = drive_excess(args[0], flat) if args[0].drive_graded else None
    return (rejected_score(excess, DRIVE_REJECTED_SCORE, PENALTY) if excess
            else PENALTY), err, flat


def time_domain_check(spec: FitSpec, params: dict[str, float]) -> dict:
    """A (linear) fit's candidate re-checked in the time domain, as it is shipped: the
    objective and the goal status of a simulation of each axis the sets need."""
    check = evaluate(spec.config, params, spec.point_sets(), mode=spec.mode,
                     plant=spec.plant())
    return {"objective": scalar_objective(check["errors"]),
            "goal": goal_status(check["errors"])}


#: The stall rule stops a fit only once CMA-ES's search distribution has contracted below
#: this standard deviation [decades of a parameter] along its widest axis: 0.05 decade
#: (12 %) is below what the points determine of any parameter (``bench/identifiability``:
#: 0.1 decade "pinned"), so the mean sits where the data can tell.
STALL_MAX_SPREAD_DECADES = 0.05


def candidate_objective(spec: FitSpec, params: dict[str, float]) -> tuple[float, str, dict]:
    """One candidate as the fit scores it: (objective, ``rejected_score`` where only the
    drive check rejects it, or PENALTY; the error if it failed or was rejected; its flat
    Fevals with the spectral radius)."""
    return _objective((spec, params))


def stall_reason(history: list[float], generations: int, rtol: float) -> str | None:
    """The stopping rule on the best objective so far per generation (``history``): a
    reason when it improved by less than ``rtol`` (relative) over the last
    ``generations`` generations, else None (``generations`` 0: never).  Why relative
    1e-3 over ~20 generations: the objective is a mean of squared errors in units of the
    goal's tolerances, so 1e-3 of it moves the point errors by ~0.05 %, far below the
    digitisation accuracy (``hn_drake.analysis.ranking``).  Alone it is not enough: a
    fit's best can stall for 20 generations on a plateau while the search is still wide
    (muscle seed 3 stalled at 1.37, 3.7x the optimum), so ``FitRun`` stops only when the
    search has also contracted (``STALL_MAX_SPREAD_DECADES``)."""
    if generations <= 0 or len(history) <= generations:
        return None
    then, now = history[-generations - 1], history[-1]
    if then - now <= rtol * abs(then):
        return (f"stalled: best objective {then:.6g} -> {now:.6g} over the last "
                f"{generations} generations (< {rtol:g} relative)")
    return None


@dataclass
class FitRun:
    """CMA-ES over ``spec``'s parameters (log10), writing into ``out``: archive.csv (every
    evaluation), checkpoint.pkl (after each generation), and, when done, best.json and
    figures/convergence.png.  ``resume`` continues from the checkpoint."""

    spec: FitSpec
    out: Path
    budget: int = 48
    popsize: int = 8
    sigma0: float = 0.3
    seed: int = 1
    #: the stopping rule (0: the budget and CMA-ES's own tolerances only): stop when the
    #: best objective so far has improved by less than ``stall_rtol`` (relative) over the
    #: last ``stall_generations`` generations (``stall_reason``)
    stall_generations: int = 0
    stall_rtol: float = 1e-3

    def _settings(self) -> dict:
        spec = asdict(self.spec)  # the drive check apart: a checkpoint before it compares equal
        out = {"spec": spec, "drive_check": spec.pop("drive_check"), "budget": self.budget,
               "popsize": self.popsize, "sigma0": self.sigma0, "seed": self.seed}
        ratio = spec.pop("drive_room_ratio")
        if not spec.pop("drive_graded"):  # (absent: graded, the default since round 10)
            out["drive_graded"] = False
        if ratio != REJECT_RATIO:  # (absent: the default, as in a checkpoint before it)
            out["drive_room_ratio"] = ratio
        out["yaw_source"] = YAW_SOURCE  # (``run`` refuses a checkpoint made with another)
        if self.stall_generations:  # (absent: a checkpoint of a fit made before the rule)
            out |= {"stall_generations": self.stall_generations,
                    "stall_rtol": self.stall_rtol}
        return out

    def run(self, resume: bool = False, mapper=None, progress=None) -> dict:
        import cma

        self.out = Path(self.out)
        folder = RunFolder(self.out)
        t_used = 0.0
        state = folder.start(resume, "python -m hn_drake.fit")
        if state is not None:
            # the budget is a cap, not a path: a resume may raise it (CMA-ES's own
            # maxfevals follows); every other setting must be the checkpoint's
            saved = {k: v for k, v in self._settings().items() if k != "budget"}
            folder.check_settings(state, saved)
            # a checkpoint made before the choice set a fitted neck's yaw by the roll ratio
            fit_yaw = recorded_yaw_source(state.get("settings", {}))
            if self.spec.neck and fit_yaw != YAW_SOURCE:
                raise InputError(f"--resume: the checkpoint ({folder.checkpoint}) set the "
                                 f"neck's yaw by {fit_yaw!r}, this code by {YAW_SOURCE!r} "
                                 "(hn_drake.neck_rules.YAW_SOURCE); use a new --out")
            es, n_rows, t_used = state["es"], state["rows"], state["wall_s"]
            es.opts.set({"maxfevals": self.budget})
            folder.truncate(n_rows)
        else:
            lo, hi = self.spec.log_bounds()
            es = cma.CMAEvolutionStrategy(
                self.spec.x0(), self.sigma0,
                {"bounds": [lo, hi], "popsize": self.popsize, "seed": self.seed,
                 "maxfevals": self.budget, "verbose": -9})
            n_rows = 0
        mapper = mapper or (lambda f, a: list(map(f, a)))
        # the defaults first: the fit's starting point, on the archive as generation 0
        if n_rows == 0:
            t0 = time.time()
            (J, err, flat), = mapper(_objective, [(self.spec, self.spec.decode(
                self.spec.x0()))])
            n_rows = self._append(folder, 0, [self.spec.x0()], [(J, err, flat)], n_rows)
            t_used += time.time() - t0
            self._checkpoint(folder, es, n_rows, t_used)
        history = list(state.get("history", [])) if state is not None else []
        stop = None
        while stop is None:
            stop = self._stop_reason(es, n_rows, history)
            if stop is not None:
                break
            t0 = time.time()
            X = es.ask()
            out = mapper(_objective, [(self.spec, self.spec.decode(x)) for x in X])
            es.tell(X, [o[0] for o in out])
            n_rows = self._append(folder, es.countiter, X, out, n_rows)
            best = min(o[0] for o in out)
            history.append(min(best, history[-1]) if history else best)
            t_used += time.time() - t0
            self._checkpoint(folder, es, n_rows, t_used, history)
            if progress is not None:
                progress(es.countiter, n_rows - 1, best, t_used)
        return self.finish(t_used, stop)

    def _stop_reason(self, es, n_rows: int, history: list[float]) -> dict | None:
        """Why the fit stops now (None: it goes on): the budget, CMA-ES's own tolerances
        (``es.stop()``), or the stall rule (``stall_reason``)."""
        if n_rows - 1 >= self.budget:
            return {"reason": "budget", "evaluations": n_rows - 1}
        if es.stop():
            return {"reason": "CMA-ES: " + ", ".join(sorted(es.stop())),
                    "evaluations": n_rows - 1}
        why = stall_reason(history, self.stall_generations, self.stall_rtol)
        if why is None:
            return None
        # a stall while the search distribution is still wide is a plateau, not a
        # converged mean (measured: muscle seed 3 stalled at 1.37 after 325 evaluations,
        # 3.7x the optimum seeds 1 and 2 polish to; pid seed 1 at 1.77 against 0.72)
        spread = float(es.sigma * np.max(np.sqrt(np.diag(es.C))))
        if spread > STALL_MAX_SPREAD_DECADES:
            return None
        return {"reason": why + f", the search's largest standard deviation {spread:.3g} "
                f"decade (<= {STALL_MAX_SPREAD_DECADES})", "evaluations": n_rows - 1}

    def _best_stable(self, ok: pd.DataFrame, tries: int = 5) -> tuple[pd.Series, dict]:
        """The best evaluated candidate whose linearised closed loop is stable (its
        spectral radius from the archive where the linear evaluator recorded it, else from
        ``hn_drake.linear``), trying the ``tries`` best; the record says which."""
        if ok.empty:
            raise InputError(f"no evaluation of the fit in {self.out} succeeded (their errors: "
                             f"{self.out / 'archive.csv'}, column 'error')")
        order = ok.sort_values("objective", kind="stable")
        rejected = []
        for _, row in order.head(tries).iterrows():
            flat = json.loads(row["fevals"]) if row["fevals"] else {}
            rho = flat.get("spectral_radius")
            if rho is None:
                params = {n: float(row[n]) for n in self.spec.names}
                sc = human_scenario(self.spec.config, self.spec.point_sets()[0].axis,
                                    params=params, mode=self.spec.mode,
                                    plant=self.spec.plant())
                try:
                    from hn_drake.linear import linearize

                    rho = float(linearize(sc).spectral_radius)
                except Exception as e:  # noqa: BLE001 - a loop it cannot linearise: said
                    return row, {"spectral_radius": None,
                                 "error": f"not linearised: {type(e).__name__}: {e}"}
            if rho <= UNSTABLE_RADIUS:
                return row, {"spectral_radius": rho, "rejected_unstable": rejected,
                             "rule": f"best candidate with spectral radius <= "
                                     f"{UNSTABLE_RADIUS} (linearised closed loop)"}
            rejected.append({"eval": int(row["eval"]), "objective": float(row["objective"]),
                             "spectral_radius": rho})
        raise InputError(f"the {tries} best candidates of the fit in {self.out} all have an "
                         f"unstable closed loop: {rejected}")

    def _checkpoint(self, folder: RunFolder, es, rows: int, wall_s: float,
                    history: list[float] | None = None) -> None:
        folder.save({"es": es, "rows": rows, "wall_s": wall_s, "settings": self._settings(),
                     "history": list(history or [])})

    def _append(self, folder: RunFolder, gen: int, X, out, start: int) -> int:
        rows = []
        for i, (x, (J, err, flat)) in enumerate(zip(X, out, strict=True)):
            p = self.spec.decode(x)
            rows.append([start + i, gen, *[f"{p[n]:.8g}" for n in self.spec.names],
                         f"{J:.8g}", json.dumps(flat), int(not err), err])
        header = ["eval", "generation", *self.spec.names, "objective", "fevals", "ok", "error"]
        return start + folder.append(header, rows)

    def finish_from_checkpoint(self) -> dict:
        """best.json from the generations checkpointed so far (a fit stopped early)."""
        folder = RunFolder(self.out)
        state = folder.load("--finish")
        folder.truncate(state["rows"])
        return self.finish(state["wall_s"], {"reason": "stopped early (--finish)",
                                             "evaluations": state["rows"] - 1})

    def finish(self, wall_s: float, stop: dict | None = None) -> dict:
        arch = pd.read_csv(self.out / "archive.csv", keep_default_na=False)
        ok = arch[arch["ok"] == 1]
        best, stability = self._best_stable(ok)
        params = {n: float(best[n]) for n in self.spec.names}
        res = {"config": self.spec.config, "sets": self.spec.sets,
               "algorithm": "CMA-ES (cma package), log10 parameters, scalarised objective "
                            "(hn_drake.analysis.human_fit.scalar_objective)",
               "seed": self.seed, "budget_evals": self.budget, "popsize": self.popsize,
               "sigma0_decades": self.sigma0, "evaluations": int(len(arch)),
               "wall_s": round(wall_s, 1), "mode": self.spec.mode,
               "experiment": asdict(HUMAN_SPEC) | {"periods": HUMAN_PERIODS},
               "parameters": params, "bounds": self.spec.bounds,
               "defaults": self.spec.defaults,
               "objective": float(best["objective"]),
               "objective_defaults": float(arch.iloc[0]["objective"]),
               "fevals": json.loads(best["fevals"]),
               "evaluator": self.spec.evaluator, "stability": stability,
               "drive_check": self.spec.drive_check and self.spec.evaluator == "linear",
               "drive_room_ratio": self.spec.drive_room_ratio,
               "drive_rule": "graded" if self.spec.drive_graded else "hard",
               "yaw_source": YAW_SOURCE,
               "stop": (stop or {}) | {"stall_generations": self.stall_generations,
                                       "stall_rtol": self.stall_rtol}}
        if self.spec.evaluator != "time":  # what is shipped is checked in the time domain
            res["time_domain_check"] = time_domain_check(self.spec, params)
        best_path = self.out / "best.json"
        if best_path.is_file():  # a resumed fit's earlier result is kept, not overwritten
            earlier = json.loads(best_path.read_text())
            best_path.replace(self.out / f"best_at_{earlier.get('evaluations', 'x')}.json")
        best_path.write_text(json.dumps(res, indent=2))
        # the best candidate as a configuration any command runs: --config DIR/configuration.json
        record = fitted_record(f"{self.spec.config}_fit_{self.out.name}", self.spec.config,
                               [res])
        (self.out / "configuration.json").write_text(json.dumps(record, indent=2) + "\n")
        _convergence_plot(arch, self.out / "figures" / "convergence.png", self.spec.config)
        return res


def _convergence_plot(arch: pd.DataFrame, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    J = arch["objective"].to_numpy(float)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(J, ".", color="0.6", label="evaluation")
    ax.semilogy(np.minimum.accumulate(J), "C3-", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective (2 = on the tolerances)")
    ax.set_title(f"fit of {title}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


__all__ = ["SIGNALS", "FitRun", "FitSpec", "evaluate", "human_configuration",
           "human_scenario", "scalar_objective"]
