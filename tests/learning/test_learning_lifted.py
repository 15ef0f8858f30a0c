"""Lifted matrices of discrete LTI plants against hand-computed Markov parameters and scipy.signal.dlsim."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.lifted import (
    from_lifted,
    lifted_from_markov,
    lifted_matrix,
    markov_parameters,
    relative_degree,
    to_lifted,
)


def test_siso_hand_computed():
    # A = 0.5, B = 1, C = 2, D = 0: h_0 = 0, h_1 = CB = 2, h_2 = CAB = 1, h_3 = 0.5
    G0 = lifted_matrix([[0.5]], [[1.0]], [[2.0]], None, 3)
    np.testing.assert_allclose(G0, [[0, 0, 0], [2, 0, 0], [1, 2, 0]], rtol=0, atol=1e-15)
    G1 = lifted_matrix([[0.5]], [[1.0]], [[2.0]], None, 3, relative_degree_shift=1)
    np.testing.assert_allclose(G1, [[2, 0, 0], [1, 2, 0], [0.5, 1, 2]], rtol=0, atol=1e-15)
    assert relative_degree(markov_parameters([[0.5]], [[1.0]], [[2.0]], None, 4)) == 1


def _random_plant(rng, n=3, m=2, p=2, with_d=False):
    A = np.diag([0.9, 0.5, -0.3]) + 0.05 * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    return A, B, C, D


def test_mimo_lifted_equals_dlsim_unshifted_with_feedthrough():
    # independent reference: scipy.signal.dlsim from x(0) = 0; tolerance 1e-10 (rounding)
    rng = np.random.default_rng(11)
    A, B, C, D = _random_plant(rng, with_d=True)
    N = 25
    u = rng.standard_normal((N, 2))
    _, y, _ = signal.dlsim((A, B, C, D, 1.0), u)
    G = lifted_matrix(A, B, C, D, N)
    np.testing.assert_allclose(G @ to_lifted(u), to_lifted(y), rtol=0, atol=1e-10)


def test_mimo_lifted_shifted_maps_inputs_to_next_outputs():
    # relative degree one (D = 0): G_1 u(0..N-1) = y(1..N) (dlsim over N + 1 samples)
    rng = np.random.default_rng(12)
    A, B, C, D = _random_plant(rng)
    N = 20
    u = rng.standard_normal((N + 1, 2))
    _, y, _ = signal.dlsim((A, B, C, D, 1.0), u)
    G = lifted_matrix(A, B, C, None, N, relative_degree_shift=1)
    np.testing.assert_allclose(G @ to_lifted(u[:N]), to_lifted(y[1 : N + 1]), rtol=0, atol=1e-10)
    # block lower triangular with C B on the diagonal blocks
    np.testing.assert_allclose(G[4:6, 4:6], C @ B, rtol=1e-14)
    assert np.all(G[0:2, 2:] == 0.0)


def test_shift_beyond_relative_degree_refused():
    rng = np.random.default_rng(13)
    A, B, C, D = _random_plant(rng, with_d=True)
    with pytest.raises(LearningInputError, match="relative degree is 0"):
        lifted_matrix(A, B, C, D, 5, relative_degree_shift=1)


def test_from_markov_matches_state_space_and_fir_tail():
    rng = np.random.default_rng(14)
    A, B, C, D = _random_plant(rng, with_d=True)
    h = markov_parameters(A, B, C, D, 10)
    np.testing.assert_allclose(lifted_from_markov(h, 10), lifted_matrix(A, B, C, D, 10), rtol=0, atol=0)
    # SISO FIR h = [0, 1, 0.5] over N = 4: parameters beyond the given ones are zero
    G = lifted_from_markov(np.array([0.0, 1.0, 0.5]), 4, relative_degree_shift=1)
    np.testing.assert_allclose(G, [[1, 0, 0, 0], [0.5, 1, 0, 0], [0, 0.5, 1, 0], [0, 0, 0.5, 1]], atol=0)


def test_bad_shapes_refused():
    with pytest.raises(LearningInputError, match="B must have 2 rows"):
        lifted_matrix(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), None, 4)
    with pytest.raises(LearningInputError, match="D must be"):
        lifted_matrix(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.ones((2, 2)), 4)
    with pytest.raises(LearningInputError, match="split"):
        from_lifted(np.ones(5), 2)


def test_lifted_round_trip():
    x = np.arange(12.0).reshape(6, 2)
    np.testing.assert_array_equal(from_lifted(to_lifted(x), 2), x)
    assert to_lifted(x)[:4].tolist() == [0.0, 1.0, 2.0, 3.0]  # u(0)_1, u(0)_2, u(1)_1, u(1)_2
