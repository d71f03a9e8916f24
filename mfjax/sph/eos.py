"""Equations of state p(ρ), their inverse and the sound speed (seed 4.12–4.15).

Tait (4.12/4.14): p = B[(ρ/ρ0)^γ − 1] + p0, B = ρ0 c0²/γ,  c = c0 (ρ/ρ0)^((γ−1)/2).
Linear (cf. 4.15 written about ρ0 so that p(ρ0) = p0): p = c0² (ρ − ρ0) + p0, c = c0.
All functions are elementwise (any shape) and differentiable in every argument.
"""
from __future__ import annotations

import jax.numpy as jnp


def tait_B(rho0, c0, gamma):
    """Tait stiffness B = ρ0 c0² / γ [Pa] (4.14)."""
    return rho0 * c0**2 / gamma


def pressure(kind: str, rho, p):
    """Pressure [Pa] of density ``rho`` [kg/m³] with params ``p`` (SPHParams)."""
    if kind == "tait":
        # clamp the base before the power: a negative base would give NaN for non-integer γ
        ratio = jnp.maximum(rho / p.rho0, 1e-6)
        return tait_B(p.rho0, p.c0, p.gamma) * (ratio**p.gamma - 1.0) + p.p0
    return p.c0**2 * (rho - p.rho0) + p.p0


def density(kind: str, pres, p):
    """Inverse EOS ρ(p) [kg/m³] (used for wall particles, Adami et al. 2012 eq. 28)."""
    if kind == "tait":
        base = jnp.maximum(1.0 + (pres - p.p0) / tait_B(p.rho0, p.c0, p.gamma), 1e-6)
        return p.rho0 * base ** (1.0 / p.gamma)
    return p.rho0 + (pres - p.p0) / p.c0**2


def no_tension_floor(rho, p):
    """Density of a dynamic-boundary (continuity) wall particle as the rates use and the
    integrator stores it: max(ρ, ρ0) (Hughes & Graham 2010, J. Hydraul. Res. 48: 105–117;
    PySPH's TaitEOSHGCorrection, DualSPHysics' floor on boundary density). Why: fluid
    leaving a wall lowers the wall's density by continuity; below ρ0 the wall pressure is
    a tension that pulls fluid onto and through the wall face (the dam break's back wall
    and the thinning surge tip)."""
    return jnp.maximum(rho, p.rho0)


def sound_speed(kind: str, rho, p):
    """Local sound speed c = sqrt(dp/dρ) [m/s]."""
    if kind == "tait":
        ratio = jnp.maximum(rho / p.rho0, 1e-6)
        return p.c0 * ratio ** (0.5 * (p.gamma - 1.0))
    return jnp.broadcast_to(p.c0, jnp.shape(rho)).astype(jnp.result_type(rho))


def sound_speed_from_pressure(kind: str, rho, pres, p):
    """Sound speed of density ``rho`` whose EOS pressure ``pres`` is already known, without a
    second power: Tait c² = c0² (ρ/ρ0)^(γ−1) = c0² [(p − p0)/B + 1] / (ρ/ρ0). Equal to
    :func:`sound_speed` to round-off where ``pres`` = pressure(rho) (or rho = density(pres));
    a ``pow`` costs about 11 ns a value on XLA:CPU, this sqrt and division about 1 ns."""
    if kind == "tait":
        ratio = jnp.maximum(rho / p.rho0, 1e-6)
        r_gamma = jnp.maximum((pres - p.p0) / tait_B(p.rho0, p.c0, p.gamma) + 1.0, 1e-30)
        return p.c0 * jnp.sqrt(r_gamma / ratio)
    return sound_speed(kind, rho, p)


def hydrostatic_density(kind: str, depth, g_abs, p):
    """Density giving hydrostatic pressure ρ0 g depth + p0 at ``depth`` [m] (seed 4.46).

    Tait: ρ = ρ0 (1 + ρ0 g (H − y)/B)^(1/γ) (4.46, B from 4.47). Provided for the
    scene builders and the hydrostatic validation case.
    """
    return density(kind, p.rho0 * g_abs * depth + p.p0, p)
