"""Fixed-capacity neighbour search (the seed's linked cells, appendix A.2).

Public contract (implementation in ``grid.py``, Verlet lists in ``verlet.py``; ``brute.py``
is the O(N²) reference used by the tests):

- ``allocate(positions, cutoff, lo, hi, periodic=None, capacity_factor=1.5, n_queries=None,
  queries=None)`` (host, numpy) -> :class:`GridSpec`, a frozen, hashable, static
  description: cells ≥ cutoff per axis (≥ cutoff/2 along a non-periodic fast axis), box,
  periodic axes, ``cell_capacity`` (points per stencil *run* of 5 consecutive half-cells,
  see ``grid.py``) and ``max_neighbors``, both
  measured on ``positions`` (and ``queries``) × capacity_factor. A periodic axis needs a box
  length ≥ 3·cutoff. Bad input raises :class:`mfjax.errors.ConfigError`.
- ``update(spec, positions) -> NeighborList``: jitted (spec static), neighbours r < cutoff
  of every particle among the same set, **self included**, padded with the sentinel ``n``
  (= number of positions). Slots of a row are filled first; their order is unspecified.
- ``query(spec, sources, queries) -> NeighborList``: neighbours among ``sources`` of each
  query point (MLS evaluation points, probes), padded with ``len(sources)``. For per-node
  support radii use cutoff ≥ the largest support and mask in the caller.
- ``host_query(spec, sources, queries) -> (NeighborList, count)``: the numpy twin of
  ``query`` for non-periodic grids (same cells, runs, slots and overflow flag, no
  compilation per spec): host set-ups such as the MLS support lists; ``allocate_runs``
  allocates for it (run occupancy only, ``max_neighbors`` = ``scan_bound(spec)``).
- ``displacement(spec, xi, xj)``: xi − xj, minimum image on periodic axes.
- ``NeighborList.overflow`` is True if any capacity was exceeded (results then incomplete and
  must not be used); ``NeighborList.n_out_of_domain`` counts points outside the
  (non-periodic) box — they are excluded (no neighbours, nobody's neighbour), not clamped.
- Verlet lists (``verlet.py``), the package's one neighbour cache (the SPH step's cache
  is a ``VerletList``): ``verlet_allocate(positions, cutoff, skin, lo, hi, ...)``,
  ``verlet_init`` / ``verlet_empty`` (built at the first update), ``verlet_build``,
  ``verlet_update`` (rebuilds inside jit only when the cache is empty or some point moved
  more than skin/2; an optional ``build_fn`` replaces the plain grid update, e.g. split
  lists), ``needs_rebuild``.
- Periodic boxes (``space.py``): ``minimum_image``, ``wrap``, ``wrap_offset`` — the one
  implementation every periodic displacement / wrap of the package uses.

Overflow protocol for a run loop (DESIGN rule 5): run a chunk of steps with ``lax.scan``,
OR the per-step ``overflow`` flags into the carried status; on the host, if set, discard the
chunk, ``spec = ensure_capacity(spec, x)`` with positions where it overflowed (it measures
and grows, never shrinks; ``spec.grow()`` is the blind fallback), and re-run the chunk from
its start state. A changed spec recompiles once; new positions of the same shape never do.
"""
from .brute import brute_force_neighbors
from .grid import (allocate, allocate_runs, cell_ids, displacement, ensure_capacity,
                   host_query, measure_capacity, query, scan_bound, update)
from .types import GridSpec, NeighborList
from .space import minimum_image, minimum_image_axis, wrap, wrap_offset
from .verlet import (VerletList, VerletSpec, needs_rebuild, verlet_allocate, verlet_build,
                     verlet_empty, verlet_init, verlet_update)

__all__ = ["GridSpec", "NeighborList", "brute_force_neighbors", "allocate", "update",
           "query", "host_query", "allocate_runs", "scan_bound", "displacement", "ensure_capacity", "measure_capacity", "cell_ids",
           "VerletSpec", "VerletList", "verlet_allocate", "verlet_init", "verlet_update",
           "verlet_build", "verlet_empty", "needs_rebuild", "minimum_image",
           "minimum_image_axis", "wrap", "wrap_offset"]
