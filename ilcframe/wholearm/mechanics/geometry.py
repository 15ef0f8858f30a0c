"""Convex polygons for the whole-arm rig (SPEC §1 "Rig": all bodies are rigid convex polygons).

Conventions (see ``docs/wholearm_mechanics.md``):

- A polygon is an ``(n, 2)`` float array of vertices in **counter-clockwise** order, ``n >= 3``; edge ``i`` runs from
  vertex ``i`` to vertex ``i + 1`` (mod n). Its outward normal is the edge direction rotated by -90°.
- A planar pose is ``(x, y, theta)``: world point = ``R(theta) @ local + (x, y)``.

Validation (:func:`validate_polygon`) refuses, with a :class:`GeometryError` naming the body and the vertex:
non-finite or fewer than 3 vertices, coincident consecutive vertices, zero area, clockwise order, a reflex
(non-convex) or collinear vertex, and a self-intersecting outline (two non-adjacent edges cross).

Mass properties use the standard shoelace formulas (area, centroid, polar second moment of area about the centroid).
:func:`separation` is the separating-axis value of two convex polygons: > 0 apart (a lower bound of the distance,
exact unless the closest features are two vertices), 0 touching, < 0 overlapping (minus the penetration depth).
"""

from __future__ import annotations

import numpy as np

from ilcframe.errors import GeometryError

#: vertices closer than this (m) count as coincident
COINCIDENT_TOL_M = 1e-9
#: |sin| of the turn angle at a vertex below this counts as collinear
COLLINEAR_SIN_TOL = 1e-9
#: polygons with less area than this (m^2) are degenerate
MIN_AREA_M2 = 1e-12


def rot(theta: float) -> np.ndarray:
    """2 x 2 rotation matrix of angle ``theta`` (rad)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of 2-vectors; ``a``, ``b`` (..., 2) -> (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def transform(vertices: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Local vertices (n, 2) placed at ``pose`` = (x, y, theta) -> world vertices (n, 2)."""
    pose = np.asarray(pose, dtype=float)
    return np.asarray(vertices, dtype=float) @ rot(pose[2]).T + pose[:2]


def signed_area(vertices: np.ndarray) -> float:
    """Shoelace area of (n, 2) vertices; > 0 for counter-clockwise order."""
    v = np.asarray(vertices, dtype=float)
    return 0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))


