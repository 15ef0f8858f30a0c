"""Optimisation-based ILC (SPEC §1 eqs. 8–9): hand-computed steps, guards, range rules, descent on a plant."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.gradient import (
    cost_per_time,
    gradient_step,
    gradient_step_info,
    inside_range,
    outside_range,
    per_sample_rule,
)
from ilcframe.learning.qfilter import ZeroPhaseLowPass

# A hand case, N = 4, trial k = 2 (so tau_{k-1} = tau_1, J_{k-1} = J_1):
TAU_1 = np.array([1.0, 2.0, -2.0, 4.0])
TAU_K = np.array([1.5, 2.0, -1.0, 3.0])
J_1 = np.array([2.0, 1.0, 4.0, 0.5])
J_K = np.array([1.0, 1.5, 3.0, 0.5])
# DJ   = (J_k - J_1) / |J_1|        = [-0.5, 0.5, -0.25, 0]
# Dtau = (tau_k - tau_1) / |tau_1|  = [0.5, 0, 0.5, -0.25]      (t = 2: |-2| = 2, so +1 / 2)
# secant valid where Dtau != 0: [T, F, T, T]; q = DJ / Dtau = [-1, -, -0.5, 0]
# eps_J = 0.1 -> active = valid and |DJ| > 0.1 = [T, F, T, F]


def test_hand_computed_step_without_smoothing():
    # kLT = 0.2: step = 0.2 q = [-0.2, 0, -0.1, 0] on the active samples; tau_next = tau_k - step
    #   = [1.7, 2.0, -0.9, 3.0]. At t = 2 tau_1 < 0: the true slope dJ/dtau = -1 / 1 < 0, so descent must
    #   raise tau (-1 -> -0.9); dividing by the signed tau_1 (the paper's literal formula) would lower it.
    info = gradient_step_info(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.2, 0.1, smoothing="none")
    np.testing.assert_allclose(info.dJ, [-0.5, 0.5, -0.25, 0.0], atol=1e-15)
    np.testing.assert_allclose(info.dtau, [0.5, 0.0, 0.5, -0.25], atol=1e-15)
    np.testing.assert_array_equal(info.active, [True, False, True, False])
    np.testing.assert_allclose(info.tau_next, [1.7, 2.0, -0.9, 3.0], rtol=0, atol=1e-15)


def test_hand_computed_step_with_trapezoidal_smoothing():
    # weights (1/4, 1/2, 1/4), invalid / missing neighbours dropped and the rest renormalised:
    #   g(0) = (0.5 * -1 + 0.25 * [t=1 invalid]) / 0.5 = -1
    #   g(2) = (0.5 * -0.5 + 0.25 * 0 (t=3)) / (0.5 + 0.25) = -1/3       (t = 1 invalid)
    # step = 0.2 g on the active samples -> tau_next = [1.5 + 0.2, 2, -1 + 0.2/3, 3]
    out = gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.2, 0.1)
    np.testing.assert_allclose(out, [1.7, 2.0, -1.0 + 0.2 / 3.0, 3.0], rtol=0, atol=1e-15)


def test_zero_denominators_are_guarded():
    # J_1(1) = 0: floor rel_floor * max|J_1| = 1e-6 * 4 -> DJ(1) = (1.5 - 0) / 4e-6 = 375000 (finite);
    # tau_1 = 0 everywhere -> no normalisation (denominator 1): Dtau = tau_k - tau_km1
    J1 = np.array([2.0, 0.0, 4.0, 0.5])
    tau1 = np.zeros(4)
    tau_k = np.array([0.5, 0.5, 0.5, 0.5])
    info = gradient_step_info(tau_k, tau1, tau1, J_K, J1, J1, 0.1, 0.0, smoothing="none")
    assert info.dJ[1] == pytest.approx(1.5 / 4e-6)
    np.testing.assert_allclose(info.dtau, 0.5)
    assert np.all(np.isfinite(info.tau_next))


def test_range_rules_hand_computed():
    tau_k = np.zeros(3)
    cand = np.array([-2.0, 0.5, 2.0])
    np.testing.assert_array_equal(inside_range(-1.0, 1.0)(tau_k, cand), [0.0, 0.5, 0.0])
    np.testing.assert_array_equal(outside_range(-1.0, 1.0)(tau_k, cand), [-2.0, 0.0, 2.0])
    # mask [T, F, F], range [-1, 3], candidate [0.5, 5, 2]:
    #   t0 quasi-static, 0.5 inside -> 0.5; t1 dynamic, 5 outside -> 5; t2 dynamic, 2 inside -> keep 0
    rule = per_sample_rule(np.array([True, False, False]), np.full(3, -1.0), np.full(3, 3.0))
    np.testing.assert_array_equal(rule(tau_k, np.array([0.5, 5.0, 2.0])), [0.5, 5.0, 0.0])
    # bounds are inclusive: landing exactly on tau_max is inside
    np.testing.assert_array_equal(inside_range(-1.0, 1.0)(tau_k[:1], np.array([1.0])), [1.0])
    with pytest.raises(LearningInputError, match="must match"):
        inside_range(-1.0, 1.0)(tau_k, np.array([1.0]))
    with pytest.raises(LearningInputError, match="lo > hi at index"):
        inside_range(np.array([0.0, 2.0]), np.array([1.0, 1.0]))
    with pytest.raises(LearningInputError, match="boolean"):
        per_sample_rule(np.array([1, 0, 1]), -1.0, 1.0)


def test_range_rule_in_the_update_and_its_report():
    # without a rule: tau_next = [1.7, 2, -0.9, 3] (first test);
    # range [-1, 1.6] keeps tau_k at t = 0 (1.7 > 1.6)
    info = gradient_step_info(
        TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.2, 0.1, range_rule=inside_range(-1.0, 1.6), smoothing="none"
    )
    np.testing.assert_allclose(info.tau_next, [1.5, 2.0, -0.9, 3.0], atol=1e-15)
    np.testing.assert_array_equal(info.kept_by_range, [True, False, False, False])


def test_cost_per_time_hand_computed():
    # e_O rows: e(0) = [1, 0, 0], e(1) = [0, 2, 0], e(2) = [0, 0, 1]; W = diag(1, 2, 4)
    # J(0) = 1/2 e(1)^T W e(1) = 1/2 * 2 * 4 = 4; J(1) = 1/2 * 4 * 1 = 2;
    # J(2): hold -> e(2) again = 2, zero -> 0
    e = np.eye(3) * np.array([1.0, 2.0, 1.0])
    W = np.diag([1.0, 2.0, 4.0])
    np.testing.assert_allclose(cost_per_time(e, W), [4.0, 2.0, 2.0], atol=1e-15)
    np.testing.assert_allclose(cost_per_time(e, W, pad="zero"), [4.0, 2.0, 0.0], atol=1e-15)
    # full W = [[2, 1, 0], [1, 2, 0], [0, 0, 1]], e(1) = [1, 1, 0]: 1/2 (2 + 1 + 1 + 2) = 3
    Wf = np.array([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 1.0]])
    assert cost_per_time(np.array([[0.0, 0, 0], [1, 1, 0]]), Wf)[0] == pytest.approx(3.0)
    with pytest.raises(LearningInputError, match="positive definite"):
        cost_per_time(e, np.diag([1.0, 0.0, 1.0]))


def test_parameter_checks():
    with pytest.raises(LearningInputError, match="kLT"):
        gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, -0.1, 0.1)
    with pytest.raises(LearningInputError, match="eps_J"):
        gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.1, -1.0)
    with pytest.raises(LearningInputError, match="smoothing"):
        gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.1, 0.1, smoothing="simpson")
    with pytest.raises(LearningInputError, match="J_km1"):
        gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1[:3], J_1, 0.1, 0.1)


taus = st.integers(2, 40).flatmap(
    lambda n: st.tuples(
        *(arrays(np.float64, (n,), elements=st.floats(-5, 5, allow_subnormal=False)) for _ in range(3))
    )
)


@settings(max_examples=40, deadline=None)
@given(taus, arrays(np.float64, (3,), elements=st.floats(0.01, 10)))
def test_properties_no_change_without_information_and_shapes(tt, jscale):
    tau_k, tau_km1, tau_1 = tt
    n = tau_k.size
    J1 = np.full(n, jscale[0])
    Jk = np.full(n, jscale[1])
    # equal costs -> |DJ| = 0 <= eps_J everywhere -> tau_k unchanged
    np.testing.assert_array_equal(gradient_step(tau_k, tau_km1, tau_1, Jk, Jk, J1, 0.3, 0.0), tau_k)
    # equal torques -> Dtau = 0 -> no secant -> unchanged
    np.testing.assert_array_equal(gradient_step(tau_k, tau_k, tau_1, Jk, J1, J1, 0.3, 0.0), tau_k)
    # shapes: (N,) stays (N,); (N, 2) with a shared J (N,) stays (N, 2) and channels are independent
    two = np.column_stack([tau_k, tau_k])
    out2 = gradient_step(
        two, np.column_stack([tau_km1, tau_km1]), np.column_stack([tau_1, tau_1]), Jk, J1, J1, 0.3, 0
    )
    out1 = gradient_step(tau_k, tau_km1, tau_1, Jk, J1, J1, 0.3, 0.0)
    assert out1.shape == (n,) and out2.shape == (n, 2)
    np.testing.assert_allclose(out2[:, 0], out1, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out2[:, 1], out1, rtol=1e-13, atol=1e-13)


def _campaign(tau_star, a, tau_1, tau_2, kLT, qfilter, n_trials=15, rng=None):
    """Static per-time plant J(t) = 1/2 a(t) (tau(t) - tau*(t))^2 (+ optional measurement noise)."""

    def cost(tau):
        j = 0.5 * a * (tau - tau_star) ** 2
        return j if rng is None else j * (1 + 0.01 * rng.standard_normal(j.shape))

    taus = [tau_1, tau_2]
    costs = [cost(tau_1), cost(tau_2)]
    for _ in range(n_trials - 2):
        tau_next = gradient_step(
            taus[-1], taus[-2], taus[0], costs[-1], costs[-2], costs[0], kLT, 1e-9, qfilter
        )
        taus.append(tau_next)
        costs.append(cost(tau_next))
    return np.array([c.sum() for c in costs]), taus


def test_descends_on_a_per_time_quadratic_plant():
    # J(t) = 1/2 a(t) (tau - tau*(t))^2 with smooth a, tau*: the secant step is
    #   kLT * a ((tau_k + tau_{k-1})/2 - tau*) |tau_1| / J_1, a damped secant iteration; with
    #   tau_1 = tau* + 0.5, |tau_1| ~ 1..2 and kLT = 0.05 its gain 2 kLT |tau_1| / (tau_1 - tau*)^2 lies in
    #   (0.4, 0.8): the summed cost must fall by > 1e3 over 15 trials (no model of the plant used by the law).
    n = 200
    t = np.linspace(0.0, 2.0, n)
    tau_star = 1.0 + 0.3 * np.sin(2 * np.pi * t / 2.0)
    a = 1.0 + 0.5 * np.cos(np.pi * t)
    tau_1 = tau_star + 0.5
    tau_2 = tau_star + 0.3
    total, _ = _campaign(tau_star, a, tau_1, tau_2, 0.05, None)
    assert total[-1] < 1e-3 * total[0]
    # with the zero-phase Q-filter (4 Hz at 100 Hz; tau* is a 0.5 Hz signal) it still converges
    q = ZeroPhaseLowPass(order=2, cutoff_hz=4.0, fs_hz=100.0)
    total_q, _ = _campaign(tau_star, a, tau_1, tau_2, 0.05, q)
    assert total_q[-1] < 1e-3 * total_q[0]
    # and with 1 % multiplicative noise on J the filtered torque still ends close to tau* (within 0.05 N m)
    _, taus_n = _campaign(tau_star, a, tau_1, tau_2, 0.05, q, rng=np.random.default_rng(4))
    assert np.abs(taus_n[-1] - tau_star).max() < 0.05


def test_custom_range_rule_hook_sees_caller_shapes():
    seen = []

    def rule(tau_k, candidate):
        seen.append((tau_k.shape, candidate.shape))
        return np.minimum(candidate, 1.6)  # a saturating rule instead of "keep tau_k"

    out = gradient_step(TAU_K, TAU_1, TAU_1, J_K, J_1, J_1, 0.2, 0.1, range_rule=rule, smoothing="none")
    assert seen == [((4,), (4,))]
    np.testing.assert_allclose(out, [1.6, 1.6, -0.9, 1.6], atol=1e-15)
