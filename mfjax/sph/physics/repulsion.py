"""Lennard-Jones wall repulsion (4.27 from wall particles; 4.28 from wall segments)."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .. import terms as T
from .base import PairTerm, ParticleTerm


def make_particles(cfg) -> PairTerm | None:
    if cfg.repulsion != "lj_particles":
        return None

    def pair(P, p, _):
        return T.lennard_jones(P.x_ij, P.r, p.lj_D, p.lj_r0)

    return PairTerm("lj_particles", "accel", pair, pairs="wall")


def lines_accel(x, a, b, D, r0):
    """Line repulsion (4.28) on points x [..., 2] from segments a–b [S, 2] (any dtype, traced
    or constant: the coupling's virtual face line moves with the solid, mfjax.coupling.
    interaction): Σ_s LJ(distance to the foot on segment s) where the foot is inside it."""
    vec, inside = T.segment_distance(x[..., None, :], a, b)  # [..., S, 2]
    pos = jnp.sum(vec * vec, axis=-1)
    rr = jnp.where(pos > 0, jnp.sqrt(jnp.where(pos > 0, pos, 1.0)), 0.0)
    lj = T.lennard_jones(vec, rr, D, r0)
    return jnp.sum(jnp.where(inside[..., None], lj, 0.0), axis=-2)


def make_lines(cfg) -> ParticleTerm | None:
    if cfg.repulsion != "lj_lines":
        return None
    segs = np.asarray(cfg.wall_segments, float).reshape(-1, 2, 2)

    def fn(I, p):
        x = I.x
        return lines_accel(x, jnp.asarray(segs[:, 0], x.dtype), jnp.asarray(segs[:, 1], x.dtype),
                           p.lj_D, p.lj_r0)

    return ParticleTerm("lj_lines", "accel", fn)
