"""Shared assertion of the tests that hold a scene-built EFG problem equal to one built by
hand (the validation cases run the shipped scenes; these tests show nothing else changed)."""
import numpy as np

from mfjax.efg.boundary import traction_values


def assert_same_problem(prob, hand, cracks, hand_cracks, params, traction_atol=0.0):
    """The same nodes, domain quadrature, crack, plane/basis/modifier, and per boundary
    the same points (up to the edge's direction), support lists and traction values."""
    np.testing.assert_allclose(prob.nodes, hand.nodes, rtol=0, atol=1e-12)
    np.testing.assert_allclose(prob.quad.x, hand.quad.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(prob.quad.w, hand.quad.w, rtol=1e-12)
    np.testing.assert_array_equal(np.asarray(cracks.vertices)[:, :2],
                                  np.asarray(hand_cracks.vertices)[:, :2])
    np.testing.assert_array_equal(np.asarray(cracks.is_tip), np.asarray(hand_cracks.is_tip))
    assert (prob.plane, prob.basis, type(prob.distance_fn)) == \
        (hand.plane, hand.basis, type(hand.distance_fn))
    n_tr = len(hand.tractions)
    pairs = list(zip(prob.tractions + prob.points, hand.tractions + hand.points, strict=True))
    for k, (a, b) in enumerate(pairs):
        oa, ob = np.lexsort(a.quad.x.T), np.lexsort(b.quad.x.T)
        np.testing.assert_allclose(a.quad.x[oa], b.quad.x[ob], atol=1e-12)
        np.testing.assert_allclose(a.quad.w[oa], b.quad.w[ob], rtol=1e-12)
        np.testing.assert_array_equal(a.idx[oa], b.idx[ob])
        if k < n_tr:
            np.testing.assert_allclose(np.asarray(traction_values(a, params, {}))[oa],
                                       np.asarray(traction_values(b, params, {}))[ob],
                                       rtol=1e-12, atol=traction_atol)
