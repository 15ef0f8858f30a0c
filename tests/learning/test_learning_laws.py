"""P-type and PD-type laws (SPEC §1 eq. 7) against hand-computed cases and their algebraic properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.laws import p_type, pd_type, shift_ahead

E = np.array([1.0, 2.0, 4.0, 8.0])


def test_p_type_hand_computed_hold_and_zero():
    # u = [0, 1, 2, 3], e = [1, 2, 4, 8], kLP = 0.5
    # hold: e(t+1) = [2, 4, 8, 8]  -> u + 0.5 e(t+1) = [1, 3, 6, 7]
    # zero: e(t+1) = [2, 4, 8, 0]  -> [1, 3, 6, 3]
    u = np.array([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(p_type(u, E, 0.5), [1.0, 3.0, 6.0, 7.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(p_type(u, E, 0.5, pad="zero"), [1.0, 3.0, 6.0, 3.0], rtol=0, atol=1e-15)


def test_pd_type_hand_computed_eq7():
    # u = 0, e = [1, 2, 4, 8], kLP = 0.5, kLD = 1.0 (the paper's gains)
    # hold: e(t+1) = [2, 4, 8, 8], e(t+1) - e(t) = [1, 2, 4, 0]
    #       0.5 [2, 4, 8, 8] + [1, 2, 4, 0] = [2, 4, 8, 4]
    # zero: e(t+1) = [2, 4, 8, 0], difference [1, 2, 4, -8] -> [1, 2, 4, 0] + [1, 2, 4, -8] = [2, 4, 8, -8]
    u = np.zeros(4)
    np.testing.assert_allclose(pd_type(u, E, 0.5, 1.0), [2.0, 4.0, 8.0, 4.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(pd_type(u, E, 0.5, 1.0, pad="zero"), [2.0, 4.0, 8.0, -8.0], rtol=0, atol=1e-15)


def test_pd_type_mimo_matrix_and_vector_gains_hand_computed():
    # e (3, 2) = [[1, 0], [0, 1], [2, -1]]; KP = [[1, .5], [.5, 2]] (PSD); KD = diag(0.1, 0.2) as a vector.
    # hold: e(t+1) = [[0, 1], [2, -1], [2, -1]]; e(t+1) - e(t) = [[-1, 1], [2, -2], [0, 0]]
    # KP e(t+1): t0 [0.5, 2], t1 [2 - .5, 1 - 2] = [1.5, -1], t2 [1.5, -1]
    # KD diff:   t0 [-0.1, 0.2], t1 [0.2, -0.4], t2 [0, 0]
    # sum: [[0.4, 2.2], [1.7, -1.4], [1.5, -1.0]]
    e = np.array([[1.0, 0.0], [0.0, 1.0], [2.0, -1.0]])
    kp = np.array([[1.0, 0.5], [0.5, 2.0]])
    out = pd_type(np.zeros((3, 2)), e, kp, np.array([0.1, 0.2]))
    np.testing.assert_allclose(out, [[0.4, 2.2], [1.7, -1.4], [1.5, -1.0]], rtol=0, atol=1e-14)


def test_nonsymmetric_matrix_gain_with_psd_symmetric_part_is_accepted():
    # KP = [[1, 2], [0, 1]]: symmetric part [[1, 1], [1, 1]] has eigenvalues 0 and 2 -> accepted.
    # e(t+1) at t0 (hold, N = 1) = e(0) = [1, 1] -> KP e = [3, 1]
    out = p_type(np.zeros((1, 2)), np.array([[1.0, 1.0]]), np.array([[1.0, 2.0], [0.0, 1.0]]))
    np.testing.assert_allclose(out, [[3.0, 1.0]], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("kp", "kd", "word"),
    [
        (-0.1, 1.0, "kLP"),
        (0.5, -1.0, "kLD"),
        (np.array([0.5, -0.2]), 0.0, "channel 1"),
        (np.array([[1.0, 3.0], [0.0, 1.0]]), 0.0, "symmetric part"),  # eig of [[1, 1.5], [1.5, 1]]: -0.5
        (np.array([[-1.0, 0.0], [0.0, 1.0]]), 0.0, "kLP"),
    ],
)
def test_negative_gains_rejected(kp, kd, word):
    with pytest.raises(LearningInputError, match=word):
        pd_type(np.zeros((4, 2)), np.ones((4, 2)), kp, kd)


def test_bad_inputs_rejected_with_clear_messages():
    with pytest.raises(LearningInputError, match="shape"):
        p_type(np.zeros(4), np.zeros(5), 1.0)
    with pytest.raises(LearningInputError, match=r"\(N,\) or \(N, m\)"):
        p_type(np.zeros((2, 2, 2)), np.zeros((2, 2, 2)), 1.0)
    with pytest.raises(LearningInputError, match="pad"):
        p_type(np.zeros(4), np.zeros(4), 1.0, pad="mirror")
    bad = np.zeros(4)
    bad[2] = np.nan
    with pytest.raises(LearningInputError, match=r"e_k.*index \(2, 0\)"):
        p_type(np.zeros(4), bad, 1.0)
    with pytest.raises(LearningInputError, match="2 entries"):
        p_type(np.zeros((4, 2)), np.zeros((4, 2)), np.array([1.0, 1.0, 1.0]))


def test_shift_ahead_pads():
    np.testing.assert_array_equal(shift_ahead(E), [2.0, 4.0, 8.0, 8.0])
    np.testing.assert_array_equal(shift_ahead(E, "zero"), [2.0, 4.0, 8.0, 0.0])


signal_strategy = st.integers(1, 30).flatmap(
    lambda n: st.tuples(
        arrays(np.float64, (n, 3), elements=st.floats(-10, 10)),
        arrays(np.float64, (n, 3), elements=st.floats(-10, 10)),
        arrays(np.float64, (n, 3), elements=st.floats(-10, 10)),
    )
)
gain = st.floats(0.0, 5.0)


@settings(max_examples=40, deadline=None)
@given(signal_strategy, gain, gain, st.sampled_from(["hold", "zero"]))
def test_properties_zero_error_linearity_shapes_channelwise(sig, kp, kd, pad):
    u, e1, e2 = sig
    # zero error -> no change
    np.testing.assert_array_equal(pd_type(u, np.zeros_like(u), kp, kd, pad=pad), u)
    # linear in e: the increment of a e1 + b e2 is a inc(e1) + b inc(e2)
    inc = lambda e: pd_type(np.zeros_like(u), e, kp, kd, pad=pad)  # noqa: E731
    np.testing.assert_allclose(inc(2.0 * e1 - 0.5 * e2), 2.0 * inc(e1) - 0.5 * inc(e2), rtol=1e-12, atol=1e-9)
    # shapes: (N, m) stays (N, m); (N,) stays (N,)
    assert pd_type(u, e1, kp, kd, pad=pad).shape == u.shape
    assert pd_type(u[:, 0], e1[:, 0], kp, kd, pad=pad).shape == (u.shape[0],)
    # MIMO with a per-channel vector gain = each channel on its own with its scalar gain
    kvec = np.array([kp, 0.5 * kp, 2.0 * kp])
    mimo = pd_type(u, e1, kvec, kd, pad=pad)
    for c in range(3):
        np.testing.assert_allclose(
            mimo[:, c], pd_type(u[:, c], e1[:, c], kvec[c], kd, pad=pad), rtol=1e-13, atol=1e-12
        )
