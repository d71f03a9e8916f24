"""Hydrodynamic pressure on a rigid vertical dam face under a horizontal ground acceleration.

Set-up and conventions: 2-D reservoir of depth H on a horizontal rigid bed (y = 0 at the
base, y = H the free surface), vertical rigid dam face at x = 0, water at x > 0; the dam
(and, for a finite reservoir, the whole tank) is accelerated by a_h(t) in +x, i.e. into the
water. Every function returns the *hydrodynamic* pressure p_d = p − ρ g (H − y) [Pa]
(positive = compression on the face), linearised: small motion, free-surface condition
p_d = 0 at y = H (gravity waves neglected), water at rest at t = 0.

Modes: λ_n = (2n − 1)π/2 (seed 6.98), cos(λ_n y/H) vanishes at the surface and has zero
slope at the bed; the unit profile on [0, H] expands as 1 = Σ c_n cos(λ_n y/H) with
c_n = 2(−1)^(n+1)/λ_n.

1. Incompressible, infinite reservoir (Westergaard 1933, exact solution; Sharan 1985 =
   seed [76], seed 6.97)::

       p_d(x, y) = 2 ρ a_h H Σ_n (−1)^(n+1)/λ_n² · exp(−λ_n x/H) · cos(λ_n y/H)

   The seed prints cos(−λ_n y/h) with y measured from the surface; with y from the surface
   the profile would vanish at the bed and be largest at the surface, contrary to its own
   figures and to the literature — y here is the height above the base (digest errata 6.97).
   The time-independent pressure is established instantly by a suddenly applied constant
   a_h (added mass). Face values: p_d(0, 0) = (8G/π²) ρ a_h H = 0.7424 ρ a_h H (G Catalan's
   constant); resultant F = 2ρ a_h H² Σ 1/λ_n³ = (14 ζ(3)/π³) ρ a_h H² = 0.5428 ρ a_h H²
   acting 0.4014 H above the base (Westergaard's "0.543"; e.g. Chopra 1967, Chwang &
   Housner 1978).
2. Westergaard's parabola (seed 6.100 with y from the base: digest errata 6.100)
   p_W = 7/8 ρ a_h √(H (H − y)); F_W = 7/12 ρ a_h H² = 0.5833 ρ a_h H², at 0.4 H. It is a fit
   to his compressible series for long earthquake periods, 7.5 % above the exact resultant
   and 18 % above it at the base.
3. Incompressible, closed tank of length L (far wall accelerated with the dam): each mode
   is multiplied by tanh(λ_n L/(2H)) (solve X'' = (λ/H)² X with the same flux on both walls).
4. Compressible (linear acoustics, sound speed c), rigid dam, step in a_h at t = 0 (Chopra
   1967, J. Eng. Mech. Div. ASCE 93(6) 205–223, transform solution): per mode the face
   pressure is ρ a_h c c_n ∫_0^t J_0(ω_n τ) dτ with ω_n = c λ_n/H, i.e. the incompressible
   mode times I(ω_n t) = ∫_0^{ω_n t} J_0(u) du, which overshoots to 1.470 at ω_n t = 2.405
   and rings about 1 with decaying amplitude √(2/(π ω_n t)) (period 4H/c for n = 1).
   Closed tank of length L: the mode factor tanh(κL/2)/κ (κ² = s²/c² + (λ_n/H)²) expands
   into (4c²/L) Σ_k 1/(s² + Ω_nk²), Ω_nk = c √((λ_n/H)² + ((2k−1)π/L)²), giving
   (4c²/L) Σ_k (1 − cos Ω_nk t)/Ω_nk² in place of I(ω_n t)/(c λ_n/H) — it equals the
   infinite-reservoir answer exactly until the far wall's signal arrives at t = L/c.
A linear ramp a_h(t) = a_h min(t/t_ramp, 1) is the superposition (a_h/t_ramp)[R(t) − R(t −
t_ramp)] of the integrated step responses R.

All functions are numpy (float64). ``y`` may be any array; points above the surface get 0.
"""
from __future__ import annotations

import numpy as np
from scipy.special import itj0y0, j1

CATALAN = 0.915965594177219015
ZETA3 = 1.202056903159594285
# coefficient of ρ a_h H at the base and of ρ a_h H² for the resultant (incompressible series)
BASE_COEFF = 8.0 * CATALAN / np.pi ** 2            # 0.74244
FORCE_COEFF = 14.0 * ZETA3 / np.pi ** 3            # 0.54275
WESTERGAARD_FORCE_COEFF = 7.0 / 12.0               # 0.58333
WESTERGAARD_BASE_COEFF = 7.0 / 8.0


