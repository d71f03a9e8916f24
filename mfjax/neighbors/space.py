"""Periodic boxes: the one minimum-image displacement and the one wrap of the package.

Every periodic computation (neighbour grid, Verlet skin test, SPH pair displacements,
probes, the integrators' position wrap, the O(N²) reference search) goes through these two
functions, so the box convention lives in one place: the box is [lo, lo + L) per axis,
``periodic`` a per-axis tuple of bools (static), L the box lengths.

- ``minimum_image(d, box_length, periodic)``: d − L·round(d/L) on periodic axes
  (valid for |d| < 3L/2; neighbours are within L/2 by the grid's 3-cell minimum);
- ``minimum_image_axis(d, length)``: the same for one periodic axis (component-split
  arrays, e.g. the SPH [m, K] slabs);
- ``wrap(x, lo, box_length, periodic)``: lo + (x − lo) mod L on periodic axes;
- ``wrap_offset(xr, box_length, periodic)``: (x − lo) already taken, wrapped into [0, L).

``xp`` selects the array module (``jax.numpy`` default, ``numpy`` on the host); with no
periodic axis the input is returned unchanged (a static no-op, nothing traced).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

__all__ = ["minimum_image", "minimum_image_axis", "wrap", "wrap_offset"]


def _per(periodic, ndim):
    per = np.zeros(ndim, bool) if periodic is None else np.asarray(periodic, bool)
    return per


def minimum_image(d, box_length, periodic, xp=jnp):
    """d [..., dim] → minimum-image displacement on the periodic axes."""
    per = _per(periodic, np.shape(d)[-1])
    if not per.any():
        return d
    L = xp.asarray(box_length, dtype=d.dtype)
    return xp.where(xp.asarray(per), d - L * xp.round(d / L), d)


def minimum_image_axis(d, length, xp=jnp):
    """Minimum image of one periodic component d (any shape) on an axis of ``length``."""
    L = xp.asarray(length, dtype=d.dtype)
    return d - L * xp.round(d / L)


def wrap_offset(xr, box_length, periodic, xp=jnp):
    """Offsets from the box origin xr [..., dim] wrapped into [0, L) on periodic axes."""
    per = _per(periodic, np.shape(xr)[-1])
    if not per.any():
        return xr
    L = xp.asarray(box_length, dtype=xr.dtype)
    return xp.where(per, xp.mod(xr, L), xr)


def wrap(x, lo, box_length, periodic, xp=jnp):
    """Positions x [..., dim] wrapped into [lo, lo + L) on periodic axes."""
    per = _per(periodic, np.shape(x)[-1])
    if not per.any():
        return x
    lo_ = xp.asarray(lo, dtype=x.dtype)
    L = xp.asarray(box_length, dtype=x.dtype)
    return xp.where(per, lo_ + xp.mod(x - lo_, L), x)
