"""One growth increment (mfjax.fracture.growth): direction in the tip frame (errata Tab. 6.7
step 7), arrest, boundary hit, overflow, no recompilation, gradients."""
import jax
import jax.numpy as jnp
import numpy as np

import mfjax  # noqa: F401  (float64)
from mfjax.fracture import criteria as cr
from mfjax.fracture import geometry as g
from mfjax.fracture.growth import growth_step

SQUARE = jnp.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _cracks():
    # interior crack along 30° with two tips, and an edge crack from the left edge
    a = np.radians(30.0)
    d = np.array([np.cos(a), np.sin(a)])
    c0 = np.array([0.5, 0.3])
    return g.make_cracks([[c0 - 0.1 * d, c0 + 0.1 * d], [[0.0, 0.7], [0.2, 0.7]]],
                         tips=[(True, True), (False, True)], capacity=5), d


def test_directions_in_each_tip_frame():
    c, d = _cracks()
    K_I = jnp.array([[1.0, 1.0], [1.0, 1.0]])
    K_II = jnp.array([[0.0, 0.5], [0.0, -1.0]])
    out = growth_step(c, K_I, K_II, K_Ic=0.5, da=0.05)
    tips0, tips1 = g.tip_positions(c), g.tip_positions(out.cracks)
    np.testing.assert_array_equal(out.grew, [[True, True], [False, True]])
    # first end of crack 0: pure mode I → straight on along −d
    np.testing.assert_allclose(tips1[0, 0], tips0[0, 0] - 0.05 * d, atol=1e-15)
    # last end of crack 0: kinked by θ_c(1, 0.5) < 0 (clockwise) from +d
    th = float(cr.kink_angle(1.0, 0.5))
    a = np.radians(30.0) + th
    np.testing.assert_allclose(tips1[0, 1], tips0[0, 1] + 0.05 * np.array([np.cos(a), np.sin(a)]),
                               atol=1e-15)
    # edge crack, K_II < 0: kinks counter-clockwise (up) from +x
    th2 = float(cr.kink_angle(1.0, -1.0))
    assert th2 > 0
    np.testing.assert_allclose(tips1[1, 1], [0.2 + 0.05 * np.cos(th2), 0.7 + 0.05 * np.sin(th2)],
                               atol=1e-15)
    # the mouth (non-tip end) never moves
    np.testing.assert_allclose(tips1[1, 0], [0.0, 0.7])
    np.testing.assert_array_equal(out.cracks.n_vertices, [4, 3])
    # the new tip directions are the kinked directions
    np.testing.assert_allclose(g.tip_directions(out.cracks)[0, 1], [np.cos(a), np.sin(a)],
                               atol=1e-14)


def test_arrest_and_mixed_decisions():
    c, _ = _cracks()
    K_I = jnp.array([[0.3, 1.0], [9.0, 0.2]])
    K_II = jnp.zeros((2, 2))
    out = growth_step(c, K_I, K_II, K_Ic=0.5, da=0.05)
    np.testing.assert_array_equal(out.grew, [[False, True], [False, False]])
    np.testing.assert_array_equal(out.arrested, [[True, False], [False, True]])
    np.testing.assert_allclose(out.K_eq, [[0.3, 1.0], [0.0, 0.2]], atol=1e-15)
    np.testing.assert_array_equal(out.cracks.vertices[1], c.vertices[1])


def test_boundary_hit_stops_at_the_boundary_and_the_end_stops_being_a_tip():
    c = g.make_cracks([[[0.0, 0.5], [0.95, 0.5]]], tips=[(False, True)], capacity=4)
    out = growth_step(c, jnp.array([[0.0, 2.0]]), jnp.zeros((1, 2)), 1.0, 0.1, polygon=SQUARE)
    assert bool(out.hit_boundary[0, 1]) and bool(out.grew[0, 1])
    np.testing.assert_allclose(g.tip_positions(out.cracks)[0, 1], [1.0, 0.5], atol=1e-15)
    assert not bool(g.tip_mask(out.cracks)[0, 1])
    # the next step does nothing (no tip left)
    out2 = growth_step(out.cracks, jnp.array([[0.0, 2.0]]), jnp.zeros((1, 2)), 1.0, 0.1,
                       polygon=SQUARE)
    assert not bool(jnp.any(out2.grew))
    np.testing.assert_array_equal(out2.cracks.n_vertices, out.cracks.n_vertices)
    # inside the body: no hit
    out3 = growth_step(c, jnp.array([[0.0, 2.0]]), jnp.zeros((1, 2)), 1.0, 0.01, polygon=SQUARE)
    assert not bool(jnp.any(out3.hit_boundary))


