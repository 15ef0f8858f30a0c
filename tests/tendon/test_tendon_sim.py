"""Euler–Maruyama simulation of the finger: stability at dt = 0.01 s, noise statistics, seeding, batching."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.errors import DivergenceError
from ilcframe.tendon.model import TendonFinger
from ilcframe.tendon.params import DAMPING_NMS_PER_RAD, DATA_NOTE_DAMPING_NMS_PER_RAD, FingerParams
from ilcframe.tendon.sim import em_step, simulate

THETA0 = np.array([5 * np.pi / 6, np.pi / 2, np.pi / 10])
X0 = np.concatenate([THETA0, np.zeros(10)])


@pytest.mark.parametrize("damping", [DATA_NOTE_DAMPING_NMS_PER_RAD, DAMPING_NMS_PER_RAD])
def test_explicit_euler_diverges_but_the_semi_implicit_step_is_stable_at_dt_001(damping):
    """data/index_finger.md: explicit Euler at dt = 0.01 s blows up within a few steps (I/b ~ 1.5 ms).

    That holds for the data note's damping. The default (0.3 x that) puts the fastest velocity mode at
    dt * 200 /s ~ 2.005, on the edge of explicit Euler's stability interval; the semi-implicit step is stable for both.
    """
    m = TendonFinger(FingerParams(damping_nms_per_rad=list(damping)))
    rates = np.linalg.eigvals(np.linalg.solve(m.inertia(THETA0), np.diag(damping))).real
    x = np.concatenate([THETA0, [1.0, 1.0, 1.0], np.zeros(7)])
    if damping == DATA_NOTE_DAMPING_NMS_PER_RAD:
        assert 0.01 * rates.max() > 6
        xe = x.copy()
        with np.errstate(all="ignore"):
            for _ in range(10):
                xe = xe + 0.01 * m.f(xe, np.zeros(7))
        assert not np.all(np.isfinite(xe)) or np.abs(xe[3:6]).max() > 1e3
    E = [m.kinetic_energy(x)]
    for _ in range(42):
        x = m.step(x, np.zeros(7), 0.01)
        E.append(m.kinetic_energy(x))
    assert np.all(np.diff(E) <= 1e-15)  # unforced: the implicit damping only dissipates
    assert E[-1] < np.exp(-rates.min() * 0.42) * E[0]  # at least half the slowest mode's energy decay


def test_whole_task_is_stable_under_random_tendon_commands():
    """4096 noisy 0.42 s taps with random piecewise-constant commands (0 .. 5 N): bounded, finite states."""
    m = TendonFinger()
    rng = np.random.default_rng(11)
    levels = rng.uniform(0, 5, (6, 4096, 7))
    res = simulate(m, np.tile(X0, (4096, 1)), lambda t, x: levels[min(int(t / 0.07), 5)], 42, 0.01, rng)
    assert np.all(np.isfinite(res.X))
    assert np.abs(res.X[..., 3:6]).max() < 500  # rad/s; steady rate ~ T/b ~ 0.1 N m / 6e-4
    assert res.X.shape == (43, 4096, 13) and res.U.shape == (42, 4096, 7)


def test_tension_noise_has_the_ou_statistics():
    """F' = (1 - a) F + a u + sigma sqrt(dt) xi with a = dt/tau: stationary mean u, var sigma^2 dt / (1 - (1-a)^2)."""
    m = TendonFinger()
    u = np.linspace(0.5, 3.5, 7)
    res = simulate(m, np.tile(X0, (20000, 1)), lambda t, x: u, 40, 0.01, np.random.default_rng(5))
    F = res.X[-1, :, 6:]
    a = 0.01 / m.tau
    var = m.sigma**2 * 0.01 / (1 - (1 - a) ** 2)
    # 20000 samples: std error of the mean 1.5e-4 N, of the variance ~1 %; after 40 steps (1-a)^80 ~ 1e-10
    np.testing.assert_allclose(F.mean(0), u, atol=1e-3)
    np.testing.assert_allclose(F.var(0), var, rtol=0.05)


def test_seeding_and_batching():
    m = TendonFinger()
    pol = lambda t, x: np.full((x.shape[0], 7), 1.0)  # noqa: E731
    a = simulate(m, X0, pol, 42, 0.01, np.random.default_rng(3))
    b = simulate(m, X0, pol, 42, 0.01, np.random.default_rng(3))
    c = simulate(m, X0, pol, 42, 0.01, np.random.default_rng(4))
    np.testing.assert_array_equal(a.X, b.X)
    assert not np.array_equal(a.X, c.X)
    # one batched step equals the row-by-row steps with the same increments
    rng = np.random.default_rng(0)
    x = np.tile(X0, (5, 1)) + rng.normal(0, 0.1, (5, 13))
    u, xi = rng.uniform(0, 3, (5, 7)), rng.standard_normal((5, 7))
    batch = em_step(m, x, u, 0.01, xi)
    for i in range(5):
        np.testing.assert_allclose(
            batch[i], em_step(m, x[i : i + 1], u[i : i + 1], 0.01, xi[i : i + 1])[0], rtol=1e-14, atol=1e-14
        )


def test_commands_are_saturated_and_substeps_converge():
    m = TendonFinger()
    res = simulate(m, X0, lambda t, x: np.full((1, 7), -5.0), 5, 0.01, np.random.default_rng(0))
    np.testing.assert_array_equal(res.U, 0.0)  # tendons cannot push
    u = np.array([2.0, 0.5, 0.3, 0.2, 1.0, 3.0, 0.4])
    quiet = TendonFinger(FingerParams(sigma=0.0))
    ends = [
        simulate(quiet, X0, lambda t, x: u, 42, 0.01, np.random.default_rng(0), substeps=s).X[-1, 0, :3]
        for s in (1, 10, 100)
    ]
    # first order in the step: the 1-step error is ~10x the 10-step error (against 100 substeps)
    e1, e10 = np.abs(ends[0] - ends[2]).max(), np.abs(ends[1] - ends[2]).max()
    assert e10 < e1 / 5


def test_bad_inputs_are_reported():
    m = TendonFinger()
    with pytest.raises(ValueError, match="13 columns"):
        simulate(m, np.zeros(12), lambda t, x: 0.0, 1, 0.01, np.random.default_rng(0))
    with pytest.raises(ValueError, match="2 tau"):
        simulate(m, X0, lambda t, x: 0.0, 1, 0.09, np.random.default_rng(0))
    with pytest.raises(DivergenceError, match="step 1"):
        simulate(m, X0, lambda t, x: np.full((1, 7), np.nan), 1, 0.01, np.random.default_rng(0))
