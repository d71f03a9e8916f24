"""Time-step limits (seed 4.40–4.45, Monaghan 1992) per particle.

With h_s = h/2 (Monaghan's smoothing length), for fluid particle i:
- acoustic CFL (4.45):     Δt_c = C_CFL · h_s / (c_i + |v_i|)
- viscous (4.42):          Δt_v = λ1 · h_s / (c_i + 0.6 (α c_i + β max_j μ_ij))  [Monaghan AV]
                           Δt_ν = λ1 · 0.125 h_s² / ν                    [laminar, wall shear]
- force (4.43):            Δt_f = λ2 · sqrt(h_s / |a_i|)
The adaptive step (4.44) is their minimum; a fixed step is checked against each of them.
Walls are excluded (inf).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import eos
from .state import FLUID


class Limits(NamedTuple):
    """Per-particle limits [n] in seconds (inf where a criterion does not apply)."""

    cfl: jax.Array
    visc: jax.Array
    force: jax.Array


def _sq_norm(v):
    """|v|² of [n, d] vectors as a sum of component products (a reduction over the short
    minor axis is slow on XLA:CPU, docs/performance.md)."""
    return sum(v[:, k] * v[:, k] for k in range(v.shape[-1]))


def limits(cfg, rho, v, dvdt, mu_max, kind, p) -> Limits:
    """Per-particle Δt limits of the static config ``cfg`` with params ``p``."""
    hs = cfg.h_smooth
    fluid = kind == FLUID
    inf = jnp.asarray(jnp.inf, rho.dtype)
    c = eos.sound_speed(cfg.eos, rho, p)
    vn = jnp.sqrt(_sq_norm(v) + 1e-30)
    cfl = jnp.where(fluid, cfg.c_cfl * hs / (c + vn), inf)
    visc = jnp.full_like(rho, jnp.inf)
    if "monaghan" in cfg.viscosity:
        visc = jnp.minimum(visc, jnp.where(
            fluid, cfg.lambda_visc * hs / (c + 0.6 * (p.alpha * c + p.beta * mu_max)), inf))
    # the wall function's sublayer drag 2|∇γ| ν/y is bounded by the Morris rate: same limit
    if "laminar" in cfg.viscosity or cfg.wall_shear != "none":
        nu_s = jnp.where(p.nu > 0, p.nu, 1.0)
        visc = jnp.minimum(visc, jnp.where(fluid & (p.nu > 0),
                                           cfg.lambda_visc * 0.125 * hs**2 / nu_s, inf))
    an2 = _sq_norm(dvdt)
    pos = an2 > 0
    an = jnp.sqrt(jnp.where(pos, an2, 1.0))
    force = jnp.where(fluid & pos, cfg.lambda_force * jnp.sqrt(hs / an), inf)
    return Limits(cfl, visc, force)


def adaptive_dt(lim: Limits):
    """Δt = min over particles and criteria (4.44/4.45) []."""
    return jnp.minimum(jnp.min(lim.cfl), jnp.minimum(jnp.min(lim.visc), jnp.min(lim.force)))
