"""Hydrodynamic dam-face pressure references (mfjax.validation.references.reservoir):
series convergence, the field equation and boundary conditions by finite differences,
published constants (Westergaard's exact 0.543 ρ a H² at 0.40 H vs his parabola's 7/12 at
0.4 H, base 0.743 vs 7/8), the acoustic transient's plane-wave start, its incompressible
limit and causality of the closed tank."""
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.validation.references import reservoir as R

H, A, RHO = 10.0, 1.0, 1000.0


def test_series_converges_within_its_tail_bounds():
    y = np.linspace(0.0, H, 41)
    ref = R.incompressible(y, H, A, n_terms=20000)
    for n in (10, 100, 1000):
        # |tail| <= Σ_{k>n} 2ρaH/λ_k² < 8ρaH/π² · 1/(2(2n − 1)); at the base the series
        # alternates: |tail| <= the first omitted term
        bound = 8 * RHO * A * H / np.pi ** 2 / (2 * (2 * n - 1))
        err = np.abs(R.incompressible(y, H, A, n_terms=n) - ref)
        assert err.max() <= bound, (n, err.max(), bound)
        assert err[0] <= 8 * RHO * A * H / (np.pi ** 2 * (2 * n + 1) ** 2) * 1.0001
    assert abs(R.incompressible(0.0, H, A, n_terms=100) - ref[0]) > 1e-3  # it does truncate


def test_published_constants():
    p0 = R.incompressible(0.0, H, A)
    assert p0 / (RHO * A * H) == pytest.approx(0.7424, abs=1e-4)          # 8 G/π²
    F = R.force_incompressible(H, A)
    assert F / (RHO * A * H ** 2) == pytest.approx(0.543, abs=5e-4)       # Westergaard 1933
    arm = R.moment_incompressible(H, A) / F
    assert arm / H == pytest.approx(0.4014, abs=1e-4)                      # ≈ 0.4 H
    # the resultant from the pressure profile by quadrature agrees with the term-wise sum
    y = np.linspace(0.0, H, 4001)
    assert np.trapezoid(R.incompressible(y, H, A, n_terms=1000), y) == pytest.approx(F, rel=2e-4)
    # Westergaard's parabola: 7/12 ρ a H² at 0.4 H, 7/8 ρ a H at the base
    pw = R.westergaard(y, H, A)
    Fw = np.trapezoid(pw, y)
    assert Fw / (RHO * A * H ** 2) == pytest.approx(7 / 12, rel=1e-4)
    assert np.trapezoid(pw * y, y) / Fw / H == pytest.approx(0.4, rel=1e-3)
    # the known ratios: parabola 7.5 % above the exact resultant, 18 % at the base
    assert F / Fw == pytest.approx(0.9305, abs=1e-4)
    assert p0 / R.westergaard(0.0, H, A) == pytest.approx(0.8485, abs=1e-4)


def test_series_solves_laplace_with_the_dam_boundary_conditions():
    eps = 1e-3
    y = np.linspace(0.5, 9.0, 12)
    x = 1.5
    p = lambda xx, yy: R.incompressible(yy, H, A, x=xx, n_terms=4000)  # noqa: E731
    lap = (p(x + eps, y) + p(x - eps, y) + p(x, y + eps) + p(x, y - eps) - 4 * p(x, y)) / eps ** 2
    assert np.abs(lap).max() < 1e-3 * RHO * A / H
    # face: ∂p/∂x = −ρ a_h (the dam accelerates into the water); bed: ∂p/∂y = 0; surface 0
    dpdx = (p(1e-4, y) - p(0.0, y)) / 1e-4
    np.testing.assert_allclose(dpdx, -RHO * A, rtol=2e-3)
    assert abs(p(2.0, 1e-5) - p(2.0, 0.0)) / 1e-5 < 1e-6 * RHO * A
    assert abs(R.incompressible(H, H, A)) < 1e-9 * RHO * A * H
    assert R.incompressible(H + 1.0, H, A) == 0.0


def test_surface_rise_matches_the_series_gradient():
    x = np.array([0.3, 1.0, 5.0])
    t = 0.2
    eps = 1e-4
    dpdy = (R.incompressible(H, H, A, x=x[0], n_terms=20000)
            - R.incompressible(H - eps, H, A, x=x[0], n_terms=20000)) / eps
    # η = −t²/(2ρ) ∂p/∂y at the surface
    assert R.surface_rise(x[0], t, H, A) == pytest.approx(-t ** 2 / (2 * RHO) * dpdy, rel=2e-3)
    assert np.all(np.diff(R.surface_rise(x, t, H, A)) < 0)


def test_acoustic_transient_starts_as_a_plane_wave():
    c, t = 99.05, 0.05
    y = np.array([0.0, 2.0, 4.0])             # (H − y)/c > t: the surface signal not yet there
    p = R.compressible(y, H, A, t, c, n_terms=4000)
    np.testing.assert_allclose(p, RHO * c * A * t, rtol=2e-3)
    assert np.all(R.compressible(y, H, A, 0.0, c) == 0.0)


