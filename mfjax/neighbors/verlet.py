"""Verlet (skin) neighbour lists on top of the cell grid.

A list built with cutoff r_c + skin stays a superset of the true r < r_c neighbours until
some point has moved more than skin/2 from where the list was built: two points approach
each other by at most twice the largest displacement (Verlet 1967; Allen & Tildesley,
*Computer Simulation of Liquids*, §5.3.1). Rebuilding only then, inside jit with
``lax.cond``, takes the O(N log N) grid update out of most SPH steps; the price is a longer
list (more slots per point) that the pair loop masks with r < r_c (kernels vanish there
anyway, so an unmasked SPH sum is also correct, just slower).

Protocol: ``vspec = verlet_allocate(...)``; ``vl = verlet_init(vspec, x)`` (or
``verlet_empty``: built at the first update); every step
``vl = verlet_update(vspec, vl, x)``; after a chunk, if ``vl.overflow`` grow the grid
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
           "verlet_build", "verlet_empty", "needs_rebuild"]


@dataclass(frozen=True)
class VerletSpec:
    """Static: the grid (its cutoff = interaction radius + skin) and the skin [m]."""

    grid: GridSpec
    skin: float

    @property
    def interaction_radius(self) -> float:
        return self.grid.cutoff - self.skin


class VerletList(NamedTuple):
    """The one neighbour cache of the package (the SPH step's cache is this type,
    :mod:`mfjax.sph.cache`).

    idx: [n, K] int32 neighbours within cutoff + skin at ``x_ref`` (sentinel n);
    x_ref: [n, dim] positions of the last build; overflow: [] bool, OR over all builds
    since the cache was made (the host re-allocates and re-runs); n_out: [] int32
    out-of-domain count of the last build; n_builds: [] int32 builds so far (0: empty
    cache, the next :func:`verlet_update` builds)."""

    idx: jax.Array
    x_ref: jax.Array
    overflow: jax.Array
    n_out: jax.Array
    n_builds: jax.Array

    @property
    def nbrs(self) -> NeighborList:
        return NeighborList(self.idx, self.overflow, self.n_out)

    @property
    def n_rebuilds(self):
        """Builds after the first (diagnostics)."""
        return self.n_builds - 1


def verlet_allocate(positions, cutoff, skin, lo, hi, periodic=None, capacity_factor=1.5,
                    queries=None) -> VerletSpec:
    """:func:`allocate` with cutoff + skin (skin ≥ 0 [m], finite)."""
    skin = float(skin)
    require(math.isfinite(skin) and skin >= 0, "skin", skin, "a finite value >= 0")
    grid = allocate(positions, float(cutoff) + skin, lo, hi, periodic, capacity_factor,
                    queries=queries)
    return VerletSpec(grid, skin)


def verlet_empty(vspec: VerletSpec, positions) -> VerletList:
    """A cache that builds at the first :func:`verlet_update` (no grid work here, so a
    scanned program holds a single build instance)."""
    n = positions.shape[0]
    return VerletList(jnp.full((n, vspec.grid.max_neighbors), n, jnp.int32),
                      jax.lax.stop_gradient(positions), jnp.asarray(False),
                      jnp.asarray(0, jnp.int32), jnp.asarray(0, jnp.int32))


def verlet_build(vspec: VerletSpec, positions, prev: VerletList | None = None,
                 build_fn=None) -> VerletList:
    """List at ``positions`` (``build_fn(positions) -> NeighborList``, default
    :func:`update` on ``vspec.grid``); overflow OR-ed with ``prev``'s, builds counted."""
    xs = jax.lax.stop_gradient(positions)
    nl = update(vspec.grid, xs) if build_fn is None else build_fn(xs)
    ov = nl.overflow if prev is None else (nl.overflow | prev.overflow)
    nb = jnp.asarray(1, jnp.int32) if prev is None else prev.n_builds + 1
    return VerletList(nl.idx, xs, ov, nl.n_out_of_domain.astype(jnp.int32), nb)


def verlet_init(vspec: VerletSpec, positions) -> VerletList:
    return verlet_build(vspec, jnp.asarray(positions))


def needs_rebuild(vspec: VerletSpec, x_ref, positions):
    """[] bool: some point moved more than skin/2 (minimum image) since ``x_ref``."""
    d = displacement(vspec.grid, positions, x_ref)
    if not d.shape[0]:
        return jnp.zeros((), bool)
    r2 = d[:, 0] * d[:, 0]
    for a in range(1, d.shape[1]):
        r2 = r2 + d[:, a] * d[:, a]
    # any(r2 > thr), not max(r2) > thr: XLA:CPU hands a float reduction to a scalar to
    # its slow YNNPACK path (docs/performance.md)
    return jnp.any(r2 > (0.5 * vspec.skin) ** 2)


def verlet_update(vspec: VerletSpec, vl: VerletList, positions, build_fn=None) -> VerletList:
    """Rebuild the list at ``positions`` if the cache is empty or :func:`needs_rebuild`
    (always with skin = 0), else keep it (jit-able; ``lax.cond`` executes only the taken
    branch). ``build_fn`` as in :func:`verlet_build`."""
    positions = jnp.asarray(positions, vl.x_ref.dtype)
    if vspec.skin == 0.0:
        return verlet_build(vspec, positions, vl, build_fn)
    need = needs_rebuild(vspec, vl.x_ref, jax.lax.stop_gradient(positions)) | (vl.n_builds == 0)
    return jax.lax.cond(need, lambda: verlet_build(vspec, positions, vl, build_fn),
                        lambda: vl)
