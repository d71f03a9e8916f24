"""Node insertion where the moment matrix is singular (seed §3.1.2, host side).

The seed checks A (3.8) for invertibility before the analysis and, optionally, inserts nodes
"in the neighbourhood" of the offending location, based on "a simple determination of the
maximal local node spacing" (a Voronoi-optimal placement is mentioned and not used). Here:

for every failing point p, the local spacing h_p is estimated as the median of d_J/α over the
2·dim nodes nearest to p; a tensor lattice of (order + 1)^dim nodes with half-width h_p/2
centred on p is proposed (order = basis order: 2×2, 3×3 or 4×4 in 2-D). A full tensor lattice
of order+1 points per axis is unisolvent for the complete polynomial basis of that order, and
each new node gets the support α·h_p > √dim · h_p/2 (α ≥ 1.5 suffices), so the new nodes
alone make A(p) invertible. Proposed nodes closer than ``min_gap``·h_p to an existing or
already accepted node are dropped (near-duplicate nodes would make the global EFG system
nearly singular). Because of that dropping, one round is not guaranteed to repair every point:
:func:`repair_singular` repeats check → insert until no point fails.
"""
from __future__ import annotations

import itertools

import numpy as np

from ..errors import require
from .basis import basis_order
from .support import DEFAULT_ALPHA, nearest_k, support_neighbors


def insert_nodes(nodes, support, points, status, basis: str = "quadratic",
                 alpha: float | None = None, min_gap: float = 0.25):
    """Augmented node set with lattices of new nodes around failing points.

    nodes [N, dim], support [N] (d_I), points [n, dim], status [n] (``ShapeData.status``;
    non-zero = failing). Returns (nodes [N', dim], support [N'], n_added); the original nodes
    keep their order and come first, so existing indices stay valid.
    """
    x = np.asarray(nodes, dtype=float)
    d = np.broadcast_to(np.asarray(support, dtype=float), (x.shape[0],)).copy()
    p = np.asarray(points, dtype=float)
    st = np.asarray(status)
    order = basis_order(basis)
    alpha = DEFAULT_ALPHA[basis] if alpha is None else float(alpha)
    require(1.5 <= alpha <= 4.0, "alpha", alpha, "1.5 <= alpha <= 4 (new nodes must cover p)")
    require(0.0 <= min_gap < 0.5, "min_gap", min_gap, "0 <= min_gap < 0.5")
    dim = x.shape[1]
    bad = p[st != 0]
    if bad.size == 0:
        return x, d, 0
    k = min(2 * dim, x.shape[0])
    _, near = nearest_k(bad, x, k)
    h = np.median(d[near] / alpha, axis=1)
    unit = np.linspace(-0.5, 0.5, order + 1)
    offsets = np.array(list(itertools.product(unit, repeat=dim)))
    # nearest existing node of every candidate position, in one grid search
    cands = (bad[:, None, :] + h[:, None, None] * offsets[None]).reshape(-1, dim)
    gap = nearest_k(cands, x, 1)[0][:, 0].reshape(len(bad), len(offsets))
    accepted, acc_d = [], []
    for pt, hp, gp in zip(bad, h, gap):
        for cand, g in zip(pt + hp * offsets, gp):
            if g < min_gap * hp:
                continue
            if accepted and np.min(np.linalg.norm(np.asarray(accepted) - cand, axis=1)) \
                    < min_gap * hp:
                continue
            accepted.append(cand)
            acc_d.append(alpha * hp)
    if not accepted:
        return x, d, 0
    return np.vstack([x, np.asarray(accepted)]), np.concatenate([d, acc_d]), len(accepted)


def repair_singular(points, nodes, support, basis: str = "quadratic", weight="cubic_spline",
                    alpha: float | None = None, derivatives: int = 1, max_rounds: int = 3,
                    rcond_min: float = 1e-12, max_neighbors: int | None = None):
    """Check → insert → re-check until no point fails (at most ``max_rounds`` insertions).

    ``max_neighbors`` fixes the neighbour capacity K of every round (one compilation).

    Returns (nodes, support, ShapeData, nbr_idx) of the last evaluation; run
    :func:`mfjax.mls.check_shape_data` on the result if failure must be fatal.
    """
    from .shape import shape_functions  # local: shape imports nothing from here

    require(max_rounds >= 0, "max_rounds", max_rounds, ">= 0")
    x = np.asarray(nodes, dtype=float)
    d = np.broadcast_to(np.asarray(support, dtype=float), (x.shape[0],)).copy()
    for rnd in range(max_rounds + 1):
        idx = support_neighbors(points, x, d, max_neighbors=max_neighbors)
        sd = shape_functions(points, x, d, idx, basis=basis, weight=weight,
                             derivatives=derivatives, rcond_min=rcond_min)
        status = np.asarray(sd.status)
        if not status.any() or rnd == max_rounds:
            return x, d, sd, idx
        x, d, n_added = insert_nodes(x, d, points, status, basis=basis, alpha=alpha)
        if n_added == 0:
            return x, d, sd, idx
    return x, d, sd, idx  # pragma: no cover - loop always returns
