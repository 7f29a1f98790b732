"""FRFs, periodic responses, poles and the linear regime from the linearised loop.

``hn_drake.linear.linearize`` gives the one-tick model of a scenario's closed loop; here:

- ``linear_model_frfs(scenario, signals)``: the model's FRF of the human signals
  (``hn_drake.analysis.human.SIGNALS``) at the scenario's multisine lines, one DataFrame a
  signal in ``model_frf``'s form (freq, gain, phase_deg, coherence), so that
  ``human.point_errors`` computes the point errors the linear way as it does the time way;
  ``linear_evaluate`` is ``human_fit.evaluate``'s linear twin (same return).
- ``time_frf`` / ``compare_frfs``: the time-domain multisine FRF of the same scenario
  (``simulate`` + ``multisine_frf``) and the difference, line by line.
- ``periodic_response``: the periodic steady state of the loop under the scenario's own
  multisine (the 10 ms samples of any signal), and ``linear_regime``: whether the MPC's
  (PID's) torque bounds and the MPC's angle bounds stay inactive at that amplitude (the
  linear model's premise), ``check_linear_regime`` the fit's refusal / warning.
- ``pole_table``: closed-loop poles with frequency and damping, the spectral radius.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pandas as pd

from hn_drake.errors import InputError
from hn_drake.linear import (
    TICK_S,
    LinearLoop,
    linearize,
    scenario_direction,
    single_threaded_blas,
)

#: The human signals' input column -> T1 quantity of the driving coordinate.
_INPUT_QUANTITY = {"t1_": "q", "t1_v": "v", "t1_a": "a", "t1_w": "v"}


def _signal_parts(signal: str) -> tuple[list[tuple[float, str]], str]:
    """A human signal (``SIGNALS``) or a "out/in" pair: ([(sign, output column)], input
    column)."""
    from hn_drake.analysis.human import SIGNALS

    if signal in SIGNALS:
        out, inp = SIGNALS[signal][:2]
    elif "/" in signal:
        out, inp = signal.split("/")
    else:
        raise InputError(f"unknown signal {signal!r}: a name of {list(SIGNALS)} or "
                         "'OUTPUT/INPUT' columns of the signals table")
    terms = [(1.0, out)]
    if "-" in out:
        a, b = out.split("-")
        terms = [(1.0, a), (-1.0, b)]
    return terms, inp


def _input_quantity(inp: str, coord: str) -> str:
    """The T1 quantity ("q", "v", "a") an input column measures, checked against the
    driving coordinate."""
    rot = {"roll": "x", "pitch": "y", "yaw": "z"}
    for prefix, qty in (("t1_a", "a"), ("t1_v", "v"), ("t1_w", "v")):
        if inp.startswith(prefix):
            axis = inp[len(prefix):]
            want = rot.get(coord, coord)
            if axis != want or (prefix == "t1_w") != (coord in rot) or (
                    prefix != "t1_w" and coord in rot):
                raise InputError(f"input column {inp!r} does not measure the driving "
                                 f"coordinate {coord!r}")
            return qty
    if inp == f"t1_{coord}":
        return "q"
    raise InputError(f"input column {inp!r} does not measure the driving coordinate "
                     f"{coord!r}")


def lines_of(scenario) -> tuple[np.ndarray, float]:
    """(lines [Hz], period [s]) of a multisine scenario."""
    scenario_direction(scenario)
    ms = scenario.trunk.multisine
    return ms.lines_hz(), float(ms.period_s)


def linear_frf(lin: LinearLoop, signal: str, freq_hz, direction: str | None = None
               ) -> np.ndarray:
    """Complex FRF of a human signal or an "OUTPUT/INPUT" pair of columns at
    ``freq_hz`` (the 10 ms samples' line ratio, as ``multisine_frf`` estimates it)."""
    direction = direction or scenario_direction(lin.scenario)[0]
    terms, inp = _signal_parts(signal)
    per = _input_quantity(inp, direction)
    cols = [c for _, c in terms]
    H = lin.frf(direction, cols, freq_hz, per=per)
    return H @ np.array([s for s, _ in terms])


def frf_frame(freq_hz, H) -> pd.DataFrame:
    """A complex FRF in ``model_frf``'s form: freq, gain, phase_deg (unwrapped over the
    lines), coherence (1: noise-free)."""
    return pd.DataFrame({"freq": np.asarray(freq_hz, float), "gain": np.abs(H),
                         "phase_deg": np.degrees(np.unwrap(np.angle(H))),
                         "coherence": np.ones(len(H))})


def linear_model_frfs(scenario, signals, lines_hz=None, lin: LinearLoop | None = None
                      ) -> dict[str, pd.DataFrame]:
    """The linear evaluator: {signal: DataFrame} as ``{sig: human.model_frf(simulate(
    scenario).signals, sig, lines, period)}`` gives it, from the linearised loop (made
    here unless ``lin`` is given), at the scenario's multisine lines by default."""
    coord, e = scenario_direction(scenario)
    if lin is None:
        lin = linearize(scenario)
    if coord not in lin.B or not np.allclose(lin.directions[coord], e):
        raise InputError(f"the linear loop has no input direction {coord!r} = {e} of "
                         f"scenario {scenario.name!r} (linearised: {list(lin.B)})")
    lines = lines_of(scenario)[0] if lines_hz is None else np.asarray(lines_hz, float)
    return {sig: frf_frame(lines, linear_frf(lin, sig, lines, coord)) for sig in signals}


def linear_evaluate(config, params, sets, spec=None, mode: str = "fast",
                    regime: str = "raise") -> dict:
    """``hn_drake.analysis.human_fit.evaluate`` the linear way: the same return ({"errors",
    "fevals", "frfs", "wall_s"}, "signals": {"linear_loop": the LinearLoop}), one
    linearisation for every axis the sets need; ``regime`` ("raise" | "warn" |
    "ignore"): ``check_linear_regime``."""
    from hn_drake.analysis import human_experiment

    with single_threaded_blas():  # the FRF solves too (``hn_drake.linear``)
        return _linear_evaluate(config, params, sets, spec or human_experiment.HUMAN_SPEC,
                                mode, regime)


def _linear_evaluate(config, params, sets, spec, mode, regime) -> dict:
    import time

    from hn_drake.analysis import human_experiment
    from hn_drake.analysis.human import point_errors, point_fevals

    t0 = time.time()
    rows, fev, frfs = [], {}, {}
    scs = {ps.axis: human_experiment.human_scenario(config, ps.axis, spec, params, mode)
           for ps in sets}
    # one diagram for every axis (same configuration, plant, senses): one linearisation
    lin = linearize(next(iter(scs.values())),
                    {axis: scenario_direction(sc)[1] for axis, sc in scs.items()})
    for sc in scs.values():
        check_linear_regime(sc, lin, action=regime)
    for ps in sets:
        frfs[ps.name] = linear_model_frfs(scs[ps.axis], ps.curves, spec.lines_hz(), lin)
        err = pd.concat([point_errors(frfs[ps.name][sig], c, human_experiment.BAND_HZ)
                         for sig, c in ps.curves.items()])
        err.insert(0, "set", ps.name)
        rows.append(err)
        fev[ps.name] = point_fevals(err)
    return {"errors": pd.concat(rows, ignore_index=True), "fevals": fev, "frfs": frfs,
            "signals": {"linear_loop": lin}, "wall_s": time.time() - t0}


# -- time domain --------------------------------------------------------------------------
def time_frf(scenario, signals, signals_table: pd.DataFrame | None = None,
             transient_periods: int = 1) -> dict[str, pd.DataFrame]:
    """The time-domain multisine FRF (``simulate`` + ``multisine_frf``, the first
    ``transient_periods`` periods discarded) of human signals or "OUTPUT/INPUT" pairs."""
    from hn_drake.analysis.frf import multisine_frf
    from hn_drake.simulate import simulate

    s = simulate(scenario).signals if signals_table is None else signals_table
    lines, period = lines_of(scenario)
    out = {}
    for sig in signals:
        terms, inp = _signal_parts(sig)
        y = sum(k * s[c].to_numpy() for k, c in terms)
        out[sig] = multisine_frf(s[inp].to_numpy(), y, 1.0 / TICK_S, lines, period,
                                 transient_periods)
    return out


def compare_frfs(linear: dict[str, pd.DataFrame], timed: dict[str, pd.DataFrame]
                 ) -> pd.DataFrame:
    """Per signal and line: log10(linear / time) gain [decades] and the wrapped phase
    difference [deg]."""
    rows = []
    for sig, lf in linear.items():
        tf = timed[sig]
        dp = (lf["phase_deg"].to_numpy() - tf["phase_deg"].to_numpy() + 180.0) % 360.0 - 180.0
        rows.append(pd.DataFrame({"signal": sig, "freq_hz": lf["freq"],
                                  "dlog10_gain": np.log10(lf["gain"] / tf["gain"]),
                                  "dphase_deg": dp, "coherence_time": tf["coherence"]}))
    return pd.concat(rows, ignore_index=True)


# -- periodic response and the linear regime ------------------------------------------------
def multisine_amplitudes(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(lines [Hz], complex amplitude of the driving coordinate's acceleration a(t) =
    Re sum_l a_l e^{j w_l t} after the fade-in) of a multisine scenario."""
    scenario_direction(scenario)
    tr = scenario.trunk
    ms = tr.multisine
    # multisine_kernel: a = sign sum_l A sin(w_l t + phi_l) = Re sum A e^{j(w t + phi - pi/2)}
    a = tr.sign * ms.amplitude() * np.exp(1j * (ms.phases() - np.pi / 2))
    return ms.lines_hz(), a


def periodic_response(lin: LinearLoop, signals=None, scenario=None, n_periods: int = 1,
                      state_rows: slice | None = None) -> dict:
    """The loop's periodic steady state under ``scenario``'s multisine (default: the
    linearised scenario): {"t": (n,) [s], "signals": DataFrame (n, signals) of the 10 ms
    samples (nominal + linear response), "x": (n, n_full) deviation of the Context's state
    at t_k + THETA (``LinearLoop.full_state``), or of its ``state_rows`` alone}.
    The times are t = k T of the multisine's clock (the samples after the fade-in)."""
    scenario = scenario or lin.scenario
    coord, _ = scenario_direction(scenario)
    lines, a = multisine_amplitudes(scenario)
    period = float(scenario.trunk.multisine.period_s)
    n = int(round(n_periods * period / TICK_S))
    k = np.arange(n)
    t = k * TICK_S
    u = lin.input_vector(lines, "a")  # (n_f, n_u)
    z = np.exp(2j * np.pi * lines * TICK_S)
    X = lin.state_response(coord, lines, u)
    E = np.exp(2j * np.pi * np.outer(t, lines))  # (n, n_f)
    x_model = np.real((E * a) @ X)
    if state_rows is None:
        x = lin.full_state(x_model)
    else:  # the rows asked (the regime check's plan): T's rows alone
        x = x_model[:, state_rows] if lin.expand is None else x_model @ lin.expand[
            state_rows].T
    names = lin.signal_names if signals is None else list(signals)
    idx = [lin.signal_index(s) for s in names]
    Y = (X @ lin.C_raw.T + lin.feedthrough(coord, u)) / z[:, None]
    Ysig = Y @ lin.signal_jacobian[idx].T  # (n_f, n_y) per unit acceleration
    y = lin.signal_nominal[idx] + np.real((E * a) @ Ysig)
    return {"t": t, "signals": pd.DataFrame(y, columns=names), "x": x}


def _bounds(lin: LinearLoop):
    """(the controller's tau bounds (5,) x2 or None, the MPC's plan torque slice or None,
    the MPC's q bounds or None, the plan's node-q indices)."""
    ctrl = lin.scenario.cns.controller
    lo = getattr(ctrl, "tau_min_nm", None)
    hi = getattr(ctrl, "tau_max_nm", None)
    return (None if lo is None else np.asarray(lo, float),
            None if hi is None else np.asarray(hi, float))


def linear_regime(lin: LinearLoop, scenario=None) -> dict:
    """Whether the controller's torque bounds (and the MPC's joint-angle bounds on its
    plan) stay inactive over the periodic steady state of ``scenario``'s multisine
    (default the linearised one's amplitude): the linear model's premise.

    Returns {"active": bool, "torque_margin": min over the period of the distance of any
    torque (held and, for the MPC, every planned one) to its bound [N m], "angle_margin"
    (MPC plan's node angles to the joint limits [rad]), "linear_limit_rms": the multisine
    RMS at which the first bound would be reached (the response scales with it),
    "rms": the scenario's}."""
    scenario = scenario or lin.scenario
    plan = _plan_info(lin)
    pr = periodic_response(lin, [f"tau_{j}" for j in _joints()], scenario,
                           state_rows=plan[0] if plan is not None else slice(0, 0))
    x = pr["x"]  # the plan's rows (MPC), else none
    lo, hi = _bounds(lin)
    rms = float(scenario.trunk.multisine.rms)
    out = {"rms": rms, "torque_margin": np.inf, "angle_margin": np.inf,
           "linear_limit_rms": np.inf}
    if lo is None:
        out["active"] = False
        return out
    values = []  # (nominal, excursion over the period, lower, upper)
    tau = pr["signals"].to_numpy()
    nominal_tau = lin.signal_nominal[[lin.signal_index(f"tau_{j}") for j in _joints()]]
    # without an MPC: the joint torques (tau_active: the controller's and the
    # integrators' together; the PID clamps its own share, so this is conservative)
    if plan is not None:
        sl, nX, nU, ctrl = plan
        x0 = lin.x_star[sl]
        U0 = x0[nX:nX + nU].reshape(-1, 5)
        dU = x[:, nX:nX + nU].reshape(len(x), -1, 5)
        values.append((U0, dU, lo, hi))
        shape = ctrl.plan_layout[2]
        Xn = x0[:nX].reshape(shape)[..., :5]
        dXn = x[:, :nX].reshape(len(x), *shape)[..., :5]
        qlo, qhi = ctrl.mpc.q_min, ctrl.mpc.q_max
        amin = min(np.min(Xn + dXn - qlo), np.min(qhi - Xn - dXn))
        out["angle_margin"] = float(amin)
        qscale = _scale(Xn, dXn, qlo, qhi)
    else:
        qscale = np.inf
        values.append((nominal_tau, tau - nominal_tau, lo, hi))
    U0, dU, lo_, hi_ = values[0]
    out["torque_margin"] = float(min(np.min(U0 + dU - lo_), np.min(hi_ - U0 - dU)))
    scale = min(_scale(U0, dU, lo_, hi_), qscale)
    out["linear_limit_rms"] = float(rms * scale)
    out["active"] = bool(out["torque_margin"] <= 0 or out["angle_margin"] <= 0)
    out["checked"] = ("the MPC's planned torques (all 10 intervals) and node angles"
                      if plan is not None else "the joint torques (tau_active)")
    return out


def _joints():
    from hn_drake.plant import NECK_JOINTS

    return NECK_JOINTS


def _scale(x0, dx, lo, hi) -> float:
    """The largest factor s with lo <= x0 + s dx <= hi for every sample."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(dx > 0, (hi - x0) / dx, np.inf)
        dn = np.where(dx < 0, (lo - x0) / dx, np.inf)
    return float(min(np.min(up), np.min(dn)))


def _plan_info(lin: LinearLoop):
    """(plan slice, nX, nU, MpcController) of an MPC loop, else None."""
    from hn_drake.controllers.mpc import MpcController

    ctrl = lin.controller

    if not isinstance(ctrl, MpcController):
        return None
    nX, nU, _ = ctrl.plan_layout
    return lin.full_slices[f"{ctrl.get_name()}[{ctrl.plan_group}]"], nX, nU, ctrl


#: The share of the first-bound RMS (``linear_regime``'s ``linear_limit_rms``) up to which
#: ``check_linear_regime`` accepts an experiment.  Measured (bench/linear_exactness.md,
#: ``muscle`` lateral): the linear-vs-time difference grows as RMS^2 and reaches 0.01
#: decade / 2 deg at 0.41 of the limit (2.8 of 6.8 m/s^2); the time-domain MPC took its
#: first constrained QP at 0.83 of it (the fade-in and settling are not in the steady
#: state).  0.3 keeps the difference below about 0.006 decade and 1 deg there.
LINEAR_FRACTION = 0.3


def check_linear_regime(scenario, lin: LinearLoop | None = None, action: str = "raise",
                        fraction: float = LINEAR_FRACTION) -> dict:
    """For the human fit: refuses (``action="raise"``: ``InputError``, one line) or warns
    (``"warn"``: a ``UserWarning``) when the experiment's RMS exceeds ``fraction`` of the
    RMS at which the linear model reaches a torque (or MPC angle) bound, i.e. leaves the
    linear regime.  Returns ``linear_regime``'s dict with "within": the verdict."""
    if action not in ("raise", "warn", "ignore"):
        raise InputError(f"action must be 'raise', 'warn' or 'ignore', got {action!r}")
    lin = lin or linearize(scenario)
    reg = linear_regime(lin, scenario)
    reg["within"] = bool(not reg["active"]
                         and reg["rms"] <= fraction * reg["linear_limit_rms"])
    if not reg["within"] and action != "ignore":
        msg = (f"scenario {scenario.name!r}: RMS {reg['rms']:g} leaves the linear regime "
               f"(a controller bound at {reg['linear_limit_rms']:.3g} RMS, accepted up to "
               f"{fraction:g} of it): use the time-domain evaluator")
        if action == "raise":
            raise InputError(msg)
        warnings.warn(msg, stacklevel=2)
    return reg


# -- poles --------------------------------------------------------------------------------
def pole_summary(lin: LinearLoop, n: int = 6) -> dict:
    """Spectral radius, the slowest time constant and the ``n`` poles of largest |z| as
    (|z|, f [Hz], damping ratio) of s = ln(z) / T (z = 0 poles left out)."""
    lam = lin.poles()
    lam = lam[np.abs(lam) > 1e-9]
    s = np.log(lam.astype(complex)) / TICK_S
    f = np.abs(s) / (2 * np.pi)
    zeta = -s.real / np.maximum(np.abs(s), 1e-300)
    keep = lam.imag >= -1e-12  # one of each conjugate pair
    rows = [(float(abs(z)), float(fi), float(zi)) for z, fi, zi in
            zip(lam[keep], f[keep], zeta[keep], strict=True)][:n]
    osc = (np.abs(lam.imag) > 1e-9) & (f < 20.0)
    least = (float(f[osc][np.argmin(zeta[osc])]), float(np.min(zeta[osc]))) if osc.any() \
        else (np.nan, np.nan)
    return {"states": lin.n, "steady_states": len(lin.steady_states()),
            "spectral_radius": lin.spectral_radius,
            # the slowest decay time constant; inf for a marginal (|z| = 1 to 1e-9) and
            # negative (the growth time) for an unstable loop
            "slowest_tau_s": _time_constant(float(np.max(np.abs(lam)))),
            "least_damped": least, "poles": rows}


def _time_constant(rho: float) -> float:
    if abs(rho - 1.0) <= 1e-9:
        return float("inf")
    return float(-TICK_S / np.log(rho))


def pole_table_markdown(summaries: dict[str, dict]) -> str:
    """The poles table (markdown): per configuration, spectral radius, slowest time
    constant, least-damped oscillatory pole below 20 Hz and the leading poles."""
    lines = ["| configuration | states (steady) | spectral radius | slowest tau [s] | least damped "
             "(f Hz, zeta) | leading poles (|z|, f Hz, zeta) |",
             "|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        lead = "; ".join(f"{m:.4f}, {f:.2f}, {z:.2f}" for m, f, z in s["poles"][:4])
        lines.append(f"| {name} | {s['states']} ({s['steady_states']}) | "
                     f"{s['spectral_radius']:.5f} | "
                     f"{s['slowest_tau_s']:.2f} | {s['least_damped'][0]:.2f}, "
                     f"{s['least_damped'][1]:.3f} | {lead} |")
    return "\n".join(lines) + "\n"


def with_rms(scenario, rms: float):
    """The multisine scenario at another RMS (same lines, phases, duration)."""
    tr = scenario.trunk
    ms = dataclasses.replace(tr.multisine, rms=float(rms))
    return dataclasses.replace(scenario, trunk=dataclasses.replace(tr, multisine=ms))
