"""SPH probes: field interpolation at arbitrary points, water-level gauges, surge fronts and
free-surface detection. Pure, jit-able functions of particle arrays (seed §4.8, 4.29–4.33, 4.85).

Interpolation (seed 4.29–4.33): at a point x_n,

    ρ_n = Σ_j m_j W(x_n − x_j, h)                         (4.29 / 4.31, "summation density")
    A_n = Σ_j A_j (m_j/ρ_j) W(x_n − x_j, h)               (4.30 / 4.32)
    A_n^S = Σ_j A_j V_j W_nj / Σ_j V_j W_nj,  V_j = m_j/ρ_j  (Shepard normalisation)

The plain estimate (4.32) is only consistent where the kernel support is full: the
"kernel sum" (colour function) c_n = Σ_j V_j W_nj equals 1 inside the fluid but drops to ≈ ½
at a flat free surface and at a wall without ghost particles, so unnormalised A_n is
*halved* there (a pressure probe on a dam face would read half the pressure). Dividing by
c_n (Shepard 1968) restores zeroth-order consistency — constants are reproduced exactly
wherever at least one particle is in range — which is why ``shepard=True`` is the default
for probes near walls and surfaces. Only *fluid* particles contribute (``fluid`` mask):
wall/ghost particles carry boundary values that are not fluid data.

Water level (gauge): the height of the free surface above a point x_g is found, like the
DualSPHysics ``GaugeSwl`` (which marches along a line and reports where the interpolated
mass drops below a limit), from the colour function c(y) = Σ_j V_j W((x_g, y) − x_j)
sampled on a vertical line: the surface is the height where c crosses ½ (a half-filled
kernel), linearly interpolated between samples. For particles on a lattice filling
y ≤ H (particle rows at dx/2, 3dx/2, …) this recovers the continuum surface H, not the
top particle row.

Free surface particles: (a) the seed's density criterion ρ_i < ½ρ0 (4.85) — it needs the
*summation* density Σ m_j W_ij (a continuity-equation density stays ≈ ρ0 at the surface
and never triggers it), and at ½ρ0 it flags only particles with a half-empty support;
(b) the divergence of position ∇·r_i = Σ_j V_j (x_j − x_i)·∇_i W_ij, which equals the
dimension d in the bulk and drops to ≈ d/2 at a surface; a particle is at the surface
when ∇·r < threshold (Lee et al. 2008, J. Comput. Phys. 227: 1.5 in 2-D, 2.4 in 3-D).
Wall particles should be *included* as neighbours for (b) (so fluid along a wall is not
flagged) and are never flagged themselves.

Neighbour lists: every function takes ``idx`` [m, K] (sentinel = number of particles) as
produced by :func:`mfjax.neighbors.query` / ``update``, or ``idx=None`` for a dense sum over
all particles (exact, O(m·N), fine for gauges and tests). ``spec`` (a ``GridSpec``) gives
minimum-image displacements on periodic axes; ``None`` means plain differences.
Shapes: particles x [N, d], mass/rho [N], fields [N] or [N, k]; points [m, d].
"""
from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..errors import require
from ..kernels.base import Kernel, safe_norm
from ..neighbors.grid import displacement

__all__ = ["ProbeResult", "kernel_sum", "summation_density", "interpolate", "pressure_probe",
           "water_level", "surge_front", "free_surface_density", "position_divergence",
           "free_surface_divergence"]


class ProbeResult(NamedTuple):
    """values [m] or [m, k]: interpolated field; kernel_sum [m]: Σ V_j W_nj (colour, 1 in the
    bulk, ≈ ½ at a flat surface, 0 away from the fluid); n_contrib [m] int32: particles with
    W_nj > 0. Values at a point with no contributing particle are 0 (check ``n_contrib``)."""

    values: jax.Array
    kernel_sum: jax.Array
    n_contrib: jax.Array


# ------------------------------------------------------------------------------------------
# gathering
# ------------------------------------------------------------------------------------------
def _disp(spec, xi, xj):
    if spec is None:
        return xi - xj
    return displacement(spec, xi, xj)


def _gather(points, x, idx, mask, spec):
    """Displacements points−x_j [m, K, d], neighbour indices [m, K] (safe) and validity [m, K]."""
    n = x.shape[0]
    if idx is None:
        idx = jnp.broadcast_to(jnp.arange(n, dtype=jnp.int32), (points.shape[0], n))
    valid = idx < n
    j = jnp.where(valid, idx, 0)
    if mask is not None:
        valid = valid & mask[j]
    d = _disp(spec, points[:, None, :], x[j])
    return d, j, valid


