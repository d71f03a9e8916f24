"""The seed's simplified coupling: a virtual boundary line and an interaction zone (seed §5.2
"Vereinfachter Ansatz", 5.8–5.10; issue 12 §1). ``[coupling] variant = "interaction_zone"``.

Instead of hybrid particles, the wetted face is, for the fluid, a **virtual boundary line**:
the Lennard-Jones line repulsion of §4.7.3 (4.28, :func:`mfjax.sph.physics.repulsion.
lines_accel`, strength ``physics.walls.lj_D``, reach r0 = ``lj_r0``) from the face polyline,
which moves with the EFG displacement (within a cycle at the constant acceleration of the
staggered predictor, like the hybrid rows). The fluid keeps a gap ≈ r0 = dx from it — the
"interaction zone" of width dx — and in the seed the pressure handed to the solid is
sampled on the line parallel to the face at distance dx (the zone's fluid edge) by the SPH
interpolant over fluid particles only (5.10), P_n = Σ_j p_j m_j W_nj / ρ_j, at the face's
boundary Gauss points shifted by dx along the outward normal; the traction −P n is
integrated by those Gauss points into nodal forces (5.9, :func:`~mfjax.coupling.interface.
traction_force`). That is this module with ``wall_term=False``; the default (the wall term
below) hands the solid the line's reaction instead and reads the face pressure at the
fluid's edge.

**Shepard normalisation** (:func:`mfjax.sph.probes.interpolate`, ``shepard=True``): on the
sampling line the kernel support is cut by the zone on the face side, and in the top
≈ 2.6 dx by the free surface; the plain sum 5.10 then reads the pressure times the filled
fraction of the support (measured on the scene's lattice, h = 2.6 dx: Σ m W / ρ = 0.79 in
the bulk, 0.67 at 0.2 m and 0.47 at 0.05 m below the surface; the plain sum reads a
hydrostatic field 21 % low, tests/test_interaction_zone.py). Dividing by Σ_j m_j W_nj / ρ_j
reproduces a constant field exactly wherever a fluid particle is in range and a linear
one exactly where the support is symmetric along the line (the bulk); what remains near
the surface is first order — the pressure at the centroid of the cut support, +0.6 kPa at
0.2 m and +1.5 kPa at 0.05 m below the surface for ρ g (H − y) at dx = 10/33 m (the plain
sum: −0.24 and +0.44 kPa there, −10 kPa at mid-depth). Points whose kernel sum is below
``WET_MIN`` (above the water) read 0.

**The fluid's missing support behind the line** (``wall_term``, the default; not in the
seed — the literature's fix). The seed's line (4.27/4.28) is only a repulsion: the fluid's
kernel supports next to it are cut by the empty zone and the solid, and the symmetric
pressure sum −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W then pulls every particle within one support
toward the line with ≈ (2 p_i/ρ_i) ∫_behind ∇W (a few hundred m/s² at depth). The line
holds only the first column (its reach r0 = dx); the next columns are pressed onto it until
their own pressure gradient balances that pull: an over-pressure layer two columns thick,
+17 % / +6 % of ρ g (H − y) at the first / second column, the same at dx = 0.4, 10/33 and
0.2 m (scale-free: thickness ∝ dx, size independent of it; dam_reservoir_izone_layer.md),
which the 5.10 read-out at dx samples. Standard practice fills the missing support:
dummy/ghost particles behind the wall carrying an extrapolated pressure (Adami, Hu &
Adams 2012, JCP 231: 7057; Marrone et al. 2011, CMAME 200: 1526) or boundary integrals of
the cut kernel (Kulasegaram et al. 2004; Ferrand et al. 2013). Here the fluid's own
lattice is continued behind the fluid's edge (the line at dx/2 from the face line: the
first column's cells end there) and above the bed, analytically (:func:`wall_sums`, no
particles to store or move), with p_j = p_i + ρ_i (g + a_body − a_face) · (x_j − x_i)
(Adami's extrapolation, eq. 27) in the momentum sum (:func:`wall_accel`) and the face's
normal velocity in the continuity sum (:func:`wall_drho`). A lattice, not the continuum
integral: the lattice's own sum at the first / second column differs from the continuum
by +2.5 % / −39 %, which left a layer of 1–3 %. With it the rest state next to the line is
the bulk's to 0.4 % (first column), at every dx measured. The repulsion stays, as the
guard against penetration (it acts inside r0 = dx only).

**The load on the solid** (with the wall term; not in the seed, which integrates the 5.10
sample, 5.9): the reaction of the line terms, pair by pair (:func:`line_load`) — each fluid
particle's repulsion at its foot on the line, each of its virtual-lattice pair forces where
the virtual point lies along the face — split between the two neighbouring face Gauss
points and handed to the nodes by f_I = Σ_q Φ_I(x_q) F_q (:func:`nodal_forces`). Newton's
third law between the discrete fluid and the wall: loads on bodies are summed from the
fluid–boundary pair forces (Bouscasse et al. 2013, J. Fluids Struct. 42: 112, ghost
particles; Fourey et al. 2017, Comput. Phys. Commun. 217: 66, SPH–FE coupling), so the
force the solid receives is the force the line applies to the fluid by construction
(F = −Σ_i m_i (a_LJ,i + a_wall,i) over the fluid particles, the fluid–fluid pair forces
cancelling in pairs: the whole force the face exerts on the water). A sampled pressure
cannot be: the reaction of a uniform p on the lattice is p × its second kernel moment
(0.974 at h = 2.6 dx, Wendland C2), which a Shepard-normalised sample does not see — with
the sample as the load (the previous version) the rest state's mismatch was 0.018 and the
start-up at a_h = 10 m/s² took it to 0.047 (quick case, 2026-12-18).

**Face pressure read-out** (with the wall term; a read-out only, the metric of the
validation case): at the fluid's edge, dx/2 from the face (where the virtual lattice
begins: the continuum limit of the reaction of a linear field is the pressure there), each
particle's pressure carried to the point by the momentum balance, Σ_j [p_j + ρ_j q · (x −
x_j)] V_j W / Σ_j V_j W, q = g + a_body − a_face (Adami et al. 2012, eq. 27;
:func:`make_izone_sampler` with ``q``). The previous read-out, 5.10 at dx carried dx/2
along the normal, read the one-sided support's centroid, 0.62 dx inside the edge: p_d low
by 0.62 dx ρ q_n (tests/test_interaction_zone.py). The seed's variant (``wall_term``
False) reads 5.10 at dx and hands it to the solid (5.9). Solid update, status flags and
records: as the hybrid cycle (:mod:`mfjax.coupling.staggered`).

Measured (validation case ``dam_reservoir_izone``, quick, dx = 10/33 m, next to the hybrid
variant): the force mismatch is round-off; the face p_d at 0.17 s against the nonlinear
reference is still ≈ 0.038 (hybrid 0.029; the seed's line alone, before the wall term:
0.17–0.21 against the acoustic solution): a wave-like error pattern along the height that
the hybrid variant shares, larger here near the surface — the fluid's response next to the
line, not the read-out (docs/validation/dam_reservoir_izone.md). Use ``hybrid`` where the
face pressure matters.

Set-up (:func:`prepare_interaction_zone`, called by :func:`mfjax.scenes.coupled.
build_coupled`): the wall particles inside the solid (the tank's rows behind the face) are
removed, and the SPH particles are shifted by dx/2 along the face's outward normal so that
the first fluid column starts at distance dx = r0 from the line (on the scene's lattice it
sits at dx/2, where 4.27 would give ≈ 4000 D / r: an explosion). A straight face only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, Status
from .interface import force_balance, nodal_forces, traction_force  # nodal_forces re-exported

__all__ = ["InteractionZone", "prepare_interaction_zone", "make_izone_sampler", "face_line_force",
           "make_init", "make_cycle", "WET_MIN", "WallSums", "wall_sums", "wall_accel",
           "wall_drho", "line_load", "nodal_forces"]

WET_MIN = 0.1  # kernel sum Σ m W / ρ below which a sample point is dry (above the water)
_OVF = int(Status.NEIGHBOR_OVERFLOW)
_NAN = int(Status.NAN)


@dataclass(frozen=True, eq=False)
class InteractionZone:
    """Static data of the interaction-zone interface.

    vertices [k, 2]: the face polyline (reference configuration) = the virtual line;
    vertex_kinematics: face kinematics (:func:`~mfjax.coupling.interface.
    make_face_kinematics`) at the vertices; face_points [m, 2]: the face Gauss points then
    the probes, on the face; offsets [m, 2]: the outward normal of the solid there times
    dx (the seed's sampling line) or, with ``wall_term``, dx/2 (the fluid's edge, where the
    read-out is taken): the points lie at face point + u + offset; point_kinematics at
    face_points;
    width: the zone width dx [m]; kernel, h: the SPH kernel and its support [m]."""

    vertices: np.ndarray
    vertex_kinematics: Callable = field(repr=False)
    face_points: np.ndarray = field(repr=False)
    offsets: np.ndarray = field(repr=False)
    point_kinematics: Callable = field(repr=False)
    width: float = 0.0
    kernel: Any = None
    h: float = 0.0
    normal: np.ndarray = field(default=None, repr=False)  # [2] outward normal of the solid
    order: np.ndarray = field(default=None, repr=False)   # vertex indices, bottom to top
    # (a straight face with a vertical extent: check_coupling)
    wall_term: bool = True  # the fluid's missing kernel support beyond the line (_wall_*)

    @property
    def sample_ref(self) -> np.ndarray:
        return np.asarray(self.face_points) + np.asarray(self.offsets)


def prepare_interaction_zone(problem, face, face_line, probes, state, polygon, cfg, sph_params,
                             wall_term: bool = True):
    """Host set-up: (state without the wall rows inside the solid and shifted by dx/2 along
    the face's outward normal, InteractionZone, sampler reach [m] = dx + h). ``wall_term``
    False: the seed's line alone (no missing-support term; for the measurement of the
    layer it leaves, scripts/dam_reservoir_izone_layer.py)."""
    from ..efg.geometry import points_in_polygon
    from ..kernels import get_kernel
    from .interface import make_face_kinematics

    fl = np.asarray(face_line, float)
    d = np.diff(fl, axis=0)
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    if fl.shape[0] < 2 or np.abs(np.cross(t[:1], t)).max() > 1e-9:
        raise ConfigError("coupling.variant", "interaction_zone",
                          "a straight coupling.face (one direction: the fluid lattice is "
                          "shifted by dx/2 along its normal)")
    n = np.asarray(face.normals, float)
    nn = n.mean(0) / np.linalg.norm(n.mean(0))  # outward normal of the solid: into the fluid
    dx = float(cfg.dx)
    x = np.asarray(state.x, float)
    kind = np.asarray(state.kind)
    keep = ~(points_in_polygon(x, np.asarray(polygon, float)) & (kind != 0))
    s = jax.tree_util.tree_map(lambda a: a[np.nonzero(keep)[0]] if (
        hasattr(a, "shape") and a.ndim >= 1 and a.shape[0] == x.shape[0]) else a, state)
    s = s._replace(x=(s.x + jnp.asarray(0.5 * dx * nn, s.x.dtype)))
    pts = np.concatenate([np.asarray(face.points, float), np.asarray(probes, float)], 0)
    iz = InteractionZone(vertices=fl, vertex_kinematics=make_face_kinematics(problem, fl),
                         face_points=pts, offsets=np.tile((0.5 if wall_term else 1.0) * dx * nn,
                                                          (pts.shape[0], 1)),
                         point_kinematics=make_face_kinematics(problem, pts), width=dx,
                         kernel=get_kernel(cfg.kernel, cfg.dim), h=float(cfg.h), normal=nn,
                         order=np.argsort(fl[:, 1]), wall_term=bool(wall_term))
    s = _balance_first_column(s, iz, cfg, sph_params)
    return s, iz, dx + float(cfg.h)


def _balance_first_column(s, iz, cfg, p):
    """Place the fluid column next to the line where the line repulsion balances its
    initial acceleration toward the line (the pressure of a support cut by the zone): at
    r = r0 the repulsion is 0 and the column would fall in, a release transient of
    ρ c0 × its speed (measured at dx = 0.5 m without this: the face load swings from 491 to
    12 kN/m within 2 cycles). Solves D (q¹² − q⁴) / r = a_n, q = r0/r, per particle (host
    bisection, one pass: the rates are those of the lattice at r0)."""
    from ..sph.cache import allocate
    from ..sph.run import make_init as sph_init
    from ..sph.state import FLUID

    fl, nn = np.asarray(iz.vertices, float), np.asarray(iz.normal, float)
    # the state at rest (gravity only): a scene is built with its body record's amplitude
    # (dam_reservoir: a_h = 10), and a column placed against the line under that load
    # would be pushed off it at t = 0 of every run at another a_h, the rest run included
    p = p._replace(body_amp=jnp.zeros_like(p.body_amp))
    x = np.asarray(s.x, float)
    fluid = np.asarray(s.kind) == FLUID
    spec = allocate(cfg, x, kind=s.kind)
    _ = cfg.kernel_scales
    z = jnp.zeros_like(jnp.asarray(fl))
    s1 = jax.jit(sph_init(cfg, spec, spec.n_head, extra_terms=_line_terms(
        iz, jnp.asarray(fl), z, z, jnp.asarray(0.0))))(s, p)
    a = np.asarray(s1.dvdt, float)
    from .sampling import segment_distance

    d = np.asarray(segment_distance(jnp.asarray(x), fl))
    D, r0 = float(p.lj_D), float(p.lj_r0)
    a_n = -(a @ nn)  # toward the line
    sel = fluid & (d < 1.5 * r0) & (a_n > 0)
    lo, hi = np.ones(sel.sum()), np.full(sel.sum(), 2.0)  # q = r0 / r
    for _ in range(60):
        q = 0.5 * (lo + hi)
        f = D * (q ** 12 - q ** 4) / (r0 / q) - a_n[sel]
        hi = np.where(f > 0, q, hi)
        lo = np.where(f > 0, lo, q)
    r = r0 / (0.5 * (lo + hi))
    x2 = x.copy()
    x2[sel] = x[sel] - np.outer(d[sel] - r, nn)
    return s._replace(x=jnp.asarray(x2, s.x.dtype))


def make_izone_sampler(iz: InteractionZone, shepard: bool = True):
    """``sample(points [m, 2], xc [K, 2], mass, rho, p [K], valid [K], q=None) -> (p [m],
    wet [m], kernel sum [m])``: 5.10 over the valid (fluid) candidate rows, Shepard-
    normalised by default (module docstring). With ``q`` [m, 2] (g + a_body − a_face at
    the points, m/s²) each particle's pressure is first carried to the point by the
    momentum balance, Adami et al. (2012, eq. 27): P_n = Σ_j [p_j + ρ_j q · (x_n − x_j)]
    V_j W_nj / Σ_j V_j W_nj — exact for a field whose gradient is ρ q (the hydrostatic
    one, and the face-normal gradient ρ q · n̂ of a moving wall), so neither the support
    cut by the zone (its centroid ≈ 0.6 dx inside the fluid) nor the one cut by the free
    surface biases it. Differentiable in all arrays."""
    from ..sph.probes import interpolate

    def sample(points, xc, mass, rho, pc, valid, q=None):
        if q is None:
            r = interpolate(points, xc, mass, rho, pc, iz.kernel, iz.h, None, valid, shepard)
            val = r.values
        else:
            # Σ w [p_j + ρ_j q·(x_n − x_j)] / Σ w = P̄ + q·(x_n ρ̄ − (ρx)‾): one Shepard sum
            fld = jnp.concatenate([pc[:, None], rho[:, None], rho[:, None] * xc], 1)
            r = interpolate(points, xc, mass, rho, fld, iz.kernel, iz.h, None, valid, shepard)
            v = r.values
            val = v[:, 0] + jnp.sum(q * (points * v[:, 1:2] - v[:, 2:4]), 1)
        wet = r.kernel_sum >= WET_MIN
        return jnp.where(wet, val, 0.0), wet, r.kernel_sum

    return sample


class WallSums(NamedTuple):
    """Kernel sums of a particle over the virtual lattice behind the fluid's edge
    (:func:`wall_sums`), in the face frame (n̂ into the fluid, t̂ up the face): with x_ij
    = (a, b) the separation from a virtual point, S = dx² Σ F x_ij (S_n, S_t) and
    M = dx² Σ F x_ij ⊗ x_ij (M_nn, M_nt, M_tt), F = W'(r)/r (∇_i W_ij = F x_ij)."""

    S_n: Any
    S_t: Any
    M_nn: Any
    M_nt: Any
    M_tt: Any


