"""Load-time checks of a scene's geometry and schedule that involve several fields.

Called by :func:`mfjax.scenes.schema.validate` after the field-by-field validation, so a
scene that cannot be meant stops at load (exit 2) with the field named, before anything is
allocated: lattice spacings that do not fit a body (with the nearest spacings that do),
self-intersecting or doubling-back polylines and polygons (naming the crossing segments),
zero-area polygons, fluid bodies outside an explicit domain, and the output schedule (an
interval longer than ``t_end`` or not dividing it is adjusted with a notice).
"""
from __future__ import annotations

import math

from ..errors import ConfigError

REL = 1e-6  # the tolerance fill_rectangle accepts for "dx divides the side"


def _fits(dx: float, L: float) -> bool:
    n = round(L / dx)
    return n >= 1 and abs(n * dx - L) <= REL * L


def fitting_spacings(dx: float, lengths) -> tuple:
    """The nearest spacings below and above ``dx`` that divide every length of ``lengths``
    [m] (each side a whole number of spacings), or None where there is none near dx."""
    cands = set()
    for L in lengths:
        n0 = max(1, int(L / dx))
        for n in range(max(1, n0 - 50), n0 + 52):
            cands.add(L / n)
    ok = sorted(c for c in cands if all(_fits(c, L) for L in lengths))
    below = max((c for c in ok if c < dx), default=None)
    above = min((c for c in ok if c > dx), default=None)
    return below, above


def check_lattice(sc) -> None:
    """A Cartesian rectangle (fluid body or solid wall block) needs dx to divide its sides
    (its particles sit on the shared cell-centred lattice, dx/2 inside each edge; a gap or
    squeezed row would change its mass or its distance to the walls). The message names the
    nearest spacings that fit every such side of the scene."""
    dx = sc.resolution.dx
    sides = []  # (field, length)
    for i, fl in enumerate(sc.geometry.fluid):
        if fl.shape == "rectangle":
            p = f"geometry.fluid[{i}]"
            sides.append((f"{p} width", fl.hi[0] - fl.lo[0]))
            if sc.resolution.packing == "cartesian":
                sides.append((f"{p} height", fl.hi[1] - fl.lo[1]))
    for i, w in enumerate(sc.geometry.walls):
        if w.shape == "rectangle":
            p = f"geometry.walls[{i}]"
            sides += [(f"{p} width", w.hi[0] - w.lo[0]), (f"{p} height", w.hi[1] - w.lo[1])]
    bad = [(f, L) for f, L in sides if not _fits(dx, L)]
    if not bad:
        return
    lo, hi = fitting_spacings(dx, [L for _, L in sides])
    near = " or ".join(f"{c:.6g}" for c in (lo, hi) if c is not None)
    what = ", ".join(f"{f} {L:g} m" for f, L in bad)
    hint = (f"; the nearest spacings that fit every rectangle are {near} m" if near else
            "; no spacing near it fits every rectangle: make the sides commensurate")
    raise ConfigError("resolution.dx", dx, f"a spacing that divides the {what} (a whole "
                      f"number of particles across){hint}")


def _segment_text(vertices, closed, i):
    a = vertices[i]
    b = vertices[(i + 1) % len(vertices)] if closed else vertices[i + 1]
    return f"segment {i} {list(a)}->{list(b)}"


def check_polylines(sc) -> None:
    """Polyline walls and polygon fluid bodies must be simple: no segment crosses, touches
    or doubles back over another (one test: :func:`mfjax.sph.builders.polyline_crossings`);
    polygons must enclose an area."""
    from ..efg.geometry import signed_area
    from ..sph.builders import polyline_crossings
    import numpy as np

    items = [(f"geometry.walls[{i}].vertices", w.vertices, bool(w.closed))
             for i, w in enumerate(sc.geometry.walls) if w.shape == "polyline"]
    items += [(f"geometry.fluid[{i}].vertices", fl.vertices, True)
              for i, fl in enumerate(sc.geometry.fluid) if fl.shape == "polygon"]
    for path, verts, closed in items:
        v = np.asarray(verts, float)
        seg = np.diff(np.vstack([v, v[:1]]) if closed else v, axis=0)
        k = np.flatnonzero(np.hypot(seg[:, 0], seg[:, 1]) == 0)
        if k.size:
            raise ConfigError(path, [list(p) for p in verts],
                              f"distinct consecutive vertices (vertex {int(k[0])} repeats)")
        if closed:
            ext = float(np.ptp(v, axis=0).max())
            if not abs(signed_area(v)) > 1e-12 * ext * ext:
                raise ConfigError(path, [list(p) for p in verts], "a polygon enclosing a "
                                  "non-zero area (these vertices are collinear)")
        cr = polyline_crossings(v, closed)
        if cr:
            pairs = "; ".join(f"{_segment_text(verts, closed, i)} meets "
                              f"{_segment_text(verts, closed, j)}" for i, j in cr[:3])
            more = f" (and {len(cr) - 3} more pairs)" if len(cr) > 3 else ""
            raise ConfigError(path, [list(p) for p in verts],
                              f"a simple {'polygon' if closed else 'polyline'} (no segment "
                              f"crossing, touching or doubling back over another): {pairs}{more}")


def body_bounds(fl):
    """Bounding box (lo, hi) of a fluid body's geometry [m]."""
    if fl.shape == "rectangle":
        return tuple(fl.lo), tuple(fl.hi)
    if fl.shape == "polygon":
        xs, ys = zip(*fl.vertices)
        return (min(xs), min(ys)), (max(xs), max(ys))
    r = fl.radius
    return (fl.centre[0] - r, fl.centre[1] - r), (fl.centre[0] + r, fl.centre[1] + r)


def check_domain(sc) -> None:
    """With an explicit domain, every fluid body must lie inside it (a particle outside the
    neighbour grid's box stops the run at its first step)."""
    d = sc.domain
    if d.lo is None:
        return
    for i, fl in enumerate(sc.geometry.fluid):
        lo, hi = body_bounds(fl)
        if any(lo[k] < d.lo[k] or hi[k] > d.hi[k] for k in (0, 1)):
            raise ConfigError(f"geometry.fluid[{i}]", f"{fl.shape} spanning {list(lo)}..{list(hi)}",
                              f"a body inside domain.lo = {list(d.lo)}, domain.hi = {list(d.hi)}")


def output_schedule(sc):
    """The output interval actually used and the notices about it: an interval longer than
    t_end writes the final frame only (interval = t_end); one that does not divide t_end is
    shortened to t_end / ceil(t_end / interval), so the last frame is at t_end."""
    t_end = sc.time.t_end
    iv = sc.output.interval
    if iv is None:
        return sc, ()
    n = max(1, math.ceil(t_end / iv - 1e-9))
    new = t_end / n
    if abs(new - iv) <= 1e-9 * iv:
        return sc, ()
    if iv > t_end:
        msg = (f"output.interval = {iv:g} s exceeds time.t_end = {t_end:g} s: writing the "
               f"initial and the final frame only")
    else:
        msg = (f"output.interval = {iv:g} s does not divide time.t_end = {t_end:g} s: using "
               f"{new:.6g} s ({n} frames after the initial one, the last at t_end)")
    from dataclasses import replace

    return replace(sc, output=replace(sc.output, interval=new)), (msg,)
