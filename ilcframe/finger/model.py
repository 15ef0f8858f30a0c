"""The controller's linear model of the ``finger`` loop, lifted over a trial (for norm-optimal ILC and analysis).

The nominal finger the learner believes in: a rigid link of inertia J (rotor + link, no payload) with viscous
friction b and no gravity, driven by the PD law of SPEC eq. 6 computed at the control instants and held over each
control period dt:

    J thetadd = tau - b thetad                          (continuous plant, state x = [theta, thetad])
    x[i+1] = Ad x[i] + Bd tau[i]                         (exact zero-order-hold discretisation)
    tau[i] = kP (theta_d[i] - theta[i]) + kD (thetad_d[i] - thetad[i]) + u_ff[i]
    =>  x[i+1] = (Ad - Bd K) x[i] + Bd u_ff[i] + (reference terms),   K = [kP, kD],   y = theta

The feedforward reaches theta one sample later (relative degree 1), so the lifted map from u_ff(0..N-2) to
theta(1..N-1) is the lower-triangular Toeplitz matrix of the Markov parameters C A_cl^(j-1) Bd (``lifted_matrix``
with ``relative_degree_shift=1``). The error then obeys e_{k+1} = e_k - G (u_{k+1} - u_k) on the model; the real
rig adds gravity, Coulomb friction and the payload, which is exactly what the learning must absorb.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import cont2discrete

from ilcframe.learning.lifted import lifted_matrix


def closed_loop_model(J: float, b: float, kP: float, kD: float, dt: float):
    """(A_cl, B, C, D) of the sampled PD loop from feedforward torque to joint angle; A_cl (2, 2)."""
    A = np.array([[0.0, 1.0], [0.0, -b / J]])
    B = np.array([[0.0], [1.0 / J]])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    K = np.array([[kP, kD]])
    return Ad - Bd @ K, Bd, np.array([[1.0, 0.0]]), np.zeros((1, 1))


def lifted_closed_loop(J: float, b: float, kP: float, kD: float, dt: float, n_samples: int) -> np.ndarray:
    """G (N-1, N-1): u_ff(0..N-2) -> theta(1..N-1) of the sampled PD loop."""
    A, B, C, D = closed_loop_model(J, b, kP, kD, dt)
    return lifted_matrix(A, B, C, D, n_samples - 1, relative_degree_shift=1)
