"""Crack growth under a time-varying load: the growth loop in time slices of a dynamic run
(seed §6.2: "Der dynamische Vorgang wird in Zeitscheiben unterteilt. Für jeden Zeitschritt
ergibt sich durch das Voranschreiten der Rissspitze eine etwas geänderte Geometrie").

Per crack state (the node set of :class:`mfjax.fracture.loop._Stage`, windows included:
the same mechanism as the quasi-static loop) one compiled program builds

- K (the EFG stiffness of the cracked body, dense), G (the supports' multiplier matrix),
- M, the **consistent** mass (dense; HRZ gives the MLS parameters spurious modes,
  docs/validation/dam_modes.md), and from it the body forces M ι (self-weight −g M ι_y and
  the d'Alembert force of the ground acceleration −a_h M ι_x, Σ_J Φ_J = 1),
- the load vectors of the static tractions (e.g. the hydrostatic water) and of a hat basis
  of the face pressure in arc length (a sampled :class:`mfjax.efg.Pressure`; the assembly
  is linearised in the samples, so the columns B cost one boundary pass),
- L, the rows of K_I and K_II of every tip in the displacement parameters: the
  interaction integral is linear in u (σ and ∇u are), so ``K(t) = L u(t)`` at every time
  step without a tip-rule evaluation (checked against it, tests/test_fracture_dynamic.py);
- with ``inertia=True`` (default) the domain term of the dynamic interaction integral,
  −∫ (b − ρü)·u^aux_,1 q dA (:func:`mfjax.fracture.sif.interaction_integral`,
  ``body_force=``; checked against Freund in scripts/dynamic_sif.py): the tip rule with
  the body force b = ρ(−a_h(t), −g) and ``accel=`` is affine in (u, ü, a_h, g) for a fixed
  crack, so ``K(t) = L u + L_a ü + a_h(t) k_ah + g k_g`` with the rows L_a (``jax.jacrev``
  in ü) and the columns k_ah, k_g (the rule at u = ü = 0 under a unit a_h, g). The kinetic
  term of a moving tip is not in it (the tip is fixed between increments).

The run is the generalized-α step of :mod:`mfjax.efg.dynamics` with the load
``F(t) = F_static + a_h(t) F_ah + B p(t)``, factorised once per crack state
(:func:`mfjax.efg.dynamics.dense_constrained_factors`), in chunks of ``chunk`` steps.
Initial state: static equilibrium under ``F(0⁻) = F_static`` (self-weight and the static
tractions), at rest; at t = 0 the dynamic load starts.

Growth (:func:`grow_dynamic`): after every step K_eq (MTS with the closed-crack rule, the
quasi-static loop's :func:`mfjax.fracture.growth.growth_step`) is compared with K_Ic; a
critical tip advances by Δa along θ_c, at most once per Δa / v_max (the crack speed
bound), the state's matrices and L are rebuilt, u and v are carried over (the same
parameters on the same node set: the field changes only where the new segment cuts
supports) and the acceleration re-balanced, ``M a = F − K u − C v`` (filtered as the
coupled dam's initial acceleration, ``filter_dt``). When the tip leaves its refined
window the node set is re-allocated and u, v are carried by the L2 projection
``M_new u_new = ∫ ρ Φ_newᵀ u_old(x) dΩ`` with the supports' constraints
(:func:`project_l2`). The run stops on "arrest" (t_end reached with no growth for the rest
of the window: the result's ``domain_ok`` says whether the last K was read on a valid
disc), "boundary", "limit" (max_increments) or "ligament" (a cracked solve failed with the
tip closer to the boundary than the disc), as :mod:`mfjax.fracture.loop`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, Status, raise_on_failure
from .criteria import mts
from .geometry import Cracks, tip_mask
from .loop import CrackHistory, GrowthSettings, _Stage, _ligament_too_thin, _params64, nudge_face_nodes, repad

FACE_SAMPLES = "face_pd"  # name of the sampled face-pressure traction


# --------------------------------------------------------------------------------------
# load
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DynamicLoad:
    """Time-varying part of the load (host tables, linear in time, constant beyond the
    ends; the static part is the problem's tractions and self-weight).

    a_t, a_v ``[na]``: ground acceleration a_h(t) [m/s²] in the +x convention of
    :class:`mfjax.efg.ElasticParams` (d'Alembert body force −ρ a_h x̂; the dam_crack
    scene's ground toward the reservoir is a_h = −10); face_t ``[nt]``, face_y ``[ns]``
    (heights of the hat nodes on the face, ascending) and face_p ``[nt, ns]``: the
    hydrodynamic face pressure p_d(y, t) [Pa] (None: no face load)."""

    a_t: np.ndarray
    a_v: np.ndarray
    face_t: np.ndarray | None = None
    face_y: np.ndarray | None = None
    face_p: np.ndarray | None = None

    def __post_init__(self):
        at, av = np.asarray(self.a_t, float), np.asarray(self.a_v, float)
        if at.ndim != 1 or at.shape != av.shape or len(at) < 1 or np.any(np.diff(at) < 0):
            raise ConfigError("load.a_t/a_v", (at.shape, av.shape),
                              "equal 1-d tables, times ascending")
        if self.face_p is not None:
            p = np.asarray(self.face_p, float)
            t, y = np.asarray(self.face_t, float), np.asarray(self.face_y, float)
            if p.shape != (len(t), len(y)) or np.any(np.diff(y) <= 0) or np.any(np.diff(t) < 0):
                raise ConfigError("load.face_p", p.shape, f"[{len(t)}, {len(y)}] with face_t "
                                  "ascending and face_y strictly ascending")

    @classmethod
    def step(cls, a_h: float, face_y=None, face_p=None):
        """a_h and a face pressure profile ``face_p [ns]`` switched on at t = 0 and held."""
        big = 1e9
        fp = None if face_p is None else np.stack([np.asarray(face_p, float)] * 2)
        return cls(np.array([0.0, big]), np.array([a_h, a_h]),
                   None if fp is None else np.array([0.0, big]),
                   None if fp is None else np.asarray(face_y, float), fp)

    @classmethod
    def ramp(cls, a_h: float, t_ramp: float, face_y=None, face_p=None):
        """a_h and a face profile rising linearly from 0 at t = 0 to full at t_ramp."""
        fp = None if face_p is None else np.stack([0.0 * np.asarray(face_p, float),
                                                   np.asarray(face_p, float)])
        return cls(np.array([0.0, t_ramp]), np.array([0.0, a_h]),
                   None if fp is None else np.array([0.0, t_ramp]),
                   None if fp is None else np.asarray(face_y, float), fp)

    @classmethod
    def from_records(cls, a_h: float, t, y_points, p_d, face_y):
        """A step a_h with a recorded face history (e.g. the coupled SPH run): ``p_d [nt,
        nq]`` at face points of heights ``y_points [nq]``, interpolated linearly in y onto
        the hat nodes ``face_y``."""
        y = np.asarray(y_points, float)
        o = np.argsort(y)
        P = np.stack([np.interp(face_y, y[o], np.asarray(row, float)[o]) for row in p_d])
        return cls(np.array([0.0, 1e9]), np.array([a_h, a_h]), np.asarray(t, float),
                   np.asarray(face_y, float), P)

    def tables(self):
        """The tables as float64 device arrays (traced arguments of the run)."""
        f = (lambda v: jnp.asarray(np.asarray(v, float)))  # noqa: E731
        if self.face_p is None:
            return f(self.a_t), f(self.a_v), f([0.0, 1.0]), f(np.zeros((2, 0)))
        return f(self.a_t), f(self.a_v), f(self.face_t), f(self.face_p)


def _load_at(tables, t):
    """(a_h(t), p(t) [ns]) from :meth:`DynamicLoad.tables` (traced)."""
    at, av, ft, fp = tables
    a = jnp.interp(t, at, av)
    p = jax.vmap(lambda col: jnp.interp(t, ft, col), in_axes=1)(fp) if fp.shape[1] else \
        jnp.zeros(0)
    return a, p


def face_samples(face_polyline, face_y):
    """Sample points [ns, 2] on a face polyline at the heights ``face_y`` (first crossing)."""
    from ..scenes.coupled import _face_points

    pl = np.asarray(face_polyline, float)
    return _face_points(pl, np.asarray(face_y, float) - pl[:, 1].min())


# --------------------------------------------------------------------------------------
# one crack state
# --------------------------------------------------------------------------------------
class CrackMatrices(NamedTuple):
    """Dense matrices of one crack state (n = 2N interleaved dofs, device float64).

    K, M [n, n]; G [n, n_c]; f_trac [n]: the static tractions; m_x, m_y [n]: M ι_x, M ι_y
    (body force per unit acceleration); B [n, ns]: the face-pressure hat basis; L [2, C, 2,
    n]: the K_I, K_II rows of every end in u (zero at ends that are not tips); L_a [2, C, 2,
    n]: the rows in ü and k_ah, k_g [2, C, 2]: K per unit a_h and g (the inertia and body
    force term; zeros without it); r_disc [C, 2]; status: the assembly's and the tip
    rule's status bits."""

    K: jax.Array
    M: jax.Array
    G: jax.Array
    f_trac: jax.Array
    m_x: jax.Array
    m_y: jax.Array
    B: jax.Array
    L: jax.Array
    r_disc: jax.Array
    status: jax.Array
    L_a: jax.Array = None
    k_ah: jax.Array = None
    k_g: jax.Array = None

    def k(self, u, a, a_h, g):
        """[2, C, 2] K_I, K_II at the state (u, ü = a) under the ground acceleration a_h and
        gravity g (the dynamic interaction integral, linear in each)."""
        return jnp.einsum("kcen,n->kce", self.L, u) + jnp.einsum("kcen,n->kce", self.L_a, a) \
            + a_h * self.k_ah + g * self.k_g


def _body_force(x, p):
    """b = ρ(−a_h, −g) [N/m³]: the self-weight and the ground's d'Alembert force."""
    return p.rho * jnp.stack([-p.a_h, -p.g])


class DynamicStage:
    """A node set (a quasi-static :class:`~mfjax.fracture.loop._Stage` without its
    increment program) with the compiled crack-state program, the chunked run and the
    projection of a field onto it. ``tractions``: the static ones; the face pressure is
    appended as a sampled :class:`mfjax.efg.Pressure` on ``face_polyline`` at the
    ``face_y`` heights (or none when ``face_y`` is None). ``inertia``: K with the body
    force and inertia term of the interaction integral (module docstring)."""

    def __init__(self, polygon, cracks, h, tractions, essential, params, settings, basis,
                 plane, modifier, refinement, r_out, alpha, face_polyline, face_y,
                 sif_capacity=2.0, inertia=True):
        from ..efg import Pressure
        from ..efg.dynamics import saddle_split
        from ..efg.mass import efg_mass_arrays, efg_mass_structure

        t0 = time.perf_counter()
        tr = list(tractions)
        self.n_samples = 0
        if face_y is not None:
            pts = face_samples(face_polyline, face_y)
            tr.append(Pressure(np.asarray(face_polyline, float), samples_at=pts,
                               name=FACE_SAMPLES, ds=float(h)))
            self.n_samples = len(pts)
        self.base = _Stage(polygon, cracks, h, tr, essential, params, settings, basis, plane,
                           modifier, refinement, r_out, sif_capacity=sif_capacity,
                           alpha=alpha, body_force=False, compile_increment=False)
        self.args = (polygon, cracks, h, tractions, essential, params, settings, basis, plane,
                     modifier, refinement, r_out, alpha, face_polyline, face_y)
        self.sif_capacity = float(sif_capacity)
        self.inertia = bool(inertia)
        prob = self.problem = self.base.problem
        # the same tip rule as the base's (disc bounds, capacity) with the domain term
        self.sif_dyn = None
        if self.inertia:
            from .tips import make_tip_sif

            self.sif_dyn = make_tip_sif(prob, r_out, capacity_factor=sif_capacity,
                                        kink_fraction=settings.kink_fraction,
                                        kink_tol_deg=settings.kink_tol_deg, polygon=polygon,
                                        boundary_fraction=settings.boundary_fraction,
                                        body_force=_body_force)
        self.split = saddle_split(prob)
        # the consistent mass on the stiffness's node pairs (memory O(pairs + chunk·K²))
        self.mstruct = efg_mass_structure(prob)
        self.marrays = efg_mass_arrays(prob, self.mstruct)
        self.setup_time = time.perf_counter() - t0
        self._mats = jax.jit(self._matrices)
        self._run = {}
        self.compile_time = 0.0

    # delegated node-set queries
    @property
    def nodes(self):
        return self.base.nodes

    def covers(self, cracks):
        return self.base.covers(cracks)

    def tip_spacing(self, tip):
        return self.base.tip_spacing(tip)

    def step(self, *a):
        return self.base.step(*a)

    def _matrices(self, p, cr, x, arrays, marrays):
        from ..efg.dynamics import split_system
        from ..efg.mass import dense_consistent_mass
        from ..efg.problem import assemble_system

        prob, ns, N = self.problem, self.n_samples, self.problem.n_nodes

        def rhs_of(s):
            samples = {FACE_SAMPLES: s} if ns else None
            out = assemble_system(prob, p, samples, x, cr, arrays)
            return out[1], out

        s0 = jnp.zeros(ns)
        rhs0, lin, out = jax.linearize(rhs_of, s0, has_aux=True)
        n = 2 * N
        B = jax.vmap(lin, out_axes=1)(jnp.eye(ns))[:n] if ns else jnp.zeros((n, 0))
        K, G, f, _ = split_system(self.split, out)
        M = dense_consistent_mass(prob, self.mstruct, p.rho, nodes=x, aux=cr, arrays=marrays)
        ix = jnp.tile(jnp.array([1.0, 0.0]), N)
        u0 = jnp.zeros((N, 2))

        def kk(u):
            s = self.base.sif(u, p, cr, x)
            return jnp.stack([s.K_I, s.K_II]), (s.status, s.r_disc)

        L, (st_sif, rd) = jax.jacrev(kk, has_aux=True)(u0)
        C = L.shape[1]
        L = L.reshape(2, C, 2, n)
        if self.sif_dyn is None:
            z = jnp.zeros((2, C, 2))
            La, k_ah, k_g = jnp.zeros_like(L), z, z
        else:
            def kd(a, ah, g):
                s = self.sif_dyn(u0, p._replace(a_h=ah, g=g), cr, x, accel=a)
                return jnp.stack([s.K_I, s.K_II]), s.status

            La, st_a = jax.jacrev(kd, has_aux=True)(u0, 0.0, 0.0)
            k_ah, st_h = kd(u0, 1.0, 0.0)
            k_g, st_g = kd(u0, 0.0, 1.0)
            La = La.reshape(2, C, 2, n)
            st_sif = st_sif | st_a | st_h | st_g
        return CrackMatrices(K.todense(), M, G, f, M @ ix, M @ (1.0 - ix), B, L, rd,
                             out[2] | st_sif, La, k_ah, k_g)

    def matrices(self, params, cracks, nodes) -> CrackMatrices:
        t0 = time.perf_counter()
        m = self._mats(params, cracks, jnp.asarray(nodes), self.problem.arrays, self.marrays)
        jax.block_until_ready(m)
        self.last_matrices_time = time.perf_counter() - t0
        return m

    def run_chunk(self, n_steps):
        """The compiled chunk of ``n_steps`` generalized-α steps (cached per length)."""
        if n_steps not in self._run:
            self._run[n_steps] = jax.jit(_make_chunk(n_steps), static_argnums=(0,))
        return self._run[n_steps]


def state_matrices(stage: DynamicStage, params, cracks, nodes, max_tries: int = 4):
    """(stage, CrackMatrices): the crack state's matrices, the tip rule's support grid
    re-allocated with twice the capacity while it overflows (as the quasi-static loop;
    DESIGN rule 5): the stage returned may be a new one on the same node set."""
    for _ in range(max_tries):
        m = stage.matrices(params, cracks, nodes)
        if not int(m.status) & int(Status.NEIGHBOR_OVERFLOW):
            return stage, m
        a = stage.args
        stage = DynamicStage(*a[:1], cracks, *a[2:], sif_capacity=2.0 * stage.sif_capacity,
                             inertia=stage.inertia)
    return stage, m


def _force(m: CrackMatrices, p, tables, t):
    a, pf = _load_at(tables, t)
    return m.f_trac - p.g * m.m_y - a * m.m_x + (m.B @ pf if m.B.shape[1] else 0.0)


def _make_chunk(n_steps):
    from ..efg.dynamics import DynState, NewmarkIntegrator, StructuralSystem, \
        dense_constrained_solver

    def run(scheme, m: CrackMatrices, factors, p, tables, state: DynState, dt, damping):
        sys_ = StructuralSystem(m.M, m.K, damping[0], damping[1])
        integ = NewmarkIntegrator(scheme, sys_, None, solver="dense", check_dt=False)
        solve = dense_constrained_solver(factors, m.G)
        C = m.L.shape[1]

        def body(s, _):
            f = _force(m, p, tables, integ.load_time(s.t, dt))
            s1 = integ.advance(s, f, dt, solve)
            k = m.k(s1.u, s1.a, _load_at(tables, s1.t)[0], p.g)
            return s1, (s1.u, s1.v, s1.a, s1.t, k[0], k[1])

        return jax.lax.scan(body, state, None, length=n_steps)

    return run


@jax.jit
def _factors(M, K, G, c_M, c_K):
    from ..efg.dynamics import dense_constrained_factors

    return dense_constrained_factors(c_M * M + c_K * K, G)


@jax.jit
def _static_u(K, G, f):
    """u of K u + G λ = f, Gᵀ u = 0 (K alone is singular: K + κ G Gᵀ on {Gᵀu = 0})."""
    from ..efg.dynamics import dense_constrained_factors, dense_constrained_solver

    GGt = G @ G.T
    kappa = jnp.trace(K) / jnp.maximum(jnp.trace(GGt), 1e-300)
    return dense_constrained_solver(dense_constrained_factors(K + kappa * GGt, G), G)(f)


def _init_state(scheme, m: CrackMatrices, u, v, f, t, dt, damping):
    """DynState with the re-balanced acceleration (filtered as the coupled dam's a0:
    :meth:`mfjax.efg.dynamics.NewmarkIntegrator.init` with ``filter_dt``)."""
    from ..efg.dynamics import NewmarkIntegrator, StructuralSystem

    integ = NewmarkIntegrator(scheme, StructuralSystem(m.M, m.K, damping[0], damping[1]),
                              m.G, solver="dense", check_dt=False)
    return integ.init(u, v, f, t, filter_dt=dt)





# --------------------------------------------------------------------------------------
# L2 projection onto a new node set
# --------------------------------------------------------------------------------------
def project_l2(old: DynamicStage, old_nodes, new: DynamicStage, new_nodes, cracks, m_new,
               fields, rho, chunk=2048):
    """Carry dof vectors ``fields [k, 2N_old]`` onto ``new``'s node set: the constrained L2
    projection ``M_new x + G λ = ∫ ρ Φ_newᵀ u_old dΩ, Gᵀ x = 0`` at the new stage's Gauss
    points (both fields with the current crack geometry ``cracks``). MLS parameters are not
    nodal values, so copying them across node sets would change the field everywhere."""
    from ..efg.dynamics import dense_constrained_factors, dense_constrained_solver
    from ..mls.support import support_neighbors

    po, pn = old.problem, new.problem
    xq = np.asarray(pn.quad.x)
    idx_o = support_neighbors(xq, np.asarray(old_nodes), np.asarray(po.support) *
                              (1.0 + po.nbr_margin))
    # the new stage's Gauss points with their support lists (those of its mass structure)
    put = lambda v: jax.device_put(np.ascontiguousarray(v))  # noqa: E731
    a = dict(x=put(xq), w=put(pn.quad.w), idx=put(new.mstruct.idx),
             support=put(np.asarray(pn.support, float)))
    Nn, No = pn.n_nodes, po.n_nodes

    @jax.jit
    def rhs(fields, idx_o, a, xo, xn):
        nq, Kn = a["idx"].shape
        Ko = idx_o.shape[1]
        pad = (-nq) % chunk
        cat = lambda v, fill: jnp.concatenate([v, jnp.broadcast_to(fill, (pad,) + v.shape[1:])])  # noqa
        xp = cat(a["x"], a["x"][:1]).reshape(-1, chunk, 2)
        wp = cat(a["w"], jnp.zeros(())).reshape(-1, chunk)
        inp = cat(a["idx"], a["idx"][:1]).reshape(-1, chunk, Kn)
        iop = cat(idx_o, idx_o[:1]).reshape(-1, chunk, Ko)
        U = fields.reshape(fields.shape[0], No, 2)

        def body(b, c):
            xc, wc, ic_n, ic_o = c
            so = po.shape_fn(xc, xo, jnp.asarray(po.support), ic_o, cracks)
            sn = pn.shape_fn(xc, xn, a["support"], ic_n, cracks)
            vo = ic_o < No
            uq = jnp.einsum("qk,fqkc->fqc", jnp.where(vo, so.phi, 0.0),
                            U[:, jnp.minimum(ic_o, No - 1)])
            vn = ic_n < Nn
            wphi = jnp.where(vn, sn.phi, 0.0) * (rho * wc)[:, None]
            contrib = jnp.einsum("qk,fqc->fqkc", wphi, uq)
            r = jnp.where(vn, ic_n, Nn)
            return b.at[:, r].add(contrib), None

        b, _ = jax.lax.scan(body, jnp.zeros((fields.shape[0], Nn + 1, 2)), (xp, wp, inp, iop))
        return b[:, :Nn].reshape(fields.shape[0], 2 * Nn)

    b = rhs(jnp.asarray(fields), jnp.asarray(idx_o), a, jnp.asarray(old_nodes),
            jnp.asarray(new_nodes))
    solve = dense_constrained_solver(dense_constrained_factors(m_new.M, m_new.G), m_new.G)
    return jax.vmap(solve)(b)


# --------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------
@dataclass
class DynamicGrowthResult(CrackHistory):
    """Result of :func:`grow_dynamic` (host numpy). Per time step (n_t steps after t = 0,
    and the initial static state first): t [n_t + 1], K_I, K_II, K_eq [n_t + 1, C, 2]
    (K = L u of the crack state in force at that step), state [n_t + 1] (index into
    ``cracks``). Per crack state: cracks (list), t_growth [n_states] (the time each state
    began; 0 for the initial one), domain_ok [n_states, C, 2], r_disc, n_nodes,
    matrices_time_s. stop_reason: see module docstring; u_static: the initial static state
    [2N]; settings, v_max, dt, scheme name, t_end; n_reallocations."""

    t: np.ndarray
    K_I: np.ndarray
    K_II: np.ndarray
    K_eq: np.ndarray
    state: np.ndarray
    cracks: list
    t_growth: np.ndarray
    domain_ok: np.ndarray
    r_disc: np.ndarray
    n_nodes: np.ndarray
    stop_reason: str
    u_static: np.ndarray = None
    settings: GrowthSettings = None
    v_max: float = None
    dt: float = None
    t_end: float = None
    scheme: str = ""
    n_reallocations: int = 0
    matrices_time_s: list = field(default_factory=list)
    wall_s: float = 0.0
    u: np.ndarray = None  # [n_t + 1, 2N] only with keep_u (stationary runs)
    K_static: np.ndarray = None  # [2, C, 2] K_I, K_II of the initial static state



def grow_dynamic(polygon, cracks, h, tractions, essential, params, settings: GrowthSettings,
                 load: DynamicLoad, face_polyline=None, *, t_end: float, dt: float,
                 v_max: float = 500.0, rho_inf: float = 0.6, damping=(0.0, 0.0),
                 grow: bool = True, chunk: int = 40, basis="quadratic", plane="strain",
                 modifier=None, refinement=None, alpha=None, keep_u: bool = False,
                 callback=None, inertia: bool = True) -> DynamicGrowthResult:
    """Crack growth in time slices of a dynamic run (see module docstring).

    Arguments as :func:`mfjax.fracture.loop.grow` (``tractions``: the static ones; the
    body forces are ρ(−a_h(t), −g) from ``params.rho``, ``params.g`` and ``load``) plus
    ``load`` (:class:`DynamicLoad`), ``face_polyline`` (the face the pressure history
    loads; required with a face history), t_end [s], dt [s] (fixed step), v_max [m/s]
    (crack speed bound: one increment per Δa / v_max at most), rho_inf (generalized α),
    damping (Rayleigh α [1/s], β [s]), grow (False: a stationary crack, K(t) only),
    chunk (steps per compiled chunk), keep_u (store u of every step), callback
    ``(steps done, t, K_I, K_II of the last step read, increments, grew, info)`` after
    every chunk and growth step (info: cracks, keq_max and t_keq_max of the chunk,
    n_nodes); inertia: K with the inertia and body-force term (module docstring)."""
    from ..efg.dynamics import generalized_alpha

    t_wall = time.perf_counter()
    if not isinstance(settings, GrowthSettings):
        raise ConfigError("settings", type(settings).__name__, "a GrowthSettings")
    if not isinstance(load, DynamicLoad):
        raise ConfigError("load", type(load).__name__, "a DynamicLoad")
    for name, v in (("t_end", t_end), ("dt", dt), ("v_max", v_max)):
        if not (np.isfinite(float(v)) and float(v) > 0):
            raise ConfigError(name, v, "a finite number > 0")
    if dt > t_end:
        raise ConfigError("dt", dt, f"<= t_end = {t_end}")
    if load.face_p is not None and face_polyline is None:
        raise ConfigError("face_polyline", None, "the loaded face [k, 2] (load has a face history)")
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
        raise ConfigError("chunk", chunk, "an integer >= 1")
    scheme = generalized_alpha(float(rho_inf))
    params = _params64(params)
    r_out = 2.0 * float(h) if settings.r_out is None else float(settings.r_out)
    tables = load.tables()
    face_y = None if load.face_p is None else np.asarray(load.face_y, float)
    damp = (jnp.float64(damping[0]), jnp.float64(damping[1]))
    need = lambda cr: int(np.max(np.asarray(cr.n_vertices))) + settings.capacity_step + 1  # noqa
    cracks = repad(cracks, need(cracks), trim=True)

    def new_stage(cr):
        return DynamicStage(polygon, cr, h, tractions, essential, params, settings, basis,
                            plane, modifier, refinement, r_out, alpha, face_polyline, face_y,
                            inertia=inertia)

    stage = new_stage(cracks)
    nodes, _ = nudge_face_nodes(stage.nodes.copy(), cracks, stage.base.h_fine)
    stage, m = state_matrices(stage, params, cracks, nodes)
    raise_on_failure(int(m.status), detail=f"crack state 0 ({stage.problem.n_nodes} nodes)")
    f_static = m.f_trac - params.g * m.m_y
    u_s = _static_u(m.K, m.G, f_static)
    K_static = np.asarray(m.k(u_s, jnp.zeros_like(u_s), 0.0, params.g))
    c_M, c_K = scheme.lhs_coefficients(dt, float(damping[0]), float(damping[1]))
    fac = _factors(m.M, m.K, m.G, c_M, c_K)
    s = _init_state(scheme, m, u_s, jnp.zeros_like(u_s), _force(m, params, tables, 0.0),
                        0.0, dt, damp)
    n_total = int(np.ceil(t_end / dt - 1e-9))
    tm0 = np.asarray(tip_mask(cracks))
    th, ke, _ = mts(K_static[0], K_static[1], settings.closure, settings.friction)
    hist = dict(t=[0.0], KI=[K_static[0]], KII=[K_static[1]], Keq=[np.where(tm0, ke, 0.0)],
                st=[0], u=[np.asarray(u_s)] if keep_u else None)
    states, t_grow = [cracks], [0.0]
    oks, rds, nn, mtimes = [stage.base.domain_ok(cracks, m.r_disc)], [np.asarray(m.r_disc)], \
        [stage.problem.n_nodes], [stage.last_matrices_time]
    t_last, n_realloc, stop = -np.inf, 0, None
    K_Ic, da = float(settings.K_Ic), float(settings.da)
    done = 0
    while done < n_total:
        n = min(chunk, n_total - done)
        s_end, (U, V, A, T, KI, KII) = stage.run_chunk(n)(scheme, m, fac, params, tables, s,
                                                          jnp.float64(dt), damp)
        st = int(s_end.status)
        if st:
            raise_on_failure(st, step=done + int(s_end.fail_step),
                             detail="crack dynamics (generalized-α run)")
        KI, KII, T = np.asarray(KI), np.asarray(KII), np.asarray(T)
        tm = np.asarray(tip_mask(states[-1]))
        _, Keq, _ = mts(KI, KII, settings.closure, settings.friction)
        Keq = np.where(tm[None], np.asarray(Keq), 0.0)
        j_grow = None
        if grow:
            crit = np.any((Keq >= K_Ic) & tm[None], axis=(1, 2)) & \
                (T - t_last >= da / v_max * (1.0 - 1e-9))
            if np.any(crit):
                j_grow = int(np.argmax(crit))
        upto = n if j_grow is None else j_grow + 1
        hist["t"] += list(T[:upto])
        hist["KI"] += list(KI[:upto])
        hist["KII"] += list(KII[:upto])
        hist["Keq"] += list(Keq[:upto])
        hist["st"] += [len(states) - 1] * upto
        if keep_u:
            hist["u"] += list(np.asarray(U[:upto]))
        done += upto
        if callback is not None:
            # info: the crack state the K were read on and the chunk's largest K_eq (a log
            # of every chunk then shows whether K_eq stayed below K_Ic between growth steps)
            jm = int(np.argmax(np.max(Keq[:upto], axis=(1, 2))))
            callback(done, float(T[upto - 1]), KI[upto - 1], KII[upto - 1], len(states) - 1,
                     j_grow is not None, dict(cracks=states[-1], keq_max=float(
                         np.max(Keq[jm])), t_keq_max=float(T[jm]),
                         n_nodes=stage.problem.n_nodes))
        if j_grow is None:
            s = s_end
            continue
        # grow at step j: the state of that step, the growth step on its K
        j = j_grow
        if len(states) - 1 >= settings.max_increments:
            stop = "limit"
            break
        cr = states[-1]
        gs = stage.step(cr, jnp.asarray(KI[j]), jnp.asarray(KII[j]), jnp.float64(K_Ic),
                        jnp.float64(da))
        if bool(np.any(np.asarray(gs.overflow))):
            cr = repad(cr, cr.capacity + settings.capacity_step)
            gs = stage.step(cr, jnp.asarray(KI[j]), jnp.asarray(KII[j]), jnp.float64(K_Ic),
                            jnp.float64(da))
        cr = gs.cracks
        t_last = float(T[j])
        states.append(cr)
        t_grow.append(t_last)
        used = np.asarray(cr.n_vertices) >= 2
        if np.any(used & ~np.any(np.asarray(cr.is_tip), axis=1)):
            stop = "boundary"
            break
        u_j, v_j = jnp.asarray(U[j]), jnp.asarray(V[j])
        if not stage.covers(cr) or cr.capacity != states[-2].capacity:
            cr = repad(cr, need(cr))
            states[-1] = cr
            old, old_nodes = stage, nodes
            # the old crack state's dense matrices and factors go before the new stage is
            # built (the second re-allocation of the dam run, 3379 nodes, was killed at
            # 18.9 GB RSS with them alive; the projection needs the old node set only)
            m = fac = s = None
            U = V = A = None
            stage = new_stage(cr)
            n_realloc += 1
            nodes, _ = nudge_face_nodes(stage.nodes.copy(), cr, stage.base.h_fine)
            stage, m = state_matrices(stage, params, cr, nodes)
            if old.problem.n_nodes != stage.problem.n_nodes or \
                    not np.array_equal(old.nodes, stage.nodes):
                uv = project_l2(old, old_nodes, stage, nodes, cr, m, jnp.stack([u_j, v_j]),
                                params.rho)
                u_j, v_j = uv[0], uv[1]
            old = None
        else:
            nodes, _ = nudge_face_nodes(nodes, cr, stage.base.h_fine)
            stage, m = state_matrices(stage, params, cr, nodes)
        if int(m.status):
            if _ligament_too_thin(cr, stage.base.polygon, r_out):
                stop = "ligament"
                break
            raise_on_failure(int(m.status), detail=f"crack state {len(states) - 1} "
                             f"(t = {t_last:.5f} s, {stage.problem.n_nodes} nodes)")
        oks.append(stage.base.domain_ok(cr, m.r_disc))
        rds.append(np.asarray(m.r_disc))
        nn.append(stage.problem.n_nodes)
        mtimes.append(stage.last_matrices_time)
        fac = _factors(m.M, m.K, m.G, c_M, c_K)
        s = _init_state(scheme, m, u_j, v_j, _force(m, params, tables, t_last), t_last,
                            dt, damp)
        s = s._replace(step=jnp.int32(done))
    if stop is None:
        stop = "arrest"
    return DynamicGrowthResult(
        t=np.array(hist["t"]), K_I=np.array(hist["KI"]), K_II=np.array(hist["KII"]),
        K_eq=np.array(hist["Keq"]), state=np.array(hist["st"]), cracks=states,
        t_growth=np.array(t_grow), domain_ok=np.array(oks), r_disc=np.array(rds),
        n_nodes=np.array(nn), stop_reason=stop, u_static=np.asarray(u_s), settings=settings,
        v_max=float(v_max), dt=float(dt), t_end=float(t_end), scheme=scheme.name,
        n_reallocations=n_realloc, matrices_time_s=mtimes,
        wall_s=time.perf_counter() - t_wall,
        u=np.array(hist["u"]) if keep_u else None, K_static=K_static)


@dataclass
class StationaryResponse:
    """K(t) of a fixed crack under several loads (:func:`stationary_response`; host).
    t [n_t + 1]; K_I, K_II, K_eq [n_loads, n_t + 1, C, 2] (index 0: the static state);
    K_pseudo [n_loads, 2, C, 2]: K_I, K_II of the static solution under the loads' final
    values (the pseudo-static reference of each load); u [n_loads, n_t + 1, 2N] with
    keep_u, and a (ü) alike; stage, matrices, nodes, cracks: for direct checks; f1_hz: the
    lowest natural frequency of the cracked body [Hz] (with ``frequencies``); tables: the
    device load tables of each load (a_h(t) for a direct check of K)."""

    t: np.ndarray
    K_I: np.ndarray
    K_II: np.ndarray
    K_eq: np.ndarray
    K_pseudo: np.ndarray
    K_static: np.ndarray
    u: np.ndarray = None
    stage: object = None
    matrices: object = None
    nodes: np.ndarray = None
    cracks: object = None
    f1_hz: float = None
    wall_s: float = 0.0
    a: np.ndarray = None
    tables: list = None


def stationary_response(polygon, cracks, h, tractions, essential, params,
                        settings: GrowthSettings, loads, face_polyline=None, *, t_end: float,
                        dt: float, rho_inf: float = 0.6, damping=(0.0, 0.0), chunk: int = 100,
                        basis="quadratic", plane="strain", modifier=None, refinement=None,
                        alpha=None, keep_u: bool = False, frequencies: bool = False,
                        stage=None, inertia: bool = True) -> StationaryResponse:
    """K(t) = L u(t) of a stationary crack for each :class:`DynamicLoad` in ``loads`` (one
    crack state: one assembly, one factorisation; arguments as :func:`grow_dynamic`; all
    loads must share the face heights). ``stage``: a :class:`DynamicStage` to reuse."""
    from ..efg.dynamics import constraint_nullspace, frequencies_dense, generalized_alpha

    t_wall = time.perf_counter()
    scheme = generalized_alpha(float(rho_inf))
    params = _params64(params)
    r_out = 2.0 * float(h) if settings.r_out is None else float(settings.r_out)
    loads = list(loads)
    fy = [None if ld.face_p is None else tuple(np.asarray(ld.face_y, float)) for ld in loads]
    face_y = next((np.asarray(f) for f in fy if f is not None), None)
    if any(f is not None and f != tuple(face_y) for f in fy):
        raise ConfigError("loads", "face_y differ", "the same face heights for every load")
    cracks = repad(cracks, int(np.max(np.asarray(cracks.n_vertices))) + 1, trim=True)
    if stage is None:
        stage = DynamicStage(polygon, cracks, h, tractions, essential, params, settings, basis,
                             plane, modifier, refinement, r_out, alpha, face_polyline, face_y,
                             inertia=inertia)
    nodes, _ = nudge_face_nodes(stage.nodes.copy(), cracks, stage.base.h_fine)
    stage, m = state_matrices(stage, params, cracks, nodes)
    raise_on_failure(int(m.status), detail=f"crack state ({stage.problem.n_nodes} nodes)")
    u_s = _static_u(m.K, m.G, m.f_trac - params.g * m.m_y)
    K_static = np.asarray(m.k(u_s, jnp.zeros_like(u_s), 0.0, params.g))
    c_M, c_K = scheme.lhs_coefficients(dt, float(damping[0]), float(damping[1]))
    fac = _factors(m.M, m.K, m.G, c_M, c_K)
    damp = (jnp.float64(damping[0]), jnp.float64(damping[1]))
    n_total = int(np.ceil(t_end / dt - 1e-9))
    tm = np.asarray(tip_mask(cracks))
    out = dict(KI=[], KII=[], u=[], a=[], Kps=[], tables=[])
    T_all = None
    for ld in loads:
        tables = ld.tables()
        if ld.face_p is None and stage.n_samples:
            at, av, _, _ = tables
            tables = (at, av, jnp.asarray([0.0, 1.0]), jnp.zeros((2, stage.n_samples)))
        out["tables"].append(tables)
        s = _init_state(scheme, m, u_s, jnp.zeros_like(u_s), _force(m, params, tables, 0.0),
                        0.0, dt, damp)
        KI, KII, T, U = [K_static[0]], [K_static[1]], [0.0], [np.asarray(u_s)]
        Acc = [np.asarray(s.a)]
        done = 0
        while done < n_total:
            n = min(chunk, n_total - done)
            s, (Uc, _, Ac, Tc, a, b) = stage.run_chunk(n)(scheme, m, fac, params, tables, s,
                                                          jnp.float64(dt), damp)
            if int(s.status):
                raise_on_failure(int(s.status), step=int(s.fail_step),
                                 detail="crack dynamics (generalized-α run)")
            KI += list(np.asarray(a))
            KII += list(np.asarray(b))
            T += list(np.asarray(Tc))
            if keep_u:
                U += list(np.asarray(Uc))
                Acc += list(np.asarray(Ac))
            done += n
        T_all = np.asarray(T)
        out["KI"].append(np.asarray(KI))
        out["KII"].append(np.asarray(KII))
        if keep_u:
            out["u"].append(np.asarray(U))
            out["a"].append(np.asarray(Acc))
        u_ps = _static_u(m.K, m.G, _force(m, params, tables, 1e12))
        out["Kps"].append(np.asarray(m.k(u_ps, jnp.zeros_like(u_ps),
                                         _load_at(tables, 1e12)[0], params.g)))
    KI, KII = np.asarray(out["KI"]), np.asarray(out["KII"])
    _, Keq, _ = mts(KI, KII, settings.closure, settings.friction)
    f1 = None
    if frequencies:
        Z = constraint_nullspace(np.asarray(m.G), m.K.shape[0]).toarray()
        f1 = float(frequencies_dense(m.K, m.M, 1, null_basis=jnp.asarray(Z))[0]) / (2 * np.pi)
    return StationaryResponse(T_all, KI, KII, np.where(tm, np.asarray(Keq), 0.0),
                              np.asarray(out["Kps"]), K_static,
                              np.asarray(out["u"]) if keep_u else None, stage, m,
                              nodes, cracks, f1, time.perf_counter() - t_wall,
                              np.asarray(out["a"]) if keep_u else None, out["tables"])


def k_response(stage: DynamicStage, params, cracks, nodes, load: DynamicLoad, *, dt: float,
               n_steps: int, G, rho_inf: float = 0.6, damping=(0.0, 0.0)):
    """(t [n_steps], K_I, K_II [n_steps, C, 2]) of a stationary crack: one pure, jit-able,
    differentiable function of ``params`` (e.g. E; through the assembly, the mass, the
    static state, the factorisation, the run and L). ``G``: the stage's constraint matrix,
    concrete (``stage.matrices(...).G``; it depends on the supports only, not on params)."""
    from ..efg.dynamics import generalized_alpha

    scheme = generalized_alpha(float(rho_inf))
    m = stage._matrices(params, cracks, jnp.asarray(nodes), stage.problem.arrays,
                        stage.marrays)._replace(G=G)
    tables = load.tables()
    if load.face_p is None and stage.n_samples:
        tables = tables[:2] + (jnp.asarray([0.0, 1.0]), jnp.zeros((2, stage.n_samples)))
    u_s = _static_u(m.K, G, m.f_trac - params.g * m.m_y)
    c_M, c_K = scheme.lhs_coefficients(dt, float(damping[0]), float(damping[1]))
    fac = _factors(m.M, m.K, G, c_M, c_K)
    damp = (jnp.float64(damping[0]), jnp.float64(damping[1]))
    s = _init_state(scheme, m, u_s, jnp.zeros_like(u_s), _force(m, params, tables, 0.0), 0.0,
                    dt, damp)
    _, (_, _, _, T, KI, KII) = _make_chunk(int(n_steps))(scheme, m, fac, params, tables, s,
                                                         jnp.float64(dt), damp)
    return T, KI, KII
