"""Desired joint trajectories of the hand (SPEC §2): cubic fingertip paths and inverse kinematics.

Fingertip path (each finger's local frame), rest to rest over [t0, tf]:

    p(t) = p0 + (pf - p0) (3 s^2 - 2 s^3),   s = (t - t0)/(tf - t0)         (cubic with zero end velocities)

Joint references q_d(t) = IK(p(t)) by the finger's IK rule (:mod:`ilcframe.hand.model`). Velocities and
accelerations follow from the (augmented) Jacobian, not from finite differences:

    J_a(q) qd_d = [pd; 0],    J_a(q) qdd_d = [pdd - Jdot qd_d; 0],

where J_a is the tip Jacobian, stacked for a 3-link finger with the coupling row (0, -r, 1) of q3 = r q2.
A reference outside the joint limits raises :class:`~ilcframe.errors.JointLimitError` naming finger, joint and time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import JointLimitError
from ilcframe.hand.model import Finger
from ilcframe.hand.planar_chain import PlanarChain, SingularJacobianError
from ilcframe.hand.signal import UniformSignal


def cubic_path(p0: np.ndarray, pf: np.ndarray, t0: float, tf: float, t: np.ndarray):
    """Rest-to-rest cubic from p0 to pf (each (d,)) at times t (N,): (p, pd, pdd), each (N, d)."""
    T = tf - t0
    s = np.clip((np.asarray(t, float) - t0) / T, 0.0, 1.0)[:, None]
    dp = np.asarray(pf, float) - np.asarray(p0, float)
    p = p0 + dp * (3 * s**2 - 2 * s**3)
    pd = dp * (6 * s - 6 * s**2) / T
    pdd = dp * (6 - 12 * s) / T**2
    return p, pd, pdd


@dataclass(frozen=True)
class JointReference:
    """Desired joint motion of one finger on a uniform grid: t (N,), q, qd, qdd (N, n) rad, rad/s, rad/s^2."""

    finger: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tip: np.ndarray  # (N, 2) desired fingertip path, m

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def z(self) -> np.ndarray:
        """SPEC eq. 6's desired state z = [q_d; qd_d], (N, 2n)."""
        return np.concatenate([self.q, self.qd], axis=1)

    def signal(self) -> UniformSignal:
        """[q_d, qd_d, qdd_d] (N, 3n) as an interpolating signal."""
        return UniformSignal(self.t[0], self.dt, np.concatenate([self.q, self.qd, self.qdd], axis=1))


def _augmented_jacobian(finger: Finger, chain: PlanarChain, q: np.ndarray, ratio: float | None) -> np.ndarray:
    jac = chain.tip_jacobian(q)  # (N, 2, n)
    if finger.n == 2:
        return jac
    row = np.zeros((q.shape[0], 1, finger.n))
    row[:, 0, 1] = -ratio
    row[:, 0, 2] = 1.0
    return np.concatenate([jac, row], axis=1)


def finger_reference(finger: Finger, t0: float, tf: float, dt: float) -> JointReference:
    """The desired joint trajectory of ``finger`` on t0, t0 + dt, ..., tf, limits checked."""
    n_steps = round((tf - t0) / dt)
    t = t0 + dt * np.arange(n_steps + 1)
    p, pd, pdd = cubic_path(finger.tip_start, finger.tip_end, t0, tf, t)
    q = finger.ik(p)
    check_limits(finger, t, q)
    chain = finger.chain()
    ja = _augmented_jacobian(finger, chain, q, finger.coupling_ratio)
    cond = np.linalg.cond(ja)
    if np.any(cond > 1e8):
        k = int(np.argmax(cond))
        raise SingularJacobianError(
            f"finger {finger.name}: the IK Jacobian is singular (cond {cond[k]:.2e}) at t = {t[k]:.3f} s; "
            "move the tip path away from the workspace boundary"
        )
    pad = np.zeros((t.size, ja.shape[1] - 2))
    qd = np.linalg.solve(ja, np.concatenate([pd, pad], axis=1)[..., None])[..., 0]
    acc = pdd - chain.tip_bias_acceleration(q, qd)
    qdd = np.linalg.solve(ja, np.concatenate([acc, pad], axis=1)[..., None])[..., 0]
    return JointReference(finger=finger.name, t=t, q=q, qd=qd, qdd=qdd, tip=p)


def check_limits(finger: Finger, t: np.ndarray, q: np.ndarray, tol: float = 1e-9) -> None:
    """Raise JointLimitError at the first sample where q (N, n) leaves [q_min, q_max]."""
    below = q < finger.q_min - tol
    above = q > finger.q_max + tol
    bad = below | above
    if not bad.any():
        return
    k, j = np.argwhere(bad)[0]
    lo, hi = np.degrees(finger.q_min[j]), np.degrees(finger.q_max[j])
    raise JointLimitError(
        f"finger {finger.name}: joint {j + 1} (q{j + 1}) reference = {np.degrees(q[k, j]):.2f} deg at "
        f"t = {t[k]:.3f} s leaves its limits [{lo:g}, {hi:g}] deg; change the fingertip start/end or the limits"
    )


def hand_references(hand) -> dict[str, JointReference]:
    """References of every finger of ``hand`` (:class:`~ilcframe.hand.model.Hand`) on its reference grid."""
    return {name: finger_reference(f, hand.t0, hand.tf, hand.reference_dt) for name, f in hand.fingers.items()}
