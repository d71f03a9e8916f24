"""Time integrators: the drift-kick-drift (midpoint) leapfrog and Monaghan's
predictor–corrector.

Both work on a synchronised state (x, v, ρ at t_n) and keep the latest rates in the state
(``dvdt``, ``drhodt``, ``dxdt``) only to *predict* the midpoint velocity/density that the
velocity- and density-dependent terms need; no separate initialisation pass is required
(cached rates start at zero, which makes the very first step first order in those terms
only: an O(Δt²) local error once).

Leapfrog (DKD, the seed's 4.35–4.39 — whose half-step indices are garbled, errata: Δt/2 —
written in the symmetric drift-kick-drift form; one rate evaluation and one neighbour update
per step):
    x½ = x + Δt/2 (v + δv_XSPH),  v* = v + Δt/2 a_prev,  ρ* = ρ + Δt/2 ρ̇_prev
    a, ρ̇, δv = rates(x½, v*, ρ*, t + Δt/2)
    v' = v + Δt a,  ρ' = ρ + Δt ρ̇,  x' = x½ + Δt/2 (v' + δv)
Predictor–corrector (Monaghan 1989; the seed's §4.9 list, two evaluations per step):
    rates at n → predictor to n+½ → rates at n+½ → corrector → extrapolation to n+1.
Density taken from the rates (summation fluid 4.31, Adami walls) is ρ' = ρ_rates + Δt/2 ρ̇
(summation evaluated at the midpoint, carried to t_{n+1} with the continuity rate).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..neighbors.space import wrap
from .state import FLUID


def make_wrap(cfg):
    """Wrap positions into [lo, hi) on periodic axes (static no-op otherwise)."""
    lo = np.asarray(cfg.lo)
    L = np.asarray(cfg.hi) - lo
    return lambda x: wrap(x, lo, L, cfg.periodic)


def density_from_rates(cfg, kind):
    """Mask [n]: particles whose density is *taken* from Rates.rho (summation fluid,
    extrapolated Adami walls) rather than integrated from ρ̇."""
    fluid = kind == FLUID
    m = jnp.zeros_like(fluid)
    if cfg.density == "summation":
        m = m | fluid | (cfg.wall_pressure == "continuity")
    if cfg.wall_pressure == "adami":
        m = m | ~fluid
    return m


def make_integrator(cfg, rates_fn, maybe_update):
    """Factory: ``advance(state, cache, dt, params) -> (x, v, rho, Rates, cache)``."""
    wrap = make_wrap(cfg)

    def ev(x, v, rho, s, t, cache, p):
        return rates_fn(x, v, rho, s.mass, s.kind, t, cache.idx, p)

    if cfg.integrator == "leapfrog":
        def advance(s, cache, dt, p):
            take = density_from_rates(cfg, s.kind)
            xh = wrap(s.x + 0.5 * dt * (s.v + s.dxdt))
            cache = maybe_update(cache, xh)
            R = ev(xh, s.v + 0.5 * dt * s.dvdt, s.rho + 0.5 * dt * s.drhodt, s,
                   s.t + 0.5 * dt, cache, p)
            v1 = s.v + dt * R.dvdt
            rho1 = jnp.where(take, R.rho + 0.5 * dt * R.drhodt, s.rho + dt * R.drhodt)
            x1 = wrap(xh + 0.5 * dt * (v1 + R.dxdt))
            return x1, v1, rho1, R, cache
    else:
        def advance(s, cache, dt, p):
            take = density_from_rates(cfg, s.kind)
            cache = maybe_update(cache, s.x)
            Rn = ev(s.x, s.v, s.rho, s, s.t, cache, p)
            rho_n = jnp.where(take, Rn.rho, s.rho)
            xs = wrap(s.x + 0.5 * dt * (s.v + Rn.dxdt))
            vs = s.v + 0.5 * dt * Rn.dvdt
            rhos = rho_n + 0.5 * dt * Rn.drhodt
            cache = maybe_update(cache, xs)
            Rs = ev(xs, vs, rhos, s, s.t + 0.5 * dt, cache, p)
            vc = s.v + 0.5 * dt * Rs.dvdt
            rhoc = rho_n + 0.5 * dt * Rs.drhodt
            x1 = wrap(s.x + dt * (vc + Rs.dxdt))
            v1 = 2.0 * vc - s.v
            rho1 = jnp.where(take, Rs.rho + 0.5 * dt * Rs.drhodt, 2.0 * rhoc - rho_n)
            return x1, v1, rho1, Rs, cache

    return advance
