"""Williams near-tip fields of a traction-free straight crack (seed 6.7–6.8, 6.11 errata).

Points are given in the crack-tip frame (x1 ahead of the tip, crack faces at θ = ±π;
:func:`mfjax.fracture.geometry.to_tip_frame`). Tensors are full ``[..., 2, 2]`` arrays,
``grad_u[..., i, j] = ∂u_i/∂x_j``; SI units (K [Pa√m], E [Pa], u [m]).

Leading (singular) term, Anderson, *Fracture Mechanics*, 3rd ed., Tab. 2.1–2.2 (the
seed's 6.7–6.8):

  mode I   σ11 = K_I/√(2πr) cos(θ/2)[1 − sin(θ/2) sin(3θ/2)]
           σ22 = K_I/√(2πr) cos(θ/2)[1 + sin(θ/2) sin(3θ/2)]
           σ12 = K_I/√(2πr) cos(θ/2) sin(θ/2) cos(3θ/2)
           u1  = K_I/(2μ) √(r/2π) cos(θ/2)[κ − 1 + 2 sin²(θ/2)]
           u2  = K_I/(2μ) √(r/2π) sin(θ/2)[κ + 1 − 2 cos²(θ/2)]
  mode II  σ11 = −K_II/√(2πr) sin(θ/2)[2 + cos(θ/2) cos(3θ/2)]
           σ22 = K_II/√(2πr) sin(θ/2) cos(θ/2) cos(3θ/2)
           σ12 = K_II/√(2πr) cos(θ/2)[1 − sin(θ/2) sin(3θ/2)]
           u1  = K_II/(2μ) √(r/2π) sin(θ/2)[κ + 1 + 2 cos²(θ/2)]
           u2  = −K_II/(2μ) √(r/2π) cos(θ/2)[κ − 1 − 2 sin²(θ/2)]

Kolosov constant (ERRATUM 6.11: the seed prints (3 − ν)(1 + ν) for plane stress):
κ = (3 − ν)/(1 + ν) plane stress, κ = 3 − 4ν plane strain; μ = E/(2(1 + ν)).

Higher terms (Williams 1957 series, e.g. Sun & Jin, *Fracture Mechanics* (2012) §3.3;
term n ≥ 1, amplitude a_n, u ∝ r^{n/2}):

  mode I   2μ u1 = a_n r^{n/2} [(κ + n/2 + (−1)^n) cos(nθ/2) − (n/2) cos((n/2 − 2)θ)]
           2μ u2 = a_n r^{n/2} [(κ − n/2 − (−1)^n) sin(nθ/2) + (n/2) sin((n/2 − 2)θ)]
  mode II  2μ u1 = b_n r^{n/2} [(κ + n/2 − (−1)^n) sin(nθ/2) − (n/2) sin((n/2 − 2)θ)]
           2μ u2 = b_n r^{n/2} [−(κ − n/2 + (−1)^n) cos(nθ/2) − (n/2) cos((n/2 − 2)θ)]

with a_1 = K_I/√(2π), b_1 = K_II/√(2π), a_2 = T/4 (T-stress σ11 = T), b_2: a rigid
rotation. Displacement gradients are closed form (polar chain rule), not autodiff.
The fields are singular at r = 0: a point exactly at the tip is evaluated as if r = 1
(finite, meaningless values, NaN-free gradients); the domain rules of :mod:`.sif` never
put a point there.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp

from ..errors import ConfigError
from .geometry import tip_frame

PLANES = ("stress", "strain")


def _check_plane(plane):
    if plane not in PLANES:
        raise ConfigError("plane", plane, "'stress' or 'strain'")


def kolosov(nu, plane: str = "strain"):
    """Kolosov constant κ (6.11, errata): (3 − ν)/(1 + ν) plane stress, 3 − 4ν plane strain."""
    _check_plane(plane)
    return (3.0 - nu) / (1.0 + nu) if plane == "stress" else 3.0 - 4.0 * nu


def effective_modulus(E, nu, plane: str = "strain"):
    """E' (6.20–6.21): E for plane stress, E/(1 − ν²) for plane strain [Pa]."""
    _check_plane(plane)
    return E if plane == "stress" else E / (1.0 - nu * nu)


