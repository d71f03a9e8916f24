"""``calibrate_scene``: a scene's [calibration] (or the command line's settings) end to end.

Resolve the settings (command line over the scene's ``[calibration]`` section), read the
data (:mod:`mfjax.calibrate.data`), check every name, bound and window, build the
differentiable model (:mod:`mfjax.calibrate.model`), fit (:mod:`mfjax.calibrate.fit`) and
write the run directory:

- ``calibration.json``: fitted values, start values, standard errors, correlations,
  covariance, loss, iterations, convergence, weights, time step, checkpoint plan, memory
  of the compiled programs, the history, notes;
- ``history.csv`` (iteration, loss, values), ``fit_<signal>.csv`` (time [x, y], data,
  model at the fit, weighted residual);
- ``fit.png`` (data vs fitted model per signal) and ``loss.png`` (loss history).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..scenes.schema import CALIBRATION_PARAMS, Scene
from .data import read_observations, write_csv
from .fit import FitResult, fit
from .model import ParamSpec, build_problem, check_param

OUTPUT_FILES = ("calibration.json", "history.csv", "fit.png", "loss.png")


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate_scene`: the :class:`FitResult` ``fit``, the
    :class:`Problem` ``problem``, ``model`` {signal: model values at the data samples},
    ``summary`` (the calibration.json object) and ``paths`` {name: Path}."""

    fit: FitResult
    problem: object
    model: dict
    summary: dict
    paths: dict = field(default_factory=dict)


def _names(fit_arg, scene: Scene) -> list:
    from ..scenes.schema import calibration_params
    from ..sph.params import SPHParams

    allowed = calibration_params(scene.kind)
    names = list(fit_arg) if fit_arg else list(scene.calibration.fit)
    if not names:
        raise ConfigError("--fit", [], "one or more traced constants to fit (NAME[,NAME]) or "
                          "calibration.fit in the scene: " + ", ".join(allowed))
    for n in names:
        if n not in allowed:
            why = (" (a numerical setting or a vector, not a fitted constant)"
                   if n in SPHParams._fields and scene.kind != "solid" else "")
            if scene.kind == "solid" and n in ("E", "nu", "nu_solid"):
                why = (" (an arrest length fixes at most K_Ic/E: K does not depend on E under "
                       "tractions and is ∝ E under prescribed displacements)")
            raise ConfigError("--fit", n, f"a traced constant of a {scene.kind} scene{why}: "
                              f"one of {list(allowed)}")
    if len(set(names)) != len(names):
        raise ConfigError("--fit", names, "distinct names")
    return names


def parse_bounds(items) -> dict:
    """``["c0=10:40", "alpha=0.01:1"]`` -> {name: (lo, hi)}; an empty side is open."""
    out = {}
    for item in items or ():
        for part in str(item).split(","):
            if not part.strip():
                continue
            if "=" not in part or ":" not in part.split("=", 1)[1]:
                raise ConfigError("--bounds", part, "NAME=LO:HI, e.g. c0=10:40 (a side may be empty)")
            name, rng = part.split("=", 1)
            lo, hi = rng.split(":", 1)
            try:
                lo = float(lo) if lo.strip() else None
                hi = float(hi) if hi.strip() else None
            except ValueError:
                raise ConfigError("--bounds", part, "numbers LO:HI") from None
            if lo is not None and hi is not None and not hi > lo:
                raise ConfigError(f"--bounds {name.strip()}", part, "HI > LO")
            out[name.strip()] = (lo, hi)
    return out


def parse_window(text):
    if text is None:
        return None
    if isinstance(text, (tuple, list)):
        w = tuple(float(a) for a in text)
    else:
        try:
            w = tuple(float(a) for a in str(text).split(":"))
        except ValueError:
            raise ConfigError("--window", text, "T0:T1 in seconds") from None
    if len(w) != 2 or not (w[1] > w[0] >= 0) or not all(math.isfinite(a) for a in w):
        raise ConfigError("--window", text, "T0:T1 with 0 <= T0 < T1 [s]")
    return w


