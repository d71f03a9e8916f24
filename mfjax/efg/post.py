"""Post-processing of EFG solutions: displacement, strain, stress at points (seed 3.15, 3.59).

u^h(x) = Σ_I Φ_I(x) û_I (3.15); ε^h = Σ_I B_I(x) û_I; σ^h = D ε^h. Nodal stresses are
σ^h at the node positions; the seed's smoothed stress field (3.59) σ_p(x) = Σ_I Φ_I(x) σ_I
interpolates those nodal values with the shape functions.

``make_evaluator(problem, points)`` builds the static neighbour slices of fixed points once
and returns a jit-able, differentiable ``evaluate(u, params, nodes=None) -> Fields``.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from ..mls.support import support_neighbors
from .material import elasticity_matrix, principal_stresses


class Fields(NamedTuple):
    """Fields at n points: u ``[n, 2]`` [m], strain ``[n, 3]`` (ε_xx, ε_yy, γ_xy),
    stress ``[n, 3]`` (σ_xx, σ_yy, σ_xy) [Pa], status ``[n]`` int32 (MLS flags),
    grad_u ``[n, 2, 2]`` displacement gradient ∂u_i/∂x_j [-] (interaction integrals)."""

    u: jax.Array
    strain: jax.Array
    stress: jax.Array
    status: jax.Array
    grad_u: jax.Array = None

    def principal(self):
        """(s1, s2, theta) principal stresses [Pa] and s1 direction [rad]."""
        return principal_stresses(self.stress)


def fields_at(problem, points, idx, u, params, nodes=None, aux=None, support=None) -> Fields:
    """Fields at ``points [n, 2]`` (may be traced) from their support lists ``idx [n, K]``
    (sentinel N; e.g. :func:`mfjax.mls.support.support_query` inside jit) with the
    problem's distance hook and ``aux`` (default ``problem.aux``); ``support``: the radii
    ``[N]`` (default the problem's; pass them traced to keep them out of a compiled
    program's constants)."""
    nodes = jnp.asarray(problem.nodes) if nodes is None else nodes
    support = jnp.asarray(problem.support) if support is None else support
    sd = problem.shape_fn(points, nodes, support, idx, problem.aux if aux is None else aux)
    up = jnp.concatenate([u, jnp.zeros((1, 2), u.dtype)], 0)[idx]  # [n, K, 2]
    uh = jnp.einsum("nk,nki->ni", sd.phi, up)
    grad = jnp.einsum("nkj,nki->nij", sd.dphi, up)  # ∂u_i/∂x_j
    eps = jnp.stack([grad[:, 0, 0], grad[:, 1, 1], grad[:, 0, 1] + grad[:, 1, 0]], -1)
    D = elasticity_matrix(params.E, params.nu, problem.plane)
    return Fields(u=uh, strain=eps, stress=eps @ D.T, status=sd.status, grad_u=grad)


def _is_traced(tree) -> bool:
    return any(isinstance(v, jax.core.Tracer) for v in jax.tree_util.tree_leaves(tree))


def _static_arrays(problem, points, idx):
    """The evaluator's static arrays as one pytree of device arrays (see
    :attr:`mfjax.efg.ElasticProblem.arrays`: arguments of a compiled program, not
    constants)."""
    with jax.ensure_compile_time_eval():
        return dict(x=jax.device_put(points), idx=jax.device_put(idx),
                    nodes=jax.device_put(np.asarray(problem.nodes, float)),
                    support=jax.device_put(np.asarray(problem.support, float)))


def make_evaluator(problem, points, nbr_margin: float | None = None):
    """Static support lists for ``points [n, 2]`` and a function
    ``evaluate(u [N, 2], params, nodes=None, aux=None) -> Fields`` (jit-able,
    differentiable in u, params, nodes and aux; ``arrays=evaluate.arrays`` as a traced
    argument of a jitted caller keeps the static arrays out of its constants; an eager
    call runs one jitted program per evaluator that does this). The distance hook is applied
    with ``aux`` (default ``problem.aux``): fields at quadrature points around a crack tip
    see the crack. The lists are the geometric ones for radii (1 + margin) d_I (default:
    the problem's margin), so they stay valid for any aux."""
    p = np.asarray(points, float).reshape(-1, 2)
    if p.shape[0] == 0:
        raise ConfigError("points", "empty", "at least one point")
    margin = problem.nbr_margin if nbr_margin is None else nbr_margin
    idx = support_neighbors(p, problem.nodes, problem.support * (1.0 + margin))
    arr = _static_arrays(problem, p, idx)

    def run(a, u, params, nodes, aux):
        return fields_at(problem, a["x"], a["idx"], u, params,
                         a["nodes"] if nodes is None else nodes, aux, a["support"])

    jrun = jax.jit(run)  # the eager path: one program per evaluator, arrays as arguments

    def evaluate(u, params, nodes=None, aux=None, arrays=None):
        """``arrays``: :attr:`evaluate.arrays` traced (jitted callers: the points, lists,
        nodes and radii then are program inputs, not constants); default these."""
        if arrays is None and not _is_traced((u, params, nodes, aux)):
            return jrun(arr, u, params, nodes, aux)
        return run(arr if arrays is None else arrays, u, params, nodes, aux)

    evaluate.arrays = arr
    return evaluate


def evaluate_at(problem, sol, params, points, nodes=None, aux=None) -> Fields:
    """One-off evaluation of u, ε, σ, ∇u at ``points [n, 2]`` (builds the lists each call)."""
    return make_evaluator(problem, points)(sol.u, params, nodes, aux)


def nodal_fields(problem, sol, params, aux=None) -> Fields:
    """u^h, ε^h, σ^h at the node positions (nodal stresses σ_I of 3.59)."""
    return evaluate_at(problem, sol, params, problem.nodes, aux=aux)


def make_smoothed_stress(problem, points):
    """Seed 3.59: ``smoothed(sigma_nodes [N, 3], nodes=None, aux=None) -> [n, 3]``,
    σ_p(x) = Σ_I Φ_I(x) σ_I at fixed ``points`` (Φ with the problem's distance hook)."""
    p = np.asarray(points, float).reshape(-1, 2)
    idx = support_neighbors(p, problem.nodes, problem.support)
    arr = _static_arrays(problem, p, idx)

    def smoothed(sigma_nodes, nodes=None, aux=None, arrays=None):
        """``arrays``: :attr:`smoothed.arrays`, traced in a jitted caller (default these)."""
        a = arr if arrays is None else arrays
        nodes = a["nodes"] if nodes is None else nodes
        sd = problem.shape_fn(a["x"], nodes, a["support"], a["idx"],
                              problem.aux if aux is None else aux)
        s = jnp.concatenate([sigma_nodes, jnp.zeros((1, sigma_nodes.shape[1]))], 0)[a["idx"]]
        return jnp.einsum("nk,nki->ni", sd.phi, s)

    smoothed.arrays = arr
    return smoothed
