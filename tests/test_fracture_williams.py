"""Williams near-tip fields (mfjax.fracture.williams, seed 6.7–6.8, errata 6.11): the closed
forms against autodiff, Hooke's law, equilibrium, traction-free faces, series terms."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.efg import elasticity_matrix
from mfjax.errors import ConfigError
from mfjax.fracture import williams as w

E, NU = 2.1e10, 0.2
KI, KII = 1.3e6, -0.7e6
PTS = jnp.array([[0.3, 0.2], [-0.5, 0.1], [0.1, -0.4], [-0.2, -1e-3], [0.02, 0.0],
                 [-0.3, 0.25]])


def test_kolosov_and_effective_modulus_errata():
    assert np.isclose(w.kolosov(0.3, "stress"), 2.7 / 1.3)  # not (3 − ν)(1 + ν) = 3.51
    assert np.isclose(w.kolosov(0.3, "strain"), 1.8)
    assert w.effective_modulus(E, NU, "stress") == E
    assert np.isclose(w.effective_modulus(E, NU, "strain"), E / (1 - NU ** 2))
    with pytest.raises(ConfigError, match="plane"):
        w.kolosov(0.3, "axisymmetric")


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_stress_is_hooke_of_the_displacement_strain(plane):
    f = w.near_tip_fields(PTS, KI, KII, E, NU, plane)
    # ∇u (closed form) equals autodiff of the closed-form displacement
    ad = jax.vmap(jax.jacfwd(lambda p: w.singular_displacement(p, KI, KII, E, NU, plane)))(PTS)
    np.testing.assert_allclose(f.grad_u, ad, rtol=1e-12, atol=1e-14 * np.abs(ad).max())
    # σ = D ε with the EFG package's (independent) elasticity matrix
    D = np.asarray(elasticity_matrix(E, NU, plane))
    eps = np.asarray(f.strain)
    ev = np.stack([eps[:, 0, 0], eps[:, 1, 1], 2 * eps[:, 0, 1]], -1)
    sv = ev @ D.T
    s = np.asarray(f.stress)
    np.testing.assert_allclose(np.stack([s[:, 0, 0], s[:, 1, 1], s[:, 0, 1]], -1), sv,
                               rtol=1e-12, atol=1e-12 * np.abs(sv).max())
    np.testing.assert_allclose(w.hooke(f.strain, E, NU, plane), f.stress, rtol=1e-12,
                               atol=1e-12 * np.abs(sv).max())


def test_equilibrium_and_traction_free_faces():
    def sig(p):
        return w.singular_stress(p, KI, KII)
    for p in PTS[:4]:
        div = jnp.einsum("ijj->i", jax.jacfwd(sig)(p))
        scale = np.abs(np.asarray(sig(p))).max() / np.linalg.norm(p)
        assert np.abs(div).max() < 1e-12 * scale
    for r in (1e-3, 0.1, 2.0):
        for side in (+1.0, -1.0):
            s = w.singular_stress(jnp.array([-r, side * 0.0]), KI, KII)
            t = np.asarray(s)[:, 1]  # traction on a face with normal ±e2
            assert np.abs(t).max() < 1e-9 * abs(KI) / np.sqrt(r)


def test_singular_fields_scale_with_K_and_match_known_values():
    # ahead of the tip: σ22 = σ11 = K_I/√(2πr), σ12 = K_II/√(2πr)
    r = 0.04
    s = w.singular_stress(jnp.array([r, 0.0]), KI, KII)
    np.testing.assert_allclose(s, [[KI, KII], [KII, KI]] / np.sqrt(2 * np.pi * r), rtol=1e-14)
    # crack opening: Δu2 = 8 K_I/E' √(r/2π), Δu1 = 8 K_II/E' √(r/2π)
    for plane in ("stress", "strain"):
        up = w.singular_displacement(jnp.array([-r, 1e-300]), KI, KII, E, NU, plane)
        lo = w.singular_displacement(jnp.array([-r, -1e-300]), KI, KII, E, NU, plane)
        Ep = w.effective_modulus(E, NU, plane)
        np.testing.assert_allclose(up - lo, 8 * np.array([KII, KI]) / Ep * np.sqrt(r / 2 / np.pi),
                                   rtol=1e-12)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_series_terms(plane):
    # n = 1 reproduces the closed form
    u1, _ = w.series_term(PTS, 1, 1, KI / np.sqrt(2 * np.pi), E, NU, plane)
    u2, _ = w.series_term(PTS, 1, 2, KII / np.sqrt(2 * np.pi), E, NU, plane)
    np.testing.assert_allclose(u1 + u2, w.singular_displacement(PTS, KI, KII, E, NU, plane),
                               rtol=1e-12, atol=1e-20)
    # n = 2, mode I: uniform T-stress σ11 = 4 a_2
    _, gT = w.series_term(PTS, 2, 1, 2.5e6, E, NU, plane)
    sT = w.hooke(0.5 * (gT + jnp.swapaxes(gT, -1, -2)), E, NU, plane)
    np.testing.assert_allclose(sT, np.broadcast_to([[1e7, 0], [0, 0]], sT.shape), atol=1e-6)
    # n = 2, mode II: a rigid rotation (no strain)
    _, gR = w.series_term(PTS, 2, 2, 1.0, E, NU, plane)
    np.testing.assert_allclose(gR + jnp.swapaxes(gR, -1, -2), 0.0, atol=1e-25)
    # every term: ∇u closed form = autodiff; equilibrium; traction-free faces
    for n in (3, 4, 5):
        for mode in (1, 2):
            uf = lambda p: w.series_term(p, n, mode, 1e6, E, NU, plane)[0]  # noqa: E731
            _, gr = w.series_term(PTS, n, mode, 1e6, E, NU, plane)
            np.testing.assert_allclose(gr, jax.vmap(jax.jacfwd(uf))(PTS), rtol=1e-11,
                                       atol=1e-12 * np.abs(gr).max())

            def sig(p):
                gg = w.series_term(p, n, mode, 1e6, E, NU, plane)[1]
                return w.hooke(0.5 * (gg + gg.T), E, NU, plane)
            div = jnp.einsum("ijj->i", jax.jacfwd(sig)(PTS[0]))
            assert np.abs(div).max() < 1e-10 * np.abs(np.asarray(sig(PTS[0]))).max()
            for side in (1e-300, -1e-300):
                t = np.asarray(sig(jnp.array([-0.4, side])))[:, 1]
                assert np.abs(t).max() < 1e-9 * np.abs(np.asarray(sig(PTS[0]))).max()


def test_rotations_roundtrip():
    d = jnp.array([np.cos(0.7), np.sin(0.7)])
    T = jnp.array([[1.0, 2.0], [3.0, -4.0]])
    np.testing.assert_allclose(w.rotate_tensor_to_local(w.rotate_tensor_to_global(T, d), d), T,
                               atol=1e-14)
    v = jnp.array([0.3, -1.2])
    np.testing.assert_allclose(w.rotate_vector_to_local(w.rotate_vector_to_global(v, d), d), v,
                               atol=1e-15)
    # invariants are frame-independent
    Tg = w.rotate_tensor_to_global(T, d)
    assert np.isclose(np.trace(Tg), np.trace(T)) and np.isclose(np.linalg.det(Tg), np.linalg.det(T))
