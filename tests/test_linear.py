"""The closed loop linearised over one CNS tick (hn_drake.linear, analysis/linear_frf)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hn_drake import Scenario
from hn_drake.analysis.linear_frf import (
    check_linear_regime,
    compare_frfs,
    linear_frf,
    linear_model_frfs,
    linear_regime,
    periodic_response,
    pole_summary,
    time_frf,
    with_rms,
)
from hn_drake.errors import InputError
from hn_drake.linear import LoopProbe, input_direction, linearize
from hn_drake.perturbation import MultisineSpec

#: A short human-like multisine: 0.4-8 Hz lines on a 2.5 s period, two periods.
SPEC = MultisineSpec(f_min_hz=0.4, f_max_hz=8.0, num_lines=12, period_s=2.5, rms=0.35)


@pytest.fixture(scope="module")
def passive():
    sc = Scenario.lateral(config="passive", duration=2 * SPEC.period_s, spec=SPEC)
    return sc, linearize(sc, settle_s=1.0)


@pytest.fixture(scope="module")
def passive_time(passive):
    from hn_drake.simulate import simulate

    return simulate(passive[0]).signals


def test_autodiff_is_not_available():
    """Why the linearisation is numerical: the Python leaf systems (numba kernels) do not
    convert to AutoDiffXd, so Drake's Linearize cannot run on the diagram."""
    sc = Scenario.lateral(config="passive", duration=1.0)
    probe = LoopProbe(sc)
    with pytest.raises(RuntimeError, match="scalar conversion"):
        probe.diagram.ToAutoDiffXd()


def test_passive_frf_matches_the_time_domain(passive, passive_time):
    """The linear FRF at the lines equals the time-domain multisine estimate of the same
    scenario.  Tolerance: the goal's 0.01 decade and 1 deg (measured here ~1e-4 decade,
    0.05 deg: what is left is the nonlinearity at 0.35 m/s^2 and the settling leak)."""
    sc, lin = passive
    sigs = ["roll_per_y", "head_vy/t1_vy", "q_lower_roll/t1_vy", "head_wz/t1_vy"]
    lf = linear_model_frfs(sc, sigs, lin=lin)
    d = compare_frfs(lf, time_frf(sc, sigs, passive_time))
    assert d["dlog10_gain"].abs().max() < 0.01
    assert d["dphase_deg"].abs().max() < 1.0


def test_a_swapped_axis_or_sign_fails(passive, passive_time):
    """The comparison can fail: the fore-aft direction's FRF is not the lateral one, and a
    flipped sign is 180 deg off."""
    sc, lin = passive
    lines = SPEC.lines_hz()
    t = time_frf(sc, ["roll_per_y"], passive_time)["roll_per_y"]
    Ht = t["gain"].to_numpy() * np.exp(1j * np.radians(t["phase_deg"].to_numpy()))
    lin_x = linearize(sc, {"y": input_direction("x")}, settle_s=1.0)
    Hx = linear_frf(lin_x, "roll_per_y", lines)
    assert np.max(np.abs(np.log10(np.abs(Hx) / np.abs(Ht)))) > 1.0
    flipped = linearize(sc, {"y": -input_direction("y")}, settle_s=1.0)
    dp = np.degrees(np.angle(linear_frf(flipped, "roll_per_y", lines) / Ht))
    assert np.all(np.abs(np.abs(dp) - 180.0) < 1.0)


def test_input_columns_are_exact(passive):
    """T1's own columns: t1_vy per t1_vy is 1, t1_y per t1_vy is 1/(j w), t1_ay per
    t1_vy is j w (1e-9: central differences of a linear map)."""
    sc, lin = passive
    f = np.array([0.4, 2.0, 8.0])
    jw = 2j * np.pi * f
    np.testing.assert_allclose(linear_frf(lin, "t1_vy/t1_vy", f), 1.0, rtol=1e-9)
    np.testing.assert_allclose(linear_frf(lin, "t1_y/t1_vy", f), 1 / jw, rtol=1e-9)
    np.testing.assert_allclose(linear_frf(lin, "t1_ay/t1_vy", f), jw, rtol=1e-9)
    with pytest.raises(InputError):
        linear_frf(lin, "head_wx/t1_vx", f)


