"""One quasi-static growth increment (seed Tab. 6.7 steps 5–7, with errata).

Given the SIFs at every tip, each tip with K_eq ≥ K_Ic advances by Δa along the kinked
direction θ_c of the maximum-tangential-stress criterion, measured in its own tip frame:
x_new = x_tip + Δa (cos θ_c e1 + sin θ_c e2). ERRATUM Tab. 6.7 step 7: the seed's
x_new = x_old + Δa (sin φ, cos φ) is written in global axes for a crack growing along +y
only; the kink angle is relative to the current tip direction. A tip with K_I < 0 is
closed (its faces would interpenetrate): MTS acts on the effective SIFs of a closed
crack, K_I = 0 and K_II reduced by face friction (:func:`~mfjax.fracture.criteria.mts`). A tip whose new segment
leaves the body stops at the boundary (its new vertex is the crossing point) and is no
longer a tip. A pure function of arrays: the host loop (solve → SIF → step) never
recompiles while the crack grows (shapes are fixed by the crack capacity).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from .criteria import mts, rankine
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
    K_eq: jax.Array  # [C, 2] equivalent SIF [Pa√m] (of the effective SIFs if closed)
    closed: jax.Array  # [C, 2] bool: tip with K_I < 0 (faces in contact)


def growth_step(cracks: Cracks, K_I, K_II, K_Ic, da, polygon=None,
                snap: float = 0.0, closure: bool = True, friction=0.0) -> GrowthStep:
    """Advance every critical tip by one increment.

    Args:
      cracks: current :class:`Cracks`.
      K_I, K_II: ``[C, 2]`` SIFs at each end [Pa√m], in that end's tip frame
        (:func:`mfjax.fracture.geometry.tip_directions`); ignored at non-tip ends.
      K_Ic: fracture toughness [Pa√m] (scalar or ``[C, 2]``).
      da: increment length Δa [m] (scalar or ``[C, 2]``).
      polygon: optional body outline ``[M, 2]``; a new segment that crosses it is cut at
        the crossing and that end stops being a tip (``hit_boundary``).
      snap: a tip that would stop within ``snap``·Δa of the boundary (along its growth
        direction) is taken to it (the growth loop uses 0.5: a ligament thinner than the
        tip's SIF disc leaves the disc outside the body).
      closure: apply the closed-crack rule (K_I < 0: K_I,eff = 0, K_II,eff = |K_II| −
        μ|K_I|; :func:`mfjax.fracture.criteria.closed_crack_sifs`); False: raw MTS.
      friction: Coulomb coefficient μ ≥ 0 of closed crack faces.
    Returns :class:`GrowthStep`. Differentiable in K_I, K_II, da and the vertices (the
    growth decision itself is a comparison).
    """
    K_I = jnp.asarray(K_I, dtype=float)
    K_II = jnp.asarray(K_II, dtype=float)
    tips = tip_mask(cracks)
    th, keq, closed = mts(K_I, K_II, closure, friction)
    theta = jnp.where(tips, th, 0.0)
    K_eq = jnp.where(tips, keq, 0.0)
    closed = tips & closed
    crit = tips & (K_eq >= K_Ic)
    e1 = tip_directions(cracks)
    e2 = jnp.stack([-e1[..., 1], e1[..., 0]], axis=-1)
    d = jnp.cos(theta)[..., None] * e1 + jnp.sin(theta)[..., None] * e2
    x0 = tip_positions(cracks)
    x1 = x0 + jnp.asarray(da, dtype=float)[..., None] * d
    if polygon is not None:
        poly = jnp.asarray(polygon, dtype=float)
        # the test segment runs 1e-9 past the new tip: a tip landing exactly on the
        # boundary (strict side test: no crossing) must also count as a hit
        x1e = x0 + (1.0 + snap + 1e-9) * (x1 - x0)
        hit, t = jax.vmap(jax.vmap(lambda p, q: first_polygon_hit(p, q, poly)))(x0, x1e)
        hit = hit & crit
        x1 = jnp.where(hit[..., None], x0 + t[..., None] * (x1e - x0), x1)
    else:
        hit = jnp.zeros_like(crit)
    out, overflow = advance_tips(cracks, x1, crit)
    grew = crit & ~overflow[:, None]
    out = set_tip_flags(out, out.is_tip & ~(hit & grew))
    return GrowthStep(out, grew, tips & ~crit, hit & grew, overflow, theta, K_eq, closed)


def rankine_initiation(points, stress, f_t):
    """Seed Tab. 6.7 steps 1–2: the most stressed point by Rankine (6.75).

    Args: points ``[n, 2]``, stress ``[n, 3]`` (Voigt) or ``[n, 2, 2]``, tensile strength
    f_t [Pa]. Returns ``(index, exceeded, crack_angle)``: the point of largest σ_1, whether
    σ_1 ≥ f_t there, and the angle [rad] of the crack line (normal to σ_1).
    """
    f, _, ang = rankine(stress, f_t)
    i = jnp.argmax(f)
    return i, f[i] >= 0.0, ang[i] + 0.5 * jnp.pi


def seed_crack(point, angle, a0, capacity: int, inward=None) -> Cracks:
    """A new straight crack of length ``a0`` [m] through ``point [2]`` along ``angle``
    (one slot, ``capacity`` vertices): interior (two tips, centred on the point) or, with
    ``inward [2]`` (a vector into the body at a boundary point), an edge crack from the
    point into the body (tip at the far end). Traceable in point, angle, a0."""
    if not (isinstance(capacity, (int, np.integer)) and capacity >= 2):
        raise ConfigError("capacity", capacity, "integer >= 2")
    d = jnp.stack([jnp.cos(angle), jnp.sin(angle)])
    p = jnp.asarray(point, dtype=float)
    if inward is None:
        v = jnp.stack([p - 0.5 * a0 * d, p + 0.5 * a0 * d])
        tips = jnp.array([[True, True]])
    else:
        d = jnp.where(jnp.dot(d, jnp.asarray(inward, dtype=float)) < 0.0, -d, d)
        v = jnp.stack([p, p + a0 * d])
        tips = jnp.array([[False, True]])
    V = jnp.concatenate([v, jnp.broadcast_to(v[1], (capacity - 2, 2))])[None]
    return Cracks(V, jnp.array([2], jnp.int32), tips)
