"""Lost-marker policies and the constant-velocity Kalman filter, against closed forms."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from ilcframe.errors import MarkerLostError
from ilcframe.vision.config import FilterConfig
from ilcframe.vision.filters import (
    LOST_POLICY_FUNCTIONS,
    ConstantVelocityFilter,
    PassThrough,
    hold_last,
    interpolate,
    make_filter,
    raise_on_lost,
    wrap_angle,
)

T = np.arange(6) * 0.01
POSE = np.c_[np.arange(6.0), 10 + np.arange(6.0), 0.1 * np.arange(6.0)]
VALID = np.array([False, True, False, False, True, True])


def test_hold_last_repeats_the_last_valid_pose():
    out = hold_last(T, np.where(VALID[:, None], POSE, np.nan), VALID)
    assert np.all(np.isnan(out[0]))  # nothing to hold yet
    np.testing.assert_array_equal(out[1:4], POSE[[1, 1, 1]])
    np.testing.assert_array_equal(out[4:], POSE[4:])


def test_interpolate_is_linear_in_time_between_valid_frames():
    out = interpolate(T, np.where(VALID[:, None], POSE, np.nan), VALID)
    np.testing.assert_allclose(out[2:4], POSE[2:4])  # POSE is linear in t, so interpolation is exact
    np.testing.assert_array_equal(out[0], POSE[1])  # before the first valid frame: the nearest one


def test_raise_names_the_first_lost_frame():
    with pytest.raises(MarkerLostError, match=r"frame 0 at t = 0.0000 s: hidden by a finger \(3 of 6"):
        raise_on_lost(T, POSE, VALID, ["hidden by a finger"] * 6)
    np.testing.assert_array_equal(raise_on_lost(T, POSE, np.ones(6, bool)), POSE)
    assert set(LOST_POLICY_FUNCTIONS) == {"hold_last", "interpolate", "raise"}


def test_kalman_filter_without_process_noise_is_the_least_squares_line():
    # with q -> 0 and a diffuse velocity prior, the Kalman filter is recursive least squares: its estimate at
    # the last sample equals the straight-line fit's value there (numpy.polyfit), to 1e-5 of the noise
    cfg = FilterConfig(
        kind="constant_velocity",
        accel_noise_m_s2=1e-9,
        angular_accel_noise_rad_s2=1e-9,
        position_noise_m=1e-3,
        orientation_noise_rad=1e-3,
    )
    f = ConstantVelocityFilter(cfg, initial_variance=1e4)  # (100 m/s)²: diffuse against the data
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 1, 40))
    z = np.c_[0.02 + 0.1 * t, 0.1 - 0.05 * t, 0.3 + 2.0 * t] + rng.normal(0, 1e-3, (40, 3))
    for ti, zi in zip(t, z):
        out = f.update(ti, zi)
    for j in range(3):
        fit = np.polyval(np.polyfit(t, z[:, j], 1), t[-1])
        assert out[j] == pytest.approx(fit, abs=1e-8)


def test_kalman_filter_covariance_reaches_the_riccati_solution():
    # steady state at a fixed step: P⁻ solves the discrete algebraic Riccati equation (scipy), to 1e-6 relative
    cfg = FilterConfig(kind="constant_velocity")
    f = ConstantVelocityFilter(cfg)
    dt = 0.01
    for k in range(3000):
        f.update(k * dt, np.zeros(3))
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = cfg.accel_noise_m_s2**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    H = np.array([[1.0, 0.0]])
    R = np.array([[cfg.position_noise_m**2]])
    P_prior = solve_discrete_are(F.T, H.T, Q, R)
    K = P_prior @ H.T / (H @ P_prior @ H.T + R)
    P_post = (np.eye(2) - K @ H) @ P_prior
    np.testing.assert_allclose(f.P[0], P_post, rtol=1e-6)


def test_kalman_filter_tracks_theta_through_the_wrap():
    f = make_filter(FilterConfig(kind="constant_velocity"))
    for k in range(100):
        t = 0.01 * k
        out = f.update(t, np.array([0.0, 0.0, wrap_angle(3.0 + 1.0 * t)]))
    assert out[2] == pytest.approx(3.0 + 0.99, abs=1e-3)  # continuous, past +pi
    assert isinstance(make_filter(FilterConfig()), PassThrough)
    assert f.update(1.0, None) is not None  # predicts through a lost frame


def test_filter_rejects_time_going_backwards():
    f = ConstantVelocityFilter(FilterConfig(kind="constant_velocity"))
    f.update(1.0, np.zeros(3))
    with pytest.raises(ValueError, match="time order"):
        f.update(0.5, np.zeros(3))
