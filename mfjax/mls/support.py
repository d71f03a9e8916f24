"""Support radii of MLS nodes (seed eq. 3.22–3.23) and neighbour slices of evaluation points.

Host-side (numpy) helpers; their results are the static-shaped arrays that the jit-compiled
:func:`mfjax.mls.shape_functions` consumes.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import ConfigError, require
from .basis import basis_order

# default α of d_I = α c_I by basis (seed: 2 ≤ α ≤ 3; quadratic 2.5 as in the brief)
DEFAULT_ALPHA = {"linear": 2.0, "quadratic": 2.5, "cubic": 3.0}


def support_radii(nodes, alpha: float | None = None, basis: str = "quadratic",
                  k: int | None = None) -> np.ndarray:
    """Per-node support radius d_I = α · c_I [m], shape [N] (seed 3.22–3.23).

    c_I is the local nodal spacing, taken as the distance from node I to its k-th nearest
    other node (default k = 2·dim: on a regular grid of spacing h this is h in the interior
    and larger at edges and corners, where a larger support is needed anyway). The seed's
    global rule d = α · D/(n^(1/dim) − 1) (3.22–3.23) is :func:`uniform_support_radius`.

    nodes [N, dim]; alpha: dimensionless, 1 ≤ α ≤ 4 (seed recommends 2–3; default by basis
    2.0 / 2.5 / 3.0 for linear / quadratic / cubic).
    """
    x = np.asarray(nodes, dtype=float)
    require(x.ndim == 2 and x.shape[1] in (1, 2), "nodes.shape", x.shape, "[N, dim], dim in {1, 2}")
    basis_order(basis)
    alpha = DEFAULT_ALPHA[basis] if alpha is None else float(alpha)
    require(1.0 <= alpha <= 4.0, "alpha", alpha, "1 <= alpha <= 4 (seed: 2-3)")
    dim = x.shape[1]
    k = 2 * dim if k is None else int(k)
    require(1 <= k < x.shape[0], "k", k, f"1 <= k < number of nodes ({x.shape[0]})")
    dist, _ = cKDTree(x).query(x, k=k + 1)  # column 0 is the node itself
    c = dist[:, k]
    require(bool(np.all(c > 0)), "nodes", "coincident nodes", "distinct node positions")
    return alpha * c


def uniform_support_radius(extent: float, n_nodes: int, dim: int, alpha: float = 2.5) -> float:
    """Seed eq. 3.22/3.23 (after Liu 2003): d = α · D^(1/dim) / (n^(1/dim) − 1) [m].

    extent: length (1-D) or area (2-D) of the domain; n_nodes: number of nodes.
    (The OCR of 3.22 lost the roots; 3.23 gives the 2-D form √A/(√n − 1).)
    """
    require(dim in (1, 2), "dim", dim, "1 or 2")
    require(extent > 0, "extent", extent, "> 0")
    require(n_nodes >= 2, "n_nodes", n_nodes, ">= 2")
    require(1.0 <= alpha <= 4.0, "alpha", alpha, "1 <= alpha <= 4 (seed: 2-3)")
    return alpha * extent ** (1.0 / dim) / (n_nodes ** (1.0 / dim) - 1.0)


def support_neighbors(points, nodes, support, max_neighbors: int | None = None) -> np.ndarray:
    """Indices of the nodes whose support covers each point: |x − x_I| < d_I.

    Returns idx [n, K] int32, ascending, padded with the sentinel N = len(nodes).
    K = the largest count (or ``max_neighbors``; a :class:`ConfigError` if that is too small).
    Host-side (kd-tree); inside jit use ``mfjax.neighbors.query`` with cutoff ≥ max(support)
    instead — :func:`shape_functions` masks by r < d_I itself, so a superset is fine.
    """
    p = np.asarray(points, dtype=float).reshape(-1, np.shape(nodes)[-1])
    x = np.asarray(nodes, dtype=float)
    d = np.broadcast_to(np.asarray(support, dtype=float), (x.shape[0],))
    N = x.shape[0]
    tree = cKDTree(x)
    dmax = float(d.max())
    # vectorised: the k nearest within the largest radius (k = the largest candidate
    # count; missing neighbours come back as index N, the sentinel), then the per-node test
    cnt = tree.query_ball_point(p, r=dmax, return_length=True) if len(p) else np.zeros(0, int)
    kq = max(int(np.max(cnt, initial=0)), 1)
    _, j = tree.query(p, k=kq, distance_upper_bound=dmax * (1.0 + 1e-12))
    j = np.asarray(j, dtype=np.int64).reshape(len(p), kq)
    js = np.minimum(j, N - 1)
    r = np.linalg.norm(x[js] - p[:, None, :], axis=-1)
    j = np.sort(np.where((j < N) & (r < d[js]), j, N), axis=1)
    need = int(np.max(np.sum(j < N, axis=1), initial=0))
    K = max(need, 1) if max_neighbors is None else int(max_neighbors)
    if K < need:
        raise ConfigError("max_neighbors", K, f">= {need} (largest support count)")
    idx = np.full((p.shape[0], K), N, dtype=np.int32)
    k = min(K, kq)
    idx[:, :k] = j[:, :k]
    return idx


__all__ = ["DEFAULT_ALPHA", "support_radii", "uniform_support_radius", "support_neighbors"]