def _reuse(problem, obs, weights, specs) -> None:
    """Point a problem built before (``problem=``: same constants and bounds) at new data
    and start values, keeping its compiled programs."""
    old = [(p.name, p.lo, p.hi, p.transform) for p in problem.params]
    if old != [(p.name, p.lo, p.hi, p.transform) for p in specs]:
        raise ValueError("calibrate_scene: problem= was built for other constants or bounds")
    problem.set_data(obs, weights)
    problem.params = specs
    problem.z0 = np.array([p.to_z(p.start) for p in specs])


def calibrate_scene(scene: Scene, data=None, *, fit_names=None, bounds=None, window=None,
                    iterations=None, optimizer=None, weights=None, out_dir=None,
                    progress=None, figures: bool = True, max_memory=None,
                    problem=None) -> CalibrationResult:
    """Fit constants of ``scene`` to data files (see module docstring).

    data: path or paths (default ``calibration.data``); fit_names: list (default
    ``calibration.fit``); bounds {name: (lo, hi)} over the scene's [[calibration.param]];
    window (t0, t1) [s]; weights {signal: w}; progress(line) per iteration.
    problem: a :class:`Problem` built before for the same scene, constants, bounds and
    data samples (only the data values and start values may differ): its compiled
    programs are reused (e.g. a fit to noisy copies of the same record)."""
    if not isinstance(scene, Scene):
        raise ConfigError("scene", getattr(scene, "name", scene), "a Scene (load_scene)")
    kind = scene.kind
    c = scene.calibration
    names = _names(fit_names, scene)
    paths = data if data else ([c.data] if c.data else None)
    if not paths:
        raise ConfigError("--data", None, "a data file (CSV or HDF5) or calibration.data")
    paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
    window = parse_window(window) if window is not None else (tuple(c.window) if c.window else None)
    if kind == "solid" and window is not None:
        raise ConfigError("--window", list(window), "no time window in a solid scene (its "
                          "datum is an arrest length)")
    out = None
    if out_dir is not None:
        from ..io import check_out_dir

        out = check_out_dir(out_dir, OUTPUT_FILES)
    starts, built = _start_values(scene, names)
    declared = {p.name: (i, p) for i, p in enumerate(c.param)}
    specs = []
    for n in names:
        i, p = declared.get(n, (None, None))
        start = starts[n] if p is None or p.start is None else p.start
        lo, hi, tr = (None, None, "auto") if p is None else (p.lo, p.hi, p.transform)
        where = f"calibration.param[{i}]" if p is not None else f"--fit {n}"
        if bounds and n in bounds:
            lo, hi = bounds[n]
            where = f"--bounds {n}"
        specs.append(check_param(ParamSpec(n, start, lo, hi, tr), where))
    if bounds:
        for n in bounds:
            if n not in names:
                raise ConfigError("--bounds", n, f"a fitted name: {names}")
    if weights is None:
        weights = {s.name: (s.weight if s.weight is not None else 1.0 / s.sigma ** 2)
                   for s in c.signal if s.weight is not None or s.sigma is not None}
    sigmas = {s.name for s in c.signal if s.sigma is not None}
    say = progress or (lambda line: None)
    if kind != "sph":
        return _calibrate_other(scene, kind, paths, specs, weights, sigmas, window, built,
                                problem, say, out, figures, iterations, optimizer, max_memory)
    ex = built
    profiles = {p.name: p.field for p in c.profile}
    from ..scenes.run import probe_names

    obs = read_observations(paths, probe_names(ex), tuple(profiles))
    sel = [s.name for s in c.signal] or None
    obs = obs.select(sel, window)
    if weights is None:
        weights = {s.name: (s.weight if s.weight is not None else 1.0 / s.sigma ** 2)
                   for s in c.signal if s.weight is not None or s.sigma is not None}
    if obs.t_max > scene.time.t_end * (1 + 1e-9):
        notes = [f"the data run to t = {obs.t_max:g} s, past time.t_end = {scene.time.t_end:g} s:"
                 " the calibration runs to the last datum"]
    else:
        notes = []
    say = progress or (lambda line: None)
    if problem is None:
        problem = build_problem(scene, obs, specs, weights=weights, profiles=profiles,
                                dt=c.dt, interval=c.interval, extras=ex)
    else:
        _reuse(problem, obs, weights, specs)
        problem.notes = [n for n in problem.notes if n.startswith("calibration dt") or
                         n.startswith("calibration runs")]
    problem.notes[:0] = notes
    for line in problem.notes:
        say(line)
    res = fit(problem, iterations=iterations if iterations is not None else c.iterations,
              optimizer=optimizer or c.optimizer, learning_rate=c.learning_rate, tol=c.tol,
              progress=say, max_memory=max_memory, stages=c.stages,
              start_grid=c.start_grid)
    r = np.asarray(res.residuals)
    model = {}
    for s in obs.series:
        sl = problem.signal_slices[s.name]
        model[s.name] = r[sl] / math.sqrt(problem.weights[s.name]) + s.value
    summary = _summary(scene, problem, res, paths, window)
    result = CalibrationResult(res, problem, model, summary)
    if out is not None:
        result.paths = write_outputs(out, result, obs, figures=figures)
    return result