def test_periodic_response_is_the_simulated_second_period(passive, passive_time):
    """The periodic steady state equals the simulated second period (after the fade-in and
    the settling) to 1 % of each signal's swing."""
    sc, lin = passive
    cols = ["head_wx", "head_vy", "v_lower_roll", "q_upper_roll"]
    y = periodic_response(lin, cols)["signals"]
    n = len(y)
    sim = passive_time.iloc[n:2 * n].reset_index(drop=True)
    for c in cols:
        swing = np.ptp(sim[c].to_numpy())
        assert np.max(np.abs(y[c].to_numpy() - sim[c].to_numpy())) < 0.01 * swing, c


def test_step_size_and_fixed_point(passive):
    """The fixed point is one (residual <= 1e-9) and the difference step is in its flat
    range: with central differences a 10x larger step changes A by < 1e-6 of its largest
    entry; forward differences (the default) are within 1e-5 of central (O(h) truncation,
    h = 1e-6 of the states' scale; measured ~1e-7)."""
    import hn_drake.linear_probe as L

    sc, lin = passive
    assert lin.info["fixed_point_residual"] <= L.FIXED_POINT_TOL
    assert lin.spectral_radius < 1.0
    central = linearize(sc, settle_s=1.0, scheme="central")
    old = L.REL_STEP
    try:
        L.REL_STEP = 1e-5
        big = linearize(sc, settle_s=1.0, scheme="central")
    finally:
        L.REL_STEP = old
    scale = np.max(np.abs(central.A))
    assert np.max(np.abs(big.A - central.A)) < 1e-6 * scale
    assert np.max(np.abs(lin.A - central.A)) < 1e-5 * scale


def test_pole_summary(passive):
    s = pole_summary(passive[1])
    assert 0 < s["spectral_radius"] < 1
    # the canals' 5.7 s high-pass is the slowest mode of the passive loop
    assert s["slowest_tau_s"] == pytest.approx(5.7, rel=0.01)


def test_plant_memory_is_dead_at_the_sampling_phase():
    """The plant's abstract step memory (its sampled vdot) at t_k + THETA does not change
    the tick: the same numeric state after two different histories ticks the same."""
    sc = Scenario.lateral(config="passive", duration=1.0)
    probe = LoopProbe(sc)
    probe.settle(0.5)
    g0 = probe.get_full()
    a, ra = probe.tick(g0)
    other = [g + 1e-3 for g in g0]
    probe.tick(other)  # the context now holds another history's memory
    b, rb = probe.tick(g0)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(ra, rb)


def test_bad_input():
    sc = Scenario.lateral(config="passive", duration=1.0)
    with pytest.raises(InputError, match="unknown T1 coordinate"):
        input_direction("w")
    bad = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, time_step_s=0.0))
    with pytest.raises(InputError, match="discrete plant"):
        LoopProbe(bad)
    with pytest.raises(InputError, match="multisine"):
        linear_model_frfs(Scenario.posture(config="passive", duration=1.0), ["roll_per_y"],
                          lin=None)


