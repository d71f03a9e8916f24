"""Background-cell and boundary Gauss quadrature for EFG (seed §3.5, Abb. 3.11–3.12).

Domain: a regular grid of square background cells (edge ``cell_size``, optionally refined
inside zones) with ``order × order`` Gauss points (default by basis: 4×4 linear — the
seed's choice —, 6×6 quadratic, 8×8 cubic; :func:`default_order`). Cells
entirely inside the body keep the tensor rule; cells the boundary cuts are intersected
exactly with the body (body ear-clipped into triangles, each triangle clipped to the cell,
the convex pieces fan-triangulated) and every piece gets a collapsed (Duffy) Gauss rule
with Gauss–Jacobi points in the collapsed direction, exact for total degree 2·order−1. So
Σ w = body area and polynomial moments are exact to round-off for any simple polygon; no
point lies outside the body and all weights are positive.

Boundary: polylines cut into pieces of length <= ``ds`` with ``order``-point Gauss per piece
(4 by default, seed §3.5), with unit normals pointing to the right of the direction of
travel (outward for a counter-clockwise body boundary).
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np
from scipy.special import roots_jacobi, roots_legendre

from ..errors import ConfigError
from .geometry import as_polygon, clip_convex, distance_to_boundary, points_in_polygon, triangulate
from .nodes import Box, Circle


class QuadPoints(NamedTuple):
    """Domain quadrature: x ``[nq, 2]`` points [m], w ``[nq]`` weights [m²]; group: the
    points come in consecutive runs of ``group`` that belong to one cell or cell piece
    (the assembly shares one neighbour slice per run; 1 = no such structure known)."""

    x: np.ndarray
    w: np.ndarray
    group: int = 1

    @property
    def n(self) -> int:
        return int(self.w.shape[0])


class BoundaryQuad(NamedTuple):
    """Line quadrature on a polyline.

    x ``[nq, 2]`` points [m]; w ``[nq]`` weights [m] (Σ w = polyline length);
    normal ``[nq, 2]`` unit normals (right of the travel direction); piece ``[nq]`` int index
    of the piece (sub-segment) holding the point; xi ``[nq]`` local coordinate in [0, 1]
    along that piece; vertices ``[n_pieces + 1, 2]`` the piece end points (the multiplier
    nodes of :mod:`mfjax.efg.bcs`); s ``[nq]`` arc length from the polyline start [m].
    """

    x: np.ndarray
    w: np.ndarray
    normal: np.ndarray
    piece: np.ndarray
    xi: np.ndarray
    vertices: np.ndarray
    s: np.ndarray

    @property
    def n(self) -> int:
        return int(self.w.shape[0])


def _check_order(order, field="order"):
    if not (isinstance(order, (int, np.integer)) and 1 <= order <= 20):
        raise ConfigError(field, order, "integer 1..20")


def gauss_square(order: int):
    """Tensor Gauss–Legendre rule on [0, 1]²: points ``[order², 2]``, weights (Σ = 1)."""
    g, w = roots_legendre(order)
    g, w = 0.5 * (g + 1.0), 0.5 * w
    X, Y = np.meshgrid(g, g, indexing="ij")
    return np.stack([X.ravel(), Y.ravel()], -1), np.outer(w, w).ravel()


def gauss_triangle(order: int):
    """Collapsed (Duffy) rule on the unit triangle (0,0),(1,0),(0,1): points
    ``[order², 2]``, weights (Σ = ½). Gauss–Jacobi(α=1) in the collapsed direction absorbs
    the Jacobian (1−u), so the rule is exact for total degree 2·order − 1."""
    gu, wu = roots_jacobi(order, 1.0, 0.0)  # weight (1−t) on [−1, 1]
    u, wu = 0.5 * (gu + 1.0), wu / 4.0  # ∫_0^1 (1−u) f du
    gv, wv = roots_legendre(order)
    v, wv = 0.5 * (gv + 1.0), 0.5 * wv
    U, V = np.meshgrid(u, v, indexing="ij")
    pts = np.stack([U.ravel(), (V * (1.0 - U)).ravel()], -1)
    return pts, np.outer(wu, wv).ravel()


def _tri_rule(tri, ref_p, ref_w):
    a, b, c = tri
    J = np.stack([b - a, c - a], -1)  # [2, 2]
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    return a[None] + ref_p @ J.T, ref_w * abs(det)


def _cells(lo, hi, cell, refine):
    nx = max(1, int(np.ceil((hi[0] - lo[0]) / cell - 1e-9)))
    ny = max(1, int(np.ceil((hi[1] - lo[1]) / cell - 1e-9)))
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    c_lo = np.stack([lo[0] + ix.ravel() * cell, lo[1] + iy.ravel() * cell], -1)
    size = np.full(len(c_lo), float(cell))
    for z in refine:  # subdivide cells touching a zone down to its cell size (powers of 2)
        k = int(np.ceil(np.log2(cell / z.spacing) - 1e-9))
        if k <= 0:
            continue
        out_lo, out_sz = [], []
        for cl, sz in zip(c_lo, size):
            centre = cl + 0.5 * sz
            if z.contains(centre[None], pad=0.5 * np.sqrt(2) * sz)[0] and sz > z.spacing * (1 + 1e-9):
                m = int(round(sz / (cell / 2 ** k)))
                sub = sz / m
                jx, jy = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
                out_lo.append(cl[None] + sub * np.stack([jx.ravel(), jy.ravel()], -1))
                out_sz.append(np.full(m * m, sub))
            else:
                out_lo.append(cl[None])
                out_sz.append(np.array([sz]))
        c_lo, size = np.concatenate(out_lo), np.concatenate(out_sz)
    return c_lo, size


# Validated default Gauss order per direction by MLS basis, on cells of edge h (the node
# spacing): the quadratic basis with the seed's 4×4 stalls on the Timoshenko beam
# (energy error 8.8e-4 → 6.3e-4 from 1105 to 4257 nodes, rate ≈ 0.3: quadrature error)
# while 6×6 keeps the rate ≈ 2 (docs/validation.md, timoshenko); measurements for the
# linear and cubic rows in docs/architecture.md (efg).
DEFAULT_ORDER = {"linear": 4, "quadratic": 6, "cubic": 8}


def default_order(basis: str = "quadratic") -> int:
    """The validated Gauss order (points per direction) of :func:`domain_quadrature` for an
    MLS ``basis`` on cells of about the node spacing: 4 / 6 / 8 for linear / quadratic /
    cubic."""
    if basis not in DEFAULT_ORDER:
        raise ConfigError("basis", basis, f"one of {sorted(DEFAULT_ORDER)}")
    return DEFAULT_ORDER[basis]


def domain_quadrature(polygon, cell_size: float, order: int | None = None,
                      refine: Sequence = (), basis: str = "quadratic") -> QuadPoints:
    """Gauss points of the body ``polygon`` on background cells (see module docstring).

    Args:
      polygon: body vertices ``[m, 2]`` [m].
      cell_size: background cell edge [m] (> 0). Seed rule of thumb: choose it so that
        there are at least 3 Gauss points per node.
      order: Gauss points per direction (1..20); default None: the validated rule of
        ``basis`` (:func:`default_order`: 4×4 linear, 6×6 quadratic, 8×8 cubic).
      refine: :class:`~mfjax.efg.nodes.Box` / :class:`~mfjax.efg.nodes.Circle` zones whose
        ``spacing`` is the local cell size (cells are halved until they reach it).
      basis: the MLS basis the rule is for (only used when ``order`` is None).
    Returns:
      :class:`QuadPoints` with all points inside the body and Σ w = area.
    """
    v = as_polygon(polygon)
    if not (np.isfinite(cell_size) and cell_size > 0):
        raise ConfigError("cell_size", cell_size, "> 0 [m]")
    if order is None:
        order = default_order(basis)
    _check_order(order)
    for i, z in enumerate(refine):
        if not isinstance(z, (Box, Circle)) or not z.spacing > 0:
            raise ConfigError(f"refine[{i}]", z, "Box/Circle with spacing > 0")
    lo, hi = v.min(0), v.max(0)
    c_lo, size = _cells(lo, hi, float(cell_size), refine)
    centre = c_lo + 0.5 * size[:, None]
    half_diag = 0.5 * np.sqrt(2.0) * size
    far = distance_to_boundary(centre, v) > half_diag * (1.0 + 1e-9)
    inside = points_in_polygon(centre, v)
    full = far & inside
    cut = ~far

    sq_p, sq_w = gauss_square(order)
    xs = [(c_lo[full][:, None, :] + size[full][:, None, None] * sq_p[None]).reshape(-1, 2)]
    ws = [(size[full][:, None] ** 2 * sq_w[None]).ravel()]

    tri_p, tri_w = gauss_triangle(order)
    body_tris = triangulate(v)
    t_lo, t_hi = body_tris.min(1), body_tris.max(1)
    for cl, sz in zip(c_lo[cut], size[cut]):
        ch = cl + sz
        hit = np.all((t_lo <= ch) & (t_hi >= cl), axis=1)
        pieces = [clip_convex(t, cl, ch) for t in body_tris[hit]]
        areas = [_area(p) for p in pieces]
        if sum(areas) >= sz * sz * (1.0 - 1e-12):  # touches the boundary but is inside
            xs.append(cl[None] + sz * sq_p)
            ws.append(sz * sz * sq_w)
            continue
        for p, a in zip(pieces, areas):
            if len(p) < 3 or a <= 1e-14 * sz * sz:
                continue
            for k in range(1, len(p) - 1):  # fan of a convex piece: positive areas
                t = np.stack([p[0], p[k], p[k + 1]])
                if abs(_area(t)) <= 1e-15 * sz * sz:
                    continue
                x, w = _tri_rule(t, tri_p, tri_w)
                xs.append(x)
                ws.append(w)
    x = np.concatenate(xs, 0)
    w = np.concatenate(ws, 0)
    return QuadPoints(x=x, w=w, group=int(order * order))


def _area(p):
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polyline_pieces(polyline, ds: float | None = None, n_per_segment: int | None = None):
    """Split a polyline ``[k, 2]`` into straight pieces: every segment is cut into
    ``n_per_segment`` equal pieces, or into the fewest equal pieces of length <= ``ds``.
    Returns the piece vertices ``[n_pieces + 1, 2]``."""
    p = np.asarray(polyline, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ConfigError("polyline", f"shape {p.shape}", "[k >= 2, 2] vertices")
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if np.any(seg <= 0):
        raise ConfigError("polyline", "repeated vertex", "consecutive vertices distinct")
    if ds is not None and not ds > 0:
        raise ConfigError("ds", ds, "> 0 [m]")
    out = [p[:1]]
    for a, b, L in zip(p[:-1], p[1:], seg):
        k = n_per_segment if n_per_segment else (1 if ds is None else int(np.ceil(L / ds - 1e-9)))
        t = np.arange(1, k + 1)[:, None] / k
        out.append(a[None] + t * (b - a)[None])
    return np.concatenate(out, 0)


def boundary_quadrature(polyline, ds: float | None = None, order: int = 4,
                        n_per_segment: int | None = None) -> BoundaryQuad:
    """``order``-point Gauss quadrature on a polyline (seed §3.5: 4 points per piece).

    Args:
      polyline: vertices ``[k, 2]`` [m]; to cover a closed boundary repeat the first vertex.
      ds: maximum piece length [m] (None: one piece per segment).
      order: Gauss points per piece (1..20).
      n_per_segment: alternatively, a fixed number of pieces per segment.
    Returns:
      :class:`BoundaryQuad`.
    """
    _check_order(order)
    verts = polyline_pieces(polyline, ds, n_per_segment)
    g, gw = roots_legendre(order)
    xi = 0.5 * (g + 1.0)
    a, b = verts[:-1], verts[1:]
    d = b - a
    L = np.linalg.norm(d, axis=1)
    t = d / L[:, None]
    x = (a[:, None, :] + xi[None, :, None] * d[:, None, :]).reshape(-1, 2)
    w = (0.5 * gw[None, :] * L[:, None]).ravel()
    normal = np.repeat(np.stack([t[:, 1], -t[:, 0]], -1), order, axis=0)
    piece = np.repeat(np.arange(len(L)), order)
    s0 = np.concatenate([[0.0], np.cumsum(L)[:-1]])
    s = (s0[:, None] + xi[None] * L[:, None]).ravel()
    return BoundaryQuad(x=x, w=w, normal=normal, piece=piece, xi=np.tile(xi, len(L)),
                        vertices=verts, s=s)


def polygon_boundary(polygon) -> np.ndarray:
    """Closed CCW boundary polyline ``[m + 1, 2]`` of a polygon (first vertex repeated)."""
    v = as_polygon(polygon)
    return np.concatenate([v, v[:1]], 0)
