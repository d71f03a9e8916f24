"""Tests of the SPH initial-condition builders (mfjax/sph/builders.py)."""
import math

import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError
from mfjax.kernels import CubicSpline, WendlandC2
from mfjax.sph import builders as B


def _min_pair_distance(x):
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return d.min(), d


def test_cartesian_block_is_cell_centred():
    x = B.fill_rectangle([0.0, 0.0], [1.0, 0.5], 0.1)
    assert x.shape == (50, 2)
    assert np.allclose(x.min(0), [0.05, 0.05]) and np.allclose(x.max(0), [0.95, 0.45])
    dmin, _ = _min_pair_distance(x)
    assert dmin == pytest.approx(0.1)


def test_hexagonal_packing_4_48():
    dx = 0.1
    x = B.fill_rectangle([0.0, 0.0], [1.0, 1.0], dx, "hexagonal")
    ys = np.unique(np.round(x[:, 1], 12))
    assert np.allclose(np.diff(ys), dx * math.sqrt(3) / 2)
    row0 = np.sort(x[np.isclose(x[:, 1], ys[0]), 0])
    row1 = np.sort(x[np.isclose(x[:, 1], ys[1]), 0])
    assert row1[0] - row0[0] == pytest.approx(dx / 2)
    # close packing: every interior particle has exactly six neighbours at distance dx
    _, d = _min_pair_distance(x)
    interior = np.all((x > 0.25) & (x < 0.75), axis=1)
    counts = np.sum(np.isclose(d[interior], dx), axis=1)
    assert np.all(counts == 6)
    assert B.particle_volume(dx, "hexagonal") == pytest.approx(dx * dx * math.sqrt(3) / 2)


@pytest.mark.parametrize("packing", ["cartesian", "hexagonal"])
@pytest.mark.parametrize("kernel", [CubicSpline(dim=2), WendlandC2(dim=2)])
def test_masses_give_exact_interior_summation_density(packing, kernel):
    dx, h = 0.05, 2.6 * 0.05
    rho0 = 1000.0
    blk = B.fluid_block([0.0, 0.0], [1.0, 1.0], dx, packing, rho0=rho0, kernel=kernel, h=h,
                        kernel_correction="none")
    far = np.where(np.all((blk.x > h + 0.01) & (blk.x < 1.0 - h - 0.01), axis=1))[0]
    rho = B.summation_density(blk.x, blk.mass, kernel, h, far)
    assert np.max(np.abs(rho / rho0 - 1.0)) < 1e-12
    # default (lattice-normalised kernel, SPHConfig.kernel_correction): geometric masses,
    # and the summation density with the normalised kernel W·w_scale is exact
    blk = B.fluid_block([0.0, 0.0], [1.0, 1.0], dx, packing, rho0=rho0, kernel=kernel, h=h)
    assert np.allclose(blk.mass, rho0 * B.particle_volume(dx, packing))
    ws, _ = B.lattice_factors(kernel.name, 2, h, dx, packing)
    rho = ws * B.summation_density(blk.x, blk.mass, kernel, h, far)
    assert np.max(np.abs(rho / rho0 - 1.0)) < 1e-12
    # ... and the geometric volume dx² would not: the lattice sum differs at finite h/dx
    v_geo = B.particle_volume(dx, packing)
    assert abs(B.lattice_volume(kernel, h, dx, packing) / v_geo - 1.0) > 1e-5


def test_lattice_volume_tends_to_geometric_volume():
    k = CubicSpline(dim=2)
    errs = [abs(B.lattice_volume(k, f * 0.01, 0.01) / 1e-4 - 1.0) for f in (1.5, 3.0, 6.0)]
    assert errs[2] < errs[0] and errs[2] < 1e-3


def test_tank_walls_corners_and_normals():
    dx, n = 0.1, 3
    walls, segs = B.tank_walls(1.0, 0.5, dx, n)
    x = walls.x
    # 2 side walls (5 rows x 3) + bottom (10 x 3) + two full 3x3 corner squares
    assert walls.n == 15 + 15 + 30 + 18
    assert np.all(walls.kind == B.WALL)
    corner = x[(x[:, 0] < 0) & (x[:, 1] < 0)]
    assert corner.shape[0] == n * n
    assert np.allclose(np.sort(np.unique(np.round(corner[:, 0], 9))), [-0.25, -0.15, -0.05])
    # all wall particles outside the fluid region [0,1] x [0, inf), on the fluid lattice
    assert not np.any((x[:, 0] > 0) & (x[:, 0] < 1.0) & (x[:, 1] > 0))
    ij = (x - 0.05) / dx
    assert np.allclose(ij, np.round(ij), atol=1e-9)
    dmin, _ = _min_pair_distance(x)
    assert dmin == pytest.approx(dx)
    # normals: unit, into the fluid; radial in the corner squares
    assert np.allclose(np.linalg.norm(walls.normal, axis=1), 1.0)
    bottom = (x[:, 1] < 0) & (x[:, 0] > 0) & (x[:, 0] < 1)
    assert np.allclose(walls.normal[bottom], [0.0, 1.0])
    left = (x[:, 0] < 0) & (x[:, 1] > 0)
    assert np.allclose(walls.normal[left], [1.0, 0.0])
    right = (x[:, 0] > 1) & (x[:, 1] > 0)
    assert np.allclose(walls.normal[right], [-1.0, 0.0])
    cm = (x[:, 0] < 0) & (x[:, 1] < 0)
    radial = -x[cm] / np.linalg.norm(x[cm], axis=1, keepdims=True)
    assert np.allclose(walls.normal[cm], radial)
    # boundary lines: three segments, normals into the tank
    assert segs.n == 3
    assert np.allclose(segs.normal, [[1, 0], [0, 1], [-1, 0]])


