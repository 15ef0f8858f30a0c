"""Phase 2 timing and the manipulation-mode rules (SPEC §1 "Manipulation modes"), on the fixture plans and on
hand-made samples whose expected torques follow from the documented formulas (exact up to 1e-12)."""

from __future__ import annotations

import dataclasses
import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from ilcframe.errors import InfeasiblePlanError
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.planning.config import ReferenceConfig
from ilcframe.wholearm.planning.dynamic import SimAction, SimMotion
from ilcframe.wholearm.planning.manipulation_modes import assign_modes
from ilcframe.wholearm.planning.planner import mechanics_for, search
from ilcframe.wholearm.planning.references import Piece, Samples, schedule
from ilcframe.wholearm.planning.sequence import build_sequence


@pytest.fixture(scope="module")
def asym_sequence(setups, make_planner):
    s = setups["asym_hexagon"]
    cfg = make_planner(0)
    return build_sequence(search(s, cfg, mechanics_for(s, cfg)).path(), s.V0)


def test_schedule_fills_the_grid_with_holds_after_swaps(asym_sequence):
    cfg = ReferenceConfig()
    pieces = schedule(asym_sequence, 6.01, 0.01, cfg)
    assert pieces[0].i0 == 0 and sum(p.n for p in pieces) == 601
    assert all(a.i0 + a.n == b.i0 for a, b in itertools.pairwise(pieces))
    kinds = [p.kind for p in pieces]
    assert kinds[0] == "hold" and kinds[-1] == "hold" and pieces[-1].n == 20
    for r, run in enumerate(asym_sequence.runs):
        if run.swap:
            i = next(k for k, p in enumerate(pieces) if p.run == r)
            assert pieces[i].kind == "hold" and pieces[i].n == 25
    qs = [p.n for p in pieces if p.kind == "quasi-static"]
    assert min(qs) >= 30


def test_schedule_refuses_a_too_short_task(asym_sequence):
    with pytest.raises(InfeasiblePlanError, match="needs at least"):
        schedule(asym_sequence, 0.5, 0.01, ReferenceConfig())


def _samples(n, lo, hi, sign, kinds, V):
    t = np.arange(n) * 0.01
    return Samples(
        t=t,
        q=np.zeros((n, 5)),
        qdot=np.zeros((n, 5)),
        V=np.asarray(V),
        theta_v=np.zeros(n),
        thetadot_v=np.zeros(n),
        edge=np.zeros(n, dtype=int),
        kind=np.asarray(kinds, dtype=object),
        tau_range=np.c_[lo, hi],
        push_sign=np.asarray(sign, dtype=float),
        subgoal_time=np.zeros(2),
        pieces=(),
    )


def test_quasi_static_line_and_trial_two():
    cfg = ReferenceConfig(width_cap_Nm=0.6, trial1_fraction=0.5, trial2_fraction=0.3, prefer_caging=False)
    lo = np.array([-7.0, 0.0, 0.1, 0.2])
    hi = np.array([-0.4, 2.0, 0.1, 0.3])
    smp = _samples(4, lo, hi, [-1, 1, 1, 1], ["quasi-static"] * 4, [1, 0, 0, 0])
    smp.pieces = (Piece("quasi-static", 0, 0, 4),)
    mode, t1, t2 = assign_modes(None, SimpleNamespace(path=[], runs=[]), smp, cfg)
    # releasing end: tau_max for a finger that pushes with negative torque, tau_min otherwise
    np.testing.assert_allclose(t1, [-0.4 - 0.3, 0.3, 0.1, 0.25], atol=1e-12)
    np.testing.assert_allclose(t2, [-0.4 - 0.18, 0.18, 0.1 + 0.05, 0.23], atol=1e-12)
    assert np.all(mode == ManipulationMode.QUASI_STATIC) and np.all(t1 != t2)


