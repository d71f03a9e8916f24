"""High-level EFG elastostatics: a static problem description and a traced solve.

``build_problem(...)`` (host, once) turns nodes, quadrature, loads and supports into an
:class:`ElasticProblem`: neighbour slices, the node-pair structure, the static CSR pattern
of the (saddle) system and the compiled pieces. ``solve_static(problem, params)`` is a pure,
jit-able, differentiable function of the traced :class:`ElasticParams` (E, ν, load scale,
density, gravity, horizontal acceleration, penalty), of the optional load samples and of
the node positions.

System (3.35): [[K, G], [Gᵀ, 0]] [u; λ] = [f; q] with K (3.36), f (3.39), G (3.42), q (3.40);
with ``method="penalty"`` the constraint blocks are replaced by penalty terms (§2.3.2).
The unknowns u are the nodal *parameters* û_I of the MLS approximation u^h = Σ Φ_I û_I
(3.15), not nodal displacements: use :mod:`mfjax.efg.post` to evaluate fields.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, Status
from ..mls.basis import BASIS_ORDER
from ..mls.shape import make_shape_functions
from ..mls.support import support_neighbors, support_radii
from .assembly import (block_union, body_force_vector, chunk_blocks, make_shape_pass, pad_rows,
                       slot_positions,
                       make_domain_stiffness, pair_dof_coo, pair_structure, vci_correction)
from .geometry import as_polygon, points_in_polygon
from .bcs import Dirichlet, PointSupport, Pressure, Traction, directions, interpolation_matrix
from .material import PLANES, check_material, elasticity_matrix
from .nodes import NodeSet
from .quadrature import BoundaryQuad, QuadPoints, boundary_quadrature
from .sparse import coo_pattern, make_sparse_solver


class ElasticParams(NamedTuple):
    """Traced physical parameters of a static solve (a pytree; every leaf may be traced).

    E: Young's modulus [Pa]; nu: Poisson's ratio [-]; load_scale: factor on all tractions
    and pressures [-]; rho: density [kg/m³] (body force only if the problem has one);
    g: gravitational acceleration [m/s²], acting in −y; a_h: horizontal (pseudo-static
    earthquake) ground acceleration [m/s²] in +x, whose d'Alembert body force is −ρ a_h in
    x; penalty: dimensionless penalty factor (method "penalty": α = penalty·E/h). Default
    1e3 from a sweep 1e2..1e8 on the Timoshenko beam (quadratic basis, 297 and 1105
    nodes; docs/validation/bench_efg.md): the energy error grows with the penalty (1e7:
    9.4× / 14.7× the Lagrange error — the over-constrained boundary locks) while the
    boundary values are enforced less at 1e2; at 1e3 the energy error is 1.13× / 1.05×
    the Lagrange one and probe displacements agree with it to 8e-5 (relative).
    """

    E: float = 3.0e7
    nu: float = 0.3
    load_scale: float = 1.0
    rho: float = 0.0
    g: float = 9.81
    a_h: float = 0.0
    penalty: float = 1.0e3


def gravity_body_force(x, params: ElasticParams):
    """b = ρ (−a_h, −g) [N/m³] (self-weight plus pseudo-static horizontal inertia)."""
    return params.rho * jnp.stack([-params.a_h + 0.0 * x[0], -params.g + 0.0 * x[1]])


class _Boundary(NamedTuple):
    """Static data of one boundary quadrature set (points, neighbour slices, extras)."""

    quad: BoundaryQuad
    idx: np.ndarray  # [nq, K]
    spec: object
    dirs: Optional[np.ndarray] = None  # [nq, nc, 2] constraint directions
    lam_offset: int = 0  # first multiplier unknown (Lagrange)
    n_vertices: int = 0  # multiplier nodes per direction
    hat: Optional[np.ndarray] = None  # [nq, 2] multiplier node index of N_0 = 1−ξ, N_1 = ξ
    interp: Optional[np.ndarray] = None  # [nq, ns] sample interpolation
    h: float = 1.0  # node spacing along the boundary (penalty scaling)
    pairs: Optional[object] = None  # PairStructure of penalty contributions
    coo_sel: Optional[np.ndarray] = None  # valid flat entries of the G block
    offset: int = 0  # first row in the problem's combined boundary point array


@dataclass(frozen=True, eq=False)
class ElasticProblem:
    """Static EFG elastostatics problem (built by :func:`build_problem`; hash = identity).

    nodes ``[N, 2]`` reference node positions [m]; support ``[N]`` MLS radii d_I [m];
    quad: domain :class:`QuadPoints`; n_lambda: number of Lagrange multipliers;
    basis/weight/plane/method: static choices. Other fields are internal.
    """

    nodes: np.ndarray
    support: np.ndarray
    quad: QuadPoints
    basis: str
    weight: object
    plane: str
    method: str
    n_lambda: int
    body_force: Optional[Callable]
    shape_fn: Callable = field(repr=False)
    tractions: tuple = field(repr=False)
    constraints: tuple = field(repr=False)
    points: tuple = field(repr=False)
    pattern: object = field(repr=False)
    pairs: object = field(repr=False)
    chunks: object = field(repr=False)
    shapes: Callable = field(repr=False)
    stiffness: Callable = field(repr=False)
    solver: Callable = field(repr=False)
    sample_names: tuple = ()
    bnd_x: Optional[np.ndarray] = field(default=None, repr=False)  # all boundary points
    bnd_idx: Optional[np.ndarray] = field(default=None, repr=False)  # their slices (padded)
    integration: str = "gauss"
    free: tuple = field(default=(), repr=False)  # traction-free boundary sets (VCI)

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_dof(self) -> int:
        return 2 * self.n_nodes + self.n_lambda


class StaticSolution(NamedTuple):
    """u ``[N, 2]`` nodal parameters û [m]; lam ``[n_lambda]`` multipliers [N/m];
    status int32 :class:`~mfjax.errors.Status` (MLS and linear-solve flags OR-ed)."""

    u: jax.Array
    lam: jax.Array
    status: jax.Array


def _spacing_near(nodes, spacing, pts):
    from scipy.spatial import cKDTree
    _, j = cKDTree(nodes).query(pts, k=1)
    return float(np.median(spacing[j]))


def build_problem(nodes, quad: QuadPoints, tractions: Sequence = (), essential: Sequence = (),
                  basis: str = "quadratic", weight="cubic_spline", alpha: float | None = None,
                  support=None, plane: str = "strain", method: str = "lagrange",
                  body_force: bool | Callable = False, chunk: int = 1024,
                  nbr_margin: float = 0.02, integration: str = "gauss", body=None,
                  block: int | None = None) -> ElasticProblem:
    """Build the static structure of an EFG elastostatics problem (host side).

    Args:
      nodes: :class:`~mfjax.efg.nodes.NodeSet` or positions ``[N, 2]`` [m].
      quad: domain :class:`~mfjax.efg.quadrature.QuadPoints`.
      tractions: :class:`~mfjax.efg.bcs.Traction` / :class:`~mfjax.efg.bcs.Pressure` loads.
      essential: :class:`~mfjax.efg.bcs.Dirichlet` / :class:`~mfjax.efg.bcs.PointSupport`.
      basis: "linear" | "quadratic" | "cubic" (3.4a–c).
      weight: MLS weight name or object (default cubic spline 3.29).
      alpha: support scale, d_I = α c_I (3.22–3.23; default by basis, see
        :func:`mfjax.mls.support.support_radii`); ignored if ``support`` is given.
      support: explicit radii ``[N]`` [m].
      plane: "strain" | "stress".
      method: "lagrange" (3.35) | "penalty".
      body_force: False, True (ρ(−a_h, −g), :func:`gravity_body_force`) or a callable
        ``fn(x [2], params) -> [2]`` [N/m³].
      chunk: quadrature points per assembly chunk (memory ∝ chunk · K²).
      block: consecutive quadrature points (generated cell by cell) that share one
        neighbour slice — their contributions are summed (one GEMM) before the scatter into
        K, which cuts the scatter volume by about ``block``·(K/Kc)². Default: the points of
        one cell (``quad.group``, order² for :func:`domain_quadrature`), else 16. A block
        that straddles cells has a larger union slice Kc: measured on the Timoshenko beam
        (1105 nodes, 6×6 Gauss) Kc = 52 with blocks of 16 against 41 with blocks of 36.
      nbr_margin: neighbour slices are built for radii (1 + margin)·d_I so that node
        positions may move slightly (gradients w.r.t. nodes) without changing the static
        structure; the MLS masks slots with r ≥ d_I itself.
      integration: "gauss" (plain Gauss quadrature of 3.36) or "vci" (linear variationally
        consistent integration, Chen, Hillman & Rüter 2013: test-function gradients get a
        constant per-node correction so that the discrete divergence identity holds; passes
        the linear patch test to round-off with any quadrature, K becomes non-symmetric).
      body: the body polygon ``[m, 2]`` (required for "vci": its edges not covered by a
        Traction/Pressure/Dirichlet polyline are integrated as traction-free boundary).
    """
    if isinstance(nodes, NodeSet):
        spacing = np.asarray(nodes.spacing, float)
        x = np.asarray(nodes.x, float)
    else:
        x = np.asarray(nodes, float)
        spacing = None
    if x.ndim != 2 or x.shape[1] != 2 or len(x) < 3:
        raise ConfigError("nodes", f"shape {x.shape}", "[N >= 3, 2]")
    if basis not in BASIS_ORDER:
        raise ConfigError("basis", basis, f"one of {sorted(BASIS_ORDER)}")
    if plane not in PLANES:
        raise ConfigError("plane", plane, "'stress' or 'strain'")
    if method not in ("lagrange", "penalty"):
        raise ConfigError("method", method, "'lagrange' or 'penalty'")
    if not isinstance(quad, QuadPoints) or quad.n == 0:
        raise ConfigError("quad", type(quad).__name__, "non-empty QuadPoints")
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
        raise ConfigError("chunk", chunk, "integer >= 1")
    if integration not in ("gauss", "vci"):
        raise ConfigError("integration", integration, "'gauss' or 'vci'")
    if integration == "vci" and body is None:
        raise ConfigError("body", None, "the body polygon when integration = 'vci'")
    if block is None:
        block = int(quad.group) if 1 < int(quad.group) <= 256 else 16
    if not (isinstance(block, (int, np.integer)) and 1 <= block <= 256):
        raise ConfigError("block", block, "integer 1..256")
    if not 0.0 <= nbr_margin <= 0.5:
        raise ConfigError("nbr_margin", nbr_margin, "0 <= nbr_margin <= 0.5")
    for i, t in enumerate(tractions):
        if not isinstance(t, Traction):
            raise ConfigError(f"tractions[{i}]", type(t).__name__, "Traction or Pressure")
    for i, e in enumerate(essential):
        if not isinstance(e, (Dirichlet, PointSupport)):
            raise ConfigError(f"essential[{i}]", type(e).__name__, "Dirichlet or PointSupport")
    N = len(x)
    d = (support_radii(x, alpha, basis) if support is None
         else np.broadcast_to(np.asarray(support, float), (N,)).copy())
    if not np.all(d > 0):
        raise ConfigError("support", "non-positive radius", "> 0 [m]")
    if spacing is None:
        from scipy.spatial import cKDTree
        spacing = cKDTree(x).query(x, k=2)[0][:, 1]
    shape_fn = make_shape_functions(basis, weight, derivatives=1)

    def nbrs(p):
        return support_neighbors(p, x, d * (1.0 + nbr_margin))

    # ---- domain
    idx_q = nbrs(quad.x)
    if np.any(idx_q[:, 0] == N):
        bad = int(np.nonzero(idx_q[:, 0] == N)[0][0])
        raise ConfigError("support", f"quadrature point {quad.x[bad].tolist()} uncovered",
                          "every quadrature point inside some node's support (raise alpha)")
    idx_blk, bpad = block_union(idx_q, N, block)
    ps = pair_structure(idx_blk, N, x, d * (1.0 + nbr_margin))
    P = len(ps.pairs)
    pts = chunk_blocks(quad.x, quad.w, idx_blk, ps.pmap, block, bpad, N, P, chunk)
    stiffness = make_domain_stiffness(pts, P, ps.pairs if integration == "gauss" else None)
    rows, cols = [], []
    r, c = pair_dof_coo(ps.pairs)
    rows.append(r)
    cols.append(c)

    # ---- natural BCs
    trs = []
    names = []
    for t in tractions:
        bq = boundary_quadrature(t.polyline, t.ds, t.order)
        W = None
        if t.samples_at is not None:
            W = interpolation_matrix(t.polyline, t.samples_at, bq.x)
            if t.name in names:
                raise ConfigError("Traction.name", t.name, "unique names for sampled loads")
            names.append(t.name)
        trs.append(_Boundary(quad=bq, idx=nbrs(bq.x), spec=t, interp=W))

    # ---- essential BCs
    n_lam = 0
    cons, pnts = [], []
    for e in essential:
        if isinstance(e, PointSupport):
            p = np.asarray(e.point, float)[None]
            dirs = directions(e.components, np.zeros((1, 2)))
            bq = BoundaryQuad(x=p, w=np.ones(1), normal=np.zeros((1, 2)), piece=np.zeros(1, int),
                              xi=np.zeros(1), vertices=p, s=np.zeros(1))
            b = _Boundary(quad=bq, idx=nbrs(p), spec=e, dirs=dirs, lam_offset=2 * N + n_lam,
                          n_vertices=1, hat=np.zeros((1, 2), int))
            if method == "lagrange":
                n_lam += dirs.shape[1]
            pnts.append(b)
            continue
        h = _spacing_near(x, spacing, np.asarray(e.polyline, float))
        bq = boundary_quadrature(e.polyline, e.ds if e.ds is not None else h, e.order)
        verts = bq.vertices
        closed = np.allclose(verts[0], verts[-1])
        nv = len(verts) - 1 if closed else len(verts)
        hat = np.stack([bq.piece, bq.piece + 1], -1) % nv
        dirs = directions(e.components, bq.normal)
        b = _Boundary(quad=bq, idx=nbrs(bq.x), spec=e, dirs=dirs, lam_offset=2 * N + n_lam,
                      n_vertices=nv, hat=hat, h=h)
        if method == "lagrange":
            n_lam += dirs.shape[1] * nv
        cons.append(b)

    # static COO coordinates of the constraint blocks
    bnds = []
    for b in cons + pnts:
        if method == "lagrange":
            r, c, sel = _g_coo(b, N)
            rows += [r, c]
            cols += [c, r]
            b = b._replace(coo_sel=sel)
        else:
            pb = pair_structure(b.idx, N)
            r, c = pair_dof_coo(pb.pairs)
            rows.append(r)
            cols.append(c)
            b = b._replace(pairs=pb)
        bnds.append(b)
    cons, pnts = list(bnds[:len(cons)]), list(bnds[len(cons):])
    free = []
    if integration == "vci":
        poly = as_polygon(body, "body")
        covered = [np.asarray(t.polyline, float) for t in tractions] + \
            [np.asarray(e.polyline, float) for e in essential if isinstance(e, Dirichlet)]
        hb = float(np.median(spacing))
        for seg in free_boundary(poly, covered):
            bq = boundary_quadrature(seg, hb, 4)
            free.append(_Boundary(quad=bq, idx=nbrs(bq.x), spec=None))
        _orient_normals(poly, trs + cons + free)
    # all boundary points in one MLS call of their own (one compiled instance instead of
    # one per BC; Φ only); the domain points in chunks
    allb = list(trs) + list(cons) + list(pnts) + free
    bnd_x = bnd_idx = None
    # the MLS runs on each point's own slice (Ke slots); its values are gathered into the
    # (longer) block slices of the assembly (slot_positions)
    Ke = idx_q.shape[1]
    Cd, c = pts.w.shape
    eidx = pad_rows(idx_q, Cd * c - len(idx_q), N).reshape(Cd, c, Ke)
    bnd = None
    if allb:
        Kb = max(b.idx.shape[1] for b in allb)
        bnd_x = np.concatenate([b.quad.x for b in allb], 0)
        bnd_idx = np.concatenate([np.pad(b.idx, ((0, 0), (0, Kb - b.idx.shape[1])),
                                         constant_values=N) for b in allb], 0)
        bnd = (make_shape_functions(basis, weight, derivatives=0), bnd_x, bnd_idx)
        off = 0
        for lst in (trs, cons, pnts, free):
            for i, b in enumerate(lst):
                lst[i] = b._replace(offset=off)
                off += b.quad.n
    spos = slot_positions(eidx.reshape(-1, Ke), pts.idx.reshape(-1, pts.idx.shape[-1]),
                          N).reshape(pts.idx.shape)
    shapes = make_shape_pass(shape_fn, pts.x, pts.w, pts.idx, d, idx_eval=eidx, pos=spos,
                             bnd=bnd, with_phi=body_force is not False,
                             with_insupp=integration == "vci")
    n_dof = 2 * N + n_lam
    pattern = coo_pattern(np.concatenate(rows), np.concatenate(cols), n_dof)
    # a zero diagonal block for λ is implied by the pattern; SuperLU pivots across it
    bf = None
    if body_force is True:
        bf = gravity_body_force
    elif callable(body_force):
        bf = body_force
    elif body_force is not False:
        raise ConfigError("body_force", body_force, "False, True or a callable fn(x, params)")
    return ElasticProblem(nodes=x, support=d, quad=quad, basis=basis, weight=weight, plane=plane,
                          method=method, n_lambda=n_lam, body_force=bf, shape_fn=shape_fn,
                          tractions=tuple(trs), constraints=tuple(cons), points=tuple(pnts),
                          pattern=pattern, bnd_x=bnd_x, bnd_idx=bnd_idx, pairs=ps, chunks=pts,
                          shapes=shapes, stiffness=stiffness, integration=integration,
                          free=tuple(free),
                          solver=make_sparse_solver(pattern), sample_names=tuple(names))


def free_boundary(poly, covered, tol: float = 1e-9):
    """Parts of the polygon's edges not covered by the given polylines -> list of
    2-vertex polylines (CCW direction). A polyline segment covers an edge where both its
    end points lie on the edge's line (within ``tol`` × edge length)."""
    out = []
    m = len(poly)
    for i in range(m):
        a, b = poly[i], poly[(i + 1) % m]
        ab = b - a
        L2 = float(ab @ ab)
        nrm = np.array([ab[1], -ab[0]]) / np.sqrt(L2)
        iv = []
        for pl in covered:
            for p, q in zip(pl[:-1], pl[1:]):
                if abs((p - a) @ nrm) <= tol * np.sqrt(L2) and abs((q - a) @ nrm) <= tol * np.sqrt(L2):
                    t0, t1 = sorted(((p - a) @ ab / L2, (q - a) @ ab / L2))
                    t0, t1 = max(t0, 0.0), min(t1, 1.0)
                    if t1 > t0:
                        iv.append((t0, t1))
        iv.sort()
        t = 0.0
        for t0, t1 in iv + [(1.0, 1.0)]:
            if t0 > t + tol:
                out.append(np.stack([a + t * ab, a + t0 * ab]))
            t = max(t, t1)
    return out


