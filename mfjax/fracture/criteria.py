"""Growth and initiation criteria (seed §6.2.3, §6.2.9, eq. 6.12–6.15, 6.75–6.78).

Maximum tangential stress (Erdogan & Sih, J. Basic Eng. 85 (1963) 519): the crack kinks to
the angle θ_c (tip frame, counter-clockwise positive) where σ_rθ = 0 and σ_θθ is maximal,
i.e. the root of K_I sin θ + K_II (3 cos θ − 1) = 0 (6.14b):

  θ_c = 2 arctan[(K_I − √(K_I² + 8 K_II²)) / (4 K_II)]
      = −2 arctan[2 K_II / (K_I + √(K_I² + 8 K_II²))]          (K_I > 0: no 0/0 at K_II = 0)

ERRATUM 6.14a: the seed's arctan(−2 K_I K_II/(K_I² + K_II²)) agrees only for small K_II.
Positive K_II gives a negative angle; pure mode II gives ∓70.53°.

Equivalent SIF (ERRATUM 6.15: the seed's closed form is odd in K_II and equals this only for
K_II > 0): K_eq = cos(θ_c/2)[K_I cos²(θ_c/2) − 1.5 K_II sin θ_c] (= √(2πr) σ_θθ(θ_c));
the crack grows when K_eq ≥ K_Ic (6.12).

Closed crack (K_I ≤ 0 from a solution whose traction-free faces interpenetrate):
physically the faces are in contact and carry the compression, so the tip has no mode-I
singularity (K_I = 0; a negative K_I in the MTS formula would subtract a compressive
singular σ_θθ that does not exist), and Coulomb friction μ on the faces cuts the shear
that drives mode II. The standard sliding-crack treatment (Horii & Nemat-Nasser,
J. Geophys. Res. 90 (1985) 3105; Ashby & Hallam, Acta Metall. 34 (1986) 497: τ_eff =
|τ| − μ|σ_n|, exact for a straight crack under uniform remote load):
  K_I,eff = 0,  K_II,eff = sign(K_II) max(|K_II| − μ |K_I|, 0)     (K_I < 0),
then MTS on the effective SIFs (:func:`closed_crack_sifs`). μ = 0: frictionless contact
(pure mode II, K_eq = 2/√3 |K_II|, kink ∓70.5°). Crack-face contact in the solve itself
is not modelled: for a straight crack the normal contact pressure changes K_II only
through the body's asymmetry.

Initiation (stresses tension-positive, [Pa]; Voigt ``[..., 3]`` or full ``[..., 2, 2]``):
- Rankine (6.75): σ_1 = max principal stress ≥ f_t; the crack opens normal to σ_1.
- Mohr–Coulomb (cohesion c, friction angle φ, principal stresses σ_max ≥ σ_min of the 3-D
  state incl. σ_zz): f = (σ_max − σ_min)/2 + (σ_max + σ_min)/2 · sin φ − c cos φ ≥ 0
  (uniaxial strengths f_t = 2c cos φ/(1 + sin φ), f_c = 2c cos φ/(1 − sin φ)).
- Ohlsson & Olofsson (6.76–6.78): surface Φ = q_s t_s² + t_n − q_n on a plane with normal
  and shear tractions t_n, t_s; maximised over the plane orientation it is
  Φ = q_s σ_s² + σ_m + 1/(4 q_s) − q_n (σ_s = (σ1 − σ2)/2, σ_m = (σ1 + σ2)/2) with the
  critical plane at cos 2α = 1/(2 q_s σ_s) from the σ_1 direction (6.78), valid for
  2 q_s σ_s ≥ 1; otherwise the Rankine branch Φ = σ_1 − q_n. (The seed states the range as
  σ_m ≤ q_n − 1/(2 q_s), which is the same condition on the surface Φ = 0; the σ_s form is
  used because it also holds off the surface, and it makes Φ C¹ across the branches.)
  q_n = tensile strength [Pa], q_s [1/Pa].
"""
from __future__ import annotations

import jax.numpy as jnp

from ..efg.material import principal_stresses


def _safe_sqrt(x):
    pos = x > 0.0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def kink_angle(K_I, K_II):
    """MTS kink angle θ_c [rad] in the tip frame. NaN-free value and gradient at K_II = 0
    (θ_c = 0 for K_I > 0); θ_c = 0 also for K_I ≤ 0 with K_II = 0 (a closed crack)."""
    K_I = jnp.asarray(K_I, dtype=float)
    K_II = jnp.asarray(K_II, dtype=float)
    root = _safe_sqrt(K_I ** 2 + 8.0 * K_II ** 2)
    den = K_I + root
    # K_I > 0: the rationalised form (den ≥ 2 K_I > 0); K_I ≤ 0: the closed form of the
    # text, whose denominator 4 K_II is non-zero unless K_II = 0 (then θ = 0).
    pos = K_I > 0.0
    a = jnp.where(pos, -2.0 * K_II / jnp.where(pos, den, 1.0), 0.0)
    nz = K_II != 0.0
    b = jnp.where(nz & ~pos, (K_I - root) / jnp.where(nz & ~pos, 4.0 * K_II, 1.0), 0.0)
    return 2.0 * jnp.arctan(jnp.where(pos, a, b))