def _start_values(scene: Scene, names) -> tuple:
    """({name: start value} from the scene, the build the data checks need): SPH and
    coupled from the built parameters (c0 = "auto" resolved), solid from the scene."""
    if scene.kind == "solid":
        g = scene.solid.growth
        if not g.enabled or g.K_Ic is None:
            raise ConfigError("solid.growth.enabled", g.enabled, "true with solid.growth.K_Ic "
                              "(the start value of K_Ic)")
        return {"K_Ic": float(g.K_Ic)}, None
    from ..scenes import build

    _, sp, _, ex = build(scene)  # (a coupled scene: its SPH part; the solid's from the scene)
    solid = {"E": "E", "nu_solid": "nu"}
    return {n: float(getattr(scene.solid.material, solid[n])) if n in solid and
            scene.kind == "coupled" else float(np.asarray(getattr(sp, n))) for n in names}, ex


def _calibrate_other(scene, kind, paths, specs, weights, sigmas, window, built, problem, say,
                     out, figures, iterations, optimizer, max_memory) -> "CalibrationResult":
    """The solid (arrest length) and coupled (probe histories) calibrations: their own
    data and problem (:mod:`.solid`, :mod:`.coupled`), the same fit and outputs."""
    c = scene.calibration
    reuse = problem is not None
    if kind == "solid":
        from .data import read_arrest
        from .solid import ArrestProblem

        obs, crack, end = read_arrest(paths)
        if problem is None:
            problem = ArrestProblem(scene, obs, specs, crack, end, weights,
                                    absolute_sigma="arrest_length" in sigmas)
        stages = 1  # one datum, no time axis
    else:
        from .coupled import CoupledProblem, signal_names

        obs = read_observations(paths, signal_names(scene))
        sel = [s.name for s in c.signal] or None
        obs = obs.select(sel, window)
        if problem is None:
            known = bool(sigmas) and all(s.name in sigmas for s in obs.series)
            problem = CoupledProblem(scene, obs, specs, weights=weights, dt=c.dt,
                                     absolute_sigma=known)
        stages = c.stages
    if reuse:
        _reuse(problem, obs, weights, specs)
    for line in problem.notes:
        say(line)
    res = fit(problem, iterations=iterations if iterations is not None else c.iterations,
              optimizer=optimizer or c.optimizer, learning_rate=c.learning_rate, tol=c.tol,
              progress=say, max_memory=max_memory, stages=stages, start_grid=c.start_grid)
    r = np.asarray(res.residuals)
    model = {s.name: r[problem.signal_slices[s.name]] / math.sqrt(problem.weights[s.name])
             + s.value for s in obs.series}
    summary = _summary(scene, problem, res, paths, window)
    summary.update(problem.describe(res.values))
    result = CalibrationResult(res, problem, model, summary)
    if out is not None:
        result.paths = write_outputs(out, result, obs, figures=figures)
    return result