def _orient_normals(poly, sets):
    """Flip normals of boundary sets (in place of their quad) to point out of the body."""
    for k, b in enumerate(sets):
        q = b.quad
        L = np.sqrt(q.w.max()) * 1e-3 + 1e-9
        probe = q.x + L * q.normal
        inside = points_in_polygon(probe, poly)
        sign = np.where(inside, -1.0, 1.0)[:, None]
        sets[k] = b._replace(quad=q._replace(normal=q.normal * sign),
                             dirs=None if b.dirs is None else b.dirs)


def _g_coo(b: _Boundary, N: int):
    """COO (rows, cols) of the G block of one constraint in (q, a, h, c, i) order, with the
    selection of valid (non-sentinel) entries."""
    nq, K = b.idx.shape
    nc = b.dirs.shape[1]
    I = b.idx[:, :, None, None, None].astype(np.int64)
    hat = b.hat[:, None, :, None, None].astype(np.int64)
    cc = np.arange(nc)[None, None, None, :, None]
    ii = np.arange(2)[None, None, None, None, :]
    shape = (nq, K, 2, nc, 2)
    rows = np.broadcast_to(2 * I + ii, shape).ravel()
    cols = np.broadcast_to(b.lam_offset + cc * b.n_vertices + hat, shape).ravel()
    valid = np.broadcast_to(I < N, shape).ravel()
    sel = np.nonzero(valid)[0]
    return rows[sel], cols[sel], sel