def _weights(kernel: Kernel, h, d, valid):
    r = safe_norm(d)
    return jnp.where(valid, kernel.w(r, h), 0.0)


# ------------------------------------------------------------------------------------------
# interpolation (4.29–4.33)
# ------------------------------------------------------------------------------------------
@partial(jax.jit, static_argnames=("kernel", "spec"))
def kernel_sum(points, x, mass, rho, kernel: Kernel, h, idx=None, fluid=None, spec=None):
    """Colour function c_n = Σ_j (m_j/ρ_j) W(x_n − x_j, h) [m] (dimensionless)."""
    d, j, valid = _gather(jnp.asarray(points), x, idx, fluid, spec)
    w = _weights(kernel, h, d, valid)
    return jnp.sum(w * (mass / rho)[j], axis=1)


@partial(jax.jit, static_argnames=("kernel", "spec"))
def summation_density(points, x, mass, kernel: Kernel, h, idx=None, fluid=None, spec=None):
    """ρ_n = Σ_j m_j W(x_n − x_j, h) [kg/m^d] at points [m, d] (seed 4.29/4.31)."""
    d, j, valid = _gather(jnp.asarray(points), x, idx, fluid, spec)
    w = _weights(kernel, h, d, valid)
    return jnp.sum(w * mass[j], axis=1)


@partial(jax.jit, static_argnames=("kernel", "shepard", "spec"))
def interpolate(points, x, mass, rho, field, kernel: Kernel, h, idx=None, fluid=None,
                shepard: bool = True, spec=None) -> ProbeResult:
    """Field A at points [m, d]: A_n = Σ A_j (m_j/ρ_j) W_nj (4.32), Shepard-normalised by
    default (see module docstring). field: [N] or [N, k]. Differentiable in x, mass, rho,
    field and points; NaN-free where no particle contributes (value 0 there)."""
    points = jnp.asarray(points)
    d, j, valid = _gather(points, x, idx, fluid, spec)
    w = _weights(kernel, h, d, valid) * (mass / rho)[j]  # V_j W_nj [m, K]
    c = jnp.sum(w, axis=1)
    f = field[j]
    num = jnp.einsum("mk,mk...->m...", w, f)
    if shepard:
        ok = c > 0
        cs = jnp.where(ok, c, 1.0)
        num = jnp.where(ok.reshape(ok.shape + (1,) * (num.ndim - 1)),
                        num / cs.reshape(cs.shape + (1,) * (num.ndim - 1)), 0.0)
    return ProbeResult(num, c, jnp.sum(valid & (w > 0), axis=1).astype(jnp.int32))


def pressure_probe(points, x, mass, rho, p, kernel: Kernel, h, idx=None, fluid=None,
                   spec=None) -> jax.Array:
    """Pressure [Pa] at points [m, d]: Shepard-normalised (4.32/5.7 with normalisation), so a
    probe on a wall or near the surface is not biased by the missing half of the support."""
    return interpolate(points, x, mass, rho, p, kernel, h, idx, fluid, True, spec).values


# ------------------------------------------------------------------------------------------
# gauges
# ------------------------------------------------------------------------------------------
def water_level(x_gauges, y_lo: float, y_hi: float, n_samples: int, x, mass, rho,
                kernel: Kernel, h, fluid=None, level: float = 0.5, from_bottom: bool = False,
                spec=None, mirror_x: float | None = None):
    """Free-surface height [m] above each gauge abscissa x_gauges [g] (2-D, y vertical).

    Samples c(y) = Σ V_j W on n_samples heights in [y_lo, y_hi] and returns the height where
    c crosses ``level`` (½ = half-filled kernel), linearly interpolated. ``from_bottom=False``
    takes the highest up→down crossing (DualSPHysics-like: the uppermost fluid at the gauge,
    splashes included); ``True`` the first drop below ``level`` going up from y_lo (the top of
    the water column connected to the bed, ignoring airborne droplets above). Returns y_lo
    where c < level at all samples (dry) and y_hi where c ≥ level at the top sample
    (the line is too short). Dense sum over all particles (O(g·n_samples·N)).

    mirror_x: abscissa of a vertical wall (method of images). Fluid particles are reflected
    about x = mirror_x so a gauge on or next to the wall sees a full kernel support; without
    it the fluid-only colour function at the wall is ≈ ½ even under water and the ½-crossing
    would report the surface far too low. Exact for a free-slip wall, which is what the
    residual column height at a back wall needs.
    """
    require(int(n_samples) >= 2, "n_samples", n_samples, "an integer >= 2")
    require(float(y_hi) > float(y_lo), "y_hi", y_hi, f"> y_lo = {y_lo}")
    return _water_level(x_gauges, float(y_lo), float(y_hi), int(n_samples), x, mass, rho,
                        kernel, h, fluid, level, bool(from_bottom), spec,
                        None if mirror_x is None else float(mirror_x))


