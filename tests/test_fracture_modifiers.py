"""Distance modifiers for the MLS hook (mfjax.fracture.modifiers): visibility, diffraction
(6.79, derivative 6.84 with the Student-t weight 6.81–6.82), transparency (6.80),
re-entrant corners; continuity, limits, and use inside mfjax.mls.shape_functions."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import geometry as g
from mfjax.fracture import modifiers as m
from mfjax.kernels.weights import StudentT
from mfjax.mls import interpolate, shape_functions, support_neighbors

TIP = np.array([0.5, 0.5])
# edge crack along y = 0.5 from the left edge of the unit square to the tip (0.5, 0.5)
CRACK = g.make_cracks([[[0.0, 0.5], TIP]], tips=[(False, True)], capacity=4)


def _grad_fd(f, x, h=1e-6):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in jnp.eye(2)])


def test_all_modifiers_are_euclidean_where_nothing_is_crossed_and_hashable():
    mods = [m.Visibility(), m.Diffraction(1.0), m.Diffraction(2.0),
            m.Transparency(s_bar=0.2, support=0.3)]
    for mod in mods:
        hash(mod)
        for x, xI in [([0.2, 0.7], [0.4, 0.9]), ([0.7, 0.2], [0.8, 0.9]), ([0.3, 0.3], [0.3, 0.3])]:
            r = mod(jnp.array(x), jnp.array(xI), CRACK)
            np.testing.assert_allclose(r, np.hypot(x[0] - xI[0], x[1] - xI[1]), atol=1e-15)


def test_visibility_blocks_pairs_across_the_faces():
    v = m.Visibility()
    assert np.isinf(float(v(jnp.array([0.3, 0.45]), jnp.array([0.3, 0.55]), CRACK)))
    # ahead of the tip the line passes: visible
    assert np.isclose(float(v(jnp.array([0.6, 0.45]), jnp.array([0.6, 0.55]), CRACK)), 0.1)


def test_diffraction_formula_and_hand_derivative_6_84():
    x_I = jnp.array([0.3, 0.4])
    for lam in (1.0, 2.0, 3.5):
        d = m.Diffraction(lam)
        for x in ([0.2, 0.62], [0.45, 0.8], [0.1, 0.51]):
            x = jnp.array(x)
            s0 = np.linalg.norm(x - x_I)
            s1 = np.linalg.norm(x_I - TIP)
            s2 = np.linalg.norm(x - TIP)
            np.testing.assert_allclose(d(x, x_I, CRACK), ((s1 + s2) / s0) ** lam * s0,
                                       rtol=1e-14)
            ad = jax.grad(d)(x, x_I, CRACK)
            np.testing.assert_allclose(ad, m.diffraction_gradient(x, x_I, jnp.array(TIP), lam),
                                       rtol=1e-12)
            np.testing.assert_allclose(ad, _grad_fd(lambda y: d(y, x_I, CRACK), x), rtol=1e-7)


def test_student_t_weight_derivative_through_diffraction_6_82():
    beta, dm, lam = 3.0, 1.0, 2.0
    wt = StudentT(beta=beta)
    d = m.Diffraction(lam)
    x_I = jnp.array([0.35, 0.4])
    x = jnp.array([0.3, 0.6])

    def w_of(y):
        return wt.value(d(y, x_I, CRACK) / dm)

    z = float(d(x, x_I, CRACK))
    assert z < dm
    zi = m.diffraction_gradient(x, x_I, jnp.array(TIP), lam)  # (6.84)
    e = (1 + beta) / 2
    hand = (-e * (1 + beta ** 2 * z ** 2 / dm ** 2) ** (-(3 + beta) / 2) * 2 * beta ** 2 * z
            / dm ** 2 * zi / (1 - (1 + beta ** 2) ** (-e)))  # (6.82)
    np.testing.assert_allclose(jax.grad(w_of)(x), hand, rtol=1e-12)


def _sweep(mod, eps):
    """Modified distance for x just on either side of the ray from x_I through the tip."""
    x_I = jnp.array([0.3, 0.35])
    ray = (TIP - np.asarray(x_I)) / np.linalg.norm(TIP - np.asarray(x_I))
    nrm = np.array([-ray[1], ray[0]])  # +nrm: towards the crack (crossing side)
    base = TIP + 0.15 * ray
    return [float(mod(jnp.asarray(base + s * eps * nrm), x_I, CRACK)) for s in (1.0, -1.0)]


def test_continuity_across_the_shadow_boundary():
    for mod in (m.Diffraction(1.0), m.Diffraction(2.0), m.Transparency(0.2, 0.4)):
        jumps = [abs(np.subtract(*_sweep(mod, e))) for e in (1e-3, 1e-5, 1e-7)]
        assert jumps[2] < 1e-6 and jumps[1] < jumps[0]  # O(ε) → continuous
        a, b = _sweep(mod, 1e-9)
        assert np.isfinite(a) and abs(a - b) < 1e-8
    a, b = _sweep(m.Visibility(), 1e-9)  # visibility: the known discontinuity
    assert np.isinf(a) and np.isfinite(b)


def test_diffraction_tends_to_visibility_as_lambda_grows():
    x_I, x = jnp.array([0.3, 0.4]), jnp.array([0.3, 0.6])
    rs = [float(m.Diffraction(lam)(x, x_I, CRACK)) for lam in (1, 2, 4, 8, 16, 32)]
    assert all(b > a for a, b in zip(rs, rs[1:]))
    assert rs[-1] > 1e3  # far beyond any support: the node is hidden, as with visibility
    with pytest.raises(ConfigError):
        m.Diffraction(0.0)


def test_transparency_formula_limits_and_derivative():
    s_bar, dsup, kappa = 0.2, 0.3, 2.0
    t = m.Transparency(s_bar, dsup, kappa)
    x_I = jnp.array([0.4, 0.3])
    x = jnp.array([0.4, 0.7])  # crosses at (0.4, 0.5): s_c = 0.1
    np.testing.assert_allclose(t(x, x_I, CRACK), 0.4 + dsup * (0.1 / s_bar) ** kappa, rtol=1e-14)
    x_I2, x2 = jnp.array([0.3, 0.3]), jnp.array([0.3, 0.7])  # s_c = s̄: fully opaque
    np.testing.assert_allclose(t(x2, x_I2, CRACK), 0.4 + dsup, rtol=1e-14)
    # hand derivative: s_c along the crack from the tip, crossing of the line x_I–x with y = ½
    def hand(x, x_I):
        d = x - x_I
        tc = (0.5 - x_I[1]) / d[1]
        xc = x_I[0] + tc * d[0]
        sc = TIP[0] - xc
        dtc = np.array([0.0, -(0.5 - x_I[1]) / d[1] ** 2])
        dxc = tc * np.array([1.0, 0.0]) + d[0] * dtc
        return d / np.linalg.norm(d) + dsup * kappa * sc ** (kappa - 1) / s_bar ** kappa * (-dxc)
    for xx in ([0.35, 0.65], [0.45, 0.8]):
        xx = jnp.array(xx)
        np.testing.assert_allclose(jax.grad(t)(xx, x_I, CRACK),
                                   hand(np.asarray(xx), np.asarray(x_I)), rtol=1e-12)
    with pytest.raises(ConfigError):
        m.Transparency(0.0, 0.3)


def test_gradient_with_respect_to_the_crack_tip():
    x_I, x = jnp.array([0.3, 0.4]), jnp.array([0.35, 0.62])
    for mod in (m.Diffraction(2.0), m.Transparency(0.3, 0.4)):
        def f(tip):
            c = g.Cracks(CRACK.vertices.at[0, 1].set(tip).at[0, 2:].set(tip), CRACK.n_vertices,
                         CRACK.is_tip)
            return mod(x, x_I, c)
        tip = jnp.asarray(TIP)
        np.testing.assert_allclose(jax.grad(f)(tip), _grad_fd(f, tip), rtol=1e-7)


def test_two_tips_and_two_cracks():
    cr = g.make_cracks([[[0.3, 0.5], [0.7, 0.5]], [[0.5, 0.2], [0.5, 0.3]]],
                       tips=[(True, True), (True, True)])
    d = m.Diffraction(1.0)
    x_I, x = jnp.array([0.35, 0.45]), jnp.array([0.35, 0.6])  # nearest tip: (0.3, 0.5)
    s1, s2 = np.hypot(0.05, 0.05), np.hypot(0.05, 0.1)
    np.testing.assert_allclose(d(x, x_I, cr), s1 + s2, rtol=1e-14)
    # crossing both cracks (y = 0.5 at x = 0.52, x = 0.5 at y = 0.25): the larger of the two
    # cracks' diffracted distances, each around its shorter-path tip
    x_I, x = np.array([0.49, 0.125]), np.array([0.53, 0.625])
    assert np.all(np.asarray(g.crack_crossings(cr, jnp.asarray(x), jnp.asarray(x_I))[0]
                             .any(axis=1)))
    tips = np.asarray(g.tip_positions(cr))
    path = [min(np.linalg.norm(x_I - t) + np.linalg.norm(x - t) for t in tips[c]) for c in (0, 1)]
    np.testing.assert_allclose(d(jnp.asarray(x), jnp.asarray(x_I), cr), max(path), rtol=1e-14)


def test_reentrant_corner_diffraction_and_combined():
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    corners = g.reentrant_corners(L)
    d = m.Diffraction(1.0)
    x_I, x = jnp.array([1.3, 0.9]), jnp.array([0.9, 1.3])  # line cuts the notch
    np.testing.assert_allclose(d(x, x_I, corners), 2 * np.hypot(0.3, 0.1), rtol=1e-14)
    x_I, x = jnp.array([0.9, 0.5]), jnp.array([0.5, 0.9])  # inside the body: Euclidean
    np.testing.assert_allclose(d(x, x_I, corners), np.hypot(0.4, 0.4), rtol=1e-14)
    # cracks + corners together
    crack = g.make_cracks([[[0.0, 0.5], [0.5, 0.5]]], tips=[(False, True)])
    comb = m.Combined((m.Visibility(), m.Diffraction(1.0)))
    hash(comb)
    aux = (crack, corners)
    assert np.isinf(float(comb(jnp.array([0.2, 0.4]), jnp.array([0.2, 0.6]), aux)))
    np.testing.assert_allclose(comb(jnp.array([1.3, 0.9]), jnp.array([0.9, 1.3]), aux),
                               2 * np.hypot(0.3, 0.1), rtol=1e-14)


# -- the hook inside the MLS shape functions --------------------------------------------

def _mls_setup():
    gx = np.linspace(0.0, 1.0, 11)
    gy = np.linspace(0.0, 1.0, 11) + 0.03  # no node on the crack line y = 0.5
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    nodes = np.c_[X.ravel(), Y.ravel()]
    support = np.full(len(nodes), 0.25)
    pts = np.array([[0.2, 0.49], [0.2, 0.51], [0.45, 0.47], [0.45, 0.53], [0.56, 0.5],
                    [0.52, 0.56], [0.3, 0.8]])
    return nodes, support, pts, support_neighbors(pts, nodes, support)


@pytest.mark.parametrize("mod,nd", [(m.Visibility(), 1), (m.Diffraction(2.0), 2),
                                    (m.Transparency(0.15, 0.25), 2)])
def test_shape_functions_with_crack_hook_complete_and_cut(mod, nd):
    nodes, support, pts, nbr = _mls_setup()
    sd = shape_functions(pts, nodes, support, nbr, basis="linear", derivatives=nd,
                         distance_fn=mod, distance_aux=CRACK)
    assert np.all(np.asarray(sd.status) == 0)
    for a in (sd.phi, sd.dphi) + ((sd.d2phi,) if nd == 2 else ()):
        assert np.all(np.isfinite(np.asarray(a)))
    # linear completeness holds for any weights: Σ Φ = 1, Σ Φ x_I = x, ∇ and ∇∇ consistent
    lin = np.c_[np.ones(len(nodes)), nodes, 2.0 * nodes[:, 0] - 3.0 * nodes[:, 1]]
    u, du, d2u = interpolate(sd, jnp.asarray(lin))
    np.testing.assert_allclose(u, np.c_[np.ones(len(pts)), pts, 2 * pts[:, 0] - 3 * pts[:, 1]],
                               atol=1e-12)
    np.testing.assert_allclose(du[:, :, 3], np.tile([2.0, -3.0], (len(pts), 1)), atol=1e-10)
    if nd == 2:
        np.testing.assert_allclose(d2u, 0.0, atol=1e-7)
    idx, phi = np.asarray(sd.idx), np.asarray(sd.phi)
    # point just below the crack, far from the tip: no weight from nodes above it
    above = (nodes[np.minimum(idx[0], len(nodes) - 1), 1] > 0.5) & (idx[0] < len(nodes))
    assert np.all(phi[0][above] == 0.0)
    assert np.any(phi[1][above] != 0.0)


def test_shape_function_derivatives_through_hook_match_fd():
    nodes, support, _, _ = _mls_setup()
    mod = m.Diffraction(2.0)
    x0 = np.array([[0.47, 0.54]])

    nbr = support_neighbors(x0, nodes, support * 1.2)  # a superset, fixed for the FD points

    def phi_at(x):
        return shape_functions(x, nodes, support, nbr, basis="linear", derivatives=1,
                               distance_fn=mod, distance_aux=CRACK)
    sd = phi_at(x0)
    h = 1e-6
    for k in range(2):
        e = np.zeros((1, 2))
        e[0, k] = h
        fd = (np.asarray(phi_at(x0 + e).phi) - np.asarray(phi_at(x0 - e).phi)) / (2 * h)
        np.testing.assert_allclose(np.asarray(sd.dphi)[0, :, k], fd[0], atol=1e-6)


def test_growing_crack_does_not_recompile_the_shape_functions():
    from mfjax.mls import make_shape_functions
    nodes, support, pts, nbr = _mls_setup()
    f = make_shape_functions("linear", "cubic_spline", 1, m.Diffraction(2.0))
    crack = g.make_cracks([[[0.0, 0.5], [0.3, 0.5]]], tips=[(False, True)], capacity=6)
    phis = []
    for k in range(3):
        phis.append(np.asarray(f(jnp.asarray(pts), jnp.asarray(nodes), jnp.asarray(support),
                                 jnp.asarray(nbr), crack).phi))
        crack, ovf = g.append_tip(crack, 0, 1, jnp.array([0.4 + 0.1 * k, 0.5 + 0.01 * k]))
        assert not bool(ovf)
    assert f._cache_size() == 1
    assert np.abs(phis[0] - phis[2]).max() > 1e-3  # the approximation did change


def test_gradients_finite_at_coincident_points():
    mods = [m.Visibility(), m.Diffraction(2.0), m.Transparency(0.2, 0.3),
            m.Combined((m.Visibility(), m.Diffraction(1.0)))]
    tip = jnp.asarray(TIP)
    cases = [(jnp.array([0.3, 0.6]), jnp.array([0.3, 0.6])),  # x = x_I
             (tip, jnp.array([0.3, 0.4])),  # x at the tip
             (jnp.array([0.3, 0.6]), tip)]  # node at the tip
    for mod in mods:
        aux = (CRACK, CRACK) if isinstance(mod, m.Combined) else CRACK
        def of_vertices(V, x, xI):
            c = g.Cracks(V, CRACK.n_vertices, CRACK.is_tip)
            return mod(x, xI, (c, c) if isinstance(mod, m.Combined) else c)
        fns = jax.jit(lambda x, xI: (jax.grad(mod, argnums=(0, 1))(x, xI, aux),
                                     jax.hessian(mod)(x, xI, aux),
                                     jax.grad(of_vertices)(CRACK.vertices, x, xI)))
        for x, xI in cases:
            for a in fns(x, xI):
                assert all(np.all(np.isfinite(np.asarray(v))) for v in jax.tree_util.tree_leaves(a))
