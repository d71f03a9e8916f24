"""Validation of calibration: synthetic-truth recovery (``calibrate_tait``, ``calibrate_viscosity``).

Data are generated with known constants θ* by the calibration's own forward model (the
same scene, time step and sampling; the reference is θ*, not a measurement, so the case
checks the data path, the gradients, the optimiser and the covariance — not the SPH
discretisation, which the other cases validate), written to a CSV file and read back
through ``calibrate_scene`` exactly as ``mfjax calibrate SCENE --data FILE`` does. The fit
starts 30–50 % off θ*.

- ``calibrate_tait``: c0 and α (Monaghan) of a small dam break (the shipped ``dam_break``
  scene with a 0.1 m × 0.2 m column in a 0.4 m tank, dx = 12.5 mm) from two pressure probes
  on the back wall and the surge front over 0.1 s, sampled every 1 ms. Start c0 = 1.3 c0*,
  α = 0.6 α*, bounds c0 ∈ [8, 25] m/s, α ∈ [0.02, 0.3]. The misfit is not convex: from
  the start alone Levenberg–Marquardt (with or without time-window stages) walks to α at
  its upper bound (maximal damping flattens the mis-phased acoustic oscillation of the
  wall pressure) with c0 stuck ~27 % high; the case therefore uses the scene option
  ``calibration.start_grid = 5`` (the start and a 5×5 lattice over the bounds, 26
  rollouts, counted as evaluations, not iterations) before the iterations.
- ``calibrate_viscosity``: ν of the transient plane Poiseuille flow (the shipped
  ``poiseuille`` scene at dx = 0.1 mm) from the velocity profile u_x(y) across the channel
  at three times of the spin-up. Start ν = 1.5 ν*.

Metrics: ``rel_err_max`` = max_k |θ_k − θ*_k| / θ*_k of the noise-free fit (≤ 0.005),
``iterations`` (Gauss–Newton Jacobians, ≤ 50); then the same fit to data with 2 % Gaussian
noise (σ = 0.02 · RMS of each signal, fixed seed): ``noisy_z_max`` = max_k |θ_k − θ*_k| / σ_k
with σ_k the Gauss–Newton standard error (≤ 2: the truth lies within 2 standard errors).
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .. import CaseResult, register

NOISE = 0.02
SEED = 20261217


def _synthetic(scene, fit_names, truth: dict, start: dict, bounds: dict, data_cols, write,
               profiles=None):
    """Fit twice (noise-free, 2 % noise) from ``start`` to data made at ``truth``;
    returns (clean CalibrationResult, noisy CalibrationResult, n_particles)."""
    import jax.numpy as jnp

    from ...calibrate.data import read_observations, write_csv
    from ...calibrate.model import ParamSpec, build_problem, check_param
    from ...calibrate.run import calibrate_scene
    from ...scenes import build
    from ...scenes.run import probe_names

    ex = build(scene)[3]
    tmp = Path(tempfile.mkdtemp(prefix="mfjax_calib_"))
    # the data's time grid first (values are placeholders), then the model at θ*
    grid = tmp / "grid.csv"
    write(grid, None)
    obs = read_observations([grid], probe_names(ex), tuple(profiles or ()))
    specs = [check_param(ParamSpec(n, truth[n], *bounds[n]), n) for n in fit_names]
    pb = build_problem(scene, obs, specs, profiles=profiles, extras=ex)
    r = pb.residuals_at(jnp.asarray([p.to_z(truth[p.name]) for p in specs]))
    model = {s.name: r[pb.signal_slices[s.name]] / np.sqrt(pb.weights[s.name]) + s.value
             for s in obs.series}
    clean, noisy = tmp / "clean.csv", tmp / "noisy.csv"
    write(clean, model)
    rng = np.random.default_rng(SEED)
    write(noisy, {k: v + NOISE * np.sqrt(np.mean(v ** 2)) * rng.standard_normal(v.shape)
                  for k, v in model.items()})
    out = []
    sc_start = _with_start(scene, start)
    for path in (clean, noisy):  # one compiled program for both fits (problem=)
        out.append(calibrate_scene(sc_start, [path], fit_names=fit_names, bounds=bounds,
                                   progress=lambda line: print(line, flush=True), problem=pb))
    return out[0], out[1], int(ex.particles.x.shape[0])


def _with_start(scene, start: dict):
    import tomllib

    from ...scenes import load_scene
    from ...scenes.loader import apply_overrides
    from ...scenes.schema import CALIBRATION_PARAMS

    data = tomllib.loads(scene.source)
    return load_scene(apply_overrides(data, {CALIBRATION_PARAMS[k]: v for k, v in start.items()}))


def _metrics(clean, noisy, truth: dict):
    rel = max(abs(clean.fit.values[k] - v) / abs(v) for k, v in truth.items())
    z = max(abs(noisy.fit.values[k] - v) / noisy.fit.stderr[k] for k, v in truth.items())
    lines = []
    for k, v in truth.items():
        lines.append(f"{k}: truth {v:.6g}, noise-free fit {clean.fit.values[k]:.6g} "
                     f"(rel. err. {abs(clean.fit.values[k] - v) / abs(v):.2e}); 2 % noise: "
                     f"{noisy.fit.values[k]:.6g} ± {noisy.fit.stderr[k]:.3g} "
                     f"({abs(noisy.fit.values[k] - v) / noisy.fit.stderr[k]:.2f} σ, "
                     f"{'within' if abs(noisy.fit.values[k] - v) <= 2 * noisy.fit.stderr[k] else 'OUTSIDE'} 2 σ)")
    return {"rel_err_max": rel, "iterations": clean.fit.iterations,
            "noisy_z_max": z, "noisy_iterations": noisy.fit.iterations}, lines


def markdown(lines, setup: str) -> str:
    """The fragment text of docs/validation.md: set-up and one line per constant."""
    return "\n".join([setup, ""] + [f"- {ln}" for ln in lines])


def _setup_line(clean, noisy) -> str:
    s = clean.summary
    return (f"Fit: Gauss–Newton (Levenberg–Marquardt, {s['n_data']} samples, dt = {s['dt']:.4g} s, "
            f"{s['frames']} frames of {s['steps_per_frame']} steps; the Jacobian is forward mode, the "
            f"reverse-mode checkpoint plan for adam/grad is chunks "
            f"{'/'.join(map(str, s['checkpoint']['blocks']))}); noise-free: {clean.fit.iterations} "
            f"iterations, {clean.fit.evaluations} rollouts, {clean.fit.wall_s:.0f} s "
            f"({clean.fit.reason}); 2 % noise: {noisy.fit.iterations} iterations, "
            f"{noisy.fit.wall_s:.0f} s. Wall times on a shared, heavily loaded 2-core machine.")


def tait_scene(quick: bool = False):
    from ...scenes import load_scene

    return load_scene("dam_break", {
        "resolution.dx": 0.0125 if not quick else 0.02,
        "geometry.fluid.0.hi": [0.1, 0.2],
        "geometry.walls.0.width": 0.4, "geometry.walls.0.height": 0.3,
        "physics.eos.c0": 15.0, "physics.viscosity.alpha": 0.1,
        "time.t_end": 0.1 if not quick else 0.04, "time.dtype": "float64",
        "output.interval": 0.001,
        "probes.gauge": [], "calibration.start_grid": 5,
        "probes.pressure": [{"name": "p_low", "position": [0.0, 0.02]},
                            {"name": "p_mid", "position": [0.0, 0.08]}]})


@register("calibrate_tait")
def run_tait(quick: bool = False) -> CaseResult:
    from ...calibrate.data import write_csv

    truth = {"c0": 15.0, "alpha": 0.1}
    start = {"c0": 1.3 * truth["c0"], "alpha": 0.6 * truth["alpha"]}
    bounds = {"c0": (8.0, 25.0), "alpha": (0.02, 0.3)}
    sc = tait_scene(quick)
    t = np.arange(1, int(round(sc.time.t_end / 0.001)) + 1) * 0.001
    names = ("p_low", "p_mid", "surge_front")

    def write(path, model):
        cols = {"time": t}
        for n in names:
            cols[n] = np.ones_like(t) if model is None else model[n]
        write_csv(path, cols)

    clean, noisy, n = _synthetic(sc, list(truth), truth, start, bounds, names, write)
    m, lines = _metrics(clean, noisy, truth)
    return CaseResult("calibrate_tait",
                      "synthetic truth c0* = 15 m/s, α* = 0.1 (data from the same model; start "
                      "+30 % / −40 %); 2 % noise: truth within 2 Gauss–Newton standard errors",
                      m, {"rel_err_max": 0.005, "iterations": 50, "noisy_z_max": 2.0}, n,
                      extra={"lines": lines, "clean": clean.summary, "noisy": noisy.summary,
                             "markdown": markdown(lines, _setup_line(clean, noisy))})


def viscosity_scene(quick: bool = False):
    from ...scenes import load_scene

    # dx = L/10 with 3 wall layers each side (the shipped L/20 walls are 3 layers of 5e-5; periodic width 8 dx >= 3 h)
    return load_scene("poiseuille", {
        "resolution.dx": 1.0e-4,
        "domain.lo": [0.0, -4.0e-4], "domain.hi": [8.0e-4, 1.4e-3],
        "geometry.fluid.0.hi": [8.0e-4, 1.0e-3],
        "geometry.walls.0.lo": [0.0, -3.0e-4], "geometry.walls.0.hi": [8.0e-4, 0.0],
        "geometry.walls.1.lo": [0.0, 1.0e-3], "geometry.walls.1.hi": [8.0e-4, 1.3e-3],
        "time.t_end": 0.3 if not quick else 0.1, "output.interval": 0.02,
        "calibration.profile": [{"name": "u_x", "field": "vx"}]})


@register("calibrate_viscosity")
def run_viscosity(quick: bool = False) -> CaseResult:
    from ...calibrate.data import write_csv

    truth = {"nu": 1.0e-6}
    start = {"nu": 1.5e-6}
    bounds = {"nu": (2.0e-7, 3.0e-6)}
    sc = viscosity_scene(quick)
    times = (0.1, 0.2, 0.3) if not quick else (0.04, 0.1)
    ys = np.linspace(0.05e-3, 0.95e-3, 10)
    T, Y = np.meshgrid(times, ys, indexing="ij")
    T, Y = T.ravel(), Y.ravel()
    X = np.full_like(Y, 4.0e-4)

    def write(path, model):
        write_csv(path, {"time": T, "x": X, "y": Y,
                         "u_x": np.ones_like(T) if model is None else model["u_x"]})

    clean, noisy, n = _synthetic(sc, list(truth), truth, start, bounds, ("u_x",), write,
                                 profiles={"u_x": "vx"})
    m, lines = _metrics(clean, noisy, truth)
    return CaseResult("calibrate_viscosity",
                      "synthetic truth ν* = 1e-6 m²/s (transient Poiseuille profiles from the "
                      "same model; start +50 %); 2 % noise: truth within 2 standard errors",
                      m, {"rel_err_max": 0.005, "iterations": 50, "noisy_z_max": 2.0}, n,
                      extra={"lines": lines, "clean": clean.summary, "noisy": noisy.summary,
                             "markdown": markdown(lines, _setup_line(clean, noisy))})
