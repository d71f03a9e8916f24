"""Scene schema, loading, overrides, shipped scenes and build()."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.errors import ConfigError
from mfjax.scenes import build, find_scene, iter_fields, list_scenes, load_scene, to_toml
from mfjax.scenes import loader
from mfjax.sph import builders as B

ROOT = Path(__file__).resolve().parents[1]

TINY = {
    "scene": {"name": "tiny"},
    "resolution": {"dx": 0.05},
    "geometry": {"fluid": [{"shape": "rectangle", "lo": [0.0, 0.0], "hi": [0.2, 0.4],
                            "initial": "hydrostatic"}],
                 "walls": [{"shape": "tank", "width": 0.6, "height": 0.5}]},
    "time": {"t_end": 0.05},
}

SHIPPED = ["dam_break", "hydrostatic", "elliptical_drop", "poiseuille", "couette"]


def test_shipped_scenes_present_and_valid():
    assert set(SHIPPED) <= set(list_scenes())
    for name in SHIPPED:
        sc = load_scene(name)
        assert sc.name == name
        # the echoed source reproduces the same scene
        assert load_scene(tomllib.loads(sc.source)) == sc


@pytest.mark.parametrize("name", SHIPPED)
def test_to_toml_round_trip(name):
    data = tomllib.loads(find_scene(name).read_text())
    assert tomllib.loads(to_toml(data)) == data


def test_defaults_and_typed_access():
    sc = load_scene(TINY)
    assert sc.physics.viscosity.alpha == 0.1 and sc.physics.eos.c0 == "auto"
    assert sc.h == pytest.approx(0.05 * 3.0)  # schema default h_over_dx
    assert sc.geometry.fluid[0].hi == (0.2, 0.4)
    with pytest.raises(Exception):
        sc.physics.viscosity.alpha = 1.0  # frozen


@pytest.mark.parametrize("override, field", [
    ({"physics.walls.lj_r0_over_dx": 0.0}, "physics.walls.lj_r0_over_dx"),
    ({"physics.viscosity.alpha": -1.0}, "physics.viscosity.alpha"),
    ({"physics.viscosity.alfa": 0.1}, "physics.viscosity.alfa"),
    ({"physics.eos.kind": "stiff"}, "physics.eos.kind"),
    ({"physics.eos.c0": "fast"}, "physics.eos.c0"),
    ({"resolution.dx": "0.1"}, "resolution.dx"),
    ({"resolution.dx": 0.0}, "resolution.dx"),
    ({"resolution.kernel": "gauss"}, "resolution.kernel"),
    ({"geometry.fluid.0.hi": [0.2]}, "geometry.fluid[0].hi"),
    ({"geometry.fluid.0.hi": [-1.0, 0.4]}, "geometry.fluid[0].hi"),
    ({"geometry.fluid.0.shape": "polygon"}, "geometry.fluid[0].vertices"),
    ({"geometry.walls.0.layers": 50}, "geometry.walls[0].layers"),
    ({"geometry.walls.0.layers": 2.5}, "geometry.walls[0].layers"),
    ({"time.t_end": -1}, "time.t_end"),
    ({"time.dtype": "float16"}, "time.dtype"),
    ({"output.fields": ["x", "vorticity"]}, "output.fields"),
    ({"output.interval": -1.0}, "output.interval"),
    ({"physics.xsph.enabled": 1}, "physics.xsph.enabled"),
    ({"physics.delta_sph.kind": "molteni", "physics.density": "summation"}, "physics.delta_sph.kind"),
    ({"domain.periodic": [True, False]}, "domain.lo"),
    ({"outputs.interval": 0.01}, "outputs"),
    ({"time.skin": 1.0}, "time.skin"),
])
def test_bad_fields_name_the_dotted_path(override, field):
    with pytest.raises(ConfigError) as e:
        load_scene(TINY, override)
    assert e.value.field == field
    assert field in str(e.value)


def test_missing_required_fields():
    d = {k: v for k, v in TINY.items() if k != "resolution"}
    with pytest.raises(ConfigError) as e:
        load_scene(d)
    assert e.value.field == "resolution"
    d = dict(TINY, resolution={"h_over_dx": 2.0})
    with pytest.raises(ConfigError) as e:
        load_scene(d)
    assert e.value.field == "resolution.dx" and "<missing>" in str(e.value)
    with pytest.raises(ConfigError) as e:
        load_scene(dict(TINY, geometry={"fluid": []}))
    assert e.value.field == "geometry.fluid"


def test_toml_syntax_error_and_unknown_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[scene\nname = 1\n")
    with pytest.raises(ConfigError) as e:
        load_scene(p)
    assert "valid TOML" in str(e.value)
    with pytest.raises(ConfigError) as e:
        load_scene(tmp_path / "nope.toml")
    assert e.value.field == "scene"


def test_overrides_change_resolution_and_parse_override():
    a = build(load_scene("hydrostatic"))[3]
    b = build(load_scene("hydrostatic", {"resolution.dx": 0.05}))[3]
    assert a.particles.n_fluid == 40 * 20 and b.particles.n_fluid == 20 * 10
    assert loader.parse_override("resolution.dx=0.01") == ("resolution.dx", 0.01)
    assert loader.parse_override("resolution.packing=hexagonal") == ("resolution.packing", "hexagonal")
    assert loader.parse_override("geometry.fluid.0.hi=[1, 2]") == ("geometry.fluid.0.hi", [1, 2])
    with pytest.raises(ConfigError):
        loader.parse_override("resolution.dx")
    with pytest.raises(ConfigError):
        load_scene(TINY, {"geometry.fluid.3.hi": [1, 1]})


def test_every_schema_field_is_documented():
    doc = (ROOT / "docs" / "scenes.md").read_text()
    missing = [p for p, _ in iter_fields() if f"`{p}`" not in doc]
    assert not missing, missing


def test_scene_dir_symlink_and_package_fallback(monkeypatch):
    assert loader.REPO_SCENES.resolve() == loader.PACKAGE_SCENES.resolve()
    assert find_scene(None).name == "dam_reservoir.toml"
    # a non-editable install has no <repo>/scenes: the package copy must be used
    monkeypatch.setattr(loader, "REPO_SCENES", Path("/nonexistent/scenes"))
    assert loader.scene_dir() == loader.PACKAGE_SCENES
    assert find_scene(None) == loader.PACKAGE_SCENES / "dam_reservoir.toml"
    for name in SHIPPED:
        assert (loader.PACKAGE_SCENES / f"{name}.toml").is_file()
        assert not (loader.PACKAGE_SCENES / f"{name}.toml").is_symlink()
    # ... and the build ships them as package data
    pp = tomllib.loads((ROOT / "pyproject.toml").read_text())
    pats = pp["tool"]["setuptools"]["package-data"]["mfjax.scenes"]
    assert any(sorted(loader.PACKAGE_SCENES.glob(Path(p).name)) for p in pats if p.startswith("data/"))


def test_build_hydrostatic_consistency():
    from mfjax.sph import FLUID, MOVING_WALL, eos

    cfg, params, state, ex = build(load_scene("hydrostatic"))
    sc = ex.scene
    H = 0.5
    assert ex.c0 == pytest.approx(10 * math.sqrt(2 * 9.81 * H))
    hs = 0.5 * sc.h
    dt_cfl = 0.4 * hs / (1.05 * ex.c0 + math.sqrt(2 * 9.81 * H))
    dt_visc = 0.4 * hs / (1.05 * ex.c0 * (1 + 0.6 * 0.1))
    assert ex.dt <= min(dt_cfl, dt_visc) and ex.dt > 0.95 * min(dt_cfl, dt_visc)
    assert ex.steps_per_frame * ex.dt == pytest.approx(0.05)
    assert ex.n_steps == 20 * ex.steps_per_frame
    assert cfg.h == pytest.approx(sc.h) and cfg.kernel == "wendland_c2"
    assert float(params.c0) == pytest.approx(ex.c0, rel=1e-6)
    kind = np.asarray(state.kind)
    assert np.sum(kind == FLUID) == 800 and not np.any(kind == MOVING_WALL)
    # densities reproduce the hydrostatic pressure through the solver's own EOS
    rho = np.asarray(state.rho, np.float64)
    p = np.asarray(eos.pressure("tait", rho, params._replace(
        **{k: np.float64(getattr(params, k)) for k in ("rho0", "c0", "gamma", "p0")})))
    y = np.asarray(ex.particles.x[:, 1])
    fl = kind == FLUID
    assert np.allclose(p[fl], 1000 * 9.81 * (H - y[fl]), rtol=1e-3, atol=2.0)
    # summation density equals the intended density in the bulk and along the floor
    k = ex.kernel
    sel = np.where(fl & (np.abs(ex.particles.x[:, 0] - 0.5) < 0.1) & (y < 0.3))[0]
    # (geometric masses with the lattice-normalised kernel of the default kernel_correction)
    ws, _ = cfg.kernel_scales
    rs = ws * B.summation_density(ex.particles.x, ex.particles.mass, k, sc.h, sel)
    assert np.max(np.abs(rs / ex.particles.rho[sel] - 1)) < 1e-6
    assert cfg.lo[0] < -0.075 and cfg.hi[1] >= 0.7


def test_build_couette_moving_lid_and_periodic():
    from mfjax.sph import MOVING_WALL

    cfg, params, state, ex = build(load_scene("couette"))
    assert cfg.periodic == (True, False)
    kind = np.asarray(state.kind)
    lid = kind == MOVING_WALL
    assert lid.sum() == 10 * 3
    assert np.allclose(np.asarray(state.v)[lid], [2.5e-5, 0.0])
    assert np.all(np.asarray(state.x)[lid, 1] > 1e-3)
    assert cfg.viscosity == ("laminar",) and cfg.no_slip
    assert float(params.nu) == pytest.approx(1e-6)
    # laminar viscous limit λ1·0.125 h_s²/ν governs
    hs = 0.5 * ex.h
    assert ex.dt <= 0.4 * 0.125 * hs * hs / 1e-6


def test_build_elliptical_drop_velocity_and_pressure():
    cfg, params, state, ex = build(load_scene("elliptical_drop"))
    x = np.asarray(state.x)
    v = np.asarray(state.v)
    assert np.allclose(v, np.stack([-100 * x[:, 0], 100 * x[:, 1]], 1))
    assert 1800 < state.n < 2100
    r2 = np.sum(x * x, 1)
    i = np.argmin(r2)
    p = ex.particles.p
    assert p[i] == pytest.approx(0.5 * 1000 * 100**2 * (1 - r2[i]))
    assert cfg.wall_pressure == "none" and float(params.g[1]) == 0.0


def test_build_lj_lines_segments():
    cfg, _, _, ex = build(load_scene(TINY, {"physics.walls.repulsion": "lj_lines",
                                            "physics.walls.pressure": "none",
                                            "geometry.walls.0.layers": 0}))
    assert cfg.repulsion == "lj_lines" and len(cfg.wall_segments) == 3
    assert ex.particles.n == ex.particles.n_fluid
    assert np.allclose(ex.segments.normal, [[1, 0], [0, 1], [-1, 0]])


def test_build_error_names_scene_field():
    with pytest.raises(ConfigError) as e:
        build(load_scene(TINY, {"resolution.dx": 0.03}))
    assert e.value.field == "resolution.dx"


def test_probe_fn_values_and_gradient_vs_finite_differences():
    import jax
    import jax.numpy as jnp

    from mfjax.scenes import make_probe_fn, probe_names

    sc = load_scene(TINY, {"probes.pressure": [{"name": "pb", "position": [0.1, 0.1]}],
                           "probes.surge_front": True})
    cfg, params, state, ex = build(sc)
    assert probe_names(ex) == ("pb", "surge_front")
    f = make_probe_fn(ex)
    x = jnp.asarray(ex.particles.x)
    mass, rho, p = (jnp.asarray(a) for a in (ex.particles.mass, ex.particles.rho, ex.particles.p))
    fluid = jnp.asarray(ex.particles.kind == B.FLUID)
    vals = np.asarray(f(x, mass, rho, p, fluid))
    # Shepard interpolation of the hydrostatic field at y = 0.1 (H = 0.4)
    assert vals[0] == pytest.approx(1000 * 9.81 * 0.3, rel=0.02)
    assert vals[1] == pytest.approx(0.2)  # front: last column at 0.175 + dx/2
    # reverse mode vs central differences, w.r.t. the particle positions
    g = jax.grad(lambda xx: f(xx, mass, rho, p, fluid)[0])(x)
    rng = np.random.default_rng(0)
    d = jnp.asarray(rng.normal(size=x.shape)) * fluid[:, None]
    eps = 1e-6
    fd = (f(x + eps * d, mass, rho, p, fluid)[0] - f(x - eps * d, mass, rho, p, fluid)[0]) / (2 * eps)
    assert float(jnp.sum(g * d)) == pytest.approx(float(fd), rel=1e-6)
