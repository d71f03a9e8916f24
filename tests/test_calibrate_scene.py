"""mfjax calibrate: data files, names, bounds, the [calibration] section, transforms, and
the gradient of the calibration loss (reverse mode through the nested-checkpoint rollout
and forward-mode Jacobian) against central finite differences (float64)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.calibrate.data import read_observations, write_csv
from mfjax.calibrate.model import ParamSpec, build_problem, check_param
from mfjax.calibrate.run import _names, parse_bounds, parse_window
from mfjax.errors import ConfigError
from mfjax.scenes import load_scene

PROBES = ("p1", "p2", "surge_front")

TINY = {
    "scene": {"name": "tiny_dam"},
    # h = 2.6 dx: the 4 x 6 column is smaller than one support at the default 3.0 dx
    "resolution": {"dx": 0.025, "h_over_dx": 2.6},
    "geometry": {"fluid": [{"shape": "rectangle", "lo": [0.0, 0.0], "hi": [0.1, 0.15],
                            "initial": "hydrostatic"}],
                 "walls": [{"shape": "tank", "width": 0.25, "height": 0.2, "layers": 3}]},
    "physics": {"eos": {"c0": 10.0}, "viscosity": {"terms": ["monaghan"], "alpha": 0.2}},
    "time": {"t_end": 0.006, "dtype": "float64"},
    "output": {"interval": 0.002},
    "probes": {"surge_front": True, "pressure": [{"name": "p1", "position": [0.0, 0.03]},
                                                 {"name": "p2", "position": [0.0, 0.08]}]},
}


def _csv(tmp_path, cols, name="d.csv"):
    p = tmp_path / name
    write_csv(p, cols)
    return p


def test_time_series_and_profile_files_are_read(tmp_path):
    t = np.array([0.0, 0.1, 0.2])
    a = _csv(tmp_path, {"time": t, "p1": [1.0, 2.0, np.nan], "surge_front": [0.1, 0.2, 0.3]})
    b = _csv(tmp_path, {"time": [0.1, 0.1, 0.2], "x": [0, 0, 0], "y": [1, 2, 1],
                        "u": [3.0, 4.0, 5.0]}, "prof.csv")
    obs = read_observations([a, b], PROBES, ("u",))
    assert obs.names == ("p1", "surge_front", "u")
    assert obs.get("u").kind == "profile" and obs.get("u").points.shape == (3, 2)
    sel = obs.select(["p1"], (0.05, 0.2))  # NaN sample and t = 0 dropped
    np.testing.assert_array_equal(sel.get("p1").time, [0.1])
    import h5py
    h = tmp_path / "r.h5"
    with h5py.File(h, "w") as f:  # the layout of mfjax run's results.h5
        f["probes/time"] = t
        f["probes/p2"] = [1.0, 2.0, 3.0]
    assert read_observations([h], PROBES).names == ("p2",)


@pytest.mark.parametrize("cols,field", [
    ({"time": [0.0, 0.2, 0.1], "p1": [1, 2, 3]}, "column 'time', row 4"),
    ({"time": [0.0, 0.1, 0.1], "p1": [1, 2, 3]}, "column 'time', row 4"),
    ({"time": [0.0, np.nan], "p1": [1, 2]}, "column 'time', row 3"),
    ({"time": [0.0, 0.1], "p3": [1, 2]}, "column 'p3'"),
    ({"t": [0.0, 0.1], "p1": [1, 2]}, "columns"),
])
def test_bad_data_files_name_the_item(tmp_path, cols, field):
    p = _csv(tmp_path, cols)
    with pytest.raises(ConfigError) as e:
        read_observations([p], PROBES)
    assert field in e.value.field and str(p) in e.value.field


def test_unreadable_and_ragged_files(tmp_path):
    with pytest.raises(ConfigError, match="existing CSV or HDF5"):
        read_observations([tmp_path / "nope.csv"], PROBES)
    p = tmp_path / "r.csv"
    p.write_text("time,p1\n0.0,1\n0.1\n")
    with pytest.raises(ConfigError) as e:
        read_observations([p], PROBES)
    assert "row 3" in e.value.field
    p.write_text("time,p1\n0.0,abc\n")
    with pytest.raises(ConfigError) as e:
        read_observations([p], PROBES)
    assert "column 'p1'" in e.value.field


def test_names_bounds_window_and_start():
    sc = load_scene(TINY)
    with pytest.raises(ConfigError) as e:
        _names(["c0", "c00"], sc)
    assert e.value.field == "--fit" and e.value.value == "c00"
    with pytest.raises(ConfigError, match="numerical setting"):
        _names(["dt"], sc)
    with pytest.raises(ConfigError, match="one or more"):
        _names(None, sc)
    assert parse_bounds(["c0=5:40,alpha=:1"]) == {"c0": (5.0, 40.0), "alpha": (None, 1.0)}
    with pytest.raises(ConfigError):
        parse_bounds(["c0=40:5"])
    with pytest.raises(ConfigError):
        parse_bounds(["c0"])
    assert parse_window("0.1:0.5") == (0.1, 0.5)
    with pytest.raises(ConfigError):
        parse_window("0.5:0.1")
    with pytest.raises(ConfigError) as e:  # a bound excluding the start value
        check_param(ParamSpec("c0", 10.0, 12.0, 40.0), "--bounds c0")
    assert e.value.field == "--bounds c0.lo"
    with pytest.raises(ConfigError) as e:
        check_param(ParamSpec("c0", 10.0, None, 9.0), "calibration.param[0]")
    assert e.value.field == "calibration.param[0].hi"
    with pytest.raises(ConfigError):
        check_param(ParamSpec("p0", -1.0, transform="log"), "x")


def test_calibration_section_is_validated_field_by_field():
    ok = dict(TINY, calibration={"fit": ["c0", "alpha"], "window": [0.0, 0.004],
                                 "param": [{"name": "c0", "lo": 5.0, "hi": 20.0}],
                                 "signal": [{"name": "p1", "sigma": 100.0}]})
    c = load_scene(ok).calibration
    assert c.fit == ("c0", "alpha") and c.param[0].hi == 20.0 and c.iterations == 50
    bad = [({"fit": ["speed"]}, "calibration.fit"),
           ({"fit": ["c0"], "iterations": 0}, "calibration.iterations"),
           ({"fit": ["c0"], "window": [0.5, 0.1]}, "calibration.window"),
           ({"fit": ["c0"], "param": [{"name": "alpha"}]}, "calibration.param[0].name"),
           ({"fit": ["c0"], "param": [{"name": "c0", "lo": 3.0, "hi": 2.0}]},
            "calibration.param[0].hi"),
           ({"fit": ["c0"], "signal": [{"name": "p1", "weight": 1.0, "sigma": 2.0}]},
            "calibration.signal[0].sigma"),
           ({"fit": ["c0"], "optimizer": "bfgs"}, "calibration.optimizer"),
           ({"fit": ["c0"], "colour": 1}, "calibration.colour"),
           ({"fit": ["c0"], "profile": [{"name": "u", "field": "T"}]},
            "calibration.profile[0].field")]
    for sec, field in bad:
        with pytest.raises(ConfigError) as e:
            load_scene(dict(TINY, calibration=sec))
        assert e.value.field == field, (sec, e.value)


@pytest.mark.parametrize("spec,x", [(ParamSpec("c0", 20.0), 20.0),
                                    (ParamSpec("c0", 20.0, 5.0, 40.0), 33.0),
                                    (ParamSpec("c0", 20.0, 5.0), 7.0),
                                    (ParamSpec("c0", 20.0, None, 40.0), 39.0),
                                    (ParamSpec("p0", -3.0), -5.0)])
def test_transforms_round_trip_and_stay_inside(spec, x):
    r = spec.resolved()
    assert math.isclose(float(r.to_x(jnp.asarray(r.to_z(x)))), x, rel_tol=1e-12)
    for z in (-30.0, 30.0):
        v = float(r.to_x(jnp.asarray(z)))
        assert (r.lo is None or v >= r.lo) and (r.hi is None or v <= r.hi)


@pytest.mark.slow  # one SPH rollout compiled three ways: ~1 min alone, 8 min on a loaded machine
def test_grad_of_calibration_loss_matches_central_differences(tmp_path):
    """jax.grad of ½Σr² through the checkpointed rollout (3 frames of 3 steps, nested
    below the frame) vs central FD, and the forward-mode Jacobian's Jᵀr."""
    sc = load_scene(TINY)
    t = np.array([0.002, 0.004, 0.006])
    p = _csv(tmp_path, {"time": t, "p1": [900.0, 800.0, 700.0], "p2": [300.0, 250.0, 200.0],
                        "surge_front": [0.11, 0.115, 0.12]})
    obs = read_observations([p], PROBES)
    specs = [check_param(ParamSpec("c0", 10.0, 5.0, 20.0), "c0"),
             check_param(ParamSpec("alpha", 0.2), "alpha")]
    pb = build_problem(sc, obs, specs, dt=0.002 / 3, checkpoint=(1,))
    assert pb.steps_per_frame == 3 and pb.plan.blocks == (3, 1)
    res = pb.holder["residuals"]

    def loss(z):
        r, _ = res(z)
        return 0.5 * jnp.sum(r * r)

    z0 = jnp.asarray(pb.z0)
    g = jax.jit(jax.grad(loss))(z0)
    f = jax.jit(loss)
    for k in range(2):
        e = jnp.zeros(2).at[k].set(1e-5)
        fd = (f(z0 + e) - f(z0 - e)) / 2e-5
        assert abs(float(g[k])) > 0
        assert abs(float(g[k] - fd)) <= 1e-5 * abs(float(fd)), (k, float(g[k]), float(fd))
    from mfjax.calibrate.fit import _jac_with_aux
    (r, aux), J = jax.jit(lambda z: _jac_with_aux(res, z))(z0)
    assert int(aux[0]) == 0
    np.testing.assert_allclose(np.asarray(J).T @ np.asarray(r), np.asarray(g), rtol=1e-9)


