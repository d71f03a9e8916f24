"""Cell-grid neighbour search vs the O(N²) reference (as sets), capacities and flags."""
import math

import numpy as np
import pytest

import jax
import jax.numpy as jnp

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.neighbors import grid
from mfjax.neighbors import (GridSpec, allocate, brute_force_neighbors, displacement,
                             ensure_capacity, query, update)
from mfjax.neighbors.verlet import (needs_rebuild, verlet_allocate, verlet_init,
                                   verlet_update)


def _as_sets(idx, n):
    idx = np.asarray(idx)
    out = []
    for row in idx:
        hits = row[row < n]
        assert len(np.unique(hits)) == len(hits), "duplicate neighbour in a row"
        out.append(np.sort(hits))
    return out


def _assert_same(idx, ref, n):
    got = _as_sets(idx, n)
    assert len(got) == len(ref)
    for i, (g, r) in enumerate(zip(got, ref)):
        assert np.array_equal(g, r), f"row {i}: got {g}, expected {r}"


def _points(kind, dim, n, L, rng):
    if kind == "random":
        return rng.random((n, dim)) * L
    if kind == "blobs":  # strongly non-uniform occupancy
        centres = rng.random((4, dim)) * L
        x = centres[rng.integers(0, 4, n)] + rng.normal(0, 0.04, (n, dim))
        return np.clip(x, 0, np.asarray(L) * (1 - 1e-9))
    if kind == "lattice":
        m = int(round(n ** (1 / dim)))
        dx = np.asarray(L) / m
        axes = [(np.arange(m) + 0.5) * dx[a] for a in range(dim)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim)
    raise ValueError(kind)


CASES = [
    (2, (False, False)), (2, (True, False)), (2, (True, True)),
    (3, (True, False, True)),
    pytest.param(3, (True, True, True), marks=pytest.mark.slow),  # run = 1 path: 2-D covers it
]


@pytest.mark.parametrize("dim,periodic", CASES)
def test_update_and_query_match_brute_force(dim, periodic):
    """Random, clustered and lattice sets (same size, one spec: one compilation each)."""
    rng = np.random.default_rng(10 * dim + sum(periodic))
    m = 20 if dim == 2 else 7
    L = np.array([1.0, 0.9] if dim == 2 else [1.0, 0.95, 0.9])
    # cutoff = two lattice spacings along axis 0: lattice ties r = cutoff must be excluded
    cutoff = 2 * L[0] / m
    sets = {k: _points(k, dim, m**dim, L, rng) for k in ("random", "blobs", "lattice")}
    q = rng.random((150, dim)) * L
    specs = [allocate(x, cutoff, np.zeros(dim), L, periodic, queries=q)
             for x in sets.values()]
    spec = GridSpec(**{**specs[0].__dict__,
                       "cell_capacity": max(s.cell_capacity for s in specs),
                       "max_neighbors": max(s.max_neighbors for s in specs)})
    for kind, x in sets.items():
        nl = update(spec, jnp.asarray(x))
        assert not bool(nl.overflow) and int(nl.n_out_of_domain) == 0, kind
        assert nl.idx.shape == (len(x), spec.max_neighbors) and nl.idx.dtype == jnp.int32
        _assert_same(nl.idx, brute_force_neighbors(x, x, cutoff, L, periodic), len(x))
        nq = query(spec, jnp.asarray(x), jnp.asarray(q))
        assert not bool(nq.overflow) and int(nq.n_out_of_domain) == 0, kind
        _assert_same(nq.idx, brute_force_neighbors(x, q, cutoff, L, periodic), len(x))


@pytest.fixture(scope="module")
def base():
    """300 random points in the unit square, cutoff 0.1, default capacities."""
    x = np.random.default_rng(1).random((300, 2))
    return x, allocate(x, 0.1, (0, 0), (1, 1))