def test_dynamic_push_holds_its_constant_before_and_during():
    cfg = ReferenceConfig(dynamic_lead_s=0.05, trial2_offset_Nm=0.05, prefer_caging=False)
    n = 10
    lo = np.full(n, 0.0)
    hi = np.array([0.6, 0.6, 0.6, 0.5, 0.45, 0.4, np.nan, np.nan, np.nan, np.nan])
    kinds = ["quasi-static"] * 6 + ["dynamic"] * 4
    smp = _samples(n, lo, hi, np.ones(n), kinds, np.zeros(n, dtype=int))
    smp.pieces = (Piece("quasi-static", 0, 0, 6), Piece("dynamic", 1, 6, 4))
    action = SimAction(V=0, tau=0.55, kind="push", hold_s=0.0, dtheta=0.0, move_s=0.3)
    z = np.zeros(1)
    sim = SimMotion(action, (), z, np.zeros((1, 5)), z, z, np.zeros(5), "dynamic")
    seq = SimpleNamespace(
        path=[SimpleNamespace(motion=None), SimpleNamespace(motion=sim)],
        runs=[SimpleNamespace(edges=(0,)), SimpleNamespace(edges=(1,))],
    )
    mode, t1, t2 = assign_modes(None, seq, smp, cfg)
    np.testing.assert_allclose(t1[6:], 0.55)
    np.testing.assert_allclose(t2[6:], 0.60)
    assert np.all(mode[6:] == ManipulationMode.DYNAMIC)
    # lead window of 5 samples: inside the range -> quasi-static at the constant; beyond tau_max -> dynamic
    np.testing.assert_allclose(t1[1:6], 0.55)
    qs, dyn = ManipulationMode.QUASI_STATIC, ManipulationMode.DYNAMIC
    assert list(mode[1:6]) == [qs, qs, dyn, dyn, dyn]
    assert t1[0] == pytest.approx(0.3)
    # lead_beyond_range off: the lead stops at the first sample (going back from the push) whose range the
    # constant lies beyond, so here (0.55 above tau_max = 0.4 just before the push) there is no lead at all
    cfg = ReferenceConfig(dynamic_lead_s=0.05, trial2_offset_Nm=0.05, prefer_caging=False, lead_beyond_range=False)
    mode, t1, t2 = assign_modes(None, seq, smp, cfg)
    np.testing.assert_allclose(t1[:6], 0.5 * np.minimum(hi[:6], 0.6))  # the quasi-static line, fraction 0.5
    assert np.all(mode[:6] == ManipulationMode.QUASI_STATIC) and np.all(mode[6:] == ManipulationMode.DYNAMIC)
    # ... and where the constant stays inside the range the lead holds it for dynamic_lead_s, quasi-static
    smp.tau_range[:6, 1] = 0.6
    mode, t1, t2 = assign_modes(None, seq, smp, cfg)
    np.testing.assert_allclose(t1[1:6], 0.55)
    assert np.all(mode[:6] == ManipulationMode.QUASI_STATIC) and t1[0] == pytest.approx(0.3)


def test_simulated_release_is_caging_below_the_range():
    cfg = ReferenceConfig(prefer_caging=False, trial2_offset_Nm=0.05)
    smp = _samples(4, np.zeros(4), np.ones(4), np.ones(4), ["caging"] * 4, np.ones(4, dtype=int))
    smp.pieces = (Piece("caging", 0, 0, 4),)
    action = SimAction(V=1, tau=-0.1, kind="release", hold_s=0.0, dtheta=0.0, move_s=0.3)
    z = np.zeros(1)
    sim = SimMotion(action, (), z, np.zeros((1, 5)), z, z, np.zeros(5), "caging")
    seq = SimpleNamespace(path=[SimpleNamespace(motion=sim)], runs=[SimpleNamespace(edges=(0,))])
    mode, t1, t2 = assign_modes(None, seq, smp, cfg)
    assert np.all(mode == ManipulationMode.CAGING)
    np.testing.assert_allclose(t1, -0.1)
    np.testing.assert_allclose(t2, -0.15)


def test_tilting_against_gravity_is_not_caging(plans):
    # both tasks tilt the object up against gravity: every sample is quasi-static, none caging
    for b in plans.values():
        assert not np.any(b.plan.manipulation_mode == ManipulationMode.CAGING)


def test_config_refuses_equal_trial_fractions():
    from ilcframe.errors import ConfigError

    with pytest.raises(ConfigError, match="trial2_fraction"):
        dataclasses.replace(ReferenceConfig(), trial2_fraction=0.5)


def test_quasi_static_caging_stretches_go_below_the_releasing_end(monkeypatch):
    import ilcframe.wholearm.planning.manipulation_modes as mm

    n = 30
    ok = np.zeros(n, dtype=bool)
    ok[5:20] = True  # a 0.15 s stretch where gravity can do the turning
    ok[24:27] = True  # 0.03 s: shorter than caging_min_s, stays quasi-static
    monkeypatch.setattr(mm, "caging_possible", lambda mech, seq, smp, i, rate: bool(ok[i]))
    cfg = ReferenceConfig(prefer_caging=True, caging_min_s=0.1, caging_margin_Nm=0.02)
    lo, hi = np.full(n, -0.5), np.full(n, 0.4)
    smp = _samples(n, lo, hi, -np.ones(n), ["quasi-static"] * n, np.ones(n, dtype=int))
    smp.pieces = (Piece("quasi-static", 0, 0, n),)
    mode, t1, t2 = assign_modes(None, SimpleNamespace(path=[], runs=[]), smp, cfg)
    assert (
        np.all(mode[5:20] == ManipulationMode.CAGING)
        and np.all(mode[:5] == ManipulationMode.QUASI_STATIC)
        and np.all(mode[20:] == ManipulationMode.QUASI_STATIC)
    )
    # pushing sign -1: the releasing end is tau_max = 0.4; caging applies less push, i.e. above it
    np.testing.assert_allclose(t1[5:20], 0.42)
    np.testing.assert_allclose(t2[5:20], 0.44)
    assert np.all(t1[20:] < 0.4)
