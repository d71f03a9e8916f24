"""Virtual crack extension (mfjax.fracture.vce): the potential energy of the solved EFG
system against the exact energy of a uniform state, dΠ/da by autodiff against central
differences of Π, and G = −dΠ/da against the handbook K of the edge-cracked strip."""
import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax import efg
from mfjax.errors import ConfigError
from mfjax.fracture import Diffraction, Visibility, effective_modulus
from mfjax.fracture.vce import extend_tip, make_vce, potential_energy, vce_release_rate
from mfjax.validation.cases import fracture_sif as F
from mfjax.validation.references import cracks as ref


def test_potential_energy_of_uniform_tension_is_exact():
    # uncracked strip W × 2H in tension σ (plane strain): u is linear, reproduced,
    # Π = U − W_ext = −U = −σ²(1 − ν²)/(2E) · area (traction-controlled: W_ext = 2U)
    W, H, sig = 1.0, 1.0, 1.0e6
    poly = efg.rectangle((0.0, -H), (W, H))
    h = 0.25
    x = efg.lattice_nodes(poly, h).x
    quad = efg.domain_quadrature(poly, h)
    top = efg.Traction(np.array([[W, H], [0.0, H]]), value=lambda x, p: jnp.array([0.0, sig]), ds=h)
    bot = efg.Traction(np.array([[0.0, -H], [W, -H]]), value=lambda x, p: jnp.array([0.0, -sig]),
                       ds=h)
    sup = [efg.PointSupport((W, H), "xy"), efg.PointSupport((W, -H), "x")]
    prob = efg.build_problem(x, quad, [top, bot], sup, plane="strain")
    p = efg.ElasticParams(E=F.E, nu=F.NU)
    pi, st = potential_energy(prob, p)
    assert int(st) == 0
    exact = -sig ** 2 * (1.0 - F.NU ** 2) / (2.0 * F.E) * (W * 2 * H)
    # the Gauss rule is not exact for the rational MLS functions: measured 4.8e-8 (a sign or
    # factor slip in Π = −½ bᵀx is O(1))
    np.testing.assert_allclose(float(pi), exact, rtol=1e-6)


@pytest.fixture(scope="module")
def coarse_diffraction():
    # generic tip position (not on a lattice line: see test_fracture_efg), diffraction so
    # that Π is differentiable in the tip position
    aw = 0.3123
    prob, cracks = F.edge_crack_model(aw, h=0.1, modifier=Diffraction(lam=2.0))
    return aw, prob, cracks, make_vce(prob)


@pytest.mark.slow  # fixed-node VCE (the domain form is the default test)
def test_vce_autodiff_vs_central_differences(coarse_diffraction):
    _, prob, cracks, fns = coarse_diffraction
    p = F._params()
    g_ad = vce_release_rate(prob, p, cracks, method="autodiff", fns=fns)
    g_fd = vce_release_rate(prob, p, cracks, method="central", delta=1e-6, fns=fns)
    assert g_ad.G > 0
    np.testing.assert_allclose(g_ad.G, g_fd.G, rtol=1e-5)
    np.testing.assert_allclose(g_ad.Pi, g_fd.Pi, rtol=1e-12)


# measured at h = W/10, diffraction, tip disc 1.1 h at h/4 (2026-12-17): G_vce/(K_hb²/E')
# − 1 = +0.069 (+3.4 % in K; the finer W/20 rows: docs/validation/j_path_crosscheck.md)
VCE_COARSE_TOL = 0.08


@pytest.mark.slow  # fixed-node VCE (the domain form is the default test)
def test_vce_G_vs_handbook_K(coarse_diffraction):
    # the handbook F(a/W) is good to 0.5 % (1 % in G)
    aw, prob, cracks, fns = coarse_diffraction
    g = vce_release_rate(prob, F._params(), cracks, fns=fns).G
    k = F.SIG * np.sqrt(np.pi * aw * F.W) * float(ref.edge_crack_F(aw))
    G_ref = k ** 2 / float(effective_modulus(F.E, F.NU, F.PLANE))
    assert abs(g / G_ref - 1.0) < VCE_COARSE_TOL, g / G_ref - 1.0


def test_extend_tip_and_errors(coarse_diffraction):
    _, prob, cracks, _ = coarse_diffraction
    c2 = extend_tip(cracks, 0, 1, 0.01)
    np.testing.assert_allclose(np.asarray(c2.vertices[0, 1]) - np.asarray(cracks.vertices[0, 1]),
                               [0.01, 0.0], atol=1e-15)
    with pytest.raises(ConfigError):
        vce_release_rate(prob, F._params(), cracks, method="forward")
    with pytest.raises(ConfigError):
        vce_release_rate(prob, F._params(), cracks, method="central")  # no delta
    # visibility: Π(a) is a step function, its autodiff derivative 0 — refused, not returned
    vis = dataclasses.replace(prob, distance_fn=Visibility())
    with pytest.raises(ConfigError, match="method"):
        vce_release_rate(vis, F._params(), cracks, method="autodiff")


def test_domain_vce_autodiff_vs_fd_and_handbook(coarse_diffraction):
    # nodes and quadrature move with the tip (q disc 0 .. 0.2 m): Π(δa) smooth; measured
    # at h = W/10 (2026-12-17): G/(K_hb²/E') − 1 = −0.0136 by autodiff, −0.0136 by central
    # differences (δ = 1e-6 and 1e-3 m) — against +0.069 with the nodes fixed
    aw, prob, cracks, _ = coarse_diffraction
    p, dom = F._params(), (0.0, 0.2)
    fns = make_vce(prob, domain=dom)
    g_ad = vce_release_rate(prob, p, cracks, fns=fns, domain=dom).G
    g_fd = vce_release_rate(prob, p, cracks, method="central", delta=1e-6, fns=fns,
                            domain=dom).G
    np.testing.assert_allclose(g_ad, g_fd, rtol=1e-6)
    k = F.SIG * np.sqrt(np.pi * aw * F.W) * float(ref.edge_crack_F(aw))
    G_ref = k ** 2 / float(effective_modulus(F.E, F.NU, F.PLANE))
    assert abs(g_ad / G_ref - 1.0) < 0.025, g_ad / G_ref - 1.0
    with pytest.raises(ConfigError):
        make_vce(prob, domain=(0.2, 0.1))
