"""Contact features as functions of the configuration: gaps, their Jacobian (SPEC §1 eq. 1), penetration
checks.

The planner moves through *configurations* ``q`` (5,) = (theta_left, theta_right, x, y, phi): the two absolute
joint angles (rad, link axis from world +x, CCW) and the object pose (object frame origin and orientation),
the conventions of :mod:`ilcframe.wholearm.mechanics.layout`. A *feature* is one vertex-edge pairing between the
object and another body (environment polygon or finger link): an object vertex on the other body's edge
(``owner`` "object") or the other body's vertex on an object edge (``owner`` "other"); an edge-edge contact is
two features, as in the paper. Its signed gap is

    g = n_e . (p_v - a_e)          (> 0 apart, 0 touching, < 0 penetrating)

with ``a_e`` the edge's start vertex, ``n_e`` its outward unit normal and ``p_v`` the vertex, all in the
world. Keeping the feature in contact means g = 0; its rate is the relative normal velocity at the contact,

    dg/dt = G_n^T xdot_O - J_n thetadot           (one row of eq. 1: [G_n^T  -J_nT] and J_nV)

where the contact normal ``n`` points into the object (``n_e`` for an object vertex on another body's edge,
``-n_e`` for the other body's vertex on an object edge) and the point is the vertex. :func:`gap_jacobian`
returns these rows for (xdot, ydot, phidot, thetadot_left, thetadot_right); they are exact at g = 0 and used
by the Newton projection of :mod:`ilcframe.wholearm.planning.motion`. :func:`contacts_at` turns features into the
mechanics module's :class:`~ilcframe.wholearm.mechanics.contacts.Contact` objects, so eq. 1 (kinematics), eqs.
2-3 (statics) and eqs. 4-5 (modes) are evaluated with the other engineer's functions on exactly the contacts
the planner keeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.mechanics.contacts import Contact
from ilcframe.wholearm.mechanics.geometry import cross2, outward_normals, rot, separation, transform
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.scene import finger_polygon


def split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Configuration q (5,) -> (theta (2,), pose (3,))."""
    q = np.asarray(q, dtype=float)
    return q[:2], q[2:5]


