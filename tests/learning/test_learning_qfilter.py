"""Zero-phase Butterworth Q-filter: validation, zero phase, |H|^2 magnitude, edges, constants, lifted form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import signal

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.qfilter import ZeroPhaseLowPass


def butterworth_q(f, fc, fs, n):
    """Analytic zero-phase response |H|^2: the bilinear-transform Butterworth (scipy pre-warps the cutoff)
    has |H(f)|^2 = 1 / (1 + (tan(pi f/fs) / tan(pi fc/fs))^(2n)); forward-backward applies H and conj(H)."""
    return 1.0 / (1.0 + (np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)) ** (2 * n))


@pytest.mark.parametrize("fc", [50.0, 60.0, 1e3])
def test_cutoff_at_or_above_nyquist_rejected(fc):
    with pytest.raises(LearningInputError, match=r"cutoff_hz.*Nyquist.*50\.0 Hz"):
        ZeroPhaseLowPass(order=2, cutoff_hz=fc, fs_hz=100.0)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"order": 0, "cutoff_hz": 5.0, "fs_hz": 100.0}, "order"),
        ({"order": 2.5, "cutoff_hz": 5.0, "fs_hz": 100.0}, "order"),
        ({"order": 2, "cutoff_hz": -1.0, "fs_hz": 100.0}, "cutoff_hz"),
        ({"order": 2, "cutoff_hz": 5.0, "fs_hz": 0.0}, "fs_hz"),
        ({"order": 2, "cutoff_hz": 5.0, "fs_hz": 100.0, "padtype": "wrap"}, "padtype"),
        ({"order": 2, "cutoff_hz": 5.0, "fs_hz": 100.0, "padlen": -3}, "padlen"),
    ],
)
def test_bad_parameters_rejected(kwargs, word):
    with pytest.raises(LearningInputError, match=word):
        ZeroPhaseLowPass(**kwargs)


def test_magnitude_equals_squared_butterworth():
    # reference: the analytic bilinear Butterworth formula above; tolerance 1e-10 (rounding only)
    q = ZeroPhaseLowPass(order=4, cutoff_hz=10.0, fs_hz=200.0)
    f = np.linspace(0.0, 99.0, 200)
    np.testing.assert_allclose(q.magnitude(f), butterworth_q(f, 10.0, 200.0, 4), rtol=1e-9, atol=1e-12)
    assert q.magnitude(np.array(10.0)) == pytest.approx(0.5, rel=1e-10)  # |H(fc)|^2 = 1/2 (-6 dB)


@pytest.mark.parametrize("f", [2.0, 10.0, 15.0])
def test_sinusoid_comes_out_without_lag_scaled_by_h_squared(f):
    # 4th-order, fc = 10 Hz, fs = 200 Hz, 20 s; fit a sin + b cos on the output's interior (edges excluded).
    # Expected: no phase (|b/a| < 1e-6), amplitude = analytic |H(f)|^2 to 1e-6 (relative).
    fs, fc = 200.0, 10.0
    q = ZeroPhaseLowPass(order=4, cutoff_hz=fc, fs_hz=fs)
    t = np.arange(4000) / fs
    y = q(np.sin(2 * np.pi * f * t))
    mid = slice(800, 3200)
    basis = np.column_stack([np.sin(2 * np.pi * f * t[mid]), np.cos(2 * np.pi * f * t[mid])])
    (a, b), *_ = np.linalg.lstsq(basis, y[mid], rcond=None)
    assert abs(np.arctan2(b, a)) < 1e-6
    assert a == pytest.approx(butterworth_q(f, fc, fs, 4), rel=1e-6)


def test_default_padding_makes_time_reversal_symmetric_and_scipy_default_does_not():
    # Why padlen=None pads to the settling length: with scipy's default 12-sample extension (order 4) the
    # result depends on the pass order by > 1e-3 at the edges; with the settling extension by < 1e-6.
    rng = np.random.default_rng(3)
    x = rng.standard_normal(600)
    ours = ZeroPhaseLowPass(order=4, cutoff_hz=20.0, fs_hz=1000.0)
    assert ours.settle_samples < 599
    assert np.abs(ours(x[::-1])[::-1] - ours(x)).max() < 1e-6
    short = ZeroPhaseLowPass(order=4, cutoff_hz=20.0, fs_hz=1000.0, padlen=12)
    assert np.abs(short(x[::-1])[::-1] - short(x)).max() > 1e-3


@settings(max_examples=30, deadline=None)
@given(
    st.integers(1, 300),
    st.floats(-100.0, 100.0),
    st.sampled_from(["odd", "even", "constant", None]),
    st.integers(1, 6),
)
def test_constants_pass_unchanged(n, c, padtype, order):
    # steady-state initial conditions make a constant an exact fixed point (rounding: 1e-9 relative)
    q = ZeroPhaseLowPass(order=order, cutoff_hz=3.0, fs_hz=100.0, padtype=padtype)
    np.testing.assert_allclose(q(np.full(n, c)), c, rtol=1e-9, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, (400, 2), elements=st.floats(-5, 5)))
def test_time_reversal_symmetry_and_mimo_channelwise(x):
    # order 2, fc 20 Hz at 1 kHz: settling extension ~207 samples < N = 400; tolerance 1e-6 * scale
    q = ZeroPhaseLowPass(order=2, cutoff_hz=20.0, fs_hz=1000.0)
    y = q(x)
    assert y.shape == x.shape
    scale = 1.0 + np.abs(x).max()
    np.testing.assert_allclose(q(x[::-1])[::-1], y, atol=1e-6 * scale)
    np.testing.assert_allclose(y[:, 1], q(x[:, 1]), rtol=0, atol=1e-12 * scale)


def test_signal_shorter_than_pad():
    q = ZeroPhaseLowPass(order=4, cutoff_hz=5.0, fs_hz=100.0)
    assert q.settle_samples > 10
    x = np.array([0.0, 1.0, 3.0, 2.0, 5.0, 4.0, 1.0])
    # automatic extension is clipped to N - 1 = 6: same as scipy's sosfiltfilt with padlen 6
    np.testing.assert_allclose(q(x), signal.sosfiltfilt(q.sos, x, padlen=6), rtol=0, atol=1e-14)
    assert q(np.array([2.5])) == pytest.approx([2.5])  # N = 1 works (no extension), constant kept
    with pytest.raises(LearningInputError, match=r"padlen = 10.*N = 7"):
        ZeroPhaseLowPass(order=4, cutoff_hz=5.0, fs_hz=100.0, padlen=10)(x)
    # no padding at all is allowed for any length
    nopad = ZeroPhaseLowPass(order=4, cutoff_hz=5.0, fs_hz=100.0, padtype=None)
    np.testing.assert_allclose(nopad(x), signal.sosfiltfilt(q.sos, x, padtype=None), rtol=0, atol=1e-14)


def test_lifted_matrix_reproduces_filter_and_is_zero_phase():
    q = ZeroPhaseLowPass(order=3, cutoff_hz=8.0, fs_hz=100.0)
    n = 120
    rng = np.random.default_rng(7)
    x = rng.standard_normal((n, 2))
    Q2 = q.lifted(n, n_channels=2)
    assert Q2.shape == (2 * n, 2 * n)
    # linearity: the matrix built from unit impulses reproduces the filter on any signal (rounding 1e-12)
    np.testing.assert_allclose(Q2 @ x.reshape(-1), q(x).reshape(-1), rtol=0, atol=1e-12)
    Q = q.lifted(n)
    # zero phase: interior rows are symmetric kernels around the diagonal (settle tol 1e-8 -> 1e-7)
    i = n // 2
    np.testing.assert_allclose(Q[i, i + 1 : i + 30], Q[i, i - 1 : i - 30 : -1], atol=1e-7)
    # time-reversal symmetry of the whole operator: J Q J = Q (persymmetric)
    np.testing.assert_allclose(Q[::-1, ::-1], Q, atol=1e-6)
    # rows sum to 1 (constants preserved)
    np.testing.assert_allclose(Q.sum(axis=1), 1.0, atol=1e-10)