def wall_sums(kernel, h, dx, s, t) -> WallSums:
    """Sums over the virtual lattice behind the line of a particle at distance s [m] from
    the fluid's edge (the line at dx/2 from the face line, positive into the fluid) and t
    [m] above the face's lowest vertex along it: the fluid's own lattice (spacing dx)
    continued behind the edge and above the bed — columns at a = s + (c + ½) dx behind the
    particle, rows at (r + ½) dx, r ≥ 0, above the bed (as the fluid's rows, the bed's wall
    rows below) — the fixed dummy particles of Adami et al. (2012) / Marrone et al. (2011)
    taken analytically (no particles to store or move). Not the continuum ∫ behind the
    edge (Kulasegaram et al. 2004): at the first fluid column the lattice's own sum
    differs from it by +2.5 %, at the second by −39 % (the midpoint rule across the edge,
    at any dx with h/dx fixed), a residual force a layer of a few % next to the line
    balances (measured, dam_reservoir_izone_layer.md)."""
    a, b, F = _wall_points(kernel, h, dx, s, t)
    sm = lambda v: jnp.sum(v, axis=(-2, -1))  # noqa: E731
    return WallSums(sm(F * a), sm(F * b), sm(F * a * a), sm(F * a * b), sm(F * b * b))


def _wall_points(kernel, h, dx, s, t):
    """(a, b, V F) [..., n_c, n_r] of the virtual lattice points of :func:`wall_sums`: the
    separation x_ij = a n̂ + b t̂ and dx² W'(r)/r (0 outside the support) times the
    fraction of the point's cell above the bed. The rows are the particle's own (at
    t_i + m dx, as a mirror of its row would be): a particle that slides along the face
    keeps a symmetric virtual lattice (no tangential force from rows fixed in space);
    on the fluid's rows, (r + ½) dx above the bed, they are the lattice continued."""
    n_c = int(np.ceil(float(h) / float(dx))) + 1
    m = int(np.ceil(float(h) / float(dx)))
    a = s[..., None, None] + (jnp.arange(n_c, dtype=s.dtype)[:, None] + 0.5) * dx
    b = -dx * jnp.arange(-m, m + 1, dtype=s.dtype)[None, :] + jnp.zeros_like(a)
    eta = t[..., None, None] - b  # height of the point above the bed, along the face
    r = jnp.sqrt(a * a + b * b)
    F = jnp.where(a > 0, kernel.f_ij(jnp.where(r > 0, r, h), h), 0.0) * (dx * dx)
    return a, b, F * jnp.clip(eta / dx + 0.5, 0.0, 1.0)


