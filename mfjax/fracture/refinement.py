"""Crack-aware node sets (host, numpy): base nodes with rings around each tip
(:func:`mfjax.fracture.geometry.tip_rosette`, seed Abb. 6.25) and nodes that lie on a
crack face split into one node per face.

A node exactly on a crack line sees both faces under the visibility criterion (the line
from a point on either face to it crosses nothing), so it ties the faces together: measured
on the edge-cracked plate (a/W = 0.3, h = W/20), one lattice node at the crack mouth made
the mouth opening smaller than the opening near the tip and K_I 20 % low.
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .geometry import Cracks


def _segments(cracks: Cracks):
    v = np.asarray(cracks.vertices, float)
    nv = np.asarray(cracks.n_vertices)
    segs = []
    for c in range(v.shape[0]):
        for k in range(int(nv[c]) - 1):
            segs.append((v[c, k], v[c, k + 1]))
    return segs


def distance_to_cracks(x, cracks: Cracks):
    """(distance [n], normal [n, 2]) of points to the nearest crack segment; the normal is
    the left unit normal of that segment (the side a split node goes to)."""
    x = np.asarray(x, float).reshape(-1, 2)
    best = np.full(len(x), np.inf)
    nrm = np.zeros((len(x), 2))
    for a, b in _segments(cracks):
        t = b - a
        L2 = float(t @ t)
        s = np.clip(((x - a) @ t) / L2, 0.0, 1.0)
        d = np.linalg.norm(x - (a + s[:, None] * t), axis=1)
        upd = d < best
        best[upd] = d[upd]
        nrm[upd] = np.array([-t[1], t[0]]) / np.sqrt(L2)
    return best, nrm


def split_face_nodes(nodes, cracks: Cracks, spacing: float, tol: float = 1e-9,
                     offset: float = 1e-3):
    """Replace every node within ``tol·spacing`` of a crack by two nodes at
    ±``offset·spacing`` along the crack normal (one per face). Returns ``nodes [N', 2]``."""
    x = np.asarray(nodes, float).reshape(-1, 2)
    d, n = distance_to_cracks(x, cracks)
    on = d <= tol * spacing
    if not on.any():
        return x
    e = offset * spacing * n[on]
    return np.concatenate([x[~on], x[on] + e, x[on] - e])


def refine_tips(nodes, cracks: Cracks, spacing: float, ring_spacing: float,
                n_rings: int = 3, n_theta: int = 16, polygon=None):
    """Base nodes with rings around every tip of ``cracks``: base nodes closer than
    ``(n_rings + ½)·ring_spacing`` to a tip are removed and rings at radii k·ring_spacing,
    k = 1..n_rings, of ``n_theta`` nodes added (:func:`tip_rosette`); ring nodes
    outside ``polygon`` (if given) are dropped; nodes on the crack are split
    (:func:`split_face_nodes`). Returns ``nodes [N', 2]``."""
    from ..efg.geometry import points_in_polygon
    from .geometry import tip_directions, tip_mask, tip_positions, tip_rosette

    x = np.asarray(nodes, float).reshape(-1, 2)
    tp = np.asarray(tip_positions(cracks)).reshape(-1, 2)
    td = np.asarray(tip_directions(cracks)).reshape(-1, 2)
    tm = np.asarray(tip_mask(cracks)).reshape(-1)
    add = []
    for p, d in zip(tp[tm], td[tm]):
        keep = np.linalg.norm(x - p, axis=1) >= (n_rings + 0.5) * ring_spacing
        x = x[keep]
        if not (ring_spacing > 0 and n_rings >= 1):
            raise ConfigError("refinement.rings", (n_rings, ring_spacing), "n_rings >= 1, spacing > 0")
        ring = np.asarray(tip_rosette(p, d, ring_spacing * np.arange(1, n_rings + 1), n_theta))
        if polygon is not None:
            ring = ring[points_in_polygon(ring, np.asarray(polygon, float))]
        add.append(ring)
    x = np.concatenate([x] + add) if add else x
    return split_face_nodes(x, cracks, min(spacing, ring_spacing))
