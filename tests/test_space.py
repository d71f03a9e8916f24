"""The one periodic-box module: minimum image and wrap against direct numpy formulas."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from mfjax.neighbors import minimum_image, minimum_image_axis, wrap


def test_minimum_image_and_wrap_match_the_periodic_box():
    rng = np.random.default_rng(0)
    L = np.array([2.0, 3.0])
    lo = np.array([-1.0, 0.5])
    per = (True, False)
    x = lo + rng.uniform(-2.0, 3.0, (200, 2)) * L
    d = rng.uniform(-1.4, 1.4, (200, 2)) * L
    mi = np.asarray(minimum_image(jnp.asarray(d), L, per))
    # periodic axis: the image in [-L/2, L/2] that differs from d by a whole number of L
    assert np.all(np.abs(mi[:, 0]) <= L[0] / 2 + 1e-12)
    k = (d[:, 0] - mi[:, 0]) / L[0]
    np.testing.assert_allclose(k, np.round(k), atol=1e-12)
    np.testing.assert_array_equal(mi[:, 1], d[:, 1])  # non-periodic axis untouched
    np.testing.assert_array_equal(np.asarray(minimum_image_axis(jnp.asarray(d[:, 0]), L[0])),
                                  mi[:, 0])
    np.testing.assert_array_equal(minimum_image(d, L, per, xp=np), mi)
    w = np.asarray(wrap(jnp.asarray(x), lo, L, per))
    assert np.all((w[:, 0] >= lo[0]) & (w[:, 0] < lo[0] + L[0]))
    k = (x[:, 0] - w[:, 0]) / L[0]
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    np.testing.assert_array_equal(w[:, 1], x[:, 1])
    assert minimum_image(d, L, (False, False)) is d  # static no-op without periodic axes
