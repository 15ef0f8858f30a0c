"""Planar serial chains of cylindrical links: kinematics and Lagrangian dynamics (SPEC §2, eqs. 1–5 and 21).

Notation. Joint angles q (n,) are relative (q_k is link k's angle to link k-1); absolute link angles are
theta = T q with T the lower-triangular matrix of ones, so theta_a = q_1 + ... + q_a. Link a has length L_a,
mass m_a, centre of mass at distance lc_a = com_fraction * L_a from its proximal joint and centroidal inertia
I_a. u(th) = (cos th, sin th), u'(th) = (-sin th, cos th).

Centre of mass of link k:  p_k = sum_a r_ka u(theta_a),   r_ka = L_a (a < k), lc_k (a = k), 0 (a > k).

Kinetic energy  T = 1/2 theta_dot^T H(theta) theta_dot,   H_ab = W_ab cos(theta_a - theta_b) + delta_ab I_a,
with the constant matrix W_ab = sum_k m_k r_ka r_kb. In joint coordinates

    M(q)   = T^T H(Tq) T                                                     (inertia matrix, SPD)
    C(q,qd) = T^T c,    c_a = sum_b W_ab sin(theta_a - theta_b) theta_dot_b^2   (Coriolis/centripetal vector)
    G(q)   = T^T dV/dtheta,   V = -sum_k m_k g . p_k,   dV/dtheta_a = -w_a g . u'(theta_a),  w_a = sum_k m_k r_ka

and the equations of motion are  M(q) qdd + C(q, qd) + G(q) = tau  (SPEC eq. 2 with N = C + G).
:meth:`PlanarChain.christoffel` gives the same C as C(q, qd) = Cmat(q, qd) qd with Christoffel symbols of the first
kind from the analytic dM/dq, for the tests and for the skew-symmetry property.

Link inertia (SPEC eq. 21): I_zz = 1/4 m R^2 + 1/3 m L^2. The 1/3 m L^2 term is the inertia of a rod about its end,
so by default (``inertia_about="joint"``) I_zz is read as the inertia about the proximal joint axis and the centroidal
inertia used above is I_zz - m lc^2 (= 1/4 m R^2 + 1/12 m L^2 for lc = L/2). ``inertia_about="com"`` takes I_zz as the
centroidal inertia literally (then the link is heavier in rotation than a uniform cylinder).

Gravity is a vector g (2,) in the chain's base frame, m/s^2 (configurable; zero turns it off).

Inverse kinematics: a 2-link chain has two elbow branches (chosen by sign, or by the joint limits); a 3-link chain is
redundant for a 2-D tip position and is resolved by the coupling q3 = r q2 (r = 2/3, the human DIP/PIP coupling,
by default), solved by bisection on the tip distance, which is monotone in q2 on the bracket used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError, IlcError

INERTIA_REFERENCES = ("joint", "com")


class KinematicsError(IlcError, ValueError):
    """A tip position cannot be reached by the chain (or by the chain under its IK rule)."""


class SingularJacobianError(IlcError, ArithmeticError):
    """The (augmented) tip Jacobian is singular where a velocity or acceleration must be resolved."""


@dataclass(frozen=True)
class ChainParams:
    """Geometry and mass of one planar chain. SI units.

    lengths, masses: (n,) link lengths (m) and masses (kg); radius: link cylinder radius R (m);
    com_fraction: centre of mass position along the link (0.5: uniform cylinder);
    inertia_about: "joint" or "com", where SPEC eq. 21's I_zz is taken about (see module docstring);
    gravity: (2,) gravity vector in the chain's base frame, m/s^2.
    """

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    radius: float = 0.010
    com_fraction: float = 0.5
    inertia_about: str = "joint"
    gravity: tuple[float, float] = (0.0, -9.81)
    name: str = "chain"

    def __post_init__(self) -> None:
        n = len(self.lengths)
        where = self.name
        if n < 1 or len(self.masses) != n:
            raise ConfigError(f"{where}.masses", f"need one mass per link ({n} lengths, {len(self.masses)} masses)")
        if any(v <= 0 for v in self.lengths):
            raise ConfigError(f"{where}.lengths", f"link lengths must be > 0, got {list(self.lengths)}")
        if any(v <= 0 for v in self.masses):
            raise ConfigError(f"{where}.masses", f"link masses must be > 0, got {list(self.masses)}")
        if self.radius < 0:
            raise ConfigError(f"{where}.radius", f"must be >= 0, got {self.radius}")
        if not 0.0 < self.com_fraction <= 1.0:
            raise ConfigError(f"{where}.com_fraction", f"must be in (0, 1], got {self.com_fraction}")
        if self.inertia_about not in INERTIA_REFERENCES:
            raise ConfigError(f"{where}.inertia_about", f"unknown {self.inertia_about!r}", "joint, com")
        if len(self.gravity) != 2:
            raise ConfigError(f"{where}.gravity", f"must be a 2-vector, got {list(self.gravity)}")

    @property
    def n(self) -> int:
        return len(self.lengths)

    def scaled(self, mass_scale: float = 1.0, length_scale: float = 1.0) -> ChainParams:
        """A copy with all masses and lengths multiplied (for a plant that differs from the model)."""
        return ChainParams(
            lengths=tuple(length_scale * v for v in self.lengths),
            masses=tuple(mass_scale * v for v in self.masses),
            radius=self.radius,
            com_fraction=self.com_fraction,
            inertia_about=self.inertia_about,
            gravity=self.gravity,
            name=self.name,
        )


def link_inertia_eq21(mass: np.ndarray, length: np.ndarray, radius: float) -> np.ndarray:
    """SPEC eq. 21: I_zz = 1/4 m R^2 + 1/3 m L^2, shape like ``mass``."""
    return 0.25 * mass * radius**2 + mass * length**2 / 3.0


@dataclass
class PlanarChain:
    """Kinematics and dynamics of one chain. All methods accept (n,) or batched (N, n) joint arrays."""

    params: ChainParams
    L: np.ndarray = field(init=False)
    m: np.ndarray = field(init=False)
    lc: np.ndarray = field(init=False)
    I_com: np.ndarray = field(init=False)
    T: np.ndarray = field(init=False)
    W: np.ndarray = field(init=False)
    w: np.ndarray = field(init=False)
    g: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        p = self.params
        n = p.n
        self.L = np.asarray(p.lengths, float)
        self.m = np.asarray(p.masses, float)
        self.lc = p.com_fraction * self.L
        i_zz = link_inertia_eq21(self.m, self.L, p.radius)
        self.I_com = i_zz - self.m * self.lc**2 if p.inertia_about == "joint" else i_zz
        if np.any(self.I_com <= 0):
            raise ConfigError(f"{p.name}.com_fraction", "gives a non-positive centroidal inertia", "0.5 or nearby")
        self.T = np.tril(np.ones((n, n)))
        r = np.zeros((n, n))  # r[k, a]
        for k in range(n):
            r[k, :k] = self.L[:k]
            r[k, k] = self.lc[k]
        self.W = np.einsum("k,ka,kb->ab", self.m, r, r)
        self.w = self.m @ r
        self.g = np.asarray(p.gravity, float)
        self._I_diag = np.diag(self.I_com)
        self._Tt = self.T.T.copy()
        self._memo_key: bytes = b""
        self._memo: tuple[np.ndarray, np.ndarray] = (np.zeros((n, n)), np.zeros(n))

    @property
    def n(self) -> int:
        return self.params.n

    # ----- kinematics -------------------------------------------------------------------------------------------
    def absolute_angles(self, q: np.ndarray) -> np.ndarray:
        """theta = T q, shape like q."""
        return np.cumsum(q, axis=-1)

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Base, joints and tip in the base frame: (..., n+1, 2); index 0 is the base (origin), n the tip."""
        th = self.absolute_angles(np.asarray(q, float))
        seg = self.L * np.stack([np.cos(th), np.sin(th)], axis=-1).swapaxes(-1, -2)  # (..., 2, n)
        pts = np.cumsum(seg, axis=-1).swapaxes(-1, -2)  # (..., n, 2)
        zero = np.zeros((*pts.shape[:-2], 1, 2))
        return np.concatenate([zero, pts], axis=-2)

    def tip(self, q: np.ndarray) -> np.ndarray:
        """Fingertip position (..., 2)."""
        th = self.absolute_angles(np.asarray(q, float))
        return np.stack([np.cos(th) @ self.L, np.sin(th) @ self.L], axis=-1)

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """d tip / dq, (..., 2, n): column j = sum_{a >= j} L_a u'(theta_a)."""
        th = self.absolute_angles(np.asarray(q, float))
        du = np.stack([-np.sin(th) * self.L, np.cos(th) * self.L], axis=-2)  # (..., 2, n)
        return du @ self.T

    def tip_bias_acceleration(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Jdot qd = -sum_a L_a u(theta_a) thetadot_a^2, (..., 2): tip acceleration = J qdd + Jdot qd."""
        th = self.absolute_angles(np.asarray(q, float))
        thd2 = self.absolute_angles(np.asarray(qd, float)) ** 2 * self.L
        return -np.stack([np.sum(np.cos(th) * thd2, -1), np.sum(np.sin(th) * thd2, -1)], axis=-1)

    # ----- dynamics ---------------------------------------------------------------------------------------------
    def _H(self, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = th[..., :, None] - th[..., None, :]
        return self.W * np.cos(d) + self._I_diag, self.W * np.sin(d)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), (..., n, n)."""
        h, _ = self._H(self.absolute_angles(np.asarray(q, float)))
        return self.T.T @ h @ self.T

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis/centripetal vector C(q, qd), (..., n)."""
        q = np.asarray(q, float)
        _, s = self._H(self.absolute_angles(q))
        thd2 = self.absolute_angles(np.asarray(qd, float)) ** 2
        return (s @ thd2[..., None])[..., 0] @ self.T

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity vector G(q) = dV/dq, (..., n)."""
        th = self.absolute_angles(np.asarray(q, float))
        dv = -self.w * (-self.g[0] * np.sin(th) + self.g[1] * np.cos(th))
        return dv @ self.T

    def bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), N(q, qd) = C + G) in one pass, (n, n) and (n,); the simulator's and controllers' hot path.

        The last result is memoised: a plant and a controller sharing this chain evaluate it once per state.
        """
        key = q.tobytes() + qd.tobytes()
        if key == self._memo_key:
            return self._memo
        self._memo_key = key
        self._memo = self._bias(q, qd)
        return self._memo

    def _bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th = np.cumsum(q)
        d = th[:, None] - th[None, :]
        h = self.W * np.cos(d) + self._I_diag
        thd = np.cumsum(qd)
        c = (self.W * np.sin(d)) @ (thd * thd)
        dv = self.w * (self.g[0] * np.sin(th) - self.g[1] * np.cos(th))
        return self._Tt @ h @ self.T, (c + dv) @ self.T

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd = M^-1 (tau - C - G), (n,)."""
        mm, nn = self.bias(q, qd)
        return np.linalg.solve(mm, tau - nn)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """tau = M qdd + C + G, (..., n) (batched over leading axes)."""
        mm = self.mass_matrix(q)
        return (mm @ np.asarray(qdd, float)[..., None])[..., 0] + self.coriolis(q, qd) + self.gravity(q)

    def mass_matrix_derivative(self, q: np.ndarray) -> np.ndarray:
        """dM/dq_k stacked as (n, n, n) [i, j, k] for one configuration q (n,) (analytic)."""
        th = self.absolute_angles(np.asarray(q, float))
        s = self.W * np.sin(th[:, None] - th[None, :])
        # dH_ab/dq_k = -W_ab sin(theta_a - theta_b) (T_ak - T_bk)
        dh = -s[:, :, None] * (self.T[:, None, :] - self.T[None, :, :])
        return np.einsum("ai,abk,bj->ijk", self.T, dh, self.T)

    def christoffel(self, q: np.ndarray, dM: np.ndarray | None = None) -> np.ndarray:
        """Christoffel symbols of the first kind Gamma[i, j, k] = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i).

        ``dM`` (n, n, n) [i, j, k] = dM_ij/dq_k may be given (e.g. by finite differences); else analytic.
        The Coriolis vector is C_i = sum_jk Gamma_ijk qd_j qd_k.
        """
        d = self.mass_matrix_derivative(q) if dM is None else np.asarray(dM, float)
        return 0.5 * (d + d.transpose(0, 2, 1) - d.transpose(2, 0, 1))

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Cmat(q, qd) (n, n) with Cmat qd = C(q, qd) and Mdot - 2 Cmat skew-symmetric."""
        return np.einsum("ijk,k->ij", self.christoffel(q), np.asarray(qd, float))

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total mechanical energy 1/2 qd^T M qd + V(q), (...,), J (V relative to the straight chain at the origin)."""
        q = np.asarray(q, float)
        qd = np.asarray(qd, float)
        kin = 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)
        th = self.absolute_angles(q)
        pot = -(self.w * (self.g[0] * np.cos(th) + self.g[1] * np.sin(th))).sum(-1)
        return kin + pot


