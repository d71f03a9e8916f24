"""Support radii of MLS nodes (seed eq. 3.22–3.23) and neighbour slices of evaluation points.

Every search runs on the fixed-capacity cell grid of :mod:`mfjax.neighbors` (one
mechanism with the SPH): on the host through its numpy twin
(:func:`mfjax.neighbors.grid.host_query`, no compilation per node set) for the set-up,
inside compiled code through :func:`support_query`. A capacity overflow is flagged and the
host re-allocates (:func:`grid_neighbors`), never truncates (DESIGN rule 5). The results are
the static-shaped arrays that the jit-compiled :func:`mfjax.mls.shape_functions` consumes.
"""
from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, Status, require
from ..neighbors import grid
from ..neighbors.types import GridSpec
from .basis import basis_order

# default α of d_I = α c_I by basis (seed: 2 ≤ α ≤ 3; quadratic 2.5 as in the brief)
DEFAULT_ALPHA = {"linear": 2.0, "quadratic": 2.5, "cubic": 3.0}


def support_radii(nodes, alpha: float | None = None, basis: str = "quadratic",
                  k: int | None = None) -> np.ndarray:
    """Per-node support radius d_I = α · c_I [m], shape [N] (seed 3.22–3.23).

    c_I is the local nodal spacing, taken as the distance from node I to its k-th nearest
    other node (default k = 2·dim: on a regular grid of spacing h this is h in the interior
    and larger at edges and corners, where a larger support is needed anyway). The seed's
    global rule d = α · D/(n^(1/dim) − 1) (3.22–3.23) is :func:`uniform_support_radius`.

    nodes [N, dim]; alpha: dimensionless, 1 ≤ α ≤ 4 (seed recommends 2–3; default by basis
    2.0 / 2.5 / 3.0 for linear / quadratic / cubic).
    """
    x = np.asarray(nodes, dtype=float)
    require(x.ndim == 2 and x.shape[1] in (1, 2), "nodes.shape", x.shape, "[N, dim], dim in {1, 2}")
    basis_order(basis)
    alpha = DEFAULT_ALPHA[basis] if alpha is None else float(alpha)
    require(1.0 <= alpha <= 4.0, "alpha", alpha, "1 <= alpha <= 4 (seed: 2-3)")
    dim = x.shape[1]
    k = 2 * dim if k is None else int(k)
    require(1 <= k < x.shape[0], "k", k, f"1 <= k < number of nodes ({x.shape[0]})")
    dist, _ = nearest_k(x, x, k + 1)  # column 0 is the node itself
    c = dist[:, k]
    require(bool(np.all(c > 0)), "nodes", "coincident nodes", "distinct node positions")
    return alpha * c


def uniform_support_radius(extent: float, n_nodes: int, dim: int, alpha: float = 2.5) -> float:
    """Seed eq. 3.22/3.23 (after Liu 2003): d = α · D^(1/dim) / (n^(1/dim) − 1) [m].

    extent: length (1-D) or area (2-D) of the domain; n_nodes: number of nodes.
    (The OCR of 3.22 lost the roots; 3.23 gives the 2-D form √A/(√n − 1).)
    """
    require(dim in (1, 2), "dim", dim, "1 or 2")
    require(extent > 0, "extent", extent, "> 0")
    require(n_nodes >= 2, "n_nodes", n_nodes, ">= 2")
    require(1.0 <= alpha <= 4.0, "alpha", alpha, "1 <= alpha <= 4 (seed: 2-3)")
    return alpha * extent ** (1.0 / dim) / (n_nodes ** (1.0 / dim) - 1.0)


def _grid_box(*arrays, pad):
    pts = np.concatenate([np.asarray(a, float) for a in arrays if len(a)], 0)
    return pts.min(0) - pad, pts.max(0) + pad