def _wall_geometry(iz, x, V, Vv, Va):
    """(a, b, V F) of :func:`_wall_points`, n̂, t̂, the face velocity v_w and
    acceleration a_w at the foot (linear between the vertices), and the foot's distance t
    [N] along the line from its lowest vertex, of points x [N, 2] for the line at vertices
    V [k, 2] moving at Vv, Va [k, 2]."""
    o = np.asarray(iz.order)
    V, Vv, Va = (q.astype(x.dtype)[o] for q in (V, Vv, Va))
    tv = V[-1] - V[0]
    t_hat = tv / jnp.sqrt(jnp.sum(tv * tv))
    n_hat = jnp.asarray(iz.normal, x.dtype)
    rel = x - V[0]
    s = rel @ n_hat - 0.5 * iz.width
    t = rel @ t_hat
    pts = _wall_points(iz.kernel, float(iz.h), float(iz.width), s, t)
    tk = (V - V[0]) @ t_hat
    lerp = lambda Q: jnp.stack([jnp.interp(t, tk, Q[:, 0]), jnp.interp(t, tk, Q[:, 1])], -1)  # noqa
    return pts, n_hat, t_hat, lerp(Vv), lerp(Va), t


def _virtual_pressure(iz, a, b, pres, rho, q_n, q_t, q_abs):
    """(p_j, φ_j) of the virtual points: Adami's (2012, eq. 27) extrapolation p_j = p_i +
    ρ_i q · (x_j − x_i), q = g + a_body − a_face, and the filled fraction φ_j of the
    point's cell below the extrapolated free surface, clip(p_j / (ρ_i |q| dx) + ½, 0, 1)
    (the virtual fluid ends where its pressure does: no virtual water above the real
    water next to the face)."""
    pj = pres[..., None, None] - rho[..., None, None] * (q_n[..., None, None] * a +
                                                         q_t[..., None, None] * b)
    den = rho * jnp.maximum(q_abs, 1e-6) * iz.width
    phi = jnp.clip(pj / den[..., None, None] + 0.5, 0.0, 1.0)
    return pj, phi


