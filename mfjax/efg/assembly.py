"""Galerkin assembly of the EFG stiffness matrix and load vectors (seed §3.4).

Stiffness (3.36) with the strain-displacement matrix of node I (errata 3.37: third row
[Φ_I,y  Φ_I,x])::

    K_IJ = ∫_Ω B_Iᵀ D B_J dΩ,    B_I = [[Φ_I,x, 0], [0, Φ_I,y], [Φ_I,y, Φ_I,x]]

evaluated by Gauss quadrature as Σ_q w_q B_Iᵀ(x_q) D B_J(x_q). Consecutive quadrature
points (generated cell by cell) are grouped in blocks that share one neighbour slice (the
union of their supports, :func:`block_union`); the per-point products are summed over the
block before one scatter into the 2×2 blocks of the static node-pair list (pairs with
overlapping supports), which cuts the scatter volume (the bottleneck on CPU) several fold.
Points are processed in chunks inside ``lax.scan`` so memory is O(chunk · K²) for the
temporaries plus O(pairs) for the result, never O(n_q · K²) floats. With VCI the test
gradients are corrected (:func:`vci_correction`) and K is assembled non-symmetric.

Load vectors (3.39): f_I = ∫_Ω Φ_I b dΩ + ∫_Γt Φ_I t̄ dΓ.

Host-side helpers build the static structure (neighbour slices, pair list, pair map); the
jit-side functions take traced node positions, D and loads.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np



class PairStructure(NamedTuple):
    """Static node-pair structure of the points of one quadrature set.

    pairs ``[P, 2]`` int32 (I, J), sorted; pmap ``[nq, K, K]`` int32 pair index of each
    slot pair of each point (``[nq, T]`` for T chosen slot pairs, e.g.
    :func:`triangle_slots`), ``P`` (a dummy row) where a slot is empty.
    """

    pairs: np.ndarray
    pmap: np.ndarray


def _put(a, owned: bool = False):
    """Host array -> device array without the conversion program ``jnp.asarray`` compiles
    and runs per array; concrete even when called inside a trace.

    ``owned``: ``a`` was made by the set-up for this problem (no one else holds it). If it
    is also contiguous and 64-byte aligned (:func:`aligned_empty`), the CPU client adopts
    its memory instead of copying it (20k-node beam: ≈ 215 MB of copies and their page
    faults less); it is made read-only, so nothing can change the device array behind
    jax's back. Other arrays are copied, as before."""
    a = np.asarray(a)
    if not (owned and a.flags.c_contiguous and a.ctypes.data % _ALIGN == 0):
        a = np.ascontiguousarray(a)
    elif a.flags.writeable:
        a.flags.writeable = False
    with jax.ensure_compile_time_eval():
        return jax.device_put(a)


_ALIGN = 64  # the alignment at which XLA:CPU adopts a host buffer without a copy


def aligned_empty(shape, dtype) -> np.ndarray:
    """``np.empty`` whose data start at a 64-byte boundary (numpy's large allocations
    start 16 bytes past a page), so :func:`_put` can hand it to the device uncopied."""
    dt = np.dtype(dtype)
    n = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
    buf = np.empty(n + _ALIGN, np.uint8)
    off = (-buf.ctypes.data) % _ALIGN
    return buf[off:off + n].view(dt).reshape(shape)


def triangle_slots(K: int):
    """Slot pairs a <= b of a sorted slice of K slots, in the order of the symmetric
    stiffness' three GEMM pieces (:func:`make_domain_stiffness`): the upper triangle of
    the first half h = ⌈K/2⌉, the h × (K − h) off-diagonal block, the upper triangle of
    the second half. Returns ``(ia, ib, t1, t3, h)``; t1 / t3 index the kept entries of
    the two diagonal pieces' flattened [h, h] / [K − h, K − h] products."""
    h = (K + 1) // 2
    u1, u3 = np.triu_indices(h), np.triu_indices(K - h)
    g1, g2 = np.meshgrid(np.arange(h), np.arange(K - h), indexing="ij")
    ia = np.concatenate([u1[0], g1.ravel(), h + u3[0]])
    ib = np.concatenate([u1[1], h + g2.ravel(), h + u3[1]])
    return ia, ib, u1[0] * h + u1[1], u3[0] * (K - h) + u3[1], h


# pair tables of the banded path hold (N + 1)·(B + 1) entries (B: the largest index spread
# of one slice); above this many the sorted-key path is used (memory, not correctness)
_MAX_TABLE = 60_000_000


