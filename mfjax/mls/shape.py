"""MLS shape functions and derivatives at points from neighbour slices (seed §3.1.1).

Per evaluation point x (one point, then ``vmap``; DESIGN rule 1):

    A(x)  = Σ_I w_I(x) p(x_I) pᵀ(x_I)                        (3.8)
    B_I   = w_I(x) p(x_I)                                   (3.9)
    A γ   = p(x)                                            (3.18)
    Φ_I   = γᵀ B_I                                          (3.17, = pᵀ A⁻¹ B_I, 3.13)
    A γ_,k  = p_,k − A_,k γ                                  (3.20)
    Φ_I,k = γ_,kᵀ B_I + γᵀ B_I,k                             (3.21)
    A γ_,kl = p_,kl − A_,k γ_,l − A_,l γ_,k − A_,kl γ         (derivative of 3.19)
    Φ_I,kl = γ_,klᵀ B_I + γ_,kᵀ B_I,l + γ_,lᵀ B_I,k + γᵀ B_I,kl

A is never inverted: it is Jacobi-scaled (D A D, D = diag(A)^(−1/2)), its reciprocal
condition number (1-norm, exact, from a detection Cholesky factor) and the count of nodes
with positive weight are checked **before** the factor is used; the one factor serves all
right-hand sides. A point that fails gets ``Status.SINGULAR_MOMENT``
and Φ = 0 there (A replaced by I behind a double ``where`` so no NaN leaks into gradients).

The basis is evaluated in coordinates shifted to the evaluation point and scaled by the
largest support radius of its neighbours (see :mod:`mfjax.mls.basis`), so p(x) and its
derivatives are constants and A is O(1).

Weight derivatives: with the default Euclidean distance they are closed form and finite at
r = 0 (∇w = (w'/s)(x − x_I)/d², ∇∇w = (w'/s) I/d² + (w'' − w'/s) n nᵀ/d²). With a distance
hook ``distance_fn(x, x_I, aux) -> r`` (fracture: visibility, diffraction, transparency) the
weight w(r(x)/d_I) is differentiated with respect to x by forward-mode autodiff through the
hook (``jax.jacfwd`` / ``jax.hessian``), so any hook written in JAX gets consistent Φ_,x.
"""
from __future__ import annotations

import functools
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, Status, require
from ..kernels.weights import MLSWeight, get_weight
from .basis import basis_at_origin, basis_values, exponents

_PIVOT_TOL = 1e-13  # on the unit-diagonal scaled A: a pivot this small means rank loss


class ShapeData(NamedTuple):
    """MLS shape functions at n points, K neighbour slots each.

    idx:      [n, K] int32, node index per slot, sentinel N (= number of nodes) for empty slots.
    phi:      [n, K] Φ_I(x) (0 in empty / unsupported slots and at failed points).
    dphi:     [n, K, dim] ∂Φ_I/∂x_k [1/m] (None if derivatives = 0).
    d2phi:    [n, K, dim, dim] ∂²Φ_I/∂x_k∂x_l [1/m²] (None unless derivatives = 2).
    status:   [n] int32, :class:`mfjax.errors.Status` bits (SINGULAR_MOMENT, NAN); 0 = OK.
    rcond:    [n] reciprocal 1-norm condition number of the Jacobi-scaled moment matrix.
    n_support:[n] int32, number of nodes with positive weight at the point.
    """

    idx: jax.Array
    phi: jax.Array
    dphi: Optional[jax.Array]
    d2phi: Optional[jax.Array]
    status: jax.Array
    rcond: jax.Array
    n_support: jax.Array


