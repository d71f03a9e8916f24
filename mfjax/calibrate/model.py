"""The differentiable forward model of a calibration: scene + fitted constants -> residuals.

:func:`build_problem` turns a scene, observations and the parameters to fit into a
:class:`Problem`: a pure ``residuals(z) -> r [m]`` of the transformed variables z, with

    r_i = √w_s · (m_s(t_i; θ(z)) − d_i)                      (weighted least squares)

where m_s is the model signal s (a probe of the scene or a declared profile point) sampled
on the frames of a fixed-step rollout and interpolated linearly to the data time t_i,
d_i the datum, w_s the signal's weight (declared, 1/σ², or 1/RMS(d_s)² by default).

- Every calibration run is float64 and a fixed step (``calibration.dt``; "auto": the
  scene's automatic step at the most restrictive corner of the bounds, × 0.9), so the
  time grid does not move with θ and a CFL violation is a reported failure, not a change
  of model.
- The initial state is a function of θ: densities ρ(p) from the equation of state at the
  fitted c0, γ, ρ0, p0 and masses ρ·V (what :func:`mfjax.scenes.build` does at the start
  values), so the hydrostatic start stays in equilibrium as c0 moves.
- Reverse mode runs through nested checkpoints (:mod:`mfjax.remat`, top level = one
  frame); forward mode (``jacobian``, p tangents at once) needs none.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from ..scenes.schema import CALIBRATION_PARAMS, Scene
from .data import Observations

TRANSFORMS = ("auto", "log", "bounded", "identity")
# constants whose value moves the automatic time step (preflight.time_step)
DT_PARAMS = ("c0", "alpha", "beta", "nu")


@dataclass(frozen=True)
class ParamSpec:
    """One fitted constant: ``name`` (an :data:`CALIBRATION_PARAMS` key), ``start``,
    bounds ``lo``/``hi`` (None: open), ``transform`` as resolved ("log" | "bounded" |
    "identity" | "log_lo" | "log_hi": x = lo + e^z / hi − e^z)."""

    name: str
    start: float
    lo: float | None = None
    hi: float | None = None
    transform: str = "auto"

    def resolved(self) -> "ParamSpec":
        t = self.transform
        if t == "auto":
            if self.lo is not None and self.hi is not None:
                t = "bounded"
            elif self.lo is not None:
                t = "log_lo"
            elif self.hi is not None:
                t = "log_hi"
            else:
                t = "log" if self.start > 0 else "identity"
        return dataclasses.replace(self, transform=t)

    def to_x(self, z):
        t, lo, hi = self.transform, self.lo, self.hi
        if t == "log":
            return jnp.exp(z)
        if t == "bounded":
            return lo + (hi - lo) * jax.nn.sigmoid(z)
        if t == "log_lo":
            return lo + jnp.exp(z)
        if t == "log_hi":
            return hi - jnp.exp(z)
        return z

    def to_z(self, x: float) -> float:
        t, lo, hi = self.transform, self.lo, self.hi
        if t == "log":
            return math.log(x)
        if t == "bounded":
            u = (x - lo) / (hi - lo)
            return math.log(u / (1.0 - u))
        if t == "log_lo":
            return math.log(x - lo)
        if t == "log_hi":
            return math.log(hi - x)
        return float(x)


def check_param(p: ParamSpec, where: str) -> ParamSpec:
    """ConfigError naming ``where`` unless the start lies strictly inside the bounds and
    the transform can represent it."""
    if not math.isfinite(p.start):
        raise ConfigError(f"{where}.start", p.start, "a finite start value")
    if p.lo is not None and not p.start > p.lo:
        raise ConfigError(f"{where}.lo", p.lo, f"< the start value {p.name} = {p.start:g} "
                          "(a bound may not exclude the start)")
    if p.hi is not None and not p.start < p.hi:
        raise ConfigError(f"{where}.hi", p.hi, f"> the start value {p.name} = {p.start:g} "
                          "(a bound may not exclude the start)")
    r = p.resolved()
    if r.transform == "log" and not p.start > 0:
        raise ConfigError(f"{where}.transform", "log", f"a positive start ({p.name} = {p.start:g})")
    if r.transform == "bounded" and (p.lo is None or p.hi is None):
        raise ConfigError(f"{where}.transform", "bounded", "both bounds lo and hi")
    return r


class ParamTransforms:
    """Physical values and transform slopes of a problem's ``params`` (ParamSpec list) at
    transformed z; shared by every calibration problem kind."""

    def x_of(self, z) -> dict:
        return {p.name: float(p.to_x(jnp.asarray(z[i]))) for i, p in enumerate(self.params)}

    def dx_dz(self, z) -> np.ndarray:
        return np.array([float(jax.grad(p.to_x)(jnp.asarray(float(z[i]), jnp.float64)))
                         for i, p in enumerate(self.params)])


@dataclass
class Problem(ParamTransforms):
    """A built calibration problem (see module docstring).

    params: list of resolved :class:`ParamSpec`; z0 [p]: start in transformed variables;
    residuals(z) -> (r [m], status [] int32, fail_step, fail_index) jitted-able;
    n_data; signal_index: {signal: slice into r}; frame_times [f] [s]; plan: the reverse
    checkpoint :class:`mfjax.remat.Plan`; model_signals(z) -> {signal: (times, model at
    the data times)} for reports; notes: lines for the user; cfg/sph_params/spec/extras of
    the calibration build.
    """

    scene: Scene
    params: list
    z0: np.ndarray
    residual_fn: Callable
    n_data: int
    signal_slices: dict
    data: dict
    weights: dict
    frame_times: np.ndarray
    steps_per_frame: int
    dt: float
    notes: list
    cfg: object
    sph_params: object
    extras: object
    holder: dict
    rebuild: Callable

    @property
    def plan(self):
        """The reverse-mode checkpoint :class:`mfjax.remat.Plan` of the rollout."""
        return self.holder["plan"]

    @property
    def spec(self):
        return self.holder["spec"]

    def set_data(self, obs: Observations, weights: dict | None = None) -> None:
        """New observed values (and weights, default 1/RMS²) on the same samples (signals,
        times, points) as the problem was built with; the compiled programs are kept."""
        lay = self.holder["layout"]
        same = len(lay) == len(obs.series) and all(
            n == s.name and np.array_equal(t, s.time) and
            (p is None and s.points is None or p is not None and s.points is not None
             and np.array_equal(p, s.points)) for (n, t, p), s in zip(lay, obs.series))
        if not same:
            raise ValueError("set_data: the observations must have the samples the problem "
                             "was built with")
        D, SW = [], []
        for s in obs.series:
            w = (weights or {}).get(s.name)
            w = 1.0 / float(np.mean(s.value ** 2)) if w is None else float(w)
            self.weights[s.name] = w
            D.append(s.value)
            SW.append(np.full(s.n, math.sqrt(w)))
        self.holder["data"] = (jnp.asarray(np.concatenate(D)), jnp.asarray(np.concatenate(SW)))
        self.data = {s.name: (s.time, s.value) for s in obs.series}

    def program(self, kind: str):
        """The compiled program ``kind`` ("jac": (r, J, aux) of z, D, SW by forward mode;
        "vg": (loss, ∇loss, r, aux) by reverse mode), compiled once per grid spec."""
        from .fit import compile_program

        cache = self.holder["compiled"]
        if kind not in cache:
            cache[kind] = compile_program(self.holder["residuals_of"], kind, len(self.params),
                                          self.n_data)
        return cache[kind]

    def evaluate(self, kind: str, z, max_reallocations: int = 4, say=None):
        """Host: the program ``kind`` at z with the current data, re-allocating the
        neighbour grid (and recompiling) on overflow; any other failure raises
        SimulationError naming the step, the particle and the constants."""
        from ..errors import SimulationError, Status

        for _ in range(max_reallocations + 1):
            out = self.program(kind)(jnp.asarray(z), *self.holder["data"])
            st, fs, fi, x = out[-1]
            if int(st) & int(Status.NEIGHBOR_OVERFLOW):
                self.rebuild(x)
                if say is not None:
                    say("neighbour capacity exceeded: re-allocated, recompiling")
                continue
            if int(st):
                vals = ", ".join(f"{k} = {v:.6g}" for k, v in self.x_of(z).items())
                raise SimulationError(int(st), int(fs), int(fi), detail=(
                    f"calibration rollout at {vals} (narrow the bounds, --bounds NAME=LO:HI, "
                    "or set calibration.dt)"))
            return out
        raise SimulationError(int(st), int(fs), int(fi), detail="neighbour overflow persists")

    def residuals_at(self, z) -> np.ndarray:
        """Host: weighted residuals r [m] at transformed z."""
        return np.asarray(self.evaluate("jac", z)[0])

    def rollout(self, theta):
        """(observables [frames, k], final state) at physical values theta [p]."""
        return self.holder["rollout"](theta)


    def theta(self, z):
        """Physical values [p] (traced) of transformed z [p]."""
        return jnp.stack([p.to_x(z[i]) for i, p in enumerate(self.params)])



def _scene_data(scene: Scene) -> dict:
    return tomllib.loads(scene.source)


def _auto_dt(scene: Scene, params: list, ex) -> tuple[float, str]:
    """The scene's automatic step (:func:`mfjax.scenes.preflight.time_step`, as build
    resolves it) with every fitted dt-relevant constant at its upper bound (open: twice
    the start) — the step decreases in c0, α, β and ν, so that corner is the most
    restrictive — × 0.9; and a note saying so. ``ex``: the build extras at the start."""
    from ..scenes import load_scene, preflight
    from ..scenes.loader import apply_overrides

    data = _scene_data(scene)
    data.pop("calibration", None)
    corner = {p.name: (p.hi if p.hi is not None else 2 * abs(p.start))
              for p in params if p.name in DT_PARAMS}
    sc = load_scene(apply_overrides(data, {CALIBRATION_PARAMS[k]: float(v)
                                           for k, v in corner.items()}))
    if sc.time.dt != "auto":
        return float(sc.time.dt), f"calibration dt = {sc.time.dt:.4g} s (time.dt)"
    fl = ex.particles.kind == 0
    fy = ex.particles.x[fl, 1]
    H = float(fy.max() - fy.min() + ex.dx)
    v_est, _ = preflight.velocity_scale(sc, H, float(np.max(np.linalg.norm(
        ex.particles.v[fl], axis=1))))
    dt = preflight.time_step(sc, corner.get("c0", ex.c0), v_est, ex.h)[0]
    where = ", ".join(f"{k} = {v:g}" for k, v in corner.items()) or "the start values"
    return 0.9 * dt, f"calibration dt = {0.9 * dt:.4g} s (0.9 × the automatic step at {where})"


def build_problem(scene: Scene, obs: Observations, params: list, *, weights: dict | None = None,
                  profiles: dict | None = None, dt="auto", interval: float | None = None,
                  checkpoint="auto", memory_budget: int | None = None, extras=None) -> Problem:
    """Build the :class:`Problem` of fitting ``params`` ([:class:`ParamSpec`], resolved)
    of ``scene`` to ``obs``. ``weights`` {signal: w} (default 1/RMS²); ``profiles``
    {name: field} of the profile signals; ``dt`` [s] or "auto"; ``interval``: model
    sampling interval (default the scene's output interval); ``checkpoint``: the reverse
    schedule ("auto" or a tuple of chunk lengths below the frame); ``extras``: the
    scene's build extras at the start values, if built already."""
    from .. import remat
    from ..scenes import build, load_scene
    from ..scenes.loader import apply_overrides
    from ..sph import eos
    from ..sph.cache import allocate, empty_cache
    from ..sph.run import make_init, make_step
    from ..scenes.run import make_probe_fn, probe_names

    notes = []
    profiles = dict(profiles or {})
    if dt == "auto":
        dt, line = _auto_dt(scene, params, build(scene, force=True)[3] if extras is None
                            else extras)
        notes.append(line)
    interval = float(interval if interval is not None else (
        scene.output.interval if scene.output.interval is not None else scene.time.t_end / 20))
    t_need = obs.t_max
    n_frames = max(1, int(math.ceil(t_need / interval - 1e-9)))
    data = _scene_data(scene)
    data.pop("calibration", None)
    ov = {"time.dtype": "float64", "time.dt_mode": "fixed", "time.dt": float(dt),
          "time.t_end": n_frames * interval, "output.interval": interval}
    ov.update({CALIBRATION_PARAMS[p.name]: float(p.start) for p in params})
    sc = load_scene(apply_overrides(data, ov))
    cfg, sp0, state, ex = build(sc, force=True)
    spf = ex.steps_per_frame
    if scene.time.dtype != "float64":
        notes.append("calibration runs in float64 (the scene runs in "
                     f"{scene.time.dtype}): gradients are checked in double precision")
    names = probe_names(ex)
    wanted = [s.name for s in obs.series if s.kind == "probe"]
    for n in wanted:
        if n not in names:
            raise ConfigError("--data", n, f"a probe of the scene: {list(names)}")
    pr = ex.probes
    sub = dataclasses.replace(
        pr,
        pressure_names=tuple(n for n in pr.pressure_names if n in wanted),
        pressure_points=np.asarray([pt for n, pt in zip(pr.pressure_names, pr.pressure_points)
                                    if n in wanted], float).reshape(-1, 2),
        gauge_names=tuple(n for n in pr.gauge_names if n in wanted),
        gauge_x=np.asarray([x for n, x in zip(pr.gauge_names, pr.gauge_x) if n in wanted], float),
        gauge_lines=tuple(ln for n, ln in zip(pr.gauge_names, pr.gauge_lines) if n in wanted),
        surge_front=pr.surge_front and "surge_front" in wanted)
    sub_ex = dataclasses.replace(ex, probes=sub)
    probe_cols = list(probe_names(sub_ex))
    probe_fn = make_probe_fn(sub_ex, None) if probe_cols else None
    # profile points: one observable column per distinct (profile, point)
    prof_pts, prof_field, cols_of = [], [], {}
    for s in obs.series:
        if s.kind == "profile":
            if s.name not in profiles:
                raise ConfigError("--data", s.name, f"a declared [[calibration.profile]]: "
                                  f"{sorted(profiles)}")
            uniq, inv = np.unique(s.points, axis=0, return_inverse=True)
            base = len(probe_cols) + len(prof_pts)
            prof_pts.extend(map(tuple, uniq))
            prof_field.extend([profiles[s.name]] * len(uniq))
            cols_of[s.name] = base + inv.reshape(-1)
        else:
            cols_of[s.name] = np.full(s.n, probe_cols.index(s.name))
    prof_pts = np.asarray(prof_pts, float).reshape(-1, 2)
    fields = tuple(prof_field)
    kernel, h = ex.kernel, ex.h

    def observe(s, p):
        out = []
        fluid = s.kind == 0
        if probe_fn is not None:
            pres = eos.pressure(cfg.eos, s.rho, p)
            out.append(probe_fn(s.x, s.mass, s.rho, pres, fluid))
        if len(fields):
            from ..sph.probes import interpolate

            pres = eos.pressure(cfg.eos, s.rho, p)
            by = {"vx": s.v[:, 0], "vy": s.v[:, 1], "p": pres, "rho": s.rho}
            vals = [interpolate(jnp.asarray(prof_pts[i:i + 1]), s.x, s.mass, s.rho, by[f],
                                kernel, h, fluid=fluid).values for i, f in enumerate(fields)]
            out.append(jnp.concatenate(vals))
        return jnp.concatenate(out)

    # data -> (frame, weight, column) interpolation
    times = ex.frame_times
    i0s, ws, cols, ds, sw, slices, dd, wts = [], [], [], [], [], {}, {}, {}
    k = 0
    for s in obs.series:
        f = np.clip(s.time / interval, 0, n_frames)
        i0 = np.minimum(np.floor(f).astype(int), n_frames - 1)
        w = f - i0
        wt = (weights or {}).get(s.name)
        if wt is None:
            rms = float(np.sqrt(np.mean(s.value ** 2)))
            if not rms > 0:
                raise ConfigError("calibration.signal", s.name, "a weight (its data are all zero)")
            wt = 1.0 / rms ** 2
        wts[s.name] = float(wt)
        i0s.append(i0)
        ws.append(w)
        cols.append(cols_of[s.name])
        ds.append(s.value)
        sw.append(np.full(s.n, math.sqrt(wt)))
        slices[s.name] = slice(k, k + s.n)
        dd[s.name] = (s.time, s.value)
        k += s.n
    I0, W, C, D, SW = (jnp.asarray(np.concatenate(a)) for a in (i0s, ws, cols, ds, sw))
    I0 = I0.astype(jnp.int32)
    C = C.astype(jnp.int32)

    # initial state as a function of θ (build's densities and masses, at θ)
    parts = ex.particles
    vols = jnp.asarray(np.asarray(state.mass) / np.asarray(state.rho))
    p_init = jnp.asarray(parts.p, jnp.float64)

    def initial(p):
        rho = eos.density(cfg.eos, p_init, p)
        return state._replace(rho=rho, mass=rho * vols)

    names_fit = [p.name for p in params]

    def sph_params(theta):
        return sp0._replace(**{n: theta[i].astype(sp0.c0.dtype) for i, n in enumerate(names_fit)})

    # capacities from the initial state; an overflow during the fit re-allocates and
    # recompiles (Problem.rebuild), as the host loop of a run does
    spec0 = allocate(cfg, np.asarray(state.x), kind=state.kind)
    if spec0.tail_neighbors is not None:  # wall rows far from the start fluid see it later
        spec0 = dataclasses.replace(spec0, tail_neighbors=spec0.max_neighbors)
    holder = {}

    def make(spec):
        init = make_init(cfg, spec, spec.n_head)
        step = make_step(cfg, spec, spec.n_head)
        s_abs = jax.eval_shape(lambda: init(state, sp0))
        carry = (s_abs, jax.eval_shape(lambda: empty_cache(spec, s_abs.x)))
        one = lambda c: step(c[0], c[1], sp0)  # noqa: E731  (shapes only)
        S = remat.carry_bytes(carry) + 8 * int(prof_pts.shape[0] + len(probe_cols))
        R = remat.residual_bytes(one, carry)
        if checkpoint == "auto":
            plan = remat.plan(n_frames * spf, S, R, memory_budget, top=spf)
        else:
            blocks = (spf,) + tuple(b for b in (checkpoint or ()) if b < spf)
            plan = remat.Plan(remat.normalise_blocks(blocks, n_frames * spf),
                              remat.memory(n_frames * spf, blocks, S, R), 1 + len(blocks), S, R,
                              n_frames * spf)
        inner = plan.blocks[1:]

        def rollout(theta):
            p = sph_params(theta)
            s = init(initial(p), p)
            o0 = observe(s, p)

            @jax.checkpoint
            def frame(c, _):
                c = remat.scan_steps(lambda cc: step(cc[0], cc[1], p), c, spf, inner)
                return c, observe(c[0], p)

            (s, _), os_ = jax.lax.scan(frame, (s, empty_cache(spec, s.x)), None,
                                       length=n_frames)
            return jnp.concatenate([o0[None], os_]), s

        def residuals_of(z, D, SW):
            theta = jnp.stack([pp.to_x(z[i]) for i, pp in enumerate(params)])
            O, s = rollout(theta)
            m = (1 - W) * O[I0, C] + W * O[I0 + 1, C]
            return SW * (m - D), (s.status, s.fail_step, s.fail_index, s.x)

        holder.update(spec=spec, plan=plan, residuals_of=residuals_of, rollout=rollout,
                      compiled={})
        return holder

    make(spec0)
    # the data enter the compiled programs as arguments: one compilation serves new data
    # on the same samples (set_data), e.g. a noise-free and a noisy fit
    holder["data"] = (D, SW)
    holder["residuals"] = lambda z: holder["residuals_of"](z, *holder["data"])
    holder["layout"] = [(s.name, s.time, s.points) for s in obs.series]
    sample_times = np.concatenate([s.time for s in obs.series])

    def rebuild(x_final):
        from ..sph.cache import reallocate

        make(reallocate(cfg, holder["spec"], np.asarray(x_final)))
        return holder

    z0 = np.array([p.to_z(p.start) for p in params])
    pb = Problem(scene=scene, params=params, z0=z0,
                   residual_fn=lambda z: holder["residuals"](z), n_data=k,
                   signal_slices=slices, data=dd, weights=wts, frame_times=times,
                   steps_per_frame=spf, dt=float(ex.dt), notes=notes, cfg=cfg,
                   sph_params=sp0, extras=ex, holder=holder, rebuild=rebuild)
    pb.sample_times = sample_times
    return pb
