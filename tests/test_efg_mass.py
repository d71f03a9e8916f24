"""The EFG consistent mass (3.47) on the stiffness's pair assembly (mfjax.efg.mass).

Reference: ``M = Φᵀ diag(ρ w) Φ`` with the sparse Φ [nq, N] of the problem's domain Gauss
points on their support lists (|x − x_I| < (1 + margin) d_I, the rule of the problem;
``mfjax.mls.support.support_neighbors``), evaluated here in one MLS call and multiplied by
SciPy — an assembly independent of the block GEMMs, pair map and mirror it checks. The
cracked plate exercises the visibility hook (aux) and the quadrature refined near a tip.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse as sp

import mfjax  # noqa: F401  (float64)
from mfjax.efg import mass as ms
from mfjax.errors import ConfigError

RHO = 2400.0


def _reference(prob, rho_q):
    from mfjax.mls.support import support_neighbors

    x = np.asarray(prob.quad.x)
    idx = support_neighbors(x, prob.nodes, np.asarray(prob.support) * (1 + prob.nbr_margin))
    phi = np.asarray(jax.jit(lambda *a: prob.shape_fn(*a, prob.aux).phi)(
        x, np.asarray(prob.nodes), np.asarray(prob.support), idx))
    N = prob.n_nodes
    q, k = np.nonzero(idx < N)
    Phi = sp.csr_matrix((phi[q, k], (q, idx[q, k])), shape=(len(x), N))
    return (Phi.T @ sp.diags(rho_q * np.asarray(prob.quad.w)) @ Phi).toarray()


def _scalar_block(M):
    """The [N, N] scalar mass of an interleaved [2N, 2N] matrix, after checking M ⊗ I₂."""
    M = np.asarray(M.todense() if hasattr(M, "todense") else M)
    np.testing.assert_array_equal(M[0::2, 1::2], 0.0)
    np.testing.assert_array_equal(M[0::2, 0::2], M[1::2, 1::2])
    return M[0::2, 0::2]


@pytest.fixture(scope="module")
def beam():
    from mfjax.validation.cases import cantilever_vibration as cv

    prob, _ = cv.beam_problem(11, 3, "quadratic", with_load=False)
    return prob, ms.efg_mass_structure(prob)


@pytest.fixture(scope="module")
def cracked():
    from mfjax.efg import rectangle
    from mfjax.fracture import make_cracks
    from mfjax.fracture.model import cracked_problem

    cracks = make_cracks([[[-0.01, 0.0], [0.5, 0.0]]], tips=[(False, True)])
    prob, _, _ = cracked_problem(rectangle((0.0, -0.5), (1.0, 0.5)), cracks, 0.2)
    return prob, ms.efg_mass_structure(prob)


@pytest.mark.parametrize("case", ["beam", "cracked"])
def test_consistent_mass_matches_the_sparse_phi_product(case, request):
    prob, st = request.getfixturevalue(case)
    x = np.asarray(prob.quad.x)
    # a per-point density on the beam, the scalar one on the cracked plate (one compile each)
    rho_q = RHO * (1.0 + 0.3 * np.sin(3.0 * x[:, 0]) * np.cos(2.0 * x[:, 1]))
    for rho, rq in ([(jnp.asarray(rho_q), rho_q)] if case == "beam" else
                    [(RHO, np.full(len(x), RHO))]):
        ref = _reference(prob, rq)
        tol = 1e-13 * np.abs(ref).max()
        Ms = _scalar_block(ms.efg_mass(prob, st, rho))
        np.testing.assert_allclose(Ms, ref, rtol=0, atol=tol)
        # the row sums (lumped) and the dense variant are the same matrix
        Ml = np.asarray(ms.efg_mass(prob, st, rho, lumped=True))
        np.testing.assert_allclose(Ml, np.repeat(ref.sum(1), 2), rtol=0, atol=tol)
        np.testing.assert_allclose(_scalar_block(ms.dense_consistent_mass(prob, st, rho)),
                                   ref, rtol=0, atol=tol)
    # the structure is the problem's own: only the dof pattern of its pairs is new
    assert st.domain is prob.domain
    assert st.pattern.csr.nnz == 2 * len(prob.pairs.pairs)


def test_margin_override_gives_the_same_matrix(cracked):
    prob, st = cracked
    M = _scalar_block(ms.efg_mass(prob, st, RHO))
    tol = 1e-13 * np.abs(M).max()
    # a lists-only structure (no pair pattern) is refused with the field named
    with pytest.raises(ConfigError, match="structure"):
        ms.efg_mass(prob, ms.EFGMassStructure(st.idx, None), RHO)
    # a wider list margin adds structural zeros only
    st2 = ms.efg_mass_structure(prob, nbr_margin=0.2)
    assert st2.domain is not prob.domain and len(st2.pattern.pairs) > len(st.pattern.pairs)
    np.testing.assert_allclose(_scalar_block(ms.efg_mass(prob, st2, RHO)), M, rtol=0, atol=tol)
    with pytest.raises(ConfigError, match="nbr_margin"):
        ms.efg_mass_structure(prob, nbr_margin=0.7)
    with pytest.raises(ConfigError, match="rho"):
        ms.efg_mass(prob, st, jnp.ones(3))


def test_grad_of_bcoo_mass_with_traced_arrays_vs_central_fd(beam):
    """vᵀ M(ρ, x + s ΔX) v through the BCOO efg_mass with its arrays as a traced argument
    (per-point ρ = ρ0 (1 + c x)): d/dρ0, d/dc, d/ds (node shift: through Φ), AD vs FD."""
    prob, st = beam
    arrays = ms.efg_mass_arrays(prob, st)
    x0 = jnp.asarray(prob.nodes)
    xq = jnp.asarray(prob.quad.x[:, 0])
    rng = np.random.default_rng(3)
    dX = jnp.asarray(rng.uniform(-1, 1, x0.shape)) * 0.02
    v = jnp.asarray(rng.standard_normal(2 * prob.n_nodes))

    def ke(p, a):
        rho0, c, s = p
        M = ms.efg_mass(prob, st, rho0 * (1.0 + c * xq), nodes=x0 + s * dX, arrays=a)
        return v @ (M @ v)

    vg = jax.jit(jax.value_and_grad(ke))
    p0 = jnp.array([RHO, 0.05, 0.0])
    _, g = vg(p0, arrays)
    for k, eps in ((0, 1.0), (1, 1e-4), (2, 1e-4)):
        e = jnp.zeros(3).at[k].set(eps)
        fd = (vg(p0 + e, arrays)[0] - vg(p0 - e, arrays)[0]) / (2 * eps)
        np.testing.assert_allclose(float(g[k]), float(fd), rtol=1e-6)