@pytest.mark.slow
def test_mpc_plan_columns_and_regime():
    """The MPC's plan columns from its update alone equal the whole tick's (1e-7 of the
    column's scale), the statistics counters are held out, the fast method (the plan
    reduced) equals the full one, and the torque bounds are inactive at the default
    amplitude (reported, with the RMS where they would bind)."""
    import hn_drake.linear as L

    sc = Scenario.lateral(config="muscle", duration=2 * SPEC.period_s, spec=SPEC)
    lin = linearize(sc, settle_s=1.0, method="full")
    assert not any("mpc[2]" in s for s in lin.state_labels)  # the statistics group
    probe = LoopProbe(sc)
    probe.settle(1.0)
    groups = probe.unpack(lin.x_star, probe.get_full())
    plan = lin.group_slices["mpc[1]"]
    x = probe.pack(groups)
    for i in (plan.start + 17, plan.start + 333, plan.stop - 3):
        h = L.REL_STEP * max(1.0, abs(x[i]))
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        col = (probe.pack(probe.tick(probe.unpack(xp, groups))[0])
               - probe.pack(probe.tick(probe.unpack(xm, groups))[0])) / (2 * h)
        np.testing.assert_allclose(lin.A[:, i], col, atol=1e-7 * max(1.0, np.max(np.abs(col))))
    # the plan forgets itself: its effect on the held torque through one more update is
    # ~1e-7 of the direct one (what the fast method's plan reduction rests on)
    plan_i = np.arange(lin.n)[plan]
    tau_i = np.arange(lin.n)[lin.group_slices["mpc[0]"]]
    A_tp, A_pp = lin.A[np.ix_(tau_i, plan_i)], lin.A[np.ix_(plan_i, plan_i)]
    assert np.max(np.abs(A_tp @ A_pp)) < 1e-5 * np.max(np.abs(A_tp))
    # the fast method against this full one: FRFs at the lines to 1e-5 relative (measured
    # 1e-7: forward differences' O(h) truncation, h = 1e-6 of the states' scale), the
    # spectral radius to 1e-9 and the regime margins to 1e-6 of them
    fast = linearize(sc, settle_s=1.0)
    assert fast.n < 100 and fast.info["plan_basis"] < 40
    lines = SPEC.lines_hz()
    for sig in ("roll_per_y", "head_vy/t1_vy", "q_lower_roll/t1_vy", "tau_upper_roll/t1_vy"):
        Hf, H = linear_frf(fast, sig, lines), linear_frf(lin, sig, lines)
        np.testing.assert_allclose(Hf, H, rtol=1e-5, atol=1e-9 * np.max(np.abs(H)), err_msg=sig)
    assert fast.spectral_radius == pytest.approx(lin.spectral_radius, abs=1e-9)
    rf, rl = linear_regime(fast), linear_regime(lin)
    for k in ("torque_margin", "angle_margin", "linear_limit_rms"):
        assert rf[k] == pytest.approx(rl[k], rel=1e-6), k
    # a repeat reuses the Newton chord: the same loop to the fixed point's tolerance
    again = linearize(sc, settle_s=1.0)
    assert again.info["chord"] == "reused" and "warm" in again.info["start"]
    np.testing.assert_allclose(linear_frf(again, "roll_per_y", lines),
                               linear_frf(fast, "roll_per_y", lines), rtol=1e-7)
    reg = linear_regime(lin)
    assert not reg["active"] and reg["torque_margin"] > 1.0
    assert reg["linear_limit_rms"] > SPEC.rms
    assert check_linear_regime(sc, lin)["within"]
    loud = with_rms(sc, 0.9 * reg["linear_limit_rms"])
    with pytest.raises(InputError, match="leaves the linear regime"):
        check_linear_regime(loud, lin)
    with pytest.warns(UserWarning, match="linear regime"):
        check_linear_regime(loud, lin, action="warn")


