"""Rigid-body part of the index finger: a planar 3-link chain with point masses at the distal link ends (SPEC §3).

Joint angles theta = (MCP, PIP, DIP) are relative; the masses m_i sit at the distal end of link i (no gravity).
With mu1 = (m1+m2+m3) l1^2, mu2 = (m2+m3) l2^2, mu3 = m3 l3^2, mu4 = (m2+m3) l1 l2, mu5 = m3 l2 l3, mu6 = m3 l1 l3
and c2 = cos theta2, c3 = cos theta3, c23 = cos(theta2 + theta3) (s likewise), the Lagrangian gives

    I11 = mu1 + mu2 + mu3 + 2 mu4 c2 + 2 mu5 c3 + 2 mu6 c23     I22 = mu2 + mu3 + 2 mu5 c3
    I12 = mu2 + mu3 + 2 mu5 c3 + mu4 c2 + mu6 c23                I23 = mu3 + mu5 c3
    I13 = mu3 + mu5 c3 + mu6 c23                                 I33 = mu3

    h1 = -mu4 s2 d2 (2 d1 + d2) - mu5 s3 d3 (2 d1 + 2 d2 + d3) - mu6 s23 (d2 + d3)(2 d1 + d2 + d3)
    h2 =  mu4 s2 d1^2 - mu5 s3 d3 (2 d1 + 2 d2 + d3) + mu6 s23 d1^2
    h3 =  mu5 s3 (d1 + d2)^2 + mu6 s23 d1^2

(d = thetadot), so that I(theta) thetaddot + h(theta, thetadot) = joint torques. Neither depends on theta1.

The value functions work on numpy arrays and on torch tensors alike (the deep FBSDE trains through them);
the derivative functions are numpy only. Leading axes broadcast: theta, thetadot have shape (..., 3).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def xp_of(a: Any) -> Any:
    """The array module of ``a``: torch for a torch tensor, else numpy (torch is never imported here)."""
    if type(a).__module__.startswith("torch"):
        import torch

        return torch
    return np


def chain_mu(lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """The six inertia constants mu1..mu6, kg·m², from link lengths (3,) m and point masses (3,) kg."""
    l1, l2, l3 = (float(v) for v in lengths)
    m1, m2, m3 = (float(v) for v in masses)
    return np.array(
        [(m1 + m2 + m3) * l1**2, (m2 + m3) * l2**2, m3 * l3**2, (m2 + m3) * l1 * l2, m3 * l2 * l3, m3 * l1 * l3]
    )


def chain_trig(theta: Any) -> tuple[Any, ...]:
    """(c2, s2, c3, s3, c23, s23) of theta (..., 3), each (...); four transcendental calls (the rollouts' cost)."""
    xp = xp_of(theta)
    t2, t3 = theta[..., 1], theta[..., 2]
    c2, s2, c3, s3 = xp.cos(t2), xp.sin(t2), xp.cos(t3), xp.sin(t3)
    return c2, s2, c3, s3, c2 * c3 - s2 * s3, s2 * c3 + c2 * s3


def inertia_entries(theta: Any, mu: np.ndarray, trig: tuple[Any, ...] | None = None) -> tuple[Any, ...]:
    """The six distinct entries (I11, I12, I13, I22, I23, I33) of I(theta), each of shape (...)."""
    c2, _, c3, _, c23, _ = chain_trig(theta) if trig is None else trig
    m1, m2, m3, m4, m5, m6 = (float(v) for v in mu)
    i33 = m3 + 0.0 * c2
    i23 = m3 + m5 * c3
    i22 = i23 + m2 + m5 * c3
    i13 = i23 + m6 * c23
    i12 = i22 + m4 * c2 + m6 * c23
    i11 = i12 + m1 + m4 * c2 + m6 * c23
    return i11, i12, i13, i22, i23, i33


def sym3(e: tuple[Any, ...]) -> Any:
    """Stack six entries (a11, a12, a13, a22, a23, a33) into symmetric matrices of shape (..., 3, 3)."""
    a11, a12, a13, a22, a23, a33 = e
    xp = xp_of(a11)
    rows = [xp.stack([a11, a12, a13], -1), xp.stack([a12, a22, a23], -1), xp.stack([a13, a23, a33], -1)]
    return xp.stack(rows, -2)


def inertia(theta: Any, mu: np.ndarray) -> Any:
    """I(theta), shape (..., 3, 3), kg·m²."""
    return sym3(inertia_entries(theta, mu))


def coriolis_terms(dtheta: Any, mu: np.ndarray, trig: tuple[Any, ...]) -> tuple[Any, Any, Any]:
    """(h1, h2, h3), each (...), from thetadot (..., 3) and :func:`chain_trig`."""
    _, s2, _, s3, _, s23 = trig
    d1, d2, d3 = dtheta[..., 0], dtheta[..., 1], dtheta[..., 2]
    _, _, _, m4, m5, m6 = (float(v) for v in mu)
    d12 = d1 + d2
    a = m5 * s3 * d3 * (d12 + d12 + d3)
    m6d1 = m6 * s23 * d1 * d1
    h1 = -m4 * s2 * d2 * (d1 + d12) - a - m6 * s23 * (d2 + d3) * (d1 + d12 + d3)
    h2 = m4 * s2 * d1 * d1 - a + m6d1
    h3 = m5 * s3 * d12 * d12 + m6d1
    return h1, h2, h3


def coriolis(theta: Any, dtheta: Any, mu: np.ndarray) -> Any:
    """Coriolis/centripetal torques h(theta, thetadot), shape (..., 3), N·m."""
    return xp_of(theta).stack(coriolis_terms(dtheta, mu, chain_trig(theta)), -1)


def solve_sym3(e: tuple[Any, ...], w: Any) -> Any:
    """Solve A v = w for symmetric 3x3 A given by its six entries (each (...)); w (..., 3) -> v (..., 3).

    Closed-form adjugate: much faster than a batched LAPACK call for thousands of tiny systems (MPPI rollouts).
    """
    a, b, c, d, e_, f = e
    xp = xp_of(w)
    c11 = d * f - e_ * e_
    c12 = c * e_ - b * f
    c13 = b * e_ - c * d
    c22 = a * f - c * c
    c23 = b * c - a * e_
    c33 = a * d - b * b
    inv_det = 1.0 / (a * c11 + b * c12 + c * c13)
    w1, w2, w3 = w[..., 0], w[..., 1], w[..., 2]
    v1 = (c11 * w1 + c12 * w2 + c13 * w3) * inv_det
    v2 = (c12 * w1 + c22 * w2 + c23 * w3) * inv_det
    v3 = (c13 * w1 + c23 * w2 + c33 * w3) * inv_det
    return xp.stack([v1, v2, v3], -1)


def inv_sym3(K: np.ndarray) -> np.ndarray:
    """Inverse of symmetric 3x3 matrices (..., 3, 3) by the adjugate (no LAPACK call per tiny matrix)."""
    a, b, c = K[..., 0, 0], K[..., 0, 1], K[..., 0, 2]
    d, e, f = K[..., 1, 1], K[..., 1, 2], K[..., 2, 2]
    c11, c12, c13 = d * f - e * e, c * e - b * f, b * e - c * d
    c22, c23, c33 = a * f - c * c, b * c - a * e, a * d - b * b
    inv_det = 1.0 / (a * c11 + b * c12 + c * c13)
    return sym3((c11, c12, c13, c22, c23, c33)) * inv_det[..., None, None]


def dense_forms(mu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """I and h as a few dense products (fewer, larger operations: the form autograd is fast on).

    I(theta) = A0 + [c2, c3, c23] @ A  with A (3, 9) the flattened 3x3 coefficient matrices of c2, c3, c23;
    h_i = sum_t trig_t thetadot^T P_{t,i} thetadot, trig = (s2, s3, s23), P (9, 9) mapping the flattened outer
    product thetadot thetadot^T to the (t, i) quadratic forms. Returns (A0 (3, 3), A (3, 9), P (9, 9)).
    Used by :meth:`TendonFinger.step_dense`; tests check it against the entry-wise forms above.
    """
    m1, m2, m3, m4, m5, m6 = (float(v) for v in mu)
    A0 = np.array([[m1 + m2 + m3, m2 + m3, m3], [m2 + m3, m2 + m3, m3], [m3, m3, m3]])
    A2 = np.array([[2 * m4, m4, 0], [m4, 0, 0], [0, 0, 0]])
    A3 = np.array([[2 * m5, 2 * m5, m5], [2 * m5, 2 * m5, m5], [m5, m5, 0]])
    A23 = np.array([[2 * m6, m6, m6], [m6, 0, 0], [m6, 0, 0]])
    e11 = np.zeros((3, 3))
    e11[0, 0] = 1.0
    P = np.zeros((3, 3, 3, 3))  # [trig t, output i, j, k]
    P[0, 0] = -m4 * np.array([[0, 1, 0], [1, 1, 0], [0, 0, 0]])
    P[0, 1] = m4 * e11
    P[1, 0] = P[1, 1] = -m5 * np.array([[0, 0, 1], [0, 0, 1], [1, 1, 1]])
    P[1, 2] = m5 * np.array([[1, 1, 0], [1, 1, 0], [0, 0, 0]])
    P[2, 0] = -m6 * np.array([[0, 1, 1], [1, 1, 1], [1, 1, 1]])
    P[2, 1] = P[2, 2] = m6 * e11
    A = np.stack([A2.reshape(9), A3.reshape(9), A23.reshape(9)])
    return A0, A, P.reshape(9, 9).T  # rows: flattened (j, k) of thetadot thetadot^T; columns: (t, i)


def dense_derivatives(
    theta: np.ndarray, dtheta: np.ndarray, forms: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> tuple[np.ndarray, ...]:
    """I, h and their derivatives from :func:`dense_forms` (numpy; leading axes broadcast).

    Returns I (..., 3, 3), h (..., 3), dI (..., 3, 3, 3) with [..., i, j, k] = dI_ij/dtheta_k,
    dh_dtheta (..., 3, 3) and dh_dthetadot (..., 3, 3) with [..., i, k] = dh_i/dx_k. Uses d(c2)/dtheta2 = -s2,
    d(s23)/dtheta2 = c23 etc. and, P being symmetric, dh_i/dthetadot = 2 sum_t trig_t P_{t,i} thetadot.
    """
    A0, A, P = forms
    lead = theta.shape[:-1]
    c2, s2, c3, s3, c23, s23 = chain_trig(theta)
    cs = np.stack([c2, c3, c23], -1)
    ss = np.stack([s2, s3, s23], -1)
    Am = A.reshape(3, 3, 3)  # [t, i, j] coefficient matrices of c2, c3, c23
    I = A0 + np.einsum("...t,tij->...ij", cs, Am)
    Pm = P.T.reshape(3, 3, 3, 3)  # [t, i, j, k]
    Pd = np.einsum("tijk,...k->...tij", Pm, dtheta)  # P_{t,i} thetadot
    quad = np.einsum("...tij,...j->...ti", Pd, dtheta)  # thetadot^T P_{t,i} thetadot
    h = np.einsum("...t,...ti->...i", ss, quad)
    dI = np.zeros((*lead, 3, 3, 3))
    dI[..., 1] = -s2[..., None, None] * Am[0] - s23[..., None, None] * Am[2]
    dI[..., 2] = -s3[..., None, None] * Am[1] - s23[..., None, None] * Am[2]
    dh_dth = np.zeros((*lead, 3, 3))
    dh_dth[..., 1] = c2[..., None] * quad[..., 0, :] + c23[..., None] * quad[..., 2, :]
    dh_dth[..., 2] = c3[..., None] * quad[..., 1, :] + c23[..., None] * quad[..., 2, :]
    dh_dd = 2 * np.einsum("...t,...tij->...ij", ss, Pd)
    return I, h, dI, dh_dth, dh_dd