def _cholesky_small(A):
    """Lower Cholesky factor of one small SPD matrix A [m, m] (m static, ≤ 10), unrolled
    into scalar operations: under ``vmap`` they become elementwise vector operations over
    the points, which XLA fuses, instead of one LAPACK call per point. A matrix that is not
    positive definite gives NaN (sqrt of a negative pivot), as ``jnp.linalg.cholesky``."""
    m = A.shape[0]
    L = [[None] * m for _ in range(m)]
    zero = jnp.zeros_like(A[0, 0])
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = jnp.sqrt(s)
        for i in range(j + 1, m):
            t = A[i, j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / L[j][j]
    return jnp.stack([jnp.stack([L[i][j] if j <= i else zero for j in range(m)])
                      for i in range(m)])


def _cho_solve_small(L, b):
    """z = (L Lᵀ)⁻¹ b for b [m, r] by unrolled forward and back substitution."""
    m = L.shape[0]
    y = []
    for i in range(m):
        t = b[i]
        for k in range(i):
            t = t - L[i, k] * y[k]
        y.append(t / L[i, i])
    z = [None] * m
    for i in reversed(range(m)):
        t = y[i]
        for k in range(i + 1, m):
            t = t - L[k, i] * z[k]
        z[i] = t / L[i, i]
    return jnp.stack(z)


@jax.custom_jvp
def _spd_solve(L, As, b):
    """z = As⁻¹ b [m, r] with L the (constant) Cholesky factor of As [m, m]."""
    return _cho_solve_small(L, b)


@_spd_solve.defjvp
def _spd_solve_jvp(primals, tangents):
    # implicit derivative of As z = b: As dz = db − dAs z (the factor L carries no tangent)
    L, As, b = primals
    _, dAs, db = tangents
    z = _spd_solve(L, As, b)
    return z, _cho_solve_small(L, db - dAs @ z)


def _euclid_weights(weight: MLSWeight, x, xI, dI, derivatives):
    """w [K], ∇w [K, dim], ∇∇w [K, dim, dim] for r = |x − x_I| (closed form, r = 0 safe)."""
    dx = x[None, :] - xI
    r2 = jnp.sum(dx * dx, axis=-1)
    nz = r2 > 0.0
    r = jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 0.0)
    s = r / dI
    w = weight.value(s)
    if derivatives == 0:
        return w, None, None
    g1 = weight.dw_over_s(s)  # w'/s, finite at s = 0
    inv_d2 = 1.0 / dI**2
    dw = (g1 * inv_d2)[:, None] * dx
    if derivatives == 1:
        return w, dw, None
    n = jnp.where(nz[:, None], dx / jnp.where(nz, r, 1.0)[:, None], 0.0)
    eye = jnp.eye(x.shape[0], dtype=x.dtype)
    d2w = (g1 * inv_d2)[:, None, None] * eye + \
        (weight.hess_radial(s) * inv_d2)[:, None, None] * n[:, :, None] * n[:, None, :]
    return w, dw, d2w


def _hook_weights(weight: MLSWeight, distance_fn, aux, x, xI, dI, derivatives):
    """Weights and x-derivatives through a distance hook, by forward-mode autodiff."""

    def w_of(y, xn, d):
        r = distance_fn(y, xn, aux)
        inside = r < d  # r = inf (blocked) -> outside; keep inf away from the division
        s = jnp.where(inside, jnp.where(inside, r, 0.0) / d, 2.0)
        return weight.value(s)

    w = jax.vmap(w_of, in_axes=(None, 0, 0))(x, xI, dI)
    dw = d2w = None
    if derivatives >= 1:
        dw = jax.vmap(jax.jacfwd(w_of), in_axes=(None, 0, 0))(x, xI, dI)
    if derivatives >= 2:
        d2w = jax.vmap(jax.hessian(w_of), in_axes=(None, 0, 0))(x, xI, dI)
        # At x = x_I exactly, a hook built on |x − x_I| is not twice differentiable (a safe
        # norm has a zero Hessian there), so autodiff would miss w''(0) I/d². Nodes cannot be
        # hidden from themselves, so the hook is taken as Euclidean at coincidence and the
        # closed-form radial Hessian is used for those slots.
        at_node = jnp.all(x[None, :] == xI, axis=-1)
        eye = jnp.eye(x.shape[0], dtype=x.dtype)
        d2w0 = (weight.dw_over_s(jnp.zeros_like(dI)) / dI**2)[:, None, None] * eye
        d2w = jnp.where(at_node[:, None, None], d2w0, d2w)
    return w, dw, d2w


