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
from . import body, eos
from .state import FLUID, MOVING_WALL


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


def floor_walls(cfg, kind, rho, p):
    """The stored density after a step: continuity walls kept at ρ ≥ ρ0
    (:func:`mfjax.sph.eos.no_tension_floor`; else the density integrated on would sink
    while fluid leaves and the wall would pull when it returns)."""
    if cfg.wall_pressure != "continuity":
        return rho
    return jnp.where(kind == FLUID, rho, eos.no_tension_floor(rho, p))


def make_integrator(cfg, rates_fn, maybe_update, boundary=None):
    """Factory: ``advance(state, cache, dt, params, drive=None) -> (x, v, rho, Rates,
    cache)``.

    boundary: a :class:`mfjax.sph.boundary.Boundary` (static) or None. With it, ``drive``
    (the caller's kinematics of the driven rows, traced) sets their positions and
    velocities at every rate evaluation and at the end of the step, and their
    acceleration enters Adami's wall-pressure extrapolation."""
    wrap = make_wrap(cfg)
    rows = None if boundary is None else jnp.asarray(boundary.rows)

    def wall_accel(s, t, p, kin):
        """[n, d] wall accelerations of Adami's extrapolation: a(t) on moving walls (when
        they follow the body acceleration), the caller's on driven rows."""
        a = body.body_acceleration(cfg.body_accel, t, p)
        a = a if cfg.walls_follow_body else jnp.zeros_like(a)
        base = jnp.where((s.kind == MOVING_WALL)[:, None], a, 0.0).astype(s.x.dtype)
        return base.at[rows].set(kin.a.astype(s.x.dtype))

    def driven(s, x, v, t, p, drive, tau):
        """(x, v, wall_accel) with the driven rows set to their state τ into the step."""
        if boundary is None:
            return x, v, None
        kin = boundary.motion(drive, tau)
        x = wrap(x.at[rows].set(kin.x.astype(x.dtype)))
        return x, v.at[rows].set(kin.v.astype(v.dtype)), wall_accel(s, t, p, kin)

    def ev(x, v, rho, s, t, cache, p, aw):
        return rates_fn(x, v, rho, s.mass, s.kind, t, cache.idx, p, aw)

    if cfg.integrator == "leapfrog":
        def advance(s, cache, dt, p, drive=None):
            take = density_from_rates(cfg, s.kind)
            th = s.t + 0.5 * dt
            xh, vh, aw = driven(s, wrap(s.x + 0.5 * dt * (s.v + s.dxdt)),
                                s.v + 0.5 * dt * s.dvdt, th, p, drive, 0.5 * dt)
            cache = maybe_update(cache, xh)
            R = ev(xh, vh, s.rho + 0.5 * dt * s.drhodt, s, th, cache, p, aw)
            v1 = s.v + dt * R.dvdt
            rho1 = floor_walls(cfg, s.kind, jnp.where(take, R.rho + 0.5 * dt * R.drhodt,
                                                      s.rho + dt * R.drhodt), p)
            x1 = wrap(xh + 0.5 * dt * (v1 + R.dxdt))
            x1, v1, _ = driven(s, x1, v1, s.t + dt, p, drive, dt)
            return x1, v1, rho1, R, cache
    else:
        def advance(s, cache, dt, p, drive=None):
            take = density_from_rates(cfg, s.kind)
            x0, v0, aw0 = driven(s, s.x, s.v, s.t, p, drive, 0.0 * dt)
            cache = maybe_update(cache, x0)
            Rn = ev(x0, v0, s.rho, s, s.t, cache, p, aw0)
            rho_n = jnp.where(take, Rn.rho, s.rho)
            xs = wrap(x0 + 0.5 * dt * (v0 + Rn.dxdt))
            vs = v0 + 0.5 * dt * Rn.dvdt
            xs, vs, aws = driven(s, xs, vs, s.t + 0.5 * dt, p, drive, 0.5 * dt)
            rhos = rho_n + 0.5 * dt * Rn.drhodt
            cache = maybe_update(cache, xs)
            Rs = ev(xs, vs, rhos, s, s.t + 0.5 * dt, cache, p, aws)
            vc = v0 + 0.5 * dt * Rs.dvdt
            rhoc = rho_n + 0.5 * dt * Rs.drhodt
            x1 = wrap(x0 + dt * (vc + Rs.dxdt))
            v1 = 2.0 * vc - v0
            rho1 = floor_walls(cfg, s.kind, jnp.where(take, Rs.rho + 0.5 * dt * Rs.drhodt,
                                                      2.0 * rhoc - rho_n), p)
            x1, v1, _ = driven(s, x1, v1, s.t + dt, p, drive, dt)
            return x1, v1, rho1, Rs, cache

    return advance
