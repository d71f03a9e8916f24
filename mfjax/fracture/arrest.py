"""Arrest length of a growing crack, differentiable in K_Ic (implicit function theorem).

The growth loop (:func:`mfjax.fracture.loop.grow`) stops at the first state n whose tip
has K_eq < K_Ic; the crack grew from state n − 1 (K_eq ≥ K_Ic) by one increment. The
arrest length a* is located inside that final increment: with the tip at
x(s) = x_{n−1} + s (x_n − x_{n−1}), s ∈ (0, 1], g(s) = K_eq(x(s)) − K_Ic changes sign on
[0, 1] (g(0) = K_eq of state n − 1 ≥ 0 — exact for a straight continuation — and
g(1) < 0), and its root s* is found by the Illinois variant of regula falsi on the solves
of the same compiled problem (no recompilation). a* = L_{n−1} + s* Δ with Δ = |x_n − x_{n−1}|.
So a* is a continuous, piecewise-smooth function of K_Ic (the path before the last
increment depends on K_I/K_II only, not on K_Ic, as long as the number of increments
stays the same).

Derivative: F(a*, K_Ic) = K_eq(a*) − K_Ic = 0 ⇒ da*/dK_Ic = 1 / ∂K_eq/∂a at a*, with
∂K_eq/∂a = (1/Δ) ∂K_eq/∂s from ``jax.grad`` through the solve (the sparse solve's adjoint,
the MLS shape functions' dependence on the crack geometry through the distance hook and
the tip rule's dependence on the tip). K must be differentiable in the tip position: use
:class:`Diffraction` (visibility makes K jump where a node–point line sweeps past the
tip). ``make_arrest_length`` wraps this for ``jax.grad``: the host loop runs in a
``jax.pure_callback`` under a ``jax.custom_vjp`` whose backward pass uses the stored
∂K_eq/∂a (a ``custom_jvp`` does not work: under ``jax.grad`` its rule is traced and the
host loop receives tracers). Both ``locate_arrest(...).dKeq_da`` and ``jax.grad`` of the
wrapper are checked against central differences of the whole loop in
``tests/test_crack_growth.py``.
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, raise_on_failure
from .criteria import mts
from .geometry import Cracks, crack_lengths


class ArrestPoint(NamedTuple):
    """a_star: arrest length [m] of the crack; s: position in the final increment (0..1);
    dKeq_da: ∂K_eq/∂a at a* [Pa√m/m] (< 0 for a stable arrest); tip ``[2]`` [m];
    n_evals: solves used by the root search."""

    a_star: float
    s: float
    dKeq_da: float
    tip: np.ndarray
    n_evals: int


def _moved_tip(cracks: Cracks, crack: int, end: int, point):
    """The cracks with the vertex of end ``end`` of crack ``crack`` set to ``point``."""
    n = cracks.n_vertices[crack]
    j = 0 if end == 0 else n - 1
    return cracks._replace(vertices=cracks.vertices.at[crack, j].set(point))


def locate_arrest(result, K_Ic: float, crack: int = 0, end: int = 1, tol: float = 1e-12,
                  max_iter: int = 60, slope: bool = True) -> ArrestPoint:
    """a* in the final increment of an arrested :class:`GrowthResult` (module docstring).
    ``tol``: on |g|/K_Ic and on the bracket width in s. ``slope``: also return ∂K_eq/∂a
    (one reverse-mode pass through the solve, compiled once per problem)."""
    if result.stop_reason != "arrest":
        raise ConfigError("result.stop_reason", result.stop_reason,
                          "'arrest' (the crack must have been stopped by K_eq < K_Ic)")
    n = result.n_increments
    if n < 1:
        raise ConfigError("result.n_increments", n, ">= 1 (the crack must have grown)")
    st = result.engine
    c_prev, c_last = result.cracks[n - 1], result.cracks[n]
    ends = lambda c: np.asarray(c.vertices[crack, 0 if end == 0 else int(c.n_vertices[crack]) - 1])
    x0, x1 = ends(c_prev), ends(c_last)
    dist = float(np.linalg.norm(x1 - x0))
    if dist == 0.0:
        raise ConfigError("crack/end", (crack, end), "the tip that grew in the last increment")
    L0 = float(np.asarray(crack_lengths(c_prev))[crack])
    nodes = jnp.asarray(result.nodes)
    params = jax.tree_util.tree_map(lambda v: jnp.asarray(v, jnp.float64), result.params)
    K_Ic = float(K_Ic)
    # the growth loop's MTS rule (closed-crack treatment) so that g(1) is its K_eq
    sg = result.settings
    rule = (True, 0.0) if sg is None else (bool(sg.closure), float(sg.friction))
    x0j, x1j = jnp.asarray(x0), jnp.asarray(x1)

    def keq(s):
        cr = _moved_tip(c_last, crack, end, x0j + s * (x1j - x0j))
        _, status, sif = st.increment(params, cr, nodes)
        raise_on_failure(int(status) | int(sif.status), detail=f"arrest search, s = {s}")
        kI, kII = sif.K_I[crack, end], sif.K_II[crack, end]
        return float(mts(kI, kII, *rule)[1])

    a, b = 0.0, 1.0
    ga = float(result.K_eq[n - 1, crack, end]) - K_Ic
    gb = float(result.K_eq[n, crack, end]) - K_Ic
    if not (ga >= 0.0 > gb):
        raise SimulationError(0, detail=f"arrest bracket has no sign change: K_eq - K_Ic = "
                                        f"{ga:.4g} (state {n - 1}), {gb:.4g} (state {n})")
    side, evals, s = 0, 0, 1.0
    for _ in range(max_iter):
        s = (a * gb - b * ga) / (gb - ga)
        s = min(max(s, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))  # stay inside the bracket
        gs = keq(s) - K_Ic
        evals += 1
        if gs >= 0.0:
            a, ga = s, gs
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b, gb = s, gs
            if side == 1:
                ga *= 0.5
            side = 1
        if abs(gs) <= tol * K_Ic or (b - a) <= tol:
            break
    dk = float("nan")
    if slope:
        grad_fn = st.__dict__.get("_keq_grad")
        if grad_fn is None:
            def f(s_, cr_last, x0_, x1_, p_, nodes_, c_, e_, arrays_):
                cr = _moved_tip(cr_last, c_, e_, x0_ + s_ * (x1_ - x0_))
                _, _, sif = st._increment_fn(p_, cr, nodes_, arrays_)
                kI, kII = sif.K_I[c_, e_], sif.K_II[c_, e_]
                return mts(kI, kII, *rule)[1]

            grad_fn = jax.jit(jax.grad(f), static_argnums=(6, 7))
            st._keq_grad = grad_fn
        dk = float(grad_fn(jnp.float64(s), c_last, x0j, x1j, params, nodes, crack, end,
                           st.arrays)) / dist
    return ArrestPoint(L0 + s * dist, s, dk, np.asarray(x0 + s * (x1 - x0)), evals)


def implicit_root(host):
    """``f(K) -> a`` for a host function ``host(K: float) -> (a, dg_da)`` that returns the
    root a of g(a) = G(a) − K = 0 and the slope dG/da there: a scalar JAX function whose
    value comes from ``host`` through ``jax.pure_callback`` and whose derivative is the
    implicit-function-theorem da/dK = 1/(dG/da) (``jax.custom_vjp``; reverse mode, under
    ``jit`` too; vmap runs the members one after another)."""
    out2 = jax.ShapeDtypeStruct((2,), jnp.float64)

    def _cb(K):
        a, slope = host(float(np.asarray(K)))
        return np.array([a, slope], np.float64)

    def _call(K):
        K = jnp.asarray(K, jnp.float64)
        if K.shape != ():
            raise ConfigError("K", K.shape, "a scalar")
        return jax.pure_callback(_cb, out2, K, vmap_method="sequential")

    @jax.custom_vjp
    def f(K):
        return _call(K)[0]

    def _fwd(K):
        r = _call(K)
        return r[0], r[1]

    def _bwd(slope, g):
        return (g / slope,)

    f.defvjp(_fwd, _bwd)
    return f


def make_arrest_length(polygon, cracks, h, tractions, essential, params, settings, *,
                       crack: int = 0, end: int = 1, tol: float = 1e-12, cache=None, **grow_kw):
    """``a_star(K_Ic) -> a*`` [m]: the arrest length of ``cracks[crack]`` grown by
    :func:`grow` with ``settings`` (its K_Ic replaced by the argument), differentiable in
    K_Ic through the implicit function theorem: da*/dK_Ic = 1/(∂K_eq/∂a) at a*
    (module docstring). This is the one entry point for calibrating K_Ic from an observed
    arrest length (``jax.grad(lambda K: (a_star(K) - a_obs) ** 2)``).

    The growth loop is host code (re-allocation, stop decisions), so ``a_star`` runs it in
    a ``jax.pure_callback`` wrapped in a ``jax.custom_vjp``: the forward pass returns a*
    and keeps ∂K_eq/∂a (one reverse pass through the solve at a*), the backward pass
    returns ḡ/(∂K_eq/∂a). It works eagerly, under ``jit`` and under ``jax.grad``/``vjp``
    (reverse mode only; vmap runs the members one after another). K_Ic is a scalar [Pa√m].
    Keywords go to :func:`grow` (use ``modifier=Diffraction()``: K must be continuous in
    the tip position). The compiled stages are shared between calls (``cache``), so a
    sweep or a finite difference does not recompile; ``a_star.results`` maps each K_Ic
    evaluated to ``(ArrestPoint, GrowthResult)``. A run that does not arrest raises
    ConfigError (``result.stop_reason``) from inside the callback."""
    from .loop import grow

    cache = {} if cache is None else cache
    memo: dict = {}

    def host(K) -> ArrestPoint:
        K = float(np.asarray(K))
        if K not in memo:
            st = dataclasses.replace(settings, K_Ic=K)
            res = grow(polygon, cracks, h, tractions, essential, params, st, cache=cache,
                       **grow_kw)
            memo[K] = (locate_arrest(res, K, crack, end, tol), res)
        return memo[K][0]

    def _both(K):
        ap = host(K)
        return ap.a_star, ap.dKeq_da

    a_star = implicit_root(_both)
    a_star.results = memo
    return a_star
