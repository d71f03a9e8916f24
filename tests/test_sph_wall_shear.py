"""The log-law wall shear term (mfjax.sph.physics.wall_shear, SPHConfig.wall_shear).

Plate shear: water sliding at a uniform U over a flat wall (periodic in x, no gravity): the
wall function's traction per unit wall length, Σ_i m_i a_i,x / L, must equal −ρ u*² with
u* solved independently (scipy brentq) from the smooth / rough log law or the viscous
sublayer at the first row's distance dx/2, and the wall must carry the reaction."""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.sph import FLUID, WALL, SPHConfig, make_params, make_rates, make_state
from mfjax.sph.cache import allocate, make_neighbor_fns, wall_slots

DX, NX, NY, RHO0 = 0.01, 12, 8, 1000.0


def _plate(U):
    """Fluid rows at y = (j + ½) dx over three wall layers at y = −(k + ½) dx (face y = 0),
    period NX dx in x; fluid velocity (U, 0), walls at rest; masses ρ0 dx²."""
    i = np.arange(NX)
    fx, fy = np.meshgrid((i + 0.5) * DX, (np.arange(NY) + 0.5) * DX)
    wx, wy = np.meshgrid((i + 0.5) * DX, -(np.arange(3) + 0.5) * DX)
    x = np.r_[np.c_[fx.ravel(), fy.ravel()], np.c_[wx.ravel(), wy.ravel()]]
    nf = fx.size
    kind = np.r_[np.full(nf, FLUID), np.full(wx.size, WALL)]
    v = np.zeros_like(x)
    v[:nf, 0] = U
    return make_state(x, v=v, rho=np.full(len(x), RHO0), mass=np.full(len(x), RHO0 * DX * DX),
                      kind=kind, dtype=jnp.float64)


def _cfg(**kw):
    base = dict(dim=2, kernel="wendland_c2", h=2.6 * DX, dx=DX, lo=(0.0, -0.2),
                hi=(NX * DX, 0.3), periodic=(True, False), dtype="float64",
                viscosity=("monaghan",), wall_artificial_viscosity=False, wall_shear="log_law")
    base.update(kw)
    return SPHConfig(**base)


def _traction(cfg, U, nu):
    """(Σ_fluid m a_x, Σ_wall load_x) per unit wall length [Pa] of one rate evaluation."""
    s = _plate(U)
    spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
    nf = spec.n_head
    idx = make_neighbor_fns(cfg, spec, nf)[0](s.x).idx
    p = make_params(dtype=jnp.float64, c0=20.0, alpha=0.1, nu=nu, g=[0.0, 0.0])
    r = jax.jit(make_rates(cfg, n_fluid=nf, wall_slots=wall_slots(cfg, spec, nf), load=True))(
        s.x, s.v, s.rho, s.mass, s.kind, s.t, idx, p)
    m = np.asarray(s.mass)
    fl = np.asarray(s.kind) == FLUID
    L = NX * DX
    return (float(np.sum(m[fl] * np.asarray(r.dvdt)[fl, 0])) / L,
            float(np.asarray(r.load)[~fl, 0].sum()) / L, np.asarray(r.dvdt)[fl])


def _tau_analytic(U, y, nu, ks):
    """ρ u*² of the wall law written out: viscous sublayer U = u*² y/ν for y⁺ ≤ 11.53,
    else U/u* = ln(E y u*/(ν + E k_s u*/30))/κ (κ = 0.41, E = 9.8)."""
    us = math.sqrt(nu * U / y)
    if us * y / nu <= 11.53:
        return RHO0 * us * us
    f = lambda u: u / 0.41 * math.log(9.8 * y * u / (nu + 9.8 * ks * u / 30)) - U  # noqa: E731
    us = brentq(f, us, U)  # turbulent u* above the sublayer's, below U
    return RHO0 * us * us


@pytest.mark.parametrize("U,nu,ks", [(2.0, 1e-6, 0.0),       # log layer, y⁺ ≈ 490
                                     (0.5, 1e-6, 0.0),       # y⁺ ≈ 140
                                     (2.0, 1e-6, 2e-3),      # rough wall, k_s = dx/5
                                     (0.01, 1e-4, 0.0)])     # viscous sublayer, y⁺ ≈ 0.7
def test_plate_shear_traction_equals_the_wall_law(U, nu, ks):
    cfg = _cfg(wall_roughness=ks)
    tau = _tau_analytic(U, 0.5 * DX, nu, ks)
    fx, load_x, acc = _traction(cfg, U, nu)
    # the midpoint sum of 2|∂γ/∂y| over the rows is 1 to the lattice's quadrature error
    assert fx == pytest.approx(-tau, rel=0.02), (fx, tau)
    assert load_x == pytest.approx(-fx, rel=1e-10)  # the wall carries the reaction
    # only the rows within one support of the first wall layer (at −dx/2) are dragged,
    # all against the flow
    y = (np.arange(NY) + 0.5) * DX
    ax = acc[:, 0].reshape(NY, NX)
    near = y + 0.5 * DX < 2.6 * DX
    assert np.all(ax[near] < 0) and np.all(ax[~near] == 0)
    assert np.abs(acc[:, 1]).max() < 1e-9 * np.abs(acc[:, 0]).max()  # tangential only
    # removing the term (Π off on the walls) leaves no traction: the test measures the term
    off = dataclasses.replace(cfg, wall_shear="none")
    assert abs(_traction(off, U, nu)[0]) < 1e-9 * tau