def _hats(b: _Boundary):
    xi = jnp.asarray(b.quad.xi)
    return jnp.stack([1.0 - xi, xi], -1)  # [nq, 2] linear Lagrange N_K (3.32)


def _prescribed(b: _Boundary, params):
    """c·ū at the boundary points ``[nq, nc]``."""
    x = jnp.asarray(b.quad.x)
    dirs = jnp.asarray(b.dirs)
    if b.spec.value is None:
        return jnp.zeros(dirs.shape[:2])
    ubar = jax.vmap(b.spec.value, in_axes=(0, None))(x, params)  # [nq, 2]
    return jnp.einsum("qck,qk->qc", dirs, ubar)


def assemble_system(problem: ElasticProblem, params: ElasticParams, samples=None, nodes=None):
    """Traced system of ``problem``: (CSR data ``[nnz]``, rhs ``[n_dof]``, status,
    multiplier scale ``[n_lambda]``; the system's multiplier unknowns are λ / scale)."""
    N = problem.n_nodes
    nodes = jnp.asarray(problem.nodes) if nodes is None else nodes
    samples = {} if samples is None else samples
    missing = set(problem.sample_names) - set(samples)
    if missing:
        raise ConfigError("samples", sorted(samples), f"values for {sorted(missing)}")
    D = elasticity_matrix(params.E, params.nu, problem.plane)
    phi_q, dphi_q, ins_q, st, phi_b = problem.shapes(nodes)
    if problem.body_force is not None:
        f = body_force_vector(problem.chunks, phi_q, problem.body_force, params, N)
    else:
        f = jnp.zeros((N, 2))
    f = jnp.concatenate([f, jnp.zeros((1, 2))], 0)  # row N absorbs sentinel slots
    def phi_of(b):
        return phi_b[b.offset:b.offset + b.quad.n, :b.idx.shape[1]]

    dphi_test = dphi_q
    if problem.integration == "vci":
        bterm = jnp.zeros((N + 1, 2))
        for b in problem.tractions + problem.constraints + problem.free:
            wn = jnp.asarray(b.quad.w[:, None] * b.quad.normal)  # [nq, 2]
            bterm = bterm.at[jnp.asarray(b.idx)].add(phi_of(b)[..., None] * wn[:, None, :])
        dphi_test = vci_correction(problem.chunks, dphi_q, ins_q, bterm[:N], N)
    coo = [problem.stiffness(dphi_test, dphi_q, D).reshape(-1)]

    for b in problem.tractions:
        phi = phi_of(b)
        t = _traction_values(b, params, samples)
        f = f.at[jnp.asarray(b.idx)].add((jnp.asarray(b.quad.w)[:, None] * phi)[..., None]
                                         * t[:, None, :])
    q_parts, lam_scale = [], []
    for b in problem.constraints + problem.points:
        phi = phi_of(b)
        dirs = jnp.asarray(b.dirs)  # [nq, nc, 2]
        ub = _prescribed(b, params)  # [nq, nc]
        w = jnp.asarray(b.quad.w)
        if problem.method == "lagrange":
            # constraint rows/columns scaled by s = E/h (E at points) so that G is of the
            # order of K (pivoting accuracy); λ = s λ' is recovered after the solve
            s_con = params.E * (1.0 if isinstance(b.spec, PointSupport) else 1.0 / b.h)
            if isinstance(b.spec, PointSupport):
                Nh = jnp.array([[1.0, 0.0]])
            else:
                Nh = _hats(b)
            # G_(I,i),(K,c) = −Σ_q w Φ_I N_K c_i  (3.42)
            g = -s_con * (w[:, None, None, None, None] * phi[:, :, None, None, None]
                  * Nh[:, None, :, None, None] * dirs[:, None, None, :, :])
            gv = g.reshape(-1)[jnp.asarray(b.coo_sel)]
            coo += [gv, gv]
            # q_(K,c) = −Σ_q w N_K (c·ū)  (3.40)
            qv = -s_con * (w[:, None, None] * Nh[:, :, None] * ub[:, None, :])  # [nq, 2, nc]
            nc = dirs.shape[1]
            qidx = (jnp.arange(nc)[None, None, :] * b.n_vertices
                    + jnp.asarray(b.hat)[:, :, None])
            q_parts.append(jnp.zeros(nc * b.n_vertices).at[qidx].add(qv))
            lam_scale.append(jnp.full(nc * b.n_vertices, s_con))
        else:
            scale = params.penalty * params.E * (1.0 if isinstance(b.spec, PointSupport)
                                                 else 1.0 / b.h)
            # α ∫ Φ_a Φ_b c cᵀ and α ∫ Φ_a c (c·ū)
            cc = jnp.einsum("qci,qcj->qij", dirs, dirs)
            kq = (scale * w)[:, None, None, None, None] * (
                phi[:, :, None, None, None] * phi[:, None, :, None, None] * cc[:, None, None])
            pm = jnp.asarray(b.pairs.pmap)
            npb = len(b.pairs.pairs)
            kp = jnp.zeros((npb + 1, 2, 2)).at[pm].add(kq)[:npb]
            coo.append(kp.reshape(-1))
            fc = jnp.einsum("qci,qc->qi", dirs, ub)  # [nq, 2]
            f = f.at[jnp.asarray(b.idx)].add((scale * w)[:, None, None] * phi[..., None]
                                             * fc[:, None, :])
    data = problem.pattern.to_data(jnp.concatenate(coo))
    rhs = jnp.concatenate([f[:N].reshape(-1)] + q_parts)
    scale = jnp.concatenate(lam_scale) if lam_scale else jnp.zeros(0)
    return data, rhs, st.astype(jnp.int32), scale


