"""mfjax calibrate beyond SPH scenes: solid scenes (K_Ic from an arrest length; the
arrest-length data file, the fit names of each scene kind, the standard error of a single
datum), coupled scenes (names and signals), and the adam path of the fit loop on a model
with a known answer."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.calibrate.data import read_arrest, write_csv
from mfjax.calibrate.fit import fit
from mfjax.calibrate.model import ParamSpec, check_param
from mfjax.calibrate.problem import FunctionProblem
from mfjax.calibrate.run import _names
from mfjax.errors import ConfigError
from mfjax.scenes import load_scene
from mfjax.validation.cases.calibrate import DCB_SCENE as DCB

jax.config.update("jax_enable_x64", True)


def _decay_problem(k_true=3.0, start=4.5, noise=None, sigma=None, seed=0):
    """d_i = 2 exp(−k t_i): fit k (log transform)."""
    t = np.linspace(0.05, 1.0, 20)
    d = 2.0 * np.exp(-k_true * t)
    if noise is not None:
        d = d + noise * np.random.default_rng(seed).standard_normal(t.shape)
    sw = 1.0 / (sigma if sigma is not None else 1.0)

    def res(theta, D, SW):
        return SW * (2.0 * jnp.exp(-theta[0] * jnp.asarray(t)) - D)

    spec = check_param(ParamSpec("k", start), "k")
    return FunctionProblem(res, [spec], d, sw, sample_times=t,
                           absolute_sigma=sigma is not None), t, d


def test_adam_recovers_a_known_constant():
    """optax adam (reverse-mode gradient) from +50 %: k = 3 to 1e-5, the loss falls by
    orders of magnitude, the best iterate is returned and its covariance is finite."""
    pb, _, _ = _decay_problem()
    res = fit(pb, optimizer="adam", iterations=400, learning_rate=0.05, tol=0.0)
    assert abs(res.values["k"] - 3.0) < 1e-5 * 3.0, res.values
    losses = [h["loss"] for h in res.history]
    assert losses[0] > 1e6 * res.loss and res.loss == pytest.approx(min(losses), rel=1e-6,
                                                                      abs=1e-30)
    assert res.iterations == 400 and res.evaluations == 402  # 401 gradients + final Jacobian
    # Gauss–Newton on the same problem converges in a few iterations to the same value
    gn = fit(pb, iterations=50, stages=1)
    assert abs(gn.values["k"] - 3.0) < 1e-9 and gn.iterations < 15


def test_adam_learning_rate_matters_and_bad_optimizer_is_named():
    pb, _, _ = _decay_problem()
    slow = fit(pb, optimizer="adam", iterations=20, learning_rate=1e-4, tol=0.0)
    assert abs(slow.values["k"] - 4.5) < 0.01  # 20 steps of 1e-4 in log k barely move it
    with pytest.raises(ConfigError) as e:
        fit(pb, optimizer="lbfgs")
    assert e.value.field == "calibration.optimizer"


def test_standard_error_with_declared_sigma_and_without():
    """Known σ (absolute): σ_k = σ / ‖∂m/∂k‖ — the linear propagation, checked against the
    closed form; the truth lies within 2 σ_k of the noisy fit. A single datum without σ
    has no residual variance: NaN."""
    sig = 0.01
    pb, t, d = _decay_problem(noise=sig, sigma=sig, seed=3)
    res = fit(pb, iterations=50, stages=1)
    k = res.values["k"]
    dm = -2.0 * t * np.exp(-k * t)  # ∂m/∂k at the fit
    assert res.stderr["k"] == pytest.approx(sig / np.linalg.norm(dm), rel=1e-8)
    assert abs(k - 3.0) <= 2 * res.stderr["k"]
    one = FunctionProblem(lambda th, D, SW: SW * (th[:1] ** 2 - D),
                          [check_param(ParamSpec("a", 1.5), "a")], [4.0], 1.0)
    r1 = fit(one, iterations=50, stages=1)
    assert abs(r1.values["a"] - 2.0) < 1e-9 and math.isnan(r1.stderr["a"])
    one.absolute_sigma = True  # σ = 1 declared: σ_a = 1 / |2a|
    r2 = fit(one, iterations=50, stages=1)
    assert r2.stderr["a"] == pytest.approx(0.25, rel=1e-8)


@pytest.mark.parametrize("cols, field", [
    ({"length": [0.6]}, "column 'length'"),
    ({"crack": [0.0]}, "columns"),
    ({"arrest_length": [0.6, 0.7]}, "rows"),
    ({"arrest_length": [-0.6]}, "column 'arrest_length'"),
    ({"arrest_length": [0.6], "end": [2.0]}, "column 'end'"),
    ({"arrest_length": [0.6], "crack": [0.5]}, "column 'crack'"),
])
def test_arrest_files_name_the_item(tmp_path, cols, field):
    p = tmp_path / "a.csv"
    write_csv(p, cols)
    with pytest.raises(ConfigError) as e:
        read_arrest(p)
    assert field in e.value.field, e.value


def test_arrest_file_is_read(tmp_path):
    p = tmp_path / "a.csv"
    write_csv(p, {"arrest_length": [0.7], "crack": [0.0], "end": [1.0]})
    obs, crack, end = read_arrest(p)
    assert obs.series[0].name == "arrest_length" and obs.series[0].value[0] == 0.7
    assert (crack, end) == (0, 1)
    with pytest.raises(ConfigError, match="one arrest-length file"):
        read_arrest([p, p])


def test_fit_names_per_scene_kind():
    solid = load_scene(DCB)
    assert solid.kind == "solid" and solid.calibration.fit == ("K_Ic",)
    assert _names(None, solid) == ["K_Ic"]
    with pytest.raises(ConfigError) as e:
        _names(["E"], solid)
    assert e.value.field == "--fit" and "K_Ic/E" in e.value.allowed
    with pytest.raises(ConfigError) as e:  # an SPH constant in a solid scene's section
        load_scene(DCB, {"calibration.fit": ["c0"]})
    assert e.value.field == "calibration.fit" and e.value.value == "c0"
    with pytest.raises(ConfigError) as e:
        _names(["K_Ic"], load_scene("dam_break"))
    assert e.value.field == "--fit" and e.value.value == "K_Ic"
    dam = load_scene("dam_reservoir")
    assert _names(["E", "c0"], dam) == ["E", "c0"]
    from mfjax.calibrate.coupled import signal_names

    names = signal_names(dam)
    assert "u_crest_x" in names and "p_face_0m" in names and "p_face_10m" in names


def test_solid_calibration_refuses_settings_it_cannot_use(tmp_path):
    from mfjax.calibrate.run import calibrate_scene

    p = tmp_path / "a.csv"
    write_csv(p, {"arrest_length": [0.7]})
    sc = load_scene(DCB, {"solid.modifier": "visibility"})
    with pytest.raises(ConfigError) as e:
        calibrate_scene(sc, [p])
    assert e.value.field == "solid.modifier"
    with pytest.raises(ConfigError) as e:
        calibrate_scene(load_scene(DCB, {"solid.growth.enabled": False}), [p])
    assert e.value.field == "solid.growth.enabled"
    with pytest.raises(ConfigError) as e:
        calibrate_scene(load_scene(DCB), [p], window="0:1")
    assert e.value.field == "--window"
    with pytest.raises(ConfigError) as e:  # the bound excludes the scene's start value
        calibrate_scene(load_scene(DCB), [p], bounds={"K_Ic": (2e5, 3e5)})
    assert e.value.field == "--bounds K_Ic.lo"


class _Stream:
    def __init__(self, tty):
        self.text, self.tty = "", tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return self.tty


@pytest.mark.parametrize("tty", [True, False])
def test_progress_bar_of_a_fit(tty):
    """The fit drives IterationProgress: on a terminal one line redrawn with \\r (messages
    on their own lines), in a log one plain line per iteration."""
    from mfjax.io.progress import IterationProgress

    pb, _, _ = _decay_problem()
    st = _Stream(tty)
    bar = IterationProgress(stream=st, label="decay ")
    res = fit(pb, iterations=50, stages=1, progress=bar)
    bar.close()
    n = len(res.history)
    assert st.text.count(" iter ") == n and f"iter {res.iterations}/50" in st.text
    assert "compiled in" in st.text
    if tty:
        assert st.text.count("\r") == n and st.text.endswith("\n")
        # after the message line only the bar's redraws: no newline between iterations
        assert st.text.split("compiled in", 1)[1].count("\n") == 2
    else:
        assert "\r" not in st.text and st.text.count("\n") == n + 1


@pytest.mark.slow  # growth loop to arrest, a few times: minutes on a loaded 2-core machine
def test_kic_from_arrest_length_end_to_end(tmp_path):
    """Synthetic truth on the dcb_arrest scene: data a*(K_Ic = 1.5e5), start +40 %:
    K_Ic recovered to 1e-6; the problem's Jacobian (reverse mode through the IFT custom_vjp)
    against central differences of the whole growth loop; the standard error is
    σ/|da*/dK_Ic| with the declared σ."""
    from mfjax.calibrate.model import ParamSpec, check_param
    from mfjax.calibrate.run import calibrate_scene
    from mfjax.calibrate.solid import ArrestProblem

    K = 1.5e5
    grid = tmp_path / "g.csv"
    write_csv(grid, {"arrest_length": [1.0]})
    obs, crack, end = read_arrest(grid)
    spec = [check_param(ParamSpec("K_Ic", K, 1.0e5, 2.8e5), "K_Ic")]
    pb = ArrestProblem(load_scene(DCB), obs, spec, crack, end, absolute_sigma=True)
    ap, res = pb.arrest_point(K)
    assert res.stop_reason == "arrest" and res.n_increments >= 2 and ap.a_star > 0.55
    # J = ∂r/∂z = √w · da*/dK · dK/dz against central differences of a*(K)
    z = pb.z0
    r, J, _ = pb.evaluate("jac", z)
    dK = 1e-6 * K
    fd = (float(pb.a_star(K + dK)) - float(pb.a_star(K - dK))) / (2 * dK)
    sw = float(np.asarray(pb.holder["data"][1])[0])
    np.testing.assert_allclose(float(J[0, 0]), sw * fd * pb.dx_dz(z)[0], rtol=1e-5)
    sigma = 0.02 * ap.a_star
    sc = load_scene(DCB, {"solid.growth.K_Ic": 1.4 * K, "calibration.signal":
                                   [{"name": "arrest_length", "sigma": sigma}]})
    data = tmp_path / "a.csv"
    write_csv(data, {"arrest_length": [ap.a_star]})
    out = calibrate_scene(sc, [data], problem=pb, out_dir=tmp_path / "run", figures=False)
    f = out.fit
    assert abs(f.values["K_Ic"] - K) < 1e-6 * K, f.values
    assert f.converged and 1 <= f.iterations <= 20
    np.testing.assert_allclose(f.stderr["K_Ic"], sigma * abs(ap.dKeq_da), rtol=1e-4)
    assert (tmp_path / "run" / "calibration.json").is_file()
    assert out.summary["increments"] == res.n_increments


@pytest.mark.slow  # compiles the coupled rollout's forward-mode Jacobian: minutes
def test_coupled_residual_jacobian_vs_central_differences(tmp_path):
    """Forward-mode Jacobian of the coupled calibration residuals (E, c0; initial state
    from the EOS at c0) against central differences, float64."""
    from mfjax.calibrate.coupled import CoupledProblem, signal_names
    from mfjax.calibrate.data import read_observations
    from mfjax.calibrate.model import ParamSpec, check_param

    sc = load_scene("dam_reservoir", {"resolution.dx": 0.5, "solid.h": 1.0,
                                      "physics.body.amplitude": [5.0, 0.0],
                                      "coupling.probe_heights": [0.0], "time.t_end": 0.02})
    t = np.array([0.01, 0.02])
    grid = tmp_path / "g.csv"
    write_csv(grid, {"time": t, "u_crest_x": [1e-6, 2e-6], "p_face_0m": [1e3, 2e3]})
    obs = read_observations([grid], signal_names(sc))
    specs = [check_param(ParamSpec("E", 21e9, 5e9, 60e9), "E"),
             check_param(ParamSpec("c0", 99.05, 60.0, 160.0), "c0")]
    pb = CoupledProblem(sc, obs, specs)
    z = pb.z0
    r, J, _ = pb.evaluate("jac", z)
    J = np.asarray(J)
    h = 1e-4
    for k in range(2):
        e = np.eye(2)[k] * h
        fd = (pb.residuals_at(z + e) - pb.residuals_at(z - e)) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, rtol=2e-4, atol=1e-6 * np.abs(fd).max())
    assert np.all(np.abs(J).max(axis=0) > 0)


def test_profile_data_from_hdf5(tmp_path):
    """A profile file may be HDF5 (datasets time, x, y, <profile>), as a time series can."""
    h5py = pytest.importorskip("h5py")
    from mfjax.calibrate.data import read_observations

    p = tmp_path / "prof.h5"
    with h5py.File(p, "w") as f:
        f["time"] = np.array([0.1, 0.1, 0.2])
        f["x"] = np.zeros(3)
        f["y"] = np.array([0.1, 0.2, 0.1])
        f["u_x"] = np.array([1.0, 2.0, 3.0])
    s = read_observations([p], ("p1",), ("u_x",)).series[0]
    assert s.kind == "profile" and s.points.tolist() == [[0, 0.1], [0, 0.2], [0, 0.1]]
    assert s.value.tolist() == [1.0, 2.0, 3.0]
    with h5py.File(p, "a") as f:  # a backwards time in a profile file is named
        del f["time"]
        f["time"] = np.array([0.2, 0.1, 0.1])
    with pytest.raises(ConfigError) as e:
        read_observations([p], ("p1",), ("u_x",))
    assert "column 'time'" in e.value.field