def lam(n_terms: int) -> np.ndarray:
    """λ_n = (2n − 1)π/2, n = 1..n_terms (seed 6.98)."""
    return (2.0 * np.arange(1, n_terms + 1) - 1.0) * np.pi / 2.0


def _profile(y, H, amp):
    """Σ_n amp_n cos(λ_n y/H) [..., n] · [n] -> [...]; zero above the surface."""
    y = np.asarray(y, dtype=float)
    ln = lam(amp.shape[-1])
    val = np.cos(np.multiply.outer(y / H, ln)) @ amp
    return np.where((y >= 0) & (y <= H), val, 0.0)


def westergaard(y, H, a_h, rho=1000.0):
    """Westergaard's parabola p = 7/8 ρ a_h √(H (H − y)) [Pa], y above the base (6.100)."""
    y = np.asarray(y, dtype=float)
    return np.where((y >= 0) & (y <= H), 0.875 * rho * a_h * np.sqrt(H * np.clip(H - y, 0, None)), 0.0)


def _check(n_terms):
    if int(n_terms) < 1:
        raise ValueError(f"n_terms = {n_terms}: needs >= 1")


def incompressible(y, H, a_h, rho=1000.0, x=0.0, L=None, n_terms=4000):
    """Exact incompressible hydrodynamic pressure [Pa] at (x, y) (seed 6.97 with errata).
    ``L`` None: infinite reservoir; else a closed tank of length L accelerated as a whole
    (face x = 0 only). Truncation error < 8ρ a_h H/(π² · 2(2N − 1)) (the tail of Σ 1/λ²);
    at the base the series alternates and the error is below the first omitted term."""
    _check(n_terms)
    ln = lam(n_terms)
    amp = 2.0 * rho * a_h * H * (-1.0) ** np.arange(n_terms) / ln ** 2
    if L is not None:
        if x != 0.0:
            raise ValueError("the closed-tank series is evaluated on the face (x = 0) only")
        amp = amp * np.tanh(ln * L / (2.0 * H))
    else:
        amp = amp * np.exp(-ln * x / H)
    return _profile(y, H, amp)


def _int_j0(u):
    """I(u) = ∫_0^u J_0 (scipy.special.itj0y0); 0 for u <= 0."""
    u = np.asarray(u, dtype=float)
    return np.where(u > 0, itj0y0(np.clip(u, 0, None))[0], 0.0)


def _int2_j0(u):
    """∫_0^u I(s) ds = u I(u) − u J_1(u) (integration by parts, ∫ s J_0 = s J_1); 0 for u <= 0."""
    u = np.asarray(u, dtype=float)
    uc = np.clip(u, 0, None)
    return np.where(u > 0, uc * _int_j0(uc) - uc * j1(uc), 0.0)


def compressible_factor(t, H, c, n_terms=400, t_ramp=0.0):
    """Per-mode ratio to the incompressible infinite-reservoir mode [n] at time t (step, or
    ramp of duration t_ramp), infinite reservoir: I(ω_n t) (see module, item 4)."""
    _check(n_terms)
    w = c * lam(n_terms) / H
    if t_ramp <= 0:
        return _int_j0(w * t)
    return (_int2_j0(w * t) - _int2_j0(w * (t - t_ramp))) / (w * t_ramp)


def compressible_factor_tank(t, H, c, L, n_terms=400, k_terms=4000, t_ramp=0.0):
    """As :func:`compressible_factor` for a closed tank of length L (both walls accelerated):
    (λ_n c/H)(4c²/L) Σ_k g(Ω_nk, t)/Ω_nk², g = 1 − cos Ωt (step) or its ramp superposition.
    The static part Σ_k 1/Ω² = tanh(λ_n L/2H) L H/(4 c² λ_n) is summed exactly; only the
    oscillating part is truncated at k_terms (error ≲ L λ_n/(π² H k_terms) of the mode)."""
    _check(n_terms)
    ln = lam(n_terms) / H                                                 # λ_n/H [1/m]
    k = 2.0 * np.arange(1, k_terms + 1) - 1.0
    om = c * np.sqrt(ln[:, None] ** 2 + (k[None, :] * np.pi / L) ** 2)   # Ω_nk [n, k]
    s0 = np.tanh(ln * L / 2.0) * L / (4.0 * c ** 2 * ln)                  # Σ_k 1/Ω² exactly

    def q(tt):  # Σ_k ∫_0^tt (1 − cos Ωτ)/Ω² dτ (ramp) or Σ_k (1 − cos Ω tt)/Ω² (step)
        if tt <= 0:
            return np.zeros_like(s0)
        if t_ramp <= 0:
            return s0 - (np.cos(om * tt) / om ** 2).sum(axis=1)
        return tt * s0 - (np.sin(om * tt) / om ** 3).sum(axis=1)

    resp = q(t) if t_ramp <= 0 else (q(t) - q(t - t_ramp)) / t_ramp
    return ln * (4.0 * c ** 2 / L) * resp


