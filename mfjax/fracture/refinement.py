"""Crack-aware node sets (host, numpy): rings of nodes around a tip (seed Abb. 6.25) and
nodes that lie on a crack face split into one node per face.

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


def tip_rings(tip, direction, spacing: float, n_rings: int = 3, n_theta: int = 16):
    """Rings of nodes around a tip (Abb. 6.25): radii k·spacing, k = 1..n_rings, each with
    ``n_theta`` nodes at angles (j + ½)·2π/n_theta from the crack direction, so that no
    ring node lies on the crack faces (θ = ±π). Returns ``[n_rings·n_theta, 2]``."""
    if n_rings < 1 or n_theta < 4:
        raise ConfigError("tip_rings", (n_rings, n_theta), "n_rings >= 1 and n_theta >= 4")
    if not spacing > 0:
        raise ConfigError("tip_rings.spacing", spacing, "> 0 [m]")
    d = np.asarray(direction, float)
    base = np.arctan2(d[1], d[0])
    th = base + (np.arange(n_theta) + 0.5) * 2.0 * np.pi / n_theta
    r = spacing * np.arange(1, n_rings + 1)
    pts = np.stack([np.outer(r, np.cos(th)), np.outer(r, np.sin(th))], -1).reshape(-1, 2)
    return np.asarray(tip, float) + pts


def refine_tips(nodes, cracks: Cracks, spacing: float, ring_spacing: float,
                n_rings: int = 3, n_theta: int = 16, polygon=None):
    """Base nodes with rings around every tip of ``cracks``: base nodes closer than
    ``(n_rings + ½)·ring_spacing`` to a tip are removed and the rings added; ring nodes
    outside ``polygon`` (if given) are dropped; nodes on the crack are split
    (:func:`split_face_nodes`). Returns ``nodes [N', 2]``."""
    from ..efg.geometry import points_in_polygon
    from .geometry import tip_directions, tip_mask, tip_positions

    x = np.asarray(nodes, float).reshape(-1, 2)
    tp = np.asarray(tip_positions(cracks)).reshape(-1, 2)
    td = np.asarray(tip_directions(cracks)).reshape(-1, 2)
    tm = np.asarray(tip_mask(cracks)).reshape(-1)
    add = []
    for p, d in zip(tp[tm], td[tm]):
        keep = np.linalg.norm(x - p, axis=1) >= (n_rings + 0.5) * ring_spacing
        x = x[keep]
        ring = tip_rings(p, d, ring_spacing, n_rings, n_theta)
        if polygon is not None:
            ring = ring[points_in_polygon(ring, np.asarray(polygon, float))]
        add.append(ring)
    x = np.concatenate([x] + add) if add else x
    return split_face_nodes(x, cracks, min(spacing, ring_spacing))