def centroid(vertices: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a simple polygon (n, 2)."""
    v = np.asarray(vertices, dtype=float)
    w = np.roll(v, -1, axis=0)
    c = cross2(v, w)
    a = 0.5 * np.sum(c)
    return np.sum((v + w) * c[:, None], axis=0) / (6.0 * a)


def polar_moment_about_centroid(vertices: np.ndarray) -> float:
    """Polar second moment of area (m^4) about the centroid; times mass/area it is the uniform-density inertia."""
    v = np.asarray(vertices, dtype=float)
    w = np.roll(v, -1, axis=0)
    c = cross2(v, w)
    j_origin = np.sum(c * (np.sum(v * v, axis=1) + np.sum(v * w, axis=1) + np.sum(w * w, axis=1))) / 12.0
    a = 0.5 * np.sum(c)
    g = centroid(v)
    return float(j_origin - a * (g @ g))


def edge_vectors(vertices: np.ndarray) -> np.ndarray:
    """Edge i = vertex i+1 - vertex i, (n, 2)."""
    v = np.asarray(vertices, dtype=float)
    return np.concatenate((v[1:], v[:1])) - v


def outward_normals(vertices: np.ndarray) -> np.ndarray:
    """Unit outward normals (n, 2) of the edges of a counter-clockwise polygon."""
    e = edge_vectors(vertices)
    n = np.column_stack((e[:, 1], -e[:, 0]))
    return n / np.sqrt(np.sum(n * n, axis=1))[:, None]


def validate_polygon(vertices: object, body: str) -> np.ndarray:
    """Check that ``vertices`` is a strictly convex counter-clockwise polygon; return it as (n, 2) float.

    Raises :class:`GeometryError` naming ``body`` and the offending vertex (0-based).
    """
    try:
        v = np.array(vertices, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError(f"body '{body}': vertices must be a list of [x, y] pairs in metres") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise GeometryError(f"body '{body}': vertices must have shape (n, 2), got {v.shape}")
    n = len(v)
    if n < 3:
        raise GeometryError(f"body '{body}': a polygon needs at least 3 vertices, got {n}")
    bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1))
    if bad.size:
        raise GeometryError(f"body '{body}': vertex {bad[0]} is not finite ({v[bad[0]].tolist()})")
    e = edge_vectors(v)
    lengths = np.linalg.norm(e, axis=1)
    for i in range(n):
        if lengths[i] <= COINCIDENT_TOL_M:
            raise GeometryError(
                f"body '{body}': vertex {(i + 1) % n} coincides with vertex {i} ({v[i].tolist()}); remove one"
            )
    crossing = _first_crossing(v)
    if crossing is not None:
        i, j = crossing
        raise GeometryError(
            f"body '{body}': outline is self-intersecting (edge {i} from vertex {i} crosses edge {j} "
            f"from vertex {j}); list the vertices in order around the boundary"
        )
    area = signed_area(v)
    if abs(area) <= MIN_AREA_M2:
        raise GeometryError(f"body '{body}': polygon has zero area ({area:.3g} m^2); its vertices are collinear")
    # turn at vertex i: from edge i-1 into edge i
    turn = cross2(np.roll(e, 1, axis=0), e) / (np.roll(lengths, 1) * lengths)
    for i in range(n):
        if abs(turn[i]) <= COLLINEAR_SIN_TOL:
            raise GeometryError(
                f"body '{body}': vertex {i} ({v[i].tolist()}) is collinear with its neighbours; remove it"
            )
    if area < 0:
        raise GeometryError(
            f"body '{body}': vertices are clockwise (signed area {area:.3g} m^2); "
            "list them counter-clockwise (reverse the order)"
        )
    reflex = np.flatnonzero(turn < 0)
    if reflex.size:
        i = int(reflex[0])
        raise GeometryError(
            f"body '{body}': polygon is not convex at vertex {i} ({v[i].tolist()}); "
            "use a convex polygon (split a concave body into convex parts)"
        )
    return v


def _first_crossing(v: np.ndarray) -> tuple[int, int] | None:
    """First pair (i, j) of non-adjacent edges that cross, or None for a simple outline."""
    n = len(v)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                return i, j
    return None


def _segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    d1 = cross2(p2 - p1, q1 - p1)
    d2 = cross2(p2 - p1, q2 - p1)
    d3 = cross2(q2 - q1, p1 - q1)
    d4 = cross2(q2 - q1, p2 - q1)
    return bool(d1 * d2 < 0 and d3 * d4 < 0)


def separation(
    a: np.ndarray, b: np.ndarray, normals_a: np.ndarray | None = None, normals_b: np.ndarray | None = None
) -> float:
    """Separating-axis value of convex CCW polygons ``a`` (n, 2) and ``b`` (m, 2), in metres.

    The maximum over all edge normals of either polygon of the gap between the two projections:
    > 0 apart, 0 touching, < 0 overlapping (then it is minus the penetration depth). ``normals_a`` /
    ``normals_b``: the polygons' :func:`outward_normals`, if the caller has them already.
    """
    return max(_edge_separation(a, b, normals_a)[0], _edge_separation(b, a, normals_b)[0])


def _edge_separation(a: np.ndarray, b: np.ndarray, normals: np.ndarray | None = None) -> tuple[float, int, int]:
    """Best separating edge of ``a`` against ``b``: (gap, edge index of a, deepest vertex index of b)."""
    if normals is None:
        normals = outward_normals(a)
    # gaps[i, j] = distance of b's vertex j outside a's edge i
    gaps = np.einsum("ik,ijk->ij", normals, b[None, :, :] - a[:, None, :])
    deepest = np.argmin(gaps, axis=1)
    per_edge = gaps[np.arange(len(a)), deepest]
    i = int(np.argmax(per_edge))
    return float(per_edge[i]), i, int(deepest[i])


def overlap_report(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str) -> tuple[float, str]:
    """Penetration depth (m, >= 0) of two convex polygons and a sentence naming the deepest vertex."""
    sa, _, jb = _edge_separation(a, b)
    sb, _, ja = _edge_separation(b, a)
    if sa >= 0 or sb >= 0:
        return 0.0, f"'{name_a}' and '{name_b}' do not overlap"
    if sa >= sb:  # the shallowest axis is an edge of a: b's vertex jb is inside a
        return -sa, f"vertex {jb} of '{name_b}' ({b[jb].round(5).tolist()}) is {-sa * 1e3:.2f} mm inside '{name_a}'"
    return -sb, f"vertex {ja} of '{name_a}' ({a[ja].round(5).tolist()}) is {-sb * 1e3:.2f} mm inside '{name_b}'"


def point_in_polygon(point: np.ndarray, vertices: np.ndarray, margin: float = 0.0) -> bool:
    """True if ``point`` (2,) lies inside the convex CCW polygon (n, 2) by at least ``margin`` (m)."""
    gaps = np.einsum("ik,ik->i", outward_normals(vertices), np.asarray(point, dtype=float) - vertices)
    return bool(np.all(gaps <= -margin))
