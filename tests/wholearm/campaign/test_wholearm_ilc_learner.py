"""The combined whole-arm learner against the equations it implements (SPEC §1 eqs. 7-9), on synthetic records.

References: eq. 7 and eq. 9 written out by hand in numpy (independent of ilcframe.learning), an analytic quadratic
cost whose minimiser is known, and the range rules' definitions.
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import dynamic_window
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcframe.errors import PlanMismatchError
from ilcframe.signals import TrialRecord
from ilcframe.wholearm.campaign.config import LowPassConfig, WholeArmLearnerConfig
from ilcframe.wholearm.campaign.learner import OBJECT_ERROR, VELOCITY_ERROR, WholeArmLearner
from ilcframe.wholearm.mechanics.modes import ManipulationMode

NO_Q = LowPassConfig(cutoff_hz=None)


def cfg(**kw) -> WholeArmLearnerConfig:
    base = dict(kLP=0.5, kLD=1.0, kLT=0.13, eps_J=0.0, torque_q_filter=NO_Q, smoothing="none", rel_floor=1e-6)
    base.update(kw)
    return WholeArmLearnerConfig(**base)


def record(ref, e_V, e_O) -> TrialRecord:
    return TrialRecord(t=ref.t, signals={VELOCITY_ERROR: e_V, OBJECT_ERROR: e_O}, metrics={})


def quadratic_record(ref, tau, tau_star, a=0.01):
    """A plant whose object x error one sample after tau(t) is a (tau(t) - tau*(t)): J(t) = a^2 (tau - tau*)^2 / 2."""
    e_O = np.zeros((ref.n, 3))
    e_O[1:, 0] = a * (tau[:-1] - tau_star[:-1])
    e_O[0, 0] = e_O[1, 0]
    return record(ref, np.zeros(ref.n), e_O)


def test_velocity_update_is_eq7_per_role_segment(make_reference):
    # eq. 7 by hand, with the error after each segment's last sample held (a role switch at sample 30)
    ref = make_reference(n=60, switch_at=30)
    lrn = WholeArmLearner(cfg(), ref, 7.0)
    rng = np.random.default_rng(1)
    tau, e = rng.normal(size=60), rng.normal(size=60)
    want = np.empty(60)
    for a, b in ((0, 30), (30, 60)):
        seg = e[a:b]
        nxt = np.r_[seg[1:], seg[-1]]
        want[a:b] = tau[a:b] + 0.5 * nxt + 1.0 * (nxt - seg)
    np.testing.assert_allclose(lrn.velocity_update(tau, e), want, rtol=0, atol=1e-14)


def test_velocity_q_filter_runs_per_segment(make_reference):
    # a zero-phase low-pass keeps a constant signal; per segment, a step at the switch is not smeared across it
    ref = make_reference(n=200, switch_at=100)
    lrn = WholeArmLearner(cfg(kLP=0.0, kLD=0.0, velocity_q_filter=LowPassConfig(cutoff_hz=5.0)), ref, 7.0)
    tau = np.r_[np.full(100, 1.0), np.full(100, -1.0)]
    np.testing.assert_allclose(lrn.velocity_update(tau, np.zeros(200)), tau, atol=1e-9)


def test_first_two_trials_use_the_planned_torques(make_reference):
    ref = make_reference(tau1=0.5, tau2=0.3)
    lrn = WholeArmLearner(cfg(), ref, 7.0)
    m0 = lrn.initial()
    assert np.all(m0["tau_V"] == 0) and np.all(m0["tau_T"] == 0.5)
    rec = quadratic_record(ref, m0["tau_T"], np.full(ref.n, 0.7))
    m1 = lrn.update(m0, rec, 1)
    assert np.all(m1["tau_T"] == 0.3) and m1["n_updates"][0] == 1
    np.testing.assert_array_equal(m1["tau_T_first"], m0["tau_T"])
    np.testing.assert_array_equal(m1["J_first"], lrn.cost(rec.signals[OBJECT_ERROR]))


def test_first_gradient_step_matches_eq9_by_hand(make_reference):
    # eq. 9 with the paper's normalisation, no smoothing and no Q: tau_3 = tau_2 - kLT (DJ / Dtau)
    ref = make_reference(tau1=0.2, tau2=0.3, switch_at=None)
    lrn = WholeArmLearner(cfg(), ref, 7.0)
    star = np.full(ref.n, 0.7)
    m = lrn.initial()
    Js = []
    for k in (1, 2):
        rec = quadratic_record(ref, m["tau_T"], star)
        Js.append(lrn.cost(rec.signals[OBJECT_ERROR]))
        m = lrn.update(m, rec, k)
    dJ = (Js[1] - Js[0]) / Js[0]
    dtau = (0.3 - 0.2) / 0.2
    np.testing.assert_allclose(m["tau_T"], 0.3 - 0.13 * dJ / dtau, rtol=1e-12)


def test_gradient_law_converges_on_a_quadratic(make_reference):
    # J = a^2 (tau - 0.7)^2 / 2 at every t; the normalised secant descent contracts when |tau_1 - tau*| is large
    # against sqrt(kLT tau_1) (here 0.5 vs 0.16): after 20 trials within 5 % of the initial distance.
    ref = make_reference(tau1=0.2, tau2=0.3, switch_at=None)
    lrn = WholeArmLearner(cfg(smoothing="trapezoidal", torque_q_filter=LowPassConfig(cutoff_hz=5.0)), ref, 7.0)
    star = np.full(ref.n, 0.7)
    m = lrn.initial()
    for k in range(1, 21):
        m = lrn.update(m, quadratic_record(ref, m["tau_T"], star), k)
    assert np.max(np.abs(m["tau_T"][:-1] - 0.7)) < 0.05 * 0.5


def test_range_rules_keep_the_torque(make_reference):
    n = 40
    mode = np.zeros(n, dtype=int)
    mode[20:] = ManipulationMode.DYNAMIC
    lo, hi = np.zeros(n), np.full(n, 1.0)
    lo[10:12] = np.nan  # no planned range there: never updated
    ref = make_reference(
        n=n,
        switch_at=None,
        mode=mode,
        lo=lo,
        hi=hi,
        tau1=np.r_[np.full(20, 0.5), np.full(20, 1.5)],
        tau2=np.r_[np.full(20, 0.6), np.full(20, 1.6)],
    )
    lrn = WholeArmLearner(cfg(kLT=5.0), ref, 7.0)
    tau_k, tau_km1, tau_1 = ref.tau_T_second, ref.tau_T_first, ref.tau_T_first
    J1 = np.ones(n)
    # cost rises with tau everywhere: the step lowers tau, by far more than the quasi-static range allows below 0.6
    out = lrn.torque_update(tau_k, tau_km1, tau_1, 2 * J1, J1, J1)
    qs = np.arange(n) < 20
    assert np.all((out[qs] >= 0) & (out[qs] <= 1) | (out[qs] == tau_k[qs]))
    assert np.all(out[10:12] == tau_k[10:12])
    assert np.all((out[~qs] > 1) | (out[~qs] < 0) | (out[~qs] == tau_k[~qs]))
    # a big step takes the dynamic samples' torque into (or through) the range: kept unless it lands outside
    lrn_small = WholeArmLearner(cfg(kLT=0.01), ref, 7.0)
    small = lrn_small.torque_update(tau_k, tau_km1, tau_1, 2 * J1, J1, J1)
    assert np.all(small[~qs] < tau_k[~qs]) and np.all(small[~qs] > 1)


def test_motor_limit_is_never_exceeded(make_reference):
    mode = np.full(30, ManipulationMode.DYNAMIC, dtype=int)
    ref = make_reference(n=30, switch_at=None, mode=mode, tau1=6.8, tau2=6.9)
    lrn = WholeArmLearner(cfg(kLT=1.0), ref, 7.0)
    J1 = np.ones(30)
    out = lrn.torque_update(ref.tau_T_second, ref.tau_T_first, ref.tau_T_first, 0.5 * J1, J1, J1)
    assert np.all(out == ref.tau_T_second)  # the descent step would go above 7 N m


def test_caging_parts_do_not_learn_unless_asked(make_reference):
    mode = np.full(30, ManipulationMode.CAGING, dtype=int)
    ref = make_reference(n=30, switch_at=None, mode=mode, lo=np.full(30, 1.0), hi=np.full(30, 2.0), tau1=0.5, tau2=0.4)
    J1 = np.ones(30)
    args = (ref.tau_T_second, ref.tau_T_first, ref.tau_T_first, 2 * J1, J1, J1)
    assert np.all(WholeArmLearner(cfg(), ref, 7.0).torque_update(*args) == 0.4)
    moved = WholeArmLearner(cfg(learn_caging=True, kLT=0.01), ref, 7.0).torque_update(*args)
    # the cost doubled as tau went 0.5 -> 0.4: the secant step climbs back, 0.4 - 0.01 (1 / 1) / (-0.1 / 0.5)
    np.testing.assert_allclose(moved, 0.45, rtol=1e-12)


def test_constant_window_learns_one_number(make_reference):
    # window 20..39: quasi-static lead 20..29 then dynamic 30..39; the constant is a scalar secant on window costs
    n = 60
    mode, const = dynamic_window(n, slice(30, 40), slice(20, 40))
    lo, hi = np.zeros(n), np.ones(n)
    lo[30:40], hi[30:40] = -1.0, 0.2  # dynamic part: the torque must stay above 0.2
    tau1 = np.full(n, 0.5)
    tau2 = np.full(n, 0.5)
    tau2[20:40] = 0.6
    ref = make_reference(n=n, switch_at=None, mode=mode, constant=const, lo=lo, hi=hi, tau1=tau1, tau2=tau2)
    lrn = WholeArmLearner(cfg(dynamic_cost_lag_s=0.05), ref, 7.0)
    rng = np.random.default_rng(3)
    J1, J2 = rng.uniform(1, 2, n), rng.uniform(1, 2, n)
    out = lrn.torque_update(tau2, tau1, tau1, J2, J1, J1)
    w = slice(20, 45)  # window plus the 5-sample lag
    c = 0.6 - 0.13 * ((J2[w].mean() - J1[w].mean()) / J1[w].mean()) / ((0.6 - 0.5) / 0.5)
    expect = c if (0 <= c <= 1 and c > 0.2) else 0.6
    np.testing.assert_allclose(out[20:40], expect, rtol=1e-12)
    assert np.ptp(out[20:40]) == 0


def _lead_and_push(make_reference, push_lo, push_hi):
    """Lead 20..29 (quasi-static, range [0, 0.8]) and push 30..39 (dynamic, range as given) at 0.5 / 0.6 N m."""
    n = 60
    mode, const = dynamic_window(n, slice(30, 40), slice(20, 40))
    lo, hi = np.zeros(n), np.ones(n)
    hi[20:30] = 0.8
    lo[30:40], hi[30:40] = push_lo, push_hi
    tau1, tau2 = np.full(n, 0.5), np.full(n, 0.5)
    tau2[20:40] = 0.6
    return make_reference(n=n, switch_at=None, mode=mode, constant=const, lo=lo, hi=hi, tau1=tau1, tau2=tau2)


@pytest.mark.parametrize("push_constant", ["merged", "split"])
def test_split_push_constant_learns_the_push_apart_from_its_lead(make_reference, push_constant):
    # the cost halved as the constant went 0.5 -> 0.6: the secant asks for 0.6 + 0.13 (0.5 / 1) / (0.1 / 0.5) = 0.925
    push_lo = np.r_[np.full(3, np.nan), np.full(3, -1.0), np.zeros(4)]  # in flight; below the push; around it
    push_hi = np.r_[np.full(3, np.nan), np.full(3, 0.2), np.ones(4)]
    ref = _lead_and_push(make_reference, push_lo, push_hi)
    lrn = WholeArmLearner(cfg(dynamic_cost_lag_s=0.05, push_constant=push_constant), ref, 7.0)
    J1, J2 = np.ones(ref.n), np.full(ref.n, 0.5)
    out = lrn.torque_update(ref.tau_T_second, ref.tau_T_first, ref.tau_T_first, J2, J1, J1)
    assert np.all(out[20:30] == 0.6)  # the lead: 0.925 leaves its quasi-static range [0, 0.8]
    if push_constant == "merged":  # one constant: the lead's refusal (and the NaN samples) freeze the push too
        assert np.all(out[30:40] == 0.6)
    else:  # bound only at 33..35, where the plan's 0.5 lies outside the range and 0.925 does too
        np.testing.assert_allclose(out[30:40], 0.925, rtol=1e-12)


def test_split_push_constant_is_refused_where_it_enters_a_binding_range(make_reference):
    push_lo = np.r_[np.full(3, np.nan), np.full(3, 0.9), np.zeros(4)]  # 33..35: the plan's 0.5 outside, 0.925 in
    push_hi = np.r_[np.full(3, np.nan), np.full(3, 1.0), np.ones(4)]
    ref = _lead_and_push(make_reference, push_lo, push_hi)
    lrn = WholeArmLearner(cfg(dynamic_cost_lag_s=0.05, push_constant="split"), ref, 7.0)
    J1, J2 = np.ones(ref.n), np.full(ref.n, 0.5)
    out = lrn.torque_update(ref.tau_T_second, ref.tau_T_first, ref.tau_T_first, J2, J1, J1)
    assert np.all(out[30:40] == 0.6)


def test_push_constant_must_be_known():
    from ilcframe.errors import ConfigError

    with pytest.raises(ConfigError, match="push_constant"):
        cfg(push_constant="apart")


def test_update_is_pure_and_checks_the_reference(make_reference):
    ref = make_reference()
    lrn = WholeArmLearner(cfg(), ref, 7.0)
    m = lrn.initial()
    rec = quadratic_record(ref, m["tau_T"], np.full(ref.n, 0.7))
    m1 = lrn.update(m, rec, 1)
    snapshot = {k: v.copy() for k, v in m1.items()}
    a, b = lrn.update(m1, rec, 2), lrn.update(m1, rec, 2)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert all(np.array_equal(m1[k], snapshot[k]) for k in m1)
    other = WholeArmLearner(cfg(), make_reference(tau1=0.45), 7.0)
    with pytest.raises(PlanMismatchError, match="reference_digest"):
        other.update(m1, rec, 2)


def test_secant_memory_last_distinct_revives_a_refused_sample(make_reference):
    ref = make_reference(n=20, switch_at=None)
    J1 = np.ones(20)
    m = {**WholeArmLearner(cfg(), ref, 7.0).initial(), "n_updates": np.array([2.0])}
    m.update(tau_T=np.full(20, 0.3), tau_T_prev=np.full(20, 0.5), tau_T_first=np.full(20, 0.5), J_prev=J1, J_first=J1)
    rec = record(ref, np.zeros(20), np.zeros((20, 3)))
    for mem_kind, moved in (("last_two", True), ("last_distinct", False)):
        lrn = WholeArmLearner(cfg(secant_memory=mem_kind, kLT=50.0), ref, 7.0)
        nxt = lrn.update(m, rec, 3)  # zero cost now: a huge step leaves the range, so tau stays 0.3
        assert np.all(nxt["tau_T"] == 0.3)
        # last_two forgets the older point (Dtau = 0 next time); last_distinct keeps 0.5 to learn from
        assert np.all(nxt["tau_T_prev"] == (0.3 if moved else 0.5))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kLT=st.floats(0.01, 2.0))
def test_range_invariant_holds_for_any_costs(make_reference, seed, kLT):
    # whatever the costs, quasi-static torques that start inside the range stay inside it, dynamic ones outside
    rng = np.random.default_rng(seed)
    n = 50
    mode = np.where(np.arange(n) < 25, 0, ManipulationMode.DYNAMIC)
    lo, hi = rng.uniform(-1, 0, n), rng.uniform(0.5, 1.5, n)
    t1 = np.where(mode == 0, rng.uniform(lo, hi), hi + rng.uniform(0.1, 1, n))
    t2 = np.where(mode == 0, rng.uniform(lo, hi), hi + rng.uniform(0.1, 1, n))
    ref = make_reference(n=n, switch_at=None, mode=mode, lo=lo, hi=hi, tau1=t1, tau2=t2)
    lrn = WholeArmLearner(cfg(kLT=kLT, torque_q_filter=LowPassConfig(cutoff_hz=8.0), smoothing="trapezoidal"), ref, 7.0)
    out = lrn.torque_update(t2, t1, t1, rng.uniform(0, 2, n), rng.uniform(0, 2, n), rng.uniform(0.1, 2, n))
    qs = mode == 0
    assert np.all((out[qs] >= lo[qs]) & (out[qs] <= hi[qs]))
    assert np.all((out[~qs] > hi[~qs]) | (out[~qs] < lo[~qs]))
    assert np.all(np.abs(out) <= 7.0)


def test_cost_horizon_is_the_forward_mean_of_eq8():
    # J_H(t) = mean of eq. 8's J over [t, t + H) (truncated at the end), against a plain loop; H = 0 is eq. 8
    from ilcframe.learning.gradient import cost_per_time
    from ilcframe.wholearm.campaign.learner import forward_mean

    rng = np.random.default_rng(7)
    x = rng.uniform(0, 1, 23)
    naive = np.array([x[t : t + 5].mean() for t in range(23)])
    np.testing.assert_allclose(forward_mean(x, 5), naive, rtol=1e-14)
    e_O = rng.normal(size=(23, 3)) * 1e-3
    J = cost_per_time(e_O, np.eye(3))
    np.testing.assert_allclose(forward_mean(J, 1), J, rtol=1e-9)  # a one-sample horizon is eq. 8 itself


def test_cost_horizon_in_the_learner(make_reference):
    from ilcframe.learning.gradient import cost_per_time
    from ilcframe.wholearm.campaign.learner import forward_mean

    ref = make_reference(n=40)
    e_O = np.random.default_rng(2).normal(size=(40, 3)) * 1e-3
    W = np.diag([1.0, 1.0, 2.5e-3])
    lrn = WholeArmLearner(cfg(cost_horizon_s=0.1), ref, 7.0)  # 10 samples
    np.testing.assert_allclose(lrn.cost(e_O), forward_mean(cost_per_time(e_O, W), 10), rtol=1e-14)
    np.testing.assert_allclose(WholeArmLearner(cfg(), ref, 7.0).cost(e_O), cost_per_time(e_O, W), rtol=1e-14)


def test_trust_region_clips_the_step(make_reference):
    # the hand-computed eq.-9 step of the quadratic test is ~0.13 * 0.9 / 0.5 ~ 0.2 N m; max_step = 0.01 clips it
    ref = make_reference(tau1=0.2, tau2=0.3, switch_at=None)
    star = np.full(ref.n, 0.7)
    for max_step, bound in ((None, 0.05), (0.01, 0.01)):
        lrn = WholeArmLearner(cfg(max_step_Nm=max_step), ref, 7.0)
        m = lrn.initial()
        for k in (1, 2):
            m = lrn.update(m, quadratic_record(ref, m["tau_T"], star), k)
        step = np.abs(m["tau_T"] - 0.3)
        if max_step is None:
            assert np.max(step) > bound
        else:
            np.testing.assert_allclose(step[:-1], bound, rtol=1e-12)


def test_a_point_range_crossed_by_round_off_is_the_point_and_a_real_crossing_is_refused(make_reference):
    lo, hi = np.zeros(60), np.ones(60)
    lo[10], hi[10] = 0.5 + 1.8e-15, 0.5  # what the LP returns for a single-point range (the roll plan, 4.33 s)
    ref = make_reference(lo=lo, hi=hi)
    assert ref.tau_lo[10] == ref.tau_hi[10] == pytest.approx(0.5, abs=1e-15)
    lo[10] = 0.5 + 1e-6
    with pytest.raises(PlanMismatchError, match=r"tau_lo > tau_hi at t = 0\.100 s"):
        make_reference(lo=lo, hi=hi)