def _point(x, xI, dI, valid, aux, *, expo, weight, derivatives, distance_fn, rcond_min):
    """Φ and derivatives at ONE point x [dim] from its neighbour slice xI [K, dim], dI [K]."""
    m, dim = expo.shape
    p0, dp0, d2p0 = (jnp.asarray(a, dtype=x.dtype) for a in basis_at_origin(expo))

    dI = jnp.where(valid, dI, 1.0)
    if distance_fn is None:
        w, dw, d2w = _euclid_weights(weight, x, xI, dI, derivatives)
    else:
        w, dw, d2w = _hook_weights(weight, distance_fn, aux, x, xI, dI, derivatives)
    w = jnp.where(valid, w, 0.0)
    if dw is not None:
        dw = jnp.where(valid[:, None], dw, 0.0)
    if d2w is not None:
        d2w = jnp.where(valid[:, None, None], d2w, 0.0)
    n_support = jnp.sum(w > 0.0).astype(jnp.int32)

    # scale length: Φ does not depend on it, so no gradient is needed through it
    rho = jax.lax.stop_gradient(jnp.max(jnp.where(valid, dI, 0.0)))
    rho = jnp.where(rho > 0.0, rho, 1.0)
    P = basis_values((xI - x[None, :]) / rho, expo)  # [K, m]

    A = P.T @ (w[:, None] * P)  # (3.8)
    diag = jnp.diagonal(A)
    dpos = diag > 0.0
    sd = jnp.where(dpos, 1.0 / jnp.sqrt(jnp.where(dpos, diag, 1.0)), 0.0)
    As = sd[:, None] * A * sd[None, :]
    # Detection before use: enough supporting nodes, a finite Cholesky factor of the scaled A
    # with pivots above _PIVOT_TOL, and 1-norm rcond above rcond_min. The factor itself is
    # not differentiated: solves go through `_spd_solve`, whose JVP is the implicit
    # derivative of A z = b, so a singular point (factor replaced by I) cannot put NaN into
    # any gradient (a Cholesky VJP would multiply by the NaN factor, and 0 · NaN = NaN).
    eye = jnp.eye(m, dtype=x.dtype)
    pre = (n_support >= m) & jnp.all(dpos)
    A0 = jax.lax.stop_gradient(jnp.where(pre, As, eye))
    L0 = _cholesky_small(A0)
    piv = jnp.diagonal(L0) ** 2
    fact_ok = pre & jnp.all(jnp.isfinite(L0)) & (jnp.min(piv) > _PIVOT_TOL)
    L0 = jnp.where(fact_ok, L0, eye)
    A0inv = _cho_solve_small(L0, eye)
    rcond = jnp.where(fact_ok, 1.0 / (jnp.max(jnp.sum(jnp.abs(A0), axis=0))
                                      * jnp.max(jnp.sum(jnp.abs(A0inv), axis=0))), 0.0)
    ok = fact_ok & (rcond > rcond_min)
    L = jnp.where(ok, L0, eye)
    As = jnp.where(ok, As, eye)
    sd = jnp.where(ok, sd, 1.0)

    def solve(b):  # A⁻¹ b via the scaled factor: A = D⁻¹ As D⁻¹, D = diag(sd)
        b2 = b.reshape(m, -1)
        z = _spd_solve(L, As, sd[:, None] * b2)
        return (sd[:, None] * z).reshape(b.shape)

    gamma = solve(p0)  # (3.18)
    Pg = P @ gamma  # [K]
    phi = w * Pg  # (3.17)
    dphi = d2phi = None
    if derivatives >= 1:
        Akg = P.T @ (dw * Pg[:, None])  # A_,k γ  [m, dim]
        gk = solve(dp0 / rho - Akg)  # (3.20)  [m, dim]
        Pgk = P @ gk  # [K, dim]
        dphi = w[:, None] * Pgk + dw * Pg[:, None]  # (3.21)
    if derivatives >= 2:
        T = jnp.einsum("Ia,Ik,Il->akl", P, dw, Pgk)  # A_,k γ_,l
        Aklg = jnp.einsum("Ia,Ikl,I->akl", P, d2w, Pg)  # A_,kl γ
        gkl = solve(d2p0 / rho**2 - T - jnp.swapaxes(T, 1, 2) - Aklg)  # [m, dim, dim]
        Pgkl = jnp.einsum("Ia,akl->Ikl", P, gkl)
        d2phi = (w[:, None, None] * Pgkl + dw[:, :, None] * Pgk[:, None, :]
                 + dw[:, None, :] * Pgk[:, :, None] + d2w * Pg[:, None, None])

    phi = jnp.where(ok, phi, 0.0)
    finite = jnp.all(jnp.isfinite(phi))
    if dphi is not None:
        dphi = jnp.where(ok, dphi, 0.0)
        finite &= jnp.all(jnp.isfinite(dphi))
    if d2phi is not None:
        d2phi = jnp.where(ok, d2phi, 0.0)
        finite &= jnp.all(jnp.isfinite(d2phi))
    status = (jnp.where(ok, 0, int(Status.SINGULAR_MOMENT))
              | jnp.where(finite, 0, int(Status.NAN))).astype(jnp.int32)
    return phi, dphi, d2phi, status, rcond, n_support


