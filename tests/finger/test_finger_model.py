"""The finger's lifted model against Pymunk, its convergence analysis, and norm-optimal ILC on the real rig."""

from __future__ import annotations

import numpy as np
from _support import compose_config

from ilcframe.experiment import build_experiment
from ilcframe.finger.model import lifted_closed_loop
from ilcframe.finger.rig import FingerRigConfig, SingleFingerRig
from ilcframe.learning.convergence import analyze_convergence, pd_type_learning_matrix
from ilcframe.learning.norm_optimal import NormOptimalILC

J, B, KP, KD, DT, N = 5e-3, 0.05, 2.0, 0.1, 0.005, 401


def test_lifted_model_matches_the_pymunk_finger_without_the_unmodelled_effects():
    # Independent check: Pymunk's own integrator (1 ms semi-implicit Euler) on a rig with no payload, gravity,
    # Coulomb friction or noise vs the exact ZOH model. Tolerance 2 % of the peak response (measured 0.6 %).
    G = lifted_closed_loop(J, B, KP, KD, DT, N)
    cfg = FingerRigConfig(payload_mass=0.0, tilt_deg=90.0, coulomb_friction=0.0, torque_noise_std=0.0,
                          encoder_counts=2**30)
    rig = SingleFingerRig(cfg, 0.0)
    ff = np.zeros(N)
    ff[20:40], ff[150:160] = 0.5, -0.8
    theta = np.zeros(N)
    for i in range(N):
        theta[i], w = rig.encoder()
        if i < N - 1:
            rig.step(KP * (0.0 - theta[i]) + KD * (0.0 - w) + ff[i])
    pred = G @ ff[:-1]
    assert np.max(np.abs(pred - theta[1:])) < 0.02 * np.max(np.abs(theta))


def test_analysis_pd_type_converges_but_is_not_monotonic_norm_optimal_is():
    G = lifted_closed_loop(J, B, KP, KD, DT, N)
    pd = analyze_convergence(G, pd_type_learning_matrix(N - 1, 1.0, 1.5))
    # rho(I - LG) = |1 - (kLP + kLD) g1| < 1 with g1 = G[0, 0]: asymptotic convergence on the model ...
    assert pd.converges and abs(pd.spectral_radius - abs(1 - 2.5 * G[0, 0])) < 1e-9
    assert not pd.monotonic  # ... but no monotonic convergence: the reason the finger uses a Q-filter
    no = NormOptimalILC(G, 1.0, 1e-4, shift=1)
    rep = analyze_convergence(G, no.learning_matrix)
    assert rep.error_monotonic and rep.spectral_radius < 1


def test_norm_optimal_finger_learns_fast_on_the_mismatched_rig():
    cfg = compose_config(["experiment=finger", "learner.name=norm_optimal", "learner.q_filter.cutoff_hz=null"])
    exp = build_experiment(cfg)
    memory = exp.learner.initial()
    errs = []
    for k in range(1, 7):
        rec = exp.run_trial(memory, k, np.random.default_rng(k))
        errs.append(rec.metrics["rms_joint_error_rad"])
        memory = exp.learner.update(memory, rec, k)
    # measured: 0.091 -> 0.00022 rad in 6 trials (~400x) although the model lacks payload, gravity, Coulomb
    assert errs[-1] < errs[0] / 50