def test_wall_shear_is_galilean_in_the_wall_frame():
    """Fluid and wall moving together: no shear."""
    cfg = _cfg()
    s = _plate(1.0)
    s = s._replace(v=jnp.zeros_like(s.v).at[:, 0].set(1.0))
    spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
    idx = make_neighbor_fns(cfg, spec, spec.n_head)[0](s.x).idx
    p = make_params(dtype=jnp.float64, c0=20.0, nu=1e-6, g=[0.0, 0.0])
    r = make_rates(cfg, n_fluid=spec.n_head)(s.x, s.v, s.rho, s.mass, s.kind, s.t, idx, p)
    assert np.abs(np.asarray(r.dvdt)).max() < 1e-9


def test_wall_shear_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="wall_shear"):
        _cfg(wall_shear="loglaw")
    with pytest.raises(ConfigError, match="wall_artificial_viscosity"):
        _cfg(wall_artificial_viscosity=True)
    with pytest.raises(ConfigError, match=r"wall_roughness.*dx/2"):
        _cfg(wall_roughness=0.6 * DX)
    with pytest.raises(ConfigError, match="wall_roughness"):
        _cfg(wall_roughness=-1e-3)


def test_scene_schema_validates_the_wall_shear_fields():
    from mfjax.scenes import load_scene

    on = {"physics.walls.shear": "log_law", "physics.walls.artificial_viscosity": False,
          "physics.viscosity.nu": 1e-6}
    load_scene("dam_break", on)  # valid
    for ov, field in [({"physics.walls.shear": "wall_function"}, "physics.walls.shear"),
                      ({**on, "physics.walls.artificial_viscosity": True},
                       "physics.walls.artificial_viscosity"),
                      ({**on, "physics.viscosity.nu": 0.0}, "physics.viscosity.nu"),
                      ({**on, "physics.walls.roughness": 1.0}, "physics.walls.roughness"),
                      ({**on, "physics.walls.roughness": -1.0}, "physics.walls.roughness")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            load_scene("dam_break", ov)


def test_fused_equals_reference_in_the_log_layer():
    """The log-law branch (y⁺ ≫ 11.5, smooth and rough) through the fused slab and the
    per-pair reference (test_sph_terms covers the sublayer branch with ν = 1e-3)."""
    from test_sph_run import cfg_for, column
    from test_sph_terms import _assert_rates_equal, _fused_and_reference

    s = column(6, 6, v=[2.0, -1.0])
    for ks in (0.02,):  # the smooth law is the same code with k_s = 0 (plate test)
        cfg = cfg_for(wall_artificial_viscosity=False, wall_shear="log_law", wall_roughness=ks)
        spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
        p = make_params(dtype=jnp.float64, c0=10.0, alpha=0.2, nu=1e-6)
        out, ref, nf = _fused_and_reference(cfg, s, p, spec, row_block=10)
        _assert_rates_equal(out, ref, nf)


@pytest.mark.parametrize("U,nu", [(2.0, 1e-6), (0.01, 1e-4)])  # log layer / sublayer
def test_grad_of_wall_traction_matches_fd(U, nu):
    """d(traction)/d(U) and d(traction)/d(ν) by jax.grad equal central differences (float64)."""
    cfg = _cfg(wall_roughness=1e-3)
    s = _plate(1.0)
    spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
    nf = spec.n_head
    idx = make_neighbor_fns(cfg, spec, nf)[0](s.x).idx
    rates = make_rates(cfg, n_fluid=nf)
    fl = jnp.asarray(np.asarray(s.kind) == FLUID)

    def traction(u, nu_):
        p = make_params(dtype=jnp.float64, c0=20.0, alpha=0.1, nu=1.0, g=[0.0, 0.0])
        p = p._replace(nu=nu_)
        v = jnp.where(fl[:, None], jnp.stack([u * jnp.ones(len(fl)), 0.0 * fl], -1), 0.0)
        r = rates(s.x, v, s.rho, s.mass, s.kind, s.t, idx, p)
        return jnp.sum(jnp.where(fl, s.mass * r.dvdt[:, 0], 0.0))

    f = jax.jit(traction)
    gU, gnu = jax.jit(jax.grad(traction, argnums=(0, 1)))(U, nu)
    fdU = (f(U * 1.0001, nu) - f(U * 0.9999, nu)) / (2e-4 * U)
    fdnu = (f(U, nu * 1.0001) - f(U, nu * 0.9999)) / (2e-4 * nu)
    assert float(gU) < 0 and float(gU) == pytest.approx(float(fdU), rel=1e-5)
    assert float(gnu) == pytest.approx(float(fdnu), rel=1e-4)
