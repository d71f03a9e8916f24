"""The SIF disc near the body boundary (issue 12 §4): the interaction-integral disc at a tip
is at most ``boundary_fraction`` × the tip's distance to the body boundary
(``make_tip_sif(polygon=…, boundary_fraction=…)``, the growth loop's default 0.8): a disc
across a free face or a support integrates a region that is not there.

References: the tip-to-boundary distance by hand; Westergaard's complete centre-crack
field (exact K at any radius, so a bounded disc must still return it); the single-edge
cracked strip at a/W = 0.7, whose tip is 0.3 W from the free edge, against Tada's F(a/W)
(Tada, Paris & Irwin 2000: 0.5 % for any a/W).
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import geometry as g
from mfjax.fracture import sif
from mfjax.fracture.loop import GrowthSettings


def test_tip_boundary_distance_by_hand():
    poly = jnp.asarray([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    c = g.make_cracks([[[-0.01, 0.5], [1.7, 0.5]], [[0.5, 0.2], [0.9, 0.1]]],
                      tips=[(False, True), (True, True)], capacity=4)
    d = np.asarray(g.tip_boundary_distance(c, poly))
    np.testing.assert_allclose(d[0, 1], 0.3, rtol=1e-12)  # right edge x = 2
    np.testing.assert_allclose(d[1], [0.2, 0.1], rtol=1e-12)  # bottom edge y = 0
    # traced: d d/d(tip) by autodiff = the unit normal of the nearest edge
    f = lambda x: g.tip_boundary_distance(  # noqa: E731
        g.Cracks(c.vertices.at[0, 1, 0].set(x), c.n_vertices, c.is_tip), poly)[0, 1]
    np.testing.assert_allclose(jax.grad(f)(1.7), -1.0, rtol=1e-12)


def test_bounded_disc_keeps_the_exact_K():
    from test_fracture_tips import A, E, NU, SIG, TAU, _westergaard

    # jitted: op by op its complex vmap(jacfwd) costs tens of seconds of tiny compiles
    field = jax.jit(_westergaard("strain", np.zeros(2), 0.0))
    # the right tip (A, 0) is 0.1 m from the polygon's right edge: disc 0.08 m, not 0.3
    poly = jnp.asarray([[-1.0, -1.0], [A + 0.1, -1.0], [A + 0.1, 1.0], [-1.0, 1.0]])
    c = g.make_cracks([[[-A, 0.0], [A, 0.0]]], capacity=4)
    lim = 0.8 * g.tip_boundary_distance(c, poly)
    np.testing.assert_allclose(np.asarray(sif.disc_radii(c, 0.3, lim))[0], [0.3, 0.08],
                               rtol=1e-12)
    res = sif.tip_parameters(field, c, 0.0, 0.3, E, NU, r_limit=lim)
    K0 = np.sqrt(np.pi * A)
    np.testing.assert_allclose(np.asarray(res.K_I)[0], SIG * K0, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(res.K_II)[0], TAU * K0, rtol=1e-9)


def test_settings_validate_boundary_fraction():
    for bad in (0.0, 1.0, -0.2, "x"):
        with pytest.raises(ConfigError, match="boundary_fraction"):
            GrowthSettings(K_Ic=1e6, da=0.1, boundary_fraction=bad)
    assert GrowthSettings(K_Ic=1e6, da=0.1, boundary_fraction=None).boundary_fraction is None


def test_scene_fields_reach_the_growth_settings():
    from mfjax.scenes import load_scene

    sc = load_scene("dam_crack", {"solid.growth.kink_fraction": 0.5,
                                  "solid.growth.kink_tol_deg": 10.0,
                                  "solid.growth.boundary_fraction": 0.6,
                                  "solid.growth.window_near_boundary": "extend"})
    g_ = sc.solid.growth
    assert (g_.kink_fraction, g_.kink_tol_deg, g_.boundary_fraction,
            g_.window_near_boundary) == (0.5, 10.0, 0.6, "extend")
    for key, bad in (("kink_fraction", 1.0), ("kink_tol_deg", 0.0),
                     ("boundary_fraction", 0.0), ("window_near_boundary", "grow")):
        with pytest.raises(ConfigError, match=key):
            load_scene("dam_crack", {f"solid.growth.{key}": bad})


# measured 2026-12-17 (h = W/40, tip disc 3 h at h/4, visibility; the tip 0.3 m from the
# free edge): K_I/K_Tada − 1 = +0.0048, +0.0059, +0.0062 at discs 0.099, 0.24, 0.30 m; the
# disc of 0.40 m across the edge: +0.0150 and its outer ring points flagged (status 64,
# singular moment matrices outside the body); bounded (0.8 × 0.3 = 0.24 m): +0.0059
@pytest.mark.slow
def test_edge_crack_disc_stops_short_of_the_free_edge():
    from mfjax.efg import rectangle, solve_static
    from mfjax.errors import raise_on_failure
    from mfjax.fracture.tips import make_tip_sif
    from mfjax.validation.cases import fracture_sif as F
    from mfjax.validation.references import cracks as ref

    aw = 0.7
    prob, cracks = F.edge_crack_model(aw, F.W / 40)
    p = F._params()
    sol = solve_static(prob, p)
    raise_on_failure(sol.status, detail="edge crack a/W = 0.7")
    poly = rectangle((0.0, -F.H), (F.W, F.H))
    K_ref = F.SIG * np.sqrt(np.pi * aw * F.W) * float(ref.edge_crack_F_deep(aw))
    lig = (1.0 - aw) * F.W
    bounded = make_tip_sif(prob, 1.33 * lig, polygon=poly, boundary_fraction=0.8)(sol.u, p,
                                                                                  cracks)
    assert int(bounded.status) == 0
    np.testing.assert_allclose(float(bounded.r_disc[0, 1]), 0.8 * lig, rtol=1e-9)
    err = float(bounded.K_I[0, 1]) / K_ref - 1.0
    small = make_tip_sif(prob, 0.33 * lig)(sol.u, p, cracks)
    print(f"bounded r = {0.8 * lig:.3g}: K_I/K_Tada - 1 = {err:+.4f}; r = {0.33 * lig:.3g}: "
          f"{float(small.K_I[0, 1]) / K_ref - 1.0:+.4f}")
    assert abs(err) <= 0.01, err  # Tada's 0.5 % + the discretisation's
    # domain independence inside the body
    assert abs(float(bounded.K_I[0, 1]) / float(small.K_I[0, 1]) - 1.0) <= 0.005
    # the unbounded disc leaves the body: its ring points there are flagged
    crossing = make_tip_sif(prob, 1.33 * lig)(sol.u, p, cracks)
    assert int(crossing.status) != 0


def test_class_support_query_equals_the_exact_lists():
    """The tip rule's support lists (one grid per support class, merged) are the exact
    lists |x − x_I| < d_I, ascending, for nodes of two spacings (a refined window)."""
    from mfjax.fracture.tips import class_support_query

    rng = np.random.default_rng(3)
    g1 = np.stack(np.meshgrid(np.arange(0, 4.01, 0.4), np.arange(0, 4.01, 0.4)), -1).reshape(-1, 2)
    g1 = g1[np.linalg.norm(g1 - 2.0, axis=1) > 0.8]
    g2 = 2.0 + np.stack(np.meshgrid(np.arange(-0.8, 0.81, 0.04), np.arange(-0.8, 0.81, 0.04)),
                        -1).reshape(-1, 2)
    x = np.concatenate([g1, g2])
    d = np.concatenate([np.full(len(g1), 1.2), np.full(len(g2), 0.12)]) * (1 + rng.uniform(0, 0.3, len(x)))
    pts = 2.0 + rng.uniform(-1.5, 1.5, (300, 2))
    idx, over = jax.jit(class_support_query(x, d))(jnp.asarray(pts), jnp.asarray(x))
    assert not bool(over)
    idx = np.asarray(idx)
    for p, row in zip(pts, idx):
        exact = np.nonzero(np.linalg.norm(x - p, axis=1) < d)[0]
        np.testing.assert_array_equal(row[:len(exact)], exact)
        assert np.all(row[len(exact):] == len(x))
