"""One quasi-static growth increment (seed Tab. 6.7 steps 5–7, with errata).

Given the SIFs at every tip, each tip with K_eq ≥ K_Ic advances by Δa along the kinked
direction θ_c of the maximum-tangential-stress criterion, measured in its own tip frame:
x_new = x_tip + Δa (cos θ_c e1 + sin θ_c e2). ERRATUM Tab. 6.7 step 7: the seed's
x_new = x_old + Δa (sin φ, cos φ) is written in global axes for a crack growing along +y
only; the kink angle is relative to the current tip direction. A tip whose new segment
leaves the body stops at the boundary (its new vertex is the crossing point) and is no
longer a tip. A pure function of arrays: the host loop (solve → SIF → step) never
recompiles while the crack grows (shapes are fixed by the crack capacity).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .criteria import equivalent_sif, kink_angle
from .geometry import (Cracks, advance_tips, first_polygon_hit, set_tip_flags, tip_directions,
                       tip_mask, tip_positions)


class GrowthStep(NamedTuple):
    """Result of :func:`growth_step` (per tip arrays are ``[C, 2]``, ends first/last)."""

    cracks: Cracks  # the advanced cracks (unchanged where nothing grew or on overflow)
    grew: jax.Array  # [C, 2] bool: tip advanced
    arrested: jax.Array  # [C, 2] bool: tip with K_eq < K_Ic
    hit_boundary: jax.Array  # [C, 2] bool: new segment reached the body boundary
    overflow: jax.Array  # [C] bool: crack capacity exhausted (host must re-allocate)
    theta: jax.Array  # [C, 2] kink angle θ_c [rad]
    K_eq: jax.Array  # [C, 2] equivalent SIF [Pa√m]


def growth_step(cracks: Cracks, K_I, K_II, K_Ic, da, polygon=None) -> GrowthStep:
    """Advance every critical tip by one increment.

    Args:
      cracks: current :class:`Cracks`.
      K_I, K_II: ``[C, 2]`` SIFs at each end [Pa√m], in that end's tip frame
        (:func:`mfjax.fracture.geometry.tip_directions`); ignored at non-tip ends.
      K_Ic: fracture toughness [Pa√m] (scalar or ``[C, 2]``).
      da: increment length Δa [m] (scalar or ``[C, 2]``).
      polygon: optional body outline ``[M, 2]``; a new segment that crosses it is cut at
        the crossing and that end stops being a tip (``hit_boundary``).
    Returns :class:`GrowthStep`. Differentiable in K_I, K_II, da and the vertices (the
    growth decision itself is a comparison).
    """
    K_I = jnp.asarray(K_I, dtype=float)
    K_II = jnp.asarray(K_II, dtype=float)
    tips = tip_mask(cracks)
    theta = jnp.where(tips, kink_angle(K_I, K_II), 0.0)
    K_eq = jnp.where(tips, equivalent_sif(K_I, K_II, theta), 0.0)
    crit = tips & (K_eq >= K_Ic)
    e1 = tip_directions(cracks)
    e2 = jnp.stack([-e1[..., 1], e1[..., 0]], axis=-1)
    d = jnp.cos(theta)[..., None] * e1 + jnp.sin(theta)[..., None] * e2
    x0 = tip_positions(cracks)
    x1 = x0 + jnp.asarray(da, dtype=float)[..., None] * d
    if polygon is not None:
        poly = jnp.asarray(polygon, dtype=float)
        hit, t = jax.vmap(jax.vmap(lambda p, q: first_polygon_hit(p, q, poly)))(x0, x1)
        hit = hit & crit
        x1 = jnp.where(hit[..., None], x0 + t[..., None] * (x1 - x0), x1)
    else:
        hit = jnp.zeros_like(crit)
    out, overflow = advance_tips(cracks, x1, crit)
    grew = crit & ~overflow[:, None]
    out = set_tip_flags(out, out.is_tip & ~(hit & grew))
    return GrowthStep(out, grew, tips & ~crit, hit & grew, overflow, theta, K_eq)
