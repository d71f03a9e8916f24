"""MLS supports on the fixed-capacity neighbour grid (issue 14 §0): the host twin of the
grid query against the jitted one, the support lists against an independent kd-tree and a
brute-force reference on a graded node set, and the overflow → re-allocation protocol."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree  # independent reference only (the package has no kd-tree)

from mfjax.errors import SimulationError
from mfjax.mls.support import (block_supports, grid_neighbors, nearest_k, support_neighbors,
                               support_radii)
from mfjax.neighbors import grid


def _graded_nodes():
    """A perturbed 41 × 11 lattice on [0, 4] × [0, 1] with a 4× finer patch around
    (2, 0.5) (a tip refinement): radii vary by 4×, coarse rows need a larger search."""
    rng = np.random.default_rng(7)
    g = np.stack(np.meshgrid(np.linspace(0, 4, 41), np.linspace(0, 1, 11)), -1).reshape(-1, 2)
    g[:, 0] += rng.uniform(-0.02, 0.02, len(g)) * (g[:, 0] > 0) * (g[:, 0] < 4)
    f = np.stack(np.meshgrid(np.linspace(1.8, 2.2, 17), np.linspace(0.3, 0.7, 17)),
                 -1).reshape(-1, 2)
    f = f[np.min(np.linalg.norm(f[:, None] - g[None], axis=-1), 1) > 0.01]
    return np.concatenate([g, f])


def _cells_points(lo, hi, nx, ny, order):
    """Gauss-like points cell by cell (group = order², as the EFG domain quadrature)."""
    xs, ys = np.linspace(lo[0], hi[0], nx + 1), np.linspace(lo[1], hi[1], ny + 1)
    t = (np.arange(order) + 0.5) / order
    out = []
    for i in range(nx):
        for j in range(ny):
            px, py = np.meshgrid(xs[i] + t * (xs[i + 1] - xs[i]), ys[j] + t * (ys[j + 1] - ys[j]))
            out.append(np.stack([px.ravel(), py.ravel()], -1))
    return np.concatenate(out)


def test_host_query_equals_the_jitted_grid_query():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, (1500, 2))
    q = rng.uniform(-1, 11, (400, 2))  # some queries outside the box
    spec = grid.allocate(x, 0.9, (-0.5, -0.5), (10.5, 10.5), queries=q)
    jl = grid.query(spec, x, q)
    hl, count = grid.host_query(spec, x, q, rows=64)
    assert not bool(jl.overflow) and not bool(hl.overflow)
    assert int(hl.n_out_of_domain) == int(jl.n_out_of_domain) > 0
    np.testing.assert_array_equal(hl.idx, np.asarray(jl.idx))  # same lists, same slots
    ref = [np.sort(np.nonzero(np.sum((x - p) ** 2, 1) < 0.81)[0]) for p in q]
    inside = np.all((q >= -0.5) & (q < 10.5), 1)
    for i, p in enumerate(q):
        got = np.sort(hl.idx[i][hl.idx[i] < len(x)])
        np.testing.assert_array_equal(got, ref[i] if inside[i] else [])
        assert count[i] == len(got)
    # run capacity or slots too small: both flag it, with the same (incomplete) lists
    for small in (replace(spec, cell_capacity=4), replace(spec, max_neighbors=3)):
        a, b = grid.query(small, x, q), grid.host_query(small, x, q)[0]
        assert bool(a.overflow) and bool(b.overflow)
        np.testing.assert_array_equal(b.idx, np.asarray(a.idx))


def test_support_lists_on_a_graded_set_match_kdtree_and_brute_force():
    x = _graded_nodes()
    N = len(x)
    d = support_radii(x, None, "quadratic")
    # radii: α × the distance to the 4th nearest other node, as a kd-tree gives it
    np.testing.assert_allclose(d, 2.5 * cKDTree(x).query(x, k=5)[0][:, 4], rtol=1e-15)
    assert d.max() / d.min() > 3.0
    pts = _cells_points((0, 0), (4, 1), 40, 10, 4)
    idx, ug, pos = block_supports(pts, x, d, 16, positions=True)
    tree = cKDTree(x)
    for i in range(0, len(pts), 7):
        r = np.linalg.norm(x - pts[i], axis=1)
        ref = np.nonzero(r < d)[0]
        np.testing.assert_array_equal(idx[i][idx[i] < N], ref)  # ascending, exact
        kd = np.sort([j for j in tree.query_ball_point(pts[i], d.max()) if r[j] < d[j]])
        np.testing.assert_array_equal(ref, kd)
    for g in range(len(ug)):  # group union = the union of its points' lists
        rows = idx[16 * g:16 * (g + 1)]
        np.testing.assert_array_equal(ug[g][ug[g] < N], np.unique(rows[rows < N]))
    # slot positions: where each union slot sits in the point's own list
    for i in range(0, len(pts), 13):
        g = i // 16
        for s, node in enumerate(ug[g]):
            if node < N:
                hit = np.nonzero(idx[i] == node)[0]
                assert pos[i, s] == (hit[0] if len(hit) else idx.shape[1])
    nb = support_neighbors(pts[::5], x, d)
    np.testing.assert_array_equal(nb, idx[::5, :nb.shape[1]])


def test_nearest_k_grows_its_radius_for_coarse_rows():
    x = _graded_nodes()
    q = np.array([[2.0, 0.5], [0.0, 0.0], [4.0, 1.0], [9.0, 3.0]])  # the last far outside
    for k in (1, 5, 12):
        dist, near = nearest_k(q, x, k)
        rd, ri = cKDTree(x).query(q, k=k)
        np.testing.assert_allclose(dist, np.reshape(rd, dist.shape), rtol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(x[near] - q[:, None], axis=-1), dist,
                                   rtol=1e-15)


def test_overflow_reallocates_never_truncates():
    x = _graded_nodes()
    pts = _cells_points((0, 0), (4, 1), 20, 5, 3)
    cut = 0.35
    exact = [np.nonzero(np.sum((x - p) ** 2, 1) < cut * cut)[0] for p in pts]
    full, _, spec = grid_neighbors(pts, x, cut)
    # a grid one node per run cannot hold the dense patch: flagged, grown, re-run
    tiny = replace(spec, cell_capacity=1, max_neighbors=3)
    assert bool(grid.host_query(tiny, x, pts)[0].overflow)
    idx, count, grown = grid_neighbors(pts, x, cut, spec=tiny)
    assert grown.cell_capacity > tiny.cell_capacity
    for i, e in enumerate(exact):
        np.testing.assert_array_equal(np.sort(idx[i][idx[i] < len(x)]), e)
        assert count[i] == len(e)
    # a grid whose box misses nodes added later (tip nodes): a new box, exact lists
    small = grid.allocate_runs(x[x[:, 0] < 2.0], cut, (-0.5, -0.5), (2.0, 1.5))
    idx2, _, spec2 = grid_neighbors(pts, x, cut, spec=small)
    assert spec2.hi[0] > small.hi[0]
    np.testing.assert_array_equal(np.sort(idx2, 1), np.sort(idx, 1)[:, :idx2.shape[1]])
    # no re-allocation allowed: a clear error, not a short list
    with pytest.raises(SimulationError, match="overflow"):
        grid_neighbors(pts, x, cut, spec=tiny, max_rounds=0)
