"""The planner's per-configuration caches (``planning.features.Geometry``, ``Mechanics.rates``) and the LP's sparse
matrix give the same numbers as computing afresh.

References: a fresh :class:`Geometry` per configuration (no cache can be stale in it) and the mechanics module's
uncached ``separation``; ``scipy.sparse.csc_matrix`` for the LP matrix. All comparisons exact (the caches must
not change one bit of a plan: the seeded networks of the other planner tests depend on it).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ilcframe.wholearm.mechanics.geometry import separation
from ilcframe.wholearm.mechanics.statics_lp import _csc
from ilcframe.wholearm.planning.features import Feature, Geometry
from ilcframe.wholearm.planning.mechanics import RATES_CACHE_SIZE, Mechanics


def _features(geo: Geometry, q: np.ndarray) -> list[Feature]:
    """Every object-vertex / link-edge and link-vertex / object-edge pairing, touching or not."""
    obj, fl, fr = geo._polygons(q)
    out = []
    for name, finger, poly in [("left", 0, fl), ("right", 1, fr)] + [(n, None, p) for n, p in geo.env.items()]:
        out += [Feature(name, finger, "object", v, e) for v in range(len(obj)) for e in range(len(poly))]
        out += [Feature(name, finger, "other", v, e) for v in range(len(poly)) for e in range(len(obj))]
    return out


def test_cached_answers_equal_fresh_ones_when_q_changes(setups, asym_mech, rng):
    geo = asym_mech.geo
    q0 = setups["asym_hexagon"].q_init
    qs = [q0 + rng.normal(0, 0.01, 5) for _ in range(3)]
    for q in [qs[0], qs[1], qs[0], qs[2], qs[2]]:  # revisits and repeats: the one-entry cache must follow q
        fresh = Geometry(geo.rig, geo.obj)
        feats = _features(fresh, q)
        assert np.array_equal(geo.gaps(tuple(feats), q), fresh.gaps(tuple(feats), q))
        assert np.array_equal(geo.gap_jacobian(tuple(feats[:12]), q), fresh.gap_jacobian(tuple(feats[:12]), q))
        assert [geo.edge_position(f, q) for f in feats] == [fresh.edge_position(f, q) for f in feats]
        sep = geo.separations(q)
        obj, fl, fr = fresh._polygons(q)
        expected = {name: separation(obj, poly) for name, poly in fresh.env.items()}
        expected.update(left=separation(obj, fl), right=separation(obj, fr), links=separation(fl, fr))
        assert sep == expected
        sep["left"] = -1.0  # the caller's copy: the cache must not change with it
        assert geo.separations(q)["left"] == expected["left"]


def test_lp_matrix_equals_scipys(rng):
    for _ in range(200):
        A = rng.normal(size=(int(rng.integers(1, 30)), int(rng.integers(1, 20))))
        A[rng.random(A.shape) < 0.6] = 0.0
        ours, ref = _csc(A), sp.csc_matrix(A)
        assert ours.shape == ref.shape and ours.has_sorted_indices
        assert np.array_equal(ours.indptr, ref.indptr) and np.array_equal(ours.indices, ref.indices)
        assert np.array_equal(ours.data, ref.data)


def test_remembered_rates_equal_fresh_ones(setups, rng):
    s = setups["asym_hexagon"]
    mech = Mechanics(s.rig, s.obj)
    q0 = s.q_init
    S = mech.geo.touching(q0, mech.rig.mechanics.contact_tol_m)
    kept = S[:4]  # G_init's four contacts (the floor pair, both fingers): eq. 1 determined with V = left
    qs = [mech.project(kept, q0 + rng.normal(0, 1e-3, 5), 0).q for _ in range(3)]
    # revisits, a different rate, and more configurations than the cache holds
    order = [qs[0], qs[1], qs[0], qs[2]] + [qs[1]] * 2 + [q0 + 1e-6 * i for i in range(RATES_CACHE_SIZE + 2)] + qs
    for i, q in enumerate(order):
        rate = 1.0 if i % 3 else -0.5
        got, fresh = mech.rates(kept, q, 0, rate), Mechanics(s.rig, s.obj).rates(kept, q, 0, rate)
        assert np.array_equal(got.xdot_O, fresh.xdot_O) and got.thetadot_T == fresh.thetadot_T
