"""Growth and initiation criteria (mfjax.fracture.criteria): MTS kink angle against a
numerical root of σ_rθ = 0 of the Williams field, K_eq, errata 6.14a/6.15, NaN-safe
gradients at K_II = 0, Rankine, Mohr–Coulomb, Ohlsson–Olofsson."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

import mfjax  # noqa: F401  (float64)
from mfjax.fracture import criteria as cr
from mfjax.fracture import williams as w

CASES = [(1.0, 0.0), (1.0, 0.1), (1.0, 0.5), (1.0, -0.5), (0.3, 1.0), (0.0, 1.0),
         (0.0, -1.0), (1.0, 3.0), (2.0, -7.0)]


def _polar_stress(theta, K_I, K_II, r=1e-2):
    """σ_θθ, σ_rθ of the Williams stress (rotated from Cartesian) at angles ``theta``."""
    theta = np.asarray(theta, dtype=float)
    x = np.stack([r * np.cos(theta), r * np.sin(theta)], -1)
    s = np.asarray(w.singular_stress(jnp.asarray(x), K_I, K_II))
    er = np.stack([np.cos(theta), np.sin(theta)], -1)
    et = np.stack([-np.sin(theta), np.cos(theta)], -1)
    return (np.einsum("...i,...ij,...j->...", et, s, et),
            np.einsum("...i,...ij,...j->...", er, s, et))


@pytest.mark.parametrize("K_I,K_II", CASES)
def test_kink_angle_maximises_hoop_stress(K_I, K_II):
    th = float(cr.kink_angle(K_I, K_II))
    # dense search for the maximum of σ_θθ, then the root of σ_rθ = 0 next to it
    grid = np.linspace(-np.pi + 1e-6, np.pi - 1e-6, 20001)
    stt = _polar_stress(grid[::20], K_I, K_II)[0]
    t0 = grid[::20][np.argmax(stt)]
    f = lambda t: float(_polar_stress(t, K_I, K_II)[1])  # noqa: E731
    lo, hi = max(t0 - 0.05, -np.pi + 1e-9), min(t0 + 0.05, np.pi - 1e-9)
    root = t0 if f(lo) * f(hi) > 0 else brentq(f, lo, hi, xtol=1e-14)
    assert abs(th - root) < 1e-9
    # K_eq = √(2πr) σ_θθ(θ_c)
    r = 1e-2
    np.testing.assert_allclose(cr.equivalent_sif(K_I, K_II),
                               np.sqrt(2 * np.pi * r) * _polar_stress(th, K_I, K_II, r)[0],
                               rtol=1e-12)
    if K_II > 0:
        assert th < 0


def test_known_values_and_seed_errata():
    th = float(cr.kink_angle(0.0, 1.0))
    np.testing.assert_allclose(np.degrees(th), -70.528779, atol=1e-5)
    np.testing.assert_allclose(cr.equivalent_sif(0.0, 1.0), 2 / np.sqrt(3), rtol=1e-14)
    np.testing.assert_allclose(cr.equivalent_sif(1.3, 0.0), 1.3, rtol=1e-15)
    # the seed's 6.14a is wrong beyond small K_II: 8.1° off at K_II = K_I, 70.5° in mode II
    seed_614a = lambda K_I, K_II: np.arctan(-2 * K_I * K_II / (K_I ** 2 + K_II ** 2))  # noqa
    assert abs(np.degrees(seed_614a(1.0, 1.0) - float(cr.kink_angle(1.0, 1.0)))) > 8.0
    assert abs(np.degrees(seed_614a(0.0, 1.0) - th)) > 70.0
    np.testing.assert_allclose(seed_614a(1.0, 1e-4), cr.kink_angle(1.0, 1e-4), rtol=1e-7)
    # the seed's 6.15 equals K_eq for K_II > 0 and is odd in K_II (so wrong for K_II < 0)
    def seed_615(K_I, K_II):
        q = np.sqrt(K_I ** 2 + 8 * K_II ** 2)
        return (4 * np.sqrt(2) * K_II ** 3 * (K_I + 3 * q)
                / (K_I ** 2 + 12 * K_II ** 2 - K_I * q) ** 1.5)
    for K_I, K_II in [(1.0, 0.3), (0.5, 1.0), (0.0, 1.0), (2.0, 0.05)]:
        np.testing.assert_allclose(seed_615(K_I, K_II), cr.equivalent_sif(K_I, K_II), rtol=1e-9)
        np.testing.assert_allclose(cr.equivalent_sif(K_I, -K_II), cr.equivalent_sif(K_I, K_II),
                                   rtol=1e-13)
    assert bool(cr.grows(1.0, 0.0, 0.99)) and not bool(cr.grows(1.0, 0.0, 1.01))


def test_gradients_finite_at_zero_mode_II_and_vs_fd():
    g = jax.grad(cr.kink_angle, argnums=(0, 1))(1.5, 0.0)
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g[1], -2.0 / 1.5, rtol=1e-14)  # θ ≈ −2 K_II/K_I
    g0 = jax.grad(cr.kink_angle, argnums=(0, 1))(0.0, 0.0)  # closed crack: finite
    assert np.all(np.isfinite(g0))
    for K in [(1.0, 0.4), (0.2, -1.0), (-0.5, 1.0)]:
        for fn in (cr.kink_angle, cr.equivalent_sif):
            gr = jax.grad(fn, argnums=(0, 1))(*K)
            h = 1e-6
            fd = [(fn(K[0] + h, K[1]) - fn(K[0] - h, K[1])) / (2 * h),
                  (fn(K[0], K[1] + h) - fn(K[0], K[1] - h)) / (2 * h)]
            np.testing.assert_allclose(gr, fd, rtol=1e-7, atol=1e-9)
    gk = jax.grad(cr.equivalent_sif, argnums=(0, 1))(2.0, 0.0)
    np.testing.assert_allclose(gk, [1.0, 0.0], atol=1e-14)


def _rot(s1, s2, a):
    c, s = np.cos(a), np.sin(a)
    return jnp.stack([s1 * c * c + s2 * s * s, s1 * s * s + s2 * c * c, (s1 - s2) * s * c])


def test_rankine():
    f, s1, ang = cr.rankine(_rot(3e6, -1e6, 0.4), 2.5e6)
    np.testing.assert_allclose([f, s1, ang], [0.5e6, 3e6, 0.4], rtol=1e-12)
    # full-tensor input and hydrostatic state (NaN-free gradient)
    full = jnp.array([[1e6, 0.0], [0.0, 1e6]])
    gr = jax.grad(lambda s: cr.rankine(s, 0.0)[1])(full)
    assert np.all(np.isfinite(gr))


def test_mohr_coulomb_uniaxial_strengths():
    c, phi = 1e6, np.radians(30.0)
    ft = 2 * c * np.cos(phi) / (1 + np.sin(phi))
    fc = 2 * c * np.cos(phi) / (1 - np.sin(phi))
    np.testing.assert_allclose(cr.mohr_coulomb(_rot(ft, 0.0, 0.3), c, phi), 0.0, atol=1e-8)
    np.testing.assert_allclose(cr.mohr_coulomb(_rot(0.0, -fc, 1.1), c, phi), 0.0, atol=1e-8)
    assert float(cr.mohr_coulomb(_rot(1.1 * ft, 0.0, 0.0), c, phi)) > 0
    assert float(cr.mohr_coulomb(_rot(0.0, -0.9 * fc, 0.0), c, phi)) < 0
    # an out-of-plane compression enters the 3-D Mohr circle
    assert float(cr.mohr_coulomb(_rot(0.5 * ft, 0.0, 0.0), c, phi, sigma_zz=-fc)) > 0


def test_ohlsson_olofsson_is_the_max_over_plane_orientations():
    q_s, q_n = 1.0 / 2e6, 2e6
    alphas = np.linspace(0, np.pi, 200001)
    for s1, s2 in [(1e6, -4e6), (1.5e6, 1e6), (-1e6, -8e6), (2.5e6, 0.0), (3e5, -1.5e6)]:
        sig = _rot(s1, s2, 0.25)
        phi, ang = cr.ohlsson_olofsson(sig, q_s, q_n)
        sm, ss = 0.5 * (s1 + s2), 0.5 * (s1 - s2)
        tn = sm + ss * np.cos(2 * alphas)
        ts = ss * np.sin(2 * alphas)
        brute = q_s * ts ** 2 + tn - q_n  # (6.76) on every plane
        np.testing.assert_allclose(phi, brute.max(), rtol=1e-9, atol=1e-3)
        a_best = alphas[np.argmax(brute)]
        a_best = min(a_best, np.pi - a_best)  # ±α are equivalent planes
        np.testing.assert_allclose(float(ang) - 0.25, a_best, atol=1e-4)
    # C¹ across the Rankine branch (2 q_s σ_s = 1)
    f = lambda ss: cr.ohlsson_olofsson(_rot(ss, -ss, 0.0), q_s, q_n)[0]  # noqa: E731
    s_star = 1.0 / (2 * q_s)
    d_lo = jax.grad(f)(s_star * (1 - 1e-9))
    d_hi = jax.grad(f)(s_star * (1 + 1e-9))
    np.testing.assert_allclose(d_lo, d_hi, rtol=1e-6)


def test_initiation_criteria_gradients_vs_fd():
    sig = jnp.array([2.0e6, -1.0e6, 0.7e6])
    fns = [lambda s: cr.rankine(s, 1e6)[0], lambda s: cr.rankine(s, 1e6)[2],
           lambda s: cr.mohr_coulomb(s, 1e6, 0.5, sigma_zz=-0.2e6),
           lambda s: cr.ohlsson_olofsson(s, 1.0 / 2e6, 2e6)[0],
           lambda s: cr.ohlsson_olofsson(s, 1.0 / 1e6, 2e6)[0],  # shear branch
           lambda s: cr.ohlsson_olofsson(s, 1.0 / 1e6, 2e6)[1]]
    for f in fns:
        gr = jax.grad(f)(sig)
        h = 1e-1
        fd = [(f(sig + h * e) - f(sig - h * e)) / (2 * h) for e in jnp.eye(3)]
        np.testing.assert_allclose(gr, fd, rtol=1e-6, atol=1e-12)