def shear_modulus(E, nu):
    """μ = E / (2(1 + ν)) [Pa]."""
    return E / (2.0 * (1.0 + nu))


class NearTipFields(NamedTuple):
    """Fields at points ``[...]`` in the tip frame."""

    u: object  # [..., 2]    displacement [m]
    grad_u: object  # [..., 2, 2] ∂u_i/∂x_j
    strain: object  # [..., 2, 2] ε_ij (in-plane)
    stress: object  # [..., 2, 2] σ_ij [Pa] (in-plane)


def _polar(x):
    x1, x2 = x[..., 0], x[..., 1]
    r2 = x1 * x1 + x2 * x2
    nz = r2 > 0.0
    r = jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 1.0)  # r = 0 is singular anyway
    th = jnp.arctan2(x2, x1)
    return r, th


def _angular(n, mode, kappa, th):
    """f1, f2 (θ-dependence of 2μ u_i / (a r^{n/2})) and their θ-derivatives."""
    h = 0.5 * n
    sg = (-1.0) ** n
    m = h - 2.0
    c1, s1 = jnp.cos(h * th), jnp.sin(h * th)
    c2, s2 = jnp.cos(m * th), jnp.sin(m * th)
    if mode == 1:
        A, B = kappa + h + sg, kappa - h - sg
        f1 = A * c1 - h * c2
        f2 = B * s1 + h * s2
        g1 = -A * h * s1 + h * m * s2
        g2 = B * h * c1 + h * m * c2
    else:
        A, B = kappa + h - sg, kappa - h + sg
        f1 = A * s1 - h * s2
        f2 = -B * c1 - h * c2
        g1 = A * h * c1 - h * m * c2
        g2 = B * h * s1 + h * m * s2
    return f1, f2, g1, g2


def series_term(x_local, n: int, mode: int, amplitude, E, nu, plane: str = "strain"):
    """Williams term n (≥ 1) of mode 1 or 2 with amplitude a_n (b_n) at tip-frame points
    ``[..., 2]`` → ``(u [..., 2], grad_u [..., 2, 2])`` (see the module docstring)."""
    if mode not in (1, 2) or int(n) < 1:
        raise ConfigError("williams.term", (n, mode), "n >= 1 and mode 1 or 2")
    x = jnp.asarray(x_local, dtype=float)
    kappa = kolosov(nu, plane)
    mu = shear_modulus(E, nu)
    r, th = _polar(x)
    f1, f2, g1, g2 = _angular(int(n), mode, kappa, th)
    h = 0.5 * n
    pref = amplitude / (2.0 * mu)
    rh = r ** h
    u = pref * jnp.stack([rh * f1, rh * f2], axis=-1)
    # ∂u/∂x1 = cos θ ∂u/∂r − sin θ/r ∂u/∂θ, ∂u/∂x2 = sin θ ∂u/∂r + cos θ/r ∂u/∂θ
    rh1 = r ** (h - 1.0)
    c, s = jnp.cos(th), jnp.sin(th)
    def row(f, g):
        return jnp.stack([rh1 * (c * h * f - s * g), rh1 * (s * h * f + c * g)], axis=-1)
    grad = pref * jnp.stack([row(f1, g1), row(f2, g2)], axis=-2)
    return u, grad


def singular_stress(x_local, K_I, K_II):
    """Leading-term stress ``[..., 2, 2]`` [Pa] (Anderson Tab. 2.1; seed 6.7)."""
    x = jnp.asarray(x_local, dtype=float)
    r, th = _polar(x)
    a = 1.0 / jnp.sqrt(2.0 * math.pi * r)
    ch, sh = jnp.cos(0.5 * th), jnp.sin(0.5 * th)
    c3, s3 = jnp.cos(1.5 * th), jnp.sin(1.5 * th)
    s11 = K_I * ch * (1.0 - sh * s3) - K_II * sh * (2.0 + ch * c3)
    s22 = K_I * ch * (1.0 + sh * s3) + K_II * sh * ch * c3
    s12 = K_I * ch * sh * c3 + K_II * ch * (1.0 - sh * s3)
    s11, s22, s12 = a * s11, a * s22, a * s12
    return jnp.stack([jnp.stack([s11, s12], -1), jnp.stack([s12, s22], -1)], -2)