def test_closed_polygon_walls_outside_and_spaced():
    # a rotated square container: general angles, closed, clockwise input orientation
    c, s = math.cos(0.3), math.sin(0.3)
    R = np.array([[c, -s], [s, c]])
    sq = np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float) @ R.T  # clockwise
    dx, n = 0.05, 2
    w = B.wall_layers(sq, dx, n, closed=True)
    assert not np.any(B.points_in_polygon(w.x, sq))
    dist = B._distance_to_polyline(w.x, sq, closed=True)
    assert dist.min() == pytest.approx(dx / 2, rel=1e-6)
    assert dist.max() <= math.sqrt(2) * n * dx + 1e-9
    dmin, _ = _min_pair_distance(w.x)
    assert dmin >= 0.5 * dx
    # normals point into the fluid: one step along the normal from the nearest wall point
    # lands inside the polygon for the innermost layer
    inner = np.isclose(dist, dx / 2)
    assert np.all(B.points_in_polygon(w.x[inner] + dx * w.normal[inner], sq))
    # the band is filled: every point of the band at depth < n dx has a wall particle near it
    probe = B.wall_layers(sq, dx / 2, 2 * n, closed=True).x
    d = np.linalg.norm(probe[:, None] - w.x[None], axis=-1).min(axis=1)
    assert d.max() < 0.75 * dx


def test_open_polyline_requires_side():
    with pytest.raises(ConfigError) as e:
        B.wall_layers([[0, 0], [1, 0]], 0.1, 2)
    assert e.value.field == "fluid_side"


def test_boundary_segments_split_and_orientation():
    segs = B.boundary_segments(B.open_tank(1.0, 0.5), fluid_side="left", max_length=0.2)
    assert segs.n == 3 + 5 + 3
    lengths = np.linalg.norm(segs.b - segs.a, axis=1)
    assert np.all(lengths <= 0.2 + 1e-12)
    assert np.isclose(lengths.sum(), 2.0)
    # same line reversed with the side flipped gives the same normals set
    segs2 = B.boundary_segments(B.open_tank(1.0, 0.5)[::-1], fluid_side="right")
    assert np.allclose(segs2.normal[::-1], B.boundary_segments(B.open_tank(1.0, 0.5),
                                                               fluid_side="left").normal)


def test_hydrostatic_density_4_46():
    rho0, g, c0, gam, H = 1000.0, 9.81, 25.0, 7.0, 0.6
    y = np.array([0.0, 0.3, 0.6, 0.7])
    rho = B.hydrostatic_density(y, H, rho0, g, c0, gam)
    Bc = rho0 * c0**2 / gam
    expect = rho0 * (1 + rho0 * g * np.maximum(H - y, 0) / Bc) ** (1 / gam)
    assert np.allclose(rho, expect)
    assert rho[0] > rho[1] > rho[2] == pytest.approx(rho0)
    # matching pressure: Tait EOS of the density gives rho0 g (H - y)
    assert np.allclose(B.tait_pressure(rho, rho0, c0, gam), [rho0 * g * H, rho0 * g * 0.3, 0, 0],
                       atol=1e-8)
    # seed 4.47: with c0^2 = 200 g H, B = 200 g H rho0 / gamma
    assert B.tait_B(rho0, math.sqrt(200 * g * H), gam) == pytest.approx(200 * g * H * rho0 / gam)


def test_dam_break_summation_density_at_walls():
    k = CubicSpline(dim=2)
    dx = 0.02
    h = 2.0 * dx
    ps, segs = B.dam_break(0.2, 0.2, 0.4, 0.3, dx, n_layers=3, kernel=k, h=h, c0=1e9)
    fl = np.where(ps.kind == B.FLUID)[0]
    # with c0 huge the density is uniform; bottom-left fluid particles see full support
    # (fluid + walls), so their summation density is rho0 to round-off
    near = fl[(ps.x[fl, 0] < 0.05) & (ps.x[fl, 1] < 0.05)]
    # (default masses: geometric, with the lattice-normalised kernel W·w_scale)
    ws, _ = B.lattice_factors("cubic_spline", 2, h, dx)
    rho = ws * B.summation_density(ps.x, ps.mass, k, h, near)
    assert np.allclose(rho, 1000.0, rtol=1e-12)
    assert ps.n_fluid == 100 and segs.n == 3


