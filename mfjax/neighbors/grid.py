"""Fixed-capacity linked-cell neighbour search (seed appendix A.2, Abb. A.3b/A.4), in JAX.

The seed keeps a linked list of particles per cell and scans the 8 (2-D) adjacent cells. A
linked list is a pointer structure that does not map onto array programs, so the same
algorithm is expressed with sorted arrays (cf. jax-md's cell list, GPU "counting sort"
neighbour grids):

1. every point gets a cell and a linear cell id in which one *fast axis* varies fastest
   (the last non-periodic axis; the last axis if all are periodic). Cells are ≥ cutoff on
   every axis except a non-periodic fast axis, where they are ≥ cutoff/2 (``_SUB``). Points outside the box on a non-periodic axis get the dummy id M (number of
   cells), are *excluded* and counted in ``n_out_of_domain``;
2. points are sorted by cell id; ``cell_start`` [M + 1] (prefix sum of the occupancy) gives
   where each cell's points lie in the sorted order;
3. the adjacent cells of a point are visited as 3**(dim-1) *runs*: the five half-cells
   (cells c-2 … c+2) along the fast axis are consecutive ids, hence one contiguous slice
   of the sorted arrays (clipped at the box ends), 2.5 cutoffs long instead of the 3 of
   three full cells. If the fast axis is periodic a run is one (full) cell (3**dim runs).
   Each run is read as a fixed-length slice of ``cell_capacity`` entries;
4. r < cutoff is tested (minimum image on periodic axes) and the hits are compacted into
   ``max_neighbors`` slots padded with the sentinel (number of source points).

Why runs instead of a [cells, capacity] table: the number of candidates scanned is about
the same (2-D lattice, h = 2 dx: 54 both at 10k points, 87 vs 99 at 20k), but a contiguous
slice of a sorted array gathers ~4x faster than scattered table entries on XLA:CPU
(measured: 1.3 ms for 20k x 3 slices of 22 vs 5.2 ms for 20k x 9 table rows of 11).

``GridSpec.cell_capacity`` is therefore the capacity of one run (points in 5 consecutive
half-cells along the fast axis, or in one cell if that axis is periodic). Capacities are static
(shapes); exceeding one sets ``overflow`` inside jit — a run with more points than
``cell_capacity`` or a row with more hits than ``max_neighbors`` — and the host must grow
the spec and recompute (see :func:`ensure_capacity` and the package docstring). Nothing is
truncated silently.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import replace
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, require
from .space import minimum_image, minimum_image_axis, wrap_offset
from .types import GridSpec, NeighborList

__all__ = ["allocate", "update", "update_split", "query", "displacement", "ensure_capacity",
           "compact_bits", "measure_capacity", "cell_ids", "layout", "aligned_capacity",
           "aligned_run_capacity", "host_query", "scan_bound", "allocate_runs"]


# --------------------------------------------------------------------------------------
# host side: allocation and capacity measurement
# --------------------------------------------------------------------------------------
def _as_points(name, x, dim=None):
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or (dim is not None and a.shape[1] != dim) or a.shape[1] not in (1, 2, 3):
        raise ConfigError(name, f"array of shape {a.shape}",
                          f"shape [n, dim] with dim in (1, 2, 3)"
                          + ("" if dim is None else f" and dim = {dim}"))
    if not np.all(np.isfinite(a)):
        raise ConfigError(name, "non-finite coordinates", "finite coordinates")
    return a


_SUB = 2  # cells per cutoff along a non-periodic fast axis (runs of 2·_SUB + 1 cells)


def _fast_axis(periodic):
    nonper = [a for a in range(len(periodic)) if not periodic[a]]
    return nonper[-1] if nonper else len(periodic) - 1


def _n_cells(lo, hi, cutoff, periodic):
    L = hi - lo
    n = np.maximum(np.floor(L / cutoff).astype(int), 1)
    fast = _fast_axis(periodic)
    if not periodic[fast]:
        # cells of >= cutoff/_SUB along the fast axis: a run of 2·_SUB + 1 of them spans
        # 2.5 cutoffs instead of 3, so ~1/6 fewer candidates per point and a run occupancy
        # that stays within one 32-bit mask word longer (2-D dam break in developed
        # flow: 32 → 26 points per run, measured; build 2.4 → 1.2 ms at 3.2k points)
        n[fast] = max(int(np.floor(L[fast] * _SUB / cutoff)), 1)
    for a, per in enumerate(periodic):
        # 3 cells per periodic axis: otherwise the 3-cell stencil visits a cell twice
        # (duplicate neighbours) and the minimum image is ambiguous.
        require(not per or n[a] >= 3, f"hi[{a}] - lo[{a}]", float(L[a]),
                f">= 3 * cutoff = {3 * cutoff} on a periodic axis")
    return tuple(int(v) for v in n)


def layout(n_cells, periodic):
    """Static cell-id layout: (fast axis, run length, strides per axis).

    The fast axis has stride 1 (so the cells of a run are consecutive ids); it is the
    last non-periodic axis, cut into cells of >= cutoff/_SUB (a run: 2·_SUB + 1 cells),
    or the last axis if all are periodic, where a run would wrap around and is
    therefore a single cell (of >= cutoff).
    """
    d = len(n_cells)
    fast = _fast_axis(periodic)
    order = [a for a in range(d) if a != fast] + [fast]  # slowest ... fastest
    strides = [0] * d
    acc = 1
    for a in reversed(order):
        strides[a] = acc
        acc *= int(n_cells[a])
    return fast, (1 if periodic[fast] else 2 * _SUB + 1), tuple(strides)


def _host_cells(x, lo, hi, n_cells, periodic):
    """numpy twin of :func:`cell_ids`: (cell coords [n, dim], ids [n], inside [n])."""
    L = hi - lo
    cs = L / np.asarray(n_cells)
    per = np.asarray(periodic)
    xr = wrap_offset(x - lo, L, periodic, xp=np)
    inside = np.all(per | ((xr >= 0) & (xr < L)), axis=1)
    c = np.clip(np.floor(xr / cs).astype(np.int64), 0, np.asarray(n_cells) - 1)
    ids = c @ np.asarray(layout(n_cells, periodic)[2])
    return c, ids, inside


def _host_run_occupancy(ids, n_cells, periodic):
    """Max number of points in one run (``run`` consecutive cells along the fast axis,
    clipped at the box ends; 1 cell if the fast axis is periodic)."""
    fast, run, strides = layout(n_cells, periodic)
    M = int(np.prod(n_cells))
    counts = np.bincount(ids, minlength=M)
    if run == 1 or counts.size == 0:
        return int(counts.max()) if counts.size else 0
    nf = int(n_cells[fast])
    lines = counts.reshape(-1, nf)  # fast axis is the contiguous last one by construction
    r = run // 2
    pad = np.pad(lines, ((0, 0), (r, r)))
    return int(sum(pad[:, k:k + nf] for k in range(run)).max())


def _host_wrap(x, lo, hi, periodic):
    """Coordinates shifted to the box origin, wrapped into [0, L) on periodic axes."""
    return wrap_offset(x - lo, hi - lo, periodic, xp=np)


def measure_capacity(positions, cutoff, lo, hi, periodic, n_cells, queries=None,
                     count_points=True):
    """Measured needs of a point set on the host (numpy/scipy, O(N log N)).

    Returns ``(max_run_occupancy, max_neighbors)`` for ``positions`` [n, dim] on a grid
    with ``n_cells``; the neighbour count (r < cutoff, self included) is the maximum over
    the points themselves (unless ``count_points`` is False) and, if given, over
    ``queries`` [m, dim] (neighbours among ``positions``). Points outside the box on a
    non-periodic axis are ignored.
    """
    from scipy.spatial import cKDTree

    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    x = np.asarray(positions, float)
    _, ids, inside = _host_cells(x, lo, hi, n_cells, periodic)
    occ = _host_run_occupancy(ids[inside], n_cells, periodic)
    L = hi - lo
    box = np.where(np.asarray(periodic), L, 0.0)  # 0 = non-periodic axis for cKDTree
    xs = _host_wrap(x[inside], lo, hi, periodic)
    nb = 0
    if xs.shape[0] > 0:
        # cKDTree wants periodic coordinates in [0, L); mod can round up to L exactly
        xs = np.where(box > 0, np.where(xs >= box, 0.0, xs), xs)
        tree = cKDTree(xs, boxsize=box if np.any(box > 0) else None)
        # cKDTree counts r <= radius, the grid r < cutoff: the next float below the
        # cutoff makes both agree up to the rounding of r itself (absorbed by the factor;
        # an undercount would show as an overflow flag, never as a lost neighbour)
        rad = float(np.nextafter(cutoff, 0.0))
        pts = [xs] if count_points else []
        if queries is not None:
            q = np.asarray(queries, float)
            _, _, qin = _host_cells(q, lo, hi, n_cells, periodic)
            qs = _host_wrap(q[qin], lo, hi, periodic)
            qs = np.where(box > 0, np.where(qs >= box, 0.0, qs), qs)
            pts.append(qs)
        for p in pts:
            if p.shape[0]:
                nb = max(nb, int(np.max(tree.query_ball_point(p, rad, return_length=True))))
    return occ, nb


def allocate(positions, cutoff, lo, hi, periodic=None, capacity_factor=1.5,
             n_queries=None, queries=None, min_cell_capacity=1,
             min_neighbors=1) -> GridSpec:
    """Static grid description for ``positions`` [n, dim] (host, numpy).

    cutoff: interaction radius [m] (> 0); the cell size is ≥ cutoff on every axis (the
    box is split into floor(L / cutoff) cells). lo, hi: box corners [m] (hi > lo).
    periodic: per-axis bools (default all False); a periodic axis needs L ≥ 3·cutoff.
    capacity_factor: measured max run occupancy (``cell_capacity``) and max neighbour count
    (self included) are multiplied by it (≥ 1); min_cell_capacity / min_neighbors are
    lower bounds (e.g. to share one compiled spec between point sets). queries: optional [m, dim] points whose neighbour counts
    among ``positions`` are included in ``max_neighbors`` (MLS evaluation points, probes);
    n_queries is accepted for the documented contract and only checked against it.
    Raises :class:`ConfigError` naming the field on bad input.
    """
    x = _as_points("positions", positions)
    require(x.shape[0] >= 1, "positions", "no points", "at least one point")
    dim = x.shape[1]
    lo_a = np.asarray(lo, float).reshape(-1)
    hi_a = np.asarray(hi, float).reshape(-1)
    require(lo_a.shape == (dim,), "lo", tuple(lo_a), f"{dim} finite coordinates")
    require(hi_a.shape == (dim,), "hi", tuple(hi_a), f"{dim} finite coordinates")
    require(bool(np.all(np.isfinite(lo_a)) and np.all(np.isfinite(hi_a))
                 and np.all(hi_a > lo_a)), "hi", tuple(hi_a), f"finite and > lo = {tuple(lo_a)}")
    cutoff = float(cutoff)
    require(math.isfinite(cutoff) and cutoff > 0, "cutoff", cutoff, "a finite value > 0")
    per = (False,) * dim if periodic is None else tuple(bool(p) for p in periodic)
    require(len(per) == dim, "periodic", periodic, f"{dim} booleans")
    capacity_factor = float(capacity_factor)
    require(math.isfinite(capacity_factor) and capacity_factor >= 1.0, "capacity_factor",
            capacity_factor, ">= 1")
    if queries is not None:
        queries = _as_points("queries", queries, dim)
        require(n_queries is None or int(n_queries) == queries.shape[0], "n_queries",
                n_queries, f"the number of queries ({queries.shape[0]})")
    n_cells = _n_cells(lo_a, hi_a, cutoff, per)
    occ, nb = measure_capacity(x, cutoff, lo_a, hi_a, per, n_cells, queries)
    return GridSpec(
        cutoff=cutoff, lo=tuple(float(v) for v in lo_a), hi=tuple(float(v) for v in hi_a),
        n_cells=n_cells, periodic=per,
        cell_capacity=max(int(math.ceil(occ * capacity_factor)), int(min_cell_capacity), 1),
        max_neighbors=max(int(math.ceil(nb * capacity_factor)), int(min_neighbors), 1),
    )


def n_runs(spec: GridSpec) -> int:
    """Number of stencil runs a query scans (3**(dim-1), or 3**dim if the fast axis is
    periodic)."""
    fast, run, _ = layout(spec.n_cells, spec.periodic)
    return 3 ** (spec.dim - (1 if run > 1 else 0))


def scan_bound(spec: GridSpec) -> int:
    """Most candidates one query can scan (runs × cell_capacity): neighbour slots that can
    never overflow while the run occupancy fits."""
    return n_runs(spec) * spec.cell_capacity


def allocate_runs(positions, cutoff, lo, hi, capacity_factor=1.5, min_cell_capacity=1
                  ) -> GridSpec:
    """Host: a non-periodic :class:`GridSpec` whose run capacity is the measured run
    occupancy of ``positions`` × capacity_factor and whose ``max_neighbors`` is the scan
    bound (:func:`scan_bound`), measured without a neighbour count (no kd-tree): for
    :func:`host_query`, whose slots cost only output memory, not the jit search's
    peel steps. An overflow (run occupancy) is still flagged, never truncated."""
    x = _as_points("positions", positions)
    dim = x.shape[1]
    lo_a, hi_a = np.asarray(lo, float).reshape(-1), np.asarray(hi, float).reshape(-1)
    require(lo_a.shape == (dim,) and hi_a.shape == (dim,) and bool(np.all(hi_a > lo_a)),
            "hi", tuple(hi_a), f"{dim} coordinates > lo = {tuple(lo_a)}")
    cutoff = float(cutoff)
    require(math.isfinite(cutoff) and cutoff > 0, "cutoff", cutoff, "a finite value > 0")
    require(capacity_factor >= 1.0, "capacity_factor", capacity_factor, ">= 1")
    per = (False,) * dim
    n_cells = _n_cells(lo_a, hi_a, cutoff, per)
    _, ids, inside = _host_cells(x, lo_a, hi_a, n_cells, per)
    occ = _host_run_occupancy(ids[inside], n_cells, per)
    cap = max(int(math.ceil(occ * capacity_factor)), int(min_cell_capacity), 1)
    spec = GridSpec(cutoff=cutoff, lo=tuple(float(v) for v in lo_a),
                    hi=tuple(float(v) for v in hi_a), n_cells=n_cells, periodic=per,
                    cell_capacity=cap, max_neighbors=1)
    return replace(spec, max_neighbors=scan_bound(spec))


def host_query(spec: GridSpec, sources, queries, rows: int = 2048):
    """Host (numpy) twin of :func:`query` for non-periodic grids: the same cells, sort,
    runs, capacities and overflow rule, and the same lists in the same slot order (tests
    check it), without a compilation per spec.

    Why a twin: a jitted query compiles once per spec (its box and capacities are static):
    1.4–2.2 CPU s measured, which every new node set of a host set-up (EFG supports) would
    pay, against a whole 20k-node set-up budget of 3 s. Inside compiled code (support lists
    that follow a growing crack) use :func:`query`.

    Returns ``(NeighborList, count [m])`` of numpy arrays: idx ``[m, max_neighbors]``
    int32 (sentinel ``len(sources)``), overflow (a run held more than ``cell_capacity``
    points or a row more than ``max_neighbors`` hits: the lists are then incomplete),
    n_out_of_domain (sources and queries outside the box), and every row's hit count
    (exact up to the run capacity).
    """
    require(not any(spec.periodic), "spec.periodic", spec.periodic,
            "non-periodic axes (host_query; use query for periodic boxes)")
    s = _as_points("sources", sources, spec.dim)
    q = _as_points("queries", queries, spec.dim) if np.size(queries) else \
        np.zeros((0, spec.dim))
    n, m = s.shape[0], q.shape[0]
    C, K = spec.cell_capacity, spec.max_neighbors
    lo, hi = np.asarray(spec.lo), np.asarray(spec.hi)
    M = int(np.prod(spec.n_cells))
    _, sid, sin = _host_cells(s, lo, hi, spec.n_cells, spec.periodic)
    sid = np.where(sin, sid, M)
    order = np.argsort(sid, kind="stable")
    cell_start = np.concatenate([[0], np.cumsum(np.bincount(sid, minlength=M + 1)[:M])])
    # sorted coordinates, NaN-padded by one run (as the jit search: no clamped slices);
    # one contiguous array per axis (np.take on 1-D arrays: 2x faster than row gathers)
    xs = [np.concatenate([s[order, a], np.full(C, np.nan)]) for a in range(spec.dim)]
    srt = np.concatenate([order, np.full(C, n)]).astype(np.int32)
    fast, run, strides = layout(spec.n_cells, spec.periodic)
    axes = [a for a in range(spec.dim) if a != fast]
    off = np.array(list(itertools.product((-1, 0, 1), repeat=len(axes))),
                   np.int64).reshape(3 ** len(axes), len(axes))
    nc = np.asarray(spec.n_cells)
    qc, _, qin = _host_cells(q, lo, hi, spec.n_cells, spec.periodic)
    idx = np.full((m, K), n, np.int32)
    count = np.zeros(m, np.int64)
    ovf = False
    c2 = spec.cutoff ** 2
    ar = np.arange(C)
    step = max(1, rows)
    for r0 in range(0, m, step):
        r1 = min(m, r0 + step)
        b = r1 - r0
        c = qc[r0:r1]
        base = np.zeros((b, len(off)), np.int64)
        valid = np.ones_like(base, bool)
        for k, a in enumerate(axes):
            ca = c[:, a, None] + off[None, :, k]
            valid &= (ca >= 0) & (ca < nc[a])
            base += ca * strides[a]
        cf = c[:, fast, None]
        first = base + np.maximum(cf - run // 2, 0)
        last = base + np.minimum(cf + run // 2, nc[fast] - 1)
        start = np.where(valid, cell_start[np.clip(first, 0, M - 1)], 0)
        length = np.where(valid, cell_start[np.clip(last, 0, M - 1) + 1] - start, 0)
        ovf |= bool(np.any(length > C))
        slot = start[:, :, None] + ar  # [b, R, C] sorted slots
        r2 = np.take(xs[0], slot)
        r2 -= q[r0:r1, None, None, 0]
        np.square(r2, out=r2)
        for a in range(1, spec.dim):
            t = np.take(xs[a], slot)
            t -= q[r0:r1, None, None, a]
            np.square(t, out=t)
            r2 += t
        hit = r2 < c2
        hit &= ar < length[:, :, None]
        hit &= qin[r0:r1, None, None]
        hit = hit.reshape(b, -1)
        cnt = hit.sum(1)
        count[r0:r1] = cnt
        if cnt.max(initial=0) > K:  # overflow (flagged below): keep the first K, as jit
            hit &= np.cumsum(hit, axis=1) <= K
            cnt = np.minimum(cnt, K)
        # the hits of each row in run-major, slot order (the jit search's order): one
        # boolean gather and one flat scatter
        vals = srt[slot.reshape(b, -1)[hit]]
        offs = np.arange(b, dtype=np.int64) * K - (np.cumsum(cnt) - cnt)
        idx[r0:r1].reshape(-1)[np.arange(len(vals), dtype=np.int64)
                               + np.repeat(offs, cnt)] = vals
    ovf |= bool(np.any(count > K))
    n_out = int(np.sum(~sin)) + int(np.sum(~qin))
    return NeighborList(idx, np.bool_(ovf), np.int32(n_out)), count.astype(np.int32)


def ensure_capacity(spec: GridSpec, positions, queries=None, capacity_factor=1.5) -> GridSpec:
    """``spec`` itself if its capacities fit ``positions`` (and ``queries``), else a grown one.

    Host-side helper of the run-loop protocol: after a chunk reported ``overflow``, call it
    with the positions that overflowed (or use ``spec.grow()`` if only the chunk start is
    available), then re-run the chunk from its start. Capacities only ever grow (a shrink
    would recompile for nothing); the new ones are the measured needs × capacity_factor.
    """
    occ, nb = measure_capacity(positions, spec.cutoff, spec.lo, spec.hi, spec.periodic,
                               spec.n_cells, queries)
    if occ <= spec.cell_capacity and nb <= spec.max_neighbors:
        return spec
    return replace(spec,
                   cell_capacity=max(spec.cell_capacity, int(math.ceil(occ * capacity_factor))),
                   max_neighbors=max(spec.max_neighbors, int(math.ceil(nb * capacity_factor))))


# --------------------------------------------------------------------------------------
# jit side
# --------------------------------------------------------------------------------------
def displacement(spec: GridSpec, xi, xj):
    """xi − xj [..., dim], minimum image on the periodic axes of ``spec`` (valid for
    |xi − xj| < L/2, which the 3-cell minimum on periodic axes guarantees for neighbours)."""
    return minimum_image(xi - xj, spec.box_length, spec.periodic)


def cell_ids(spec: GridSpec, x):
    """Cell coordinates [n, dim] int32, linear ids [n] int32 (:func:`layout`) and inside
    mask [n] of points x [n, dim]. Periodic axes wrap; a point outside the box on a
    non-periodic axis gets id M (the number of cells) and inside = False."""
    dt = x.dtype
    lo = jnp.asarray(spec.lo, dt)
    L = jnp.asarray(spec.box_length, dt)
    nc = jnp.asarray(spec.n_cells, jnp.int32)
    per = np.asarray(spec.periodic)
    xr = wrap_offset(x - lo, spec.box_length, spec.periodic)
    ok = (xr >= 0) & (xr < L)
    inside = jnp.all(jnp.where(per, True, ok), axis=1)
    c = jnp.floor(xr * (jnp.asarray(spec.n_cells, dt) / L)).astype(jnp.int32)
    c = jnp.clip(c, 0, nc - 1)  # rounding at hi, or at L after the mod
    strides = jnp.asarray(layout(spec.n_cells, spec.periodic)[2], jnp.int32)
    lin = jnp.sum(c * strides, axis=1)
    M = int(np.prod(spec.n_cells))
    return c, jnp.where(inside, lin, M), inside


class _Sorted(NamedTuple):
    order: jax.Array  # [n] original index of the k-th sorted point
    inv: jax.Array  # [n] sorted slot of original point i (inverse of order)
    coords: tuple  # dim arrays [n + C] sorted coordinates, NaN-padded
    cell_start: jax.Array  # [M + 1] first sorted slot of each cell; [M] = points inside
    n_out: jax.Array  # [] int32 points outside the box


def _argsort_ids(lin, M):
    """Stable argsort of cell ids lin [n] in [0, M].

    One sort of packed keys id·2^b + index instead of a key-value sort: XLA:CPU sorts a
    single int64 operand ~6x faster than ``argsort`` (measured, 20k points), and the index
    in the low bits makes it stable and returns the permutation.
    """
    n = lin.shape[0]
    b = max(1, (n - 1).bit_length())
    if jax.config.jax_enable_x64 and (M + 1) < 2 ** (62 - b):
        key = (lin.astype(jnp.int64) << b) | jnp.arange(n, dtype=jnp.int64)
        return (jnp.sort(key) & ((1 << b) - 1)).astype(jnp.int32)
    if (M + 1) < 2 ** (30 - b):
        key = (lin << b) | jnp.arange(n, dtype=jnp.int32)
        return jnp.sort(key) & ((1 << b) - 1)
    return jnp.argsort(lin, stable=True).astype(jnp.int32)


def _sort_sources(spec: GridSpec, x) -> _Sorted:
    M = int(np.prod(spec.n_cells))
    _, lin, inside = cell_ids(spec, x)
    order = _argsort_ids(lin, M)
    counts = jnp.zeros((M + 1,), jnp.int32).at[lin].add(1)
    cell_start = jnp.concatenate([jnp.zeros((1,), jnp.int32),
                                  jnp.cumsum(counts[:M], dtype=jnp.int32)])
    n = x.shape[0]
    inv = jnp.zeros((n,), jnp.int32).at[order].set(jnp.arange(n, dtype=jnp.int32))
    # Sorted coordinates are written by a scatter, not gathered: XLA does not fuse a scatter
    # into its consumers, so the [m, R, C] slice reads below hit a plain array; a fused
    # gather/concatenate producer there made the whole search 2x slower (measured).
    # NaN padding: a slice that starts near the end stays in bounds (dynamic_slice would
    # otherwise clamp its start) and padded entries can never pass r < cutoff.
    coords = tuple(jnp.full((n + spec.cell_capacity,), jnp.nan, x.dtype).at[inv].set(x[:, a])
                   for a in range(spec.dim))
    return _Sorted(order, inv, coords, cell_start, jnp.sum(~inside).astype(jnp.int32))


def _runs(spec: GridSpec, c):
    """First and one-past-last sorted slots [m, R] of the R = 3**(dim-1) (or 3**dim) runs
    of cells around cell coords c [m, dim]; an empty/invalid run has start = end."""
    fast, run, strides = layout(spec.n_cells, spec.periodic)
    d = spec.dim
    nc = np.asarray(spec.n_cells)
    axes = [a for a in range(d) if a != fast] + ([fast] if run == 1 else [])
    off = jnp.asarray(np.array(list(itertools.product((-1, 0, 1), repeat=len(axes))),
                               dtype=np.int32).reshape(-1, len(axes)))  # [R, len(axes)]
    m = c.shape[0]
    base = jnp.zeros((m, off.shape[0]), jnp.int32)
    valid = jnp.ones((m, off.shape[0]), bool)
    for k, a in enumerate(axes):
        ca = c[:, a, None] + off[None, :, k]
        if spec.periodic[a]:
            ca = jnp.mod(ca, int(nc[a]))
        else:
            valid = valid & (ca >= 0) & (ca < int(nc[a]))
        base = base + ca * strides[a]
    if run > 1:
        cf = c[:, fast, None]
        first = base + jnp.maximum(cf - run // 2, 0)
        last = base + jnp.minimum(cf + run // 2, int(nc[fast]) - 1)
    else:
        first = last = base
    return first, last, valid


_WORD = 32  # bits per mask word (uint32 keeps the packing valid without x64)


def aligned_capacity(need: int, factor: float, min_factor: float, multiple: int) -> int:
    """Capacity for a measured need: ``ceil(need · factor)``, rounded down to a multiple of
    ``multiple`` when that still leaves the head-room ``min_factor`` (an overflow is
    detected and the chunk re-run, so a smaller head-room costs only re-runs)."""
    c = max(int(math.ceil(need * factor)), 1)
    aligned = (c // multiple) * multiple
    if aligned > 0 and aligned >= math.ceil(need * min_factor):
        return aligned
    return c


def aligned_run_capacity(occupancy: int, factor: float, min_factor: float) -> int:
    """Run capacity for a measured run occupancy: :func:`aligned_capacity` with the 32-bit
    mask word as the multiple. The search packs each run into ceil(C/32) words: C = 36
    (20k-particle dam break, occupancy 24 × 1.5) costs 2 words per run and a 2.6× slower
    build than C = 32 (15.9 vs 6.0 ms, measured); an overflow is still detected and re-run
    (the SPH neighbour cache allocates with it)."""
    return aligned_capacity(occupancy, factor, min_factor, _WORD)


def _pack_bits(flags):
    """bool [n] -> uint32 words [ceil(n/32) + 2] (bit b of word k = flags[32k + b]; two
    zero words of padding for :func:`_bits_at`)."""
    n = flags.shape[0]
    nw = -(-n // _WORD) + 2
    f = jnp.zeros((nw * _WORD,), jnp.uint32).at[:n].set(flags.astype(jnp.uint32))
    return jnp.sum(f.reshape(nw, _WORD) << jnp.arange(_WORD, dtype=jnp.uint32), axis=1,
                   dtype=jnp.uint32)


def _bits_at(packed, base):
    """The 32 bits of ``packed`` (from :func:`_pack_bits`) starting at bit ``base`` [m]
    (bits past the flags are 0; word indices past the end clamp onto the zero padding)."""
    k = base >> 5
    sh = (base & 31).astype(jnp.uint32)
    lo = packed[k]
    hi = packed[k + 1]
    return jnp.where(sh == 0, lo, (lo >> sh) | (hi << ((jnp.uint32(_WORD) - sh) & 31)))


def _pack_runs(mask):
    """Pack a bool mask [m, R, C] into uint32 words, run-major: a list of R·ceil(C/32)
    arrays [m]; bit b of word (r, k) is candidate 32k + b of run r.

    Packed per run, never through a reshape [m, R, C] -> [m, R·C]: such a reshape of the
    fused distance computation defeats XLA:CPU fusion (measured 6x slower)."""
    C = mask.shape[2]
    chunks = []  # [m, R] words, one per 32 candidates of every run
    for k in range(0, C, _WORD):
        part = mask if C <= _WORD else mask[:, :, k:k + _WORD]
        sh = jnp.arange(part.shape[2], dtype=jnp.uint32)
        chunks.append(jnp.sum(part.astype(jnp.uint32) << sh, axis=2, dtype=jnp.uint32))
    return [chunks[k][:, r] for r in range(mask.shape[1]) for k in range(len(chunks))]


def compact_bits(words, bases, K, empty):
    """Peel the first K set bits of the words [m] (in order) and return
    ``bases[w] + bit`` for each ([m, K] int32, ``empty`` where a row has fewer hits) and
    the number of set bits per row [m].

    Why bits: a prefix sum along the short candidate axis followed by a scatter (or a sort
    of that axis) costs 5-10x more on XLA:CPU than packing each run into machine words and
    peeling the lowest set bit K times (x & -x, count-leading-zeros): elementwise work on
    [m] arrays only (measured in benchmarks/bench_neighbors.py).
    """
    m = words[0].shape[0]
    count = sum(jax.lax.population_count(w).astype(jnp.int32) for w in words)
    if K == 0:
        return jnp.full((m, 0), empty, jnp.int32), count

    if len(words) <= 8:
        # few words (2-D): select the first non-empty one by a where-chain
        def peel(ws, _):
            wd = jnp.zeros((m,), jnp.uint32)
            base = jnp.full((m,), empty, jnp.int32)
            sel = jnp.full((m,), -1, jnp.int32)
            for i in range(len(ws) - 1, -1, -1):
                nz = ws[i] != 0
                wd = jnp.where(nz, ws[i], wd)
                base = jnp.where(nz, bases[i], base)
                sel = jnp.where(nz, i, sel)
            low = wd & (~wd + jnp.uint32(1))  # lowest set bit (two's complement -wd)
            bit = (_WORD - 1) - jax.lax.clz(low).astype(jnp.int32)
            val = jnp.where(sel >= 0, base + bit, empty)
            ws = tuple(jnp.where(sel == i, w ^ low, w) for i, w in enumerate(ws))
            return ws, val

        _, vals = jax.lax.scan(peel, tuple(words), None, length=K)
        return vals.T, count

    # many words (3-D): a where-chain over tens of carried arrays compiles very slowly
    # (measured 18 s for 27 words), an argmax over one [m, W] array does not
    wa = jnp.stack(words, axis=1)
    ba = jnp.stack(bases, axis=1)
    wi = jnp.arange(wa.shape[1], dtype=jnp.int32)

    def peel_stacked(wa, _):
        w = jnp.argmax(wa != 0, axis=1).astype(jnp.int32)
        wd = jnp.take_along_axis(wa, w[:, None], axis=1)[:, 0]
        base = jnp.take_along_axis(ba, w[:, None], axis=1)[:, 0]
        low = wd & (~wd + jnp.uint32(1))
        bit = (_WORD - 1) - jax.lax.clz(low).astype(jnp.int32)
        val = jnp.where(wd != 0, base + bit, empty)
        wa = jnp.where(wi[None, :] == w[:, None], wa ^ low[:, None], wa)
        return wa, val

    _, vals = jax.lax.scan(peel_stacked, wa, None, length=K)
    return vals.T, count


def _search(spec: GridSpec, src: _Sorted, n, queries, q_cells, q_inside, allowed=None,
            q_free=None, slots=None):
    """Neighbour indices [m, K] (original numbering, sentinel n) of ``queries`` [m, dim]
    among the sorted sources, and the overflow flag (run or slot capacity exceeded).
    Restricted rows (optional): allowed uint32 bit-packed (:func:`_pack_bits`) over the
    sorted sources; a query with q_free [m] False gets only allowed sources, and
    overflows past slots [m] int32 of its own (default K)."""
    m = queries.shape[0]
    C = spec.cell_capacity
    K = spec.max_neighbors
    dt = queries.dtype
    first, last, valid = _runs(spec, q_cells)  # [m, R]
    R = first.shape[1]
    start = jnp.where(valid, src.cell_start[first], 0)
    length = jnp.where(valid, src.cell_start[last + 1] - start, 0)
    ovf_run = jnp.any(length > C)
    take = jax.vmap(jax.vmap(lambda v, s: jax.lax.dynamic_slice(v, (s,), (C,)),
                             in_axes=(None, 0)), in_axes=(None, 0))
    L = np.asarray(spec.box_length)
    r2 = jnp.zeros((m, R, C), dt)
    for a in range(spec.dim):  # per axis: a reduction over a minor axis of size dim is slow
        d = queries[:, a, None, None] - take(src.coords[a], start)
        if spec.periodic[a]:
            d = minimum_image_axis(d, L[a])
        r2 = r2 + d * d
    inrun = jnp.arange(C, dtype=jnp.int32)[None, None, :] < length[:, :, None]
    mask = inrun & (r2 < jnp.asarray(spec.cutoff, dt) ** 2) & q_inside[:, None, None]
    words = _pack_runs(mask)
    per_run = len(words) // R
    bases = [start[:, i // per_run] + _WORD * (i % per_run) for i in range(len(words))]
    if allowed is not None:
        # the allowed bits of the 32 sorted sources from each word's base, cut from the
        # bit-packed ``allowed`` (two word loads and a funnel shift per row and word: the
        # per-candidate gather of a bool array cost as much as a coordinate read)
        ones = jnp.uint32(0xFFFFFFFF)
        words = [w & jnp.where(q_free, ones, _bits_at(allowed, b)) for w, b in zip(words, bases)]
    slot, count = compact_bits(words, bases, K, -1)  # sorted slots
    idx = jnp.where(slot >= 0, src.order[jnp.clip(slot, 0, max(n - 1, 0))], n)
    return idx.astype(jnp.int32), ovf_run | jnp.any(count > (K if slots is None else slots))


def _update_rows(spec: GridSpec, x, n_head=None, tail_slots=None) -> NeighborList:
    """Body of :func:`update` / :func:`update_split`: one sort, one search of all points in
    cell order (memory locality of the slices), rows put back into the caller's order.
    With ``n_head``, rows ≥ n_head only see head sources and overflow past tail_slots."""
    n = x.shape[0]
    src = _sort_sources(spec, x)
    xs = jnp.stack([cs[:n] for cs in src.coords], axis=1)
    c, _, inside = cell_ids(spec, xs)
    if n_head is None:
        idx_sorted, ovf = _search(spec, src, n, xs, c, inside)
    else:
        # a tail row's candidates are masked to head sources, its overflow limit is
        # tail_slots; every row gets K slots, a tail row within its limit has the
        # sentinel past its first tail_slots
        head_s = src.order < n_head  # per sorted slot: a head point
        slots = jnp.where(head_s, spec.max_neighbors, tail_slots).astype(jnp.int32)
        idx_sorted, ovf = _search(spec, src, n, xs, c, inside, allowed=_pack_bits(head_s),
                                  q_free=head_s, slots=slots)
    return NeighborList(idx_sorted[src.inv], ovf, src.n_out)


@partial(jax.jit, static_argnums=0)
def update(spec: GridSpec, positions) -> NeighborList:
    """Neighbours (r < cutoff, self included) of every point among ``positions`` [n, dim].

    Returns :class:`NeighborList` with idx [n, max_neighbors] int32 (sentinel n), overflow
    (run occupancy or neighbour slots exceeded) and n_out_of_domain (points outside the
    non-periodic box: they have no neighbours and are nobody's neighbour). One sort
    (O(N log N)) and O(N · runs · cell_capacity) work; ``spec`` is static.
    """
    return _update_rows(spec, jnp.asarray(positions))


@partial(jax.jit, static_argnums=(0, 2, 3))
def update_split(spec: GridSpec, positions, n_head: int, tail_slots: int) -> NeighborList:
    """Neighbours of the points ``positions`` [n, dim] with the rows split at ``n_head``:
    rows < n_head get their neighbours among all points (``spec.max_neighbors`` slots, as
    :func:`update`), rows ≥ n_head only those among the head points 0 … n_head − 1, in
    their first ``tail_slots`` slots (the other slots hold the sentinel n; a tail row with
    more sets ``overflow``).

    The SPH use: particles ordered fluid first, wall rows whose physics reads only their
    fluid neighbours (Adami's extrapolation) need about half the slots of a fluid row.
    The cost is that of :func:`update` (one search; the tail rows' candidates are masked);
    ``overflow`` covers both slot capacities.
    """
    x = jnp.asarray(positions)
    n = x.shape[0]
    K = spec.max_neighbors
    require(0 <= int(n_head) <= n, "n_head", n_head, f"in [0, n = {n}]")
    require(0 <= int(tail_slots) <= K, "tail_slots", tail_slots,
            f"in [0, max_neighbors = {K}]")
    return _update_rows(spec, x, int(n_head), int(tail_slots))


@partial(jax.jit, static_argnums=0)
def query(spec: GridSpec, sources, queries) -> NeighborList:
    """Neighbours among ``sources`` [n, dim] (r < cutoff) of each of ``queries`` [m, dim].

    idx [m, max_neighbors] int32 padded with n; n_out_of_domain counts sources *and*
    queries outside the non-periodic box (an outside query gets no neighbours). For
    per-node support radii (MLS) use cutoff ≥ max support and mask in the caller.
    """
    sources = jnp.asarray(sources)
    queries = jnp.asarray(queries, sources.dtype)
    src = _sort_sources(spec, sources)
    c, _, q_inside = cell_ids(spec, queries)
    idx, ovf = _search(spec, src, sources.shape[0], queries, c, q_inside)
    return NeighborList(idx, ovf, src.n_out + jnp.sum(~q_inside).astype(jnp.int32))