def compressible(y, H, a_h, t, c, rho=1000.0, L=None, n_terms=400, t_ramp=0.0, k_terms=4000):
    """Compressible (acoustic) hydrodynamic face pressure [Pa] at time t after a step (or
    a ramp of duration t_ramp) in a_h; rigid dam, infinite reservoir (L None) or closed tank
    of length L. Tends to :func:`incompressible` as c → ∞ or (ringing) as t → ∞."""
    ln = lam(n_terms)
    amp = 2.0 * rho * a_h * H * (-1.0) ** np.arange(n_terms) / ln ** 2
    if L is None:
        f = compressible_factor(t, H, c, n_terms, t_ramp)
    else:
        f = compressible_factor_tank(t, H, c, L, n_terms, k_terms, t_ramp)
    return _profile(y, H, amp * f)


def compressible_window(y, H, a_h, t, c, width=None, rho=1000.0, L=None, n_terms=400,
                        k_terms=4000):
    """Mean [Pa] of the step response :func:`compressible` over the window
    [t − width/2, t + width/2] (default width one acoustic period 4H/c), exact: the mean of
    a step response over a window of length w ending at t₂ is (R(t₂) − R(t₂ − w))/w, R its
    time integral, i.e. the response to a ramp of duration w at t₂ (module, last paragraph).
    Infinite reservoir: the ringing of I(ω_n t) about 1 averages out as c grows (rel. L2 to
    :func:`incompressible` 0.085 at c = 99, 0.011 at 400, 0.0048 at 600 m/s, H = 10 m,
    t = 0.17 s). Closed tank: its standing modes Ω_nk do not radiate and 4H/c is not their
    period, so the mean does not converge with c (see docs/validation/dam_reservoir.md)."""
    w = 4.0 * H / c if width is None else float(width)
    if not (np.isfinite(w) and w > 0):
        raise ValueError(f"width = {width}: needs > 0 [s]")
    return compressible(y, H, a_h, t + 0.5 * w, c, rho=rho, L=L, n_terms=n_terms, t_ramp=w,
                        k_terms=k_terms)


def force_incompressible(H, a_h, rho=1000.0, n_terms=4000, L=None):
    """Resultant per unit width [N/m] of :func:`incompressible` on the face, summed term by
    term (∫_0^H cos(λ_n y/H) dy = H (−1)^(n+1)/λ_n); → FORCE_COEFF ρ a_h H² for L = ∞."""
    ln = lam(n_terms)
    f = 2.0 * rho * a_h * H ** 2 / ln ** 3
    if L is not None:
        f = f * np.tanh(ln * L / (2.0 * H))
    return float(f.sum())


def moment_incompressible(H, a_h, rho=1000.0, n_terms=4000):
    """Moment about the base per unit width [N m/m] of the infinite-reservoir series:
    ∫_0^H y cos(λ_n y/H) dy = H² [(−1)^(n+1)/λ_n − 1/λ_n²]."""
    ln = lam(n_terms)
    s = (-1.0) ** np.arange(n_terms)
    return float((2.0 * rho * a_h * H * s / ln ** 2 * H ** 2 * (s / ln - 1.0 / ln ** 2)).sum())


def face_profile_l2(y, p_num, p_ref):
    """Relative L2 error ‖p_num − p_ref‖/‖p_ref‖ over samples y (trapezoid in y) []."""
    y = np.asarray(y, float)
    d = np.trapezoid((np.asarray(p_num) - p_ref) ** 2, y)
    return float(np.sqrt(d / np.trapezoid(np.asarray(p_ref) ** 2, y)))


def surface_rise(x, t, H, a_h):
    """Free-surface elevation η(x, t) [m] at distance x > 0 from the face, linear and
    incompressible, gravity neglected (the same model as :func:`incompressible`): the
    surface accelerates with −(1/ρ) ∂p_d/∂y = 2 a_h Σ exp(−λ_n x/H)/λ_n = (2 a_h/π)
    ln coth(π x/(4H)), so η = (a_h t²/π) ln coth(π x/(4H)) (log-singular at the face)."""
    x = np.asarray(x, float)
    return a_h * t ** 2 / np.pi * np.log(1.0 / np.tanh(np.pi * x / (4.0 * H)))