def pair_structure(idx, n_nodes: int, nodes=None, support=None, slots=None,
                   max_table: int = _MAX_TABLE) -> PairStructure:
    """Unique node pairs of the neighbour slices ``idx [nq, K]`` (sentinel ``n_nodes``).

    With ``nodes [N, 2]`` and ``support [N]`` given, slot pairs whose supports do not
    overlap (|x_I − x_J| >= d_I + d_J: no point can have both Φ_I and Φ_J non-zero) are
    mapped to the dummy pair, so shared (block) slices do not add structural zeros to K.

    ``slots = (ia, ib)``: compute the pair map only for these slot pairs (pmap ``[nq,
    len(ia)]``; e.g. :func:`triangle_slots` for the symmetric stiffness, half the work);
    default all K² (pmap ``[nq, K, K]``).

    The slices are ascending, so a slot pair a <= b holds I <= J with J − I <= B, the
    largest index spread of one slice. Where (N + 1)·(B + 1) <= ``max_table`` (node
    numberings with locality: grids, any spatially sorted set), the pairs come from a
    table indexed by (I, J − I): one scatter marks the pairs that occur, the overlap test
    runs on those only, and the pair map is one gather (20k-node beam, 17M slot pairs:
    3.6 → 0.8 CPU s). Otherwise the overlapping pairs come from the neighbour grid over the nodes
    and the slot pairs are looked up in their sorted keys (``searchsorted``). Both give
    the same result.
    """
    idx = np.asarray(idx)
    nq, K = idx.shape
    if slots is None:
        ia, ib = (g.ravel() for g in np.meshgrid(np.arange(K), np.arange(K), indexing="ij"))
        shape = (nq, K, K)
    else:
        ia, ib = (np.asarray(s, np.int64) for s in slots)
        shape = (nq, len(ia))
    if nodes is not None and nq:
        cnt = np.sum(idx < n_nodes, axis=1)
        has = cnt > 0
        spread = idx[np.arange(nq), np.maximum(cnt - 1, 0)] - idx[:, 0]
        B = int(spread[has].max(initial=0))
        if (n_nodes + 1) * (B + 1) <= max_table:
            return _pair_structure_banded(idx, n_nodes, nodes, support, ia, ib, B, shape)
    pmap, pairs = _pair_structure_sorted(idx, n_nodes, nodes, support)
    pmap = pmap.reshape(shape) if slots is None else pmap.reshape(nq, K * K)[:, ia * K + ib]
    return PairStructure(pairs=pairs, pmap=np.ascontiguousarray(pmap, np.int32))