def _summary(scene, problem, res: FitResult, paths, window) -> dict:
    corr = np.asarray(res.correlation)
    plan = problem.plan
    return {
        "scene": scene.name, "fit": res.names, "data": [str(p) for p in paths],
        "window": list(window) if window else None,
        "start": res.start, "values": res.values, "stderr": res.stderr,
        "correlation": {a: {b: float(corr[i, j]) for j, b in enumerate(res.names)}
                        for i, a in enumerate(res.names)},
        "covariance": np.asarray(res.covariance).tolist(),
        "transforms": {p.name: {"transform": p.transform, "lo": p.lo, "hi": p.hi}
                       for p in problem.params},
        "loss": res.loss, "iterations": res.iterations, "evaluations": res.evaluations,
        "converged": res.converged, "reason": res.reason, "n_data": problem.n_data,
        "weights": problem.weights, "dt": problem.dt, "steps_per_frame": problem.steps_per_frame,
        "frames": int(len(problem.frame_times) - 1),
        "checkpoint": None if plan is None else {
            "blocks": list(plan.blocks), "estimate_bytes": plan.memory,
            "carry_bytes": plan.carry_bytes, "residual_bytes": plan.residual_bytes},
        "memory_bytes": res.memory, "notes": problem.notes, "wall_s": res.wall_s,
        "history": res.history,
    }


def write_outputs(out: Path, result: CalibrationResult, obs, figures: bool = True) -> dict:
    from ..io import start_out_dir

    start_out_dir(out, OUTPUT_FILES)
    paths = {}
    p = out / "calibration.json"
    p.write_text(json.dumps(result.summary, indent=1, default=float))
    paths["calibration.json"] = p
    h = result.fit.history
    cols = {"iteration": [e["iteration"] for e in h], "loss": [e["loss"] for e in h]}
    for n in result.fit.names:
        cols[n] = [e["values"][n] for e in h]
    paths["history.csv"] = write_csv(out / "history.csv", cols)
    r = np.asarray(result.fit.residuals)
    for s in obs.series:
        sl = result.problem.signal_slices[s.name]
        cols = {"time": s.time}
        if s.points is not None:
            cols.update(x=s.points[:, 0], y=s.points[:, 1])
        cols.update(data=s.value, model=result.model[s.name], weighted_residual=r[sl])
        paths[f"fit_{s.name}.csv"] = write_csv(out / f"fit_{s.name}.csv", cols)
    if figures:
        paths.update(_figures(out, result, obs))
    return paths


def _figures(out: Path, result: CalibrationResult, obs) -> dict:
    from ..io.figures import _plt, _save

    plt = _plt()
    n = len(obs.series)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.4 * n), dpi=110, squeeze=False)
    for ax, s in zip(axes[:, 0], obs.series):
        m = result.model[s.name]
        if s.kind == "arrest":  # one datum: the fitted crack path, data vs model a*
            path = np.asarray(result.summary.get("path", np.zeros((0, 2))))
            if path.size:
                ax.plot(path[:, 0], path[:, 1], "-o", ms=3, label="crack path at the fit")
                ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel(f"arrest length: data {s.value[0]:.6g} m, model {m[0]:.6g} m")
        elif s.points is None:
            ax.plot(s.time, s.value, ".", ms=3, label="data")
            ax.plot(s.time, m, "-", lw=1.2, label="fitted model")
            ax.set_xlabel("t [s]")
        else:
            for t in np.unique(s.time):
                k = s.time == t
                o = np.argsort(s.points[k, 1])
                ax.plot(s.value[k][o], s.points[k, 1][o], ".", ms=3)
                ax.plot(m[k][o], s.points[k, 1][o], "-", lw=1.2, label=f"t = {t:g} s")
            ax.set_ylabel("y [m]")
        ax.set_title(s.name, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    vals = ", ".join(f"{k} = {v:.5g} ± {result.fit.stderr[k]:.2g}"
                     for k, v in result.fit.values.items())
    fig.suptitle(vals, fontsize=9)
    paths = {"fit.png": _save(fig, out / "fit.png")}
    fig, ax = plt.subplots(figsize=(5, 3), dpi=110)
    h = result.fit.history
    ax.semilogy([e["iteration"] for e in h], [max(e["loss"], 1e-300) for e in h], "o-", ms=3)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss ½Σr²")
    ax.grid(alpha=0.3)
    paths["loss.png"] = _save(fig, out / "loss.png")
    return paths