def test_self_included_and_sentinel(base):
    x, spec = base
    idx = np.asarray(update(spec, jnp.asarray(x)).idx)
    assert all(i in row for i, row in enumerate(idx))
    assert idx.max() == len(x)  # sentinel present (max_neighbors > max count)
    assert idx.min() >= 0
    counts = [len(r) for r in brute_force_neighbors(x, x, 0.1)]
    assert spec.max_neighbors == int(np.ceil(1.5 * max(counts)))  # measured × factor


def test_float32_positions():
    rng = np.random.default_rng(2)
    x = rng.random((300, 2)).astype(np.float32)
    spec = allocate(x, 0.12, (0, 0), (1, 1), (True, False))
    nl = update(spec, jnp.asarray(x, jnp.float32))
    x64 = x.astype(np.float64)
    # float32 distances can flip pairs within rounding of the cutoff; keep the check exact
    # by dropping the few pairs within 1e-5 of it from both sides.
    ref = brute_force_neighbors(x64, x64, 0.12, (1, 1), (True, False))
    got = _as_sets(nl.idx, len(x))
    d = x64[:, None, :] - x64[None, :, :]
    d[..., 0] -= np.round(d[..., 0])
    r = np.sqrt((d**2).sum(-1))
    for i, (g, e) in enumerate(zip(got, ref)):
        amb = set(np.nonzero(np.abs(r[i] - 0.12) < 1e-5)[0])
        assert set(g) - amb == set(e) - amb


def test_cell_overflow_flagged(base):
    x, spec = base
    small = GridSpec(**{**spec.__dict__, "cell_capacity": 1})
    assert bool(update(small, jnp.asarray(x)).overflow)  # update is itself jitted
    assert not bool(update(spec, jnp.asarray(x)).overflow)


def test_neighbor_slot_overflow_flagged_no_silent_truncation(base):
    x, spec = base
    counts = [len(r) for r in brute_force_neighbors(x, x, 0.1)]
    tight = GridSpec(**{**spec.__dict__, "max_neighbors": max(counts) - 1})
    assert bool(update(tight, jnp.asarray(x)).overflow)
    # exactly enough slots: no overflow and nothing lost
    exact = GridSpec(**{**spec.__dict__, "max_neighbors": max(counts)})
    nl = update(exact, jnp.asarray(x))
    assert not bool(nl.overflow)
    _assert_same(nl.idx, brute_force_neighbors(x, x, 0.1), len(x))


def test_overflow_after_compression_and_ensure_capacity():
    rng = np.random.default_rng(5)
    x = rng.random((400, 2))
    spec = allocate(x, 0.1, (0, 0), (1, 1))
    xc = 0.5 + 0.3 * (x - 0.5)  # compressed: higher occupancy and neighbour counts
    assert bool(update(spec, jnp.asarray(xc)).overflow)
    grown = ensure_capacity(spec, xc)
    assert grown.cell_capacity > spec.cell_capacity and grown.max_neighbors > spec.max_neighbors
    nl = update(grown, jnp.asarray(xc))
    assert not bool(nl.overflow)
    _assert_same(nl.idx, brute_force_neighbors(xc, xc, 0.1), len(xc))
    assert ensure_capacity(grown, xc) is grown  # fits: unchanged, no recompilation
    g2 = spec.grow()
    assert g2.cell_capacity > spec.cell_capacity and g2.max_neighbors > spec.max_neighbors