def test_overflow_is_flagged_and_nothing_is_truncated():
    c = g.make_cracks([[[0.2, 0.5], [0.3, 0.5]]], capacity=3)
    out = growth_step(c, jnp.array([[1.0, 1.0]]), jnp.zeros((1, 2)), 0.5, 0.01)
    assert bool(out.overflow[0]) and not bool(jnp.any(out.grew))
    np.testing.assert_array_equal(out.cracks.vertices, c.vertices)


def test_loop_under_jit_compiles_once_and_is_differentiable():
    traces = []

    @jax.jit
    def step(cracks, KII):
        traces.append(1)
        K_I = jnp.ones((1, 2))
        return growth_step(cracks, K_I, jnp.stack([jnp.zeros(()), KII])[None], 0.5, 0.02,
                           polygon=SQUARE).cracks

    c = g.make_cracks([[[0.4, 0.5], [0.5, 0.5]]], tips=[(False, True)], capacity=16)
    for k in range(5):
        c = step(c, jnp.asarray(0.1 * k))
    assert len(traces) == 1 and int(c.n_vertices[0]) == 7

    def tip_y(KII):
        cc = g.make_cracks([[[0.4, 0.5], [0.5, 0.5]]], tips=[(False, True)], capacity=4)
        out = growth_step(cc, jnp.ones((1, 2)), jnp.stack([0.0, KII])[None], 0.5, 0.02)
        return g.tip_positions(out.cracks)[0, 1, 1]
    for k in (0.0, 0.3):
        gr = jax.grad(tip_y)(k)
        fd = (tip_y(k + 1e-6) - tip_y(k - 1e-6)) / 2e-6
        np.testing.assert_allclose(gr, fd, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(jax.grad(tip_y)(0.0), 0.02 * (-2.0), rtol=1e-12)  # dθ/dK_II = −2/K_I


def test_rankine_initiation_and_seed_crack():
    from mfjax.fracture.growth import rankine_initiation, seed_crack
    pts = jnp.array([[0.1, 0.1], [0.5, 0.2], [0.9, 0.9]])
    a = 0.3  # σ_1 direction at the hot spot
    c, s = np.cos(a), np.sin(a)
    s1 = jnp.array([1e6, 3e6, 2e6])
    sig = jnp.stack([s1 * c * c, s1 * s * s, s1 * s * c], -1)  # uniaxial along angle a
    i, exceeded, ang = rankine_initiation(pts, sig, 2.5e6)
    assert int(i) == 1 and bool(exceeded)
    np.testing.assert_allclose(ang, a + np.pi / 2, rtol=1e-12)
    assert not bool(rankine_initiation(pts, sig, 3.5e6)[1])
    cr0 = seed_crack(pts[i], ang, 0.02, capacity=8)
    np.testing.assert_allclose(g.crack_lengths(cr0), [0.02], rtol=1e-13)
    np.testing.assert_allclose(cr0.vertices[0, :2].mean(0), pts[1], atol=1e-15)
    seg = cr0.vertices[0, 1] - cr0.vertices[0, 0]
    np.testing.assert_allclose(np.dot(seg, [c, s]), 0.0, atol=1e-15)  # normal to σ_1
    assert cr0.vertices.shape == (1, 8, 2) and bool(jnp.all(g.tip_mask(cr0)))
    # edge crack from a boundary point into the body
    ce = seed_crack(jnp.array([0.0, 0.5]), jnp.pi, 0.05, capacity=4, inward=jnp.array([1.0, 0]))
    np.testing.assert_allclose(g.tip_positions(ce)[0], [[0.0, 0.5], [0.05, 0.5]], atol=1e-15)
    np.testing.assert_array_equal(g.tip_mask(ce), [[False, True]])
