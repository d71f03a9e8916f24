"""Run a scene end to end: build, simulate frame by frame, probes, outputs.

``run_scene(scene, out_dir=None, ...) -> RunResult``; a solid scene (``[solid]``) is handed
to :func:`mfjax.scenes.solid.run_solid` (-> ``SolidRunResult``). One output frame every
``steps_per_frame`` steps (the SPH core's :func:`mfjax.sph.run.simulate` with that chunk
length calls back after each chunk); probes are evaluated at every frame on the host
(dense sums, O(probes·N)). With ``out_dir`` it writes ``results.h5``, ``results.xdmf``,
``metrics.json`` and PNG figures (see :mod:`mfjax.io`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .build import BuildExtras, build
from .schema import Scene

SIGNAL_UNITS = {"pressure": "Pa", "gauge": "m", "surge_front": "m"}


@dataclass
class RunResult:
    """Outcome of :func:`run_scene`: final ``state``; ``config``/``params``/``extras`` as
    built; ``frame_times`` [f] [s]; ``signals`` {name: [f]} probe signals; ``metrics``
    (also in metrics.json); ``paths`` {name: Path} of written files."""

    state: object
    config: object
    params: object
    extras: BuildExtras
    frame_times: np.ndarray
    signals: dict
    signal_units: dict
    metrics: dict
    paths: dict = field(default_factory=dict)


_PROBE_FNS: dict = {}


def probe_key(extras: BuildExtras, spec=None) -> tuple:
    """What a probe function depends on: the probe set, kernel, h, dx and the grid spec
    (two builds with equal keys share one compiled probe function)."""
    pr = extras.probes
    return (pr.pressure_names, np.asarray(pr.pressure_points).tobytes(), pr.gauge_names,
            np.asarray(pr.gauge_x).tobytes(), tuple(pr.gauge_lines), pr.surge_front,
            extras.kernel, float(extras.h), float(extras.dx), spec)


def probe_fn(extras: BuildExtras, spec=None, *, batched: bool = False):
    """:func:`make_probe_fn` cached on :func:`probe_key` (``batched``: vmapped over a
    leading member axis of x, mass, rho, p, the fluid mask shared): a loop of runs of one
    probe set compiles it once, not once per run (3–4 s per dam-break run, measured in
    docs/validation/bench_batch.md)."""
    import jax

    key = (probe_key(extras, spec), batched)
    if key not in _PROBE_FNS:
        f = make_probe_fn(extras, spec)
        _PROBE_FNS[key] = jax.jit(jax.vmap(f, in_axes=(0, 0, 0, 0, None))) if batched else f
    return _PROBE_FNS[key]


def make_probe_fn(extras: BuildExtras, spec=None):
    """Jitted ``f(x [N,2], mass [N], rho [N], p [N], fluid [N] bool) -> [k]`` of every probe
    of the scene (order: :func:`probe_names`), float64, differentiable in the arrays:
    pressure probes (Shepard-interpolated, 4.32; NaN where no fluid particle lies within
    h of the probe), water-level gauges, surge front."""
    import jax
    import jax.numpy as jnp

    from ..sph import probes as P

    pr = extras.probes
    pts = jnp.asarray(pr.pressure_points, jnp.float64)

    def f(x, mass, rho, p, fluid):
        out = []
        if pr.pressure_names:
            r = P.interpolate(pts, x, mass, rho, p, extras.kernel, extras.h, fluid=fluid,
                              spec=spec)  # Shepard-normalised pressure (4.32)
            # no fluid particle within h: NaN, not the 0 Shepard's guard leaves there
            out.append(jnp.where(r.n_contrib > 0, r.values, jnp.nan))
        for xg, (ylo, yhi, ns) in zip(pr.gauge_x, pr.gauge_lines):
            out.append(P.water_level(jnp.asarray([xg], x.dtype), ylo, yhi, ns, x, mass, rho,
                                     extras.kernel, extras.h, fluid=fluid, spec=spec))
        if pr.surge_front:
            out.append(jnp.reshape(P.surge_front(x, fluid, 0, extras.dx), (1,)))
        return jnp.concatenate(out) if out else jnp.zeros((0,), x.dtype)

    return jax.jit(f)


def probe_names(extras: BuildExtras) -> tuple:
    pr = extras.probes
    return tuple(pr.pressure_names) + tuple(pr.gauge_names) + \
        (("surge_front",) if pr.surge_front else ())


def probe_values(extras: BuildExtras, x, mass, rho, p, kind, spec=None) -> dict:
    """{name: value} of every probe of the scene at one state (host arrays in, floats out)."""
    import jax.numpy as jnp

    f = probe_fn(extras, spec)
    vals = f(*(jnp.asarray(a, jnp.float64) for a in (x, mass, rho, p)), jnp.asarray(kind == 0))
    return dict(zip(probe_names(extras), map(float, np.asarray(vals))))


def _units(extras: BuildExtras) -> dict:
    u = {n: "Pa" for n in extras.probes.pressure_names}
    u.update({n: "m" for n in extras.probes.gauge_names})
    if extras.probes.surge_front:
        u["surge_front"] = "m"
    return u


def _rate(first_cb, n_done, t_run0, step_end):
    """Steps per second after the first chunk (which carries the compilation); over the
    whole run if there was only one chunk."""
    now = time.perf_counter()
    if first_cb and step_end is not None and step_end > first_cb["step"]:
        return (step_end - first_cb["step"]) / (now - first_cb["t"])
    return n_done / (now - t_run0) if now > t_run0 else None


def scene_from_checkpoint(path, overrides=None) -> Scene:
    """The effective scene stored in a run's restart checkpoint (a run directory or the
    checkpoint file), with ``overrides`` ({dotted key: value}, e.g. a later
    ``time.t_end``) applied; ConfigError naming the path when there is none."""
    import tomllib

    from ..errors import ConfigError
    from ..sph.checkpoint import find_checkpoint, load_checkpoint
    from .loader import load_scene

    c = load_checkpoint(find_checkpoint(path))
    text = c.meta.get("scene")
    if not isinstance(text, str):
        raise ConfigError("restart", str(c.path), "a checkpoint written by run_scene (it holds "
                          "no scene)")
    return load_scene(tomllib.loads(text), overrides)


def run_scene(scene: Scene | None = None, out_dir=None, *, progress: bool = True, stream=None,
              figures: bool | None = None, force: bool = False, max_memory=None,
              notify=None, restart=None, checkpoint: bool = True) -> RunResult:
    """Build and run ``scene``; write outputs to ``out_dir`` if given.

    Before any work: the pre-flight check (:func:`mfjax.scenes.preflight.check`, with
    ``force`` and ``max_memory`` as in :func:`build`, and the disk space of ``out_dir``) and
    the output folder (:func:`mfjax.io.check_out_dir`); a refused run raises
    :class:`~mfjax.errors.ConfigError` and leaves no file behind. ``notify(line)`` receives
    the one-line plan (particles, memory, steps) and every notice (adjusted output interval,
    probes that saw no fluid); the notices are also in ``metrics["notices"]``.

    One frame per output interval: a fixed step takes ``steps_per_frame`` steps per frame;
    an adaptive step runs chunks of ``steps_per_frame`` steps whose last step lands on the
    frame time. With ``out_dir`` and ``checkpoint`` a restart checkpoint
    (``checkpoint.npz``, :mod:`mfjax.sph.checkpoint`) is replaced atomically after every
    frame. ``restart``: a run directory (or checkpoint file): the run continues from its
    last checkpoint, bit-identically to the uninterrupted run (frames, probe signals,
    final state); ``scene`` defaults to the checkpoint's effective scene (a scene given
    must build the same configuration, constants and particles, but may run further:
    ``time.t_end``), ``out_dir`` to the checkpoint's directory, whose results.h5 is
    continued after the checkpoint's frame.

    Raises :class:`mfjax.errors.SimulationError` on a runtime failure (after writing the
    frames reached so far to results.h5 with ``status = "failed: ..."``, so the failure can
    be inspected); an interrupted run's files say ``status = "interrupted"``.
    """
    import jax.numpy as jnp

    from ..errors import ConfigError
    from ..io import (Progress, ResultsWriter, check_out_dir, plot_particles, plot_signals,
                      start_out_dir)
    from ..io.outdir import finish_results, run_status
    from ..sph import eos
    from ..sph.cache import allocate
    from ..sph.checkpoint import (CHECKPOINT_NAME, check_particles, find_checkpoint,
                                  load_checkpoint, save_checkpoint)
    from ..sph.run import init_state, simulate_frames
    from . import preflight

    if isinstance(scene, Scene) and scene.kind == "coupled":  # SPH ↔ EFG: the coupled runner
        if restart is not None:
            raise ConfigError("restart", str(restart), "an SPH run directory (a coupled "
                              "scene has no restart files)")
        from .coupled import run_coupled

        return run_coupled(scene, out_dir, progress=progress, figures=figures, force=force,
                           max_memory=max_memory, notify=notify)
    if isinstance(scene, Scene) and scene.solid is not None:  # an EFG body: its own runner
        if restart is not None:
            raise ConfigError("restart", str(restart), "an SPH run directory (a solid scene "
                              "has no restart checkpoint)")
        from .solid import run_solid

        return run_solid(scene, out_dir, progress=progress, figures=figures, force=force,
                         max_memory=max_memory, notify=notify)
    t_wall0 = time.perf_counter()
    ck = None
    if restart is not None:
        ck_path = find_checkpoint(restart)
        if scene is None:
            scene = scene_from_checkpoint(ck_path)
        if out_dir is None:
            out_dir = ck_path.parent
    elif scene is None:
        raise ConfigError("scene", None, "a Scene (or restart = a run directory)")
    if not isinstance(scene, Scene):
        raise ConfigError("scene", scene if isinstance(scene, (str, int, float)) else
                          type(scene).__name__, "a Scene from mfjax.scenes.load_scene(...)")
    if out_dir is not None and not isinstance(out_dir, (str, Path)):
        raise ConfigError("out_dir", type(out_dir).__name__, "a folder path (str or Path)")
    say = notify if notify is not None else (lambda line: None)
    out = check_out_dir(out_dir) if out_dir is not None else None
    est = preflight.check(scene, force=force, max_memory=max_memory, out_dir=out)
    say(f"{scene.name}: {est.summary()}")
    notices = list(scene.notices)
    for line in notices:
        say(line)
    cfg, params, state, ex = build(scene, force=force, max_memory=max_memory)
    n_frames = len(ex.frame_times) - 1
    if restart is not None:
        ck = load_checkpoint(ck_path, cfg=cfg, params=params)
        check_particles(ck, state)
        m = ck.meta
        for key, val in (("steps_per_frame", ex.steps_per_frame),
                         ("interval", float(ex.frame_times[1] - ex.frame_times[0]) if n_frames else None)):
            if m.get(key) != val:
                raise ConfigError("restart", str(ck.path), f"a checkpoint of a run with {key} = "
                                  f"{val!r} (it holds {m.get(key)!r})")
        if "frame" not in m:
            raise ConfigError("restart", str(ck.path), "a checkpoint written by run_scene")
    kind = np.asarray(state.kind)
    mass = np.asarray(state.mass, np.float64)
    fields = scene.output.fields
    units = _units(ex)
    times, steps, sig = [], [], {n: [] for n in units}
    if ck is None:
        spec = allocate(cfg, np.asarray(state.x), kind=state.kind)
        state = init_state(cfg, state, params, spec)
        frame0, n_re = 0, 0
    else:
        state, spec = ck.state, ck.spec
        frame0, n_re = int(ck.meta["frame"]), int(ck.meta["n_reallocations"])
        times = [float(v) for v in ck.extra["times"]]
        steps = [int(v) for v in ck.extra["steps"]]
        sig = {n: [float(v) for v in ck.extra[f"signal.{n}"]] for n in units}
    writer = None
    paths = {}
    if out is not None:
        if ck is None:  # a restart continues the run directory's files
            start_out_dir(out)
        paths["results.h5"] = out / "results.h5"
        if ck is not None and paths["results.h5"].is_file():
            writer = ResultsWriter.resume(paths["results.h5"], len(times))
        else:
            writer = ResultsWriter(paths["results.h5"], scene.source, scene.name, state.n,
                                   fields, attrs={"dt": ex.dt, "c0": ex.c0, "h": ex.h,
                                                  "dx": ex.dx, "kernel": cfg.kernel})
    last = {}
    names = probe_names(ex)
    pfun = probe_fn(ex)
    fluid_j = jnp.asarray(kind == 0)
    mass_j = jnp.asarray(mass)

    def observe(s):
        x = np.asarray(s.x, np.float64)
        rho = np.asarray(s.rho, np.float64)
        p = np.asarray(eos.pressure(cfg.eos, jnp.asarray(s.rho), params), np.float64)
        last.update(x=x, rho=rho, p=p, v=np.asarray(s.v, np.float64))

    def record(s):
        observe(s)
        t = float(s.t)
        times.append(t)
        steps.append(int(s.step))
        if names:
            vals = np.asarray(pfun(jnp.asarray(last["x"]), mass_j, jnp.asarray(last["rho"]),
                                   jnp.asarray(last["p"]), fluid_j))
            for k, v in zip(names, vals):
                sig[k].append(float(v))
        if writer is not None:
            writer.write_frame(t, int(s.step), {"x": last["x"], "v": last["v"],
                                                "rho": last["rho"], "p": last["p"],
                                                "kind": kind, "mass": mass})
            writer.write_probes(times, sig, units)

    def save(k):
        if out is None or not checkpoint:
            return
        save_checkpoint(out / CHECKPOINT_NAME, state, spec, cfg=cfg, params=params,
                        meta={"frame": k, "n_reallocations": n_re, "scene": scene.source,
                              "steps_per_frame": ex.steps_per_frame,
                              "interval": float(ex.frame_times[1] - ex.frame_times[0]) if n_frames else None},
                        extra={"times": np.asarray(times, np.float64),
                               "steps": np.asarray(steps, np.int64),
                               **{f"signal.{n}": np.asarray(v, np.float64) for n, v in sig.items()}})

    bar = Progress(scene.time.t_end, stream=stream, enabled=progress, label=f"{scene.name} ")
    if ck is None:
        record(state)
        save(0)
    else:
        observe(state)
    bar.update(float(state.t), int(state.step))
    t_run0 = time.perf_counter()
    step0 = int(state.step)
    err = None
    first_cb: dict = {}
    spf = ex.steps_per_frame
    try:
        for k in range(frame0 + 1, n_frames + 1):
            state, info = simulate_frames(cfg, state, params, ex.frame_times[k:k + 1], spf,
                                          spec=spec)
            spec = info.spec
            n_re += info.n_reallocations
            record(state)
            save(k)
            bar.update(float(state.t), int(state.step))
            if not first_cb:  # the first frame includes compilation: rate from after it
                first_cb.update(t=time.perf_counter(), step=int(state.step))
    except BaseException as e:  # write what we have (interrupted too), then re-raise
        err = e
    finally:
        bar.close()
    run_s = time.perf_counter() - t_run0
    dry = [k for k in ex.probes.pressure_names if any(np.isnan(v) for v in sig[k])]
    if dry:
        n_nan = {k: int(np.sum(np.isnan(sig[k]))) for k in dry}
        line = ("pressure probes that saw no fluid within h = %.3g m recorded NaN: " % ex.h +
                ", ".join(f"{k} ({n_nan[k]} of {len(sig[k])} frames)" for k in dry))
        notices.append(line)
        say(line)
    n_steps_done = int(state.step) if err is None else (steps[-1] if steps else 0)
    fluid = kind == 0
    rho0 = float(scene.physics.eos.rho0)
    metrics = {
        "scene": scene.name, "n_particles": int(state.n), "n_fluid": int(fluid.sum()),
        "n_steps": n_steps_done, "dt": ex.dt, "c0": ex.c0, "h": ex.h, "dx": ex.dx,
        "t_end": float(times[-1]), "n_frames": len(times),
        "wall_s": time.perf_counter() - t_wall0, "run_s": run_s,
        "steps_per_s": _rate(first_cb, n_steps_done - step0, t_run0,
                             int(state.step) if err is None else None),
        "status": run_status(err),
        "n_reallocations": n_re,
        "max_density_deviation": float(np.max(np.abs(last["rho"][fluid] / rho0 - 1.0))),
        "final_probes": {k: v[-1] for k, v in sig.items()},
        "notices": notices,
    }
    finish_results(writer, out, paths, metrics, scene.output.xdmf)
    if writer is not None:
        if scene.output.figures if figures is None else figures:
            paths["pressure.png"] = plot_particles(
                last["x"], last["p"], kind, out / "pressure.png", dx=ex.dx,
                title=f"{scene.name}: pressure at t = {times[-1]:.4g} s")
            if sig:
                paths["probes.png"] = plot_signals(np.asarray(times), {k: np.asarray(v) for k, v in sig.items()},
                                                   out / "probes.png", units=units,
                                                   title=f"{scene.name}: probes")
    if err is not None:
        raise err
    return RunResult(state=state, config=cfg, params=params, extras=ex,
                     frame_times=np.asarray(times), signals={k: np.asarray(v) for k, v in sig.items()},
                     signal_units=units, metrics=metrics, paths=paths)
