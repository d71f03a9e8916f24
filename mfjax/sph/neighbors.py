"""Verlet-skin neighbour cache on top of :mod:`mfjax.neighbors` (the cell grid).

The grid is built with cutoff h + skin; inside the scan the list is rebuilt (``lax.cond``,
the skin test of :func:`mfjax.neighbors.verlet.needs_rebuild`)
only when some particle moved more than skin/2 since the last build, which keeps every
pair with r < h in the list (two particles approach by at most skin between builds).
With skin = 0 the list is rebuilt every step. Overflow and out-of-domain counts are OR-ed
/ kept so the host can re-allocate and re-run the chunk (DESIGN rule 5).
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..neighbors import grid
from ..neighbors.verlet import VerletSpec, needs_rebuild
from ..neighbors.types import GridSpec


class NeighborCache(NamedTuple):
    """idx [n, K] int32 (sentinel n); x_ref [n, d] positions at the last build; overflow []
    bool (any build in this chunk overflowed); n_out [] int32 out-of-domain count of the
    last build; n_builds [] int32 builds so far."""

    idx: jax.Array
    x_ref: jax.Array
    overflow: jax.Array
    n_out: jax.Array
    n_builds: jax.Array


def allocate(cfg, x, capacity_factor=None) -> GridSpec:
    """Host: grid spec for positions ``x`` [n, d] with cutoff h + skin and the box of cfg.

    Cell (run) occupancy gets the head-room ``cfg.capacity_factor``, word-aligned
    (:func:`mfjax.neighbors.grid.aligned_run_capacity`) when at least
    ``cfg.neighbor_factor`` remains; neighbour slots get the smaller ``cfg.neighbor_factor`` (slots cost work in every rate evaluation; an
    overflow is detected and the chunk re-run). An explicit ``capacity_factor`` applies
    to both, unaligned."""
    spec = grid.allocate(x, cfg.cutoff, cfg.lo, cfg.hi, cfg.periodic, capacity_factor=1.0)
    if capacity_factor is not None:
        f = float(capacity_factor)
        return dataclasses.replace(
            spec, cell_capacity=max(int(math.ceil(spec.cell_capacity * f)), 1),
            max_neighbors=max(int(math.ceil(spec.max_neighbors * f)), 1))
    return dataclasses.replace(
        spec, cell_capacity=grid.aligned_run_capacity(
            spec.cell_capacity, cfg.capacity_factor, cfg.neighbor_factor),
        max_neighbors=max(int(math.ceil(spec.max_neighbors * cfg.neighbor_factor)), 1))


def reallocate(cfg, spec: GridSpec, x) -> GridSpec:
    """Host, after an overflow at positions ``x``: capacities re-measured on ``x`` with the
    head-rooms of :func:`allocate`, never shrinking, and grown ×1.5 at least if the
    measurement still fits ``spec`` (the overflow happened between ``x`` samples)."""
    occ, nb = grid.measure_capacity(x, spec.cutoff, spec.lo, spec.hi, spec.periodic,
                                    spec.n_cells)
    if occ <= spec.cell_capacity and nb <= spec.max_neighbors:
        return spec.grow()
    return dataclasses.replace(
        spec,
        cell_capacity=max(spec.cell_capacity,
                          grid.aligned_run_capacity(occ, cfg.capacity_factor,
                                                    cfg.neighbor_factor)),
        max_neighbors=max(spec.max_neighbors, int(math.ceil(nb * cfg.neighbor_factor))))


def make_neighbor_fns(cfg, spec: GridSpec):
    """(build(x) -> NeighborCache, maybe_update(cache, x) -> NeighborCache).

    ``maybe_update`` always builds when ``cache.n_builds == 0`` (see :func:`empty_cache`)."""
    vspec = VerletSpec(spec, cfg.skin)  # the skin test of mfjax.neighbors.verlet

    def build(x, prev=None):
        xs = jax.lax.stop_gradient(x)
        nl = grid.update(spec, xs)
        ov = nl.overflow if prev is None else (nl.overflow | prev.overflow)
        nb = jnp.asarray(1, jnp.int32) if prev is None else prev.n_builds + 1
        return NeighborCache(nl.idx, xs, ov, nl.n_out_of_domain.astype(jnp.int32), nb)

    def maybe_update(cache, x):
        if cfg.skin == 0.0:
            return build(x, cache)
        moved = needs_rebuild(vspec, cache.x_ref, jax.lax.stop_gradient(x))
        need = moved | (cache.n_builds == 0)
        return jax.lax.cond(need, lambda: build(x, cache), lambda: cache)

    return build, maybe_update


def empty_cache(spec: GridSpec, x) -> NeighborCache:
    """A cache that forces a build at the first ``maybe_update`` (no grid work here, so a
    runner contains a single neighbour-build instance: smaller program, faster compile)."""
    n = x.shape[0]
    return NeighborCache(jnp.full((n, spec.max_neighbors), n, jnp.int32),
                         jax.lax.stop_gradient(x), jnp.asarray(False),
                         jnp.asarray(0, jnp.int32), jnp.asarray(0, jnp.int32))
