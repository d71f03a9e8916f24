"""Distance modifiers for the MLS hook: cracks in the approximation (seed §6.2.12).

Each modifier is a frozen (hashable, jit-static) dataclass called as
``modifier(x [2], x_I [2], aux) -> r`` (scalar, [m]), the ``distance_fn`` of
:func:`mfjax.mls.shape_functions`; ``aux`` is the traced crack geometry
(:class:`mfjax.fracture.geometry.Cracks`), so a growing crack changes values, not the
compiled program. Every modifier returns the Euclidean s0 = |x − x_I| for pairs whose
connecting segment crosses no crack, so it only acts near cracks. The MLS code treats
``r = inf`` (or any r ≥ d_I) as "node not seen" and differentiates w(r(x)/d_I) through the
hook by autodiff (checked in the tests against the hand formulas 6.82–6.84).

``Visibility()`` — opaque crack faces (Belytschko, Lu & Gu 1994): r = ∞ when x–x_I crosses
    a crack. The weights (and Φ) are discontinuous across the faces *and* along the lines
    from the nodes through the tip (the known artefact that diffraction removes).
``Diffraction(lam)`` — seed (6.79), Organ, Fleming, Terry & Belytschko, Comput. Mech. 18
    (1996) 225–235: for a pair whose line crosses crack c,
    r = ((s1 + s2)/s0)^λ s0, s1 = |x_I − x_c|, s2 = |x − x_c|, s0 = |x − x_I|, with x_c the
    tip of crack c that gives the shortest path s1 + s2 (a crack without tips is opaque).
    Continuous where the line sweeps past the tip (there s1 + s2 = s0); λ → ∞ recovers
    visibility. Organ et al. use λ = 1 or 2. ds/dx: (6.84), :func:`diffraction_gradient`.
``Transparency(s_bar, support, kappa)`` — seed (6.80), Organ et al. (1996):
    r = s0 + d (s_c/s̄_c)^κ, s_c = distance from the nearest tip to the point where x–x_I
    crosses the crack, s̄_c the distance from the tip at which the faces are fully opaque
    (seed: s̄_c = κ_h · h), d the nodal support radius (the seed's s_max; a node with
    d_I ≤ d is then hidden beyond s̄_c), κ ≥ 1 (seed's λ ≈ 2). Continuous at the tip
    (s_c → 0). Several crossings of one crack: the largest s_c counts.
Re-entrant corners (§6.2.12, Abb. 6.29): ``Diffraction`` with
    ``aux = geometry.reentrant_corners(polygon)`` (two pseudo-cracks per concave vertex,
    tip at the vertex).
``Combined(parts)`` — r = max over the parts, ``aux`` = tuple of their aux (e.g. cracks
    with diffraction and body corners with diffraction).

Several cracks: the largest modified distance over the crossed cracks (continuous, since
every crack's modification vanishes where its crossing begins at a tip).
"""
from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

from ..errors import require
from .geometry import Cracks, crack_crossings, tip_mask, tip_positions

_INF = jnp.inf


def _norm(v):
    r2 = jnp.sum(v * v, axis=-1)
    nz = r2 > 0.0
    return jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 0.0)


def euclidean(x, x_I, aux=None):
    """Unmodified |x − x_I| with a NaN-free gradient at coincidence."""
    return _norm(x - x_I)


def _crossed(cracks: Cracks, x, x_I):
    c, t, u = crack_crossings(cracks, x, x_I)
    return c, t, u


def _shortest_tip_path(cracks: Cracks, x, x_I):
    """min over the tips of each crack of |x_I − x_c| + |x − x_c| → [C] (∞: no tip)."""
    tips = tip_positions(cracks)  # [C, 2, 2]
    path = _norm(x_I - tips) + _norm(x - tips)
    return jnp.min(jnp.where(tip_mask(cracks), path, _INF), axis=-1)


@dataclass(frozen=True)
class Visibility:
    """Opaque crack faces: ∞ for a pair whose line crosses a crack, else |x − x_I|."""

    def __call__(self, x, x_I, aux: Cracks):
        s0 = _norm(x - x_I)
        blocked = jnp.any(_crossed(aux, x, x_I)[0])
        return jnp.where(blocked, _INF, s0)


