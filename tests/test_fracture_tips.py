"""All tips at once (mfjax.fracture.sif.tip_parameters) on Westergaard's complete solution
of a centre crack (length 2a) in an infinite plate under remote biaxial tension σ and
shear τ: K_I = σ√(πa), K_II = τ√(πa) at both tips (Tada, Paris & Irwin; Anderson §2.6),
fields with all higher-order terms, not the Williams leading term."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.fracture import geometry as g
from mfjax.fracture import sif
from mfjax.fracture import williams as w
from mfjax.fracture.growth import growth_step

E, NU, A, SIG, TAU = 2.0e10, 0.3, 0.5, 1.0e6, 0.7e6


def _westergaard(plane, center, angle):
    """field_fn(points [m, 2]) -> (σ [m, 2, 2], ∇u [m, 2, 2]) of the crack (−a, a) placed at
    ``center`` and rotated by ``angle`` (global frame)."""
    kap, mu = w.kolosov(NU, plane), w.shear_modulus(E, NU)
    d = jnp.array([np.cos(angle), np.sin(angle)])

    def sq(z):  # √(z² − a²) with its branch cut on the crack only
        return jnp.sqrt(z - A) * jnp.sqrt(z + A)

    def u_loc(x):
        z, y = x[0] + 1j * x[1], x[1]
        Z, Zb = z / sq(z), sq(z)
        ux = (SIG * ((kap - 1) / 2 * Zb.real - y * Z.imag)
              + TAU * ((kap + 1) / 2 * Zb.imag + y * Z.real))
        uy = (SIG * ((kap + 1) / 2 * Zb.imag - y * Z.real)
              - TAU * ((kap - 1) / 2 * Zb.real + y * Z.imag))
        return jnp.stack([ux, uy]) / (2 * mu)

    def fields(p):
        xl = g.to_tip_frame(p, jnp.asarray(center), d)  # crack frame: rotation about center
        gl = jax.vmap(jax.jacfwd(u_loc))(xl)
        sl = w.hooke(0.5 * (gl + jnp.swapaxes(gl, -1, -2)), E, NU, plane)
        return w.rotate_tensor_to_global(sl, d), w.rotate_tensor_to_global(gl, d)
    return fields


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_both_tips_of_a_centre_crack(plane):
    center, angle = np.array([0.3, -0.2]), 0.6
    d = np.array([np.cos(angle), np.sin(angle)])
    cracks = g.make_cracks([[center - A * d, center + A * d]], capacity=4, n_slots=2)
    f = jax.jit(lambda c: sif.tip_parameters(_westergaard(plane, center, angle), c, 0.05, 0.3,
                                             E, NU, plane))
    res = f(cracks)
    K0 = np.sqrt(np.pi * A)
    np.testing.assert_allclose(res.K_I[0], [SIG * K0] * 2, rtol=1e-10)
    np.testing.assert_allclose(res.K_II[0], [TAU * K0] * 2, rtol=1e-10)
    np.testing.assert_allclose(res.J[0], [sif.energy_release_rate(SIG * K0, TAU * K0, E, NU,
                                                                  plane)] * 2, rtol=1e-10)
    np.testing.assert_array_equal(res.K_I[1], [0.0, 0.0])  # unused slot
    # one tip only (edge-crack bookkeeping): the other end reports zeros
    one = g.set_tip_flags(cracks, jnp.array([[False, True], [False, False]]))
    r1 = f(one)
    np.testing.assert_allclose(r1.K_I[0], [0.0, SIG * K0], rtol=1e-10)
    # feeding the growth step: with K_Ic below K_eq both tips advance, kinked (τ ≠ 0)
    out = growth_step(cracks, res.K_I, res.K_II, 0.5 * SIG * K0, 0.01)
    np.testing.assert_array_equal(out.grew[0], [True, True])
    assert np.all(np.asarray(out.theta[0]) < 0)  # K_II > 0 → clockwise kink at both tips


def test_tip_parameters_gradient_vs_fd():
    center, angle = np.array([0.0, 0.0]), 0.0

    @jax.jit
    def KI_right(half_len):
        # K_I read at a tip moved along the crack: dK/da of the *extraction* (fields fixed)
        c = g.Cracks(jnp.array([[[-A, 0.0], [half_len, 0.0]]]), jnp.array([2]),
                     jnp.array([[False, True]]))
        return sif.tip_parameters(_westergaard("strain", center, angle), c, 0.05, 0.2,
                                  E, NU, n_theta=8, order=4).K_I[0, 1]
    x = jnp.asarray(A + 0.01)
    gr = jax.grad(KI_right)(x)
    fd = (KI_right(x + 1e-6) - KI_right(x - 1e-6)) / 2e-6
    np.testing.assert_allclose(gr, fd, rtol=1e-5)