def wall_accel(iz, x, pres, rho, g, V, Vv, Va):
    """Acceleration [N, 2] of the fluid's missing kernel support behind the line: the part
    of the symmetric pressure sum −Σ m_j (p_i/ρ_i² + p_j/ρ_j²) ∇_i W_ij that the empty
    zone and the solid do not supply, over the virtual lattice of :func:`wall_sums` with
    V_j = dx², ρ_j = ρ_i, the extrapolated pressure p_j and the filled fraction φ_j of
    :func:`_virtual_pressure` (g [2]: gravity + body acceleration):
    −(1/ρ_i) Σ_j φ_j V_j (p_i + p_j) F_ij x_ij (in deep water, φ = 1: −(2 p_i/ρ_i) S +
    M (g − a_w) with the sums of :func:`wall_sums`)."""
    an, at, _, n_hat, t_hat = _wall_pairs(iz, x, pres, rho, g, V, Vv, Va)
    an, at = jnp.sum(an, axis=(-2, -1)), jnp.sum(at, axis=(-2, -1))
    return an[:, None] * n_hat[None] + at[:, None] * t_hat[None]


def _wall_pairs(iz, x, pres, rho, g, V, Vv, Va):
    """The terms of :func:`wall_accel` per virtual point: (a_n, a_t [N, n_c, n_r], the
    acceleration of particle i from virtual point j along n̂ and t̂; t_j [N, n_c, n_r], the
    point's distance along the line from its lowest vertex; n̂, t̂) — the pair forces whose
    reactions :func:`line_load` hands to the solid where they act."""
    (a, b, F), n_hat, t_hat, _, a_w, t = _wall_geometry(iz, x, V, Vv, Va)
    q = g[None, :2].astype(x.dtype) - a_w
    q_n, q_t = q @ n_hat, q @ t_hat
    pj, phi = _virtual_pressure(iz, a, b, pres, rho, q_n, q_t, jnp.sqrt(jnp.sum(q * q, -1)))
    w = phi * (pres[..., None, None] + pj) * F
    c = (-1.0 / rho)[..., None, None]
    return c * w * a, c * w * b, t[..., None, None] - b, n_hat, t_hat


