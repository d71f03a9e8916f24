"""Calibration of traced constants: the scene-level command and the low-level optax loop.

Scene level (``mfjax calibrate``, issue 13 §1): :func:`calibrate_scene` (settings, data,
model, fit, outputs; :mod:`.run`), built from :mod:`.data` (observation files),
:mod:`.model` (the differentiable residuals of a scene, parameter transforms) and
:mod:`.fit` (Levenberg–Marquardt / optax adam, Gauss–Newton covariance, memory check).

Low level (below):

``calibrate(loss_fn, params0, which=("c0", "alpha"), optimizer=None, steps=100)`` minimises
``loss_fn(params)`` over the named leaves of a NamedTuple ``params`` (e.g.
:class:`mfjax.sph.SPHParams`), leaving every other leaf fixed, and returns a
:class:`Calibration` with the optimised params and the per-step history (loss, values,
gradients). ``transform="log"`` optimises log(value) instead — the natural choice for
positive constants of very different magnitude (c0 ~ 10 m/s next to α ~ 0.1), since a
step then changes each parameter by a relative amount.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, require


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`.

    params: the params at the best (lowest-loss) evaluated step;
    history: tuple of {"step", "loss", "values": {name: float}, "grads": {name: float}}
      per evaluation (gradients with respect to the parameters themselves, not the
      transformed variables); best_step: index into history of ``params``.
    """

    params: object
    history: tuple
    best_step: int

    @property
    def losses(self) -> np.ndarray:
        return np.array([h["loss"] for h in self.history])

    def values(self, name: str) -> np.ndarray:
        return np.array([h["values"][name] for h in self.history])


TRANSFORMS = ("identity", "log")


def calibrate(loss_fn: Callable, params0, which: Sequence[str] = ("c0", "alpha"),
              optimizer=None, steps: int = 100, *, transform: str = "identity",
              jit: bool = True, callback: Callable | None = None,
              tol: float | None = None) -> Calibration:
    """Minimise ``loss_fn(params) -> scalar`` over the leaves ``which`` of ``params0``.

    params0: a NamedTuple of arrays (scalar or array leaves); which: leaf names to fit;
    optimizer: an ``optax.GradientTransformation`` (default ``optax.adam(0.05)``, a
    reasonable step in log space); steps: optimiser iterations (steps + 1 loss
    evaluations are recorded: the last one at the final values); transform: "identity"
    or "log" (requires positive initial values); callback(record) after each evaluation;
    tol: stop when the loss drops below tol.
    A non-finite loss or gradient stops the loop (recorded in the history) instead of
    corrupting the optimiser state.
    """
    import optax

    fields = getattr(params0, "_fields", None)
    require(fields is not None, "params0", type(params0).__name__, "a NamedTuple of parameters")
    which = tuple(which)
    for w in which:
        require(w in fields, "which", w, f"names of {type(params0).__name__}: {list(fields)}")
    require(len(which) > 0 and len(set(which)) == len(which), "which", which,
            "a non-empty tuple of distinct names")
    require(transform in TRANSFORMS, "transform", transform, str(TRANSFORMS))
    require(int(steps) >= 0, "steps", steps, ">= 0")
    if transform == "log":
        for w in which:
            v = np.asarray(getattr(params0, w))
            if not np.all(v > 0):
                raise ConfigError(f"params0.{w}", v.tolist(), "> 0 for transform = 'log'")
    opt = optax.adam(0.05) if optimizer is None else optimizer

    fwd = (lambda z: jnp.exp(z)) if transform == "log" else (lambda z: z)
    inv = (lambda v: jnp.log(v)) if transform == "log" else (lambda v: v)
    z0 = {w: inv(jnp.asarray(getattr(params0, w))) for w in which}

    def assemble(z):
        return params0._replace(**{w: fwd(z[w]).astype(jnp.asarray(getattr(params0, w)).dtype)
                                   for w in which})

    def objective(z):
        return loss_fn(assemble(z))

    vg = jax.value_and_grad(objective)
    if jit:
        vg = jax.jit(vg)

    def to_float(a):
        a = np.asarray(a)
        return float(a) if a.ndim == 0 else a.tolist()

    z = z0
    state = opt.init(z)
    hist = []
    best, best_loss = 0, np.inf
    best_params = params0
    for k in range(int(steps) + 1):
        loss, gz = vg(z)
        vals = {w: fwd(z[w]) for w in which}
        # chain rule back to the parameters themselves: dL/dv = dL/dz · dz/dv
        gv = {w: (gz[w] / vals[w]) if transform == "log" else gz[w] for w in which}
        rec = {"step": k, "loss": float(loss), "values": {w: to_float(vals[w]) for w in which},
               "grads": {w: to_float(gv[w]) for w in which}}
        hist.append(rec)
        if callback is not None:
            callback(rec)
        finite = np.isfinite(rec["loss"]) and all(np.all(np.isfinite(np.asarray(gz[w]))) for w in which)
        if finite and rec["loss"] < best_loss:
            best, best_loss, best_params = k, rec["loss"], assemble(z)
        if not finite or k == int(steps) or (tol is not None and rec["loss"] < tol):
            break
        upd, state = opt.update(gz, state, z)
        z = optax.apply_updates(z, upd)
    return Calibration(params=best_params, history=tuple(hist), best_step=best)


def __getattr__(name):  # the scene-level API, imported on first use (it pulls in scenes)
    if name in ("calibrate_scene", "CalibrationResult"):
        from . import run

        return getattr(run, name)
    if name in ("read_observations", "Observations", "Series"):
        from . import data

        return getattr(data, name)
    if name in ("ParamSpec", "build_problem", "Problem"):
        from . import model

        return getattr(model, name)
    if name == "FitResult":  # (the function is mfjax.calibrate.fit.fit: the name
        from .fit import FitResult  # ``fit`` is the submodule)

        return FitResult
    raise AttributeError(name)


__all__ = ["calibrate", "Calibration", "TRANSFORMS", "calibrate_scene", "CalibrationResult",
           "read_observations", "Observations", "Series", "ParamSpec", "build_problem",
           "Problem", "FitResult"]
