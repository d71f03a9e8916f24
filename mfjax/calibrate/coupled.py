"""Calibration of a coupled dam–reservoir scene: E (ν) of the dam and SPH constants (c0, …)
of the reservoir from face-pressure and crest-displacement histories.

The forward model is the staggered cycle of :mod:`mfjax.coupling.staggered`
(``make_init`` + ``make_rollout``, the same as ``mfjax run``), in float64 at a fixed step:

- the solid matrices K, M of the dam are assembled inside the differentiated function
  (:func:`~mfjax.coupling.staggered.solid_matrices` at the fitted E, ν), so the initial
  static equilibrium and the Newmark step both follow E;
- the reservoir's initial densities and masses come from the equation of state at the
  fitted c0 (as in the SPH calibration, :mod:`.model`), so the hydrostatic start stays in
  equilibrium;
- the step is fixed: the scene's automatic step at the most restrictive corner of the
  bounds of c0 (× 0.9), or ``calibration.dt``.

Signals (data columns, time in [s] at the cycle ends): ``p_face_<h>m`` (gauge face pressure
[Pa] at the heights ``coupling.probe_heights``, the names ``mfjax run`` writes to
results.h5) and ``u_crest_x``, ``u_crest_y`` (crest displacement [m] relative to the initial
equilibrium). The model records every cycle and is interpolated linearly to the data times.
The Jacobian is forward mode (``jax.jacfwd``: p tangents through one rollout — 2 for E and
c0 — no stored history).
"""
from __future__ import annotations

import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, Status
from .model import ParamTransforms

CREST_SIGNALS = ("u_crest_x", "u_crest_y")
SOLID_NAMES = {"E": "E", "nu_solid": "nu"}


def signal_names(scene) -> tuple:
    """The signal names a coupled scene's data may carry."""
    return tuple(f"p_face_{h:g}m" for h in scene.coupling.probe_heights) + CREST_SIGNALS


def _coupled_dt(scene, params) -> tuple[float | None, str | None]:
    """A fixed step for the fit: the automatic step with c0 at its upper bound (open: twice
    the start) × 0.9, when c0 is fitted and time.dt is "auto"; else None (the scene's)."""
    from ..scenes import build, load_scene
    from ..scenes.loader import apply_overrides

    c0 = [p for p in params if p.name == "c0"]
    if not c0 or scene.time.dt != "auto":
        return None, None
    hi = c0[0].hi if c0[0].hi is not None else 2.0 * abs(c0[0].start)
    data = tomllib.loads(scene.source)
    data.pop("calibration", None)
    sc = load_scene(apply_overrides(data, {"physics.eos.c0": float(hi)}))
    dt = 0.9 * float(build(sc, force=True)[3].dt)
    return dt, f"calibration dt = {dt:.4g} s (0.9 × the automatic step at c0 = {hi:g} m/s)"


class _Bound:
    """A compiled program with its trailing arguments bound (keeps memory_analysis)."""

    def __init__(self, compiled, *args):
        self.compiled, self.args = compiled, args

    def __call__(self, *a):
        return self.compiled(*a, *self.args)

    def memory_analysis(self):
        return self.compiled.memory_analysis()