def test_a_warm_start_lands_where_the_settled_loop_does():
    """A fit's next candidate starts Newton from the last fixed point (no settling run):
    the same loop as from a fresh process's settled start; and a state no error drives
    (``muscle_uneck_his``'s lower-level head-in-space integrals) stays at its initial 0,
    where a least-squares step would move it (it did: a 0.8 N m lower-pitch torque)."""
    import hn_drake.linear_fast as LF

    def lateral(config, **kw):
        return Scenario.lateral(config=config, duration=2 * SPEC.period_s, spec=SPEC, **kw)

    LF._CHORDS.clear()
    linearize(lateral("muscle", tunables={"wx1": 5.0}), settle_s=1.0)
    sc = lateral("muscle", tunables={"wx1": 40.0, "tx1": 3.0})
    warm = linearize(sc, settle_s=1.0)
    assert "warm" in warm.info["start"] and warm.info["chord"] == "reused"
    LF._CHORDS.clear()
    cold = linearize(sc, settle_s=1.0)
    assert cold.info["start"].startswith("settled")
    # both at the fixed point to FIXED_POINT_TOL (1e-9): equal FRFs to ~1e-9 relative
    # (measured); 1e-6 leaves room for the forward differences' step at two states
    lines = SPEC.lines_hz()
    np.testing.assert_allclose(linear_frf(warm, "roll_per_y", lines),
                               linear_frf(cold, "roll_per_y", lines), rtol=1e-6)
    his = lateral("muscle_uneck_his")
    lin = linearize(his, settle_s=1.0)
    low = [lin.full_labels.index(f"his_integrator[0]:{k}") for k in (0, 1)]
    assert np.all(lin.x_star[low] == 0.0)
    assert lin.info["fixed_point_residual"] <= 1e-9


def test_a_warm_fixed_point_beyond_the_neck_limits_is_refused(monkeypatch):
    """The head at a joint limit is an equilibrium of the nonlinear loop too: a warm
    Newton that lands there is refused and the loop settled from the initial posture
    (the neck check itself: inside at the settled posture, outside with a joint past its
    SDF limit)."""
    import hn_drake.linear_fast as LF
    from hn_drake.linear_probe import LoopProbe

    sc = Scenario.lateral(config="muscle", duration=2 * SPEC.period_s, spec=SPEC)
    LF._CHORDS.clear()
    cold = linearize(sc, settle_s=1.0)
    q = np.array(cold.info["neck_q_rad"])
    probe = LoopProbe(sc)
    probe.settle(1.0)
    groups = probe.get_full()
    # the state 1 s into settling: Newton moves it on by ~5e-4 rad to the fixed point
    np.testing.assert_allclose(probe.neck_angles_rad(groups), q, atol=2e-3)
    assert probe.neck_within_limits(groups)
    hn = probe.hns.hn
    plant_ctx = hn.plant.GetMyMutableContextFromRoot(probe.context)
    qa = hn.plant.GetPositions(plant_ctx)
    qa[hn.neck_q_index[0]] = hn.neck_q_upper[0] + 0.05
    hn.plant.SetPositions(plant_ctx, qa)
    assert not probe.neck_within_limits(probe.get_full())

    monkeypatch.setattr(LoopProbe, "neck_within_limits", lambda self, groups: False)
    refused = linearize(sc, settle_s=1.0)
    assert "beyond the neck's SDF limits" in refused.info["start"]
    lines = SPEC.lines_hz()
    # both settled from the initial posture and solved to FIXED_POINT_TOL (see above)
    np.testing.assert_allclose(linear_frf(refused, "roll_per_y", lines),
                               linear_frf(cold, "roll_per_y", lines), rtol=1e-6)


def test_newton_holds_a_state_the_map_leaves_alone():
    from hn_drake.linear_core import newton_fixed_point

    # x0' = 0.5 x0 + x1, x1' = x1: a line of fixed points x0 = 2 x1; from (3, 2) the run
    # stays at x1 = 2 and reaches (4, 2); the minimum-norm step would move x1 too
    def phi(x):
        return np.array([0.5 * x[0] + x[1], x[1]])

    J = np.array([[0.5, 1.0], [0.0, 1.0]])
    x, res = newton_fixed_point(phi, np.array([3.0, 2.0]), J, 1e-12)
    np.testing.assert_allclose(x, [4.0, 2.0], rtol=0, atol=1e-12)
    assert res[-1] <= 1e-12


