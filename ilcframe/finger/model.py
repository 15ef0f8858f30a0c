"""The controller's linear model of the ``finger`` loop, lifted over a trial (for norm-optimal ILC and analysis).

The nominal finger the learner believes in: a rigid link of inertia J (rotor + link, no payload) with viscous
friction b and (in the LTI model) no gravity, driven by the PD law of SPEC eq. 6 computed at the control instants
and held over each control period dt:

    J thetadd = tau - b thetad                          (continuous plant, state x = [theta, thetad])
    x[i+1] = Ad x[i] + Bd tau[i]                         (exact zero-order-hold discretisation)
    tau[i] = kP (theta_d[i] - theta[i]) + kD (thetad_d[i] - thetad[i]) + u_ff[i]
    =>  x[i+1] = (Ad - Bd K) x[i] + Bd u_ff[i] + (reference terms),   K = [kP, kD],   y = theta

The feedforward reaches theta one sample later (relative degree 1), so the lifted map from u_ff(0..N-2) to
theta(1..N-1) is the lower-triangular Toeplitz matrix of the Markov parameters C A_cl^(j-1) Bd (``lifted_matrix``
with ``relative_degree_shift=1``). The error then obeys e_{k+1} = e_k - G (u_{k+1} - u_k) on the model; the real
rig adds gravity, Coulomb friction and the payload, which is exactly what the learning must absorb.

With gravity believed, the link's weight acts as in the Pymunk rig (:mod:`ilcframe.finger.rig`: gravity along -y
in the plate's plane, the encoder reporting the body angle theta from +x towards +y, the centre of mass on the
link's axis), a torque -tau_g cos(theta) with tau_g = m g l_c >= 0:

    J thetadd = tau - b thetad - tau_g cos(theta)

nonlinear in theta. Along a trial's angles theta(0..N-1) its linearisation over sample interval i (from i to i+1)
is taken at the interval's midpoint angle thetam_i = (theta(i) + theta(i+1)) / 2, second-order accurate in dt
(against finite differences of the nonlinear loop on a 0.5 s, 20 -> 110 deg move at dt = 5 ms: 1.7e-5 of max|G|,
where the interval's first angle gives 6e-4):

    d/dt [dtheta, dthetad] = A_i [dtheta, dthetad] + [0, 1/J] dtau,   A_i = [[0, 1], [tau_g sin(thetam_i) / J, -b / J]]
    (Ad_i, Bd_i) = zero-order hold of (A_i, [0, 1/J]) over dt,         A_cl,i = Ad_i - Bd_i K

and the lifted time-varying G (N-1, N-1) of u_ff(0..N-2) -> theta(1..N-1) is
``lifted_ltv(A_cl, Bd, C, 0, shift=1)`` (:mod:`ilcframe.learning.linearised`). tau_g sin(theta) > 0 (the link
above the horizontal) is a negative spring; with tau_g = 0 every A_i is the LTI model's and G = lifted_closed_loop.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm
from scipy.signal import cont2discrete

from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.linearised import lifted_ltv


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


def linearised_steps(J: float, b: float, kP: float, kD: float, dt: float, tau_g: float,
                     theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A_cl (N-1, 2, 2), Bd (N-1, 2, 1)): the sampled PD loop linearised over each interval of the angles theta (N,)
    at its midpoint angle (module docstring)."""
    mid = 0.5 * (theta[:-1] + theta[1:])
    aug = np.zeros((mid.size, 3, 3))  # expm([[A_i, B], [0, 0]] dt) = [[Ad_i, Bd_i], [0, 1]]
    aug[:, 0, 1] = 1.0
    aug[:, 1, 0] = tau_g * np.sin(mid) / J
    aug[:, 1, 1] = -b / J
    aug[:, 1, 2] = 1.0 / J
    E = expm(aug * dt)
    Ad, Bd = E[:, :2, :2], E[:, :2, 2:]
    return Ad - Bd @ np.array([[kP, kD]]), Bd


def linearised_closed_loop(J: float, b: float, kP: float, kD: float, dt: float, tau_g: float,
                           theta: np.ndarray) -> np.ndarray:
    """G (N-1, N-1): u_ff(0..N-2) -> theta(1..N-1) of the sampled PD loop around the finger with gravity torque
    tau_g cos(theta), linearised along the angles theta (N,) or (N, 1) of a trial."""
    theta = np.asarray(theta, dtype=float).reshape(-1)
    if theta.size < 2:
        raise ValueError(f"a trajectory of {theta.size} samples has no interval to linearise over")
    A_cl, Bd = linearised_steps(J, b, kP, kD, dt, tau_g, theta)
    # lifted_ltv takes N matrices; the last interval's never enters G (x(N) lies beyond the trial): repeated
    A_cl, Bd = np.concatenate([A_cl, A_cl[-1:]]), np.concatenate([Bd, Bd[-1:]])
    return lifted_ltv(A_cl, Bd, np.array([[1.0, 0.0]]), None, shift=1)
