"""Polynomial MLS bases (seed eq. 3.4a–c) as monomial exponent tables.

:mod:`mfjax.mls.shape` evaluates the basis in coordinates shifted to the evaluation point,
ξ = y − x̄ (conditioning: Liu 2003 §5.3, Belytschko et al. 1996), and Jacobi-scales the moment
matrix, which makes it O(1) whatever the units (a further scaling of ξ by a length would
leave the scaled matrix unchanged). The MLS shape functions are invariant under this affine
change of basis (it is an invertible linear map of the same polynomial space), so Φ and its
derivatives are unchanged.

Ordering (2-D, as the seed): linear [1 x y] (3.4a), quadratic [1 x y x² y² xy] (3.4b),
cubic [1 x y x² y² xy x³ y³ x²y xy²] (3.4c); 1-D: [1 x], [1 x x²], [1 x x² x³].
"""
from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..errors import require

BASIS_ORDER = {"linear": 1, "quadratic": 2, "cubic": 3}

_EXPONENTS = {
    1: {1: [(0,), (1,)], 2: [(0,), (1,), (2,)], 3: [(0,), (1,), (2,), (3,)]},
    2: {1: [(0, 0), (1, 0), (0, 1)],
        2: [(0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1)],
        3: [(0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1), (3, 0), (0, 3), (2, 1), (1, 2)]},
}


def basis_order(basis: str) -> int:
    require(basis in BASIS_ORDER, "basis", basis, f"one of {sorted(BASIS_ORDER)}")
    return BASIS_ORDER[basis]


def exponents(basis: str, dim: int) -> np.ndarray:
    """Monomial exponents [m, dim] (int) of ``basis`` in ``dim`` dimensions."""
    order = basis_order(basis)
    require(dim in _EXPONENTS, "dim", dim, "1 or 2")
    return np.asarray(_EXPONENTS[dim][order], dtype=int)


def n_terms(basis: str, dim: int) -> int:
    """m, the number of basis terms (3, 6, 10 in 2-D)."""
    return len(exponents(basis, dim))


def basis_values(xi, expo: np.ndarray):
    """p(ξ) [..., m] for ξ [..., dim] and static exponents [m, dim]."""
    return jnp.stack([_monomial(xi, e) for e in np.asarray(expo)], axis=-1)


def _monomial(xi, e):
    """Π_k ξ_k^e_k with static Python-int exponents (``integer_pow``: exact, AD-safe at 0)."""
    out = None
    for k, ek in enumerate(e):
        if ek:
            f = xi[..., k] ** int(ek)
            out = f if out is None else out * f
    return jnp.ones(xi.shape[:-1], dtype=xi.dtype) if out is None else out


def basis_gradient(xi, expo: np.ndarray):
    """∂p/∂ξ [..., m, dim]."""
    expo = np.asarray(expo)
    cols = []
    for k in range(expo.shape[1]):
        col = []
        for e in expo:
            if e[k] == 0:
                col.append(jnp.zeros(xi.shape[:-1], dtype=xi.dtype))
            else:
                de = e.copy()
                de[k] -= 1
                col.append(float(e[k]) * _monomial(xi, de))
        cols.append(jnp.stack(col, axis=-1))
    return jnp.stack(cols, axis=-1)


def basis_hessian(xi, expo: np.ndarray):
    """∂²p/∂ξ∂ξ [..., m, dim, dim]."""
    expo = np.asarray(expo)
    dim = expo.shape[1]
    rows = []
    for k in range(dim):
        cols = []
        for l in range(dim):
            col = []
            for e in expo:
                de = e.copy()
                c = float(de[k])
                de[k] -= 1
                c *= float(de[l]) if de[k] >= 0 else 0.0
                de[l] -= 1
                if c == 0.0 or np.any(de < 0):
                    col.append(jnp.zeros(xi.shape[:-1], dtype=xi.dtype))
                else:
                    col.append(c * _monomial(xi, de))
            cols.append(jnp.stack(col, axis=-1))
        rows.append(jnp.stack(cols, axis=-1))
    return jnp.stack(rows, axis=-2)


def basis_at_origin(expo: np.ndarray):
    """(p(0) [m], ∂p/∂ξ(0) [m, dim], ∂²p/∂ξ∂ξ(0) [m, dim, dim]) as numpy constants.

    At the (shifted) evaluation point only the constant, linear and quadratic monomials are
    non-zero, so the right-hand sides of the γ-solve (3.18–3.20) are constants.
    """
    m, dim = expo.shape
    p0 = np.zeros(m)
    dp0 = np.zeros((m, dim))
    d2p0 = np.zeros((m, dim, dim))
    for a, e in enumerate(expo):
        tot = int(e.sum())
        if tot == 0:
            p0[a] = 1.0
        elif tot == 1:
            dp0[a, int(np.argmax(e))] = 1.0
        elif tot == 2:
            idx = [k for k in range(dim) for _ in range(e[k])]
            k, l = idx
            coef = float(math.prod(math.factorial(int(c)) for c in e))
            d2p0[a, k, l] = coef if k == l else 1.0
            d2p0[a, l, k] = d2p0[a, k, l]
    return p0, dp0, d2p0