def wall_drho(iz, x, v, rho, V, Vv, Va, pres=None, g=None):
    """dρ/dt [N] of the missing support in the continuity sum Σ m_j v_ij · ∇_i W_ij over
    the virtual lattice (slip: the normal velocity relative to the face), the points
    weighted by their filled fraction φ_j when the pressure and g are given:
    ρ_i ((v_i − v_w) · n̂) Σ_j φ_j V_j F_ij a_j."""
    (a, b, F), n_hat, _, v_w, a_w, _ = _wall_geometry(iz, x, V, Vv, Va)
    if pres is not None:
        q = g[None, :2].astype(x.dtype) - a_w
        _, phi = _virtual_pressure(iz, a, b, pres, rho, q @ n_hat, q @ jnp.asarray(
            _t_hat(iz, V, x.dtype)), jnp.sqrt(jnp.sum(q * q, -1)))
        F = F * phi
    return rho * ((v - v_w) @ n_hat) * jnp.sum(F * a, axis=(-2, -1))


def _t_hat(iz, V, dtype):
    o = np.asarray(iz.order)
    tv = V.astype(dtype)[o][-1] - V.astype(dtype)[o][0]
    return tv / jnp.sqrt(jnp.sum(tv * tv))


def _line_accel(x, V, p):
    from ..sph.physics.repulsion import lines_accel

    V = V.astype(x.dtype)
    return lines_accel(x, V[:-1], V[1:], p.lj_D.astype(x.dtype), p.lj_r0.astype(x.dtype))


