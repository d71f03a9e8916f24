"""Crack geometry arrays (mfjax.fracture.geometry): tips, frames, crossing test, growth
without shape changes, overflow flag, re-entrant corners."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.fracture import geometry as g


def _two():
    # an interior kinked crack (two tips) and an edge crack (tip at the last vertex)
    return g.make_cracks([[[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]], [[0.0, 2.0], [0.5, 2.0]]],
                         tips=[(True, True), (False, True)], capacity=6)


def test_make_cracks_layout_and_errors():
    c = _two()
    assert c.vertices.shape == (2, 6, 2) and c.n_vertices.tolist() == [3, 2]
    np.testing.assert_array_equal(c.vertices[1, 2:], np.tile([0.5, 2.0], (4, 1)))
    with pytest.raises(ConfigError, match=r"cracks\[0\].vertices"):
        g.make_cracks([[[0.0, 0.0]]])
    with pytest.raises(ConfigError, match=r"cracks\[1\].vertices"):
        g.make_cracks([[[0, 0], [1, 0]], [[0, 0], [0, 0]]])
    with pytest.raises(ConfigError, match="capacity"):
        g.make_cracks([[[0, 0], [1, 0], [2, 0]]], capacity=2)
    with pytest.raises(ConfigError, match="tips"):
        g.make_cracks([[[0, 0], [1, 0]]], tips=[(1, 0)])
    with pytest.raises(ConfigError, match="vertices"):
        g.make_cracks([[[0, 0], [np.nan, 0]]])


def test_tip_positions_directions_and_frame():
    c = _two()
    np.testing.assert_allclose(g.tip_positions(c)[0], [[0, 0], [2, 1]])
    np.testing.assert_allclose(g.tip_positions(c)[1], [[0, 2], [0.5, 2]])
    d = g.tip_directions(c)
    np.testing.assert_allclose(d[0, 0], [-1, 0])
    np.testing.assert_allclose(d[0, 1], np.array([1, 1]) / np.sqrt(2), rtol=1e-14)
    np.testing.assert_array_equal(g.tip_mask(c), [[True, True], [False, True]])
    R = g.tip_frame(d[0, 1])
    np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-15)
    assert np.isclose(np.linalg.det(R), 1.0)
    x = jnp.array([[3.0, 1.5], [1.0, 4.0]])
    xl = g.to_tip_frame(x, g.tip_positions(c)[0, 1], d[0, 1])
    np.testing.assert_allclose(g.from_tip_frame(xl, g.tip_positions(c)[0, 1], d[0, 1]), x,
                               atol=1e-14)
    # a point straight ahead of the tip is at θ = 0, one on the crack behind it at θ = π
    ahead = g.to_tip_frame(jnp.array([2.5, 1.5]), jnp.array([2.0, 1.0]), d[0, 1])
    np.testing.assert_allclose(ahead, [np.sqrt(0.5), 0.0], atol=1e-15)
    assert np.isclose(float(g.crack_lengths(c)[0]), 1.0 + np.sqrt(2.0))


@pytest.mark.parametrize("p,q,a,b,expect", [
    ([0, -1], [0, 1], [-1, 0], [1, 0], (True, 0.5, 0.5)),
    ([0.25, -1], [0.25, 3], [0, 0], [1, 0], (True, 0.25, 0.25)),
    ([2, -1], [2, 1], [-1, 0], [1, 0], (False, 0, 0)),  # line misses the segment
    ([0, -1], [0, -0.5], [-1, 0], [1, 0], (False, 0, 0)),  # segment stops short
    ([-1, 0], [1, 0], [-1, 0], [1, 0], (False, 0, 0)),  # collinear
    ([0, 0], [0, 1], [-1, 0], [1, 0], (False, 0, 0)),  # endpoint on the crack line
    ([0, -1], [1, 1], [0, 0.5], [2, -0.5], (True, 0.6, 0.3)),
])
def test_segment_intersection_cases(p, q, a, b, expect):
    c, t, u = g.segment_intersection(*(jnp.asarray(v, float) for v in (p, q, a, b)))
    assert bool(c) == expect[0]
    np.testing.assert_allclose([t, u], expect[1:], atol=1e-15)


def test_line_through_polyline_vertex_is_seen_once():
    # V-shaped crack; a line exactly through its middle vertex must not slip through
    c = g.make_cracks([[[-1.0, 1.0], [0.0, 0.0], [1.0, 1.0]]], capacity=3)
    cr, _, _ = g.crack_crossings(c, jnp.array([-1.0, 0.0]), jnp.array([1.0, 0.0]))
    assert int(cr.sum()) == 2  # touches at the vertex: both sides above → counted twice
    c = g.make_cracks([[[-1.0, 1.0], [0.0, 0.0], [1.0, -1.0]]], capacity=3)
    for p, q in [([-1.0, -1.0], [1.0, 1.0]), ([1.0, 1.0], [-1.0, -1.0]),
                 ([0.0, -1.0], [0.0, 1.0])]:
        cr, _, _ = g.crack_crossings(c, jnp.array(p), jnp.array(q))
        assert int(cr.sum()) == 1 and bool(g.crosses_any(c, jnp.array(p), jnp.array(q)))


def test_intersection_gradients_finite_and_match_fd():
    f = lambda p: g.segment_intersection(p, jnp.array([0.3, 1.0]), jnp.array([-1.0, 0.1]),  # noqa
                                         jnp.array([1.0, -0.2]))[1]
    p = jnp.array([0.1, -1.0])
    gr = jax.grad(f)(p)
    h = 1e-6
    fd = [(f(p + h * e) - f(p - h * e)) / (2 * h) for e in jnp.eye(2)]
    np.testing.assert_allclose(gr, fd, rtol=1e-7)
    # degenerate inputs: zero-length segments, coincident points -> finite zero gradients
    z = jnp.zeros(2)
    for args in [(z, z, z, z), (z, z, jnp.array([-1.0, 0]), jnp.array([1.0, 0])),
                 (jnp.array([0, -1.0]), jnp.array([0, 1.0]), z, z)]:
        gg = jax.grad(lambda *a: g.segment_intersection(*a)[1] + g.segment_intersection(*a)[2],
                      argnums=(0, 1, 2, 3))(*args)
        assert all(np.all(np.isfinite(x)) for x in gg)


def test_advance_tips_writes_values_not_shapes():
    c = _two()
    new = jnp.array([[[-0.5, -0.1], [2.5, 1.2]], [[0, 0], [0.9, 2.1]]])
    out, ovf = g.advance_tips(c, new, jnp.array([[True, True], [False, True]]))
    assert not bool(jnp.any(ovf))
    assert out.vertices.shape == c.vertices.shape
    np.testing.assert_array_equal(out.n_vertices, [5, 3])
    np.testing.assert_allclose(out.vertices[0, :5],
                               [[-0.5, -0.1], [0, 0], [1, 0], [2, 1], [2.5, 1.2]])
    np.testing.assert_allclose(out.vertices[1, :3], [[0, 2], [0.5, 2], [0.9, 2.1]])
    np.testing.assert_allclose(g.tip_positions(out)[0], [[-0.5, -0.1], [2.5, 1.2]])
    # padding repeats the last vertex
    np.testing.assert_allclose(out.vertices[0, 5], [2.5, 1.2])
    # the non-tip (mouth) end of the edge crack cannot grow
    out2, _ = g.advance_tips(c, new, jnp.array([[False, False], [True, False]]))
    np.testing.assert_array_equal(out2.n_vertices, [3, 3])  # grow flag is honoured as given
    # (tip_mask is the caller's filter; growth_step applies it)


def test_overflow_leaves_crack_unchanged_and_is_flagged():
    c = g.make_cracks([[[0.0, 0.0], [1.0, 0.0]]], capacity=3)
    c1, o1 = g.append_tip(c, 0, 1, jnp.array([2.0, 0.0]))
    assert not bool(o1) and int(c1.n_vertices[0]) == 3
    c2, o2 = g.append_tip(c1, 0, 1, jnp.array([3.0, 0.0]))
    assert bool(o2)
    np.testing.assert_array_equal(c2.vertices, c1.vertices)
    np.testing.assert_array_equal(c2.n_vertices, c1.n_vertices)


def test_growth_under_jit_compiles_once_and_is_differentiable():
    traces = []

    @jax.jit
    def step(cr, pt):
        traces.append(1)
        return g.append_tip(cr, 0, 1, pt)[0]

    c = g.make_cracks([[[0.0, 0.0], [1.0, 0.0]]], capacity=8)
    for k in range(4):
        c = step(c, jnp.array([2.0 + k, 0.1 * k]))
    assert len(traces) == 1 and int(c.n_vertices[0]) == 6
    # crack length after one increment is differentiable in the new point
    c0 = g.make_cracks([[[0.0, 0.0], [1.0, 0.0]]], capacity=4)
    L = lambda p: g.crack_lengths(g.append_tip(c0, 0, 1, p)[0])[0]  # noqa: E731
    p = jnp.array([1.6, 0.8])
    np.testing.assert_allclose(jax.grad(L)(p), np.array([0.6, 0.8]) / 1.0, rtol=1e-14)


def test_reentrant_corners_of_l_shape():
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)  # corner (1, 1)
    c = g.reentrant_corners(L)
    assert c.vertices.shape[0] == 2
    np.testing.assert_allclose(g.tip_positions(c)[:, 1], [[1, 1], [1, 1]])
    np.testing.assert_array_equal(g.tip_mask(c), [[False, True], [False, True]])
    # a pair of points in the two arms whose line leaves the body crosses a corner edge
    assert bool(g.crosses_any(c, jnp.array([1.8, 0.9]), jnp.array([0.9, 1.8])))
    assert not bool(g.crosses_any(c, jnp.array([0.8, 0.9]), jnp.array([0.9, 0.8])))
    # a convex polygon has none
    sq = g.reentrant_corners(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    assert int(sq.n_vertices.sum()) == 0


def test_first_polygon_hit():
    sq = jnp.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    hit, t = g.first_polygon_hit(jnp.array([0.5, 0.5]), jnp.array([1.5, 0.5]), sq)
    assert bool(hit) and np.isclose(float(t), 0.5)
    hit, t = g.first_polygon_hit(jnp.array([0.5, 0.5]), jnp.array([0.7, 0.5]), sq)
    assert not bool(hit) and float(t) == 1.0


def test_sif_domain_ok():
    sq = jnp.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    c = g.make_cracks([[[0.0, 1.0], [0.6, 1.0], [0.9, 1.2]], [[1.5, 0.2], [1.5, 0.5]]],
                      tips=[(False, True), (True, True)], capacity=6)
    # last tip of crack 0, (0.9, 1.2): tip segment length √0.13 ≈ 0.361, the earlier
    # segment of the same crack is 0.361 away (its end, the kink), crack 1 ≈ 1.17 away
    assert bool(g.sif_domain_ok(c, 0, 1, 0.3, sq))
    assert not bool(g.sif_domain_ok(c, 0, 1, 0.37))  # disc reaches past the kink
    # first tip of crack 1, (1.5, 0.2): 0.2 from the bottom edge of the body
    assert not bool(g.sif_domain_ok(c, 1, 0, 0.25, sq))  # tip (1.5, 0.2) near the bottom
    assert bool(g.sif_domain_ok(c, 1, 0, 0.15, sq))


def test_tip_rosette():
    tip, d = jnp.array([0.3, 0.4]), jnp.array([0.0, 1.0])
    x = g.tip_rosette(tip, d, [0.01, 0.02], 8)
    assert x.shape == (16, 2)
    np.testing.assert_allclose(np.linalg.norm(x - tip, axis=1), np.repeat([0.01, 0.02], 8),
                               rtol=1e-13)
    xl = g.to_tip_frame(x, tip, d)
    th = np.arctan2(xl[:, 1], xl[:, 0])
    assert np.all(np.abs(np.abs(th) - np.pi) > 0.1)  # nothing on the faces
    f = lambda t: g.tip_rosette(t, d, [0.01], 4).sum()  # noqa: E731
    np.testing.assert_allclose(jax.grad(f)(tip), [4.0, 4.0], rtol=1e-14)
