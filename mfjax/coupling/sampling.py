"""Fluid pressure at points on a wall (the sampling of seed 5.7), one mechanism for the coupled
run and the rigid-dam validation.

Seed 5.7 samples the interface pressure with the SPH interpolant P_n = Σ_j p_j m_j W_nj / ρ_j.
On a wall the kernel support is one-sided: even Shepard-normalised (zeroth order), the
estimate is the pressure at the centroid of the fluid inside the support, ≈ h/3 into the
fluid — with a face-normal gradient of ρ a_h (earthquake) and the vertical hydrostatic one
near the bed that is 2.6 kPa low at a_h = 10 m/s² (measured, dam_reservoir_rigid). A
**linear MLS fit** (mfjax.mls, cubic-spline weight, support ``radius``) reproduces linear
fields exactly, so a one-sided support adds no such bias. That fit is what is used here.

- :func:`make_face_sampler` (jit-able): pressures at fixed points from a fixed *candidate*
  set of fluid rows (the fluid near the face, :func:`select_candidates`), with a
  ``wet`` mask: points with fewer than ``min_count`` fluid particles in range (above the
  free surface) read 0 — the dry face carries no load. The coupled cycle adds the hybrid
  rows (wall particles behind the face, Adami pressures) to the fit: the support is then
  two-sided, and the face value is the one the SPH wall force sees (mfjax.coupling.staggered).
- :func:`candidates_exhausted` (jit-able): whether a fluid particle outside the candidate
  set has come within ``radius`` of the face (the set is then too small: a re-allocation,
  like a neighbour-list overflow).
- :func:`face_pressure` (host convenience): the same fit over all given particles.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, require

__all__ = ["FaceSample", "make_face_sampler", "select_candidates", "candidates_exhausted",
           "segment_distance", "face_pressure"]


class FaceSample(NamedTuple):
    """p [m] pressure [Pa] at the points (0 where dry); wet [m] bool; status [m] int32
    (MLS flags at wet points)."""

    p: jax.Array
    wet: jax.Array
    status: jax.Array


def make_face_sampler(points, radius: float, min_count: int = 6, basis: str = "linear"):
    """``sample(xc [K, 2], pc [K], valid [K], counts=None) -> FaceSample`` at fixed
    ``points [m, 2]`` [m] by a linear MLS fit of the candidates' pressures (support
    ``radius`` [m], cubic-spline weight). ``valid`` masks padded candidate rows; ``counts``
    [K] bool (default ``valid``): the candidates the wet test counts (the fluid ones, when
    wall particles take part in the fit). Differentiable in xc and pc."""
    from ..mls.shape import make_shape_functions

    pts = np.asarray(points, float).reshape(-1, 2)
    require(pts.shape[0] > 0 and np.all(np.isfinite(pts)), "points", pts.shape,
            "[m >= 1, 2] finite")
    require(np.isfinite(radius) and radius > 0, "radius", radius, "> 0 [m]")
    require(int(min_count) >= 3, "min_count", min_count, ">= 3 (a linear fit needs 3)")
    phi_fn = make_shape_functions(basis, "cubic_spline", derivatives=0)
    P = jnp.asarray(pts)

    def sample(xc, pc, valid, counts=None) -> FaceSample:
        K = xc.shape[0]
        r2 = jnp.sum((P[:, None, :] - xc[None, :, :]) ** 2, -1)
        near = (valid if counts is None else counts & valid)[None, :] & (r2 < radius * radius)
        count = jnp.sum(near, 1)
        wet = count >= int(min_count)
        # each point sees every candidate (sentinel K for padding); the MLS masks r >= d
        idx = jnp.where(valid[None, :], jnp.arange(K, dtype=jnp.int32)[None, :], K)
        idx = jnp.broadcast_to(idx, (P.shape[0], K))
        # dry points get a dummy support (the first candidates' positions) so the moment
        # matrix stays regular and no NaN reaches a gradient (double-where, DESIGN rule 6)
        Pq = jnp.where(wet[:, None], P, xc[0][None, :] + 0.0 * P)
        sd = phi_fn(Pq, xc, jnp.full((K,), radius, xc.dtype), idx, None)
        val = jnp.sum(jnp.where(idx < K, sd.phi, 0.0) * pc[jnp.minimum(idx, K - 1)], 1)
        return FaceSample(jnp.where(wet, val, 0.0), wet,
                          jnp.where(wet, sd.status, 0).astype(jnp.int32))

    return sample


def segment_distance(x, polyline):
    """Distance [n] of points ``x [n, 2]`` to a polyline ``[k, 2]`` (jit-able)."""
    pl = jnp.asarray(polyline)
    a, b = pl[:-1], pl[1:]
    ab = b - a
    L2 = jnp.maximum(jnp.sum(ab * ab, -1), 1e-300)
    t = jnp.clip(jnp.einsum("nsi,si->ns", x[:, None, :] - a[None], ab) / L2, 0.0, 1.0)
    c = a[None] + t[..., None] * ab[None]
    d2 = jnp.sum((x[:, None, :] - c) ** 2, -1)
    return jnp.sqrt(jnp.maximum(jnp.min(d2, 1), 0.0))


def select_candidates(x, fluid, polyline, reach: float, capacity: int | None = None):
    """Host: rows [K] int32 of the fluid particles within ``reach`` [m] of the face polyline
    (padded with the sentinel n to ``capacity``; default the count × 1.25 + 16)."""
    x = np.asarray(x, float)
    fluid = np.asarray(fluid, bool)
    d = np.asarray(segment_distance(jnp.asarray(x), polyline))
    rows = np.nonzero(fluid & (d < reach))[0].astype(np.int32)
    cap = int(capacity) if capacity is not None else int(len(rows) * 1.25) + 16
    if len(rows) > cap:
        raise ConfigError("coupling.candidates", len(rows), f"<= capacity {cap}")
    return np.concatenate([rows, np.full(cap - len(rows), x.shape[0], np.int32)])


def candidates_exhausted(x, fluid, cand, polyline, radius: float):
    """Whether a fluid particle not in ``cand [K]`` (sentinel n) lies within ``radius``
    of the face: the sampled pressure could then miss it (jit-able bool [])."""
    n = x.shape[0]
    inset = jnp.zeros((n + 1,), bool).at[cand].set(True)[:n]
    d = segment_distance(x, polyline)
    return jnp.any(fluid & ~inset & (d < radius))


def face_pressure(x, p, points, radius: float, min_count: int = 6):
    """Host: linear-MLS pressure [m] (numpy) at ``points`` from particles ``x [N, 2]``,
    ``p [N]`` (all rows used; dry points 0). Raises RuntimeError on a singular fit."""
    x = jnp.asarray(np.asarray(x, float))
    s = make_face_sampler(points, radius, min_count)(x, jnp.asarray(np.asarray(p, float)),
                                                       jnp.ones(x.shape[0], bool))
    st = np.asarray(s.status)
    if np.any(st != 0):
        raise RuntimeError(f"face probe: singular MLS moment matrix at "
                           f"{np.asarray(points)[st != 0][:3]}")
    return np.asarray(s.p)