def face_line_force(s, V, p, iz=None, cfg=None, Vv=None, Va=None):
    """Force [2] (float64) of the fluid on the virtual line at vertices V [k, 2] (moving at
    Vv, Va): the reaction −Σ_i m_i (a_LJ,i + a_wall,i) over fluid particles [N/m] (the
    wall term with ``iz``, an InteractionZone with ``wall_term``, and the SPHConfig
    ``cfg``)."""
    from ..sph import eos
    from ..sph.body import body_acceleration
    from ..sph.state import FLUID

    a = _line_accel(s.x, V, p)
    if iz is not None and iz.wall_term:
        pres = eos.pressure(cfg.eos, s.rho, p)
        g = p.g + body_acceleration(cfg.body_accel, s.t, p)
        z = jnp.zeros_like(V)
        a = a + wall_accel(iz, s.x, pres, s.rho, g, V, z if Vv is None else Vv,
                           z if Va is None else Va)
    m = jnp.where(s.kind == FLUID, s.mass, 0.0)
    return -jnp.sum(m[:, None].astype(jnp.float64) * a.astype(jnp.float64), 0)


def line_load(iz, ref_points, points, x, m, pres, rho, g, V, Vv, Va, lj_D, lj_r0):
    """The fluid's load on the solid as the reaction of the line terms, pair by pair:
    (F_q [nq, 2] forces [N/m] lumped at the face's Gauss points, F [2] their resultant).
    Each fluid particle i (x [N, 2], mass m [N], 0 for non-fluid rows, pressure, density,
    g [2] = gravity + body acceleration) pushes the line with −m_i a_LJ,i at its foot and,
    for every virtual point j of the wall term (``iz.wall_term``), with −m_i a_ij at the
    point's place along the face (t_j); each such force is split between the two Gauss
    points around where it acts in proportion to the distance (linear hat weights: the
    force and its moment are kept; one beyond the first / last point goes to it).
    ``points`` [nq, 2]: the Gauss points' current positions (on the face or on a line
    parallel to it), ``ref_points`` [nq, 2] (numpy) their reference ones (a static order
    along the face: it deforms by mm); V, Vv, Va [k, 2]: the line's vertices, their
    velocity and acceleration; lj_D, lj_r0: the repulsion (4.28).

    Newton's third law between the discrete fluid and the wall: the load on a structure is
    the sum of the fluid–boundary pair forces, the reaction of what the boundary does to
    the fluid (Bouscasse et al. 2013, J. Fluids Struct. 42: 112, for ghost particles;
    Fourey et al. 2017, Comput. Phys. Commun. 217: 66, SPH–FE coupling), so the fluid's
    force on the face and Σ_I f_I of :func:`nodal_forces` agree by construction (to the
    partition of unity of the MLS shape functions and round-off), whatever the lattice's
    kernel moments: a uniform p is reacted as p × its second moment, 0.974 at h = 2.6 dx,
    which a Shepard-normalised sample (5.10) does not see. The sample is then a read-out."""
    from ..sph.physics.repulsion import lines_accel

    f64 = lambda a: jnp.asarray(a).astype(jnp.float64)  # noqa: E731
    o = np.asarray(iz.order)
    Vs = f64(V)[o]
    tv = Vs[-1] - Vs[0]
    t_hat = tv / jnp.sqrt(jnp.sum(tv * tv))
    m = f64(m)
    Vx = V.astype(x.dtype)
    a_lj = lines_accel(x, Vx[:-1], Vx[1:], jnp.asarray(lj_D, x.dtype), jnp.asarray(lj_r0, x.dtype))
    forces = [-m[:, None] * f64(a_lj)]  # the repulsion, at the foot
    places = [(f64(x) - Vs[0]) @ t_hat]
    if iz.wall_term:
        an, at, tj, n_hat, th = _wall_pairs(iz, x, pres, rho, g, V, Vv, Va)
        mm = m[:, None, None]
        fn, ft = (-mm * f64(an)).reshape(-1), (-mm * f64(at)).reshape(-1)
        forces.append(fn[:, None] * f64(n_hat)[None] + ft[:, None] * f64(th)[None])
        places.append(f64(tj).reshape(-1))
    Fv = jnp.concatenate(forces, 0)
    T = jnp.concatenate(places, 0)
    vr = np.asarray(iz.vertices, float)[o]
    og = np.argsort(np.asarray(ref_points, float) @ (vr[-1] - vr[0]))
    tq = ((f64(points) - Vs[0]) @ t_hat)[og]  # ascending along the face
    nq = tq.shape[0]
    k = jnp.clip(jnp.searchsorted(tq, T) - 1, 0, nq - 2)
    fr = jnp.clip((T - tq[k]) / (tq[k + 1] - tq[k]), 0.0, 1.0)[:, None]
    Fq = jnp.zeros((nq, 2), jnp.float64).at[k].add((1.0 - fr) * Fv).at[k + 1].add(fr * Fv)
    return jnp.zeros_like(Fq).at[og].set(Fq), jnp.sum(Fv, 0)


def _state_line_load(model, s, p, V, Vv, Va, points):
    """:func:`line_load` of the SPH state s (params p: SPHParams) on the model's face."""
    from ..sph import eos
    from ..sph.body import body_acceleration
    from ..sph.state import FLUID

    cfg = model.cfg
    pres = eos.pressure(cfg.eos, s.rho, p)
    g = p.g + body_acceleration(cfg.body_accel, s.t, p)
    return line_load(model.izone, model.face.points, points, s.x,
                     jnp.where(s.kind == FLUID, s.mass, 0.0), pres, s.rho, g, V, Vv, Va,
                     p.lj_D, p.lj_r0)