@dataclass(frozen=True)
class Diffraction:
    """Diffraction (seed 6.79): r = ((s1 + s2)/s0)^λ s0 around the nearest tip."""

    lam: float = 2.0

    def __post_init__(self):
        require(0.0 < float(self.lam) < 1e3, "diffraction.lam", self.lam,
                "0 < lam (Organ et al. 1996: 1 or 2; the seed: 'typically 1-2')")

    def __call__(self, x, x_I, aux: Cracks):
        s0 = _norm(x - x_I)
        crossed = jnp.any(_crossed(aux, x, x_I)[0], axis=-1)  # [C]
        path = _shortest_tip_path(aux, x, x_I)  # [C]
        ok = crossed & jnp.isfinite(path) & (s0 > 0.0)
        ratio = jnp.where(ok, path / jnp.where(ok, s0, 1.0), 1.0)
        r_c = jnp.where(ok, ratio ** self.lam * s0, jnp.where(crossed, _INF, s0))
        return jnp.max(jnp.where(crossed, r_c, s0))


def diffraction_gradient(x, x_I, tip, lam):
    """Hand formula (seed 6.84): ∂r/∂x of the diffracted distance for one pair around one
    tip, r = ((s1 + s2)/s0)^λ s0 →
    λ ((s1+s2)/s0)^(λ−1) (x − x_c)/s2 + (1 − λ) ((s1+s2)/s0)^λ (x − x_I)/s0.
    Reference for the autodiff of :class:`Diffraction` (x ≠ x_c, x ≠ x_I)."""
    s0 = jnp.linalg.norm(x - x_I)
    s1 = jnp.linalg.norm(x_I - tip)
    s2 = jnp.linalg.norm(x - tip)
    g = (s1 + s2) / s0
    return lam * g ** (lam - 1.0) * (x - tip) / s2 + (1.0 - lam) * g ** lam * (x - x_I) / s0


@dataclass(frozen=True)
class Transparency:
    """Transparency (seed 6.80, Organ et al. 1996): r = s0 + d (s_c/s̄_c)^κ."""

    s_bar: float
    support: float
    kappa: float = 2.0

    def __post_init__(self):
        require(float(self.s_bar) > 0.0, "transparency.s_bar", self.s_bar,
                "s_bar > 0 [m] (distance from the tip where the faces become opaque)")
        require(float(self.support) > 0.0, "transparency.support", self.support,
                "support > 0 [m] (nodal support radius d_I)")
        require(1.0 <= float(self.kappa) < 1e3, "transparency.kappa", self.kappa,
                "kappa >= 1 (Organ et al.: 2); < 1 makes dr/dx infinite at the tip")

    def __call__(self, x, x_I, aux: Cracks):
        s0 = _norm(x - x_I)
        c, t, _ = _crossed(aux, x, x_I)  # [C, S]
        xc = x[None, None, :] + t[..., None] * (x_I - x)[None, None, :]  # crossing points
        tips = tip_positions(aux)  # [C, 2, 2]
        d2 = jnp.sum((xc[:, :, None, :] - tips[:, None, :, :]) ** 2, axis=-1)  # [C, S, 2]
        d2 = jnp.min(jnp.where(tip_mask(aux)[:, None, :], d2, _INF), axis=-1)  # [C, S]
        has_tip = jnp.any(tip_mask(aux), axis=-1)  # [C]
        d2 = jnp.where(c & has_tip[:, None], d2, 0.0)
        sc2 = jnp.max(d2, axis=-1)  # [C]: the most opaque crossing of each crack
        crossed = jnp.any(c, axis=-1)
        nz = sc2 > 0.0
        rel = jnp.where(nz, (jnp.where(nz, sc2, 1.0) / self.s_bar ** 2) ** (0.5 * self.kappa),
                        0.0)
        r_c = jnp.where(has_tip, s0 + self.support * rel, _INF)
        return jnp.max(jnp.where(crossed, r_c, s0))


@dataclass(frozen=True)
class Combined:
    """Several modifiers at once: r = max_k parts[k](x, x_I, aux[k])."""

    parts: tuple

    def __post_init__(self):
        require(isinstance(self.parts, tuple) and len(self.parts) >= 1, "combined.parts",
                self.parts, "a non-empty tuple of modifiers")

    def __call__(self, x, x_I, aux):
        rs = [p(x, x_I, a) for p, a in zip(self.parts, aux)]
        r = rs[0]
        for rk in rs[1:]:
            r = jnp.maximum(r, rk)
        return r
