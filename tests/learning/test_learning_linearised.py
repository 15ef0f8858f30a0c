"""Lifted time-varying models and norm-optimal ILC on a linearised plant (ilcframe.learning.linearised), and the
finger's model linearised with gravity (ilcframe.finger.model): each against finite differences of a plain numpy
simulation of the nonlinear plant, the law against the LTI law on the nonlinear finger, resume bit-identity, and
refused configs naming their key."""

from __future__ import annotations

import dataclasses
import io
import math
import re

import numpy as np
import pytest

from ilcframe.config.sections import typed_section
from ilcframe.errors import ConfigError
from ilcframe.finger.campaign import FingerExperiment, FingerExperimentConfig, FingerModelConfig, FingerTaskConfig
from ilcframe.finger.model import closed_loop_model, lifted_closed_loop
from ilcframe.finger.rig import FingerRigConfig, SingleFingerRig
from ilcframe.learning import registry
from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.learners import NormOptimalConfig, QFilterConfig, build_norm_optimal
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.linearised import (
    NORM_OPTIMAL_LTV,
    LinearisedNormOptimalConfig,
    build_norm_optimal_ltv,
    lifted_ltv,
)
from ilcframe.learning.registry import PlantModel, make_learner
from ilcframe.signals import TrialRecord

OFF = QFilterConfig(cutoff_hz=None)


# --- lifted_ltv ---------------------------------------------------------------------------------------------------

def _random_system(rng, n, m, p, with_d):
    A = 0.5 * rng.standard_normal((n, n)) / math.sqrt(n)
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m)) if with_d else None