def test_acoustic_mode_overshoot_and_incompressible_limit():
    c = 99.05
    w1 = c * np.pi / (2 * H)
    f = R.compressible_factor(2.404826 / w1, H, c, n_terms=1)
    assert f[0] == pytest.approx(1.4703, abs=1e-4)                 # max of ∫J0 at j0,1
    # a slow ramp (t_ramp = 50 periods of mode 1) loads quasi-statically: incompressible
    y = np.linspace(0.0, H, 21)
    tr = 50 * 4 * H / c
    pc = R.compressible(y, H, A, 1.2 * tr, c, n_terms=400, t_ramp=tr)
    assert R.face_profile_l2(y, pc, R.incompressible(y, H, A)) < 0.01
    # the same on a stiffer fluid with a step, averaged over one acoustic period
    c2 = 1483.0
    ts = np.linspace(0.17 - 2 * H / c2, 0.17 + 2 * H / c2, 81)
    pm = np.mean([R.compressible(y, H, A, t, c2, n_terms=400) for t in ts], axis=0)
    assert R.face_profile_l2(y, pm, R.incompressible(y, H, A)) < 0.02


def test_closed_tank_is_causal_and_tends_to_the_tanh_series():
    c, L = 99.05, 20.0
    y = np.linspace(0.0, H, 21)
    for t in (0.05, 0.12, 0.19):                          # before L/c = 0.202 s
        pi = R.compressible(y, H, A, t, c)
        pt = R.compressible(y, H, A, t, c, L=L)
        assert np.abs(pt - pi).max() < 1e-4 * np.abs(pi).max(), t
    t = 0.3                                               # after: the far wall's suction
    d = R.face_profile_l2(y, R.compressible(y, H, A, t, c, L=L), R.compressible(y, H, A, t, c))
    assert d > 0.1
    # slow ramp in the tank: incompressible tank series, tanh(λ L/2H) per mode
    tr = 50 * 4 * H / c
    pt = R.compressible(y, H, A, 1.2 * tr, c, L=L, t_ramp=tr)
    ptanh = R.incompressible(y, H, A, L=L)
    assert R.face_profile_l2(y, pt, ptanh) < 0.01
    assert ptanh[0] / R.incompressible(0.0, H, A) < 0.93   # a 2H tank lowers the face load
    assert R.force_incompressible(H, A, L=L) == pytest.approx(
        np.trapezoid(R.incompressible(np.linspace(0, H, 4001), H, A, L=L, n_terms=1000),
                     np.linspace(0, H, 4001)), rel=2e-4)


def test_window_mean_is_the_brute_force_mean_and_tends_to_the_series_only_without_far_wall():
    """compressible_window = the time mean of the step response over one acoustic period
    4H/c (checked by quadrature of compressible()); for an infinite reservoir it tends to
    the incompressible series (within 0.5 % at c = 600 m/s, t = 0.17 s; 8.5 % off at
    c = 99 where the instantaneous profile is 45 % off); in the closed 20 m tank the tank
    modes do not average out (> 3 % off the tanh series at every c tried)."""
    y = np.linspace(0.0, H, 101)
    t = 0.17
    for c, L in ((300.0, None), (300.0, 20.0)):
        kw = dict(n_terms=40, k_terms=300) if L else dict(n_terms=100)
        w = 4 * H / c
        ts = np.linspace(t - w / 2, t + w / 2, 401)
        bf = np.trapezoid([R.compressible(y, H, A, tt, c, L=L, **kw) for tt in ts], ts,
                          axis=0) / w
        ex = R.compressible_window(y, H, A, t, c, L=L, **kw)
        assert R.face_profile_l2(y, ex, bf) < 1e-5, (c, L)
    inc = R.incompressible(y, H, A)
    e = {c: R.face_profile_l2(y, R.compressible_window(y, H, A, t, c), inc)
         for c in (99.05, 600.0, 1483.0)}
    assert e[99.05] > 0.05 and e[600.0] < 0.005 and e[1483.0] < 0.002, e
    assert R.face_profile_l2(y, R.compressible(y, H, A, t, 99.05), inc) > 0.4
    tank = R.incompressible(y, H, A, L=20.0)
    for c in (300.0, 600.0, 1483.0):
        et = R.face_profile_l2(y, R.compressible_window(y, H, A, t, c, L=20.0, n_terms=100,
                                                        k_terms=1000), tank)
        assert et > 0.03, (c, et)
    with pytest.raises(ValueError):
        R.compressible_window(y, H, A, t, 300.0, width=0.0)


def test_compressible_gravity_is_exact_without_gravity_and_converges_with_it():
    """The tank-mode finite-difference solver of compressible_gravity reproduces Chopra's
    closed form at g = 0 (an independent check of the solver), and its gravity correction
    is converged in the grid and first order in g (linear theory)."""
    y = np.linspace(0.0, H, 51)
    c, t = 99.05, 0.17
    exact = R.compressible(y, H, A, t, c, L=20.0)
    fd0 = R._tank_modes_fd(H, A, t, c, 0.0, RHO, 20.0, 200, 50)[0]
    assert R.face_profile_l2(np.linspace(0, H, 51), fd0, exact) < 2e-3
    assert np.array_equal(R.compressible_gravity(y, H, A, t, c, g=0.0), exact)
    coarse = R.compressible_gravity(y, H, A, t, c, n_x=100, n_y=50) - exact
    fine = R.compressible_gravity(y, H, A, t, c) - exact
    assert R.face_profile_l2(y, coarse + exact, fine + exact) < 1e-3   # measured 5.3e-4
    # the surface load ρ g η > 0 at the rising face raises p_d, most near the surface
    assert np.all(fine[:-1] > 0) and fine[40] > 5 * fine[0]
    half = R.compressible_gravity(y, H, A, t, c, g=9.81 / 2, n_x=100, n_y=50) - exact
    np.testing.assert_allclose(half[:-1], coarse[:-1] / 2, rtol=0.02)
    with pytest.raises(ValueError, match="t = "):
        R.compressible_gravity(y, H, A, 0.0, c)