def _face_state(model, cs, mats):
    """Vertices V [k, 2], their velocity and acceleration, and the sampling points, from
    the solid state relative to the initial equilibrium u_ref (the SPH lattice was built
    around the dam at rest under its static load)."""
    iz = model.izone
    du = cs.dyn.u - cs.u_ref
    kv = iz.vertex_kinematics(du, cs.dyn.v, nodes=mats.nodes)
    ka = iz.vertex_kinematics(cs.dyn.a, jnp.zeros_like(cs.dyn.a), nodes=mats.nodes)
    V = jnp.asarray(iz.vertices) + kv.u
    return V, kv.v, ka.u


def _sample_points(model, cs, mats, tau):
    """The sampling line τ after the cycle's start (the face at the predictor's constant
    acceleration, as the line the fluid saw)."""
    iz = model.izone
    kp = iz.point_kinematics(cs.dyn.u - cs.u_ref, cs.dyn.v, nodes=mats.nodes)
    ka = iz.point_kinematics(cs.dyn.a, jnp.zeros_like(cs.dyn.a), nodes=mats.nodes)
    return jnp.asarray(iz.sample_ref) + kp.u + tau * kp.v + 0.5 * tau * tau * ka.u, ka.u


def _sample(model, s, p, cand, pts, a_face=None, body=True):
    """Gauge pressure [m] (float64) on the sampling line from the candidate rows, the wet
    mask and a status (NaN -> Status.NAN). Seed (no wall term): 5.10 on the line at dx from
    the face. With the wall term (``izone.wall_term``) the points lie at the fluid's edge
    (dx/2 from the face: the end of the first column's cells, where the virtual lattice
    begins) and each particle's pressure is carried there by the momentum balance, Adami
    et al. (2012, eq. 27): q = g + a_body(t) − a_face, a_face the face acceleration at the
    point [m, 2] (:func:`make_izone_sampler`). The former read-out, 5.10 at dx carried dx/2
    along the normal, read the one-sided support's centroid ≈ 0.6 dx inside the fluid: p_d
    low by ≈ 0.6 dx ρ a_h."""
    from ..sph import eos
    from ..sph.body import body_acceleration

    n = s.x.shape[0]
    valid = cand < n
    c = jnp.minimum(cand, n - 1)
    f64 = lambda a: a.astype(jnp.float64)  # noqa: E731
    pr = eos.pressure(model.cfg.eos, s.rho[c], p.sph) - p.sph.p0
    iz = model.izone
    q = None
    if iz.wall_term:
        sp = jax.tree_util.tree_map(f64, p.sph)
        # at the set-up (body False) the state at rest (the gradient ρ a_h develops at the
        # face within dx/c0 after t0)
        g = sp.g + (body_acceleration(model.cfg.body_accel, f64(s.t), sp) if body else 0.0)
        a_f = jnp.zeros_like(pts) if a_face is None else f64(a_face)
        q = g[None, :2] - a_f
    val, wet, _ = make_izone_sampler(iz)(pts, f64(s.x[c]), f64(s.mass[c]),
                                         f64(s.rho[c]), f64(pr), valid, q)
    bad = jnp.where(jnp.all(jnp.isfinite(val)), 0, _NAN)
    return val, bad


def _flags(model, s, cand):
    from ..sph.state import FLUID
    from .sampling import candidates_exhausted

    out = candidates_exhausted(s.x.astype(jnp.float64), s.kind == FLUID, cand,
                               jnp.asarray(model.face_polyline), model.sample_radius)
    return jnp.where(out, _OVF, 0).astype(jnp.int32)


def _line_terms(iz, V0, Vv, Va, t0):
    """The moving virtual line as SPH particle terms: vertices at the rate evaluation's
    time t, V0 + Vv τ + Va τ²/2 with τ = t − t0 (the staggered predictor); the line
    repulsion (4.28) and, with ``iz.wall_term``, the missing-support terms of the momentum
    and continuity sums (:func:`wall_accel`, :func:`wall_drho`)."""
    from ..sph.physics import ParticleTerm

    def kin(I):
        dt_ = I.x.dtype
        tau = (I.t - t0).astype(dt_)
        V = V0.astype(dt_) + tau * Vv.astype(dt_) + 0.5 * tau * tau * Va.astype(dt_)
        return V, Vv.astype(dt_) + tau * Va.astype(dt_)

    def line(I, p):
        return _line_accel(I.x, kin(I)[0], p)

    def acc(I, p):
        V, W = kin(I)
        return wall_accel(iz, I.x, I.i["p"], I.i["rho"], I.g, V, W, Va.astype(I.x.dtype))

    def drho(I, p):
        V, W = kin(I)
        return wall_drho(iz, I.x, I.v, I.i["rho"], V, W, Va.astype(I.x.dtype), I.i["p"], I.g)

    out = (ParticleTerm("izone_face_line", "accel", line),)
    if iz.wall_term:
        out += (ParticleTerm("izone_wall_accel", "accel", acc, reads=("p", "rho")),
                ParticleTerm("izone_wall_drho", "drho", drho, reads=("p", "rho")))
    return out