def make_shape_functions(basis: str = "quadratic", weight="cubic_spline", derivatives: int = 1,
                         distance_fn: Callable | None = None, rcond_min: float = 1e-12,
                         dim: int = 2, batch_size: int | None = None) -> Callable:
    """Factory: a jit-compiled ``f(points, nodes, support, nbr_idx, aux=None) -> ShapeData``.

    Static structure (closed over): basis ∈ {linear, quadratic, cubic} (3.4a–c), weight (name or
    :class:`mfjax.kernels.weights.MLSWeight`), derivatives ∈ {0, 1, 2}, the optional
    distance hook ``distance_fn(x [dim], x_I [dim], aux) -> r`` (a jax-traceable scalar; return
    ``jnp.inf`` or any r ≥ d_I to block node I), ``rcond_min`` (points whose scaled moment
    matrix has a smaller reciprocal condition number are flagged), dim ∈ {1, 2}, and
    ``batch_size``: None evaluates all points at once (``vmap``); an int evaluates them in
    batches of that many (``lax.map``) to bound the memory of the intermediates
    (≈ n·K·m² floats for second derivatives).

    With a hook, weight derivatives come from forward-mode autodiff through it; at a point
    that coincides with a node the hook is assumed to reduce to |x − x_I| (so the radial
    w''(0) I/d² is used for the second derivative of that node's weight).

    Arguments of ``f`` (traced, differentiable): points [n, dim] [m], nodes [N, dim] [m],
    support [N] [m] (d_I), nbr_idx [n, K] int (sentinel N; a superset of the supporting
    nodes is fine, slots are masked by r < d_I), aux: any pytree passed to the hook.
    """
    expo = exponents(basis, dim)
    w = get_weight(weight)
    require(derivatives in (0, 1, 2), "derivatives", derivatives, "0, 1 or 2")
    require(0.0 <= rcond_min < 1.0, "rcond_min", rcond_min, "0 <= rcond_min < 1")
    require(distance_fn is None or callable(distance_fn), "distance_fn", distance_fn,
            "None or a callable (x, x_I, aux) -> r")
    require(batch_size is None or (isinstance(batch_size, int) and batch_size >= 1),
            "batch_size", batch_size, "None or an int >= 1")
    point = functools.partial(_point, expo=expo, weight=w, derivatives=derivatives,
                              distance_fn=distance_fn, rcond_min=float(rcond_min))

    @jax.jit
    def f(points, nodes, support, nbr_idx, aux=None):
        if points.ndim != 2 or points.shape[1] != dim or nodes.ndim != 2 or nodes.shape[1] != dim:
            raise ConfigError("points/nodes shape", (points.shape, nodes.shape),
                              f"[n, {dim}] and [N, {dim}]")
        if nbr_idx.ndim != 2 or nbr_idx.shape[0] != points.shape[0]:
            raise ConfigError("nbr_idx shape", nbr_idx.shape, f"[{points.shape[0]}, K]")
        N = nodes.shape[0]
        nbr_idx = nbr_idx.astype(jnp.int32)
        valid = nbr_idx < N
        safe = jnp.where(valid, nbr_idx, 0)
        support = jnp.broadcast_to(support, (N,))
        xI = nodes[safe]
        dI = support[safe]
        if batch_size is None:
            out = jax.vmap(point, in_axes=(0, 0, 0, 0, None))(points, xI, dI, valid, aux)
        else:
            out = jax.lax.map(lambda a: point(*a, aux), (points, xI, dI, valid),
                              batch_size=batch_size)
        phi, dphi, d2phi, status, rcond, ns = out
        return ShapeData(nbr_idx, phi, dphi, d2phi, status, rcond, ns)

    return f