def _tank_modes_fd(H, a_h, t, c, g, rho, L, n_x, n_y, cfl=0.5):
    """Face p_d [n_y + 1] on the grid y_j = j H/n_y at time t after a step a_h, closed tank
    of length L, by finite differences in y per longitudinal mode (see
    :func:`compressible_gravity`); ``g`` may be an array [G] of gravities: returns [G, n_y+1]."""
    g = np.atleast_1d(np.asarray(g, float))
    m = 2.0 * np.arange(n_x) + 1.0                  # only odd modes carry (x − L/2)
    k = m * np.pi / L
    s = -4.0 * L / (m * np.pi) ** 2                 # cosine coefficients of x − L/2
    dy = H / n_y
    dt = cfl * dy / c / np.sqrt(1.0 + (k[-1] * dy / 2.0) ** 2)
    nt = max(int(np.ceil(t / dt)), 1)
    dt = t / nt
    force = (-c ** 2 * k ** 2 * rho * a_h * s)[None, :, None]
    k2 = (k ** 2)[None, :, None]

    def acc(Q):
        A = np.zeros_like(Q)      # the surface row stays 0 (Q there follows η)
        A[..., 1:-1] = (Q[..., 2:] - 2.0 * Q[..., 1:-1] + Q[..., :-2]) / dy ** 2
        A[..., 0] = 2.0 * (Q[..., 1] - Q[..., 0]) / dy ** 2      # ∂Q/∂y = 0 on the bed
        A = c ** 2 * (A - k2 * Q) + force
        A[..., -1] = 0.0
        return A

    def eta_acc(Q):   # ρ η_tt = −∂Q/∂y at the surface (one-sided, second order)
        return -(3.0 * Q[..., -1] - 4.0 * Q[..., -2] + Q[..., -3]) / (2.0 * dy) / rho

    Q = np.zeros((g.size, n_x, n_y + 1))
    eta = np.zeros((g.size, n_x))
    Qn = Q + 0.5 * dt ** 2 * acc(Q)                 # Störmer–Verlet from rest
    etan = eta + 0.5 * dt ** 2 * eta_acc(Q)
    Qn[..., -1] = rho * g[:, None] * etan
    Qo, Q, etao, eta = Q, Qn, eta, etan
    for _ in range(1, nt):
        Qn = 2.0 * Q - Qo + dt ** 2 * acc(Q)
        etan = 2.0 * eta - etao + dt ** 2 * eta_acc(Q)
        Qn[..., -1] = rho * g[:, None] * etan
        Qo, Q, etao, eta = Q, Qn, eta, etan
    return Q.sum(axis=1)


def compressible_gravity(y, H, a_h, t, c, g=9.81, rho=1000.0, L=20.0, n_x=200, n_y=100):
    """Linear acoustic face pressure p_d [Pa] of the closed tank (rigid dam and far wall, step
    a_h at t = 0) **with the linear gravity condition at the free surface** p_d = ρ g η,
    ∂η/∂t = v (instead of p_d = 0 of :func:`compressible`, which gravity-free linear theory
    and the incompressible series use): what a weakly compressible model with gravity solves
    in the small-amplitude limit. In the tank frame P = p_d + ρ a_h (x − L/2) obeys
    P_tt = c² ∇²P with ∂P/∂n = 0 on the walls, P(0+) = ρ a_h (x − L/2), and on y = H
    P = ρ g η + ρ a_h (x − L/2), ρ η_tt = −∂P/∂y; per longitudinal mode cos(mπx/L) (m odd)
    this is a 1-D problem in y, integrated by second-order finite differences (n_y cells)
    and Störmer–Verlet. Returned as :func:`compressible` (exact, Chopra) plus the difference
    of the numerical solutions with g and with g = 0, so the truncation (n_x modes, n_y cells)
    cancels to first order: with g = 0 it is the exact solution; the gravity part is
    converged to ≈ 2e-4 (rel. L2 of p_d) at the defaults (H = 10 m, c = 99 m/s, t = 0.17 s:
    +0.17 % of p_d at the bed, +2.5 % at 0.8 H, rel. L2 0.013 from :func:`compressible`;
    tests/test_reservoir_references.py; ≈ 3 s).
    Valid for t > 0 before gravity waves matter at O(1) (g t²/H ≪ 1)."""
    y = np.asarray(y, float)
    if not (np.isfinite(t) and t > 0):
        raise ValueError(f"t = {t}: needs > 0 [s]")
    for name, v in (("n_x", n_x), ("n_y", n_y)):
        if int(v) < 3:
            raise ValueError(f"{name} = {v}: needs >= 3")
    base = compressible(y, H, a_h, t, c, rho=rho, L=L)
    if g == 0.0:
        return base
    q = _tank_modes_fd(H, a_h, t, c, np.array([g, 0.0]), rho, L, int(n_x), int(n_y))
    yy = np.linspace(0.0, H, int(n_y) + 1)
    corr = np.interp(np.clip(y, 0.0, H), yy, q[0] - q[1])
    return base + np.where((y >= 0) & (y <= H), corr, 0.0)