def test_out_of_domain_counted_and_excluded():
    rng = np.random.default_rng(6)
    x = rng.random((200, 2))
    spec = allocate(x, 0.1, (0, 0), (1, 1), periodic=(True, False))
    y = x.copy()
    y[:5, 1] = 1.02  # above the non-periodic top
    y[5:8, 1] = -0.3  # below
    y[8:11, 0] = 1.3  # beyond the periodic axis: wraps, stays in the domain
    nl = update(spec, jnp.asarray(y))
    assert int(nl.n_out_of_domain) == 8
    idx = np.asarray(nl.idx)
    assert np.all(idx[:8] == len(y))  # outside points have no neighbours ...
    assert not np.isin(np.arange(8), idx[8:]).any()  # ... and are nobody's neighbour
    keep = np.arange(8, len(y))
    ref = brute_force_neighbors(y[keep], y[keep], 0.1, (1, 1), (True, False))
    _assert_same(idx[8:], [keep[r] for r in ref], len(y))
    q = np.array([[0.5, 0.5], [0.5, 1.5]])
    assert int(query(spec, jnp.asarray(x), jnp.asarray(q)).n_out_of_domain) == 1


def test_no_recompile_for_new_positions(base):
    x, spec = base
    update(spec, jnp.asarray(x))
    before = update._cache_size()
    for s in range(3):
        update(spec, jnp.asarray(np.random.default_rng(s).random(x.shape)))
    assert update._cache_size() == before


def test_displacement_minimum_image():
    spec = allocate(np.array([[0.5, 0.5]]), 0.25, (0, 0), (1, 2), periodic=(True, False))
    d = displacement(spec, jnp.array([0.95, 1.9]), jnp.array([0.05, 0.1]))
    np.testing.assert_allclose(np.asarray(d), [-0.1, 1.8], atol=1e-15)


def test_verlet_list_rebuilds_only_when_needed_and_stays_exact():
    rng = np.random.default_rng(8)
    x = rng.random((300, 2))
    h, skin = 0.1, 0.03
    vspec = verlet_allocate(x, h, skin, (0, 0), (1, 1), periodic=(True, True))
    assert abs(vspec.grid.cutoff - (h + skin)) < 1e-15
    vl = verlet_init(vspec, jnp.asarray(x))
    v = rng.normal(size=x.shape)
    v /= np.linalg.norm(v, axis=1).max()  # fastest point moves 0.004 per step
    step = jax.jit(lambda vl, x: verlet_update(vspec, vl, x))
    rebuilds = 0
    for k in range(1, 12):
        xk = np.mod(x + 0.004 * k * v, 1.0)
        vl2 = step(vl, jnp.asarray(xk))
        rebuilds += int(vl2.n_rebuilds - vl.n_rebuilds)
        vl = vl2
        assert not bool(vl.nbrs.overflow)
        # every true neighbour (r < h) is in the Verlet list
        ref = brute_force_neighbors(xk, xk, h, (1, 1), (True, True))
        got = _as_sets(vl.nbrs.idx, len(xk))
        for g, r in zip(got, ref):
            assert set(r) <= set(g)
    # a rebuild is due after 0.015 / 0.004 -> every 4th step: 2 rebuilds in 11 steps
    assert rebuilds == 2
    assert bool(needs_rebuild(vspec, vl.x_ref, vl.x_ref + 0.6 * skin))
    assert not bool(needs_rebuild(vspec, vl.x_ref, vl.x_ref + 0.3 * skin))


@pytest.mark.parametrize("kw,field", [
    (dict(cutoff=-0.1), "cutoff"),
    (dict(cutoff=0.4, periodic=(True, False)), "hi[0] - lo[0]"),
    (dict(capacity_factor=0.5), "capacity_factor"),
    (dict(hi=(1.0, -1.0)), "hi"),
    (dict(lo=(0.0, 0.0, 0.0)), "lo"),
    (dict(periodic=(True,)), "periodic"),
])
def test_bad_static_input_raises_config_error(kw, field):
    args = dict(positions=np.random.default_rng(0).random((10, 2)), cutoff=0.1,
                lo=(0.0, 0.0), hi=(1.0, 1.0))
    args.update(kw)
    with pytest.raises(ConfigError) as e:
        allocate(**args)
    assert e.value.field == field


