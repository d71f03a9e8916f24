"""The shipped defaults are accurate at depths, viscosities and resolutions other than the
validation cases' (issue 15 §2): a 2 m tank at rest and a Poiseuille flow at ν = 4e-6 m²/s,
run from the shipped scenes with only geometry, resolution and the case constants changed.
On the old defaults (plain Wendland C2 gradient at h = 2.6 dx, Morris η² bias) the tank
settled +3 % over ρ g d and the Poiseuille flow ran 5.4 % fast (both measured); the
``kernel_correction = "none"`` variant below checks that these tests can fail."""
import numpy as np
import pytest

from mfjax.sph import builders as B
from mfjax.sph import terms


def test_lattice_factors_wendland_reference_values():
    # M = Σ V x_ji ⊗ ∇W on the square lattice, V = dx²: summed independently here
    ws, gs = B.lattice_factors("wendland_c2", 2, 2.6e-2, 1e-2)
    q = np.arange(-5, 6)
    X, Y = [a.ravel().astype(float) for a in np.meshgrid(q, q)]
    r = np.hypot(X, Y) / 2.6
    w = np.where(r < 1, (1 - r) ** 4 * (1 + 4 * r), 0) * 7 / np.pi / 2.6 ** 2
    fq = np.where(r < 1, -20 * (1 - r) ** 3, 0) * 7 / np.pi / 2.6 ** 4  # W'(r)/r
    assert ws == pytest.approx(1 / w.sum(), rel=1e-9)
    assert gs == pytest.approx(1 / (-np.sum(fq * X * X)), rel=1e-9)
    assert 1 / gs == pytest.approx(0.9739, abs=1e-4)
    # tends to 1 as h/dx grows (quadrature error of a smooth kernel)
    assert abs(B.lattice_factors("wendland_c2", 2, 6.0, 1.0)[1] - 1) < 2e-3


def test_morris_operator_exact_on_lattice_for_quadratic_profile():
    # Σ_j laminar_morris = ν ∇²u exactly for u = y² on the corrected lattice (η-free form)
    h, dx, nu, rho = 2.6, 1.0, 1.0, 1000.0
    _, gs = B.lattice_factors("wendland_c2", 2, h, dx)
    q = np.arange(-4, 5)
    X, Y = [a.ravel().astype(float) for a in np.meshgrid(q, q)]
    r = np.hypot(X, Y) / h
    F = gs * np.where(r < 1, -20 * (1 - r) ** 3, 0) * 7 / np.pi / h ** 4
    v_ij = np.stack([0.0 - Y ** 2, 0 * Y], 1)  # u_i − u_j at i = origin
    acc = np.asarray(terms.laminar_morris(rho * dx * dx, rho, rho, nu, v_ij, F)).sum(0)
    assert acc[0] == pytest.approx(2.0 * nu, rel=1e-9)


def test_fourtakas_term_vanishes_on_hydrostatic_field():
    g = np.array([0.0, -9.81])
    rho0, c0 = 1000.0, 50.0
    xi = np.array([0.3, 0.4])
    xj = xi + np.array([[0.01, -0.02], [-0.02, 0.015], [0.0, 0.02]])
    def rho(x):  # hydrostatic, linearised: ∇ρ = ρ0 g / c0²
        return rho0 + rho0 / c0**2 * (x @ g)

    x_ij = xi - xj
    r2 = np.sum(x_ij**2, 1)
    gradW = -x_ij  # any vector ∥ x_ij
    dh = terms.hydrostatic_jump(x_ij, g, rho0, c0)
    d = terms.delta_molteni(1.0, rho(xi), rho(xj), x_ij, r2, gradW, 0.02, c0, 0.1, dh)
    d0 = terms.delta_molteni(1.0, rho(xi), rho(xj), x_ij, r2, gradW, 0.02, c0, 0.1)
    assert np.max(np.abs(d)) < 1e-9 * np.max(np.abs(d0))
    assert np.max(np.abs(d0)) > 0


def _tank(depth, n, t_end, **ov):
    from mfjax.validation.cases import hydrostatic as hy

    series, n_f, c0, cfg = hy.run_tank(depth, depth, depth / n, t_end, True,
                                       depths=(0.4 * depth, 0.6 * depth, 0.8 * depth),
                                       n_samples=12, overrides=ov)
    t = np.array([r[0] for r in series])
    P = np.stack([r[1] for r in series])[t >= 0.5 * t[-1]].mean(0)
    return P / (1000.0 * 9.81 * np.array([0.4, 0.6, 0.8]) * depth) - 1


def test_hydrostatic_2m_tank_with_shipped_defaults():
    # 2 m deep, dx = d/20, to t = 1.5 s (≈ 12 acoustic periods 4d/c0), pressure averaged
    # over the second half; float32 as shipped. Old defaults: +3.2 % here (new: 0.3 %).
    # The long run after the lattice rearranges: the slow test below
    err = _tank(2.0, 20, 1.5)
    assert np.max(np.abs(err)) < 0.01, err


@pytest.mark.slow
def test_hydrostatic_long_run_after_lattice_rearrangement():
    # 0.5 m deep, d/20, to t = 6 s = 26.6 √(d/g): long after the square lattice rearranges.
    # With c0 = 10 √(2 g d) the tank is self-similar (2 m to 6 s and 8 m to 12 s gave the
    # same errors to the last digit), so the depth enters only through t √(g/d).
    # h = 2.6 dx (the former default) settles 1.0–1.9 % low here; h = 3.0 dx: +0.2–0.4 %
    # (docs/validation/hydrostatic_long_run.md). ≈ 100 s on 2 busy cores.
    err = _tank(0.5, 20, 6.0)
    assert np.max(np.abs(err)) < 0.01, err


def _poiseuille(n, nu, **ov):
    from mfjax.scenes import build, load_scene
    from mfjax.sph.run import simulate
    from mfjax.validation.cases.channel_flows import channel_overrides
    from mfjax.validation.sph_references import channel_flows as ref

    t_end = 0.5 * ref.L_CH ** 2 / nu  # transient e^{-π²/2} ≈ 0.7 % of the steady profile
    sc = load_scene("poiseuille", channel_overrides(ref.L_CH / n) | {
        "physics.viscosity.nu": nu, "time.t_end": t_end, "output.interval": t_end} | ov)
    cfg, p, s, ex = build(sc)
    fl = np.asarray(s.kind) == 0
    st, _ = simulate(cfg, s, p, ex.n_steps, chunk=ex.n_steps)
    y, u = np.asarray(st.x)[fl, 1], np.asarray(st.v)[fl, 0]
    F = float(p.g[0])
    u_ref = ref.poiseuille(y, float(st.t), F, nu, ref.L_CH)
    return np.max(np.abs(u - u_ref)) / ref.poiseuille_max(F, nu, ref.L_CH)


def test_poiseuille_other_viscosity_with_shipped_defaults():
    assert _poiseuille(20, 4e-6) < 0.01


def test_poiseuille_plain_kernel_gradient_fails():
    # the same run with the plain kernel gradient at the former h = 2.6 dx (Σ V x ⊗ ∇W =
    # 0.974 I): the test above can fail (5.4 % measured; at h = 3.0 dx the plain gradient
    # is 1.2 % off, the lattice being nearly exact there)
    assert _poiseuille(20, 4e-6, **{"resolution.kernel_correction": "none",
                                    "resolution.h_over_dx": 2.6}) > 0.03
