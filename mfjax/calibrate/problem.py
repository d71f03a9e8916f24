"""A calibration problem from any residual function: the interface :func:`mfjax.calibrate.fit.fit`
needs, for models that are not a scene rollout (a closed-form model, a user's function).

``FunctionProblem(residuals_of, params, data, sqrt_weights)`` with
``residuals_of(theta [p], D [m], SW [m]) -> r [m]`` in the physical constants θ (traced,
float64; r = SW · (model − D) is the usual form) and ``params`` a list of resolved
:class:`~mfjax.calibrate.model.ParamSpec`: the fit runs in their transformed variables z,
the Jacobian by forward mode (``jacfwd``), the gradient of adam by reverse mode.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .model import ParamTransforms


class FunctionProblem(ParamTransforms):
    """See the module docstring. ``sample_times`` [m] (default zeros: no time-window
    continuation); ``absolute_sigma``: the weights are 1/σ² of known σ (standard errors
    with s² = 1)."""

    plan = None
    dt = 0.0
    steps_per_frame = 0

    def __init__(self, residuals_of, params, data, sqrt_weights, *, sample_times=None,
                 absolute_sigma: bool = False, name: str = "r"):
        self.params = list(params)
        self.z0 = np.array([p.to_z(p.start) for p in self.params])
        D = np.asarray(data, np.float64).reshape(-1)
        self.n_data = int(D.shape[0])
        self.holder = {"data": (jnp.asarray(D), jnp.asarray(np.broadcast_to(
            np.asarray(sqrt_weights, np.float64), D.shape))), "compiled": {}}
        self.sample_times = np.zeros(self.n_data) if sample_times is None else \
            np.asarray(sample_times, np.float64)
        self.frame_times = np.unique(self.sample_times)
        self.signal_slices = {name: slice(0, self.n_data)}
        self.weights = {name: float(np.asarray(self.holder["data"][1])[0]) ** 2}
        self.absolute_sigma = bool(absolute_sigma)
        self.notes = []
        self._res = residuals_of

    def _r(self, z, D, SW):
        theta = jnp.stack([p.to_x(z[i]) for i, p in enumerate(self.params)])
        return self._res(theta, D, SW), jnp.int32(0)

    def program(self, kind: str):
        from .fit import _jac_with_aux, _loss_and_grad

        cache = self.holder["compiled"]
        if kind not in cache:
            if kind == "jac":
                def f(z, D, SW):
                    (r, aux), J = _jac_with_aux(lambda zz: self._r(zz, D, SW), z)
                    return r, J, aux
            else:
                def f(z, D, SW):
                    return _loss_and_grad(lambda zz: self._r(zz, D, SW), z)
            cache[kind] = jax.jit(f)
        return cache[kind]

    def evaluate(self, kind: str, z, max_reallocations: int = 4, say=None):
        return self.program(kind)(jnp.asarray(z, jnp.float64), *self.holder["data"])


