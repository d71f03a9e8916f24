"""Calibration of a solid scene: K_Ic from the arrest length of a growing crack.

The forward model is the scene's growth loop (:func:`mfjax.fracture.loop.grow`, the same
settings as ``mfjax run``) and the arrest point inside its last increment
(:func:`mfjax.fracture.arrest.make_arrest_length`): a*(K_Ic) is continuous and piecewise
smooth, with the slope from the implicit function theorem at K_eq(a*) = K_Ic,

    da*/dK_Ic = 1 / (∂K_eq/∂a)(a*)          (∂K_eq/∂a by jax.grad through the solve).

The residual is r = √w (a*(K_Ic(z)) − a_obs), one datum. The growth loop is host code (a
``pure_callback`` under a ``custom_vjp``), so the Jacobian is reverse mode (one datum,
one constant: one vector–Jacobian product), not the forward mode of the rollouts.

Uncertainty of a single datum: with one residual and one constant there is no residual
variance to estimate the noise from, so the standard error is defined by the measurement
σ of the datum (``[[calibration.signal]] name = "arrest_length", sigma = ...``):
σ_K = σ / |da*/dK_Ic| (Gauss–Newton with absolute σ). Without a declared σ the standard
error is reported as NaN, with a note.

E (or ν) of a solid scene is not offered: under a load given by tractions K does not
depend on E at all, under prescribed displacements K ∝ E, so an arrest length fixes at
most K_Ic/E — fit E in a coupled scene from a displacement history.
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from .model import ParamTransforms


class ArrestProblem(ParamTransforms):
    """The calibration problem of a solid scene (the interface :func:`mfjax.calibrate.fit.fit`
    uses: params, z0, program, evaluate, holder["data"], sample_times, x_of, dx_dz, plan).

    scene: the solid Scene ([solid.growth] enabled); obs: Observations with the one
    ``arrest_length`` Series; params: [ParamSpec] (only K_Ic); crack, end: the tip of the
    datum; weights {"arrest_length": w} (default 1/a_obs²); absolute_sigma: True when w
    came from a declared σ (standard errors then use s² = 1)."""

    plan = None
    steps_per_frame = 0
    dt = 0.0

    def __init__(self, scene, obs, params, crack: int = 0, end: int = 1, weights=None,
                 absolute_sigma: bool = False):
        from ..fracture.arrest import make_arrest_length
        from ..scenes.solid import growth_loop, solid_model

        s = scene.solid
        if not s.growth.enabled:
            raise ConfigError("solid.growth.enabled", False, "true: K_Ic is calibrated from "
                              "the arrest length of a growing crack")
        if not s.cracks:
            raise ConfigError("solid.cracks", [], "a crack that grows (growth from Rankine "
                              "initiation has no fixed crack to index)")
        if crack >= len(s.cracks):
            raise ConfigError(f"{obs.series[0].source}: column 'crack'", crack,
                              f"an index of solid.cracks (0..{len(s.cracks) - 1})")
        if s.modifier != "diffraction":
            raise ConfigError("solid.modifier", s.modifier, "'diffraction' for a K_Ic "
                              "calibration (K must be continuous in the tip position for "
                              "da*/dK_Ic; visibility makes it jump)")
        names = [p.name for p in params]
        if names != ["K_Ic"]:
            raise ConfigError("--fit", names, "['K_Ic'] (the constant an arrest length "
                              "determines in a solid scene)")
        GrowthSettings, _ = growth_loop()
        md = solid_model(scene)
        g = s.growth
        self.settings = GrowthSettings(K_Ic=float(params[0].start), da=g.da,
                                       max_increments=g.max_increments, r_out=md.r_sif,
                                       initiation=g.initiation, f_t=g.f_t, a0=g.a0,
                                       window=None if g.window == "auto" else float(g.window),
                                       friction=float(g.friction))
        self.md = md
        # the same list objects on every call: the growth stages are cached by identity
        self._bcs = (list(md.tractions), list(md.essential))
        self.a_star = make_arrest_length(md.polygon, md.cracks, md.h, *self._bcs, md.params,
                                         self.settings, crack=crack, end=end, basis=md.basis,
                                         plane=md.plane, modifier=md.modifier,
                                         refinement=md.refinement, alpha=md.alpha,
                                         body_force=md.body_force)
        self.scene, self.params, self.crack, self.end = scene, list(params), crack, end
        self.z0 = np.array([p.to_z(p.start) for p in params])
        self.n_data = 1
        self.signal_slices = {"arrest_length": slice(0, 1)}
        self.frame_times = np.zeros(1)
        self.sample_times = np.zeros(1)
        self.notes = [f"model: the growth loop of {scene.name} (Δa = {g.da:g} m, at most "
                      f"{g.max_increments} increments) and the arrest point in its last "
                      "increment; da*/dK_Ic by the implicit function theorem"]
        self.absolute_sigma = bool(absolute_sigma)
        if not absolute_sigma:
            self.notes.append("no σ declared for arrest_length ([[calibration.signal]] sigma): "
                              "one datum leaves no residual variance, the standard error is NaN")
        self.holder = {"compiled": {}}
        self.weights = {}
        self.set_data(obs, weights)

    # -- data -------------------------------------------------------------------------
    def set_data(self, obs, weights=None) -> None:
        s = obs.series[0]
        w = (weights or {}).get(s.name)
        w = 1.0 / float(s.value[0]) ** 2 if w is None else float(w)
        self.weights = {s.name: w}
        self.data = {s.name: (s.time, s.value)}
        self.holder["data"] = (jnp.asarray(s.value, jnp.float64),
                               jnp.asarray([math.sqrt(w)], jnp.float64))

    # -- model ------------------------------------------------------------------------
    def residuals_of(self, z, D, SW):
        K = self.params[0].to_x(z[0])
        a = self.a_star(K)
        return SW * (jnp.reshape(a, (1,)) - D), jnp.int32(0)

    def program(self, kind: str):
        """"jac": (r, J, aux) by reverse mode (the arrest length's custom_vjp); "vg":
        (½Σr², ∇, r, aux). Jitted (the growth loop runs in a host callback)."""
        from .fit import _loss_and_grad

        cache = self.holder["compiled"]
        if kind not in cache:
            if kind == "jac":
                def f(z, D, SW):
                    r, vjp = jax.vjp(lambda zz: self.residuals_of(zz, D, SW)[0], z)
                    # one datum: J = its one row, ∂r/∂z through the custom_vjp (IFT slope)
                    J = vjp(jnp.ones_like(r))[0][None, :]
                    return r, J, jnp.int32(0)
            else:
                def f(z, D, SW):
                    return _loss_and_grad(lambda zz: self.residuals_of(zz, D, SW), z)
            cache[kind] = jax.jit(f)
        return cache[kind]

    def evaluate(self, kind: str, z, max_reallocations: int = 4, say=None):
        out = self.program(kind)(jnp.asarray(z, jnp.float64), *self.holder["data"])
        self._prune()
        return out

    def _prune(self) -> None:
        """Keep of each evaluated growth run only what the summary needs: a GrowthResult
        holds its problem, nodes and every state (measured: the process grew by ~0.4 GB
        per run and was killed for memory after ~10)."""
        from types import SimpleNamespace

        memo = self.a_star.results
        for k, (ap, res) in list(memo.items()):
            if not isinstance(res, SimpleNamespace):
                path = np.asarray(res.path(self.crack))
                memo[k] = (ap, SimpleNamespace(n_increments=res.n_increments,
                                               n_nodes=np.asarray(res.n_nodes),
                                               stop_reason=res.stop_reason,
                                               path=lambda c=0, _p=path: _p))

    def residuals_at(self, z) -> np.ndarray:
        return np.asarray(self.evaluate("jac", z)[0])

    def arrest_point(self, K: float):
        """(ArrestPoint, GrowthResult) of the growth run at K_Ic = K (run if needed)."""
        K = float(K)
        if K not in self.a_star.results:
            float(self.a_star(jnp.float64(K)))
        out = self.a_star.results[K]
        self._prune()
        return out

    # -- transforms -------------------------------------------------------------------


    def describe(self, values: dict) -> dict:
        """Summary fields of calibration.json for this kind of problem at the fitted
        ``values``."""
        K = float(values["K_Ic"])
        out = {"model": "arrest length of a growing crack (solid scene)", "crack": self.crack,
               "end": self.end, "da": self.settings.da}
        keys = list(self.a_star.results)
        if keys:  # the run at the fitted value (its key may differ from K by round-off)
            k = min(keys, key=lambda q: abs(q - K))
            if abs(k - K) <= 1e-9 * abs(K):
                ap, res = self.a_star.results[k]
                path = res.path(self.crack)
                # the final state lies past a*: its last vertex is replaced by the arrest tip
                path = np.concatenate([path[:-1], ap.tip[None]]) if self.end == 1 else \
                    np.concatenate([ap.tip[None], path[1:]])
                out.update(arrest_length=ap.a_star, dKeq_da=ap.dKeq_da,
                           increments=res.n_increments, path=path.tolist())
        return out

