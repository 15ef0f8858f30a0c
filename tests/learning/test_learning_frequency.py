"""Frequency-domain ILC check: the P-type curve against its closed form, and its prediction (monotone / growth)
against a lifted simulation of 400 samples, in both directions."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.frequency import (
    convergence_curve,
    freqresp_markov,
    freqresp_ss,
    freqresp_tf,
    frequency_grid,
    monotone_margin,
    plot_convergence_curve,
)
from ilcframe.learning.lifted import lifted_matrix, markov_parameters

W = frequency_grid(2048)


def closed_form_curve(a, b, kp, w):
    """|1 - kp G(e^jw) e^jw| with G(z) = b / (z - a), written out by hand."""
    z = np.cos(w) + 1j * np.sin(w)
    return np.abs(1 - kp * b / (z - a) * z)


@pytest.mark.parametrize("a, b, kp", [(0.5, 1.0, 0.5), (0.9, 1.0, 0.5), (-0.7, 2.0, 0.3)])
def test_p_type_curve_equals_closed_form(a, b, kp):
    # G from the transfer function, the state-space model and the FFT of its Markov parameters; tolerances 1e-12
    # (tf, ss) and a^K (the FIR truncation of the FFT route, K = 512 Markov parameters)
    lead = kp * np.exp(1j * W)  # L = kp z
    ref = closed_form_curve(a, b, kp, W)
    np.testing.assert_allclose(convergence_curve(freqresp_tf([b], [1.0, -a], W), lead), ref, atol=1e-12)
    G_ss = freqresp_ss([[a]], [[b]], [[1.0]], None, W)
    np.testing.assert_allclose(convergence_curve(G_ss, lead[:, None, None]), ref, atol=1e-12)
    w_fft, G_fft = freqresp_markov(markov_parameters([[a]], [[b]], [[1.0]], None, 512), 4096)
    np.testing.assert_allclose(convergence_curve(G_fft, kp * np.exp(1j * w_fft)),
                               closed_form_curve(a, b, kp, w_fft), atol=1e-12 + 10 * abs(a) ** 512)


def lifted_error_norms(a, b, kp, n=400, n_trials=25):
    """||e_k||_2 of the P-type law u_{k+1}(t) = u_k(t) + kp e_k(t+1) on the shifted lifted plant, x(0) = 0."""
    G = lifted_matrix([[a]], [[b]], [[1.0]], None, n, relative_degree_shift=1)
    r = np.sin(2 * np.pi * np.arange(1, n + 1) / n)
    u = np.zeros(n)
    norms = []
    for _ in range(n_trials):
        e = r - G @ u
        norms.append(np.linalg.norm(e))
        u = u + kp * e
    return np.array(norms), G


def test_predicted_monotone_design_decreases_monotonically():
    # a = 0.5, kp b = 0.5: max c = 2/3 (closed form |0.5 - 0.5 z^-1| / |1 - 0.5 z^-1| at w = pi)
    curve = convergence_curve(freqresp_tf([1.0], [1.0, -0.5], W), 0.5 * np.exp(1j * W))
    assert monotone_margin(curve) == pytest.approx(1 / 3, abs=1e-9)
    norms, G = lifted_error_norms(0.5, 1.0, 0.5)
    assert np.all(np.diff(norms) <= 1e-12 * norms[0])
    assert norms[5] < 1e-2 * norms[0]
    # the lifted norm is bounded by the frequency maximum (finite Toeplitz section), 1e-12 for rounding
    assert np.linalg.norm(np.eye(400) - 0.5 * G, 2) <= curve.max() + 1e-12


def test_predicted_divergent_design_grows_over_trials():
    # a = 0.9, kp b = 0.5: c(0) = |0.5 - 0.9| / |1 - 0.9| = 4 > 1 (closed form); the lifted simulation grows
    # although rho(I - kp G) = 0.5 < 1 (the asymptotic verdict alone would call it convergent)
    curve = convergence_curve(freqresp_tf([1.0], [1.0, -0.9], W), 0.5 * np.exp(1j * W))
    assert monotone_margin(curve) == pytest.approx(-3.0, abs=1e-9)
    norms, G = lifted_error_norms(0.9, 1.0, 0.5)
    assert np.all(np.diff(norms[:10]) > 0)
    assert norms[-1] > 1e6 * norms[0]
    # for long trials the lifted norm approaches the frequency maximum (within 1 % at n = 400)
    assert np.linalg.norm(np.eye(400) - 0.5 * G, 2) == pytest.approx(curve.max(), rel=1e-2)


def test_mimo_diagonal_plant_and_q_filter():
    # decoupled 2 x 2 plant: sigma_max = the larger SISO curve; a scalar Q(w) multiplies the curve
    A, B, C = np.diag([0.5, 0.9]), np.eye(2), np.eye(2)
    G_w = freqresp_ss(A, B, C, None, W)
    L_w = 0.5 * np.exp(1j * W)[:, None, None] * np.eye(2)
    siso = np.maximum(closed_form_curve(0.5, 1.0, 0.5, W), closed_form_curve(0.9, 1.0, 0.5, W))
    np.testing.assert_allclose(convergence_curve(G_w, L_w), siso, atol=1e-12)
    q = 1.0 / (1.0 + (W / 0.3) ** 4)  # a real, zero-phase magnitude
    np.testing.assert_allclose(convergence_curve(G_w, L_w, q), q * siso, atol=1e-12)
    with pytest.raises(LearningInputError, match="L_w must be"):
        convergence_curve(G_w, L_w[:, :, :1])


def test_figure_has_the_curve_and_the_unit_line():
    curve = convergence_curve(freqresp_tf([1.0], [1.0, -0.9], W), 0.5 * np.exp(1j * W))
    fig = plot_convergence_curve(W, curve, fs_hz=1000.0)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    lines = ax.get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), curve)
    assert lines[0].get_xdata()[-1] == pytest.approx(500.0)  # Nyquist in Hz
    assert np.all(np.asarray(lines[1].get_ydata()) == 1.0)