@partial(jax.jit, static_argnames=("y_lo", "y_hi", "n_samples", "kernel", "from_bottom",
                                   "spec", "mirror_x"))
def _water_level(x_gauges, y_lo, y_hi, n_samples, x, mass, rho, kernel, h, fluid, level,
                 from_bottom, spec, mirror_x):
    if mirror_x is not None:
        xm = x.at[:, 0].set(2.0 * mirror_x - x[:, 0])
        x = jnp.concatenate([x, xm])
        mass = jnp.concatenate([mass, mass])
        rho = jnp.concatenate([rho, rho])
        fluid = None if fluid is None else jnp.concatenate([fluid, fluid])
    xg = jnp.atleast_1d(jnp.asarray(x_gauges, dtype=x.dtype))
    ys = jnp.linspace(y_lo, y_hi, int(n_samples), dtype=x.dtype)
    pts = jnp.stack(jnp.broadcast_arrays(xg[:, None], ys[None, :]), axis=-1)  # [g, s, 2]
    c = jax.vmap(lambda p: kernel_sum(p, x, mass, rho, kernel, h, None, fluid, spec))(pts)
    wet = c >= level  # [g, s]
    s = ys.shape[0]
    # crossing between sample i (wet) and i+1 (dry)
    down = wet[:, :-1] & ~wet[:, 1:]
    if from_bottom:
        i = jnp.argmax(down, axis=1)  # first crossing
    else:
        i = s - 2 - jnp.argmax(down[:, ::-1], axis=1)  # last crossing
    has = jnp.any(down, axis=1)
    c0 = jnp.take_along_axis(c, i[:, None], 1)[:, 0]
    c1 = jnp.take_along_axis(c, (i + 1)[:, None], 1)[:, 0]
    den = jnp.where(c0 - c1 > 0, c0 - c1, 1.0)
    frac = jnp.clip((c0 - level) / den, 0.0, 1.0)
    y_cross = ys[i] + frac * (ys[1] - ys[0])
    top_wet = wet[:, -1]
    if from_bottom:
        return jnp.where(has, y_cross, jnp.where(top_wet, y_hi, y_lo))
    return jnp.where(top_wet, y_hi, jnp.where(has, y_cross, y_lo))


def surge_front(x, fluid=None, axis: int = 0, dx: float = 0.0):
    """Leading-edge position [m]: max_j x_j[axis] over fluid particles, plus dx/2 (a particle
    stands for a cell of width dx, so the continuum front lies half a spacing ahead; pass
    dx = 0 for the bare particle position)."""
    v = x[:, axis]
    if fluid is not None:
        v = jnp.where(fluid, v, -jnp.inf)
    return jnp.max(v) + 0.5 * dx


# ------------------------------------------------------------------------------------------
# free-surface particles
# ------------------------------------------------------------------------------------------
def free_surface_density(rho_sum, rho0, fraction: float = 0.5):
    """Seed 4.85: True where the *summation* density rho_sum [N] < fraction·ρ0."""
    return rho_sum < fraction * rho0


@partial(jax.jit, static_argnames=("kernel", "spec"))
def position_divergence(x, mass, rho, kernel: Kernel, h, idx=None, include=None, spec=None):
    """∇·r_i = Σ_j (m_j/ρ_j) (x_j − x_i)·∇_i W_ij [N] (= d in the bulk, ≈ d/2 at a surface).

    include: [N] bool, particles that count as neighbours (fluid and walls)."""
    d, j, valid = _gather(x, x, idx, include, spec)  # d = x_i − x_j
    r = safe_norm(d)
    fij = jnp.where(valid, kernel.f_ij(r, h), 0.0)  # ∇_i W = x_ij f_ij
    contrib = -(r * r) * fij * (mass / rho)[j]  # (x_j − x_i)·x_ij f_ij = −r² f_ij
    return jnp.sum(jnp.where(valid, contrib, 0.0), axis=1)


def free_surface_divergence(x, mass, rho, kernel: Kernel, h, fluid, idx=None, include=None,
                            threshold: float | None = None, spec=None):
    """Free-surface mask [N] by ∇·r < threshold (default 1.5 in 2-D, 2.4 in 3-D after Lee
    et al. 2008); only fluid particles can be flagged. Returns (mask, divergence)."""
    dim = x.shape[1]
    thr = {2: 1.5, 3: 2.4, 1: 0.75}[dim] if threshold is None else threshold
    div = position_divergence(x, mass, rho, kernel, h, idx, include, spec)
    return fluid & (div < thr), div