# -- the machinery on an analytic system ----------------------------------------------------
def _msd_with_delay(m: float, c: float, k: float, k3: float, T: float, delay: int):
    """A mass-spring-damper with a cubic spring and a pure delay of ``delay`` ticks as a
    Drake LeafSystem with a periodic discrete update (semi-implicit Euler, period T [s]):
    state [x (m), v (m/s), the last ``delay`` forces (N), newest first], input the force
    u (N), output x."""
    from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

    class Msd(LeafSystem):
        def __init__(self):
            super().__init__()
            self.u = self.DeclareVectorInputPort("u", 1)
            s = self.DeclareDiscreteState(2 + delay)
            self.DeclareStateOutputPort("y", s)
            self.DeclarePeriodicDiscreteUpdateEvent(T, 0.0, self._update)

        def _update(self, context, out):
            z = context.get_discrete_state_vector().CopyToVector()
            x, v, buf = z[0], z[1], z[2:]
            u = self.u.Eval(context)[0]
            u_late = buf[-1] if delay else u
            v = v + T * (u_late - c * v - k * x - k3 * x ** 3) / m
            x = x + T * v
            out.get_mutable_vector().SetFromVector(np.concatenate([[x, v], [u], buf[:-1]])
                                                   if delay else [x, v])

    del BasicVector
    builder = DiagramBuilder()
    sys_ = builder.AddSystem(Msd())
    builder.ExportInput(sys_.get_input_port(0), "u")
    builder.ExportOutput(sys_.get_output_port(0), "y")
    return builder.Build()


@pytest.mark.parametrize("scheme", ["central", "forward"])
def test_analytic_mass_spring_damper_with_delay(scheme):
    """The generic machinery (``linear_core``: a diagram's one-tick map, the fixed point by
    Newton, differences, the FRF) on a system whose linearisation is known in closed
    form: m x'' + c x' + k x + k3 x^3 = u(t - d T) stepped by semi-implicit Euler, about
    the equilibrium of a constant force u0 (k x* + k3 x*^3 = u0, stiffness k + 3 k3
    x*^2).  Its FRF x/u is z^-d e1' (zI - Ad)^-1 bd in closed form (2 x 2).  Tolerance
    1e-6 (the brief's) for central differences, whose error is O(h^2) = 1e-12 plus
    round-off eps/h ~ 1e-10; 5e-5 for forward ones, whose O(h) truncation on the cubic,
    ~3 k3 x* h / k_e = 2e-6 of the stiffness (h = 1e-6), the resonance (Q ~ 9) amplifies
    to ~2e-5 in the FRF (measured 1.05e-5 at 3.7 Hz)."""
    from hn_drake.linear_core import DiagramTick, linearize_diagram

    m, c, k, k3, T, d, u0 = 4.5, 3.0, 60.0, 400.0, 0.01, 7, 25.0
    diagram = _msd_with_delay(m, c, k, k3, T, d)
    tick = DiagramTick(diagram, diagram.get_input_port(0), [diagram.get_output_port(0)],
                       T, phase_s=0.5 * T)
    lin = linearize_diagram(tick, np.zeros(2 + d), np.array([u0]), scheme=scheme)
    x_star = np.roots([k3, 0.0, k, -u0])
    x_star = float(np.real(x_star[np.abs(x_star.imag) < 1e-12][0]))
    assert lin.residuals[-1] <= 1e-12
    assert lin.x_star[0] == pytest.approx(x_star, abs=1e-12)
    ke = k + 3 * k3 * x_star ** 2
    a11, a12 = 1 - T ** 2 * ke / m, T * (1 - T * c / m)
    a21, a22 = -T * ke / m, 1 - T * c / m
    b1, b2 = T ** 2 / m, T / m
    f = np.array([0.05, 0.5, 1.0, 2.0, 3.7, 8.0, 20.0, 49.0])
    z = np.exp(2j * np.pi * f * T)
    H_closed = z ** -d * ((z - a22) * b1 + a12 * b2) / ((z - a11) * (z - a22) - a12 * a21)
    H = lin.frf(f)[:, 0, 0]
    np.testing.assert_allclose(H, H_closed, rtol=1e-6 if scheme == "central" else 5e-5)
    # the FRF's shape is the continuous system's near resonance (a sanity check of the
    # closed form itself: the Euler model's peak within 5 % of sqrt(k_e / m))
    fg = np.linspace(0.5, 5.0, 2000)
    peak = fg[np.argmax(np.abs(lin.frf(fg)[:, 0, 0]))]
    assert peak == pytest.approx(np.sqrt(ke / m) / (2 * np.pi), rel=0.05)