def grid_neighbors(points, nodes, cutoff: float, spec: GridSpec | None = None,
                   capacity_factor: float = 1.5, max_rounds: int = 6):
    """Host: every node with |x − x_I| < cutoff of each point, on the neighbour grid.

    points ``[n, dim]``, nodes ``[N, dim]``, cutoff [m]. ``spec``: a grid to reuse (e.g.
    one allocated before nodes were added); it is re-allocated when its box misses a point
    or node or its cutoff is too small, and grown (the measured run occupancy ×
    capacity_factor, at least ×1.5, as :func:`mfjax.neighbors.ensure_capacity`) when a run
    overflows — then the query is re-run, never truncated (DESIGN rule 5).
    Returns ``(idx [n, W] int32, count [n], spec)``: the hits in the grid's slot order
    (not sorted), sentinel N, W = the largest count (≥ 1).
    """
    x = np.asarray(nodes, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, x.shape[-1])
    N = len(x)
    cutoff = float(cutoff)

    def fresh():
        lo, hi = _grid_box(x, p, pad=cutoff)
        return grid.allocate_runs(x, cutoff, lo, hi, capacity_factor)

    if spec is None or spec.cutoff < cutoff:
        spec = fresh()
    for _ in range(max_rounds + 1):
        # a spec with a larger cutoff than asked still gives exact lists after the mask
        nl, count = grid.host_query(spec, x, p)
        if not bool(nl.overflow) and int(nl.n_out_of_domain) == 0:
            break
        if int(nl.n_out_of_domain):  # a point or node outside the box: a new box
            spec = fresh()
        else:  # a run overflowed: measure the occupancy on this grid and grow (≥ ×1.5)
            spec = grid.allocate_runs(x, spec.cutoff, spec.lo, spec.hi, capacity_factor,
                                      min_cell_capacity=int(spec.cell_capacity * 1.5) + 1)
    else:
        raise SimulationError(int(Status.NEIGHBOR_OVERFLOW), detail=(
            f"grid neighbour lists still overflow after {max_rounds} re-allocations "
            f"(cell_capacity {spec.cell_capacity}, max_neighbors {spec.max_neighbors})"))
    idx = nl.idx
    if spec.cutoff > cutoff:
        xi = x[np.minimum(idx, N - 1)]
        r2 = np.sum((p[:, None, :] - xi) ** 2, -1)
        ok = (idx < N) & (r2 < cutoff * cutoff)
        idx, count = _compact_rows(ok, idx, N)
    W = max(int(count.max(initial=0)), 1)
    return np.ascontiguousarray(idx[:, :W], np.int32), count, spec


def nearest_k(points, nodes, k: int):
    """Host: distances ``[n, k]`` (ascending) and indices ``[n, k]`` of the k nearest
    nodes of each point, on the neighbour grid (a point that is a node finds itself
    first, at 0). The search radius starts at 1.5× the radius that holds k + 1 nodes at the
    mean density and doubles for the rows that found fewer than k (coarse regions of a
    graded set), each time on a grid allocated for it."""
    x = np.asarray(nodes, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, x.shape[-1])
    N, dim = x.shape
    k = int(k)
    require(1 <= k <= N, "k", k, f"1 <= k <= number of nodes ({N})")
    ext = np.ptp(np.concatenate([x, p], 0), axis=0)
    ext = np.where(ext > 0, ext, max(float(ext.max()), 1.0))
    r = 1.5 * (float(np.prod(ext)) * (k + 1) / N) ** (1.0 / dim)
    dist = np.empty((len(p), k))
    near = np.empty((len(p), k), np.int64)
    todo = np.arange(len(p))
    while len(todo):
        idx, count, _ = grid_neighbors(p[todo], x, r)
        done = count >= k
        if np.any(done):
            rows, cand = todo[done], idx[done]
            safe = np.minimum(cand, N - 1)
            r2 = (p[rows, None, 0] - x[safe, 0]) ** 2
            for a in range(1, dim):
                r2 += (p[rows, None, a] - x[safe, a]) ** 2
            r2[cand >= N] = np.inf
            if k < r2.shape[1]:  # the k smallest, then sorted
                o = np.argpartition(r2, k - 1, axis=1)[:, :k]
                r2, cand = np.take_along_axis(r2, o, 1), np.take_along_axis(cand, o, 1)
            o = np.argsort(r2, axis=1, kind="stable")
            dist[rows] = np.sqrt(np.take_along_axis(r2, o, 1))
            near[rows] = np.take_along_axis(cand, o, 1)
        todo = todo[~done]
        r *= 2.0
    return dist, near


class SupportList(NamedTuple):
    """Support lists of n points among N (capacity) nodes.

    idx ``[n, K]`` int32: the nodes with |x − x_I| < d_I (and active), ascending, padded
    with the sentinel N; count ``[n]`` int32 their number; overflow ``[]`` bool: a
    capacity of the grid (run occupancy, neighbour slots K) was exceeded or a point or an
    active node lies outside the grid box — the lists are then incomplete and must not be
    used (the host re-allocates: :func:`support_lists`)."""

    idx: jax.Array
    count: jax.Array
    overflow: jax.Array


