"""Verlet-skin neighbour cache on top of :mod:`mfjax.neighbors` (the cell grid).

The grid is built with cutoff h + skin; inside the scan the list is rebuilt (``lax.cond``,
the skin test of :func:`mfjax.neighbors.verlet.needs_rebuild`)
only when some particle moved more than skin/2 since the last build, which keeps every
pair with r < h in the list (two particles approach by at most skin between builds).
With skin = 0 the list is rebuilt every step. Overflow and out-of-domain counts are OR-ed
/ kept so the host can re-allocate and re-run the chunk (DESIGN rule 5).

Split wall rows: when the particles are ordered fluid first and the wall rows read only
their fluid neighbours (:func:`walls_read_fluid_only`: Adami's extrapolation, no-slip
ghost velocities, the continuity rate of dynamic-boundary walls — not continuity walls
with summation density), the list is built by
:func:`mfjax.neighbors.grid.update_split`: wall rows hold only their fluid neighbours, in
the first ``spec.tail_neighbors`` slots (measured at allocation; about half a fluid row's
count). The wall pass of the rates then runs on those slots only (about half the work
of a full row; docs/performance.md).
"""
from __future__ import annotations

import dataclasses
import math
import jax
import jax.numpy as jnp
import numpy as np

from ..neighbors import grid
from ..neighbors.verlet import VerletList, VerletSpec, verlet_build, verlet_empty, verlet_update
from ..neighbors.types import GridSpec
from .state import FLUID


#: the SPH step's cache is the package's Verlet cache (one mechanism, DESIGN rule 14):
#: idx [n, K] int32 (sentinel n), x_ref [n, d], overflow [] bool, n_out [] int32,
#: n_builds [] int32
NeighborCache = VerletList


def walls_read_fluid_only(cfg) -> bool:
    """Whether the wall rows of the rates read only their fluid neighbours (then a
    fluid-first list may hold just those, see the module docstring): true unless the
    walls are continuity walls with summation density (their ρ sums all neighbours;
    the continuity rate of a wall row sums its fluid neighbours only)."""
    return not (cfg.wall_pressure == "continuity" and cfg.density == "summation")


def _split_count(cfg, kind):
    """Static fluid count when ``kind`` [n] (host) is fluid first with walls behind that
    read only fluid neighbours; else None (one list over all rows)."""
    if kind is None or not walls_read_fluid_only(cfg):
        return None
    k = np.asarray(kind)
    nf = int(np.sum(k == FLUID))
    return nf if (0 < nf < k.shape[0] and bool(np.all(k[:nf] == FLUID))) else None


# slots a multiple of the float32 vector width of the [n, K] loops (docs/performance.md)
_SLOT_MULTIPLE, _SLOT_MIN_HEADROOM = 8, 1.1


def _slots(nb, cfg):
    return grid.aligned_capacity(nb, cfg.neighbor_factor,
                                 min(_SLOT_MIN_HEADROOM, cfg.neighbor_factor), _SLOT_MULTIPLE)


def _tail_need(spec: GridSpec, x, nf):
    """Host: max number of fluid neighbours (r < cutoff) of a wall particle."""
    x = np.asarray(x)
    _, nb = grid.measure_capacity(x[:nf], spec.cutoff, spec.lo, spec.hi, spec.periodic,
                                  spec.n_cells, queries=x[nf:], count_points=False)
    return nb


def allocate(cfg, x, capacity_factor=None, kind=None) -> GridSpec:
    """Host: grid spec for positions ``x`` [n, d] with cutoff h + skin and the box of cfg.

    Cell (run) occupancy gets the head-room ``cfg.capacity_factor``, word-aligned
    (:func:`mfjax.neighbors.grid.aligned_run_capacity`) when at least
    ``cfg.neighbor_factor`` remains; neighbour slots get the smaller ``cfg.neighbor_factor`` (slots cost work in every rate evaluation; an
    overflow is detected and the chunk re-run), rounded down to a multiple of 8 when
    ≥ 1.1 remains (``_SLOT_MULTIPLE``). An explicit ``capacity_factor`` applies to both,
    unaligned. ``kind`` [n] (optional): with a fluid-first order whose walls read
    only fluid neighbours, the wall rows' slots (``tail_neighbors``) are measured too and
    the SPH step builds split lists (module docstring); ``spec.n_head`` records the static
    fluid count of a fluid-first ``kind`` (the runners specialise the rates to it)."""
    spec = grid.allocate(x, cfg.cutoff, cfg.lo, cfg.hi, cfg.periodic, capacity_factor=1.0)
    if capacity_factor is not None:
        f = float(capacity_factor)
        cap = max(int(math.ceil(spec.cell_capacity * f)), 1)
        mx = max(int(math.ceil(spec.max_neighbors * f)), 1)
    else:
        f = cfg.neighbor_factor
        cap = grid.aligned_run_capacity(spec.cell_capacity, cfg.capacity_factor,
                                        cfg.neighbor_factor)
        mx = _slots(spec.max_neighbors, cfg)
    nf = _split_count(cfg, kind)
    tail = None
    if nf is not None:
        tail = min(max(int(math.ceil(_tail_need(spec, x, nf) * f)), 1), mx)
    return dataclasses.replace(spec, cell_capacity=cap, max_neighbors=mx, tail_neighbors=tail,
                               n_head=fluid_first_count(kind))


