"""The body-force / inertia term of the interaction integral (``sif.interaction_integral(...,
body_force=f)``, f = b − ρü): −∫_A f_i u^aux_i,1 q dA (Moran & Shih 1987; Réthoré, Gravouil
& Combescure 2005), checked on exact fields.

Reference: Westergaard's complete centre-crack field (exact K_I = σ√(πa), K_II = τ√(πa);
Tada, Paris & Irwin) plus a smooth field u_s = y'² g(x') (crack frame) whose stress vanishes
on the crack line (traction-free faces) and is not in equilibrium: it carries the force
density f = −div σ_s, which is then the body force (or −ρü) of the combined field. A
regular field adds nothing to K or J, so the domain forms with the term must return the
exact K and J = (K_I² + K_II²)/E' for every disc; without it they drift with the radius.
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import geometry as g
from mfjax.fracture import sif
from mfjax.fracture import williams as w

from test_fracture_tips import A, E, NU, SIG, TAU, _westergaard

CENTER, ANGLE = np.array([0.3, -0.2]), 0.6
C1, C2, L = 2.0e-4, -1.5e-4, 0.7  # smooth-field amplitudes [1/m] and length [m]


def _smooth(plane):
    """(u_s(x) in the global frame, σ_s, f = −div σ_s) of u_s' = y'² (C1 (1 + x'/L),
    C2 (1 − x'/L)) in the crack frame (rotated by ANGLE about CENTER)."""
    d = jnp.array([np.cos(ANGLE), np.sin(ANGLE)])
    R = g.tip_frame(d)

    def u(x):
        xl = R @ (x - jnp.asarray(CENTER))
        ul = xl[1] ** 2 * jnp.stack([C1 * (1 + xl[0] / L), C2 * (1 - xl[0] / L)])
        return R.T @ ul

    def stress(x):
        gr = jax.jacfwd(u)(x)
        return w.hooke(0.5 * (gr + gr.T), E, NU, plane)

    def force(x):  # f_i = −σ_ij,j
        return -jnp.trace(jax.jacfwd(stress)(x), axis1=1, axis2=2)

    return u, stress, force


def _combined(plane):
    west = _westergaard(plane, CENTER, ANGLE)  # traced inside the jitted fields below
    u_s, s_s, f_s = _smooth(plane)

    def fields(p, with_force=True):
        s, gu = west(p)
        s = s + jax.vmap(s_s)(p)
        gu = gu + jax.vmap(jax.jacfwd(u_s))(p)
        return (s, gu, jax.vmap(f_s)(p)) if with_force else (s, gu)
    # jitted: op by op, Westergaard's complex vmap(jacfwd) costs ~40 s of tiny compiles
    return jax.jit(fields, static_argnames="with_force")


def test_smooth_field_is_a_traction_free_body_force_field():
    u_s, s_s, f_s = _smooth("strain")
    d = np.array([np.cos(ANGLE), np.sin(ANGLE)])
    n = np.array([-d[1], d[0]])
    for t in (-0.4, 0.1, 0.45):  # points on the crack line
        x = jnp.asarray(CENTER + t * d)
        np.testing.assert_allclose(np.asarray(s_s(x)) @ n, 0.0, atol=1e-6)
    f = np.asarray(f_s(jnp.asarray(CENTER + 0.2 * d + 0.1 * n)))
    assert np.linalg.norm(f) > 1e5  # a sizeable body force [N/m³]


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_term_restores_path_independence(plane):
    fields = _combined(plane)
    cracks = g.make_cracks([[CENTER - A * np.array([np.cos(ANGLE), np.sin(ANGLE)]),
                             CENTER + A * np.array([np.cos(ANGLE), np.sin(ANGLE)])]])
    K0 = np.sqrt(np.pi * A)
    J0 = float(sif.energy_release_rate(SIG * K0, TAU * K0, E, NU, plane))
    err_without = []
    for r in (0.1, 0.2, 0.35):
        res = sif.tip_parameters(fields, cracks, 0.0, r, E, NU, plane, n_r=6, order=8)
        # what is left is the Gauss rule on the r^{1/2} integrand of the first radial panel
        # (1e-6..3e-5 here, falling with n_r); the static form is off by 0.2..65 %
        np.testing.assert_allclose(res.K_I[0], [SIG * K0] * 2, rtol=3e-5)
        np.testing.assert_allclose(res.K_II[0], [TAU * K0] * 2, rtol=3e-5)
        np.testing.assert_allclose(res.J[0], [J0] * 2, rtol=6e-5)
        st = sif.tip_parameters(lambda p: fields(p, False), cracks, 0.0, r, E, NU, plane,
                                n_r=6, order=8)
        err_without.append(float(np.max(np.abs(np.asarray(st.K_I[0]) / (SIG * K0) - 1))))
    # the static form misses the term: off by 8.8 % at r = 0.35 (measured), growing with r
    assert err_without[-1] > 0.05, err_without
    assert err_without[0] < err_without[1] < err_without[2], err_without


def test_default_is_the_static_form():
    """No body force: the same program as before the term existed (same values, bitwise)."""
    fields = _combined("strain")
    pts, wq = sif.ring_quadrature(jnp.asarray(CENTER), jnp.array([np.cos(ANGLE),
                                                                  np.sin(ANGLE)]), 0.0, 0.2)
    s, gu, f = fields(pts)
    args = (pts, wq, s, gu, jnp.asarray(CENTER) + A * jnp.array([np.cos(ANGLE),
                                                                 np.sin(ANGLE)]),
            jnp.array([np.cos(ANGLE), np.sin(ANGLE)]), 0.0, 0.2, E, NU)
    a = sif.interaction_integral(*args)
    b = sif.interaction_integral(*args, body_force=None)
    z = sif.interaction_integral(*args, body_force=jnp.zeros_like(pts))
    for x, y in zip(a, b):
        assert float(x) == float(y)
    np.testing.assert_allclose(np.asarray(z), np.asarray(a), rtol=1e-13)
    with pytest.raises(ConfigError, match="r_in"):
        sif.interaction_integral(pts, wq, s, gu, args[4], args[5], 0.05, 0.2, E, NU,
                                 body_force=f)


def test_body_force_term_gradient_vs_fd():
    """d K_I / d(body-force scale) and d K_I / dν through the term: autodiff vs central FD."""
    fields = _combined("strain")
    d = jnp.array([np.cos(ANGLE), np.sin(ANGLE)])
    tip = jnp.asarray(CENTER) + A * d
    pts, wq = sif.ring_quadrature(tip, d, 0.0, 0.25, n_r=4, order=6)
    s, gu, f = fields(pts)

    @jax.jit  # one compiled K and one gradient program (op by op: ~40 s of dispatch)
    def K(scale, nu):
        return sif.interaction_integral(pts, wq, s, gu, tip, d, 0.0, 0.25, E, nu,
                                        body_force=scale * f).K_I

    dK = jax.jit(jax.grad(K, argnums=(0, 1)))
    for i, x0 in enumerate(((1.3, NU), (0.7, 0.27))):
        gd = dK(*x0)
        hs, hn = 1e-5, 1e-6
        fd_s = (K(x0[0] + hs, x0[1]) - K(x0[0] - hs, x0[1])) / (2 * hs)
        fd_n = (K(x0[0], x0[1] + hn) - K(x0[0], x0[1] - hn)) / (2 * hn)
        np.testing.assert_allclose(gd[0], fd_s, rtol=1e-7)
        np.testing.assert_allclose(gd[1], fd_n, rtol=1e-6)
        assert abs(float(gd[0])) > 1e-3 * SIG  # the term matters


def test_face_pressure_term_on_westergaard_minus_uniform():
    """Westergaard's biaxial field minus the uniform biaxial stress σ: the faces carry the
    pressure σ and K_I = σ√(πa) is unchanged (the uniform field has no K). With the
    loaded-face term the domain integral returns it for any disc; without, it does not."""
    west = _westergaard("strain", CENTER, ANGLE)
    s_uni = jnp.eye(2) * SIG  # isotropic: the same tensor in every frame
    g_uni = _uniform_strain(SIG, "strain")
    d = np.array([np.cos(ANGLE), np.sin(ANGLE)])

    @jax.jit
    def fields(p):
        s, gu = west(p)
        return s - s_uni, gu - g_uni  # the τ part keeps its shear-free faces

    cracks = g.make_cracks([[CENTER - A * d, CENTER + A * d]])
    K0 = np.sqrt(np.pi * A)
    pf = lambda up, lo: (jnp.full(up.shape[0], SIG), jnp.full(lo.shape[0], SIG))  # noqa: E731
    errs = []
    for r in (0.1, 0.3):
        res = sif.tip_parameters(fields, cracks, 0.0, r, E, NU, "strain",
                                 face_pressure_fn=pf, face_order=10)
        # left: the ring's Gauss rule on the half-integer powers of r next to the tip
        np.testing.assert_allclose(res.K_I[0], [SIG * K0] * 2, rtol=1e-5)
        np.testing.assert_allclose(res.K_II[0], [TAU * K0] * 2, rtol=1e-5)
        st = sif.tip_parameters(fields, cracks, 0.0, r, E, NU, "strain")
        errs.append(float(np.max(np.abs(np.asarray(st.K_I[0]) / (SIG * K0) - 1))))
    assert min(errs) > 0.05, errs


def _uniform_strain(s, plane):
    """Strain tensor of the uniform biaxial stress s·I (crack frame = any frame)."""
    from mfjax.fracture.williams import shear_modulus
    mu = shear_modulus(E, NU)
    lam = E * NU / ((1 + NU) * (1 - 2 * NU)) if plane == "strain" else E * NU / (1 - NU ** 2)
    e = s / (2 * (lam + mu))  # σ = 2(λ + μ) ε for ε = e I (in-plane)
    return jnp.eye(2) * e