def test_coloured_columns_equal_the_columns_and_a_lost_coupling_is_caught():
    from hn_drake.linear_core import (
        colour_columns,
        coloured_difference_columns,
        difference_columns,
    )

    rng = np.random.default_rng(4)
    J_true = rng.standard_normal((12, 9)) * (rng.uniform(size=(12, 9)) < 0.25)
    x0 = rng.standard_normal(9)

    def f(x):  # a smooth map with that sparsity (sin keeps the zeros exact)
        return J_true @ np.sin(x)

    nominal = f(x0)
    steps = np.full(9, 1e-7)

    def many(idx, s):
        x = x0.copy()
        x[idx] += s
        return f(x)

    full = difference_columns(lambda i, s: many(np.array([i]), np.array([s])), steps,
                              "forward", nominal)
    pattern = full != 0.0
    groups = colour_columns(pattern)
    assert len(groups) < 9 and sorted(np.concatenate(groups)) == list(range(9))
    J, ok = coloured_difference_columns(many, steps, pattern, nominal)
    assert ok
    np.testing.assert_array_equal(J, full)  # disjoint rows: bit for bit the same columns
    # a pattern that lost a coupling gives a wrong column, and the check says so
    i, j = np.argwhere(pattern)[np.argmax(np.abs(J_true[pattern]))]
    lost = pattern.copy()
    lost[i, j] = False
    J_bad, ok_bad = coloured_difference_columns(many, steps, lost, nominal)
    assert not ok_bad and J_bad[i, j] == 0.0


def test_the_pattern_keeps_a_weak_coupling_and_drops_the_difference_noise():
    """``significant_pattern``: a coupling at 1e-3 of its row stays in the pattern (so the
    colouring cannot merge it away), an entry at 1e-9 of its row (a forward difference's
    curvature, h = 1e-6) does not; the step scales each column's change."""
    from hn_drake.linear_core import PATTERN_RTOL, significant_pattern

    J = np.array([[1.0, 1e-3, 1e-9, 0.0],
                  [0.0, 2.0, 0.0, 1e-9]])
    steps = np.ones(4)
    assert PATTERN_RTOL < 1e-3
    np.testing.assert_array_equal(significant_pattern(J, steps),
                                  [[True, True, False, False], [False, True, False, False]])
    # a column stepped 1e6 times further changes its rows 1e6 times more: not noise
    big = significant_pattern(J, np.array([1.0, 1.0, 1e6, 1.0]))
    assert big[0, 2] and not big[1, 3]


def test_solving_for_every_input_column_at_once_equals_one_column_at_a_time():
    """``FrequencySolver.solve_columns`` (one factorisation a line for all right-hand
    sides) against ``solve`` per column, on both of its paths (dense LU, Hessenberg)."""
    from hn_drake.linear_core import FrequencySolver

    rng = np.random.default_rng(7)
    z = np.exp(2j * np.pi * np.array([0.3, 1.7, 6.0]) * 0.01)
    for m, dense_max in ((12, 250), (12, 4)):
        A = 0.3 * rng.standard_normal((m, m))
        R = rng.standard_normal((m, 3))
        solver = FrequencySolver(A, dense_max=dense_max)
        W = solver.solve_columns(z, R)
        for k in range(3):
            col = solver.solve(z, np.broadcast_to(R[:, k], (len(z), m)))
            np.testing.assert_allclose(W[:, :, k], col, rtol=1e-12, atol=1e-12)
        # and the true inverse: (z I - A) W = R
        for i, zi in enumerate(z):
            np.testing.assert_allclose((zi * np.eye(m) - A) @ W[i], R, atol=1e-10)