def fluid_first_count(kind):
    """Host: static fluid count of a fluid-first ``kind`` [n] (all fluid rows before all
    others), None if ``kind`` is None or not so ordered (then the generic rates run)."""
    if kind is None:
        return None
    from .rates import fluid_count  # rates imports this module

    return fluid_count(kind)


def reallocate(cfg, spec: GridSpec, x, kind=None) -> GridSpec:
    """Host, after an overflow at positions ``x``: capacities re-measured on ``x`` with the
    head-rooms of :func:`allocate`, never shrinking, and grown ×1.5 at least if the
    measurement still fits ``spec`` (the overflow happened between ``x`` samples).
    The fluid count of split lists is the spec's own ``n_head`` (``kind`` is accepted for
    compatibility and not read)."""
    occ, nb = grid.measure_capacity(x, spec.cutoff, spec.lo, spec.hi, spec.periodic,
                                    spec.n_cells)
    nf = spec.n_head if spec.tail_neighbors is not None else None
    nt = _tail_need(spec, x, nf) if nf is not None else 0
    if (occ <= spec.cell_capacity and nb <= spec.max_neighbors
            and nt <= (spec.tail_neighbors or 0)):
        return spec.grow()
    mx = max(spec.max_neighbors, _slots(nb, cfg))
    tail = spec.tail_neighbors
    if tail is not None:
        tail = min(max(tail, int(math.ceil(nt * cfg.neighbor_factor))), mx)
    return dataclasses.replace(
        spec,
        cell_capacity=max(spec.cell_capacity,
                          grid.aligned_run_capacity(occ, cfg.capacity_factor,
                                                    cfg.neighbor_factor)),
        max_neighbors=mx, tail_neighbors=tail)


def wall_slots(cfg, spec: GridSpec, n_fluid):
    """Slots of the wall rows when the step builds split lists (static), else None: a
    spec with ``tail_neighbors``, a static fluid count and walls that read fluid only."""
    if spec.tail_neighbors is None or n_fluid is None or not walls_read_fluid_only(cfg):
        return None
    return int(spec.tail_neighbors)


def make_neighbor_fns(cfg, spec: GridSpec, n_fluid=None):
    """(build(x) -> NeighborCache, maybe_update(cache, x) -> NeighborCache).

    ``maybe_update`` is :func:`mfjax.neighbors.verlet.verlet_update` (builds when
    ``cache.n_builds == 0``, see :func:`empty_cache`, or when a particle moved more than
    skin/2). n_fluid: static fluid count of fluid-first positions (``spec.n_head`` for a
    spec allocated with ``kind``); with :func:`wall_slots` not None the lists are split
    (wall rows: fluid neighbours only)."""
    vspec = VerletSpec(spec, cfg.skin)
    slots = wall_slots(cfg, spec, n_fluid)

    def grid_build(xs):
        return (grid.update(spec, xs) if slots is None or int(n_fluid) >= xs.shape[0]
                else grid.update_split(spec, xs, int(n_fluid), slots))

    def build(x, prev=None):
        return verlet_build(vspec, x, prev, grid_build)

    def maybe_update(cache, x):
        return verlet_update(vspec, cache, x, grid_build)

    return build, maybe_update


def empty_cache(spec: GridSpec, x) -> NeighborCache:
    """A cache that forces a build at the first ``maybe_update`` (no grid work here, so a
    runner contains a single neighbour-build instance: smaller program, faster compile)."""
    return verlet_empty(VerletSpec(spec, 0.0), x)