def _pair_structure_banded(idx, n_nodes, nodes, support, ia, ib, B, shape,
                           rows: int = 8192):
    N = n_nodes
    x = np.asarray(nodes, float)
    d = np.broadcast_to(np.asarray(support, float), (N,))
    W = B + 1
    size = (N + 1) * W  # entry I·W + (J − I) = I·B + J for I <= J <= I + B
    # a sentinel J (= N) is moved past the table, and clipped onto its last entry, which
    # no real pair uses (I = N): a slot pair with an empty slot never aliases a pair
    big = np.int64(size)
    lo_first = ia <= ib  # slot a holds the smaller node (slices ascend)
    all_lo = bool(lo_first.all())
    sa = np.where(lo_first, ia, ib)
    sb = np.where(lo_first, ib, ia)
    it = np.int32 if 2 * size < 2 ** 31 else np.int64

    def flat_of(r0, r1):
        blk = idx[r0:r1].astype(it)
        I, J = np.take(blk, sa, axis=1), np.take(blk, sb, axis=1)
        f = I * it(B)
        f += np.where(J < N, J, it(big))
        np.minimum(f, it(size - 1), out=f)
        return f

    hit = np.zeros(size, bool)
    # the table entries of the slot pairs are kept in the pmap buffer (int32 tables: the
    # second pass maps them in place instead of recomputing them)
    keep = it is np.int32
    pmap = aligned_empty((len(idx), len(ia)), np.int32)  # adopted by the device (_put)
    for r0 in range(0, len(idx), rows):  # bounded temporaries [rows, T]
        r1 = min(len(idx), r0 + rows)
        fl = flat_of(r0, r1)
        hit[fl] = True
        if keep:
            pmap[r0:r1] = fl
    hit[size - 1] = False
    f = np.flatnonzero(hit)
    I = f // W
    J = I + f % W
    ov = np.sum((x[I] - x[J]) ** 2, -1) < (d[I] + d[J]) ** 2
    f, I, J = f[ov], I[ov], J[ov]
    # all pairs sorted by (I, J): the upper ones (I <= J, f ascending) and their mirrors
    S = np.int64(N + 1)
    off = I != J
    keys = np.sort(np.concatenate([I * S + J, J[off] * S + I[off]]))
    P = len(keys)
    up = np.full(size, P, np.int32)
    up[f] = np.searchsorted(keys, I * S + J).astype(np.int32)
    if not all_lo:  # the mirrored table only where some slot pair has a > b (64 MB at 20k)
        lo = np.full(size, P, np.int32)
        lo[f] = np.searchsorted(keys, J * S + I).astype(np.int32)
    for r0 in range(0, len(idx), rows):
        r1 = min(len(idx), r0 + rows)
        fl = pmap[r0:r1] if keep else flat_of(r0, r1)
        pmap[r0:r1] = np.take(up, fl) if all_lo else np.where(lo_first, np.take(up, fl),
                                                                 np.take(lo, fl))
    pairs = np.stack([keys // S, keys % S], -1).astype(np.int32)
    return PairStructure(pairs=pairs, pmap=pmap.reshape(shape))


def _pair_structure_sorted(idx, n_nodes, nodes, support):
    """(pmap [nq·K·K], pairs [P, 2]) by sorted keys (the general path of
    :func:`pair_structure`)."""
    S = n_nodes + 1
    # int32 keys while they fit (N < 46340): half the memory traffic of the passes over
    # the nq·K² slot pairs and a faster searchsorted
    kt = np.int32 if S * S < 2 ** 31 else np.int64
    idx = np.asarray(idx, dtype=kt)
    nq, K = idx.shape
    key = (idx[:, :, None] * kt(S) + idx[:, None, :]).ravel()
    valid = ((idx[:, :, None] < n_nodes) & (idx[:, None, :] < n_nodes)).ravel()
    if nodes is None:
        uk, inv = np.unique(key[valid], return_inverse=True)
        pmap = np.full(key.shape, len(uk), dtype=np.int32)
        pmap[valid] = inv.astype(np.int32)
    else:
        from ..mls.support import grid_neighbors

        x = np.asarray(nodes, float)
        d = np.broadcast_to(np.asarray(support, float), (n_nodes,))
        # node pairs I < J closer than 2 max d, from the neighbour grid
        nb, cnt, _ = grid_neighbors(x, x, 2.0 * float(d.max()) * (1 + 1e-12))
        I = np.repeat(np.arange(n_nodes, dtype=np.int64), nb.shape[1])
        J = nb.reshape(-1).astype(np.int64)
        m = (J < n_nodes) & (J > I)
        I, J = I[m], J[m]
        ov = np.sum((x[I] - x[J]) ** 2, -1) < (d[I] + d[J]) ** 2
        I, J = I[ov], J[ov]
        diag = np.arange(n_nodes, dtype=np.int64)
        cand = np.sort(np.concatenate([I * S + J, J * S + I, diag * S + diag])).astype(kt)
        pos = np.minimum(np.searchsorted(cand, key), len(cand) - 1)
        hit = valid & (cand[pos] == key)
        used = np.zeros(len(cand) + 1, dtype=bool)
        used[pos[hit]] = True
        uk = cand[used[:-1]]
        new = np.cumsum(used) - 1
        pmap = np.where(hit, new[pos], len(uk)).astype(np.int32)
    pairs = np.stack([uk // S, uk % S], -1).astype(np.int32)
    return pmap, pairs


def pair_dof_coo(pairs):
    """COO (rows, cols) ``[4P]`` of the 2×2 blocks of ``pairs`` in (p, i, j) order."""
    I = pairs[:, 0].astype(np.int64)
    J = pairs[:, 1].astype(np.int64)
    i = np.array([0, 0, 1, 1])
    j = np.array([0, 1, 0, 1])
    rows = (2 * I[:, None] + i[None]).ravel()
    cols = (2 * J[:, None] + j[None]).ravel()
    return rows, cols


def b_matrices(dphi):
    """Strain-displacement matrices ``[..., K, 3, 2]`` from ``dphi [..., K, 2]`` (errata 3.37)."""
    dx, dy = dphi[..., 0], dphi[..., 1]
    z = jnp.zeros_like(dx)
    return jnp.stack([jnp.stack([dx, z], -1), jnp.stack([z, dy], -1),
                      jnp.stack([dy, dx], -1)], -2)


def _chunks(n, chunk):
    """(number of chunks, padding) for n points in chunks of at most ``chunk`` points,
    with the chunk length chosen to minimise the padding."""
    n_chunks = max(1, -(-n // chunk))
    c = -(-n // n_chunks)
    return n_chunks, n_chunks * c - n


def pad_rows(a, pad, fill, dtype=None, aligned: bool = False):
    """``a`` with ``pad`` rows of ``fill`` appended (``a`` itself if none and no other
    dtype or alignment is asked). ``aligned``: the result in a new :func:`aligned_empty`
    buffer (for :func:`_put` with ``owned``), in ``dtype`` if given — one pass, where a
    concatenate and an ``astype`` were two new arrays."""
    a = np.asarray(a)
    dt = a.dtype if dtype is None else np.dtype(dtype)
    if pad == 0 and not aligned and dt == a.dtype:
        return a
    out = aligned_empty((len(a) + pad,) + a.shape[1:], dt) if aligned else \
        np.empty((len(a) + pad,) + a.shape[1:], dt)
    np.copyto(out[:len(a)], a, casting="unsafe")
    out[len(a):] = fill
    return out


def block_union(idx, n_nodes: int, block: int):
    """Shared neighbour slices of consecutive groups of ``block`` points.

    idx ``[nq, K]`` per-point slices (sentinel ``n_nodes``) -> ``(idx_block [nb, Kc],
    pad)`` with nb = ceil(nq / block), the union of the slices of each group (ascending,
    sentinel-padded) and ``pad`` the number of padding points appended to the last group.
    Quadrature points are generated cell by cell, so a group is spatially compact and its
    union is only modestly larger than one point's slice.
    """
    idx = np.asarray(idx, dtype=np.int64)
    nq, K = idx.shape
    nb = -(-nq // block)
    pad = nb * block - nq
    full = np.concatenate([idx, np.full((pad, K), n_nodes, np.int64)], 0).reshape(nb, block * K)
    full = np.sort(full, axis=1)
    dup = np.zeros_like(full, dtype=bool)
    dup[:, 1:] = full[:, 1:] == full[:, :-1]
    full[dup] = n_nodes
    full = np.sort(full, axis=1)
    Kc = max(1, int(np.max(np.sum(full < n_nodes, axis=1))))
    return full[:, :Kc].astype(np.int32), pad


class ChunkedPoints(NamedTuple):
    """Quadrature points with their static neighbour data, padded and split in chunks.

    x ``[C, c, 2]``, w ``[C, c]`` (0 on padding), slices ``[C, c // block, K]`` the
    shared slice of each block (sentinel N on padding), pmap ``[C, c // block, K, K]`` pair
    index of the slot pairs of each group of ``block`` points sharing one slice (dummy
    pair P on padding), or ``[C, c // block, T]`` for the slot pairs a <= b of
    :func:`triangle_slots` only (symmetric stiffness); n the number of real points.
    :attr:`idx` ``[C, c, K]`` repeats the slices per point (built on each access: 116 MB
    at 20k nodes, needed only by a body force or VCI).
    """

    x: np.ndarray
    w: np.ndarray
    slices: np.ndarray
    pmap: np.ndarray
    n: int
    block: int = 1

    @property
    def idx(self) -> np.ndarray:
        C, b, K = self.slices.shape
        return np.repeat(self.slices, self.block, axis=1).reshape(C, b * self.block, K)

    @property
    def n_slots(self) -> int:
        return int(self.slices.shape[-1])


def chunk_blocks(x, w, idx_block, pmap_block, block: int, pad: int, n_nodes: int,
                 n_pairs: int, chunk: int) -> ChunkedPoints:
    """Chunk points grouped in blocks sharing a slice (see :func:`block_union`); a chunk
    holds a whole number of blocks (about ``chunk`` points)."""
    nb, K = idx_block.shape
    bpc = max(1, chunk // block)  # blocks per chunk
    C, bpad = _chunks(nb, bpc)
    bpc = (nb + bpad) // C
    n = len(w)
    x = pad_rows(x, pad + bpad * block, x[0], aligned=True)
    w = pad_rows(w, pad + bpad * block, 0.0, aligned=True)
    idx_b = pad_rows(idx_block, bpad, n_nodes)
    # the pair map goes to the device: aligned, so it is adopted there, not copied
    pm = pad_rows(pmap_block, bpad, n_pairs, aligned=bpad > 0 or
                  np.asarray(pmap_block).ctypes.data % _ALIGN != 0)
    c = bpc * block
    return ChunkedPoints(x=x.reshape(C, c, 2), w=w.reshape(C, c),
                         slices=idx_b.reshape(C, bpc, K),
                         pmap=pm.reshape((C, bpc) + pm.shape[1:]), n=int(n),
                         block=int(block))


def slot_positions(idx_point, idx_out, n_nodes: int, rows: int = 65536):
    """Static map from output slots to evaluation slots.

    idx_point ``[n, Ke]`` (the point's own slice), idx_out ``[n, Ko]`` (e.g. its block's
    union slice), both ascending with sentinel ``n_nodes`` -> pos ``[n, Ko]`` int32, the
    column of each output slot's node in idx_point, ``Ke`` where absent or sentinel."""
    a = np.asarray(idx_point, dtype=np.int64)
    b = np.asarray(idx_out, dtype=np.int64)
    n, Ke = a.shape
    S = n_nodes + 1
    pos = np.full(b.shape, Ke, dtype=np.int32)
    for r0 in range(0, n, rows):  # bounded temporaries
        r1 = min(n, r0 + rows)
        off = np.arange(r1 - r0, dtype=np.int64)[:, None] * S
        ka = (a[r0:r1] + off).ravel()  # ascending: rows ascend and so does each row
        kb = b[r0:r1] + off
        j = np.minimum(np.searchsorted(ka, kb), ka.size - 1)
        hit = (ka[j] == kb) & (b[r0:r1] < n_nodes)
        pos[r0:r1] = np.where(hit, j.reshape(kb.shape) - np.arange(r1 - r0)[:, None] * Ke, Ke)
    return pos


def make_shape_pass(shape_fn: Callable, x, w, idx, support, idx_eval=None, pos=None,
                    bnd=None, with_phi: bool = True, with_insupp: bool = True,
                    owned: bool = False):
    """Factory: ``shapes(nodes, aux=None) -> (phi [C, c, K], dphi [C, c, K, 2],
    insupp [C, c, K], status, phi_b [nb, Kb] | None)`` — MLS shape functions at chunked
    points ``x [C, c, 2]`` in the slots of ``idx [C, c, K]``, chunk by chunk (``lax.map``).
    ``insupp`` marks slots with |x − x_I| < d_I; ``w [C, c]`` > 0 marks the real
    (non-padding) points whose MLS status counts.

    With ``idx_eval [C, c, Ke]`` (each point's own, shorter slice) and ``pos [C, c, K]``
    (:func:`slot_positions`), the MLS is evaluated on idx_eval and its values are gathered
    into the slots of idx: the MLS cost is ∝ Ke, while a block's shared slice is longer
    (measured on the Timoshenko beam, 6×6 Gauss: Ke = 32, K = 41, 17 % less MLS time).

    ``bnd = (xb [nb, 2], idxb [nb, Kb])`` (or the former ``(shape_fn_b, xb, idxb)``, whose
    function is ignored): boundary points. They are spread over the domain chunks, ⌈nb/C⌉
    per chunk, and evaluated in the same MLS call as the chunk's points, so the whole pass
    holds ONE compiled MLS instance (a separate boundary call compiled a second one:
    docs/performance.md, "EFG compile size"). ``with_phi`` / ``with_insupp`` False: the
    pass returns None for the domain Φ (needed for a body force only) / insupp (needed for
    VCI only) and skips their work (unused ``lax.map`` outputs are not removed by the
    compiler; beam, 1105 nodes: 30 % of the pass). ``aux`` (traced) goes to the shape
    functions' distance hook at every point, domain and boundary."""
    ev_np = np.asarray(idx if idx_eval is None else idx_eval)
    C, c = np.shape(w)
    N = int(np.shape(support)[0])
    Ke = ev_np.shape[-1]
    nb = 0
    if bnd is not None:
        xb, idxb = (bnd[1], bnd[2]) if len(bnd) == 3 else bnd
        xb, idxb = np.asarray(xb, float), np.asarray(idxb)
        nb, Kb = idxb.shape
    if nb:
        # a common eval width; boundary rows pad with the sentinel, chunks take nbc rows each
        Kev = max(Ke, Kb)
        nbc = -(-nb // C)
        padb = C * nbc - nb
        xb_c = np.concatenate([xb, np.repeat(xb[:1], padb, 0)], 0).reshape(C, nbc, 2)
        ib_c = np.pad(np.concatenate([idxb, np.repeat(idxb[:1], padb, 0)], 0),
                      ((0, 0), (0, Kev - Kb)), constant_values=N).reshape(C, nbc, Kev)
        wb_c = (np.arange(C * nbc) < nb).reshape(C, nbc)
        if Kev > Ke:
            ev_np = np.pad(ev_np, ((0, 0), (0, 0), (0, Kev - Ke)), constant_values=N)
    # the static arrays enter the compiled program as arguments (``arrays``), not as
    # constants: embedded constants cost XLA ~0.2 µs each to compile and bloat the module
    # that the persistent cache hashes (docs/performance.md, "EFG compile size")
    # (device_put: no conversion program compiled per array, as jnp.asarray does)
    put = _put
    # the per-point slices idx (block slices repeated per point: the largest array) are
    # needed only by the body force and VCI, which read them from these arrays (None
    # is fine otherwise). ``owned``: x, w, idx_eval, pos were made for this pass by the
    # set-up (build_problem), so the device may adopt them uncopied (:func:`_put`)
    with_idx = with_phi or with_insupp
    arr = dict(x=put(x, owned), w=put(w, owned), ev=put(ev_np, owned and idx_eval is not None
                                                          and ev_np is idx_eval),
               support=put(support))
    if with_idx:
        arr["idx"] = put(idx)
    if pos is not None:
        arr["pos"] = put(pos, owned)
    if nb:
        arr.update(xb=put(xb_c), ib=put(ib_c), wb=put(wb_c))
    with_pos = pos is not None

    def shapes(nodes, aux=None, arrays=None):
        """``arrays``: :attr:`shapes.arrays` or the same pytree traced (default: these)."""
        a = arr if arrays is None else arrays
        support = a["support"]

        def one(chunk):
            x, w = chunk[:2]
            rest = list(chunk[2:])
            idx = rest.pop(0) if with_idx else None
            ie = rest.pop(0)
            p = rest.pop(0) if with_pos else None
            if nb:
                xb, ib, wb = rest
                sd = shape_fn(jnp.concatenate([x, xb], 0), nodes, support,
                              jnp.concatenate([ie, ib], 0), aux)
                phi, dphi, sta = sd.phi[:c], sd.dphi[:c], sd.status[:c]
                phib = sd.phi[c:, :Kb]
                stb = jnp.bitwise_or.reduce(jnp.where(wb, sd.status[c:], 0))
            else:
                sd = shape_fn(x, nodes, support, ie, aux)
                phi, dphi, sta = sd.phi, sd.dphi, sd.status
                phib = stb = None
            if p is not None:
                if with_phi:
                    phi = jnp.take_along_axis(jnp.pad(phi, ((0, 0), (0, 1))), p, axis=1)
                dphi = jnp.take_along_axis(jnp.pad(dphi, ((0, 0), (0, 1), (0, 0))),
                                           p[..., None], axis=1)
            ins = None
            if with_insupp:
                valid = idx < N
                safe = jnp.where(valid, idx, 0)
                # component-split gathers (a [.., 2]-row gather is several times slower)
                r2 = sum((x[:, k, None] - nodes[:, k][safe]) ** 2 for k in range(2))
                ins = valid & (r2 < support[safe] ** 2)
            st = jnp.bitwise_or.reduce(jnp.where(w > 0.0, sta, 0))
            if stb is not None:
                st = st | stb
            return phi if with_phi else None, dphi, ins, st, phib

        args = ((a["x"], a["w"]) + ((a["idx"],) if with_idx else ()) + (a["ev"],)
                + ((a["pos"],) if with_pos else ()))
        if nb:
            args += (a["xb"], a["ib"], a["wb"])
        phi, dphi, ins, st, phib = jax.lax.map(one, args)
        st = jnp.bitwise_or.reduce(st)
        phi_b = None if not nb else phib.reshape(C * nbc, Kb)[:nb]
        return phi, dphi, ins, st.astype(jnp.int32), phi_b

    shapes.arrays = arr
    return shapes


# B = Σ_k Φ_,k E_k (errata 3.37): E_x = [[1, 0], [0, 0], [0, 1]], E_y = [[0, 0], [0, 1], [1, 0]]
_E = np.zeros((2, 3, 2))
_E[0, 0, 0] = _E[0, 2, 1] = _E[1, 1, 1] = _E[1, 2, 0] = 1.0


def gradient_products_to_stiffness(S, D):
    """K_IJ = Σ_kl S_kl E_kᵀ D E_l from the gradient products S ``[..., 2, 2]``
    (S_kl = Σ_q w_q Φ̃_I,k Φ_J,l) -> ``[..., 2, 2]``; equals Σ_q w_q B̃_Iᵀ D B_J (3.36)."""
    M = jnp.einsum("kji,jm,lmn->klin", _E, D, _E)  # E_kᵀ D E_l  [2, 2, 2, 2]
    return jnp.einsum("...kl,klin->...in", S, M)


def make_pair_sums(pts: ChunkedPoints, n_pairs: int, pairs=None):
    """Factory: ``pair_sums(fields, xs, arrays=None) -> Sp [P, k, l]``, the products
    ``Sp_(IJ) = Σ_q w_q a_I,k(x_q) b_J,l(x_q)`` of two per-slot fields over the points of
    ``pts``, summed into the static node-pair list — the one pair assembly of the domain
    integrals: the stiffness (gradients, k = l = 2, :func:`make_domain_stiffness`) and
    the consistent mass (shape functions, k = l = 1, :mod:`mfjax.efg.mass`).

    ``fields(*chunk) -> (a [c, K, k], b [c, K, l])`` is called per chunk (``lax.scan``)
    on the chunk's slices of ``xs`` (a tuple of ``[C, ...]`` arrays), so the fields of
    all points are never held at once when ``fields`` computes them (the mass); memory
    is O(chunk · K²) for the temporaries plus O(P), never O(n_q · K²).

    Per block of points sharing a slice the sum is one GEMM ``[kKc, G] · [G, lKc]``,
    scattered into the pairs. With ``pairs [P, 2]`` (the sorted pair list of
    ``pts.pmap``) given, the symmetric variant for a = b fields (the caller's promise):
    a block's slots hold ascending node indices, so its upper slot triangle a ≤ b holds
    exactly the pairs I ≤ J; only those are computed (three GEMMs over the two halves of
    the slots, 3/4 of the flops) and scattered (about half the scatter volume), and
    Sp_JI = Sp_IJᵀ is mirrored by a gather.
    """
    G = pts.block
    K = pts.n_slots
    pm = np.asarray(pts.pmap)
    tri = mirror = None
    if pairs is not None:
        ia, ib, t1, t3, h = triangle_slots(K)
        tri = (_put(t1.astype(np.int32)), _put(t3.astype(np.int32)), h)
        if pm.ndim == 4:  # a full [.., K, K] map: keep the slot pairs a <= b (GEMM order)
            pm = pm.reshape(pm.shape[:2] + (K * K,))[..., ia * K + ib]
        elif pm.shape[-1] != len(ia):
            raise ValueError("pmap must be [C, b, K, K] or [C, b, T] in triangle_slots order")
        pr = np.asarray(pairs, dtype=np.int64)
        S_ = int(pr.max()) + 1 if len(pr) else 1
        key = pr[:, 0] * S_ + pr[:, 1]
        mkey = pr[:, 1] * S_ + pr[:, 0]
        mpos = np.searchsorted(key, mkey)  # pairs sorted by (I, J): key ascending
        if not np.all(key[np.minimum(mpos, len(key) - 1)] == mkey):
            raise ValueError("pairs must be sorted and contain every (J, I) of an (I, J)")
        mirror = (_put(mpos.astype(np.int32)), _put(pr[:, 0] > pr[:, 1]))
    elif pm.ndim != 4:
        raise ValueError("the non-symmetric pair sums need the full pmap [C, b, K, K]")
    # device_put, not jnp.asarray: no conversion program is compiled and run per array
    # both made by the set-up (chunk_blocks, pair_structure): adopted, not copied
    ws, pmaps = _put(pts.w, owned=True), _put(pm, owned=True)
    arr = dict(w=ws, pmap=pmaps)
    if mirror is not None:
        arr.update(mpos=mirror[0], lower=mirror[1])

    def pair_sums(fields, xs, arrays=None):
        """``arrays``: :attr:`pair_sums.arrays` or the same pytree traced (default)."""
        a = arr if arrays is None else arrays
        xs = tuple(xs)
        fa, fb = jax.eval_shape(fields, *(jax.ShapeDtypeStruct(v.shape[1:], v.dtype)
                                          for v in xs))
        k, l = fa.shape[-1], fb.shape[-1]

        def body(Sp, chunk):
            w, pmap = chunk[:2]
            gt, gj = fields(*chunk[2:])
            c, K = gt.shape[:2]
            a = (w[:, None, None] * gt).reshape(c // G, G, K, k)
            b = gj.reshape(c // G, G, K, l)
            # points of a block share their slots: the GEMM sums over the block
            if tri is None:
                S = jnp.einsum("ngak,ngbl->nabkl", a, b)
            else:
                # the upper slot triangle only, in three GEMMs (3/4 of the flops): the two
                # diagonal halves (their upper triangles kept) and the off-diagonal quarter
                t1, t3, h = tri
                n = c // G
                S11 = jnp.einsum("ngak,ngbl->nabkl", a[:, :, :h], b[:, :, :h])
                S12 = jnp.einsum("ngak,ngbl->nabkl", a[:, :, :h], b[:, :, h:])
                S22 = jnp.einsum("ngak,ngbl->nabkl", a[:, :, h:], b[:, :, h:])
                S = jnp.concatenate([S11.reshape(n, -1, k, l)[:, t1],
                                     S12.reshape(n, -1, k, l),
                                     S22.reshape(n, -1, k, l)[:, t3]], 1)
            return Sp.at[pmap].add(S), None

        Sp, _ = jax.lax.scan(body, jnp.zeros((n_pairs + 1, k, l), fb.dtype),
                             (a["w"], a["pmap"]) + xs)
        Sp = Sp[:n_pairs]
        if mirror is not None:
            mpos, lower = a["mpos"], a["lower"]
            Sp = jnp.where(lower[:, None, None], jnp.swapaxes(Sp[mpos], -1, -2), Sp)
        return Sp

    pair_sums.arrays = arr
    return pair_sums


def make_domain_stiffness(pts: ChunkedPoints, n_pairs: int, pairs=None):
    """Factory: ``stiffness(dphi_test, dphi_trial, D) -> Kpair [P, 2, 2]`` with
    Kpair_(IJ) = Σ_q w_q B̃_Iᵀ D B_J (3.36; B̃ = B for plain Gauss, corrected for VCI).

    D is one matrix for the whole body, so K_IJ = Σ_kl S_kl E_kᵀ D E_l with the gradient
    products S_kl = Σ_q w_q Φ̃_I,k Φ_J,l (:func:`make_pair_sums`: per block of points
    sharing a slice one GEMM ``[2Kc, G] · [G, 2Kc]``, a quarter of the flops of the
    B-matrix products, which multiply the zeros of B); D is applied once per pair.

    With ``pairs`` given, the symmetric variant for test = trial gradients (plain Gauss;
    the caller passes the same array twice), K_JI = K_IJᵀ (S^JI_kl = S^IJ_lk, D
    symmetric). Timoshenko beam, 1105 nodes, Kc = 41: GEMM + scatter about 55 → 40 ms.
    ``stiffness.pair_sums``: the pair assembly itself (same arrays), for the mass.
    """
    pair_sums = make_pair_sums(pts, n_pairs, pairs)

    def stiffness(dphi_test, dphi_trial, D, arrays=None):
        """``arrays``: :attr:`stiffness.arrays` or the same pytree traced (default)."""
        Sp = pair_sums(lambda gt, gj: (gt, gj), (dphi_test, dphi_trial), arrays)
        return gradient_products_to_stiffness(Sp, D)

    stiffness.arrays = pair_sums.arrays
    stiffness.pair_sums = pair_sums
    return stiffness


def body_force_vector(pts: ChunkedPoints, phi, body_fn, params, n_nodes: int, arrays=None):
    """f_I = Σ_q w_q Φ_I(x_q) b(x_q) (3.39) -> ``[N, 2]``; ``body_fn(x [2], params)``;
    ``arrays``: the shape pass's arrays (x, w, idx of ``pts``; default from ``pts``)."""
    a = dict(x=pts.x, w=pts.w, idx=pts.idx) if arrays is None else arrays
    x = jnp.asarray(a["x"]).reshape(-1, 2)
    w = jnp.asarray(a["w"]).reshape(-1)
    idx = jnp.asarray(a["idx"]).reshape(x.shape[0], -1)
    b = jax.vmap(body_fn, in_axes=(0, None))(x, params)
    contrib = (w[:, None] * phi.reshape(idx.shape))[..., None] * b[:, None, :]
    return jnp.zeros((n_nodes + 1, 2)).at[idx].add(contrib)[:n_nodes]


def vci_correction(pts: ChunkedPoints, dphi, insupp, boundary_term, n_nodes: int,
                   arrays=None):
    """Linear variationally consistent integration (Chen, Hillman & Rüter 2013, IJNME 95,
    eq. 4.12): the constant per-node correction ξ_I making the discrete divergence identity
    Σ_q w_q (∇Φ_I + ξ_I) = ∮ Φ_I n dΓ hold exactly (``boundary_term [N, 2]`` = the right
    side by the problem's boundary quadrature). Returns corrected test gradients.
    ``arrays``: the shape pass's arrays (w, idx of ``pts``; default from ``pts``)."""
    w = jnp.asarray(pts.w if arrays is None else arrays["w"])
    idx = jnp.asarray(pts.idx if arrays is None else arrays["idx"])
    m = insupp.astype(dphi.dtype)
    gsum = jnp.zeros((n_nodes + 1, 2)).at[idx].add(w[..., None, None] * dphi)[:n_nodes]
    wsum = jnp.zeros(n_nodes + 1).at[idx].add(w[..., None] * m)[:n_nodes]
    pos = wsum > 0.0
    xi = jnp.where(pos[:, None], (boundary_term - gsum) / jnp.where(pos, wsum, 1.0)[:, None], 0.0)
    xi = jnp.concatenate([xi, jnp.zeros((1, 2))], 0)
    return dphi + m[..., None] * xi[idx]