@functools.lru_cache(maxsize=64)
def _cached(basis, weight, derivatives, distance_fn, rcond_min, dim, batch_size):
    return make_shape_functions(basis, weight, derivatives, distance_fn, rcond_min, dim,
                                batch_size)


def shape_functions(points, nodes, support, nbr_idx, basis: str = "quadratic",
                    weight="cubic_spline", derivatives: int = 1, distance_fn=None,
                    distance_aux=None, rcond_min: float = 1e-12,
                    batch_size: int | None = None) -> ShapeData:
    """Φ_I and derivatives at ``points`` [n, dim] (see :func:`make_shape_functions`).

    Convenience wrapper: the compiled function is cached per static configuration
    (basis, weight, derivatives, distance_fn, rcond_min, dim, batch_size), so repeated calls
    (and calls inside an outer ``jit``/``grad``) do not recompile.
    """
    dim = int(np.shape(points)[-1])
    f = _cached(basis, get_weight(weight), int(derivatives), distance_fn, float(rcond_min), dim,
                batch_size)
    return f(jnp.asarray(points), jnp.asarray(nodes), jnp.asarray(support),
             jnp.asarray(nbr_idx), distance_aux)


def interpolate(shape_data: ShapeData, values):
    """MLS approximation u^h(x) = Σ_I Φ_I(x) u_I (3.14–3.15) and its derivatives.

    values [N, ...] nodal parameters. Returns (u [n, ...], du [n, dim, ...] or None,
    d2u [n, dim, dim, ...] or None). Sentinel slots contribute nothing (Φ = 0 there).
    """
    v = jnp.asarray(values)
    N = v.shape[0]
    vI = jnp.concatenate([v, jnp.zeros((1,) + v.shape[1:], v.dtype)])[
        jnp.minimum(shape_data.idx, N)]  # [n, K, ...]
    u = jnp.einsum("nk,nk...->n...", shape_data.phi, vI)
    du = None if shape_data.dphi is None else jnp.einsum("nkd,nk...->nd...", shape_data.dphi, vI)
    d2u = None if shape_data.d2phi is None else jnp.einsum("nkde,nk...->nde...",
                                                           shape_data.d2phi, vI)
    return u, du, d2u


def check_shape_data(shape_data: ShapeData, points, max_report: int = 5) -> None:
    """Host check: raise :class:`SimulationError` if any point failed.

    The error names the first failing point (index, coordinates), its number of supporting
    nodes and rcond, and lists up to ``max_report`` further failures.
    """
    status = np.asarray(shape_data.status)
    bad = np.nonzero(status != 0)[0]
    if bad.size == 0:
        return
    pts = np.asarray(points)
    ns = np.asarray(shape_data.n_support)
    rc = np.asarray(shape_data.rcond)
    i = int(bad[0])
    lines = [f"{bad.size} of {status.size} points failed"]
    for j in bad[:max_report]:
        lines.append(f"point {int(j)} at {tuple(float(c) for c in pts[j])}: "
                     f"{Status(int(status[j])).describe()}, n_support = {int(ns[j])}, "
                     f"rcond = {float(rc[j]):.3e}")
    raise SimulationError(int(np.bitwise_or.reduce(status[bad])), index=i,
                          location=tuple(float(c) for c in pts[i]),
                          detail="; ".join(lines))