def make_init(model, spec):
    """As :func:`mfjax.coupling.staggered.make_init` for the interaction-zone variant."""
    from ..efg.dynamics import DynState
    from ..sph.run import make_init as sph_init
    from .staggered import CoupledState, _initial_acceleration, _static_solver

    nq = model.n_gauss
    _ = model.cfg.kernel_scales  # host-side lattice constants (cached) before any trace
    V_ref = jnp.asarray(model.izone.vertices)
    z2 = jnp.zeros_like(V_ref)

    def init(s0, p, cand, mats):
        t0 = jnp.asarray(s0.t, jnp.float64)
        s = sph_init(model.cfg, spec, spec.n_head,
                     extra_terms=_line_terms(model.izone, V_ref, z2, z2, t0))(s0, p.sph)
        pts = jnp.asarray(model.izone.sample_ref)
        pf, bad = _sample(model, s, p, cand, pts, body=False)
        if model.izone.wall_term:
            # the static dam takes the load of the fluid at rest (gravity only), as the
            # reaction of the line terms (line_load); F the same resultant
            rest = p.sph._replace(body_amp=jnp.zeros_like(p.sph.body_amp))
            Fq, F = _state_line_load(model, s, rest, V_ref, z2, z2,
                                     jnp.asarray(model.face.points))
            f_face = nodal_forces(model.face, Fq, nodes=mats.nodes)
        else:
            f_face = traction_force(model.face, pf[:nq], nodes=mats.nodes)
            F = face_line_force(s, V_ref, p.sph, model.izone, model.cfg)
        g_only = (mats.m_lumped.reshape(-1, 2) * jnp.stack([0.0, -p.solid.g])[None]).reshape(-1)
        u0 = _static_solver(model, mats)(g_only + f_face)
        z = jnp.zeros_like(u0)
        dyn = DynState(u0, z, _initial_acceleration(model, mats, p, u0, f_face, t0), t0,
                       jnp.int32(0), jnp.int32(0), jnp.int32(-1))
        fb = force_balance(F, f_face)
        st = (s.status | bad | _flags(model, s, cand)).astype(jnp.int32)
        return CoupledState(s, dyn, u0, f_face, pf, F, fb.solid, fb.mismatch,
                            jnp.asarray(0.0), jnp.int32(0), st,
                            jnp.where(st != 0, 0, -1).astype(jnp.int32))

    return init


def make_cycle(model, spec):
    """As :func:`mfjax.coupling.staggered.make_cycle` (same ``prepare`` / ``cycle``
    signatures and records) for the interaction-zone variant."""
    from ..sph.run import make_step
    from .staggered import _guarded_cycle, _solid_prepare, _solid_update

    n_sub = int(model.substeps)
    nq = model.n_gauss
    _ = model.cfg.kernel_scales  # host-side lattice constants (cached) before any trace
    prepare = _solid_prepare(model)

    def live(cs, cache, ctx, p, cand):
        mats = ctx[0]
        s0 = cs.sph
        dt = jnp.asarray(p.sph.dt, s0.x.dtype)
        V0, Vv, Va = _face_state(model, cs, mats)
        t0 = jnp.asarray(s0.t, jnp.float64)
        # the step is built here because its line term closes over this cycle's traced
        # face kinematics (a term list is static; the closure keeps one compiled step)
        step = make_step(model.cfg, spec, spec.n_head,
                         extra_terms=_line_terms(model.izone, V0, Vv, Va, t0))

        def sub(carry, k):
            s, c = carry
            s, c = step(s, c, p.sph)
            tau = (k + 1).astype(jnp.float64) * dt.astype(jnp.float64)
            F = face_line_force(s, V0 + tau * Vv + 0.5 * tau * tau * Va, p.sph, model.izone,
                                model.cfg, Vv + tau * Va, Va)
            return (s, c), F

        (s1, cache1), F = jax.lax.scan(sub, (s0, cache), jnp.arange(n_sub))
        pts, a_pts = _sample_points(model, cs, mats, n_sub * dt.astype(jnp.float64))  # t_{n+1}
        pf, bad = _sample(model, s1, p, cand, pts, a_pts)
        if model.izone.wall_term:
            # the load is the line terms' reaction at the cycle's end, pair by pair
            # (line_load): Σ_I f_I is the last sub-step's line force by construction
            tau = n_sub * dt.astype(jnp.float64)
            Fq, F_end = _state_line_load(model, s1, p.sph, V0 + tau * Vv + 0.5 * tau * tau * Va,
                                         Vv + tau * Va, Va, pts[:nq])
            f_face = nodal_forces(model.face, Fq, nodes=mats.nodes)
            F = F.at[-1].set(F_end)
        else:
            f_face = traction_force(model.face, pf[:nq], nodes=mats.nodes)
        # the line force is read at each sub-step's end: θ_k = (k + 1)/n_sub
        new = _solid_update(model, ctx, cs, s1, f_face, pf, F, (np.arange(n_sub) + 1.0) / n_sub,
                            bad | _flags(model, s1, cand), p)
        return new, cache1

    return prepare, _guarded_cycle(model, live)
