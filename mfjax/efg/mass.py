"""EFG mass matrices (seed 3.47): consistent ``M_IJ = ∫_Ω ρ Φ_I Φ_J dΩ`` and lumped.

Built from the same shape data at the same domain Gauss points as the stiffness (see
:mod:`mfjax.efg.quadrature` and :func:`mfjax.mls.shape_functions`), and assembled by the
stiffness's own pair assembly (:func:`mfjax.efg.assembly.make_pair_sums`): the products
``Σ_q ρ_q w_q Φ_I(x_q) Φ_J(x_q)`` of each block of Gauss points sharing a slice are one
GEMM, scattered into the problem's static node-pair list (pairs with overlapping
supports: the nonzeros of K and of M). Φ is evaluated chunk by chunk inside that scan, so
memory is O(pairs) plus O(chunk · K²) temporaries — the former COO pattern held
``nq·K²`` int64 entries (Freund plate at h = a/10: 6.8 GB peak; docs/performance.md,
"EFG consistent mass").

The vector dofs get the same block on each component (``M ⊗ I_dim``). Dof layout:
**interleaved**, dof ``dim·I + c`` is component c of node I (the statics assembly's
convention, :mod:`mfjax.efg.assembly`).

- :func:`mass_pattern` (host, static): the CSR pattern of the dof matrix of a pair list.
- :func:`consistent_mass_values` (traced, differentiable in ρ, node positions and the
  distance hook's data, through Φ): the pair values ``M_IJ [P]``.
- :func:`efg_mass` (BCOO or lumped), :func:`dense_consistent_mass`, :func:`hrz_mass`.
- :func:`lumped_mass` (row-sum lumping of given shape data):
  ``m_I = Σ_J M_IJ = Σ_q ρ_q w_q Φ_I(x_q) Σ_J Φ_J(x_q)``, a dof vector [dim·N] — the
  diagonal mass of the explicit scheme. Row-sum lumping conserves total mass; for MLS it
  can give non-positive entries where Φ_I is mostly negative (possible with quadratic
  bases at boundaries): :func:`check_lumped` reports them.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, Status
from .sparse import CSRPattern, coo_pattern


class MassPattern(NamedTuple):
    """Static (host) structure of the consistent mass of ``n_nodes`` nodes, ``dim`` comps.

    pairs: [P, 2] sorted node pairs (I, J) (the problem's stiffness pairs); rows, cols:
    [dim·P] dof indices of the entries (dim·I + c, dim·J + c) in (pair, component) order;
    csr: :class:`CSRPattern` of the dof matrix (its ``slot`` maps that order to CSR).
    """

    pairs: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    csr: CSRPattern
    n_nodes: int
    dim: int


def mass_pattern(pairs, n_nodes: int, dim: int = 2) -> MassPattern:
    """Dof pattern of the consistent mass on the node pairs ``pairs [P, 2]`` (host; e.g.
    ``problem.pairs.pairs``): dim·P entries, no structural zeros across components."""
    pairs = np.asarray(pairs)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ConfigError("pairs", f"shape {pairs.shape}", "[P, 2] node pairs")
    if dim not in (1, 2, 3):
        raise ConfigError("dim", dim, "1, 2 or 3")
    comps = np.arange(dim)
    rows = (dim * pairs[:, :1].astype(np.int64) + comps[None]).ravel()
    cols = (dim * pairs[:, 1:].astype(np.int64) + comps[None]).ravel()
    csr = coo_pattern(rows, cols, dim * n_nodes)
    return MassPattern(pairs.astype(np.int32), rows.astype(np.int32), cols.astype(np.int32),
                       csr, int(n_nodes), int(dim))


def to_bcoo(csr: CSRPattern, data, rows=None, cols=None):
    """A ``jax.experimental.sparse.BCOO`` [n, n] with the traced ``data`` of ``csr``
    (differentiable mat-vecs ``A @ x``); rows/cols: ``csr.rows``/``csr.indices`` traced
    (default the pattern's own)."""
    from jax.experimental import sparse as jsp

    ind = jnp.stack([jnp.asarray(csr.rows if rows is None else rows),
                     jnp.asarray(csr.indices if cols is None else cols)], axis=1)
    return jsp.BCOO((data, ind), shape=(csr.n, csr.n), indices_sorted=True, unique_indices=True)


def lumped_mass(idx, phi, w, rho, n_nodes: int, dim: int = 2):
    """Row-sum lumped mass [dim·n_nodes] (kg): ``m_I = Σ_q ρ_q w_q Φ_I(x_q) Σ_J Φ_J(x_q)``.

    idx [nq, K] (sentinel n_nodes), phi [nq, K], w [nq], rho scalar or [nq]. Traced in
    phi, w, rho; equals the row sums of :func:`consistent_mass` exactly.
    """
    idx = jnp.asarray(idx)
    rho_q = jnp.broadcast_to(jnp.asarray(rho, dtype=jnp.float64), (phi.shape[0],))
    valid = idx < n_nodes
    ph = jnp.where(valid, phi, 0.0)
    contrib = (rho_q * w * jnp.sum(ph, axis=1))[:, None] * ph  # [nq, K]
    m = jax.ops.segment_sum(contrib.ravel(), jnp.where(valid, idx, n_nodes).ravel(),
                            num_segments=n_nodes + 1)[:n_nodes]
    return jnp.repeat(m, dim)


def check_lumped(m_lumped) -> None:
    """Host check: raise :class:`SimulationError` (NAN bit) if a lumped mass entry is not
    strictly positive (the explicit scheme would divide by it)."""
    m = np.asarray(m_lumped)
    bad = np.nonzero(~(m > 0.0))[0]
    if bad.size:
        raise SimulationError(int(Status.NAN), index=int(bad[0]),
                              detail=f"{bad.size} non-positive lumped mass entries "
                                     f"(min {float(m.min()):.3e} kg); use the consistent mass "
                                     "or a linear basis")


# --------------------------------------------------------------------------------------
# EFG problems (mfjax.efg.problem.ElasticProblem)
# --------------------------------------------------------------------------------------
class EFGMassStructure(NamedTuple):
    """Static data of the mass of an :class:`~mfjax.efg.problem.ElasticProblem`.

    idx ``[nq, Ke]``: each domain Gauss point's support list (the stiffness's rule);
    pattern: the :class:`MassPattern` of its node pairs;
    domain: the :class:`~mfjax.efg.domain.DomainStructure` whose blocks, chunks and pair
    assembly the mass uses (the problem's own by default: no second structure).
    """

    idx: np.ndarray
    pattern: MassPattern | None
    domain: object = None


def efg_mass_structure(problem, nbr_margin: float | None = None) -> EFGMassStructure:
    """Host: the mass structure of ``problem`` — its domain structure (support lists with
    |x − x_I| < (1 + margin) d_I, masked by r < d_I in the MLS; block slices; node pairs)
    and the dof pattern of its pairs. ``nbr_margin`` other than the problem's: the domain
    structure is rebuilt for that margin (otherwise nothing is built but the pattern)."""
    from .domain import build_domain

    margin = problem.nbr_margin if nbr_margin is None else nbr_margin
    if not 0.0 <= margin <= 0.5:
        raise ConfigError("nbr_margin", margin, "0 <= nbr_margin <= 0.5")
    dom = getattr(problem, "domain", None)
    if dom is None or margin != problem.nbr_margin:
        ch = problem.chunks
        dom = build_domain(problem.nodes, np.asarray(problem.support) * (1.0 + margin),
                           problem.quad, ch.block, int(np.shape(ch.w)[1]), True)
    return EFGMassStructure(dom.idx, mass_pattern(dom.pairs.pairs, problem.n_nodes, 2), dom)


def efg_mass_arrays(problem, structure: EFGMassStructure):
    """The static arrays of :func:`efg_mass` as one pytree of device arrays: pass it as
    ``arrays=`` (a traced argument of a jitted caller) so that the Gauss points, slot
    lists and pattern are inputs of the compiled program, not constants (the reason:
    docs/performance.md, "EFG compile size"). With the problem's own domain structure the
    chunked points, lists and pair map are the device arrays the problem already holds
    (:attr:`~mfjax.efg.problem.ElasticProblem.arrays`), not copies."""
    if structure.pattern is None or structure.domain is None:
        raise ConfigError("structure", "a lists-only EFGMassStructure",
                          "efg_mass_structure(problem)")
    from .assembly import _put

    dom, pat = structure.domain, structure.pattern
    with jax.ensure_compile_time_eval():
        if dom is getattr(problem, "domain", None):
            sh = problem.arrays["shapes"]
            pts = dict(x=sh["x"], idx=sh["ev"], pos=sh["pos"], support=sh["support"])
        else:
            pts = dict(x=_put(dom.chunks.x), idx=_put(dom.eval_idx), pos=_put(dom.pos),
                       support=_put(np.asarray(problem.support, float)))
        return dict(pts, nodes=_put(np.asarray(problem.nodes, float)),
                    pair=dom.stiffness.pair_sums.arrays, pairs=_put(pat.pairs),
                    slot=_put(pat.csr.slot), rows=_put(pat.csr.rows),
                    cols=_put(pat.csr.indices))


def consistent_mass_values(problem, structure: EFGMassStructure, rho, nodes=None, aux=None,
                           arrays=None):
    """Pair values ``M_IJ = Σ_q ρ_q w_q Φ_I(x_q) Φ_J(x_q)`` [P] of (3.47) on
    ``structure.pattern.pairs`` (scalar, per node pair; traced).

    rho: scalar or ``[nq]`` density [kg/m³]; nodes: traced positions ``[N, 2]``; aux: the
    distance hook's traced data (default ``problem.aux``); arrays: :func:`efg_mass_arrays`.
    Φ is evaluated per assembly chunk inside the pair assembly's scan (the stiffness's
    :func:`mfjax.efg.assembly.make_pair_sums`), so the shape functions of all points are
    never held at once; differentiable in rho, nodes and aux through Φ. One jitted
    program per (problem, structure), the arrays its arguments: an eager call compiles
    the MLS once, not per call."""
    a = efg_mass_arrays(problem, structure) if arrays is None else arrays
    rho = jnp.asarray(rho, dtype=jnp.float64)
    if rho.ndim and rho.shape != (problem.quad.n,):
        raise ConfigError("rho", f"shape {rho.shape}",
                          f"a scalar or [{problem.quad.n}] (per Gauss point)")
    return _mass_program(problem, structure)(a, rho, nodes, aux)


def _mass_program(problem, structure):
    # cached on the domain's pair assembly (it lives as long as the structure does)
    progs = structure.domain.stiffness.pair_sums.__dict__.setdefault("mass_programs", {})
    hit = progs.get(id(problem))
    if hit is None or hit[0] is not problem:
        hit = progs[id(problem)] = (problem, jax.jit(
            lambda a, rho, nodes, aux: _pair_values(problem, structure.domain, a, rho,
                                                    nodes, aux)))
    return hit[1]


def _pair_values(problem, dom, a, rho, nodes, aux):
    nodes = a["nodes"] if nodes is None else nodes
    aux_ = problem.aux if aux is None else aux
    support = a["support"]
    C, c = a["x"].shape[:2]
    xs = (a["x"], a["idx"], a["pos"])
    if rho.ndim:
        xs += (jnp.pad(rho, (0, C * c - rho.shape[0])).reshape(C, c),)  # padding: ρ = 0

    def fields(x, ev, pos, *rq):
        sd = problem.shape_fn(x, nodes, support, ev, aux_)
        # the point's own list -> its block's slots (pos = Ke: absent, Φ = 0)
        phi = jnp.take_along_axis(jnp.pad(sd.phi, ((0, 0), (0, 1))), pos, axis=1)
        r = rq[0][:, None] if rq else rho
        return (r * phi)[..., None], phi[..., None]

    return dom.stiffness.pair_sums(fields, xs, a["pair"])[:, 0, 0]


def efg_mass(problem, structure: EFGMassStructure, rho, nodes=None, lumped: bool = False,
             aux=None, arrays=None):
    """Mass of an EFG problem from its own quadrature and MLS shape functions (3.47).

    rho: density [kg/m³] (scalar or [nq], traced); nodes: optional traced positions
    ``[N, 2]``; aux: traced data of the problem's distance hook (default ``problem.aux``);
    arrays: :func:`efg_mass_arrays` of (problem, structure), traced (default: built here,
    and a jitted caller compiles them in as constants).
    Returns a BCOO ``[2N, 2N]`` (consistent, on the node pairs of the stiffness) or the
    row-sum lumped diagonal ``[2N]`` (the row sums of that matrix).
    Interleaved dofs (``2I + c``), the statics assembly's layout.
    """
    a = efg_mass_arrays(problem, structure) if arrays is None else arrays
    pat = structure.pattern
    m = consistent_mass_values(problem, structure, rho, nodes, aux, a)
    data = pat.csr.to_data(jnp.repeat(m, pat.dim), a["slot"])  # components innermost
    if lumped:
        return jax.ops.segment_sum(data, a["rows"], num_segments=pat.csr.n,
                                   indices_are_sorted=True)
    return to_bcoo(pat.csr, data, a["rows"], a["cols"])


def dense_consistent_mass(problem, structure: EFGMassStructure, rho, nodes=None, aux=None,
                          arrays=None):
    """Dense consistent mass ``[2N, 2N]`` (3.47, interleaved dofs): the pair values of
    :func:`consistent_mass_values` scattered into ``[N, N]`` (held: P pair values and the
    matrix), for the small dense solids of the coupled scene and the crack-dynamics
    stages. Traced in rho, nodes and aux; ``arrays``: :func:`efg_mass_arrays`, traced.

    Why it matters: a diagonal (HRZ) mass gives the MLS *parameters* an inertia, and
    parameter patterns the quadratic MLS field smooths away keep their lumped kinetic
    energy but lose their strain energy — 18 spurious modes at 11.7–33 Hz below the dam's
    32.9 Hz fundamental (measured, docs/validation/dam_modes.md); this mass has none."""
    a = efg_mass_arrays(problem, structure) if arrays is None else arrays
    m = consistent_mass_values(problem, structure, rho, nodes, aux, a)
    N = problem.n_nodes
    pr = a["pairs"]
    Ms = jnp.zeros((N, N), m.dtype).at[pr[:, 0], pr[:, 1]].add(m)  # pairs are unique
    return jnp.kron(Ms, jnp.eye(2))


def hrz_mass(problem, structure: EFGMassStructure, rho):
    """Diagonal HRZ mass ``[2N]`` (Hinton, Rock & Zienkiewicz 1976): the consistent diagonal
    ρ ∫ Φ_I² dΩ scaled to the total mass. Kept for comparison only: with non-interpolating
    MLS shape functions it is not a convergent mass (18 spurious modes below the dam's
    fundamental, +1.9 % on f₁: docs/validation/dam_modes.md)."""
    m = consistent_mass_values(problem, structure, rho)
    pr = structure.pattern.pairs
    on = np.nonzero(pr[:, 0] == pr[:, 1])[0]
    diag = jnp.zeros(problem.n_nodes).at[pr[on, 0]].set(m[on])
    total = rho * float(np.sum(problem.quad.w))
    return jnp.repeat(diag * total / jnp.sum(diag), 2)