def _box(*arrays, pad):
    pts = np.concatenate([np.asarray(a, float).reshape(-1, arrays[0].shape[-1])
                          for a in arrays if np.size(a)], 0)
    return pts.min(0) - pad, pts.max(0) + pad


def allocate_supports(nodes, support, points=None, capacity_factor: float = 1.5,
                      lo=None, hi=None, active=None) -> GridSpec:
    """Host: a :class:`mfjax.neighbors.GridSpec` for support queries (cutoff = max d_I).

    The box covers the (active) nodes and ``points`` (padded by one cutoff, so that nodes
    added later near the body stay inside) unless ``lo``/``hi`` are given. Capacities are
    measured on the nodes (their counts of neighbours within the cutoff; evaluation points
    between nodes see about as many) × ``capacity_factor``; an undercount shows up as the
    ``overflow`` flag of :func:`support_query`, never as a lost neighbour.
    """
    x = np.asarray(nodes, dtype=float)
    require(x.ndim == 2 and x.shape[1] in (1, 2, 3), "nodes.shape", x.shape, "[N, dim]")
    d = np.broadcast_to(np.asarray(support, dtype=float), (x.shape[0],))
    act = np.ones(len(x), bool) if active is None else np.asarray(active, bool)
    require(bool(act.any()), "active", "no active node", "at least one active node")
    dmax = float(d[act].max())
    require(np.isfinite(dmax) and dmax > 0, "support", dmax, "finite radii > 0 [m]")
    cutoff = dmax * (1.0 + 1e-12)
    if lo is None or hi is None:
        lo0, hi0 = _box(x[act], np.zeros((0, x.shape[1])) if points is None else points,
                        pad=cutoff)
        lo = lo0 if lo is None else lo
        hi = hi0 if hi is None else hi
    return grid.allocate(x[act], cutoff, lo, hi, capacity_factor=capacity_factor)


@functools.partial(jax.jit, static_argnums=0)
def support_query(spec: GridSpec, points, nodes, support, active=None) -> SupportList:
    """Support lists of ``points [n, dim]`` among ``nodes [N, dim]`` with radii
    ``support [N]`` on the fixed-capacity grid ``spec`` (jit; every argument but spec
    traced). ``active [N]`` bool masks padding nodes of a node array with spare capacity
    (they take part nowhere and need not lie in the box). Exact lists r < d_I: a
    :func:`mfjax.mls.shape_functions` caller may hide nodes further through its distance
    hook (visibility), which only lowers weights, so these lists stay a valid superset
    when a crack changes which nodes see a point."""
    points = jnp.asarray(points)
    nodes = jnp.asarray(nodes, points.dtype)
    N = nodes.shape[0]
    d = jnp.broadcast_to(jnp.asarray(support, points.dtype), (N,))
    act = jnp.ones((N,), bool) if active is None else jnp.asarray(active, bool)
    far = jnp.asarray(spec.lo, points.dtype) - 10.0 * spec.cutoff - 1.0
    src = jnp.where(act[:, None], nodes, far)  # padding nodes leave the box: excluded
    nl = grid.query(spec, src, points)
    valid = nl.idx < N
    safe = jnp.where(valid, nl.idx, 0)
    r2 = sum((points[:, k, None] - nodes[:, k][safe]) ** 2 for k in range(nodes.shape[1]))
    inside = valid & (r2 < d[safe] ** 2) & act[safe]
    idx = jnp.sort(jnp.where(inside, nl.idx, N), axis=1).astype(jnp.int32)
    n_pad = jnp.sum(~act).astype(jnp.int32)
    # n_out_of_domain counts the padding nodes sent out on purpose; any other point or
    # active node outside the box, or an active radius above the cutoff (a node added
    # with a larger support), would silently lose neighbours
    bad = (nl.overflow | (nl.n_out_of_domain != n_pad)
           | jnp.any(act & (d > spec.cutoff)))
    return SupportList(idx, jnp.sum(inside, axis=1).astype(jnp.int32), bad)