@pytest.mark.parametrize("shift, with_d", [(0, True), (0, False), (1, False)])
def test_constant_matrices_give_the_lti_lifted_matrix(shift, with_d):
    rng = np.random.default_rng(3)
    N = 12
    A, B, C, D = _random_system(rng, 3, 2, 2, with_d)
    per_sample = [np.repeat(M[None], N, axis=0) for M in (A, B, C)]
    G = lifted_ltv(*per_sample, None if D is None else np.repeat(D[None], N, axis=0), shift)
    ref = lifted_matrix(A, B, C, D, N - shift, relative_degree_shift=shift)
    assert G.shape == ref.shape == ((N - shift) * 2, (N - shift) * 2)
    np.testing.assert_allclose(G, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    # one constant matrix stands for every sample
    np.testing.assert_array_equal(lifted_ltv(per_sample[0], B, C, D, shift), G)
    np.testing.assert_array_equal(lifted_ltv(A, B, C, D, shift, n_samples=N), G)


def test_a_shift_beyond_the_relative_degree_is_refused():
    rng = np.random.default_rng(4)
    A, B, C, D = _random_system(rng, 2, 1, 1, True)
    with pytest.raises(LearningInputError, match="relative degree is 0"):
        lifted_ltv(A, B, C, D, 1, n_samples=8)
    with pytest.raises(LearningInputError, match="relative degree is 1"):
        lifted_ltv(A, B, C, None, 2, n_samples=8)
    with pytest.raises(LearningInputError, match="Bs holds"):
        lifted_ltv(A, np.ones((3, 1)), C, None, 1, n_samples=8)


# A damped pendulum under a PD loop with a saturating actuator, one semi-implicit Euler step per sample h:
#   w(t+1) = w + h (U tanh(u / U) + kP (r(t) - th) - (kD + c) w - a sin th) / J,   th(t+1) = th + h w(t+1)
# output y(t) = sin th(t) (+ d tanh(u(t)) for the direct-feedthrough variant). Its Jacobians along a trajectory,
# written out by hand below, are the A_t, B_t, C_t, D_t that lifted_ltv lifts.
PJ, PC, PA, PKP, PKD, PU, PH, PDD = 0.02, 0.01, 0.5, 1.5, 0.05, 0.8, 0.02, 0.05


def _pendulum(u: np.ndarray, r: np.ndarray, feedthrough: bool) -> tuple[np.ndarray, np.ndarray]:
    """Outputs y (N, batch) and angles th (N, batch) for inputs u (N, batch)."""
    th, w = np.full(u.shape[1], 0.3), np.zeros(u.shape[1])
    ys, ths = [], []
    for t in range(u.shape[0]):
        ths.append(th)
        ys.append(np.sin(th) + (PDD * np.tanh(u[t]) if feedthrough else 0.0))
        w = w + PH * (PU * np.tanh(u[t] / PU) + PKP * (r[t] - th) - (PKD + PC) * w - PA * np.sin(th)) / PJ
        th = th + PH * w
    return np.array(ys), np.array(ths)


def _pendulum_jacobians(u, th, feedthrough):
    N = u.size
    dw_dth = -PH * (PKP + PA * np.cos(th)) / PJ
    dw_dw = 1 - PH * (PKD + PC) / PJ
    dw_du = PH * (1 - np.tanh(u / PU) ** 2) / PJ
    A = np.zeros((N, 2, 2))  # state [th, w]
    A[:, 1, 0], A[:, 1, 1] = dw_dth, dw_dw
    A[:, 0, 0], A[:, 0, 1] = 1 + PH * dw_dth, PH * dw_dw
    B = np.stack([PH * dw_du, dw_du], axis=1)[:, :, None]
    C = np.zeros((N, 1, 2))
    C[:, 0, 0] = np.cos(th)
    D = (PDD * (1 - np.tanh(u) ** 2))[:, None, None] if feedthrough else None
    return A, B, C, D


@pytest.mark.parametrize("shift, feedthrough", [(1, False), (0, True)])
def test_lifted_ltv_is_the_jacobian_of_a_nonlinear_simulation_along_its_trajectory(shift, feedthrough):
    # Central differences with step 1e-6 on each input: the truncation error is O(h^2) ~ 1e-12 and the rounding
    # error ~ 1e-16 |y| / h ~ 1e-10, so the finite-difference Jacobian is good to ~1e-9 of max|G|; the hand-written
    # Jacobians are exact for this discrete map, so the two must agree to that: tolerance 1e-7 of max|G|.
    N, h = 60, 1e-6
    t = np.arange(N) * PH
    r = 0.3 + 0.8 * np.sin(np.pi * t / t[-1]) ** 2
    u = 0.3 * np.sin(5 * t)  # large enough to bend the actuator's tanh
    _, th = _pendulum(u[:, None], r, feedthrough)
    G = lifted_ltv(*_pendulum_jacobians(u, th[:, 0], feedthrough), shift)
    n = N - shift
    probes = np.zeros((N, 2 * n))
    probes[np.arange(n), np.arange(n)], probes[np.arange(n), n + np.arange(n)] = h, -h
    y, _ = _pendulum(u[:, None] + probes, r, feedthrough)
    G_fd = (y[shift:, :n] - y[shift:, n:]) / (2 * h)
    assert G.shape == G_fd.shape == (n, n)
    assert np.max(np.abs(G - G_fd)) < 1e-7 * np.max(np.abs(G_fd))
    # and the time variation matters: the LTI lifting at the first sample's Jacobians is far off
    A, B, C, D = (M if M is None else M[0] for M in _pendulum_jacobians(u, th[:, 0], feedthrough))
    assert np.max(np.abs(lifted_ltv(A, B, C, D, shift, n_samples=N) - G_fd)) > 0.05 * np.max(np.abs(G_fd))


# --- the finger with gravity --------------------------------------------------------------------------------------

TAU_G = 0.2  # N m: m g l_c of the rig's link and payload (0.18 kg, l_c 0.117 m, g cos 15 deg)
TASK = FingerTaskConfig(hold_before=0.1, move_time=0.5, hold_after=0.2)  # 20 -> 110 deg, N = 161 at 5 ms


def _finger(tau_g: float = TAU_G) -> FingerExperiment:
    return FingerExperiment(FingerExperimentConfig(task=TASK, model=FingerModelConfig(gravity_torque_Nm=tau_g)))


def simulate_finger(exp: FingerExperiment, ff: np.ndarray, tau_g: float = TAU_G, substeps: int = 10) -> np.ndarray:
    """Angles (N, batch) of the believed nonlinear finger J thetadd = tau - b thetad - tau_g cos(theta) under the
    sampled PD loop (tau held over each control period, RK4 with ``substeps`` steps per period), from rest at the
    reference's start, for feedforwards ff (N, batch)."""
    m, g, dt = exp.cfg.model, exp.cfg.controller, exp.cfg.plant.control_dt
    J, b = m.joint_inertia, m.viscous_friction
    n, h = ff.shape[0], dt / substeps

    def f(th, w, tau):
        return w, (tau - b * w - tau_g * np.cos(th)) / J

    th, w = np.full(ff.shape[1], exp.theta_d[0]), np.zeros(ff.shape[1])
    out = np.empty(ff.shape)
    for i in range(n):
        out[i] = th
        if i == n - 1:
            break
        tau = g.kP * (exp.theta_d[i] - th) + g.kD * (exp.omega_d[i] - w) + ff[i]
        for _ in range(substeps):
            k1 = f(th, w, tau)
            k2 = f(th + h / 2 * k1[0], w + h / 2 * k1[1], tau)
            k3 = f(th + h / 2 * k2[0], w + h / 2 * k2[1], tau)
            k4 = f(th + h * k3[0], w + h * k3[1], tau)
            th = th + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            w = w + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return out


def test_without_gravity_the_linearised_finger_is_the_lti_model_and_the_plant_declares_its_realisation():
    exp = _finger(0.0)
    plant = exp.plant_model()
    N = plant.n_samples
    theta = np.linspace(0.2, 2.0, N)[:, None]
    G_lti = plant.lifted_model()
    np.testing.assert_allclose(plant.linearised(theta), G_lti, rtol=0, atol=1e-14 * np.abs(G_lti).max())
    assert plant.trajectory_signal == "measured"
    A, B, C, D = plant.realisation()
    m, g = exp.cfg.model, exp.cfg.controller
    for got, want in zip((A, B, C, D), closed_loop_model(m.joint_inertia, m.viscous_friction, g.kP, g.kD, 0.005)):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(lifted_matrix(A, B, C, D, N - 1, 1), G_lti, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(G_lti, lifted_closed_loop(m.joint_inertia, m.viscous_friction, g.kP, g.kD, 0.005,
                                                            N))


def test_the_finger_linearised_with_gravity_is_the_jacobian_of_the_nonlinear_finger():
    # Central differences, step 1e-5 N m (changing it to 1e-4 or 1e-6 moves the result by 1e-8 .. 1e-7 of max|G|;
    # RK4 with 20 or 40 substeps by 2e-8). What remains is the model's: A_i frozen at each interval's midpoint
    # angle, measured 1.7e-5 of max|G| (at the interval's first angle it would be 6e-4). Tolerance 1e-4.
    exp = _finger()
    plant = exp.plant_model()
    N, h = plant.n_samples, 1e-5
    ff = 0.2 * np.cos(exp.theta_d)
    theta = simulate_finger(exp, ff[:, None], substeps=20)[:, 0]
    probes = np.zeros((N, 2 * (N - 1)))
    i = np.arange(N - 1)
    probes[i, i], probes[i, N - 1 + i] = h, -h
    out = simulate_finger(exp, ff[:, None] + probes, substeps=20)
    G_fd = (out[1:, :N - 1] - out[1:, N - 1:]) / (2 * h)
    scale = np.max(np.abs(G_fd))
    assert np.max(np.abs(plant.linearised(theta[:, None]) - G_fd)) < 1e-4 * scale
    # gravity matters: the LTI model without it is off by 7 % of max|G|, the one at rest (20 deg) by 5 %
    assert np.max(np.abs(plant.lifted_model() - G_fd)) > 0.03 * scale
    assert np.max(np.abs(plant.linearised(np.full((N, 1), exp.theta_d[0])) - G_fd)) > 0.03 * scale


def test_the_believed_gravity_torque_has_the_pymunk_rigs_sign_and_angle():
    # The rig (no friction but viscous, no noise, a fine encoder) tracking 0 -> 90 deg under the PD loop alone,
    # against the numpy finger with J = J_rotor+link + m_p L^2 and tau_g = m g_plane l_c of the rig: gravity moves
    # the angle by up to 0.108 rad (numpy with against without it), and the believed model follows Pymunk to
    # 1.6e-3 rad (1.5 % of that; Pymunk's 1 ms semi-implicit Euler against RK4), where gravity's sign flipped
    # would be off by 0.22 rad. Tolerance 5 % of gravity's effect. (That the rig turns about its joint axis from
    # any start angle is tests/finger/test_finger_rig.py.)
    rig_cfg = FingerRigConfig(coulomb_friction=0.0, torque_noise_std=0.0, encoder_counts=2**30)
    m_tot = rig_cfg.link_mass + rig_cfg.payload_mass
    l_c = (rig_cfg.link_mass * rig_cfg.link_length / 2 + rig_cfg.payload_mass * rig_cfg.link_length) / m_tot
    tau_g = m_tot * rig_cfg.g_plane * l_c
    assert tau_g == pytest.approx(TAU_G, rel=0.01)
    J = rig_cfg.joint_inertia + rig_cfg.payload_mass * rig_cfg.link_length**2
    task = FingerTaskConfig(theta_start_deg=0.0, theta_end_deg=90.0, hold_before=0.1, move_time=0.5, hold_after=0.4)
    exp = FingerExperiment(FingerExperimentConfig(task=task, model=FingerModelConfig(joint_inertia=J,
                                                                                     gravity_torque_Nm=tau_g)))
    g, n = exp.cfg.controller, exp.t.size
    rig = SingleFingerRig(rig_cfg, exp.theta_d[0])
    pymunk_theta = np.zeros(n)
    for i in range(n):
        pymunk_theta[i], w = rig.encoder()
        if i < n - 1:
            rig.step(g.kP * (exp.theta_d[i] - pymunk_theta[i]) + g.kD * (exp.omega_d[i] - w))
    no_ff = np.zeros((n, 1))
    believed = simulate_finger(exp, no_ff, tau_g=tau_g)[:, 0]
    effect = np.max(np.abs(believed - simulate_finger(exp, no_ff, tau_g=0.0)[:, 0]))
    assert effect > 0.05
    assert np.max(np.abs(believed - pymunk_theta)) < 0.05 * effect


def _record(exp: FingerExperiment, ff: np.ndarray) -> TrialRecord:
    theta = simulate_finger(exp, ff[:, None])
    return TrialRecord(t=exp.t, signals={"error": exp.theta_d[:, None] - theta, "measured": theta}, metrics={})


def _campaign(exp, learner, n_trials):
    memory, errors = learner.initial(), []
    for k in range(1, n_trials + 1):
        rec = _record(exp, memory["feedforward"][:, 0])
        errors.append(float(np.sqrt(np.mean(rec.signals["error"] ** 2))))
        memory = learner.update(memory, rec, k)
    return np.array(errors), memory


def test_on_the_nonlinear_finger_the_ltv_law_beats_the_lti_law_on_the_model_at_rest():
    # Both norm-optimal (qe 1, s 1e-4, no Q-filter), from u = 0; trial 1's error is 0.142 rad RMS for both.
    # Measured RMS error, trials 2 and 3: LTV 9.8e-4, 1.8e-5; LTI linearised at rest at 20 deg 6.4e-3, 4.0e-4
    # (6.6x and 23x worse); LTI without gravity 1.1e-2, 1.1e-3. Asserted with margin: 3x and 5x.
    exp = _finger()
    plant = exp.plant_model()
    ltv, _ = _campaign(exp, build_norm_optimal_ltv(LinearisedNormOptimalConfig(q_filter=OFF), plant), 3)
    at_rest = dataclasses.replace(plant, lifted=plant.linearised(np.full((plant.n_samples, 1), exp.theta_d[0])))
    lti, _ = _campaign(exp, build_norm_optimal(NormOptimalConfig(q_filter=OFF), at_rest), 3)
    assert ltv[0] == lti[0] > 0.1
    assert ltv[1] < lti[1] / 3 and ltv[2] < lti[2] / 5
    assert ltv[2] < 1e-3 * ltv[0]


def test_the_model_is_refreshed_every_refresh_every_updates():
    exp = _finger()
    learner = build_norm_optimal_ltv(LinearisedNormOptimalConfig(refresh_every=3, q_filter=OFF), exp.plant_model())
    memory = learner.initial()
    measured = []
    for k in range(1, 6):
        rec = _record(exp, memory["feedforward"][:, 0])
        measured.append(rec.signals["measured"])
        memory = learner.update(memory, rec, k)
        refreshed_at = 1 + 3 * ((k - 1) // 3)  # updates 1, 4
        np.testing.assert_array_equal(memory["norm_optimal_ltv_trajectory"], measured[refreshed_at - 1])
        assert int(memory["norm_optimal_ltv_updates"]) == k


def test_a_resumed_learner_rebuilds_the_same_model_and_continues_bit_identically():
    exp = _finger()
    plant = exp.plant_model()
    cfg = LinearisedNormOptimalConfig(refresh_every=2, q_filter=QFilterConfig(cutoff_hz=20.0))
    _, straight = _campaign(exp, build_norm_optimal_ltv(cfg, plant), 5)  # one learner: its cache stays warm

    memory = build_norm_optimal_ltv(cfg, plant).initial()
    for k in range(1, 6):
        learner = build_norm_optimal_ltv(cfg, plant)  # a fresh process: only the saved memory carries over
        buf = io.BytesIO()
        np.savez(buf, **memory)
        buf.seek(0)
        with np.load(buf) as f:
            memory = {name: f[name] for name in f.files}
        memory = learner.update(memory, _record(exp, memory["feedforward"][:, 0]), k)
    assert set(memory) == set(straight)
    for name in straight:
        assert memory[name].dtype == straight[name].dtype and memory[name].shape == straight[name].shape
        assert memory[name].tobytes() == straight[name].tobytes(), name


@pytest.mark.parametrize("key, value", [("refresh_every", 0), ("qe", 0.0), ("s", 0.0), ("name", "norm_optimal")])
def test_a_bad_value_is_refused_naming_its_key(key, value):
    with pytest.raises(ConfigError, match=re.escape(f"config key 'learner.{key}'")):
        typed_section({key: value}, LinearisedNormOptimalConfig, "learner")


def test_a_plant_without_a_linearisation_is_refused_naming_the_law(monkeypatch):
    monkeypatch.setitem(registry._REGISTRY, "norm_optimal_ltv", NORM_OPTIMAL_LTV)
    lti_only = PlantModel(n_samples=20, n_inputs=1, dt=0.01, shift=1, lifted=np.eye(19))
    with pytest.raises(ConfigError) as e:
        make_learner(LinearisedNormOptimalConfig(), lti_only)
    assert "config key 'learner.name'" in str(e.value) and "declares no linearisation" in str(e.value)
    assert "norm_optimal" in str(e.value).split("allowed:")[1]


def test_the_finger_refuses_a_negative_gravity_torque():
    with pytest.raises(ConfigError, match=re.escape("config key 'model.gravity_torque_Nm'")):
        typed_section({"gravity_torque_Nm": -0.1}, FingerModelConfig, "model")
