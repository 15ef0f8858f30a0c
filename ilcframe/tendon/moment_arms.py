"""Moment-arm matrix M(theta) (3 x 7, metres) of the index finger: joint torques T = M(theta) F (SPEC §3 eq. 2).

Two variants (``finger.moment_arms``):

- ``constant``: the table ``finger.moment_arms_mm`` (default ACC 2011 at theta = 0), independent of posture.
- ``posture``: the planar ACC 2011 Table I model. With th1 = theta1 - mcp_offset (assumed), th2, th3 and
  g(a) = (sin a - a) / (2 sin^2 a) (g(0) = 0; singular at a = ±pi)::

      FDP_i = d_i + y_i g(th_i)          FDS_i likewise at MCP and PIP, 0 at DIP
      RB = (0, -(b_RB + h_RB th2), -r_TE)      UB = (0, -(b_UB + h_UB th2), -r_TE)
      LU = (b_LU + h_LU th1, RB_2, RB_3) - FDP   UI = (b_UI + h_UI th1, UB_2, UB_3)   RI = (b_RI + h_RI th1, 0, 0)
      EC = (-r_EC, -w1 r_ES + w2 UB_2 + w3 RB_2, -(w2 + w3) r_TE)   EI = EC with -r_EI at the MCP

  At theta = (mcp_offset, 0, 0) this reproduces the constant ACC 2011 table.

Both scale every arm by ``finger.moment_arm_scale`` (a deliberate plant/model mismatch in the ILC experiment).
``matrix`` works on numpy arrays and torch tensors; ``dmatrix`` (numpy) gives dM/dtheta for the Jacobians.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ilcframe.tendon.chain import xp_of
from ilcframe.tendon.params import FingerParams

_MM = 1e-3


def _g(a: Any) -> Any:
    """g(a) = (sin a - a) / (2 sin^2 a), with its Taylor series -a/12 - 17 a^3/720 near 0."""
    xp = xp_of(a)
    small = xp.abs(a) < 1e-2
    safe = xp.where(small, 0.5 + 0.0 * a, a)
    s = xp.sin(safe)
    exact = (s - safe) / (2 * s * s)
    return xp.where(small, -a / 12 - 17 * a**3 / 720, exact)


def _dg(a: np.ndarray) -> np.ndarray:
    """g'(a) = ((cos a - 1) sin a - 2 (sin a - a) cos a) / (2 sin^3 a), series -1/12 - 17 a^2/240 near 0."""
    small = np.abs(a) < 1e-2
    safe = np.where(small, 0.5, a)
    s, c = np.sin(safe), np.cos(safe)
    exact = ((c - 1) * s - 2 * (s - safe) * c) / (2 * s**3)
    return np.where(small, -1 / 12 - 17 * a**2 / 240, exact)


class ConstantArms:
    """M independent of posture: the table ``moment_arms_mm`` times ``moment_arm_scale``."""

    posture_dependent = False

    def __init__(self, params: FingerParams):
        self.M = np.asarray(params.moment_arms_mm, dtype=float) * _MM * params.moment_arm_scale  # (3, 7)

    def matrix(self, theta: Any) -> Any:
        """M, shape (..., 3, 7) broadcast over theta's leading axes."""
        xp = xp_of(theta)
        M = self.M if xp is np else xp.as_tensor(self.M, dtype=theta.dtype)
        return M + 0.0 * theta[..., :1, None]

    def torque(self, theta: Any, F: Any) -> Any:
        """T = M F: F (..., 7) -> (..., 3)."""
        xp = xp_of(F)
        M = self.M.astype(F.dtype, copy=False) if xp is np else xp.as_tensor(self.M, dtype=F.dtype)
        return F @ M.T

    def dmatrix(self, theta: np.ndarray) -> np.ndarray:
        """dM/dtheta: (..., 3, 7, 3), all zero."""
        return np.zeros((*theta.shape[:-1], 3, 7, 3))


