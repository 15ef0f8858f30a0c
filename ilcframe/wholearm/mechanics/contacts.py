"""Contact detection and classification between the object and the fingers/environment (SPEC §1, seed 001 §II-III).

Independent of Pymunk: works on a :class:`~ilcframe.wholearm.mechanics.scene.Scene` of convex CCW polygons.

A *vertex-edge* contact is a vertex of one body lying on an edge of the other: its signed distance from the edge line
``gap`` is within ``[-tol, tol]`` and its projection falls on the edge (within ``tol`` of the ends). An *edge-edge*
contact is represented, as in the paper ("the constraint of the contact of a line segment is equivalent to the
conjugation of the constraint at both endpoints"), by its two end-point contacts; two contacts of the same body pair
are marked edge-edge when they lie on one common (object edge, other edge) pair. A vertex-vertex touch (ambiguous
normal) is kept once, with the normal of the edge on which the vertex projects most centrally.

Every contact's ``point`` is the touching vertex and its ``normal`` is a unit vector **pointing into the object**:
the direction of the (compressive) force the other body exerts on the object. Contacts are ordered: environment
polygons in layout order, then the left finger, then the right; within a body by (vertex owner, vertex, edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.mechanics.geometry import edge_vectors
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.scene import Scene


@dataclass(frozen=True)
class Contact:
    """One point contact. point (2,) world, normal (2,) unit into the object.

    ``body``: "left", "right" or the environment polygon's name; ``finger``: 0, 1, or None for the environment.
    ``vertex_owner`` is "object" (an object vertex on the other body's edge) or "other"; ``vertex`` indexes the
    owner's vertices and ``edge`` the non-owner's edges (edge i joins vertex i and i+1). ``kind`` is "vertex-edge"
    or "edge-edge"; ``edge_pair`` = (object edge, other body's edge) for edge-edge contacts.
    """

    body: str
    finger: int | None
    point: np.ndarray
    normal: np.ndarray
    gap: float
    vertex_owner: str
    vertex: int
    edge: int
    kind: str = "vertex-edge"
    edge_pair: tuple[int, int] | None = None


@dataclass
class _Candidate:
    owner: str
    vertex: int
    edge: int
    point: np.ndarray
    normal: np.ndarray
    gap: float
    centrality: float
    pairs: frozenset[tuple[int, int]]


@dataclass(frozen=True)
class _Edges:
    """A polygon (n, 2) with its unit edge directions t (n, 2), outward normals n (n, 2) and lengths (n,)."""

    v: np.ndarray
    t: np.ndarray
    n: np.ndarray
    length: np.ndarray

    @staticmethod
    def of(v: np.ndarray) -> _Edges:
        e = edge_vectors(v)
        length = np.sqrt(np.sum(e * e, axis=1))
        t = e / length[:, None]
        return _Edges(v, t, np.column_stack((t[:, 1], -t[:, 0])), length)


def _vertex_on_edges(verts: np.ndarray, poly: _Edges, tol: float) -> list[tuple[int, int, float, float]]:
    """(vertex of verts, edge of poly, gap, centrality) for every vertex within tol of an edge of ``poly``."""
    d = verts[:, None, :] - poly.v[None, :, :]  # (nv, ne, 2)
    gap = d[..., 0] * poly.n[:, 0] + d[..., 1] * poly.n[:, 1]
    s = d[..., 0] * poly.t[:, 0] + d[..., 1] * poly.t[:, 1]
    ok = (np.abs(gap) <= tol) & (s >= -tol) & (s <= poly.length + tol)
    out = []
    for i, j in zip(*np.nonzero(ok)):
        out.append((int(i), int(j), float(gap[i, j]), float(min(s[i, j], poly.length[j] - s[i, j]))))
    return out


def _pair_contacts(obj: _Edges, other: _Edges, tol: float) -> list[_Candidate]:
    n_obj, n_oth = len(obj.v), len(other.v)
    cands: list[_Candidate] = []
    for v, e, gap, cen in _vertex_on_edges(obj.v, other, tol):
        pairs = frozenset({((v - 1) % n_obj, e), (v, e)})
        cands.append(_Candidate("object", v, e, obj.v[v].copy(), other.n[e].copy(), gap, cen, pairs))
    for w, oe, gap, cen in _vertex_on_edges(other.v, obj, tol):
        pairs = frozenset({(oe, (w - 1) % n_oth), (oe, w)})
        cands.append(_Candidate("other", w, oe, other.v[w].copy(), -obj.n[oe], gap, cen, pairs))
    # one contact per touching point: a vertex-vertex touch matches up to four vertex/edge combinations
    kept: list[_Candidate] = []
    for c in sorted(cands, key=lambda c: -c.centrality):
        if all(np.hypot(*(c.point - k.point)) > tol for k in kept):
            kept.append(c)
    kept.sort(key=lambda c: (c.owner != "object", c.vertex, c.edge))
    return kept


def detect_contacts(scene: Scene, tol: float) -> tuple[Contact, ...]:
    """All contacts of the object with the environment and the two finger links, within ``tol`` (m)."""
    bodies = [(name, None, poly) for name, poly in zip(scene.environment_names, scene.environment)]
    bodies += [(name, f, scene.fingers[f]) for f, name in enumerate(FINGERS)]
    out: list[Contact] = []
    obj = _Edges.of(scene.object)
    lo, hi = scene.object.min(axis=0) - tol, scene.object.max(axis=0) + tol
    for name, finger, poly in bodies:
        if np.any(poly.max(axis=0) < lo) or np.any(poly.min(axis=0) > hi):
            continue  # bounding boxes apart: no contact
        cands = _pair_contacts(obj, _Edges.of(poly), tol)
        for c in cands:
            shared = [p for p in c.pairs if any(p in o.pairs for o in cands if o is not c)]
            pair = min(shared) if shared else None
            out.append(
                Contact(
                    body=name,
                    finger=finger,
                    point=c.point,
                    normal=c.normal,
                    gap=c.gap,
                    vertex_owner=c.owner,
                    vertex=c.vertex,
                    edge=c.edge,
                    kind="edge-edge" if pair is not None else "vertex-edge",
                    edge_pair=pair,
                )
            )
    return tuple(out)


def contact_state(contacts: tuple[Contact, ...]) -> tuple[tuple, ...]:
    """A hashable description of the contact state: which features touch, independent of the exact pose.

    One entry per vertex-edge contact ``(body, "vertex-edge", owner, vertex, edge)`` and one per edge-edge contact
    ``(body, "edge-edge", object_edge, other_edge)``; sorted.
    """
    keys = set()
    for c in contacts:
        if c.kind == "edge-edge":
            keys.add((c.body, "edge-edge", *c.edge_pair))
        else:
            keys.add((c.body, "vertex-edge", c.vertex_owner, c.vertex, c.edge))
    return tuple(sorted(keys, key=repr))


def contacts_of(contacts: tuple[Contact, ...], finger: int | None) -> list[int]:
    """Indices of the contacts with finger ``finger`` (0/1), or with the environment for ``None``."""
    return [i for i, c in enumerate(contacts) if c.finger == finger]