def join(theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(theta (2,), pose (3,)) -> configuration q (5,)."""
    return np.r_[np.asarray(theta, dtype=float).reshape(2), np.asarray(pose, dtype=float).reshape(3)]


@dataclass(frozen=True, order=True)
class Feature:
    """One vertex-edge pairing. ``body``: environment polygon name or "left"/"right"; ``finger`` 0/1 or None;
    ``owner``: "object" (object vertex ``vertex`` on the body's edge ``edge``) or "other" (the body's vertex
    on the object's edge). Hashable and ordered, so sets of features describe contact states."""

    body: str
    finger: int | None
    owner: str
    vertex: int
    edge: int

    @staticmethod
    def of(c: Contact) -> Feature:
        return Feature(c.body, c.finger, c.vertex_owner, c.vertex, c.edge)

    def label(self) -> str:
        if self.owner == "object":
            return f"obj v{self.vertex} on {self.body} e{self.edge}"
        return f"{self.body} v{self.vertex} on obj e{self.edge}"


class Geometry:
    """World polygons of a rig + object at any configuration, and the feature functions on them."""

    def __init__(self, rig: RigLayout, obj: ObjectLayout):
        self.rig = rig
        self.obj = obj
        self.env = {name: poly for name, poly in rig.environment}
        self.joints = rig.joints
        # One-entry cache keyed by the bytes of the last q: its world polygons and what is derived from them.
        # The planner asks for many features, separations and Jacobian rows at one q in a row (Newton steps,
        # checks, eq. 1, the torque range), so each is computed once per q, with the same arithmetic as uncached.
        self._key: bytes | None = None
        self._world: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._vertex_edges: dict[Feature, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
        self._separations: dict[str, float] | None = None
        self._env_normals = [outward_normals(poly) for poly in self.env.values()]

    # ------------------------------------------------------------------------------------------ polygons
    def _polygons(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(object, left link, right link) world polygons at q, cached for repeated queries at one q."""
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if key != self._key or self._world is None:
            self._world = (
                transform(self.obj.vertices, q[2:5]),
                finger_polygon(self.rig, 0, float(q[0])),
                finger_polygon(self.rig, 1, float(q[1])),
            )
            self._key = key
            self._vertex_edges = {}
            self._separations = None
        return self._world

    def object_polygon(self, q: np.ndarray) -> np.ndarray:
        return self._polygons(q)[0].copy()

    def _vertex_edge(self, f: Feature, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(vertex p (2,), edge start a (2,), outward edge normal n_e (2,), edge length)."""
        polys = self._polygons(q)
        hit = self._vertex_edges.get(f)
        if hit is not None:
            return hit
        obj = polys[0]
        other = self.env[f.body] if f.finger is None else polys[1 + f.finger]
        vpoly, epoly = (obj, other) if f.owner == "object" else (other, obj)
        a = epoly[f.edge]
        b = epoly[(f.edge + 1) % len(epoly)]
        e = b - a
        length = float(np.hypot(*e))
        n_e = np.array([e[1], -e[0]]) / length
        hit = self._vertex_edges[f] = (vpoly[f.vertex], a, n_e, length)
        return hit

    # ------------------------------------------------------------------------------------------ features
    def gap(self, f: Feature, q: np.ndarray) -> float:
        p, a, n_e, _ = self._vertex_edge(f, q)
        return float(n_e @ (p - a))

    def edge_position(self, f: Feature, q: np.ndarray) -> float:
        """Where the vertex projects on the edge, as a fraction of its length (0 start, 1 end)."""
        p, a, n_e, length = self._vertex_edge(f, q)
        t = np.array([-n_e[1], n_e[0]])
        return float(t @ (p - a)) / length

    def edge_length(self, f: Feature) -> float:
        """Length (m) of the feature's edge."""
        if f.owner == "object":
            poly = self.env[f.body] if f.finger is None else self.rig.fingers[f.finger].polygon
        else:
            poly = self.obj.vertices
        a, b = poly[f.edge], poly[(f.edge + 1) % len(poly)]
        return float(np.hypot(*(b - a)))

    def touching(self, q: np.ndarray, tol: float) -> tuple[Feature, ...]:
        """Every feature with |gap| <= tol whose vertex projects on its edge (within tol of the ends).

        Unlike the mechanics module's ``detect_contacts`` a vertex-vertex touch yields all its pairings, so
        the planner can choose on which edge the contact continues."""
        obj, fl, fr = self._polygons(q)
        bodies = [(name, None, poly) for name, poly in self.env.items()]
        bodies += [(name, f, poly) for f, (name, poly) in enumerate(zip(FINGERS, (fl, fr)))]
        out = []
        for name, finger, poly in bodies:
            for owner, vp, ep in (("object", obj, poly), ("other", poly, obj)):
                e = np.roll(ep, -1, axis=0) - ep
                length = np.hypot(e[:, 0], e[:, 1])
                t = e / length[:, None]
                n = np.column_stack((t[:, 1], -t[:, 0]))
                d = vp[:, None, :] - ep[None, :, :]
                gap = np.einsum("vek,ek->ve", d, n)
                s = np.einsum("vek,ek->ve", d, t)
                ok = (np.abs(gap) <= tol) & (s >= -tol) & (s <= length[None, :] + tol)
                out += [Feature(name, finger, owner, int(v), int(k)) for v, k in zip(*np.nonzero(ok))]
        return self.ordered(out)

    def contact(self, f: Feature, q: np.ndarray) -> Contact:
        """The feature as a mechanics :class:`Contact` (point = the vertex, normal into the object)."""
        p, a, n_e, _ = self._vertex_edge(f, q)
        normal = n_e if f.owner == "object" else -n_e
        return Contact(f.body, f.finger, p.copy(), normal, float(n_e @ (p - a)), f.owner, f.vertex, f.edge)

    def ordered(self, features: tuple[Feature, ...] | frozenset[Feature]) -> tuple[Feature, ...]:
        """``features`` in the mechanics module's contact order: environment (layout order), left, right."""
        order = {name: i for i, (name, _) in enumerate(self.rig.environment)}

        def rank(f: Feature) -> tuple:
            body = order[f.body] if f.finger is None else len(order) + f.finger
            return (body, f.owner != "object", f.vertex, f.edge)

        return tuple(sorted(features, key=rank))

    def contacts_at(self, features: tuple[Feature, ...], q: np.ndarray) -> tuple[Contact, ...]:
        """Contacts of ``features``, in the order of :meth:`ordered` (the order of eq. 2's force vector)."""
        return tuple(self.contact(f, q) for f in self.ordered(features))

    def gaps(self, features: tuple[Feature, ...], q: np.ndarray) -> np.ndarray:
        """(n,) gaps of ``features``."""
        return np.array([self.gap(f, q) for f in features])

    def gap_jacobian(self, features: tuple[Feature, ...], q: np.ndarray) -> np.ndarray:
        """(n, 5) d gap / d (x, y, phi, theta_left, theta_right): rows [G_n^T | -J_n] of eq. 1."""
        J = np.zeros((len(features), 5))
        o = q[2:4]
        for i, f in enumerate(features):
            c = self.contact(f, q)
            J[i, :2] = c.normal
            J[i, 2] = cross2(c.point - o, c.normal)
            if c.finger is not None:
                J[i, 3 + c.finger] = -cross2(c.point - self.joints[c.finger], c.normal)
        return J

    # ------------------------------------------------------------------------------------------ collisions
    def separations(self, q: np.ndarray) -> dict[str, float]:
        """Separating-axis value (m) of the object against every environment polygon and finger link, and of
        the two links against each other ("links"): > 0 apart, 0 touching, < 0 overlapping."""
        obj, fl, fr = self._polygons(q)
        if self._separations is None:
            n_obj, n_left, n_right = (outward_normals(poly) for poly in (obj, fl, fr))
            out = {
                name: separation(obj, poly, n_obj, n_env)
                for (name, poly), n_env in zip(self.env.items(), self._env_normals)
            }
            out["left"] = separation(obj, fl, n_obj, n_left)
            out["right"] = separation(obj, fr, n_obj, n_right)
            out["links"] = separation(fl, fr, n_left, n_right)
            self._separations = out
        return dict(self._separations)

    def world_com(self, q: np.ndarray) -> np.ndarray:
        return rot(q[4]) @ self.obj.com + q[2:4]