def test_inputs_coloured_with_the_states_give_the_uncoloured_loop():
    """A warm linearisation colours the two input directions' Taylor columns together
    with the state columns (the lateral and the fore-aft inputs move different rows):
    fewer ticks, and the FRFs of both axes equal those of every column on its own to
    1e-6 relative (measured 1e-8 for ``muscle``: the pattern drops entries below 1e-6 of
    their row, the forward differences' own error)."""
    import hn_drake.linear_fast as LF
    from hn_drake.linear import MAX_FREQ_HZ

    sc = Scenario.lateral(config="muscle", duration=2 * SPEC.period_s, spec=SPEC)
    dirs = {"y": input_direction("y"), "x": input_direction("x")}
    LF._CHORDS.clear()
    linearize(sc, dirs, settle_s=1.0)  # the pattern of this layout and these columns
    runs = {}
    for colour in (False, True):
        probe = LoopProbe(sc, ["x", "y"])
        runs[colour] = LF.linearize_fast(probe, dirs, 1.0, "forward", MAX_FREQ_HZ,
                                         colour=colour)
        runs[colour].scenario = sc
        runs[colour].ticks = probe.ticks_run
    plain, coloured = runs[False], runs[True]
    # "K colours for M columns, checked": M counts the states' and both inputs' columns
    text = coloured.info["colouring"]
    assert text.endswith("checked"), text
    n_colours, n_cols = int(text.split()[0]), int(text.split(" for ")[1].split()[0])
    n_inputs = 2 * (coloured.info["input_basis_order"] + 1)
    assert n_cols > n_inputs and n_colours < n_cols - n_inputs
    assert coloured.ticks < plain.ticks - 20  # the inputs' 2 x 14 columns mostly merged
    lines = SPEC.lines_hz()
    for sig, axis in (("roll_per_y", "y"), ("head_vy/t1_vy", "y"), ("pitch_per_x", "x"),
                      ("head_vx/t1_vx", "x")):
        np.testing.assert_allclose(linear_frf(coloured, sig, lines, axis),
                                   linear_frf(plain, sig, lines, axis), rtol=1e-6,
                                   err_msg=sig)


def test_a_reused_chord_takes_more_steps_before_it_is_recomputed(monkeypatch):
    """A warm candidate's reused Newton chord converges linearly where the loop has slow
    modes (``muscle_uneck_his``): it may take up to REUSED_CHORD_ITER steps (a tick each)
    before a new chord (its own differences and the plan's Krylov subspace) is made; with
    fewer allowed the chord is recomputed, coloured, and the loop is the same (FRFs to
    1e-4 relative: measured 5e-6; this loop's linearisation is reproducible between
    starts only to that order, README, against 1e-9 for ``muscle``)."""
    import hn_drake.linear_fast as LF

    def lateral(**kw):
        return Scenario.lateral(config="muscle_uneck_his", duration=2 * SPEC.period_s,
                                spec=SPEC, **kw)

    lines = SPEC.lines_hz()
    out, default = {}, LF.REUSED_CHORD_ITER
    for n_iter in (default, 3):
        monkeypatch.setattr(LF, "REUSED_CHORD_ITER", n_iter)
        LF._CHORDS.clear()
        linearize(lateral(), settle_s=1.0)
        out[n_iter] = linearize(lateral(tunables={"ty1": 78.92 * 1.3}), settle_s=1.0)
        assert "warm" in out[n_iter].info["start"]
    many, few = out[default], out[3]
    assert many.info["chord"] == "reused" and len(many.info["newton_residuals"]) > 3
    assert few.info["chord"] == "reused, then the state it stalled at"
    assert few.info["ticks_run"] > many.info["ticks_run"]
    for sig in ("roll_per_y", "head_vy/t1_vy"):
        np.testing.assert_allclose(linear_frf(many, sig, lines), linear_frf(few, sig, lines),
                                   rtol=1e-4, err_msg=sig)
