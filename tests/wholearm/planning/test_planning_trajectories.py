"""Tests of ilcframe.trajectories (the lead's module) against the boundary conditions it promises.

References: the quintic's and cubic's boundary values are their defining conditions (SPEC §1 "Planner": zero
velocity and acceleration at both ends); derivatives are checked against central finite differences
(h = 1e-6 s, tolerance 1e-6 relative), the quintic's midpoint against the closed form s(1/2) = 1/2,
s'(1/2) = 15/8.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ilcframe.trajectories import concatenate, cubic, hold, quintic

finite = st.floats(-3.0, 3.0, allow_nan=False)
durations = st.floats(0.05, 5.0)


def _ends(seg):
    return seg.evaluate(np.array([seg.t0, seg.t1]))


@settings(max_examples=30, deadline=None)
@given(q0=finite, q1=finite, t0=st.floats(-2.0, 2.0), T=durations)
def test_quintic_boundary_conditions(q0, q1, t0, T):
    q, qd, qdd = _ends(quintic(q0, q1, t0, T))
    np.testing.assert_allclose(q[:, 0], [q0, q1], atol=1e-9)
    np.testing.assert_allclose(qd[:, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(qdd[:, 0], 0.0, atol=1e-8 * max(1.0, 1 / T**2))


def test_quintic_midpoint_closed_form():
    # s(1/2) = 10/8 - 15/16 + 6/32 = 1/2 and s'(1/2) = 30/16 = 15/8 (the textbook values)
    q, qd, qdd = quintic(1.0, 3.0, 0.5, 2.0).evaluate(np.array([1.5]))
    assert q[0, 0] == pytest.approx(2.0, abs=1e-12)
    assert qd[0, 0] == pytest.approx(2.0 * 15 / 8 / 2.0, abs=1e-12)
    assert qdd[0, 0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "make",
    [
        lambda: quintic([0.0, 1.0], [2.0, -1.0], 0.3, 1.7),
        lambda: cubic([0.0, 1.0], [2.0, -1.0], 0.3, 1.7, v0=[0.5, 0.0], v1=[-1.0, 2.0]),
    ],
)
def test_derivatives_match_finite_differences(make):
    seg = make()
    t = np.linspace(seg.t0 + 0.01, seg.t1 - 0.01, 23)
    h = 1e-6
    q, qd, qdd = seg.evaluate(t)
    qp, qdp, _ = seg.evaluate(t + h)
    qm, qdm, _ = seg.evaluate(t - h)
    assert q.shape == qd.shape == qdd.shape == (23, 2)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), rtol=1e-6, atol=1e-5)


@settings(max_examples=30, deadline=None)
@given(q0=finite, q1=finite, v0=finite, v1=finite, T=durations)
def test_cubic_boundary_conditions(q0, q1, v0, v1, T):
    seg = cubic(q0, q1, 0.0, T, v0=v0, v1=v1)
    # evaluate just inside the ends: outside the interval the rates are clamped to zero by design
    q, qd, _ = seg.evaluate(np.array([0.0, T]))
    np.testing.assert_allclose(q[:, 0], [q0, q1], atol=1e-9)
    assert qd[0, 0] == pytest.approx(v0, abs=1e-9)
    assert qd[1, 0] == pytest.approx(v1, abs=1e-8)


def test_hold_is_constant_with_zero_rates():
    q, qd, qdd = hold([0.4, -0.2], 1.0, 0.5).evaluate(np.linspace(0.9, 1.6, 8))
    np.testing.assert_array_equal(q, np.tile([0.4, -0.2], (8, 1)))
    assert not qd.any() and not qdd.any()


def test_outside_the_interval_position_holds_and_rates_vanish():
    seg = quintic(0.0, 1.0, 1.0, 1.0)
    q, qd, qdd = seg.evaluate(np.array([0.0, 0.5, 2.5, 9.0]))
    np.testing.assert_allclose(q[:, 0], [0.0, 0.0, 1.0, 1.0])
    assert not qd.any() and not qdd.any()


def test_concatenation_is_continuous_and_evaluates_each_piece():
    traj = concatenate([hold(0.2, 0.0, 0.25), quintic(0.2, 1.0, 0.25, 1.0), hold(1.0, 1.25, 0.5)])
    assert (traj.t0, traj.t1) == (0.0, 1.75)
    t = np.arange(0, 176) * 0.01
    q = traj.evaluate(t)[0]
    assert q.shape == (176, 1)
    # continuity of position and of the (zero) rates at the junctions
    for tj in (0.25, 1.25):
        a = traj.evaluate(np.array([tj - 1e-9, tj, tj + 1e-9]))
        np.testing.assert_allclose(a[0][:, 0], a[0][1, 0], atol=1e-7)
        np.testing.assert_allclose(a[1][:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(q[t <= 0.25, 0], 0.2)
    np.testing.assert_allclose(q[t >= 1.25, 0], 1.0, atol=1e-12)
    assert np.all(np.diff(q[:, 0]) >= -1e-12)  # a rest-to-rest quintic is monotone


def test_concatenation_refuses_gaps_and_jumps():
    with pytest.raises(ValueError, match="starts at t="):
        concatenate([hold(0.0, 0.0, 1.0), hold(0.0, 1.5, 1.0)])
    with pytest.raises(ValueError, match="starts at q="):
        concatenate([hold(0.0, 0.0, 1.0), quintic(0.5, 1.0, 1.0, 1.0)])
    with pytest.raises(ValueError, match="at least one segment"):
        concatenate([])


@pytest.mark.parametrize(
    "make", [lambda: quintic(0, 1, 0, 0), lambda: cubic(0, 1, 0, -1), lambda: hold(0, 0, 0)]
)
def test_non_positive_duration_is_refused(make):
    with pytest.raises(ValueError, match="duration must be > 0"):
        make()
