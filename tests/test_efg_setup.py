"""Host set-up of an EFG problem (issue 14 §7): the fast structure builders give the same
system as independent constructions — the stiffness against a dense assembly over all
nodes (no support lists, blocks, pair maps or CSR pattern), the banded pair table against
the sorted-key path and a brute-force pair set, the closed-form CSR pattern against
``coo_pattern``'s ``np.unique``."""
import numpy as np
import pytest

import mfjax  # noqa: F401
import mfjax.efg.assembly as asm
from mfjax.efg import ElasticParams, coo_pattern
from mfjax.efg.assembly import pair_dof_coo, pair_structure, triangle_slots
from mfjax.efg.material import elasticity_matrix
from mfjax.efg.sparse import pair_block_pattern
from mfjax.mls.support import block_supports
from mfjax.validation.cases.timoshenko import E_BEAM, NU_BEAM, timoshenko_problem

PARAMS = ElasticParams(E=E_BEAM, nu=NU_BEAM)


def _dense_stiffness(prob, params):
    """K = Σ_q w_q B_Iᵀ D B_J over ALL node pairs (3.36), Φ evaluated with every node in
    every point's list (the MLS masks r >= d_I itself)."""
    x = np.asarray(prob.quad.x)
    N = prob.n_nodes
    idx = np.broadcast_to(np.arange(N, dtype=np.int32), (len(x), N))
    sd = prob.shape_fn(x, np.asarray(prob.nodes), np.asarray(prob.support), idx, None)
    g = np.asarray(sd.dphi)  # [nq, N, 2]
    B = np.zeros((len(x), 3, 2 * N))
    B[:, 0, 0::2] = g[..., 0]
    B[:, 1, 1::2] = g[..., 1]
    B[:, 2, 0::2] = g[..., 1]
    B[:, 2, 1::2] = g[..., 0]
    D = np.asarray(elasticity_matrix(params.E, params.nu, prob.plane))
    return np.einsum("q,qai,ab,qbj->ij", np.asarray(prob.quad.w), B, D, B, optimize=True)


def test_stiffness_equals_dense_assembly():
    prob, _, _ = timoshenko_problem(17, 5, "quadratic", perturb=0.3, seed=3)
    N = prob.n_nodes
    data, _, st, _ = prob._jit_assemble(prob.arrays, PARAMS, None, None, None)
    assert int(st) == 0
    K = prob.pattern.to_scipy(data).toarray()[:2 * N, :2 * N]
    Kd = _dense_stiffness(prob, PARAMS)
    scale = np.abs(Kd).max()
    assert np.abs(K - Kd).max() <= 1e-11 * scale
    # the structure holds no pair without overlapping supports (structural zeros)
    I, J = prob.pairs.pairs.T
    x, d = prob.nodes, prob.support * (1 + prob.nbr_margin)
    assert np.all(np.sum((x[I] - x[J]) ** 2, 1) < (d[I] + d[J]) ** 2)


def _brute_pairs(idx, N, x, d):
    s = set()
    for row in idx:
        v = row[row < N]
        for a in v:
            for b in v:
                if np.sum((x[a] - x[b]) ** 2) < (d[a] + d[b]) ** 2:
                    s.add((int(a), int(b)))
    return np.array(sorted(s), np.int32)


@pytest.mark.parametrize("shuffle", [False, True])
def test_pair_table_equals_sorted_keys_and_brute_force(shuffle, monkeypatch):
    prob, nodes, quad = timoshenko_problem(17, 5, "quadratic", perturb=0.2, seed=1)
    x = np.asarray(prob.nodes)
    d = np.asarray(prob.support) * 1.02
    if shuffle:  # a numbering without locality: large index spread per slice
        perm = np.random.default_rng(0).permutation(len(x))
        x, d = x[perm], d[perm]
    N = len(x)
    _, ug = block_supports(quad.x, x, d, quad.group)
    slots = triangle_slots(ug.shape[1])[:2]
    fast = pair_structure(ug, N, x, d)
    fast_t = pair_structure(ug, N, x, d, slots=slots)
    slow = pair_structure(ug, N, x, d, max_table=0)
    slow_t = pair_structure(ug, N, x, d, slots=slots, max_table=0)
    np.testing.assert_array_equal(fast.pairs, _brute_pairs(ug, N, x, d))
    for a in (fast_t, slow, slow_t):
        np.testing.assert_array_equal(a.pairs, fast.pairs)
    np.testing.assert_array_equal(fast.pmap, slow.pmap)
    np.testing.assert_array_equal(fast_t.pmap, slow_t.pmap)
    K = ug.shape[1]
    np.testing.assert_array_equal(fast_t.pmap, fast.pmap.reshape(len(ug), -1)[:, slots[0] * K
                                                                               + slots[1]])
    # every slot pair maps to its (I, J) or, without overlap / empty, to the dummy P
    P = len(fast.pairs)
    I = np.broadcast_to(ug[:, :, None], fast.pmap.shape)
    J = np.broadcast_to(ug[:, None, :], fast.pmap.shape)
    hit = fast.pmap < P
    np.testing.assert_array_equal(fast.pairs[fast.pmap[hit]], np.stack([I[hit], J[hit]], -1))
    assert np.all(np.sum((x[np.minimum(I[~hit], N - 1)] - x[np.minimum(J[~hit], N - 1)]) ** 2,
                         -1)[(I[~hit] < N) & (J[~hit] < N)]
                  >= ((d[np.minimum(I[~hit], N - 1)] + d[np.minimum(J[~hit], N - 1)]) ** 2
                      )[(I[~hit] < N) & (J[~hit] < N)])
    if shuffle:  # the spread is large here: check the table path really ran
        monkeypatch.setattr(asm, "_pair_structure_sorted", None)
        with pytest.raises(TypeError):
            pair_structure(ug, N, x, d, max_table=0)
        pair_structure(ug, N, x, d, max_table=10 ** 9)


def test_pair_block_pattern_equals_coo_pattern():
    prob, _, _ = timoshenko_problem(17, 5, "quadratic")
    pairs = prob.pairs.pairs
    N = prob.n_nodes
    rng = np.random.default_rng(2)
    n = 2 * N + 40
    # multiplier rows/columns (new entries), u-u entries inside and outside the blocks,
    # duplicates
    er = np.concatenate([2 * N + rng.integers(0, 40, 200), rng.integers(0, 2 * N, 300),
                         [0, 0, n - 1]])
    ec = np.concatenate([rng.integers(0, 2 * N, 200), rng.integers(0, n, 300), [0, 0, n - 1]])
    dr, dc = pair_dof_coo(pairs)
    for extra in ((er, ec), ((), ())):
        a = coo_pattern(np.concatenate([dr, extra[0]]), np.concatenate([dc, extra[1]]), n)
        b = pair_block_pattern(pairs, n, *extra)
        for k in ("indptr", "indices", "rows", "slot"):
            np.testing.assert_array_equal(getattr(b, k), getattr(a, k), err_msg=k)
    with pytest.raises(ValueError):
        pair_block_pattern(pairs[::-1], n)
    # the problem's own pattern is this one
    a = coo_pattern(dr, dc, 2 * N + prob.n_lambda)
    assert prob.pattern.nnz >= a.nnz
    np.testing.assert_array_equal(prob.pattern.slot[:len(dr)],
                                  np.searchsorted(prob.pattern.rows.astype(np.int64) * prob.pattern.n
                                                  + prob.pattern.indices,
                                                  dr.astype(np.int64) * prob.pattern.n + dc))