# ----- inverse kinematics -------------------------------------------------------------------------------------
def ik_two_link(tip: np.ndarray, lengths: np.ndarray, elbow: float) -> np.ndarray:
    """Analytic IK of a 2-link chain: tip (N, 2) -> q (N, 2); ``elbow`` +1 or -1 is the sign of q2."""
    tip = np.atleast_2d(np.asarray(tip, float))
    l1, l2 = float(lengths[0]), float(lengths[1])
    d2 = np.sum(tip**2, axis=-1)
    c2 = (d2 - l1**2 - l2**2) / (2 * l1 * l2)
    bad = np.flatnonzero((c2 > 1 + 1e-12) | (c2 < -1 - 1e-12))
    if bad.size:
        raise KinematicsError(
            f"tip {tip[bad[0]].tolist()} is out of reach of links {l1}, {l2} (sample {bad[0]}); "
            "move the tip start/end inside the workspace"
        )
    q2 = np.sign(elbow) * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(tip[:, 1], tip[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=-1)


def coupled_reach(q2: np.ndarray, lengths: np.ndarray, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Tip of a 3-link chain with q1 = 0, q3 = ratio q2, in link 1's frame: (x, y), each shaped like q2."""
    l1, l2, l3 = (float(v) for v in lengths)
    a = (1.0 + ratio) * q2
    return l1 + l2 * np.cos(q2) + l3 * np.cos(a), l2 * np.sin(q2) + l3 * np.sin(a)


def ik_three_link_coupled(
    tip: np.ndarray, lengths: np.ndarray, ratio: float, q2_max: float, iters: int = 60
) -> np.ndarray:
    """IK of a 3-link chain under q3 = ratio q2 with q2 in [0, q2_max]: tip (N, 2) -> q (N, 3).

    The tip distance |p(q2)| decreases monotonically from sum(L) at q2 = 0 up to its first minimum; the bracket is
    [0, min(q2_max, that minimum)], so bisection has a unique root. Raises :class:`KinematicsError` when a tip
    distance lies outside the distances reachable on the bracket.
    """
    tip = np.atleast_2d(np.asarray(tip, float))
    dist = np.hypot(tip[:, 0], tip[:, 1])
    grid = np.linspace(0.0, q2_max, 2001)
    gx, gy = coupled_reach(grid, lengths, ratio)
    reach = np.hypot(gx, gy)
    dec = np.flatnonzero(np.diff(reach) >= 0)
    hi_idx = dec[0] if dec.size else grid.size - 1
    hi = grid[hi_idx]
    r_min, r_max = reach[hi_idx], reach[0]
    bad = np.flatnonzero((dist > r_max + 1e-12) | (dist < r_min - 1e-12))
    if bad.size:
        raise KinematicsError(
            f"tip {tip[bad[0]].tolist()} (distance {dist[bad[0]]:.5f} m, sample {bad[0]}) is outside the distances "
            f"[{r_min:.5f}, {r_max:.5f}] m reachable with q3 = {ratio:.4g} q2, q2 in [0, {np.degrees(hi):.1f}] deg"
        )
    lo_v = np.zeros_like(dist)
    hi_v = np.full_like(dist, hi)
    for _ in range(iters):
        mid = 0.5 * (lo_v + hi_v)
        mx, my = coupled_reach(mid, lengths, ratio)
        far = np.hypot(mx, my) > dist  # still too far out: bend more
        lo_v = np.where(far, mid, lo_v)
        hi_v = np.where(far, hi_v, mid)
    q2 = 0.5 * (lo_v + hi_v)
    px, py = coupled_reach(q2, lengths, ratio)
    q1 = np.arctan2(tip[:, 1], tip[:, 0]) - np.arctan2(py, px)
    return np.stack([q1, q2, ratio * q2], axis=-1)
