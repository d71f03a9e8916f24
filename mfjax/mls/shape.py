"""MLS shape functions and derivatives at points from neighbour slices (seed §3.1.1).

Per evaluation point x (written for one point; DESIGN rule 1 — lifted by broadcasting over
trailing batch axes rather than ``vmap``, see "Layout" below):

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

The basis is evaluated in coordinates shifted to the evaluation point, ξ = x_I − x, so p(x)
and its derivatives are constants. No length scale is applied to ξ: the Jacobi scaling makes
the scaled A, its factor and its rcond independent of any scale of ξ, and a scale costs a
reduction over the slots.

Layout (performance on XLA:CPU): every scalar of the per-point algebra — a basis value or a
weight at one slot ``[K, *B]``, a moment-matrix entry or a γ component ``[*B]`` — is its own
array with the batch of points B in the trailing axes (structure of arrays), and the
m(m+1)/2 entries of the symmetric A (and the m·dim entries of A_,k γ) are summed over the
slots in one variadic reduction. A vmapped [.., K, m] / [.., m, m] layout has the short
basis axis minor, which does not vectorise. Points are processed in batches of 128 by
default so that the slot intermediates stay in cache. Timoshenko beam, 4257 nodes, 147 456
Gauss points, 32 slots, quadratic basis, Φ and ∇Φ: 1.00 s (vmapped layout) → 0.45 s.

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
from .basis import basis_at_origin, exponents

_PIVOT_TOL = 1e-13
# Points per batch when batch_size is None: the [K, batch] slot intermediates of one batch
# then stay in the L2 cache (Timoshenko beam, K = 32, quadratic: 128 points per batch is
# 2.1x faster than one pass over 1024 points; 64 and 256 are slower than 128).
_AUTO_BATCH = 128  # on the unit-diagonal scaled A: a pivot this small means rank loss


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


# ---- small dense algebra, unrolled on lists of arrays (structure of arrays) --------------
# Every scalar of the per-point algebra (a moment-matrix entry, a basis value at one slot)
# is its own array whose trailing axes are the batch of points, so every unrolled scalar
# operation is one long vector operation over the points. On XLA:CPU this vectorises, while
# a vmapped [.., K, m] / [.., m, m] layout with the short basis axis minor does not
# (measured: see ``benchmarks/bench_mls.py``). Python floats stand for known constants
# (the constant monomial 1, the zeros of the right-hand sides), so no work is spent on them.


def _is_const(a):
    return isinstance(a, (int, float))


def _mul(a, b):
    if _is_const(a) and _is_const(b):
        return float(a) * float(b)
    if _is_const(a):
        return 0.0 if a == 0 else (b if a == 1 else a * b)
    if _is_const(b):
        return 0.0 if b == 0 else (a if b == 1 else a * b)
    return a * b


def _add(a, b):
    if _is_const(a) and a == 0:
        return b
    if _is_const(b) and b == 0:
        return a
    return a + b


def _sub(a, b):
    if _is_const(b) and b == 0:
        return a
    if _is_const(a) and a == 0:
        return -b
    return a - b


def _ksum(a):
    """Σ over the neighbour axis (axis 0) of a [K, *B] slot array -> [*B]."""
    return jnp.sum(a, axis=0)


def _tri_index(m):
    """Static (i, j), i ≥ j, order of a packed lower triangle."""
    return [(i, j) for i in range(m) for j in range(i + 1)]


def _unpack(t, m):
    """Packed lower triangle (tuple) -> symmetric nested list S[i][j]."""
    S = [[None] * m for _ in range(m)]
    for v, (i, j) in zip(t, _tri_index(m)):
        S[i][j] = S[j][i] = v
    return S


def _cholesky_small(A, m):
    """Lower Cholesky factor of a small SPD matrix given as a symmetric nested list of [*B]
    arrays (m static, ≤ 10), unrolled into elementwise operations over the batch B.
    Returns the packed lower triangle. A matrix that is not positive definite gives NaN
    (sqrt of a negative pivot), as ``jnp.linalg.cholesky``."""
    L = [[None] * m for _ in range(m)]
    for j in range(m):
        s = A[j][j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = jnp.sqrt(s)
        for i in range(j + 1, m):
            t = A[i][j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / L[j][j]
    return tuple(L[i][j] for i, j in _tri_index(m))


def _cho_solve_small(Lt, b, m):
    """z = (L Lᵀ)⁻¹ b by unrolled forward and back substitution; Lt packed lower triangle,
    b a list of m entries ([*B] arrays or Python constants) -> list of m [*B] arrays."""
    L = [[None] * m for _ in range(m)]
    for v, (i, j) in zip(Lt, _tri_index(m)):
        L[i][j] = v
    y = []
    for i in range(m):
        t = b[i]
        for k in range(i):
            t = _sub(t, _mul(L[i][k], y[k]))
        y.append(0.0 if _is_const(t) and t == 0 else t / L[i][i])
    z = [None] * m
    for i in reversed(range(m)):
        t = y[i]
        for k in range(i + 1, m):
            t = _sub(t, _mul(L[k][i], z[k]))
        z[i] = 0.0 if _is_const(t) and t == 0 else t / L[i][i]
    zero = jnp.zeros_like(Lt[0])
    return [zero + v if _is_const(v) else v for v in z]


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _spd_solve(consts, Lt, Ast, b):
    """z = As⁻¹ b [m] with Lt the (constant) packed Cholesky factor of As (packed lower
    triangle Ast). The right-hand side is b with the constant entries ``consts`` (a static
    tuple: a float, or None where the entry comes from the tuple of arrays b, in order)."""
    it = iter(b)
    full = [c if c is not None else next(it) for c in consts]
    return tuple(_cho_solve_small(Lt, full, len(consts)))


@_spd_solve.defjvp
def _spd_solve_jvp(consts, primals, tangents):
    # implicit derivative of As z = b: As dz = db − dAs z (the factor L carries no tangent)
    Lt, Ast, b = primals
    _, dAst, db = tangents
    m = len(consts)
    z = _spd_solve(consts, Lt, Ast, b)
    dA = _unpack(dAst, m)
    it = iter(db)
    r = []
    for i, c in enumerate(consts):
        t = 0.0 if c is not None else next(it)
        for j in range(m):
            t = _sub(t, dA[i][j] * z[j])
        r.append(t)
    return z, _spd_solve((None,) * m, Lt, Ast, tuple(r))


def _solve(Lt, Ast, b):
    """As⁻¹ b for b a list of m entries (arrays or Python constants)."""
    consts = tuple(float(v) if _is_const(v) else None for v in b)
    return list(_spd_solve(consts, Lt, Ast, tuple(v for v in b if not _is_const(v))))


def _euclid_weights(weight: MLSWeight, dx, dI, derivatives):
    """w, ∇w [dim], ∇∇w [dim][dim] (each [K, *B]) for r = |x − x_I|, dx[k] = x_k − x_I,k
    (closed form, r = 0 safe)."""
    dim = len(dx)
    r2 = sum(d * d for d in dx)
    nz = r2 > 0.0
    r = jnp.where(nz, jnp.sqrt(jnp.where(nz, r2, 1.0)), 0.0)
    s = r / dI
    w = weight.value(s)
    if derivatives == 0:
        return w, None, None
    inv_d2 = 1.0 / dI**2
    c1 = weight.dw_over_s(s) * inv_d2  # w'/(s d²), finite at s = 0
    dw = [c1 * d for d in dx]
    if derivatives == 1:
        return w, dw, None
    rs = jnp.where(nz, r, 1.0)
    n = [jnp.where(nz, d / rs, 0.0) for d in dx]
    c2 = weight.hess_radial(s) * inv_d2
    d2w = [[None] * dim for _ in range(dim)]
    for k in range(dim):
        for l in range(k, dim):
            v = c2 * n[k] * n[l]
            d2w[k][l] = d2w[l][k] = v + c1 if k == l else v
    return w, dw, d2w


def _hook_weights_point(weight: MLSWeight, distance_fn, aux, x, xI, dI, derivatives):
    """Weights and x-derivatives at ONE point x [dim] for its slots xI [K, dim], dI [K],
    through a distance hook, by forward-mode autodiff -> w [K], dw [K, dim], d2w [K, dim, dim]."""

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


def _hook_weights(weight: MLSWeight, distance_fn, aux, x, xI, dI, derivatives):
    """:func:`_hook_weights_point` lifted to the batch layout: x [dim] of [*B], xI [dim] of
    [K, *B], dI [K, *B] -> w [K, *B], dw [dim] of [K, *B], d2w [dim][dim] of [K, *B]."""
    dim = len(x)
    K = dI.shape[0]
    B = dI.shape[1:]
    xp = jnp.stack([c.reshape(-1) for c in x], -1)  # [b, dim]
    xn = jnp.stack([c.reshape(K, -1) for c in xI], -1)  # [K, b, dim]
    f = functools.partial(_hook_weights_point, weight, distance_fn, aux,
                          derivatives=derivatives)
    w, dw, d2w = jax.vmap(f, in_axes=(0, 1, 1), out_axes=1)(xp, xn, dI.reshape(K, -1))
    w = w.reshape((K,) + B)
    if dw is not None:
        dw = [dw[..., k].reshape((K,) + B) for k in range(dim)]
    if d2w is not None:
        d2w = [[d2w[..., k, l].reshape((K,) + B) for l in range(dim)] for k in range(dim)]
    return w, dw, d2w


def _monomial_list(xi, e):
    """Π_k ξ_k^e_k on a list ξ [dim] of arrays; the constant monomial is the Python 1.0."""
    out = 1.0
    for k, ek in enumerate(e):
        if ek:
            out = _mul(out, xi[k] ** int(ek))
    return out


@jax.custom_jvp
def _ksums(terms):
    """Σ over the neighbour axis (axis 0) of each of several [K, *B] arrays -> tuple of
    [*B], in ONE variadic reduction: one pass over the slots for all the terms instead of
    one pass per term (XLA:CPU, 21 moment entries of 1024 points × 32 slots: 2.3× faster)."""
    terms = tuple(terms)
    zeros = tuple(jnp.zeros((), t.dtype) for t in terms)
    return jax.lax.reduce(terms, zeros, lambda a, b: tuple(u + v for u, v in zip(a, b)), (0,))


@_ksums.defjvp
def _ksums_jvp(primals, tangents):
    # linear: the tangent is the same sums, as plain (transposable) reduce_sums
    (terms,), (dterms,) = primals, tangents
    return _ksums(terms), tuple(jnp.sum(t, axis=0) for t in dterms)


def _shape_soa(x, xI, dI, valid, aux, *, expo, weight, derivatives, distance_fn, rcond_min):
    """Φ and derivatives at a batch of points from their neighbour slices, component-split.

    x: dim arrays [*B] (the point coordinates), xI: dim arrays [K, *B] (slot node
    coordinates), dI [K, *B] (slot support radii), valid [K, *B] (slot holds a node). Every
    formula is written for one point (B = ()); the batch rides along in the trailing axes,
    per-point scalars [*B] broadcast against slot arrays [K, *B].
    Returns phi [K, *B], dphi dim × [K, *B] | None, d2phi dim × dim × [K, *B] | None,
    status, rcond, n_support [*B].

    The basis is evaluated at ξ = x_I − x (shifted to the point, unscaled): the Jacobi
    scaling D A D below makes the scaled matrix, its factor and its rcond independent of
    any length scale, so a scaling of ξ (which costs a reduction over the slots) would
    change nothing but the rounding.
    """
    m, dim = expo.shape
    _, dp0, d2p0 = basis_at_origin(expo)

    dI = jnp.where(valid, dI, 1.0)
    dx = [x[k] - xI[k] for k in range(dim)]  # x − x_I  [K, *B]
    if distance_fn is None:
        w, dw, d2w = _euclid_weights(weight, dx, dI, derivatives)
    else:
        w, dw, d2w = _hook_weights(weight, distance_fn, aux, x, xI, dI, derivatives)
    w = jnp.where(valid, w, 0.0)
    if dw is not None:
        dw = [jnp.where(valid, v, 0.0) for v in dw]
    if d2w is not None:
        d2w = [[jnp.where(valid, v, 0.0) for v in row] for row in d2w]
    shape = w.shape

    xi = [-d for d in dx]  # x_I − x
    P = [_monomial_list(xi, e) for e in expo]  # m × [K, *B] (P[0] = 1.0)
    wP = [_mul(w, p) for p in P]
    tri = _tri_index(m)
    # (3.8), symmetric: the m(m+1)/2 entries and the support count in one pass
    sums = _ksums([jnp.broadcast_to(_mul(wP[i], P[j]), shape) for i, j in tri]
                  + [(w > 0.0).astype(w.dtype)])
    A = _unpack(sums[:-1], m)
    n_support = jnp.round(jax.lax.stop_gradient(sums[-1])).astype(jnp.int32)
    dpos = [A[a][a] > 0.0 for a in range(m)]
    sd = [jnp.where(dpos[a], 1.0 / jnp.sqrt(jnp.where(dpos[a], A[a][a], 1.0)), 0.0)
          for a in range(m)]
    # Detection before use: enough supporting nodes, a finite Cholesky factor of the scaled A
    # with pivots above _PIVOT_TOL, and 1-norm rcond above rcond_min. The factor itself is
    # not differentiated: solves go through `_spd_solve`, whose JVP is the implicit
    # derivative of A z = b, so a singular point (factor replaced by I) cannot put NaN into
    # any gradient (a Cholesky VJP would multiply by the NaN factor, and 0 · NaN = NaN).
    pre = n_support >= m
    for a in range(m):
        pre = pre & dpos[a]
    As = [sd[i] * A[i][j] * sd[j] for i, j in tri]  # packed lower triangle
    eye = [1.0 if i == j else 0.0 for i, j in tri]
    A0 = [jax.lax.stop_gradient(jnp.where(pre, v, e)) for v, e in zip(As, eye)]
    L0 = _cholesky_small(_unpack(A0, m), m)
    fact_ok = pre
    for v in L0:
        fact_ok = fact_ok & jnp.isfinite(v)
    for a in range(m):
        fact_ok = fact_ok & (L0[a * (a + 3) // 2] ** 2 > _PIVOT_TOL)
    L0 = [jnp.where(fact_ok, v, e) for v, e in zip(L0, eye)]
    A0f = _unpack(A0, m)
    # A0⁻¹ = L⁻ᵀ L⁻¹ from the unrolled triangular inverse (about a third of the operations of
    # m solves with the columns of I)
    Li = [[None] * m for _ in range(m)]
    Lf = [[None] * m for _ in range(m)]
    for v, (i, j) in zip(L0, tri):
        Lf[i][j] = v
    for i in range(m):
        Li[i][i] = 1.0 / Lf[i][i]
        for j in range(i):
            t = Lf[i][j] * Li[j][j]
            for k in range(j + 1, i):
                t = t + Lf[i][k] * Li[k][j]
            Li[i][j] = -t * Li[i][i]
    norm_a = norm_i = None
    for j in range(m):  # 1-norms (max column sums) of A0 and A0⁻¹ (symmetric)
        ca = sum(jnp.abs(A0f[i][j]) for i in range(m))
        ci = 0.0
        for i in range(m):
            e = 0.0
            for k in range(max(i, j), m):
                e = e + Li[k][i] * Li[k][j]
            ci = ci + jnp.abs(e)
        norm_a = ca if norm_a is None else jnp.maximum(norm_a, ca)
        norm_i = ci if norm_i is None else jnp.maximum(norm_i, ci)
    rcond = jnp.where(fact_ok, 1.0 / (norm_a * norm_i), 0.0)
    ok = fact_ok & (rcond > rcond_min)
    Lt = tuple(jnp.where(ok, v, e) for v, e in zip(L0, eye))
    Ast = tuple(jnp.where(ok, v, e) for v, e in zip(As, eye))
    sd = [jnp.where(ok, v, 1.0) for v in sd]

    def solve(b):  # A⁻¹ b via the scaled factor: A = D⁻¹ As D⁻¹, D = diag(sd)
        z = _solve(Lt, Ast, [_mul(sd[a], b[a]) for a in range(m)])
        return [sd[a] * z[a] for a in range(m)]

    def comb(g):  # Σ_a P_a g_a  [K, *B]
        out = 0.0
        for a in range(m):
            out = _add(out, _mul(P[a], g[a]))
        return out

    gamma = solve([1.0] + [0.0] * (m - 1))  # (3.18), p(0) = e_0
    Pg = comb(gamma)  # [K, *B]
    phi = w * Pg  # (3.17)
    dphi = d2phi = None
    if derivatives >= 1:
        dwPg = [dw[k] * Pg for k in range(dim)]
        # (3.20): A γ_,k = p_,k − A_,k γ with A_,k γ = Σ_I p dw_k Pg (all k in one pass)
        Akg = _ksums([jnp.broadcast_to(_mul(p, dwPg[k]), shape)
                      for k in range(dim) for p in P])
        gk = [solve([_sub(float(dp0[a, k]), Akg[k * m + a]) for a in range(m)])
              for k in range(dim)]
        Pgk = [comb(g) for g in gk]
        dphi = [w * Pgk[k] + dwPg[k] for k in range(dim)]  # (3.21)
    if derivatives >= 2:
        d2phi = [[None] * dim for _ in range(dim)]
        kl = [(k, l) for k in range(dim) for l in range(k, dim)]
        # A γ_,kl = p_,kl − A_,k γ_,l − A_,l γ_,k − A_,kl γ
        cs = [dw[k] * Pgk[l] + dw[l] * Pgk[k] + d2w[k][l] * Pg for k, l in kl]
        T = _ksums([jnp.broadcast_to(_mul(p, c), shape) for c in cs for p in P])
        for q, (k, l) in enumerate(kl):
            Pgkl = comb(solve([_sub(float(d2p0[a, k, l]), T[q * m + a]) for a in range(m)]))
            d2phi[k][l] = d2phi[l][k] = w * Pgkl + cs[q]

    phi = jnp.where(ok, phi, 0.0)
    outs = [phi]
    if dphi is not None:
        dphi = [jnp.where(ok, v, 0.0) for v in dphi]
        outs += dphi
    if d2phi is not None:
        d2phi = [[jnp.where(ok, v, 0.0) for v in row] for row in d2phi]
        outs += [d2phi[k][l] for k in range(dim) for l in range(k, dim)]
    # a sum of values is finite iff every value is (barring overflow of the sum)
    finite = jnp.isfinite(jnp.sum(jax.lax.stop_gradient(sum(outs)), axis=0))
    status = (jnp.where(ok, 0, int(Status.SINGULAR_MOMENT))
              | jnp.where(finite, 0, int(Status.NAN))).astype(jnp.int32)
    return phi, dphi, d2phi, status, rcond, n_support


def _to_soa(points, nodes, support, nbr_idx):
    """Component-split, slot-major inputs: x dim × [n], xI dim × [K, n], dI, valid [K, n]."""
    N, dim = nodes.shape
    idx_t = nbr_idx.astype(jnp.int32).T  # [K, n]
    valid = idx_t < N
    safe = jnp.where(valid, idx_t, 0)
    support = jnp.broadcast_to(support, (N,))
    x = tuple(points[:, k] for k in range(dim))
    xI = tuple(nodes[:, k][safe] for k in range(dim))
    return x, xI, support[safe], valid


def _from_soa(phi, dphi, d2phi):
    """Slot-major, component-split results -> phi [n, K], dphi [n, K, dim],
    d2phi [n, K, dim, dim]."""
    phi = phi.T
    if dphi is not None:
        dphi = jnp.stack(dphi, -1).transpose(1, 0, 2)
    if d2phi is not None:
        d2phi = jnp.stack([jnp.stack(row, -1) for row in d2phi], -2).transpose(1, 0, 2, 3)
    return phi, dphi, d2phi


def make_shape_functions(basis: str = "quadratic", weight="cubic_spline", derivatives: int = 1,
                         distance_fn: Callable | None = None, rcond_min: float = 1e-12,
                         dim: int = 2, batch_size: int | None = None) -> Callable:
    """Factory: a jit-compiled ``f(points, nodes, support, nbr_idx, aux=None) -> ShapeData``.

    Static structure (closed over): basis ∈ {linear, quadratic, cubic} (3.4a–c), weight (name or
    :class:`mfjax.kernels.weights.MLSWeight`), derivatives ∈ {0, 1, 2}, the optional
    distance hook ``distance_fn(x [dim], x_I [dim], aux) -> r`` (a jax-traceable scalar; return
    ``jnp.inf`` or any r ≥ d_I to block node I), ``rcond_min`` (points whose scaled moment
    matrix has a smaller reciprocal condition number are flagged), dim ∈ {1, 2}, and
    ``batch_size``: an int evaluates the points in batches of that many (``lax.map``), which
    bounds the memory of the intermediates (≈ batch·K·m floats); None picks equal batches
    of at most 128 points when there are more than 256 points (cache-sized), else one batch.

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
    batch = functools.partial(_shape_soa, expo=expo, weight=w, derivatives=derivatives,
                              distance_fn=distance_fn, rcond_min=float(rcond_min))

    @jax.jit
    def f(points, nodes, support, nbr_idx, aux=None):
        if points.ndim != 2 or points.shape[1] != dim or nodes.ndim != 2 or nodes.shape[1] != dim:
            raise ConfigError("points/nodes shape", (points.shape, nodes.shape),
                              f"[n, {dim}] and [N, {dim}]")
        if nbr_idx.ndim != 2 or nbr_idx.shape[0] != points.shape[0]:
            raise ConfigError("nbr_idx shape", nbr_idx.shape, f"[{points.shape[0]}, K]")
        n = points.shape[0]
        bs = batch_size
        if bs is None and n > 2 * _AUTO_BATCH:  # equal batches of at most _AUTO_BATCH
            bs = -(-n // -(-n // _AUTO_BATCH))
        if bs is None or bs >= n:
            x, xI, dI, valid = _to_soa(points, nodes, support, nbr_idx)
            phi, dphi, d2phi, status, rcond, ns = batch(x, xI, dI, valid, aux)
        else:
            nb = -(-n // bs)
            pad = nb * bs - n  # padding points repeat point 0 (dropped below)
            pts = jnp.concatenate([points, jnp.broadcast_to(points[:1], (pad, dim))], 0)
            idx = jnp.concatenate([nbr_idx, jnp.broadcast_to(nbr_idx[:1],
                                                             (pad, nbr_idx.shape[1]))], 0)

            def one(a):
                p, i = a
                soa = _to_soa(p, nodes, support, i)
                ph, dph, d2ph, st, rc, ns_ = batch(*soa, aux)
                return _from_soa(ph, dph, d2ph) + (st, rc, ns_)

            out = jax.lax.map(one, (pts.reshape(nb, bs, dim), idx.reshape(nb, bs, -1)))
            out = jax.tree_util.tree_map(lambda a: a.reshape((nb * bs,) + a.shape[2:])[:n], out)
            phi, dphi, d2phi, status, rcond, ns = out
            return ShapeData(nbr_idx, phi, dphi, d2phi, status, rcond, ns)
        phi, dphi, d2phi = _from_soa(phi, dphi, d2phi)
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