def _bucket(n: int, chunk: int) -> int:
    """Rows per query call: a power of two ≥ n up to ``chunk`` (few compiled shapes)."""
    return min(chunk, 1 << max(int(n) - 1, 1).bit_length())


def support_lists(points, nodes, support, active=None, spec: GridSpec | None = None,
                  capacity_factor: float = 1.5, chunk: int = 32768, max_rounds: int = 6,
                  max_neighbors: int | None = None):
    """Host driver of :func:`support_query`: exact support lists of many points.

    Points are queried in chunks of ``chunk`` (bounded memory: the grid search holds
    chunk × runs × cell_capacity candidates). If a chunk reports ``overflow`` the spec is
    grown (×1.5, :meth:`GridSpec.grow`) or, for a point outside the box, re-allocated
    over the new extent, and all chunks are re-run — never truncated (DESIGN rule 5).
    Returns ``(idx [n, K] int32 numpy, spec)`` with K = the largest count (or
    ``max_neighbors``; :class:`ConfigError` if too small), ascending, sentinel N.
    """
    p = np.asarray(points, dtype=float)
    x = np.asarray(nodes, dtype=float)
    p = p.reshape(-1, x.shape[-1])
    N = x.shape[0]
    d = np.broadcast_to(np.asarray(support, dtype=float), (N,))
    act = None if active is None else np.asarray(active, bool)
    if spec is None:
        spec = allocate_supports(x, d, p, capacity_factor, active=act)
    n = p.shape[0]
    if n == 0:
        return np.full((0, max(1, max_neighbors or 1)), N, np.int32), spec
    c = _bucket(n, chunk)
    nch = -(-n // c)
    pp = np.concatenate([p, np.repeat(p[:1], nch * c - n, 0)], 0).reshape(nch, c, -1)
    xj, dj = jnp.asarray(x), jnp.asarray(d)
    aj = None if act is None else jnp.asarray(act)
    for _ in range(max_rounds + 1):
        outs = [support_query(spec, jnp.asarray(pp[k]), xj, dj, aj) for k in range(nch)]
        if not any(bool(o.overflow) for o in outs):
            break
        lo, hi = _box(x if act is None else x[act], p, pad=spec.cutoff)
        dmax = float(d.max() if act is None else d[act].max())
        if (np.any(lo < np.asarray(spec.lo)) or np.any(hi > np.asarray(spec.hi))
                or dmax > spec.cutoff):
            spec = allocate_supports(x, d, p, capacity_factor, active=act)
        else:
            spec = spec.grow(1.5)
    else:
        raise SimulationError(int(Status.NEIGHBOR_OVERFLOW), detail=(
            f"support lists still overflow after {max_rounds} re-allocations "
            f"(cell_capacity {spec.cell_capacity}, max_neighbors {spec.max_neighbors})"))
    count = np.concatenate([np.asarray(o.count) for o in outs])[:n]
    need = int(count.max(initial=0))
    K = max(need, 1) if max_neighbors is None else int(max_neighbors)
    if K < need:
        raise ConfigError("max_neighbors", K, f">= {need} (largest support count)")
    idx = np.concatenate([np.asarray(o.idx) for o in outs])[:n]
    if idx.shape[1] >= K:
        idx = idx[:, :K]
    else:
        idx = np.pad(idx, ((0, 0), (0, K - idx.shape[1])), constant_values=N)
    return np.ascontiguousarray(idx, dtype=np.int32), spec


def _compact_rows(mask, cand, fill):
    """Row-wise stable compaction: the entries of ``cand`` [.., K] where ``mask`` holds,
    in order, left-aligned and padded with ``fill`` -> ([.., K] int32, counts [..]).
    A stable argsort of the bool mask (numpy radix-sorts bools): 2× faster than a
    cumsum + nonzero scatter (measured, 600k rows of 48)."""
    order = np.argsort(~mask, axis=-1, kind="stable")
    cnt = np.sum(mask, axis=-1)
    out = np.take_along_axis(np.broadcast_to(cand, mask.shape), order, axis=-1)
    keep = np.arange(mask.shape[-1]) < cnt[..., None]
    return np.where(keep, out, fill).astype(np.int32), cnt


def block_supports(points, nodes, support, group: int = 1, rows: int = 8192,
                   positions: bool = False, cand_groups: int = 4096):
    """Exact support lists of points that come in spatially compact groups (host).

    points ``[n, dim]`` in consecutive groups of ``group`` (Gauss points of one background
    cell, :attr:`mfjax.efg.QuadPoints.group`); returns ``(idx [n, Ke], idx_group
    [ng, Kc])``: each point's nodes with |x − x_I| < d_I and each group's union of them,
    ascending, sentinel N. One grid query per *group* (radius max d + group
    radius) and vectorised masks per point, instead of per-point k-nearest queries sized
    for the largest (corner) radius (20k-node Timoshenko beam, 706k Gauss points: the
    latter were 13.6 s of an 18.9 s set-up; timings in docs/performance.md). Inside
    compiled code use :func:`support_query` (the fixed-capacity grid).

    ``positions``: also return pos ``[n, Kc]``, the slot of each group-union node in the
    point's own list (Ke where absent; :func:`mfjax.efg.assembly.slot_positions`
    computed on the way, without its searchsorted). ``cand_groups``: groups per candidate
    query (bounds its memory; the lists do not depend on it).
    """
    p = np.asarray(points, dtype=float)
    x = np.asarray(nodes, dtype=float)
    p = p.reshape(-1, x.shape[-1])
    N, dim = x.shape
    d = np.broadcast_to(np.asarray(support, dtype=float), (N,))
    n = len(p)
    G = max(int(group), 1)
    ng = -(-n // G)
    if n == 0:
        return np.full((0, 1), N, np.int32), np.full((0, 1), N, np.int32)
    pp = np.concatenate([p, np.repeat(p[-1:], ng * G - n, 0)], 0).reshape(ng, G, dim)
    c = pp.mean(1)
    rho = np.sqrt(np.max(np.sum((pp - c[:, None]) ** 2, -1), 1))  # [ng]
    # candidates: nodes within max d + max ρ of the group centre (a superset of the
    # group-level test below, whose own r < d_I + ρ decides: the cutoff's 1e-12 margin
    # keeps the superset under rounding of r)
    # The candidate query runs in slices of groups: one query over all points holds every
    # node within the largest support of each point — around a refined crack tip every
    # fine node for every point (5 GB at 150k points, the dynamic growth's re-allocation).
    R = float(d.max() + rho.max()) * (1 + 1e-12)
    parts = []
    for g0 in range(0, ng, max(1, cand_groups)):
        cs, rs = c[g0:g0 + cand_groups], rho[g0:g0 + cand_groups]
        cand, _, _ = grid_neighbors(cs, x, R)
        cand = cand.astype(np.int64)
        cand.sort(axis=1)
        # group level: nodes whose support reaches the group's bounding circle
        xs = x[np.minimum(cand, N - 1)]
        dc = np.sqrt(np.sum((xs - cs[:, None]) ** 2, -1))
        keep = (cand < N) & (dc < d[np.minimum(cand, N - 1)] + rs[:, None])
        cand, cnt = _compact_rows(keep, cand, N)
        parts.append(cand[:, :max(int(np.max(cnt, initial=0)), 1)])
    Kc = max(q.shape[1] for q in parts)
    cand = np.ascontiguousarray(np.concatenate(  # int32: half the bytes moved
        [np.pad(q, ((0, 0), (0, Kc - q.shape[1])), constant_values=N) for q in parts]), np.int32)
    safe = np.minimum(cand, N - 1)
    dsafe2 = d[safe] ** 2
    valid = cand < N
    idx = np.full((ng * G, Kc), N, np.int32)
    pos = np.empty((ng * G, Kc), np.int32) if positions else None
    cnt = np.empty(ng * G, np.int64)
    gmask = np.zeros((ng, Kc), bool)
    step = max(1, rows // G)
    for g0 in range(0, ng, step):  # bounded, cache-sized temporaries [step, G, Kc] (8192
        # rows: 10-20 % less CPU than 65536, 20k-node beam)
        g1 = min(ng, g0 + step)
        xs = x[safe[g0:g1]]  # [g, Kc, dim]
        r2 = pp[g0:g1, :, None, 0] - xs[:, None, :, 0]  # in place: same values as Σ (Δ)²
        np.square(r2, out=r2)
        for k in range(1, dim):
            t = pp[g0:g1, :, None, k] - xs[:, None, :, k]
            np.square(t, out=t)
            r2 += t
        ins = r2 < dsafe2[g0:g1, None, :]
        ins &= valid[g0:g1, None, :]
        gmask[g0:g1] = ins.any(1)
        ins = ins.reshape(-1, Kc)
        r0, r1 = g0 * G, g1 * G
        cnt[r0:r1] = _compact_into(ins, np.broadcast_to(cand[g0:g1, None, :], (g1 - g0, G, Kc)),
                                   idx[r0:r1])
        if positions:  # rank of each union slot in the point's own list (-1: not in it)
            rank = np.cumsum(ins, axis=-1, dtype=np.int32)
            rank -= 1
            np.copyto(pos[r0:r1], rank)
            pos[r0:r1][~ins] = -1
    cnt = cnt[:n]
    Ke = max(int(cnt.max(initial=0)), 1)
    idx = idx[:n, :Ke]
    if idx.shape[1] < Ke:
        idx = np.pad(idx, ((0, 0), (0, Ke - idx.shape[1])), constant_values=N)
    ug, ucnt = _compact_rows(gmask, cand, N)
    Ku = max(int(ucnt.max(initial=0)), 1)
    ug = np.ascontiguousarray(ug[:, :Ku], np.int32)
    # idx may be a view [:n, :Ke] of the [n, Kc] buffer: the callers copy it once anyway
    # (pad_rows / the trim of support_neighbors); a copy here was 116 MB more at 20k
    if not positions:
        return idx, ug
    # the union keeps the slots some point of the group sees: where that is not every
    # valid slot, that group's ranks are compacted onto the union's columns
    pos = pos.reshape(ng, G, Kc)
    odd = np.nonzero(np.any(gmask != valid, axis=1))[0]
    if len(odd):
        col, _ = _compact_rows(gmask[odd], np.arange(Kc), Kc)
        r = np.concatenate([pos[odd], np.full((len(odd), G, 1), -1, np.int32)], -1)
        pos[odd] = np.take_along_axis(r, col[:, None, :], axis=-1)
    pos = pos.reshape(ng * G, Kc)[:n, :Ku]
    np.putmask(pos, pos < 0, Ke)  # in place (a view of the whole array when Ku = Kc)
    return idx, ug, np.ascontiguousarray(pos, np.int32)


def _compact_into(mask, cand, out):
    """Row-wise stable compaction of ``cand`` where ``mask`` [M, K] holds into the
    sentinel-filled ``out`` [M, K] (left-aligned); returns the counts [M]. One boolean
    gather and one flat scatter: 3× faster than :func:`_compact_rows`' argsort on rows of
    41 (measured, 65k rows)."""
    M, K = mask.shape
    cnt = mask.sum(-1)
    vals = cand.reshape(M, K)[mask]
    off = np.arange(M, dtype=np.int64) * K - (np.cumsum(cnt) - cnt)
    out.reshape(-1)[np.arange(len(vals), dtype=np.int64) + np.repeat(off, cnt)] = vals
    return cnt


def support_neighbors(points, nodes, support, max_neighbors: int | None = None,
                      group: int = 1) -> np.ndarray:
    """Indices of the nodes whose support covers each point: |x − x_I| < d_I.

    Returns idx [n, K] int32, ascending, padded with the sentinel N = len(nodes).
    K = the largest count (or ``max_neighbors``; a :class:`ConfigError` if that is too small).
    Host-side (grid queries per group of ``group`` consecutive points,
    :func:`block_supports`); inside jit use :func:`support_query` (the fixed-capacity
    grid of :mod:`mfjax.neighbors`) — :func:`shape_functions` masks by r < d_I itself, so
    a superset is fine.
    """
    x = np.asarray(nodes, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, x.shape[-1])
    N = x.shape[0]
    idx, _ = block_supports(p, x, support, group)
    need = int(np.max(np.sum(idx < N, axis=1), initial=0))
    K = max(need, 1) if max_neighbors is None else int(max_neighbors)
    if K < need:
        raise ConfigError("max_neighbors", K, f">= {need} (largest support count)")
    if idx.shape[1] >= K:
        return np.ascontiguousarray(idx[:, :K], np.int32)
    return np.pad(idx, ((0, 0), (0, K - idx.shape[1])), constant_values=N)


__all__ = ["DEFAULT_ALPHA", "SupportList", "allocate_supports", "support_lists", "support_neighbors",
           "support_query", "support_radii", "block_supports", "uniform_support_radius",
           "grid_neighbors", "nearest_k"]