class CoupledProblem(ParamTransforms):
    """The calibration problem of a coupled scene (the interface of
    :func:`mfjax.calibrate.fit.fit`; see the module docstring).

    scene, obs (Observations of :func:`signal_names` signals), params [ParamSpec];
    weights {signal: w} (default 1/RMS²); dt: "auto" or [s] (the fit builds its own
    float64 model of the scene at the start values);
    absolute_sigma: every signal's weight is 1/σ² of a declared σ."""

    plan = None

    def __init__(self, scene, obs, params, *, weights=None, dt="auto",
                 absolute_sigma: bool = False):
        from ..scenes import load_scene
        from ..scenes.coupled import build_coupled
        from ..scenes.loader import apply_overrides
        from ..scenes.schema import COUPLED_CALIBRATION_PARAMS

        self.scene, self.params = scene, list(params)
        self.z0 = np.array([p.to_z(p.start) for p in self.params])
        self.absolute_sigma = bool(absolute_sigma)
        notes = []
        allowed = signal_names(scene)
        for s in obs.series:
            if s.name not in allowed:
                raise ConfigError("--data", s.name, f"a signal of the coupled scene: {list(allowed)}")
        data = tomllib.loads(scene.source)
        data.pop("calibration", None)
        ov = {"time.dtype": "float64"}
        if dt == "auto":
            d, line = _coupled_dt(scene, params)
            if d is not None:
                ov["time.dt"] = d
                notes.append(line)
        else:
            ov["time.dt"] = float(dt)
            notes.append(f"calibration dt = {float(dt):.4g} s (calibration.dt)")
        t_max = obs.t_max
        ov["time.t_end"] = t_max
        ov.update({COUPLED_CALIBRATION_PARAMS[p.name]: float(p.start) for p in params})
        sc = load_scene(apply_overrides(data, ov))
        if scene.time.dtype != "float64":
            notes.append("calibration runs in float64 (the scene runs in "
                         f"{scene.time.dtype}): gradients are checked in double precision")
        model, prm, state, ex = build_coupled(sc, force=True)
        self.model, self.base_params, self.state0, self.extras = model, prm, state, ex
        self.n_cycles = int(ex.n_cycles)
        self.cycle_dt = float(ex.cycle_dt)
        self.dt = float(ex.sph.dt)
        self.steps_per_frame = int(model.substeps)
        self.frame_times = np.arange(self.n_cycles + 1) * self.cycle_dt
        if self.frame_times[-1] < t_max * (1 - 1e-9):
            raise ConfigError("--data", t_max, f"times within the coupled run "
                              f"({self.frame_times[-1]:g} s)")
        heights = list(signal_names(scene))[:len(scene.coupling.probe_heights)]
        cols = {n: i for i, n in enumerate(heights)}
        n_pr = len(heights)
        cols.update({"u_crest_x": n_pr, "u_crest_y": n_pr + 1})
        # data -> (cycle, weight, column) interpolation, as the SPH problem does
        i0s, ws, cs_, slices, k = [], [], [], {}, 0
        for s in obs.series:
            f = np.clip(s.time / self.cycle_dt, 0, self.n_cycles)
            i0 = np.minimum(np.floor(f).astype(int), self.n_cycles - 1)
            i0s.append(i0)
            ws.append(f - i0)
            cs_.append(np.full(s.n, cols[s.name]))
            slices[s.name] = slice(k, k + s.n)
            k += s.n
        self._I0 = jnp.asarray(np.concatenate(i0s), jnp.int32)
        self._W = jnp.asarray(np.concatenate(ws))
        self._C = jnp.asarray(np.concatenate(cs_), jnp.int32)
        self.n_data, self.signal_slices = k, slices
        self.sample_times = np.concatenate([s.time for s in obs.series])
        self._layout = [(s.name, s.time) for s in obs.series]
        # initial state as a function of θ: densities from the EOS at the fitted constants
        from ..coupling.staggered import initial_structure

        self._p_init = jnp.asarray(ex.sph.particles.p, jnp.float64)
        self._vols = jnp.asarray(np.asarray(state.mass) / np.asarray(state.rho))
        self.structure = initial_structure(model, state)
        self.notes = notes + [
            f"model: {sc.name} coupled ({model.variant}, solid {model.solid_mode}), "
            f"{int(np.sum(np.asarray(state.kind) == 0))} fluid particles, "
            f"{model.problem.n_nodes} EFG nodes, {self.n_cycles} cycles of {model.substeps} "
            f"steps (dt = {self.dt:.4g} s)"]
        self.holder = {"compiled": {}}
        self.weights = {}
        self.set_data(obs, weights)

    # -- data -------------------------------------------------------------------------
    def set_data(self, obs, weights=None) -> None:
        same = [(s.name, s.time) for s in obs.series]
        if len(same) != len(self._layout) or any(
                a != c or not np.array_equal(b, d) for (a, b), (c, d) in zip(same, self._layout)):
            raise ValueError("set_data: the observations must have the samples the problem "
                             "was built with")
        D, SW = [], []
        for s in obs.series:
            w = (weights or {}).get(s.name)
            if w is None:
                rms = float(np.sqrt(np.mean(s.value ** 2)))
                if not rms > 0:
                    raise ConfigError("calibration.signal", s.name,
                                      "a weight (its data are all zero)")
                w = 1.0 / rms ** 2
            self.weights[s.name] = float(w)
            D.append(s.value)
            SW.append(np.full(s.n, math.sqrt(w)))
        self.holder["data"] = (jnp.asarray(np.concatenate(D)), jnp.asarray(np.concatenate(SW)))
        self.data = {s.name: (s.time, s.value) for s in obs.series}

    # -- model ------------------------------------------------------------------------
    def coupled_params(self, theta):
        """CoupledParams at physical values theta [p] (traced)."""
        p = self.base_params
        sph = {n.name: theta[i] for i, n in enumerate(self.params) if n.name not in SOLID_NAMES}
        sol = {SOLID_NAMES[n.name]: theta[i] for i, n in enumerate(self.params)
               if n.name in SOLID_NAMES}
        return p._replace(sph=p.sph._replace(**sph), solid=p.solid._replace(**sol))

    def make_observables(self, structure):
        """``observables(theta) -> (O [n_cycles + 1, k] (probe pressures, then crest u_x,
        u_y), final CoupledState)`` on ``structure`` (the factories run here, on the host)."""
        from ..coupling.staggered import make_init, make_rollout, solid_matrices
        from ..sph import eos

        model = self.model
        spec = structure.spec
        cand = jnp.asarray(structure.cand_array)
        init = make_init(model, spec)
        roll = make_rollout(model, spec, self.n_cycles)
        nq = model.n_gauss

        def observables(theta, start):
            state0, p_init, vols = start
            p = self.coupled_params(theta)
            rho = eos.density(model.cfg.eos, p_init, p.sph)
            s0 = state0._replace(rho=rho, mass=rho * vols)
            mats = solid_matrices(model, p.solid)
            cs0 = init(s0, p, cand, mats)
            cs, rec = roll(cs0, p, cand, mats)
            first = jnp.concatenate([cs0.p_face[nq:], jnp.zeros(2)])
            rest = jnp.concatenate([rec.p_probe, rec.u_crest], axis=1)
            return jnp.concatenate([first[None], rest], 0), cs

        return observables

    def _residuals_of(self, structure):
        observables = self.make_observables(structure)

        def residuals_of(z, D, SW, start):
            theta = jnp.stack([pp.to_x(z[i]) for i, pp in enumerate(self.params)])
            O, cs = observables(theta, start)
            m = (1 - self._W) * O[self._I0, self._C] + self._W * O[self._I0 + 1, self._C]
            return SW * (m - D), cs
        return residuals_of

    def program(self, kind: str):
        """"jac" (r, J, state) by forward mode, "vg" (½Σr², ∇, r, state) by reverse mode,
        "res" (r, state): compiled once per structure."""
        from .fit import _jac_with_aux, _loss_and_grad

        cache = self.holder["compiled"]
        if kind not in cache:
            res = self._residuals_of(self.structure)
            if kind == "jac":
                def f(z, D, SW, st):
                    (r, aux), J = _jac_with_aux(lambda zz: res(zz, D, SW, st), z)
                    return r, J, aux
            elif kind == "vg":
                def f(z, D, SW, st):
                    return _loss_and_grad(lambda zz: res(zz, D, SW, st), z)
            else:
                f = res
            zs = jax.ShapeDtypeStruct((len(self.params),), jnp.float64)
            ds = jax.ShapeDtypeStruct((self.n_data,), jnp.float64)
            # the initial state is an argument, not a constant of the program: XLA would
            # otherwise constant-fold through the particle arrays (minutes of compile)
            start = (self.state0, self._p_init, self._vols)
            cache[kind] = _Bound(jax.jit(f).lower(zs, ds, ds, start).compile(), start)
        return cache[kind]

    def evaluate(self, kind: str, z, max_reallocations: int = 4, say=None):
        """Host: program ``kind`` at z; a neighbour / face-sampler overflow re-allocates
        (and recompiles), any other failure raises SimulationError with the cycle and the
        constants."""
        from ..coupling.staggered import CoupledChunks, raise_coupled, solid_matrices

        for _ in range(max_reallocations + 1):
            out = self.program(kind)(jnp.asarray(z, jnp.float64), *self.holder["data"])
            cs = out[-1]
            st = int(cs.status)
            if st & int(Status.NEIGHBOR_OVERFLOW):
                theta = jnp.stack([pp.to_x(jnp.asarray(z[i])) for i, pp in enumerate(self.params)])
                p = self.coupled_params(theta)
                self.structure = CoupledChunks(self.model, p, solid_matrices(self.model, p.solid)
                                               ).reallocate(self.structure, cs)
                self.holder["compiled"] = {}
                if say is not None:
                    say("neighbour / face-sampler capacity exceeded: re-allocated, recompiling")
                continue
            if st:
                vals = ", ".join(f"{k} = {v:.6g}" for k, v in self.x_of(z).items())
                theta = jnp.asarray([self.x_of(z)[pp.name] for pp in self.params])
                try:
                    raise_coupled(self.model, self.coupled_params(theta), self.structure, cs)
                except SimulationError as e:
                    raise SimulationError(e.status, e.step, e.index, e.location,
                                          f"{e.detail} — calibration rollout at {vals} (narrow "
                                          "the bounds or set calibration.dt)") from None
            return out
        raise SimulationError(int(Status.NEIGHBOR_OVERFLOW), detail="overflow persists")

    def residuals_at(self, z) -> np.ndarray:
        return np.asarray(self.evaluate("res", z)[0])

    # -- transforms -------------------------------------------------------------------


    def describe(self, values: dict) -> dict:
        return {"model": "coupled dam–reservoir rollout", "n_cycles": self.n_cycles,
                "cycle_dt": self.cycle_dt, "n_nodes": int(self.model.problem.n_nodes)}