def singular_displacement(x_local, K_I, K_II, E, nu, plane: str = "strain"):
    """Leading-term displacement ``[..., 2]`` [m] (Anderson Tab. 2.2; seed 6.8)."""
    x = jnp.asarray(x_local, dtype=float)
    kappa = kolosov(nu, plane)
    mu = shear_modulus(E, nu)
    r, th = _polar(x)
    a = jnp.sqrt(r / (2.0 * math.pi)) / (2.0 * mu)
    ch, sh = jnp.cos(0.5 * th), jnp.sin(0.5 * th)
    u1 = K_I * ch * (kappa - 1.0 + 2.0 * sh ** 2) + K_II * sh * (kappa + 1.0 + 2.0 * ch ** 2)
    u2 = K_I * sh * (kappa + 1.0 - 2.0 * ch ** 2) - K_II * ch * (kappa - 1.0 - 2.0 * sh ** 2)
    return a[..., None] * jnp.stack([u1, u2], axis=-1)


def near_tip_fields(x_local, K_I, K_II, E, nu, plane: str = "strain") -> NearTipFields:
    """Leading-term Williams fields (u, ∇u, ε, σ) at tip-frame points ``[..., 2]``.

    u and σ are Anderson's closed forms; ∇u is the closed-form derivative of the series
    term n = 1 (a_1 = K_I/√(2π), b_1 = K_II/√(2π)); ε = sym ∇u. Differentiable in K_I, K_II,
    E, ν and the points (r > 0)."""
    x = jnp.asarray(x_local, dtype=float)
    s = 1.0 / math.sqrt(2.0 * math.pi)
    _, g1 = series_term(x, 1, 1, K_I * s, E, nu, plane)
    _, g2 = series_term(x, 1, 2, K_II * s, E, nu, plane)
    g = g1 + g2
    eps = 0.5 * (g + jnp.swapaxes(g, -1, -2))
    return NearTipFields(singular_displacement(x, K_I, K_II, E, nu, plane), g, eps,
                         singular_stress(x, K_I, K_II))


def hooke(strain, E, nu, plane: str = "strain"):
    """In-plane isotropic Hooke's law on full tensors ``[..., 2, 2]`` → σ ``[..., 2, 2]``:
    σ = λ* tr(ε) I + 2μ ε with λ* = 2μν/(1 − ν) (plane stress), 2μν/(1 − 2ν) (plane strain)."""
    _check_plane(plane)
    mu = shear_modulus(E, nu)
    lam = 2.0 * mu * nu / (1.0 - nu) if plane == "stress" else 2.0 * mu * nu / (1.0 - 2.0 * nu)
    tr = strain[..., 0, 0] + strain[..., 1, 1]
    eye = jnp.eye(2, dtype=strain.dtype)
    return lam * tr[..., None, None] * eye + 2.0 * mu * strain


def rotate_tensor_to_global(T_local, direction):
    """Tip-frame tensor ``[..., 2, 2]`` → global: T = Rᵀ T' R (R rows e1, e2)."""
    R = tip_frame(direction)
    return jnp.einsum("ki,...kl,lj->...ij", R, T_local, R)


def rotate_tensor_to_local(T, direction):
    """Global tensor ``[..., 2, 2]`` → tip frame: T' = R T Rᵀ."""
    R = tip_frame(direction)
    return jnp.einsum("ik,...kl,jl->...ij", R, T, R)


def rotate_vector_to_global(v_local, direction):
    return jnp.einsum("ki,...k->...i", tip_frame(direction), v_local)


def rotate_vector_to_local(v, direction):
    return jnp.einsum("ik,...k->...i", tip_frame(direction), v)
