"""The geometry of a solid scene's ``[solid]`` section, and its load-time checks.

Host-side numpy, no JAX: the body outline as a counter-clockwise polygon, its named edges
(polylines travelled counter-clockwise, so the outward normal is on the right of the
direction of travel, as :class:`mfjax.efg.Traction` expects), the cracks with their tip
flags, and :func:`check_solid`, which refuses at load (``ConfigError`` naming the field) a
solid section that cannot be meant. The runner (:mod:`mfjax.scenes.solid`), the pre-flight
estimate and a coupled dam–reservoir scene (issue 12: its SPH load goes on the ``upstream``
edge of a ``dam`` body) share these functions.

Edge names: rectangle ``bottom``, ``right``, ``top``, ``left``; dam ``base`` (heel → toe),
``downstream`` (toe → downstream crest edge, through the crest-block corner if any),
``crest``, ``upstream`` (upstream crest edge → heel); polygon ``edge0``, ``edge1``, … where
edge i joins the given vertex i to vertex i + 1 (reversed when the vertices are given
clockwise, so that its normal still points out).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .checks import check_simple_polyline

MOUTH_TOL = 1e-9  # relative to the body size: an end this close to the boundary is a mouth


def body_polygon(body) -> np.ndarray:
    """CCW polygon ``[m, 2]`` of a validated ``solid.body`` table (shape-specific keys are
    checked by :func:`check_solid`)."""
    from ..efg.geometry import as_polygon, dam_profile, rectangle

    if body.shape == "rectangle":
        return rectangle(body.lo, body.hi)
    if body.shape == "polygon":
        return as_polygon(body.vertices, "solid.body.vertices")
    H, b, B, mu, hb = (body.height, body.crest_width, body.base_width, body.upstream_slope,
                       body.crest_block)
    md = (B - mu * H - b) / (H - hb)
    return dam_profile(H, b, mu, md, hb) + np.asarray(body.origin, float)


def named_edges(body) -> dict:
    """{edge name: polyline [k, 2]} of the body, each travelled with the body on its left."""
    from ..efg.geometry import signed_area

    poly = body_polygon(body)
    if body.shape == "rectangle":
        names = ("bottom", "right", "top", "left")
        return {n: np.array([poly[i], poly[(i + 1) % 4]]) for i, n in enumerate(names)}
    if body.shape == "polygon":
        v = np.asarray(body.vertices, float)
        if len(v) > 3 and np.allclose(v[0], v[-1]):
            v = v[:-1]
        ccw = signed_area(v) > 0
        m = len(v)
        return {f"edge{i}": (np.array([v[i], v[(i + 1) % m]]) if ccw
                             else np.array([v[(i + 1) % m], v[i]])) for i in range(m)}
    # dam_profile: heel, toe, [block corner], downstream crest edge, upstream crest edge
    m = len(poly)
    return {"base": poly[[0, 1]], "downstream": poly[1:m - 1], "crest": poly[[m - 2, m - 1]],
            "upstream": poly[[m - 1, 0]]}


def body_size(poly) -> float:
    return float(np.ptp(poly, axis=0).max())


def crack_tips(crack, poly) -> tuple:
    """(first end is a tip, last end is a tip) of one ``solid.cracks`` item: "auto" takes
    the ends strictly inside the body (an end on or outside the boundary is a mouth)."""
    from ..efg.geometry import distance_to_boundary, points_in_polygon

    if crack.tips != "auto":
        return {"start": (True, False), "end": (False, True), "both": (True, True)}[crack.tips]
    ends = np.asarray([crack.points[0], crack.points[-1]], float)
    tol = MOUTH_TOL * body_size(poly)
    inside = points_in_polygon(ends, poly) & (distance_to_boundary(ends, poly) > tol)
    return bool(inside[0]), bool(inside[1])


def refinement_radius(sc, poly) -> float:
    """The tip disc radius [× h]: ``refinement.radius`` or, for "auto", min(3, d/h − 2)
    with d the smallest distance of a tip to the body boundary (at least 1) — the setting
    of the validated edge crack (``mfjax.validation.cases.fracture_sif``: the refined disc
    keeps 2 h from a free edge, else points next to the mouth see too few nodes)."""
    from ..efg.geometry import distance_to_boundary

    s = sc.solid
    if s.refinement.radius != "auto":
        return float(s.refinement.radius)
    tips = []
    for c in s.cracks:
        t = crack_tips(c, poly)
        tips += [c.points[0]] if t[0] else []
        tips += [c.points[-1]] if t[1] else []
    if not tips:
        return 3.0
    d = float(np.min(distance_to_boundary(np.asarray(tips, float), poly)))
    return max(1.0, min(3.0, d / s.h - 2.0))


def edge_crack_reference(sc):
    """(W, a, σ, mouth side) of ``reference = "edge_crack"``, or a ConfigError naming
    ``solid.reference`` saying what the reference needs."""
    s = sc.solid
    f = "solid.reference"
    if s.body.shape != "rectangle":
        raise ConfigError(f, s.reference, "'edge_crack' only with body.shape = 'rectangle'")
    if len(s.cracks) != 1 or len(s.cracks[0].points) != 2:
        raise ConfigError(f, s.reference, "'edge_crack' with exactly one straight crack "
                          "(two points)")
    (x0, y0), (x1, y1) = s.cracks[0].points
    lo, hi = s.body.lo, s.body.hi
    W = hi[0] - lo[0]
    if abs(y1 - y0) > 1e-9 * W:
        raise ConfigError(f, s.reference, "'edge_crack' with a horizontal crack")
    tips = crack_tips(s.cracks[0], body_polygon(s.body))
    if tips == (False, True):
        mouth, tip = x0, x1
    elif tips == (True, False):
        mouth, tip = x1, x0
    else:
        raise ConfigError(f, s.reference, "'edge_crack' with one tip and a mouth on a side "
                          "edge")
    if mouth <= lo[0] + 1e-9 * W:
        a, side = tip - lo[0], "left"
    elif mouth >= hi[0] - 1e-9 * W:
        a, side = hi[0] - tip, "right"
    else:
        raise ConfigError(f, s.reference, "'edge_crack' with the crack mouth on the left or "
                          "right edge")
    tops = [ld for ld in s.loads if ld.edge == "top" and ld.kind == "traction"]
    if len(tops) != 1:
        raise ConfigError(f, s.reference, "'edge_crack' with one traction load on the "
                          "'top' edge (its y component is σ)")
    return W, a, float(tops[0].traction[1]), side


def _need(item, path, what, *keys):
    for k in keys:
        if getattr(item, k) is None:
            raise ConfigError(f"{path}.{k}", "<missing>", f"a value for {what}")


def _one_of(item, path, keys, what):
    given = [k for k in keys if getattr(item, k) is not None]
    if len(given) != 1:
        raise ConfigError(f"{path}.{keys[0]}", "<missing>" if not given else given,
                          f"exactly one of {', '.join(keys)} for {what}")
    return given[0]


def check_solid(sc) -> None:
    """Checks of the solid section that involve several fields (after field validation)."""
    from ..efg.geometry import distance_to_boundary, points_in_polygon, signed_area

    s = sc.solid
    b = s.body
    p = "solid.body"
    if b.shape == "rectangle":
        _need(b, p, "shape = 'rectangle'", "lo", "hi")
        if not (b.hi[0] > b.lo[0] and b.hi[1] > b.lo[1]):
            raise ConfigError(f"{p}.hi", list(b.hi), f"> lo = {list(b.lo)} in both axes")
    elif b.shape == "polygon":
        _need(b, p, "shape = 'polygon'", "vertices")
        v = np.asarray(b.vertices, float)
        if len(v) < 3:
            raise ConfigError(f"{p}.vertices", [list(q) for q in b.vertices], ">= 3 vertices")
        check_simple_polyline(f"{p}.vertices", b.vertices, True)
        if not abs(signed_area(v)) > 1e-12 * float(np.ptp(v, axis=0).max()) ** 2:
            raise ConfigError(f"{p}.vertices", [list(q) for q in b.vertices],
                              "a polygon enclosing a non-zero area")
    else:
        _need(b, p, "shape = 'dam'", "height", "crest_width", "base_width")
        if b.crest_block >= b.height:
            raise ConfigError(f"{p}.crest_block", b.crest_block, f"< height = {b.height:g} m")
        top = b.upstream_slope * b.height + b.crest_width
        if not b.base_width > top:
            raise ConfigError(f"{p}.base_width", b.base_width, f"> upstream_slope · height + "
                              f"crest_width = {top:g} m (a downstream face that slopes out)")
    poly = body_polygon(b)
    size = body_size(poly)
    lo, hi = poly.min(0), poly.max(0)
    thin = float(min(hi - lo))
    if not s.h <= 0.5 * thin:
        raise ConfigError("solid.h", s.h, f"<= half the body's smaller extent ({0.5 * thin:g} "
                          "m): at least three nodes across")
    if s.r_sif != "auto" and not s.r_sif <= 0.5 * thin:
        raise ConfigError("solid.r_sif", s.r_sif, f"<= half the body's smaller extent "
                          f"({0.5 * thin:g} m)")
    m = s.material
    bf = s.body_force
    if (bf.g != 0 or bf.a_h != 0) and m.rho == 0:
        raise ConfigError("solid.material.rho", m.rho, "> 0 with a body force (body_force.g "
                          "or body_force.a_h non-zero)")
    edges = named_edges(b)
    if not s.supports:
        raise ConfigError("solid.supports", [], "at least one [[solid.supports]] (a body "
                          "without supports moves as a rigid body)")
    for i, sup in enumerate(s.supports):
        q = f"solid.supports[{i}]"
        which = _one_of(sup, q, ("edge", "polyline", "point"), "a support")
        if which == "edge" and sup.edge not in edges:
            raise ConfigError(f"{q}.edge", sup.edge, f"an edge of the {b.shape}: {list(edges)}")
        if which == "point" and sup.components == "n":
            raise ConfigError(f"{q}.components", "n", "'x', 'y' or 'xy' at a point support")
        if which == "polyline":
            check_simple_polyline(f"{q}.polyline", sup.polyline, False)
    for i, ld in enumerate(s.loads):
        q = f"solid.loads[{i}]"
        which = _one_of(ld, q, ("edge", "polyline"), "a load")
        if which == "edge" and ld.edge not in edges:
            raise ConfigError(f"{q}.edge", ld.edge, f"an edge of the {b.shape}: {list(edges)}")
        if which == "polyline":
            check_simple_polyline(f"{q}.polyline", ld.polyline, False)
        _need(ld, q, f"kind = {ld.kind!r}", {"traction": "traction", "pressure": "pressure",
                                             "hydrostatic": "level",
                                             "westergaard": "level"}[ld.kind])
        if ld.kind == "westergaard":
            _need(ld, q, "kind = 'westergaard'", "acceleration")
    tol = MOUTH_TOL * size
    for i, c in enumerate(s.cracks):
        q = f"solid.cracks[{i}].points"
        check_simple_polyline(q, c.points, False)
        tips = crack_tips(c, poly)
        if not any(tips):
            raise ConfigError(f"solid.cracks[{i}].tips", c.tips, "a crack with a tip inside "
                              "the body (both ends lie on or outside the boundary)")
        ends = np.asarray([c.points[0], c.points[-1]], float)
        for e, is_tip in enumerate(tips):
            if is_tip and not (points_in_polygon(ends[e:e + 1], poly)[0]
                               and distance_to_boundary(ends[e:e + 1], poly)[0] > tol):
                raise ConfigError(q, [list(pt) for pt in c.points],
                                  f"its {'first' if e == 0 else 'last'} point (a tip) inside "
                                  "the body")
    g = s.growth
    if g.enabled:
        for k in ("K_Ic", "da"):
            if getattr(g, k) is None:
                raise ConfigError(f"solid.growth.{k}", "<missing>", "a value when "
                                  "growth.enabled = true")
        if g.initiation == "rankine":
            for k in ("f_t", "a0"):
                if getattr(g, k) is None:
                    raise ConfigError(f"solid.growth.{k}", "<missing>", "a value with "
                                      "initiation = 'rankine'")
        elif not s.cracks:
            raise ConfigError("solid.cracks", [], "at least one crack to grow, or "
                              "growth.initiation = 'rankine'")
        if not g.da < size:
            raise ConfigError("solid.growth.da", g.da, f"< the body size ({size:g} m)")
    if s.reference == "edge_crack":
        edge_crack_reference(sc)
    if not math.isfinite(size):  # pragma: no cover - bounded by MAX_ABS
        raise ConfigError("solid.body", size, "a finite body")
