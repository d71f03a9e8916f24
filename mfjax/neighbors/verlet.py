"""Verlet (skin) neighbour lists on top of the cell grid.

A list built with cutoff r_c + skin stays a superset of the true r < r_c neighbours until
some point has moved more than skin/2 from where the list was built: two points approach
each other by at most twice the largest displacement (Verlet 1967; Allen & Tildesley,
*Computer Simulation of Liquids*, §5.3.1). Rebuilding only then, inside jit with
``lax.cond``, takes the O(N log N) grid update out of most SPH steps; the price is a longer
list (more slots per point) that the pair loop masks with r < r_c (kernels vanish there
anyway, so an unmasked SPH sum is also correct, just slower).

Protocol: ``vspec = verlet_allocate(...)``; ``vl = verlet_init(vspec, x)``; every step
``vl = verlet_update(vspec, vl, x)``; after a chunk, if ``vl.nbrs.overflow`` grow the grid
(``replace(vspec, grid=ensure_capacity(vspec.grid, x))``) and re-run the chunk.
``n_out_of_domain`` is measured at rebuilds only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..errors import require
from .grid import allocate, displacement, update
from .types import GridSpec, NeighborList

__all__ = ["VerletSpec", "VerletList", "verlet_allocate", "verlet_init", "verlet_update",
           "needs_rebuild"]


@dataclass(frozen=True)
class VerletSpec:
    """Static: the grid (its cutoff = interaction radius + skin) and the skin [m]."""

    grid: GridSpec
    skin: float

    @property
    def interaction_radius(self) -> float:
        return self.grid.cutoff - self.skin


class VerletList(NamedTuple):
    """nbrs: neighbour list within cutoff + skin at ``x_ref`` [n, dim] (positions of the
    last rebuild); n_rebuilds: [] int32 counter of rebuilds (diagnostics)."""

    nbrs: NeighborList
    x_ref: jax.Array
    n_rebuilds: jax.Array


def verlet_allocate(positions, cutoff, skin, lo, hi, periodic=None, capacity_factor=1.5,
                    queries=None) -> VerletSpec:
    """:func:`allocate` with cutoff + skin (skin ≥ 0 [m], finite)."""
    skin = float(skin)
    require(math.isfinite(skin) and skin >= 0, "skin", skin, "a finite value >= 0")
    grid = allocate(positions, float(cutoff) + skin, lo, hi, periodic, capacity_factor,
                    queries=queries)
    return VerletSpec(grid, skin)


def verlet_init(vspec: VerletSpec, positions) -> VerletList:
    positions = jnp.asarray(positions)
    return VerletList(update(vspec.grid, positions), positions, jnp.zeros((), jnp.int32))


def needs_rebuild(vspec: VerletSpec, x_ref, positions):
    """[] bool: some point moved more than skin/2 (minimum image) since ``x_ref``."""
    d = displacement(vspec.grid, positions, x_ref)
    if not d.shape[0]:
        return jnp.zeros((), bool)
    r2 = d[:, 0] * d[:, 0]
    for a in range(1, d.shape[1]):
        r2 = r2 + d[:, a] * d[:, a]
    # any(r2 > thr), not max(r2) > thr: XLA:CPU (jax 0.10) hands a float reduction to a
    # scalar to its YNNPACK path, measured 0.7-1 ms for 23.6k points; the bool reduction
    # takes ~0.06 ms (it was ~3 % of a 20k-particle SPH step)
    return jnp.any(r2 > (0.5 * vspec.skin) ** 2)


def verlet_update(vspec: VerletSpec, vl: VerletList, positions) -> VerletList:
    """Rebuild the list at ``positions`` if :func:`needs_rebuild`, else keep it (jit-able;
    ``lax.cond`` executes only the taken branch on CPU/GPU)."""
    positions = jnp.asarray(positions, vl.x_ref.dtype)

    def rebuild(_):
        return VerletList(update(vspec.grid, positions), positions, vl.n_rebuilds + 1)

    def keep(_):
        return vl

    return jax.lax.cond(needs_rebuild(vspec, vl.x_ref, positions), rebuild, keep, None)