def test_bad_positions_raise_config_error():
    with pytest.raises(ConfigError) as e:
        allocate(np.zeros((4, 5)), 0.1, (0,) * 5, (1,) * 5)
    assert e.value.field == "positions"
    with pytest.raises(ConfigError) as e:
        allocate(np.zeros((4, 2)), 0.1, (0, 0), (1, 1), queries=np.zeros((3, 3)))
    assert e.value.field == "queries"


def test_aligned_run_capacity_rounds_to_the_mask_word_only_with_head_room():
    # 24 × 1.5 = 36 -> 32 (one 32-bit word per run; 32/24 = 1.33 >= 1.15 head-room left)
    assert grid.aligned_run_capacity(24, 1.5, 1.15) == 32
    # 30 × 1.5 = 45: 32 would leave 1.07 < 1.15 -> unaligned 45
    assert grid.aligned_run_capacity(30, 1.5, 1.15) == 45
    # below one word: unchanged; never less than the occupancy × min_factor
    assert grid.aligned_run_capacity(10, 1.5, 1.15) == 15
    for occ in range(1, 200):
        c = grid.aligned_run_capacity(occ, 1.5, 1.15)
        assert c >= occ * 1.15 and c <= math.ceil(occ * 1.5)


@pytest.mark.parametrize("dim,periodic", [(2, (False, False)), (2, (True, False)),
                                          (3, (True, False, True))])
def test_update_split_matches_brute_force(dim, periodic):
    """Head rows: all neighbours; tail rows: only head neighbours, in their first
    tail_slots slots (sentinel after); a tail row past tail_slots sets overflow."""
    rng = np.random.default_rng(7 + dim)
    L = np.array([1.0, 0.9] if dim == 2 else [1.0, 0.95, 0.9])
    x = _points("blobs", dim, 400 if dim == 2 else 343, L, rng)
    nh = 250 if dim == 2 else 200
    cutoff = 0.1 if dim == 2 else 0.2
    spec = allocate(x, cutoff, np.zeros(dim), L, periodic)
    ref = brute_force_neighbors(x, x, cutoff, L, periodic)
    need = max(int(np.sum(np.asarray(r) < nh)) for r in ref[nh:])
    assert 0 < need < spec.max_neighbors
    nl = grid.update_split(spec, jnp.asarray(x), nh, need)
    assert not bool(nl.overflow) and nl.idx.shape == (len(x), spec.max_neighbors)
    idx = np.asarray(nl.idx)
    _assert_same(idx[:nh], ref[:nh], len(x))
    _assert_same(idx[nh:], [np.asarray(r)[np.asarray(r) < nh] for r in ref[nh:]], len(x))
    assert np.all(idx[nh:, need:] == len(x))
    assert bool(grid.update_split(spec, jnp.asarray(x), nh, need - 1).overflow)
    with pytest.raises(ConfigError, match="tail_slots"):
        grid.update_split(spec, jnp.asarray(x), nh, spec.max_neighbors + 1)
    with pytest.raises(ConfigError, match="n_head"):
        grid.update_split(spec, jnp.asarray(x), len(x) + 1, need)


def test_measure_capacity_of_queries_only():
    x = np.random.default_rng(2).random((200, 2))
    q = np.array([[0.5, 0.5]])
    spec = allocate(x, 0.1, (0, 0), (1, 1))
    _, nb_q = grid.measure_capacity(x, 0.1, (0, 0), (1, 1), (False, False), spec.n_cells,
                                    queries=q, count_points=False)
    assert nb_q == int(np.sum(np.linalg.norm(x - q, axis=1) < 0.1))


def test_aligned_capacity_rounds_down_only_with_head_room():
    assert grid.aligned_capacity(28, 1.15, 1.1, 8) == 32  # 33 -> 32 keeps 1.14
    assert grid.aligned_capacity(22, 1.15, 1.1, 8) == 26  # 24 would leave 1.09
    assert grid.aligned_capacity(5, 1.15, 1.1, 8) == 6
