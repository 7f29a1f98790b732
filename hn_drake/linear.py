"""The closed loop linearised over one CNS tick about the settled posture.

For a Scenario's diagram (any configuration, occupant, neck, view) this module gives the
discrete-time model of the *real* diagram's one-tick map (10 ms) about its settled posture
with T1 at rest and upright::

    x_{k+1} = A x_k + B u_k,        y_k = C x_k + D u_k

- **State** x_k: every numeric discrete state of the Context (plant [q; v], sensors,
  estimator, integrators, controller: the MPC's held torque and its whole plan, the PID's
  integrals and delay ring), sampled at t_k + THETA_S (0.75 ms: after the controller and
  integrator updates at 0.5 ms, before the plant step at 1 ms).  Held out (tested): the
  controllers' statistics counters (no output or update reads them; they count ticks, so
  they have no fixed point).  The plant's abstract step memory (its sampled vdot, not
  readable from Python) is dead at that instant: the plant step at 1 ms overwrites it
  before any system reads it (tested: a context with another memory gives the same tick).
- **Input** u_k: T1's motion along a direction e (6, in T1's coordinates x y z [m], roll
  pitch yaw [rad]) as the diagram samples it inside the tick: the displacement, velocity
  and acceleration at each phase tau_j in (THETA_S, T + THETA_S] at which a system
  evaluates the motion (the ten 1 ms plant steps and their step ends, the sensors and
  estimator at T, the controller at T + 0.5 ms): u_k = [s(t_k + tau_j); s'(..); s''(..)].
  A smooth motion's three follow from its acceleration, so a T1 acceleration sinusoid
  a(t) = Re(a_hat e^{j w t}) enters as u_k = Re(a_hat e^{j w t_k} psi(w)), with
  psi = e^{j w tau_j} [1 / (j w)^2, 1 / (j w), 1] (``LinearLoop.input_vector``).
- **Output** y_k: any column of ``simulate``'s signals table (head angles, rates,
  translations, T1 columns, joint q / v / tau, head inertial, conflict_*), sampled where
  the logger samples it: at t_{k+1} (before that instant's events, as Drake publishes).

How it is linearised: numerically, by differences of the one-tick map of the real diagram
(Drake's Simulator on the scenario's own systems), step ``REL_STEP`` (1e-6 of max(1,
|x_i|) in SI units).  Drake's own ``Linearize`` / ``FirstOrderTaylorApproximation`` need
an AutoDiff copy of every system; the leaf systems here are Python systems running numba
kernels (double only), so ``ToAutoDiffXd`` fails (tested), and a numerical linearisation
is the one available.  Two methods (``linearize``'s ``method``):

- "full" (the reference): every state's column (central differences), the MPC plan's
  hundreds of columns on the controller's own update alone (its plan is read by nothing
  else before its next update; tested against the whole tick), T1's input per sample.
- "fast" (default; ``hn_drake.linear_fast``): the plan reduced to the subspace it moves
  in, the input in a Taylor basis of the tick's time, forward differences, one tick per
  column for A and C together, the Newton chord reused across calls; equal to the full
  method to ~1e-7 at the human points (tested).  The generic parts (differences, Newton,
  Krylov subspace, frequency solver, a generic diagram's tick) are ``hn_drake.linear_core``
  (tested on an analytic mass-spring-damper with a delay); ``LinearLoop`` is
  ``hn_drake.linear_model``.

The MPC's law here is its QP's unconstrained minimiser (torque and angle bounds inactive,
``unconstrained_if_feasible``): ``LinearLoop.check_amplitude`` (hn_drake.analysis
.linear_frf) checks that the experiment's amplitude keeps the bounds inactive.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from hn_drake.errors import InputError
from hn_drake.linear_model import TICK_S, InputBasis, LinearLoop  # noqa: F401 (re-exported)
from hn_drake.linear_probe import (  # noqa: F401 (re-exported)
    FIXED_POINT_TOL,
    MAX_FREQ_HZ,
    METHODS,
    PLAN_RTOL,
    QUANTITIES,
    REL_STEP,
    SETTLE_S,
    THETA_S,
    LoopProbe,
    directions_of,
    input_direction,
    linearize_full,
    plan_slice,
    scenario_direction,
    signal_jacobian,
)
from hn_drake.plant import TRUNK_COORDS


def linearize(scenario, directions: dict[str, np.ndarray] | None = None,
              settle_s: float = SETTLE_S, structured: bool = True, method: str = "fast",
              scheme: str = "forward", max_freq_hz: float = MAX_FREQ_HZ, reuse: bool = True
              ) -> LinearLoop:
    """The scenario's closed loop linearised over one tick about its settled posture
    (module docstring).  ``directions``: name -> T1 direction (6); default the scenario's
    multisine direction (named by its coordinate), else the six coordinates.

    ``method``: "fast" (default; ``hn_drake.linear_fast``: the MPC plan reduced to the
    subspace it moves in, T1's motion in the Taylor basis exact up to ``max_freq_hz``,
    each tick's state and outputs from one run) or "full" (every state's and every input
    sample's column on its own, the reference; ``structured``: the MPC plan's columns from
    the controller's update alone, exact, else from the whole tick, slow).  ``scheme``:
    "forward" (default) or "central" differences (the full method is always central;
    forward is 1e-7 from it at the human points, half the ticks).  ``reuse`` (fast): the
    Newton chord of the last linearisation with this state layout in the process
    (``linear_fast.linearize_fast``)."""
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    with single_threaded_blas():
        return _linearize(scenario, directions, settle_s, structured, method, scheme,
                          max_freq_hz, reuse)


def single_threaded_blas():
    """A context in which BLAS runs on one thread.  The linear path's matrices (<= ~600
    states) are too small for a threaded BLAS: OpenBLAS's threads spin against the work
    and against other fit workers (measured: 1.09 s against 0.25 s of CPU a ``muscle``
    LatEC + B8EC candidate with two fits on two cores; ``bench/linear_frf.py``)."""
    return _blas_controller().limit(limits=1, user_api="blas")


@functools.cache
def _blas_controller():
    """threadpoolctl's view of the loaded BLAS libraries, found once a process (finding
    them costs ~3 ms, paid by every candidate of a fit otherwise)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _linearize(scenario, directions, settle_s, structured, method, scheme, max_freq_hz,
               reuse) -> LinearLoop:
    t_start = time.perf_counter()
    directions = directions_of(scenario, directions)
    moved = sorted({TRUNK_COORDS[i] for e in directions.values() for i in np.flatnonzero(e)})
    probe = LoopProbe(scenario, moved)
    t_build = time.perf_counter() - t_start
    if method == "fast":
        from hn_drake.linear_fast import linearize_fast

        lin = linearize_fast(probe, directions, settle_s, scheme, max_freq_hz, reuse)
    else:
        lin = linearize_full(probe, directions, settle_s, structured)
    lin.scenario = scenario
    lin.info.update({"method": method, "settle_s": settle_s, "rel_step": REL_STEP,
                     "theta_s": THETA_S, "ticks_run": probe.ticks_run,
                     "controller_updates": probe.updates_run, "build_s": t_build,
                     "wall_s": time.perf_counter() - t_start})
    return lin
