"""Crack-tip parameters from field arrays (mfjax.fracture.sif): interaction integral
(6.61–6.68) and domain J (6.50) on exact Williams fields around a rotated, translated tip,
T-stress and higher-order terms that must not change K, displacement extrapolation (6.42),
G = (K_I² + K_II²)/E', gradients vs central differences."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import geometry as g
from mfjax.fracture import sif
from mfjax.fracture import williams as w

E, NU = 3.0e10, 0.25
TIP = jnp.array([1.7, -0.4])
ANG = 2.2  # tip direction (rad)
DIR = jnp.array([np.cos(ANG), np.sin(ANG)])
R_IN, R_OUT = 0.05, 0.2


@functools.partial(jax.jit, static_argnames=("plane",))
def _fields(points, K_I, K_II, plane, T=0.0, a3=0.0, b3=0.0, E=E, nu=NU, tip=TIP, d=DIR):
    """Exact fields (global frame) of a Williams expansion about (tip, d): singular term,
    T-stress, the r^{3/2} terms and a rigid rotation."""
    xl = g.to_tip_frame(points, tip, d)
    f = w.near_tip_fields(xl, K_I, K_II, E, nu, plane)
    u, gr = f.u, f.grad_u
    for n, mode, a in [(2, 1, T / 4.0), (2, 2, 1e-5 * E), (3, 1, a3), (3, 2, b3)]:
        du, dg = w.series_term(xl, n, mode, a, E, nu, plane)
        u, gr = u + du, gr + dg
    eps = 0.5 * (gr + jnp.swapaxes(gr, -1, -2))
    sig = w.hooke(eps, E, nu, plane)
    return (w.rotate_vector_to_global(u, d), w.rotate_tensor_to_global(gr, d),
            w.rotate_tensor_to_global(sig, d))


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("domain", ["ring", "square"])
@pytest.mark.parametrize("K", [(1.3e6, -0.7e6), (0.0, 2.0e6), (1.0e6, 0.0)])
def test_interaction_integral_recovers_exact_K(plane, domain, K):
    K_I, K_II = K
    if domain == "ring":
        pts, wts = sif.ring_quadrature(TIP, DIR, R_IN, R_OUT)
        shape = "disc"
    else:
        pts, wts = sif.square_quadrature(TIP, DIR, R_IN, R_OUT)
        shape = "square"
    _, gr, sg = _fields(pts, K_I, K_II, plane)
    res = sif.interaction_integral(pts, wts, sg, gr, TIP, DIR, R_IN, R_OUT, E, NU, plane,
                                   q_shape=shape)
    scale = np.hypot(K_I, K_II)
    assert abs(res.K_I - K_I) < 1e-8 * scale and abs(res.K_II - K_II) < 1e-8 * scale
    G = sif.energy_release_rate(K_I, K_II, E, NU, plane)
    np.testing.assert_allclose(res.J, G, rtol=1e-8)
    # Voigt stress input gives the same
    sv = jnp.stack([sg[:, 0, 0], sg[:, 1, 1], sg[:, 0, 1]], -1)
    res2 = sif.interaction_integral(pts, wts, sv, gr, TIP, DIR, R_IN, R_OUT, E, NU, plane,
                                    q_shape=shape)
    np.testing.assert_allclose([res2.K_I, res2.K_II], [res.K_I, res.K_II], rtol=1e-14, atol=1e-6)


@pytest.mark.parametrize("profile", ["linear", "cubic", "quintic"])
def test_nonsingular_terms_do_not_change_K(profile):
    K_I, K_II = 1.1e6, 0.4e6
    pts, wts = sif.ring_quadrature(TIP, DIR, R_IN, R_OUT, n_r=3, n_theta=24, order=8)
    for plane in ("stress", "strain"):
        _, gr, sg = _fields(pts, K_I, K_II, plane, T=-3e6, a3=2e6, b3=-1e6)
        res = sif.interaction_integral(pts, wts, sg, gr, TIP, DIR, R_IN, R_OUT, E, NU, plane,
                                       q_profile=profile)
        assert abs(res.K_I - K_I) < 1e-8 * K_I and abs(res.K_II - K_II) < 1e-8 * K_I
        # J of the full field: the T-stress and r^{3/2} terms add nothing either
        np.testing.assert_allclose(res.J, sif.energy_release_rate(K_I, K_II, E, NU, plane),
                                   rtol=1e-8)


def test_domain_independence_and_wrong_tip_frame_is_detected():
    K_I, K_II = 0.9e6, 0.3e6
    out = []
    for r_in, r_out in [(0.01, 0.05), (0.05, 0.2), (0.0, 0.3)]:
        pts, wts = sif.ring_quadrature(TIP, DIR, r_in, r_out, n_r=4, order=8)
        _, gr, sg = _fields(pts, K_I, K_II, "strain", T=1e6)
        r = sif.interaction_integral(pts, wts, sg, gr, TIP, DIR, r_in, r_out, E, NU)
        out.append([r.K_I, r.K_II])
    np.testing.assert_allclose(out, [[K_I, K_II]] * 3, rtol=1e-8)
    # integrating about a tip frame rotated by 10°: K must come out wrong (test can fail)
    pts, wts = sif.ring_quadrature(TIP, DIR, R_IN, R_OUT)
    _, gr, sg = _fields(pts, K_I, K_II, "strain")
    d2 = jnp.array([np.cos(ANG + 0.17), np.sin(ANG + 0.17)])
    bad = sif.interaction_integral(pts, wts, sg, gr, TIP, d2, R_IN, R_OUT, E, NU)
    assert abs(bad.K_II - K_II) > 1e-2 * K_I


def test_gradients_vs_central_differences():
    pts, wts = sif.ring_quadrature(TIP, DIR, R_IN, R_OUT, n_theta=8, order=4)

    @jax.jit
    def K_of(amp):
        _, gr, sg = _fields(pts, amp[0], amp[1], "strain", T=amp[2])
        r = sif.interaction_integral(pts, wts, sg, gr, TIP, DIR, R_IN, R_OUT, E, NU)
        return jnp.stack([r.K_I, r.K_II, r.J])

    amp = jnp.array([1.2e6, -0.5e6, 2e6])
    Jac = jax.jit(jax.jacfwd(K_of))(amp)
    h = 1e2
    fd = jnp.stack([(K_of(amp + h * e) - K_of(amp - h * e)) / (2 * h) for e in jnp.eye(3)], -1)
    np.testing.assert_allclose(Jac, fd, rtol=1e-6, atol=1e-9 * float(jnp.abs(Jac).max()))
    np.testing.assert_allclose(Jac[:2, :2], np.eye(2), atol=1e-7)  # K is linear in K
    # reverse mode w.r.t. E, ν (aux fields and E') and the tip-frame angle φ (the rule
    # turns with the frame; K mixes with the misalignment), the fields held fixed

    @jax.jit
    def K_p(p):
        d = jnp.stack([jnp.cos(p[2]), jnp.sin(p[2])])
        pp, ww = sif.ring_quadrature(TIP, d, R_IN, R_OUT, n_theta=8, order=4)
        _, gf, sf = _fields(pp, 1.2e6, -0.5e6, "strain")
        r = sif.interaction_integral(pp, ww, sf, gf, TIP, d, R_IN, R_OUT, p[0], p[1])
        return r.K_I + 2.0 * r.K_II

    p = jnp.array([E, NU, ANG + 0.05])
    gk = jax.jit(jax.grad(K_p))(p)
    assert abs(float(gk[2])) > 1e5  # the misalignment matters
    for i, hh in enumerate([3e7, 1e-5, 1e-6]):
        e = jnp.eye(3)[i] * hh
        np.testing.assert_allclose(gk[i], (K_p(p + e) - K_p(p - e)) / (2 * hh), rtol=1e-6)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_displacement_extrapolation(plane):
    K_I, K_II = 1.4e6, -0.6e6
    r = jnp.linspace(0.01, 0.08, 6)
    up, lo = sif.face_points(TIP, DIR, r, 1e-12)
    uu, _, _ = _fields(up, K_I, K_II, plane, T=2e6, a3=3e6, b3=1e6)
    ul, _, _ = _fields(lo, K_I, K_II, plane, T=2e6, a3=3e6, b3=1e6)
    KI, KII = sif.displacement_extrapolation(r, uu, ul, DIR, E, NU, plane, order=1)
    np.testing.assert_allclose([KI, KII], [K_I, K_II], rtol=1e-8)
    # the default (quadratic in r) is exact with the r^{5/2} terms too; a linear fit is not
    def add5(pts, u):
        xl = g.to_tip_frame(pts, TIP, DIR)
        for mode, a in ((1, 4e7), (2, -2e7)):
            u = u + w.rotate_vector_to_global(w.series_term(xl, 5, mode, a, E, NU, plane)[0], DIR)
        return u

    r5 = sif.extrapolation_radii(0.005, 3.0)  # 0.03 … 0.12 m
    up5, lo5 = sif.face_points(TIP, DIR, r5, 1e-12)
    uu5 = add5(up5, _fields(up5, K_I, K_II, plane, T=2e6, a3=3e6, b3=1e6)[0])
    ul5 = add5(lo5, _fields(lo5, K_I, K_II, plane, T=2e6, a3=3e6, b3=1e6)[0])
    np.testing.assert_allclose(sif.displacement_extrapolation(r5, uu5, ul5, DIR, E, NU, plane),
                               [K_I, K_II], rtol=1e-8)
    KI1, KII1 = sif.displacement_extrapolation(r5, uu5, ul5, DIR, E, NU, plane, order=1)
    assert abs(KI1 - K_I) > 1e-3 * K_I and abs(KII1 - K_II) > 1e-3 * abs(K_II)
    with pytest.raises(ConfigError):
        sif.displacement_extrapolation(r5, uu5, ul5, DIR, E, NU, plane, order=4)
    with pytest.raises(ConfigError):
        sif.extrapolation_radii(0.005, near=3.0, far=2.0)
    # without extrapolation the r^{3/2} term biases the estimate
    KI0, _ = sif.displacement_extrapolation(r, uu, ul, DIR, E, NU, plane, order=0)
    assert abs(KI0 - K_I) > 1e-3 * K_I
    # pure leading term: even one point is exact
    uu1, _, _ = _fields(up[:1], K_I, K_II, plane)
    ul1, _, _ = _fields(lo[:1], K_I, K_II, plane)
    np.testing.assert_allclose(sif.displacement_extrapolation(r[:1], uu1, ul1, DIR, E, NU, plane),
                               [K_I, K_II], rtol=1e-8)


def test_quadrature_rules_and_q():
    for rule, area in [(sif.ring_quadrature, np.pi * (R_OUT ** 2 - R_IN ** 2)),
                       (sif.square_quadrature, 4 * (R_OUT ** 2 - R_IN ** 2))]:
        pts, wts = rule(TIP, DIR, R_IN, R_OUT)
        np.testing.assert_allclose(wts.sum(), area, rtol=1e-13)
        np.testing.assert_allclose((wts[:, None] * pts).sum(0) / wts.sum(), TIP, atol=1e-13)
        xl = g.to_tip_frame(pts, TIP, DIR)
        on_face = (np.abs(xl[:, 1]) < 1e-12) & (xl[:, 0] < 0)
        assert not np.any(on_face)
    # ∇q vs autodiff of q, both shapes and all profiles
    x = jnp.array([[0.1, 0.06], [-0.12, 0.07], [0.03, -0.15]])
    for shape in ("disc", "square"):
        for prof in ("linear", "cubic", "quintic"):
            q = functools.partial(sif.q_weight, r_in=R_IN, r_out=R_OUT, profile=prof,
                                  shape=shape)
            dq = jax.jit(lambda y: q(y)[1])(x)
            ad = jax.jit(jax.vmap(jax.grad(lambda y: q(y)[0])))(x)
            np.testing.assert_allclose(dq, ad, rtol=1e-12)
    with pytest.raises(ConfigError):
        sif.ring_quadrature(TIP, DIR, 0.2, 0.1)
    with pytest.raises(ConfigError):
        sif.q_weight(x, R_IN, R_OUT, "gaussian")


def test_works_under_jit_with_traced_tip():
    f = jax.jit(lambda t, d, KI: sif.interaction_integral(
        *sif.ring_quadrature(t, d, R_IN, R_OUT),
        *_fields(sif.ring_quadrature(t, d, R_IN, R_OUT)[0], KI, 0.0, "strain", tip=t, d=d)[2:0:-1],
        t, d, R_IN, R_OUT, E, NU).K_I)
    for a in (0.0, 1.0):
        d = jnp.array([np.cos(a), np.sin(a)])
        np.testing.assert_allclose(f(TIP + a, d, 1e6), 1e6, rtol=1e-8)


def test_displacement_extrapolation_gradient_vs_fd():
    r = jnp.linspace(0.01, 0.08, 5)
    up, lo = sif.face_points(TIP, DIR, r, 1e-12)

    @jax.jit
    def K(p):
        uu, _, _ = _fields(up, p[0], p[1], "strain", a3=3e6, E=p[2])
        ul, _, _ = _fields(lo, p[0], p[1], "strain", a3=3e6, E=p[2])
        return jnp.stack(sif.displacement_extrapolation(r, uu, ul, DIR, E, NU, "strain"))

    p = jnp.array([1.4e6, -0.6e6, 1.1 * E])
    jac = jax.jacfwd(K)(p)
    for i, hh in enumerate([1e2, 1e2, 1e7]):
        e = jnp.eye(3)[i] * hh
        np.testing.assert_allclose(jac[:, i], (K(p + e) - K(p - e)) / (2 * hh), rtol=1e-6,
                                   atol=1e-9 * float(jnp.abs(jac[:, i]).max()))
    # fields computed with E_true read with E: K scales by E/E_true
    np.testing.assert_allclose(K(p), p[:2] / 1.1, rtol=1e-8)


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("shape", ["circle", "square"])
def test_contour_J_equals_G_on_any_path(plane, shape):
    # singular term + T-stress + r^{3/2} terms + rigid rotation: only the singular term
    # carries J, on every path (Rice 1968); a missing W n_1 or a sign slip fails this
    K_I, K_II = 1.3e6, -0.7e6
    G = sif.energy_release_rate(K_I, K_II, E, NU, plane)
    for r in (0.03, 0.13):
        pts, nrm, wts = sif.contour_quadrature(TIP, DIR, r, shape)
        _, gr, sg = _fields(pts, K_I, K_II, plane, T=3e5, a3=4e6, b3=-2e6)
        J = sif.j_contour(pts, nrm, wts, sg, gr, TIP, DIR)
        np.testing.assert_allclose(J, G, rtol=1e-9)
    # the T-stress alone has J = 0 (no singularity enclosed)
    _, gr, sg = _fields(pts, 0.0, 0.0, plane, T=3e5, a3=4e6)
    assert abs(float(sif.j_contour(pts, nrm, wts, sg, gr, TIP, DIR))) < 1e-9 * float(G)


def test_contour_rule_geometry_and_errors():
    for shape, length in (("circle", 2 * np.pi * 0.2), ("square", 8 * 0.2)):
        xl, nl, w = sif.contour_quadrature_local(0.2, shape, n_panels=8)
        np.testing.assert_allclose(w.sum(), length, rtol=1e-12)  # path length
        np.testing.assert_allclose(np.linalg.norm(nl, axis=1), 1.0)
        # no point on the crack (x2 = 0 behind the tip)
        assert not np.any((np.abs(xl[:, 1]) < 1e-12) & (xl[:, 0] < 0))
    with pytest.raises(ConfigError):
        sif.contour_quadrature_local(0.2, "hexagon")
    with pytest.raises(ConfigError):
        sif.contour_quadrature_local(-1.0)


def test_contour_J_gradient_vs_fd():
    pts, nrm, wts = sif.contour_quadrature(TIP, DIR, 0.1, "circle")

    @jax.jit
    def J(p):
        _, gr, sg = _fields(pts, p[0], p[1], "strain", T=2e5, E=p[2])
        return sif.j_contour(pts, nrm, wts, sg, gr, TIP, DIR)

    p = jnp.array([1.4e6, -0.6e6, 1.1 * E])
    g = jax.grad(J)(p)
    for i, hh in enumerate([1e2, 1e2, 1e7]):
        e = jnp.eye(3)[i] * hh
        np.testing.assert_allclose(g[i], (J(p + e) - J(p - e)) / (2 * hh), rtol=1e-6)