def test_cli_refuses_bad_input_naming_the_item(tmp_path, capsys):
    """exit 2 before any rollout: unknown constant, bound excluding the start, a data
    column that is no probe, a non-monotonic time column."""
    from mfjax.cli import main
    from mfjax.scenes import to_toml

    scene = tmp_path / "tiny.toml"
    scene.write_text(to_toml(TINY))
    good = _csv(tmp_path, {"time": [0.002, 0.004], "p1": [1.0, 2.0]})
    cases = [
        (["--fit", "c0,speed"], "--fit = 'speed'"),
        (["--fit", "c0", "--bounds", "c0=12:40"], "--bounds c0.lo"),
        (["--fit", "c0", "--bounds", "alpha=0:1"], "--bounds = 'alpha'"),
        (["--fit", "c0", "--window", "0.5:0.1"], "--window"),
    ]
    for extra, msg in cases:
        assert main(["calibrate", str(scene), "--data", str(good), *extra,
                     "--out", str(tmp_path / "o")]) == 2
        assert msg in capsys.readouterr().err, (extra, msg)
    bad = _csv(tmp_path, {"time": [0.002, 0.004], "p9": [1.0, 2.0]}, "bad.csv")
    assert main(["calibrate", str(scene), "--data", str(bad), "--fit", "c0"]) == 2
    assert "column 'p9'" in capsys.readouterr().err
    back = _csv(tmp_path, {"time": [0.004, 0.002], "p1": [1.0, 2.0]}, "back.csv")
    assert main(["calibrate", str(scene), "--data", str(back), "--fit", "c0"]) == 2
    assert "strictly increasing" in capsys.readouterr().err