class PostureArms:
    """The ACC 2011 posture-dependent moment arms (formulas in the module docstring)."""

    posture_dependent = True

    def __init__(self, params: FingerParams):
        self.p = params.posture
        self.w = [float(v) for v in params.extensor_weights]
        self.offset = math.radians(params.mcp_offset_deg)
        self.scale = params.moment_arm_scale * _MM

    def matrix(self, theta: Any) -> Any:
        """M(theta), shape (..., 3, 7), metres."""
        xp = xp_of(theta)
        p, (w1, w2, w3) = self.p, self.w
        a1, a2, a3 = theta[..., 0] - self.offset, theta[..., 1], theta[..., 2]
        z = 0.0 * a1
        fdp = [p.fdp_d[0] + p.fdp_y[0] * _g(a1), p.fdp_d[1] + p.fdp_y[1] * _g(a2), p.fdp_d[2] + p.fdp_y[2] * _g(a3)]
        fds = [p.fds_d[0] + p.fds_y[0] * _g(a1), p.fds_d[1] + p.fds_y[1] * _g(a2), z]
        rb2, ub2, te = -(p.rb_b + p.rb_h * a2), -(p.ub_b + p.ub_h * a2), -p.te_r + z
        ext2 = -w1 * p.es_r + w2 * ub2 + w3 * rb2
        ext3 = -(w2 + w3) * p.te_r + z
        ec = [-p.ec_r + z, ext2, ext3]
        ei = [-p.ei_r + z, ext2, ext3]
        ri = [p.ri_b + p.ri_h * a1, z, z]
        ui = [p.ui_b + p.ui_h * a1, ub2, te]
        lu = [p.lu_b + p.lu_h * a1 - fdp[0], rb2 - fdp[1], te - fdp[2]]
        cols = [xp.stack(c, -1) for c in (fdp, fds, ec, ei, ri, ui, lu)]  # each (..., 3)
        return xp.stack(cols, -1) * self.scale

    def torque(self, theta: Any, F: Any) -> Any:
        """T = M(theta) F: theta (..., 3), F (..., 7) -> (..., 3)."""
        return (self.matrix(theta) @ F[..., None])[..., 0]

    def dmatrix(self, theta: np.ndarray) -> np.ndarray:
        """dM/dtheta: (..., 3, 7, 3) with [..., i, j, k] = d M_ij / d theta_k, metres/rad."""
        p, (_, w2, w3) = self.p, self.w
        a1, a2, a3 = theta[..., 0] - self.offset, theta[..., 1], theta[..., 2]
        d = np.zeros((*theta.shape[:-1], 3, 7, 3))
        g1, g2, g3 = _dg(a1), _dg(a2), _dg(a3)
        # d/d theta1: MCP row of FDP, FDS, RI, UI, LU
        d[..., 0, 0, 0] = p.fdp_y[0] * g1
        d[..., 0, 1, 0] = p.fds_y[0] * g1
        d[..., 0, 4, 0] = p.ri_h
        d[..., 0, 5, 0] = p.ui_h
        d[..., 0, 6, 0] = p.lu_h - p.fdp_y[0] * g1
        # d/d theta2: PIP row of FDP, FDS, the bands (UI, LU) and the extensor mechanism (EC, EI)
        d[..., 1, 0, 1] = p.fdp_y[1] * g2
        d[..., 1, 1, 1] = p.fds_y[1] * g2
        d[..., 1, 2, 1] = d[..., 1, 3, 1] = -w2 * p.ub_h - w3 * p.rb_h
        d[..., 1, 5, 1] = -p.ub_h
        d[..., 1, 6, 1] = -p.rb_h - p.fdp_y[1] * g2
        # d/d theta3: DIP row of FDP and LU
        d[..., 2, 0, 2] = p.fdp_y[2] * g3
        d[..., 2, 6, 2] = -p.fdp_y[2] * g3
        return d * self.scale


MOMENT_ARMS = {"constant": ConstantArms, "posture": PostureArms}


def make_moment_arms(params: FingerParams) -> ConstantArms | PostureArms:
    """The moment-arm model named by ``params.moment_arms``."""
    return MOMENT_ARMS[params.moment_arms](params)