def test_dam_break_hydrostatic_masses_consistent():
    k = WendlandC2(dim=2)
    dx, h = 0.02, 2.6 * 0.02
    ps, _ = B.dam_break(0.4, 0.4, 0.8, 0.5, dx, kernel=k, h=h)
    fl = np.where(ps.kind == B.FLUID)[0]
    deep = fl[(ps.x[fl, 1] < 0.3) & (ps.x[fl, 0] > 0.1) & (ps.x[fl, 0] < 0.3)]
    rho = B.lattice_factors("wendland_c2", 2, h, dx)[0] * B.summation_density(
        ps.x, ps.mass, k, h, deep)
    # smooth linear-ish rho(y): the symmetric sum reproduces it to O(dx² rho'')
    assert np.max(np.abs(rho / ps.rho[deep] - 1)) < 1e-6
    assert np.all(ps.rho[deep] > 1000.0)


def test_periodic_channel_lattice_is_periodic():
    ch = B.periodic_channel(0.1, 0.05, 0.005, 3)
    p = ch.particles
    fl = p.kind == B.FLUID
    assert p.n_fluid == 20 * 10
    xs = np.unique(np.round(p.x[fl, 0], 12))
    assert xs[0] == pytest.approx(0.0025) and (ch.length - xs[-1]) == pytest.approx(0.0025)
    assert np.sum(p.group == B.BOTTOM_WALL_GROUP) == 60 and np.sum(p.group == B.TOP_WALL_GROUP) == 60
    assert np.all(p.x[p.group == B.TOP_WALL_GROUP, 1] > ch.height)
    assert np.all(p.x[p.group == B.BOTTOM_WALL_GROUP, 1] < 0)
    assert ch.periodic == (True, False) and ch.lo[1] < -0.015 and ch.hi[1] > 0.065
    with pytest.raises(ConfigError):
        B.periodic_channel(0.1, 0.05, 0.03)


@pytest.mark.parametrize("packing", ["cartesian", "hexagonal"])
def test_elliptical_drop_initial_condition(packing):
    R, dx, A0 = 1.0, 0.05, 100.0
    d = B.elliptical_drop(R, dx, A0, packing, c0=1400.0)
    r = np.linalg.norm(d.x, axis=1)
    assert r.max() < R
    area = d.n * B.particle_volume(dx, packing)
    assert area == pytest.approx(math.pi * R * R, rel=0.03)
    # seed 4.52 with da/dt = -aA: v = (-A x, A y), divergence free
    assert np.allclose(d.v, np.stack([-A0 * d.x[:, 0], A0 * d.x[:, 1]], 1))
    # incompressible initial pressure 0.5 rho A0^2 (R^2 - r^2)
    i = np.argmin(r)
    assert d.p[i] == pytest.approx(0.5 * 1000 * A0**2 * (R**2 - r[i] ** 2))
    assert np.allclose(B.tait_pressure(d.rho, 1000.0, 1400.0), d.p, rtol=1e-9, atol=1e-6)
    # symmetric about both axes
    assert np.abs(d.x.mean(axis=0)).max() < 1e-9


def test_fill_polygon_area_and_margin():
    L = np.array([[0, 0], [1, 0], [1, 0.5], [0.5, 0.5], [0.5, 1], [0, 1]], float)
    x = B.fill_polygon(L, 0.05)
    assert x.shape[0] * 0.05**2 == pytest.approx(0.75)
    assert np.all(B.points_in_polygon(x, L))
    xm = B.fill_polygon(L, 0.05, margin=0.06)
    assert xm.shape[0] < x.shape[0]
    assert B._distance_to_polyline(xm, L, True).min() >= 0.06
    # same lattice as the rectangle fill with a common origin
    xr = B.fill_rectangle([0, 0], [1, 0.5], 0.05)
    xp = B.fill_polygon([[0, 0], [1, 0], [1, 0.5], [0, 0.5]], 0.05, origin=(0, 0))
    assert np.allclose(np.sort(xr, axis=0), np.sort(xp, axis=0))
    xh = B.fill_polygon([[0, 0], [1, 0], [1, 1], [0, 1]], 0.05, "hexagonal", origin=(0, 0))
    assert np.allclose(np.sort(xh, axis=0), np.sort(B.fill_rectangle([0, 0], [1, 1], 0.05, "hexagonal"), axis=0))


@pytest.mark.parametrize("call, field", [
    (lambda: B.fill_rectangle([0, 0], [1, 1], -0.1), "dx"),
    (lambda: B.fill_rectangle([0, 0], [1, 1], 0.3), "dx"),
    (lambda: B.fill_rectangle([0, 0], [1, 1], 0.1, "square"), "packing"),
    (lambda: B.fill_rectangle([1, 0], [0, 1], 0.1), "hi - lo"),
    (lambda: B.wall_layers(B.open_tank(1, 1), 0.1, 0, fluid_side="left"), "n_layers"),
    (lambda: B.fill_polygon([[0, 0], [1, 1]], 0.1), "vertices"),
])
def test_bad_input_raises_config_error(call, field):
    with pytest.raises(ConfigError) as e:
        call()
    assert e.value.field == field