def equivalent_sif(K_I, K_II, theta=None):
    """K_eq = cos(θ/2)[K_I cos²(θ/2) − 1.5 K_II sin θ] [Pa√m] at θ = θ_c (default)."""
    th = kink_angle(K_I, K_II) if theta is None else theta
    c = jnp.cos(0.5 * th)
    return c * (K_I * c ** 2 - 1.5 * K_II * jnp.sin(th))


def closed_crack_sifs(K_I, K_II, friction=0.0):
    """Effective SIFs of a tip whose faces close (module docstring): ``(K_I_eff,
    K_II_eff, closed)`` with closed = K_I < 0; open tips pass unchanged. ``friction``:
    Coulomb coefficient μ ≥ 0 of the crack faces."""
    K_I = jnp.asarray(K_I, dtype=float)
    K_II = jnp.asarray(K_II, dtype=float)
    closed = K_I < 0.0
    red = jnp.maximum(jnp.abs(K_II) - friction * jnp.abs(K_I), 0.0)
    return (jnp.where(closed, 0.0, K_I), jnp.where(closed, jnp.sign(K_II) * red, K_II),
            closed)


def mts(K_I, K_II, closure: bool = True, friction=0.0):
    """MTS at a tip with the closed-crack rule: ``(theta_c, K_eq, closed)`` from the
    effective SIFs of :func:`closed_crack_sifs` (``closure=False``: the raw SIFs, closed
    all False). The one place the growth loop and the arrest search evaluate MTS."""
    if closure:
        kI, kII, closed = closed_crack_sifs(K_I, K_II, friction)
    else:
        kI, kII = jnp.asarray(K_I, dtype=float), jnp.asarray(K_II, dtype=float)
        closed = jnp.zeros(jnp.shape(kI), bool)
    th = kink_angle(kI, kII)
    return th, equivalent_sif(kI, kII, th), closed


def grows(K_I, K_II, K_Ic):
    """Growth check K_eq ≥ K_Ic (6.12 with 6.15 errata) → bool."""
    return equivalent_sif(K_I, K_II) >= K_Ic


def _voigt(sigma):
    s = jnp.asarray(sigma, dtype=float)
    if s.ndim >= 2 and s.shape[-2:] == (2, 2):
        return jnp.stack([s[..., 0, 0], s[..., 1, 1], s[..., 0, 1]], -1)
    return s


def rankine(sigma, f_t):
    """Rankine / maximum principal stress (6.75).

    Returns ``(f, sigma_1, angle)``: f = σ_1 − f_t (≥ 0: initiation), σ_1 [Pa] and the
    angle [rad] of the σ_1 direction to the x axis; the new crack runs at angle + π/2.
    """
    s1, _, th = principal_stresses(_voigt(sigma))
    return s1 - f_t, s1, th


def mohr_coulomb(sigma, cohesion, friction_angle, sigma_zz=0.0):
    """Mohr–Coulomb failure function f (≥ 0: failure) [Pa]; ``friction_angle`` [rad],
    ``sigma_zz`` the out-of-plane stress (0 plane stress, ν(σ_xx + σ_yy) plane strain)."""
    s1, s2, _ = principal_stresses(_voigt(sigma))
    s3 = jnp.broadcast_to(jnp.asarray(sigma_zz, dtype=float), s1.shape)
    smax = jnp.maximum(s1, s3)
    smin = jnp.minimum(s2, s3)
    sp = jnp.sin(friction_angle)
    return 0.5 * (smax - smin) + 0.5 * (smax + smin) * sp - cohesion * jnp.cos(friction_angle)


def ohlsson_olofsson(sigma, q_s, q_n):
    """Ohlsson–Olofsson combined criterion (6.76–6.78), see the module docstring.

    Returns ``(phi, plane_angle)``: Φ [Pa] (≥ 0: initiation) and the angle [rad] of the
    critical plane's normal to the x axis (the σ_1 direction rotated by α, cos 2α =
    1/(2 q_s σ_s); α = 0 on the Rankine branch).
    """
    s1, s2, th = principal_stresses(_voigt(sigma))
    ss = 0.5 * (s1 - s2)
    sm = 0.5 * (s1 + s2)
    shear = 2.0 * q_s * ss >= 1.0
    ss_safe = jnp.where(shear, ss, 1.0)
    phi = jnp.where(shear, q_s * ss ** 2 + sm + 0.25 / q_s - q_n, s1 - q_n)
    c2a = jnp.where(shear, 1.0 / (2.0 * q_s * ss_safe), 1.0)
    inner = jnp.clip(c2a, -1.0, 1.0)
    ok = inner < 1.0
    alpha = jnp.where(ok, 0.5 * jnp.arccos(jnp.where(ok, inner, 0.0)), 0.0)
    return phi, th + alpha