def _traction_values(b: _Boundary, params, samples):
    spec = b.spec
    x = jnp.asarray(b.quad.x)
    n = jnp.asarray(b.quad.normal)
    if spec.value is not None:
        v = jax.vmap(spec.value, in_axes=(0, None))(x, params)
    else:
        v = jnp.asarray(b.interp) @ jnp.asarray(samples[spec.name])
    if isinstance(spec, Pressure):
        v = -v[:, None] * n
    return params.load_scale * v


def solve_static(problem: ElasticProblem, params: ElasticParams, samples=None, nodes=None
                 ) -> StaticSolution:
    """Assemble and solve the static problem; jit-able and differentiable in ``params``,
    ``samples`` (dict name -> ``[ns, 2]`` or ``[ns]``) and ``nodes`` ``[N, 2]``.

    The status carries ``SINGULAR_MOMENT`` if any MLS point failed and ``NAN`` if the
    sparse factorisation failed; check it with :func:`mfjax.errors.raise_on_failure`.
    """
    check_material(params.E, params.nu, problem.plane)
    data, rhs, st, lam_scale = assemble_system(problem, params, samples, nodes)
    x, st2 = problem.solver(data, rhs)
    N = problem.n_nodes
    return StaticSolution(u=x[:2 * N].reshape(N, 2), lam=x[2 * N:] * lam_scale,
                          status=st | st2)
