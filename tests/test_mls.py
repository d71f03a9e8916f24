"""MLS shape functions (mfjax.mls): completeness, γ-solve derivatives vs autodiff, singular
moment matrices, node insertion, distance hooks, gradients w.r.t. node positions."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError, SimulationError, Status
from mfjax.mls import (check_shape_data, exponents, insert_nodes, make_shape_functions,
                       repair_singular, shape_functions, support_neighbors, support_radii,
                       uniform_support_radius)
from mfjax.validation.references.smooth_field import grad_u as du, u

# One neighbour capacity and one point count for the 2-D cases below, so that tests share
# compiled programs (shape_functions caches per static configuration and input shapes).
K_PAD = 56
N_PTS = 42


def _grid(n=9, perturb=0.0, seed=0, dim=2):
    g = np.linspace(0.0, 1.0, n)
    if dim == 1:
        x = g[:, None]
    else:
        X, Y = np.meshgrid(g, g, indexing="ij")
        x = np.c_[X.ravel(), Y.ravel()]
    if perturb:
        h = 1.0 / (n - 1)
        x = x + np.random.default_rng(seed).uniform(-perturb * h, perturb * h, x.shape)
    return x


def _points(n=N_PTS, seed=1, dim=2, nodes=None, lo=0.0, hi=1.0):
    if nodes is None:
        return np.random.default_rng(seed).uniform(lo, hi, (n, dim))
    # include evaluation points exactly on nodes (r = 0 slots)
    p = np.random.default_rng(seed).uniform(lo, hi, (n - 2, dim))
    return np.vstack([p, nodes[[0, len(nodes) // 2 + 1]]])


@functools.partial(jax.jit, static_argnums=0)
def _monomials_jit(expo_t, x):
    return _monomials(np.asarray(expo_t), x)


def _monomials(expo, x):
    """p(x) [n, m] in global coordinates and its gradient [n, m, dim], Hessian [n, m, dim, dim]."""
    def p(y):  # python-int exponents -> integer_pow: y**0 = 1 with zero derivative at y = 0
        return jnp.stack([jnp.prod(jnp.stack([y[k] ** int(e[k]) for k in range(len(e))]))
                          for e in expo])

    x = jnp.asarray(x)
    return jax.vmap(p)(x), jax.vmap(jax.jacfwd(p))(x), jax.vmap(jax.hessian(p))(x)


@pytest.mark.parametrize("basis", ["linear", "quadratic", "cubic"])
@pytest.mark.parametrize("perturb", [0.0, 0.3], ids=["regular", "perturbed"])
def test_partition_of_unity_and_reproduction(basis, perturb):
    nodes = _grid(9, perturb)
    pts = _points(nodes=nodes)
    d = support_radii(nodes, basis=basis)
    idx = support_neighbors(pts, nodes, d, max_neighbors=K_PAD)
    sd = shape_functions(pts, nodes, d, idx, basis=basis, derivatives=2)
    assert np.all(np.asarray(sd.status) == 0)
    check_shape_data(sd, pts)
    np.testing.assert_allclose(sd.phi.sum(1), 1.0, atol=1e-12)
    np.testing.assert_allclose(sd.dphi.sum(1), 0.0, atol=1e-10)
    np.testing.assert_allclose(sd.d2phi.sum(1), 0.0, atol=1e-9)
    expo = exponents(basis, 2)
    et = tuple(map(tuple, expo))
    pI = _monomials_jit(et, np.vstack([nodes, np.zeros((1, 2))]))[0][np.asarray(idx)]  # [n,K,m]
    p, dp, d2p = _monomials_jit(et, pts)
    np.testing.assert_allclose(jnp.einsum("nk,nka->na", sd.phi, pI), p, atol=1e-10)
    np.testing.assert_allclose(jnp.einsum("nkd,nka->nad", sd.dphi, pI), dp, atol=1e-10)
    np.testing.assert_allclose(jnp.einsum("nkde,nka->nade", sd.d2phi, pI), d2p, atol=1e-9)
    # a polynomial one order higher is NOT reproduced (the test can fail)
    if basis != "cubic":
        q = lambda y: y[..., 0] ** (int(expo.sum(1).max()) + 1)  # noqa: E731
        qI = q(np.vstack([nodes, [[0, 0]]])[np.asarray(idx)])
        err = jnp.abs(jnp.sum(sd.phi * qI, 1) - q(pts))
        assert float(err.max()) > 1e-6


@pytest.mark.parametrize("basis", [pytest.param("linear", marks=pytest.mark.slow),
                                   pytest.param("quadratic", marks=pytest.mark.slow), "cubic"])
def test_reproduction_1d(basis):
    nodes = _grid(12, 0.3, dim=1)
    pts = _points(15, dim=1, nodes=nodes)
    d = support_radii(nodes, basis=basis)
    idx = support_neighbors(pts, nodes, d, max_neighbors=12)
    sd = shape_functions(pts, nodes, d, idx, basis=basis, derivatives=2)
    assert np.all(np.asarray(sd.status) == 0)
    order = exponents(basis, 1).shape[0] - 1
    xI = np.append(nodes[:, 0], 0.0)[np.asarray(idx)]
    x = pts[:, 0]
    for a in range(order + 1):
        np.testing.assert_allclose(np.sum(sd.phi * xI**a, 1), x**a, atol=1e-10)
        np.testing.assert_allclose(np.sum(sd.dphi[..., 0] * xI**a, 1),
                                   a * x ** max(a - 1, 0), atol=1e-10)
        np.testing.assert_allclose(np.sum(sd.d2phi[..., 0, 0] * xI**a, 1),
                                   a * (a - 1) * x ** max(a - 2, 0), atol=1e-9)


def test_gamma_solve_derivatives_equal_autodiff():
    """Φ_,x from (3.20–3.21) and Φ_,xx equal jax.jacfwd of Φ and of Φ_,x w.r.t. x."""
    nodes = _grid(9, 0.3)
    pts = _points(seed=3, nodes=nodes)
    d = support_radii(nodes, basis="quadratic")
    idx = jnp.asarray(support_neighbors(pts, nodes, d, max_neighbors=K_PAD))
    sd = shape_functions(pts, nodes, d, idx, basis="quadratic", derivatives=2)
    f1 = make_shape_functions("quadratic", "cubic_spline", derivatives=1)

    @jax.jit
    def jac_one(x, row):
        return jax.jacfwd(lambda y: (lambda s: (s.phi[0], s.dphi[0]))(
            f1(y[None], nodes, d, row[None])))(x)

    for i in (0, 5, 17, len(pts) - 2, len(pts) - 1):  # the last two sit on nodes
        jphi, jdphi = jac_one(jnp.asarray(pts[i]), idx[i])
        np.testing.assert_allclose(jphi, sd.dphi[i], atol=1e-10, rtol=1e-9)
        np.testing.assert_allclose(jdphi, sd.d2phi[i], atol=1e-8, rtol=1e-8)


def test_singular_collinear_and_too_few_nodes_flagged_and_raise():
    nodes = np.c_[np.linspace(0.0, 1.0, 11), np.zeros(11)]  # all on a line
    d = np.full(11, 0.25)
    pts = np.array([[0.5, 0.05], [0.31, 0.0], [0.77, -0.02]])
    idx = support_neighbors(pts, nodes, d, max_neighbors=K_PAD)
    sd = shape_functions(pts, nodes, d, idx, basis="linear")
    assert np.all(np.asarray(sd.status) & int(Status.SINGULAR_MOMENT))
    assert np.all(np.asarray(sd.rcond) < 1e-12)
    assert np.all(np.isfinite(sd.phi)) and np.all(sd.phi == 0.0)
    with pytest.raises(SimulationError, match=r"at \(0\.5, 0\.05\).*n_support = 5"):
        check_shape_data(sd, pts)
    # the rcond threshold alone flags a point whose factorisation succeeds
    nodes3 = _grid(6)
    d3 = support_radii(nodes3, basis="linear")
    idx3 = support_neighbors(pts, nodes3, d3, max_neighbors=K_PAD)
    ok = shape_functions(pts, nodes3, d3, idx3, basis="linear")
    assert np.all(np.asarray(ok.status) == 0)
    rc = np.asarray(ok.rcond)
    assert rc.min() < rc.max()
    strict = shape_functions(pts, nodes3, d3, idx3, basis="linear",
                             rcond_min=float(rc.min() + rc.max()) / 2)
    np.testing.assert_array_equal(np.asarray(strict.status) != 0, rc < (rc.min() + rc.max()) / 2)
    np.testing.assert_allclose(strict.rcond, rc, rtol=1e-12)
    failed = np.asarray(strict.status) != 0
    assert np.any(failed) and np.all(np.asarray(strict.phi)[failed] == 0)
    # too few supporting nodes for the quadratic basis (m = 6): on a grid of spacing 0.25
    # with d = 0.3 the centre point sees itself and its 4 edge neighbours only (diagonals 0.354)
    nodes2 = _grid(5)
    d2 = np.full(len(nodes2), 0.3)
    pt = np.array([[0.5, 0.5]])
    idx2 = support_neighbors(pt, nodes2, d2, max_neighbors=K_PAD)
    sd2 = shape_functions(pt, nodes2, d2, idx2, basis="quadratic")
    assert int(sd2.n_support[0]) == 5
    ns = int(sd2.n_support[0])
    assert ns < 6 and int(sd2.status[0]) & int(Status.SINGULAR_MOMENT)
    with pytest.raises(SimulationError, match=rf"n_support = {ns}"):
        check_shape_data(sd2, pt)


def test_singular_point_keeps_gradients_finite():
    """A failing point contributes zero, not NaN, to gradients w.r.t. node positions."""
    # a regular patch far above a line of nodes: the point near the line sees 5 collinear
    # nodes (enough nodes, but a rank-deficient A: the Cholesky path, not the count check),
    # the third point is outside every support
    line = np.c_[np.linspace(0.0, 1.0, 11), np.zeros(11)]
    patch = _grid(6) + np.array([0.0, 2.0])
    nodes = np.vstack([line, patch])
    d = np.concatenate([np.full(11, 0.25), support_radii(patch, basis="linear")])
    pts = np.array([[0.3, 2.4], [0.5, 0.05], [5.0, 5.0]])
    idx = jnp.asarray(support_neighbors(pts, nodes, d, max_neighbors=K_PAD))
    sd = shape_functions(pts, nodes, d, idx, basis="linear")
    assert int(sd.status[0]) == 0
    assert np.all(np.asarray(sd.status[1:]) & int(Status.SINGULAR_MOMENT))
    assert int(sd.n_support[1]) == 5 and int(sd.n_support[2]) == 0
    g = jax.jit(jax.grad(lambda xn: jnp.sum(
        shape_functions(pts, xn, d, idx, basis="linear").dphi ** 2)))(jnp.asarray(nodes))
    assert np.all(np.isfinite(g)) and np.any(g[11:] != 0.0)
    np.testing.assert_array_equal(g[:11], 0.0)  # the line feeds only the failed point


def test_node_insertion_repairs_singular_points():
    nodes = np.c_[np.linspace(0.0, 1.0, 11), np.zeros(11)]
    d = np.full(11, 0.25)
    pts = np.array([[0.5, 0.05], [0.2, 0.1], [0.8, 0.0]])
    for basis in ("linear",):
        sd0 = shape_functions(pts, nodes, d, support_neighbors(pts, nodes, d, max_neighbors=K_PAD),
                              basis=basis)
        assert np.all(np.asarray(sd0.status) != 0)
        x1, d1, n_added = insert_nodes(nodes, d, pts, sd0.status, basis=basis)
        assert n_added > 0 and len(x1) == len(nodes) + n_added
        np.testing.assert_array_equal(x1[:len(nodes)], nodes)  # existing indices stay valid
        x2, d2, sd, idx = repair_singular(pts, nodes, d, basis=basis, max_neighbors=K_PAD)
        check_shape_data(sd, pts)
        np.testing.assert_allclose(sd.phi.sum(1), 1.0, atol=1e-12)
        xI = np.vstack([x2, [[0, 0]]])[np.asarray(idx)]
        np.testing.assert_allclose(np.sum(sd.phi * xI[..., 1], 1), pts[:, 1], atol=1e-10)


# --- distance hooks -------------------------------------------------------------------------

def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def visibility(x, xI, crack):
    """Visibility criterion: r = ∞ if the segment x–x_I properly crosses the crack segment."""
    c0, c1 = crack[0], crack[1]
    crosses = ((_cross(x, xI, c0) * _cross(x, xI, c1) < 0)
               & (_cross(c0, c1, x) * _cross(c0, c1, xI) < 0))
    dx = x - xI
    r2 = jnp.sum(dx * dx)
    nz = r2 > 0
    r = jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 0.0)
    return jnp.where(crosses, jnp.inf, r)


def stretched(x, xI, a):
    """A smooth hook: r = (1 + a)|x − x_I|, equivalent to supports d_I/(1 + a)."""
    dx = x - xI
    r2 = jnp.sum(dx * dx)
    nz = r2 > 0
    return (1.0 + a) * jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 0.0)


def _blocked_np(pts, nodes, crack):
    def cr(o, a, b):
        return ((a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1])
                - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0]))
    P = pts[:, None, :]
    X = nodes[None, :, :]
    c0 = np.broadcast_to(crack[0], P.shape)
    c1 = np.broadcast_to(crack[1], P.shape)
    return (cr(P, X, c0) * cr(P, X, c1) < 0) & (cr(c0, c1, P) * cr(c0, c1, X) < 0)


def test_visibility_hook_equals_removing_blocked_nodes():
    nodes = _grid(11, 0.2, seed=4)
    crack = np.array([[0.5, 1.05], [0.5, 0.45]])  # vertical edge crack from the top
    rng = np.random.default_rng(7)
    pts = np.c_[rng.uniform(0.3, 0.7, N_PTS), rng.uniform(0.3, 0.95, N_PTS)]
    pts[-2:] = nodes[[49, 71]]  # two points on nodes next to the crack (r = 0 slots)
    d = support_radii(nodes, basis="quadratic", alpha=2.8)
    idx = support_neighbors(pts, nodes, d, max_neighbors=K_PAD)
    sd = shape_functions(pts, nodes, d, idx, basis="quadratic", derivatives=2,
                         distance_fn=visibility, distance_aux=jnp.asarray(crack))
    assert np.all(np.asarray(sd.status) == 0)
    # reference: Euclidean MLS with the blocked nodes removed from the neighbour lists
    N = len(nodes)
    blocked = _blocked_np(pts, nodes, crack)
    idx_ref = np.where(idx < N, idx, 0)
    keep = (idx < N) & ~blocked[np.arange(len(pts))[:, None], idx_ref]
    idx_f = np.where(keep, idx, N)
    assert (idx_f != idx).any()  # the crack does block nodes
    ref = shape_functions(pts, nodes, d, idx_f, basis="quadratic", derivatives=2)
    np.testing.assert_allclose(sd.phi, ref.phi, atol=1e-12)
    np.testing.assert_allclose(sd.dphi, ref.dphi, atol=1e-10)  # autodiff through the hook
    np.testing.assert_allclose(sd.d2phi, ref.d2phi, atol=1e-8)
    np.testing.assert_allclose(sd.phi.sum(1), 1.0, atol=1e-12)
    np.testing.assert_allclose(sd.dphi.sum(1), 0.0, atol=1e-10)
    # blocked slots carry zero shape function: Φ differs from the uncracked one
    free = shape_functions(pts, nodes, d, idx, basis="quadratic", derivatives=2)
    assert float(jnp.abs(free.phi - sd.phi).max()) > 1e-3
    assert np.all(np.asarray(sd.phi)[(idx < N) & ~keep] == 0.0)


def test_smooth_hook_gradient_wrt_aux():
    nodes = _grid(9, 0.2)
    pts = _points(seed=5)
    d = support_radii(nodes, basis="linear", alpha=3.0)
    idx = jnp.asarray(support_neighbors(pts, nodes, d, max_neighbors=K_PAD))
    f = make_shape_functions("linear", "cubic_spline", derivatives=1, distance_fn=stretched)
    a = 0.2
    sd = f(jnp.asarray(pts), nodes, d, idx, jnp.asarray(a))
    ref = shape_functions(pts, nodes, d / (1 + a), idx, basis="linear")
    np.testing.assert_allclose(sd.phi, ref.phi, atol=1e-12)
    np.testing.assert_allclose(sd.dphi, ref.dphi, atol=1e-10)

    @jax.jit
    def loss(a):
        s = f(jnp.asarray(pts), nodes, d, idx, a)
        return jnp.sum(s.phi**2) + jnp.sum(jnp.sin(s.dphi))

    eps = 1e-6
    fd = (loss(a + eps) - loss(a - eps)) / (2 * eps)
    np.testing.assert_allclose(jax.jit(jax.grad(loss))(jnp.asarray(a)), fd, rtol=1e-6)


def test_grad_wrt_node_positions_and_support_matches_fd():
    nodes = jnp.asarray(_grid(7, 0.25, seed=2))
    pts = jnp.asarray(_points(seed=6))
    d = jnp.asarray(support_radii(np.asarray(nodes), basis="quadratic"))
    idx = jnp.asarray(support_neighbors(pts, nodes, d, max_neighbors=K_PAD))
    f = make_shape_functions("quadratic", "cubic_spline", derivatives=1)
    c = jnp.asarray(np.random.default_rng(8).normal(size=(len(pts), K_PAD, 2)))

    @jax.jit
    def loss(xn, dn):
        s = f(pts, xn, dn, idx)
        return jnp.sum(s.phi**2) + jnp.sum(c * s.dphi) * 1e-2

    gx, gd = jax.jit(jax.grad(loss, argnums=(0, 1)))(nodes, d)
    eps = 1e-6
    rng = np.random.default_rng(9)
    for _ in range(6):
        i, k = int(rng.integers(len(nodes))), int(rng.integers(2))
        e = jnp.zeros_like(nodes).at[i, k].set(eps)
        fd = (loss(nodes + e, d) - loss(nodes - e, d)) / (2 * eps)
        np.testing.assert_allclose(gx[i, k], fd, rtol=1e-5, atol=1e-8)
        ed = jnp.zeros_like(d).at[i].set(eps)
        fdd = (loss(nodes, d + ed) - loss(nodes, d - ed)) / (2 * eps)
        np.testing.assert_allclose(gd[i], fdd, rtol=1e-5, atol=1e-8)
    assert float(jnp.abs(gx).max()) > 0


def test_support_radii_and_config_errors():
    nodes = _grid(11)
    d = support_radii(nodes, alpha=2.5, basis="quadratic")
    interior = np.all((nodes > 0.05) & (nodes < 0.95), axis=1)
    np.testing.assert_allclose(d[interior], 2.5 * 0.1, rtol=1e-12)
    assert np.all(d[~interior] >= 0.25 - 1e-12)
    assert uniform_support_radius(1.0, 121, 2, alpha=2.5) == pytest.approx(0.25, rel=1e-14)
    assert uniform_support_radius(2.0, 21, 1, alpha=2.0) == pytest.approx(0.2, rel=1e-14)
    with pytest.raises(ConfigError, match="alpha"):
        support_radii(nodes, alpha=5.0)
    with pytest.raises(ConfigError, match="basis"):
        support_radii(nodes, basis="quintic")
    with pytest.raises(ConfigError, match="max_neighbors"):
        support_neighbors(nodes[:3], nodes, d, max_neighbors=2)
    with pytest.raises(ConfigError, match="derivatives"):
        make_shape_functions(derivatives=3)
    with pytest.raises(ConfigError, match="basis"):
        make_shape_functions(basis="spline")


def test_basis_derivatives_interpolate_and_batching():
    from mfjax.mls import basis_gradient, basis_hessian, basis_values, interpolate

    # linear and quadratic exponent tables are prefixes of the cubic one: cubic covers all
    for dim in (1, 2):
        e = exponents("cubic", dim)
        eq = exponents("quadratic", dim)
        np.testing.assert_array_equal(eq, e[:len(eq)])
        xi = jnp.asarray(np.random.default_rng(dim).normal(size=(4, dim)))
        one = lambda y: basis_values(y, e)  # noqa: E731
        J, H = jax.jit(lambda z: (jax.vmap(jax.jacfwd(one))(z), jax.vmap(jax.hessian(one))(z)))(xi)
        np.testing.assert_allclose(basis_gradient(xi, e), J, atol=1e-14)
        np.testing.assert_allclose(basis_hessian(xi, e), H, atol=1e-13)
    assert exponents("cubic", 2).shape == (10, 2) and exponents("quadratic", 2).shape == (6, 2)

    nodes = _grid(9, 0.3)
    pts = _points(nodes=nodes)
    d = support_radii(nodes, basis="quadratic")
    idx = support_neighbors(pts, nodes, d, max_neighbors=K_PAD)
    sd = shape_functions(pts, nodes, d, idx, basis="quadratic", derivatives=2)
    u = np.c_[nodes[:, 0] ** 2, nodes[:, 0] * nodes[:, 1]]  # two quadratic fields [N, 2]
    U, dU, d2U = interpolate(sd, u)
    x, y = pts[:, 0], pts[:, 1]
    np.testing.assert_allclose(U, np.c_[x**2, x * y], atol=1e-10)
    np.testing.assert_allclose(dU[:, :, 0], np.c_[2 * x, 0 * x], atol=1e-10)
    np.testing.assert_allclose(dU[:, :, 1], np.c_[y, x], atol=1e-10)
    np.testing.assert_allclose(d2U[:, 0, 0, 0], 2.0, atol=1e-9)
    np.testing.assert_allclose(d2U[:, 0, 1, 1], 1.0, atol=1e-9)

    # batched evaluation (lax.map) equals the all-at-once vmap
    a = shape_functions(pts, nodes, d, idx, basis="linear")
    b = shape_functions(pts, nodes, d, idx, basis="linear", batch_size=16)
    np.testing.assert_allclose(b.phi, a.phi, atol=1e-14)
    np.testing.assert_allclose(b.dphi, a.dphi, atol=1e-12)
    np.testing.assert_array_equal(b.status, a.status)


def test_shape_input_errors():
    nodes = _grid(4)
    d = np.full(len(nodes), 0.5)
    with pytest.raises(ConfigError, match="nbr_idx shape"):
        shape_functions(nodes[:3], nodes, d, np.zeros((2, 4), dtype=np.int32), basis="linear")
    with pytest.raises(ConfigError, match="points/nodes shape"):
        shape_functions(nodes[:3, :1], nodes, d, np.zeros((3, 4), dtype=np.int32), basis="linear")


def _convergence(basis, levels, n_pts=300):
    """Max errors of the MLS approximation of a smooth field and its gradient vs h."""
    pts = np.random.default_rng(11).uniform(0.25, 0.75, (n_pts, 2))
    hs, e0, e1 = [], [], []
    for n in levels:
        nodes = _grid(n)
        d = support_radii(nodes, basis=basis)
        idx = support_neighbors(pts, nodes, d)
        sd = shape_functions(pts, nodes, d, idx, basis=basis)
        from mfjax.mls import interpolate
        U, dU, _ = interpolate(sd, u(nodes))
        hs.append(1.0 / (n - 1))
        e0.append(float(np.abs(np.asarray(U) - u(pts)).max()))
        e1.append(float(np.abs(np.asarray(dU) - du(pts)).max()))
    p0 = np.polyfit(np.log(hs), np.log(e0), 1)[0]
    p1 = np.polyfit(np.log(hs), np.log(e1), 1)[0]
    return hs, e0, e1, p0, p1


@pytest.mark.slow
@pytest.mark.parametrize("basis,order", [("linear", 1), ("quadratic", 2), ("cubic", 3)])
def test_convergence_order(basis, order):
    """Approximation error O(h^(p+1)), gradient error O(h^p) for a complete basis of order p."""
    _, _, _, p0, p1 = _convergence(basis, [17, 33, 65])  # h = 1/8 is pre-asymptotic
    assert p0 > order + 1 - 0.3
    assert p1 > order - 0.3


def test_neighbor_grid_query_gives_same_shape_functions():
    """Slices from mfjax.neighbors.query (cutoff = max support, a superset) give the same Φ."""
    neighbors = pytest.importorskip("mfjax.neighbors")
    if not hasattr(neighbors, "query"):
        pytest.skip("mfjax.neighbors.query not available")
    nodes = _grid(9, 0.3)
    pts = _points(seed=12)
    d = support_radii(nodes, basis="quadratic")
    cutoff = float(d.max()) * (1 + 1e-9)
    spec = neighbors.allocate(nodes, cutoff, lo=(-0.1, -0.1), hi=(1.1, 1.1), queries=pts)
    nl = neighbors.query(spec, jnp.asarray(nodes), jnp.asarray(pts))
    assert not bool(nl.overflow)
    a = shape_functions(pts, nodes, d, nl.idx, basis="quadratic")
    b = shape_functions(pts, nodes, d, support_neighbors(pts, nodes, d, max_neighbors=K_PAD),
                        basis="quadratic")

    def dense(sd):
        out = np.zeros((len(pts), len(nodes) + 1, 3))
        rows = np.arange(len(pts))[:, None]
        out[rows, np.asarray(sd.idx), 0] = np.asarray(sd.phi)
        out[rows, np.asarray(sd.idx), 1:] = np.asarray(sd.dphi)
        return out[:, :-1]

    assert np.all(np.asarray(a.status) == 0)
    np.testing.assert_allclose(dense(a), dense(b), atol=1e-12)


# ---- support lists: cell blocks (host) and the fixed-capacity grid (jit) vs brute force
def _brute_lists(points, nodes, d, active=None):
    r = np.linalg.norm(points[:, None, :] - nodes[None], axis=-1) < d[None]
    if active is not None:
        r &= active[None]
    return [np.nonzero(row)[0] for row in r]


def _check_lists(idx, ref, N):
    assert idx.shape[0] == len(ref)
    for row, want in zip(np.asarray(idx), ref):
        got = row[row < N]
        assert np.array_equal(got, want)  # exact, ascending
        assert np.all(row[len(got):] == N)


def test_block_supports_match_brute_force_on_perturbed_nodes():
    from mfjax.efg import domain_quadrature, grid_nodes, rectangle
    from mfjax.mls.support import block_supports

    ns = grid_nodes((0.0, 0.0), (4.0, 2.0), 9, 5, perturb=0.2, seed=3)
    d = support_radii(ns.x, None, "quadratic")
    q = domain_quadrature(rectangle((0.0, 0.0), (4.0, 2.0)), 0.5, 3)
    idx, ig = block_supports(q.x, ns.x, d, q.group)
    ref = _brute_lists(q.x, ns.x, d)
    _check_lists(idx, ref, ns.n)
    # group unions = unions of the members' lists
    for g in range(ig.shape[0]):
        want = np.unique(np.concatenate(ref[g * q.group:(g + 1) * q.group]))
        _check_lists(ig[g:g + 1], [want], ns.n)


def test_grid_support_query_with_node_capacity_and_overflow():
    from mfjax.mls.support import allocate_supports, support_lists, support_query

    rng = np.random.default_rng(0)
    x = rng.uniform(0, 3, (60, 2))
    d = rng.uniform(0.4, 0.9, 60)
    pts = rng.uniform(0, 3, (200, 2))
    # padded node capacity: 80 slots, 60 active; padding rows hold garbage positions
    xc = np.concatenate([x, rng.uniform(-50, 50, (20, 2))])
    dc = np.concatenate([d, np.full(20, 5.0)])
    act = np.arange(80) < 60
    spec = allocate_supports(x, d, pts)
    out = support_query(spec, pts, xc, dc, act)
    assert not bool(out.overflow)
    _check_lists(out.idx, _brute_lists(pts, xc, dc, act), 80)
    np.testing.assert_array_equal(np.asarray(out.count), [len(r) for r in _brute_lists(pts, x, d)])
    # "adding a tip node" within capacity: same shapes (same compiled query), it appears
    act2 = act.copy()
    act2[60] = True
    xc[60] = [1.5, 1.5]
    dc[60] = 0.5
    out2 = support_query(spec, pts, xc, dc, act2)
    assert not bool(out2.overflow)
    _check_lists(out2.idx, _brute_lists(pts, xc, dc, act2), 80)
    # a too-small capacity is flagged, never truncated silently ...
    import dataclasses
    tiny = dataclasses.replace(spec, max_neighbors=2)
    assert bool(support_query(tiny, pts, xc, dc, act).overflow)
    # ... a larger support than the grid's cutoff or a point outside the box too
    assert bool(support_query(spec, pts, xc, np.where(act, dc * 2, dc), act).overflow)
    assert bool(support_query(spec, np.array([[40.0, 0.0]]), xc, dc, act).overflow)
    # and the host driver re-allocates and returns the exact lists
    idx, spec2 = support_lists(pts, x, d, spec=tiny)
    assert spec2.max_neighbors > 2
    _check_lists(idx, _brute_lists(pts, x, d), 60)
    far = np.array([[40.0, 1.0]])
    idx, _ = support_lists(np.concatenate([pts, far]), x, d, spec=spec)
    _check_lists(idx, _brute_lists(np.concatenate([pts, far]), x, d), 60)


def test_block_supports_positions_equal_slot_positions():
    from mfjax.efg import domain_quadrature, grid_nodes, rectangle
    from mfjax.efg.assembly import slot_positions
    from mfjax.mls.support import block_supports

    ns = grid_nodes((0.0, 0.0), (4.0, 2.0), 9, 5, perturb=0.2, seed=4)
    d = support_radii(ns.x, None, "quadratic")
    q = domain_quadrature(rectangle((0.0, 0.0), (4.0, 2.0)), 0.5, 4)
    idx, ig, pos = block_supports(q.x, ns.x, d, q.group, positions=True)
    ref = slot_positions(idx, np.repeat(ig, q.group, axis=0)[:len(idx)], ns.n)
    np.testing.assert_array_equal(pos, ref)