def test_a_gradient_that_cannot_fit_is_refused_with_the_estimate():
    from mfjax import remat
    from mfjax.calibrate.fit import check_memory

    plan = remat.plan(5000, 1_000_000, 70_000_000)
    with pytest.raises(ConfigError) as e:
        check_memory(3 * 2 ** 30, "the gradient", max_memory="1G", plan=plan)
    assert e.value.field == "calibration" and "3 GiB" in str(e.value.value)
    assert "checkpoint plan" in e.value.allowed and "--max-memory" in e.value.allowed
    check_memory(2 ** 20, "the gradient", max_memory="1G")  # fits: no error


@pytest.mark.slow  # compiles an SPH rollout's Jacobian: ~1 min alone
def test_cli_calibration_writes_the_run_directory(tmp_path, capsys):
    """mfjax calibrate end to end on data made by the model at c0 = 10: recovers c0 from
    a start 30 % off and writes values, covariance, history, fit CSV and figures."""
    import json

    from mfjax.cli import main
    from mfjax.scenes import to_toml

    sc = load_scene(TINY)
    t = np.array([0.002, 0.004, 0.006])
    grid = _csv(tmp_path, {"time": t, "p1": np.ones(3), "p2": np.ones(3)}, "grid.csv")
    obs = read_observations([grid], PROBES)
    pb = build_problem(sc, obs, [check_param(ParamSpec("c0", 10.0, 5.0, 20.0), "c0")])
    r = pb.residuals_at(pb.z0)
    cols = {"time": t}
    for s in obs.series:
        cols[s.name] = r[pb.signal_slices[s.name]] / math.sqrt(pb.weights[s.name]) + s.value
    data = _csv(tmp_path, cols, "data.csv")
    scene = tmp_path / "tiny.toml"
    scene.write_text(to_toml(TINY))
    out = tmp_path / "run"
    assert main(["calibrate", str(scene), "--data", str(data), "--fit", "c0",
                 "--bounds", "c0=5:20", "--set", "physics.eos.c0=13.0", "--iterations", "20",
                 "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "c0 = " in cap.out and "iter " in cap.err
    res = json.loads((out / "calibration.json").read_text())
    assert abs(res["values"]["c0"] - 10.0) < 1e-4 * 10.0, res["values"]
    assert res["start"]["c0"] == 13.0 and res["iterations"] >= 1
    for f in ("history.csv", "fit_p1.csv", "fit_p2.csv", "fit.png", "loss.png"):
        assert (out / f).is_file(), f
