"""Closed-crack rule of the growth step (mfjax.fracture.criteria.closed_crack_sifs / mts):
a tip with K_I < 0 has its faces in contact — MTS acts on K_I = 0 and the shear SIF
reduced by Coulomb face friction (sliding-crack model, τ_eff = |τ| − μ|σ_n|) — and the
growth loop passes the body force (self-weight, pseudo-static inertia) to its problem."""
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import criteria as cr
from mfjax.fracture import geometry as g
from mfjax.fracture.growth import growth_step


def _edge():
    return g.make_cracks([[[0.0, 0.5], [0.3, 0.5]]], tips=[(False, True)], capacity=4)


def test_closed_tip_grows_in_mode_ii_only_frictionless():
    """K_I = −1, K_II = 0.5: faces in contact → pure mode II, θ = −70.53°, K_eq = 2/√3 K_II.
    The raw MTS of the interpenetrating solution (K_I = −1 kept) gives K_eq = 0.216 < K_Ic
    and no growth: the test fails if the rule is removed."""
    c = _edge()
    KI, KII = jnp.array([[0.0, -1.0]]), jnp.array([[0.0, 0.5]])
    out = growth_step(c, KI, KII, K_Ic=0.4, da=0.1)
    np.testing.assert_array_equal(out.closed, [[False, True]])
    np.testing.assert_array_equal(out.grew, [[False, True]])
    np.testing.assert_allclose(out.K_eq[0, 1], 2.0 / np.sqrt(3.0) * 0.5, rtol=1e-13)
    np.testing.assert_allclose(np.degrees(out.theta[0, 1]),
                               -np.degrees(np.arccos(1.0 / 3.0)), rtol=1e-13)
    raw = growth_step(c, KI, KII, K_Ic=0.4, da=0.1, closure=False)
    assert not bool(raw.grew[0, 1]) and not bool(raw.closed[0, 1])
    assert float(raw.K_eq[0, 1]) < 0.25


def test_friction_arrests_a_closed_tip():
    """μ = 0.5: |K_II| − μ|K_I| = 0.5 − 0.5 = 0 → no driving SIF, the tip arrests closed;
    μ = 0.2: K_II,eff = 0.3 (sign kept: K_II < 0 kinks counter-clockwise)."""
    c = _edge()
    out = growth_step(c, jnp.array([[0.0, -1.0]]), jnp.array([[0.0, 0.5]]), 0.1, 0.1,
                      friction=0.5)
    assert bool(out.closed[0, 1]) and bool(out.arrested[0, 1]) and not bool(out.grew[0, 1])
    np.testing.assert_allclose(out.K_eq[0, 1], 0.0, atol=1e-15)
    kI, kII, closed = cr.closed_crack_sifs(-1.0, -0.5, 0.2)
    assert bool(closed) and float(kI) == 0.0
    np.testing.assert_allclose(kII, -0.3, rtol=1e-14)
    th, keq, _ = cr.mts(-1.0, -0.5, friction=0.2)
    np.testing.assert_allclose(keq, 2.0 / np.sqrt(3.0) * 0.3, rtol=1e-13)
    assert float(th) > 0


def test_open_tip_unchanged():
    """K_I ≥ 0: the effective SIFs are the SIFs (whatever μ)."""
    for kI, kII in ((1.0, 0.5), (0.0, 0.3), (2.0, -1.0)):
        th, keq, closed = cr.mts(kI, kII, friction=0.7)
        assert not bool(closed)
        np.testing.assert_allclose(th, cr.kink_angle(kI, kII), rtol=0, atol=0)
        np.testing.assert_allclose(keq, cr.equivalent_sif(kI, kII), rtol=0, atol=0)


def test_settings_validate_closure_fields():
    from mfjax.fracture.loop import GrowthSettings

    with pytest.raises(ConfigError, match="settings.friction"):
        GrowthSettings(K_Ic=1.0, da=0.1, friction=-0.1)
    with pytest.raises(ConfigError, match="settings.closure"):
        GrowthSettings(K_Ic=1.0, da=0.1, closure="yes")


@pytest.mark.slow  # two compiles of a 150-node cracked problem: 283 s on the loaded machine
def test_growth_loop_applies_body_force_and_closes_tip():
    """A block on a fixed base under self-weight and a pseudo-static horizontal inertia, an
    edge crack 0.5 m below the top: the weight above compresses the crack faces (K_I < 0,
    closed) and the inertia shears them (K_II ≠ 0). The loop's K must be those of the
    direct cracked solve with the body force (the loop once dropped it: K = 0), and its
    K_eq that of the closed rule, 2/√3 |K_II| (frictionless)."""
    import jax.numpy as jnp

    from mfjax.efg import Dirichlet, ElasticParams, rectangle, solve_static
    from mfjax.fracture import Diffraction, TipRefinement, make_cracks
    from mfjax.fracture.loop import GrowthSettings, grow, nudge_face_nodes
    from mfjax.fracture.model import cracked_problem
    from mfjax.fracture.tips import make_tip_sif

    W, H, h = 1.0, 1.5, 0.1
    poly = rectangle((0.0, 0.0), (W, H))
    base = [Dirichlet(np.array([[0.0, 0.0], [W, 0.0]]), "xy", ds=h)]
    y0 = 1.0 + 0.5 * h
    cr = make_cracks([np.array([[-0.01, y0], [0.35, y0]])], tips=[(False, True)])
    p = ElasticParams(E=30e9, nu=0.2, rho=1.0e5, g=10.0, a_h=-3.0)
    ref, mod = TipRefinement(factor=1), Diffraction(lam=2.0)
    st = GrowthSettings(K_Ic=1.0e12, da=0.05, max_increments=1)
    r = grow(poly, cr, h, [], base, p, st, refinement=ref, modifier=mod, body_force=True)
    assert r.stop_reason == "arrest" and r.n_increments == 0
    kI, kII = float(r.K_I[0, 0, 1]), float(r.K_II[0, 0, 1])
    # direct solve of the same cracked problem (the static path of a solid scene)
    prob, _, _ = cracked_problem(poly, r.cracks[0], h, [], base, modifier=mod,
                                 refinement=ref, body_force=True)
    nodes, _ = nudge_face_nodes(np.asarray(prob.nodes), r.cracks[0], h)
    x = jnp.asarray(nodes)
    sol = solve_static(prob, r.params, nodes=x, aux=r.cracks[0])
    s = make_tip_sif(prob, 2.0 * h)(sol.u, r.params, r.cracks[0], x)
    np.testing.assert_allclose([kI, kII], [float(s.K_I[0, 1]), float(s.K_II[0, 1])],
                               rtol=1e-8)
    # weight above the crack: σ ≈ −ρ g (H − y0) = −0.45 MPa on the section
    assert kI < -0.1e6 and abs(kII) > 0.01e6
    assert bool(r.closed[0, 0, 1])
    np.testing.assert_allclose(r.K_eq[0, 0, 1], 2.0 / np.sqrt(3.0) * abs(kII), rtol=1e-12)
