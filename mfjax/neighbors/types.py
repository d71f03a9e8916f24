"""Typed containers of the neighbour search."""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax


class NeighborList(NamedTuple):
    """Neighbour indices of N points.

    idx:  [N, max_neighbors] int32, sentinel = number of source points for empty slots.
    overflow: [] bool, True if a capacity (cell occupancy or neighbour slots) was exceeded.
    n_out_of_domain: [] int32, points outside the non-periodic grid box.
    """

    idx: jax.Array
    overflow: jax.Array
    n_out_of_domain: jax.Array


@dataclass(frozen=True)
class GridSpec:
    """Static description of a cell grid (hashable: safe as a jit static argument).

    cutoff: interaction radius [m] (<= cell size); lo, hi: domain box corners [m];
    n_cells: cells per axis; periodic: per-axis periodicity; cell_capacity: max points
    in one stencil run (5 consecutive half-cells along the grid's fast axis, 1 cell if that
    axis is periodic; see ``grid.py``); max_neighbors: neighbour slots per point;
    tail_neighbors: slots of the tail rows of a split search (:func:`grid.update_split`,
    neighbours among the head points only), None when not allocated for one;
    n_head: static number of head points (rows ``[:n_head]``; the fluid of a fluid-first
    SPH set) that a split search and the owner's specialised step use, None if the set is
    not ordered that way (part of the static structure, never read from traced values).
    """

    cutoff: float
    lo: tuple
    hi: tuple
    n_cells: tuple
    periodic: tuple
    cell_capacity: int
    max_neighbors: int
    tail_neighbors: int | None = None
    n_head: int | None = None

    @property
    def dim(self) -> int:
        return len(self.lo)

    @property
    def cell_size(self) -> tuple:
        return tuple((h - l) / n for l, h, n in zip(self.lo, self.hi, self.n_cells))

    @property
    def box_length(self) -> tuple:
        return tuple(h - l for l, h in zip(self.lo, self.hi))

    def grow(self, factor: float = 1.5) -> "GridSpec":
        """A spec with all capacities multiplied by ``factor`` (after an overflow)."""
        from dataclasses import replace

        mx = int(self.max_neighbors * factor) + 1
        tail = (None if self.tail_neighbors is None
                else min(int(self.tail_neighbors * factor) + 1, mx))
        return replace(self, cell_capacity=int(self.cell_capacity * factor) + 1,
                       max_neighbors=mx, tail_neighbors=tail)
