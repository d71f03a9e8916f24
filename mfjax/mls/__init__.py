"""Moving-least-squares shape functions (seed ch. 3.1–3.3) for EFG and fracture.

Public API (all arrays float64; SI units; shapes in brackets)
-------------------------------------------------------------

Shape functions (``shape.py``; γ-solve, seed eq. 3.13, 3.17–3.21)::

    shape_functions(points [n, dim], nodes [N, dim], support [N], nbr_idx [n, K],
                    basis="quadratic", weight="cubic_spline", derivatives=1,
                    distance_fn=None, distance_aux=None, rcond_min=1e-12,
                    batch_size=None) -> ShapeData

    make_shape_functions(basis, weight, derivatives, distance_fn, rcond_min, dim,
                         batch_size=None)
        -> jitted f(points, nodes, support, nbr_idx, aux=None) -> ShapeData

    interpolate(shape_data, values [N, ...]) -> (u [n, ...], du [n, dim, ...] | None,
                                                 d2u [n, dim, dim, ...] | None)   (3.14)

    ShapeData(idx [n, K] int32        node index per slot; sentinel N = len(nodes) = empty,
              phi [n, K]              Φ_I(x); 0 in empty/unsupported slots and failed points,
              dphi [n, K, dim]        ∂Φ_I/∂x_k (None if derivatives = 0),
              d2phi [n, K, dim, dim]  ∂²Φ_I/∂x_k∂x_l (None unless derivatives = 2),
              status [n] int32        mfjax.errors.Status bits: SINGULAR_MOMENT, NAN; 0 = OK,
              rcond [n]               reciprocal condition number of the Jacobi-scaled A,
              n_support [n] int32     nodes with positive weight at the point)

  - ``basis``: "linear" [1 x y], "quadratic" (6 terms), "cubic" (10) (3.4a–c); dim 1 or 2.
  - ``weight``: a name in ``mfjax.kernels.MLS_WEIGHTS`` ("cubic_spline" (3.29),
    "quartic_spline", "student_t" (6.81), "truncated_gaussian") or an instance with
    parameters, e.g. ``mfjax.kernels.weights.StudentT(beta=3.0)``.
  - ``nbr_idx``: any superset of the supporting nodes, padded with N — e.g.
    ``support_neighbors`` below (host) or ``mfjax.neighbors.query(spec, sources=nodes,
    queries=points).idx`` with cutoff ≥ max(support). Slots are masked by r < d_I.
  - Scatter into global arrays with ``idx`` (drop sentinel slots: phi is 0 there).
  - Differentiable (jax.grad / jvp) w.r.t. points, nodes, support and distance_aux;
    the compiled function is cached per static configuration.
  - ``distance_fn(x [dim], x_I [dim], aux) -> r`` (scalar, jax-traceable) replaces
    |x − x_I| (fracture: visibility → return ``jnp.inf`` when the segment x–x_I crosses a
    crack; diffraction (6.79); transparency (6.80)). dw/dx then goes through the hook by
    forward-mode autodiff, so Φ_,x is consistent with the modified distance.
    The hook must be hashable (a module-level function or a frozen dataclass with
    ``__call__``); crack geometry goes in ``distance_aux`` (traced, no recompilation).
    At a point that coincides with a node the hook is taken as Euclidean for the second
    derivative of that node's weight (a node cannot be hidden from itself).
  - ``rcond`` is the exact reciprocal 1-norm condition number of the Jacobi-scaled A; a point
    fails (status SINGULAR_MOMENT, Φ = 0 there, gradients stay finite) if fewer than m nodes
    support it, a Cholesky pivot is ≤ 1e-13, or rcond ≤ rcond_min. Check on the host with
    ``check_shape_data`` before using the results.
  - Memory ≈ n·K·m (values) to n·K·m·dim² (second derivatives) floats; ``batch_size``
    evaluates the points in batches (``lax.map``) to bound it.

Host checks and repair::

    check_shape_data(shape_data, points, max_report=5) -> None
        raises mfjax.errors.SimulationError naming the first failing point's index,
        coordinates, n_support and rcond (and up to max_report others).
    insert_nodes(nodes [N, dim], support [N], points [n, dim], status [n],
                 basis="quadratic", alpha=None, min_gap=0.25)
        -> (nodes [N', dim], support [N'], n_added)
        seed §3.1.2: adds a small (order+1)^dim lattice of nodes (half-width h_p/2, h_p the
        local spacing) around each failing point; originals keep their indices (see
        refine.py).
    repair_singular(points, nodes, support, basis="quadratic", weight="cubic_spline",
                    alpha=None, derivatives=1, max_rounds=3, rcond_min=1e-12,
                    max_neighbors=None) -> (nodes, support, ShapeData, nbr_idx)
        check → insert → re-check until no point fails (host loop).

Support radii and neighbour slices (``support.py``; seed 3.22–3.23)::

    support_radii(nodes [N, dim], alpha=None, basis="quadratic", k=None) -> d [N]
        d_I = α · (distance to the k-th nearest node, default k = 2·dim);
        α default 2.0 / 2.5 / 3.0 for linear / quadratic / cubic, 1 ≤ α ≤ 4.
    uniform_support_radius(extent, n_nodes, dim, alpha=2.5) -> float   (3.22–3.23)
    support_neighbors(points [n, dim], nodes [N, dim], support [N], max_neighbors=None,
                      group=1)
        -> nbr_idx [n, K] int32, sentinel N (host; exact r < d_I lists, ascending).
    block_supports(points, nodes, support, group) -> (idx [n, Ke], idx_group [ng, Kc])
        host: one grid query per group of consecutive points (a Gauss cell) and
        vectorised per-point masks; the group unions are the assembly's shared slices.
    grid_neighbors(points, nodes, cutoff, spec=None, capacity_factor=1.5)
        -> (idx [n, W] sentinel N, count [n], spec)
        host: the nodes with r < cutoff of each point on the mfjax.neighbors cell grid
        (its numpy twin grid.host_query: no compilation per node set); re-allocates the
        grid when a capacity overflows or a point leaves its box, never truncates.
    nearest_k(points, nodes, k) -> (dist [n, k] ascending, idx [n, k])
        host: the k nearest nodes on the same grid (radius doubled for rows short of k).
    Every search of the package runs on that grid (no kd-tree path).
    allocate_supports(nodes, support, points=None, capacity_factor=1.5, lo=None, hi=None,
                      active=None) -> mfjax.neighbors.GridSpec   (host; cutoff = max d_I)
    support_query(spec, points, nodes [N_cap, dim], support [N_cap], active=None)
        -> SupportList(idx [n, K] ascending sentinel N_cap, count [n], overflow [])
        jit, on the fixed-capacity grid: rebuild lists inside compiled code; ``active``
        masks padding nodes of a node array with spare capacity (tip nodes added later
        keep every shape); ``overflow`` = a capacity exceeded, a point or active node
        outside the box, or an active radius above the cutoff (lists then incomplete).
    support_lists(points, nodes, support, active=None, spec=None, ...) -> (idx, spec)
        host driver of support_query: on overflow grows / re-allocates the spec and
        re-runs (never truncates).

Bases (``basis.py``): ``exponents(basis, dim) -> [m, dim]``, ``n_terms(basis, dim)``,
``basis_values(xi, expo)`` [..., m], ``basis_gradient(xi, expo)`` [..., m, dim],
``basis_hessian(xi, expo)`` [..., m, dim, dim].

Performance: ``benchmarks/bench_mls.py`` → ``docs/validation/bench_mls.md``.
"""
from .basis import (BASIS_ORDER, basis_gradient, basis_hessian, basis_values, exponents,
                    n_terms)
from .refine import insert_nodes, repair_singular
from .shape import (ShapeData, check_shape_data, interpolate, make_shape_functions,
                    shape_functions)
from .support import DEFAULT_ALPHA, support_neighbors, support_radii, uniform_support_radius

__all__ = ["ShapeData", "shape_functions", "make_shape_functions", "check_shape_data",
           "interpolate", "basis_hessian",
           "insert_nodes", "repair_singular", "support_radii", "uniform_support_radius",
           "support_neighbors", "DEFAULT_ALPHA", "BASIS_ORDER", "exponents", "n_terms",
           "basis_values", "basis_gradient"]
