"""EFG side of the fluid–structure interface (seed ch. 5: 5.3, 5.7, 5.9; §5.2).

The wetted face Γ_w is a polyline on the boundary of the solid polygon. Three operations
meet the SPH side there, all pure and jit-able (host set-up once):

(a) **Load** — the fluid pressure p at the face's boundary Gauss points x_q (where the SPH
    side interpolates it, seed 5.7 ``P_n = Σ_j p_j m_j W_nj / ρ_j``, e.g. with
    :func:`mfjax.sph.probes.pressure_probe` at :attr:`WettedFace.points`) becomes the
    traction t = −p n (5.3; n the outward normal of the solid) and is integrated into
    nodal forces (5.9, the natural-BC term of 3.39)::

        f_I = Σ_q w_q Φ_I(x_q) (−p_q n_q)                       → f_ext [2N] (dof 2I + i)

    linear in p, differentiable in p, the node positions and the distance hook's aux.
    This is the EFG problem's own :class:`~mfjax.efg.bcs.Pressure` mechanism (a
    :class:`~mfjax.efg.boundary.BoundarySet` and :func:`~mfjax.efg.boundary.add_tractions`),
    only returned as a force vector instead of being assembled into one solve, so that a
    dynamic step (:class:`mfjax.efg.dynamics.NewmarkIntegrator`) or a quasi-static solve
    (:func:`mfjax.efg.dynamics.make_quasi_static`) can take it as ``f_ext``.
(b) **Kinematics** — u and v of the face at given points (the hybrid / wall particles of
    the SPH side, in their reference positions X_p) from the MLS shape functions:
    u(X_p) = Σ_I Φ_I(X_p) û_I, v(X_p) = Σ_I Φ_I(X_p) v̂_I (3.15); the particles move to
    X_p + u(X_p).
(c) **Force balance** — the resultant the fluid applies, F_f (from the SPH side, or the
    quadrature Σ_q w_q t_q of the sampled field), against the resultant the solid receives,
    F_s = Σ_I f_I; also the moment about the origin, Σ_I x_I × f_I. With complete MLS
    shape functions Σ_I Φ_I = 1 and Σ_I Φ_I x_I = x (linear reproduction), so F_s and its
    moment equal the quadrature resultant and moment of the sampled traction to
    round-off: a mismatch against F_f is then the sampling/transfer error of the fluid
    side, which is what the coupled run reports at every output step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from ..efg.bcs import Pressure
from ..efg.boundary import BoundarySet, add_tractions, orient_normals
from ..efg.geometry import as_polygon, distance_to_boundary
from ..efg.quadrature import boundary_quadrature
from ..errors import ConfigError
from ..mls.shape import make_shape_functions
from ..mls.support import support_neighbors

__all__ = ["WettedFace", "FaceKinematics", "ForceBalance", "build_wetted_face",
           "traction_force", "nodal_forces", "fluid_resultant", "solid_resultant", "force_balance",
           "make_face_kinematics"]


class _UnitLoad(NamedTuple):
    load_scale: float = 1.0  # the only field traction_values reads


@dataclass(frozen=True, eq=False)
class WettedFace:
    """Static data of a wetted face (build with :func:`build_wetted_face`).

    polyline ``[k, 2]`` [m]; points ``[nq, 2]`` boundary Gauss points [m] (where the
    fluid pressure is sampled); weights ``[nq]`` [m]; normals ``[nq, 2]`` outward unit
    normals of the solid; n_nodes: N of the EFG problem. Hash = identity (a static
    argument of jitted callers).
    """

    polyline: np.ndarray
    points: np.ndarray
    weights: np.ndarray
    normals: np.ndarray
    n_nodes: int
    bset: BoundarySet = field(repr=False)
    problem: object = field(repr=False)
    phi_fn: Callable = field(repr=False)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])


def build_wetted_face(problem, polyline, body, ds: Optional[float] = None, order: int = 4,
                      tol: float = 1e-9) -> WettedFace:
    """Host set-up of the wetted face ``polyline [k, 2]`` of the solid ``body`` polygon.

    ds: Gauss piece length [m] (default: the median MLS node spacing of the problem, the
    spacing of its own boundary rules); order: Gauss points per piece (seed §3.5: 4).
    Every vertex and every segment midpoint must lie on the body's boundary (within
    ``tol`` × the body size); normals point out of the body whatever the travel direction.
    """
    poly = as_polygon(body, "body")
    pl = np.asarray(polyline, float)
    if pl.ndim != 2 or pl.shape[1] != 2 or len(pl) < 2 or not np.all(np.isfinite(pl)):
        raise ConfigError("wetted_face.polyline", f"shape {pl.shape}", "[k >= 2, 2] finite")
    size = float(np.ptp(poly, axis=0).max())
    probe = np.concatenate([pl, 0.5 * (pl[1:] + pl[:-1])], 0)
    off = distance_to_boundary(probe, poly)
    if np.any(off > tol * size):
        bad = probe[int(np.argmax(off))].tolist()
        raise ConfigError("wetted_face.polyline", f"point {bad} off the body boundary by "
                          f"{float(off.max()):.3g} m", "vertices and segments on the body's edges")
    if ds is None:
        from ..efg.problem import _nearest_spacing
        ds = float(np.median(_nearest_spacing(problem.nodes)))
    if not (np.isfinite(ds) and ds > 0):
        raise ConfigError("wetted_face.ds", ds, "> 0 [m]")
    bq = boundary_quadrature(pl, ds, order)
    # a natural-BC set of the problem's kind (support lists with its margin) whose samples
    # are given at its own Gauss points (interp None: no [nq, nq] identity matrix)
    radii = problem.support * (1.0 + problem.nbr_margin)
    spec = Pressure(pl, samples_at=bq.x, name="interface", ds=ds, order=order)
    sets = [BoundarySet(quad=bq, idx=support_neighbors(bq.x, problem.nodes, radii), spec=spec)]
    orient_normals(poly, sets)
    b = sets[0]
    if np.any(b.idx[:, 0] == problem.n_nodes):
        bad = b.quad.x[int(np.nonzero(b.idx[:, 0] == problem.n_nodes)[0][0])].tolist()
        raise ConfigError("wetted_face.polyline", f"Gauss point {bad} in no node's support",
                          "a face covered by the EFG nodes' supports")
    phi_fn = make_shape_functions(problem.basis, problem.weight, derivatives=0,
                                  distance_fn=problem.distance_fn)
    return WettedFace(polyline=pl, points=b.quad.x, weights=b.quad.w, normals=b.quad.normal,
                      n_nodes=problem.n_nodes, bset=b, problem=problem, phi_fn=phi_fn)


def _phi(face: WettedFace, points, idx, nodes, aux):
    prob = face.problem
    nodes = jnp.asarray(prob.nodes) if nodes is None else nodes
    aux = prob.aux if aux is None else aux
    return face.phi_fn(jnp.asarray(points), nodes, jnp.asarray(prob.support),
                       jnp.asarray(idx), aux)


def traction_force(face: WettedFace, p, nodes=None, aux=None):
    """(a) Nodal forces ``f_ext [2N]`` [N] of the pressure ``p [nq]`` [Pa] at
    ``face.points``: f_I = Σ_q w_q Φ_I(x_q)(−p_q n_q) (5.3, 5.9). Linear in p;
    differentiable in p, ``nodes [N, 2]`` and ``aux`` (the problem's distance hook data)."""
    p = jnp.asarray(p)
    if p.shape != (face.n_points,):
        raise ConfigError("p", f"shape {p.shape}", f"[{face.n_points}] (one per Gauss point)")
    b = face.bset
    sd = _phi(face, b.quad.x, b.idx, nodes, aux)
    f = jnp.zeros((face.n_nodes + 1, 2), p.dtype)
    f = add_tractions(f, [b], lambda _b: sd.phi, _UnitLoad(), {"interface": p})
    return f[:face.n_nodes].reshape(-1)


def nodal_forces(face, Fq, nodes=None):
    """Nodal forces f_ext [2N] of point forces Fq [nq, 2] [N/m] at the face's Gauss points,
    f_I = Σ_q Φ_I(x_q) F_q (the discrete form of 5.9 for a traction given as forces; with
    Σ_I Φ_I = 1, Σ_I f_I = Σ_q F_q)."""
    b = face.bset
    sd = _phi(face, b.quad.x, b.idx, nodes, None)
    f = jnp.zeros((face.n_nodes + 1, 2), Fq.dtype)
    f = f.at[jnp.asarray(b.idx)].add(sd.phi[..., None].astype(Fq.dtype) * Fq[:, None, :])
    return f[:face.n_nodes].reshape(-1)


def fluid_resultant(face: WettedFace, p):
    """Resultant of the sampled traction by the face quadrature: (F [2] [N/m],
    M_z [] [N m/m] about the origin) = (Σ w t, Σ w (x × t)), t = −p n."""
    t = -jnp.asarray(p)[:, None] * jnp.asarray(face.normals)
    w = jnp.asarray(face.weights)
    x = jnp.asarray(face.points)
    F = jnp.sum(w[:, None] * t, 0)
    M = jnp.sum(w * (x[:, 0] * t[:, 1] - x[:, 1] * t[:, 0]))
    return F, M


def solid_resultant(face_or_nodes, f_ext):
    """Resultant the solid receives: (Σ_I f_I [2], Σ_I x_I × f_I []) for nodal forces
    ``f_ext [2N]`` and the node positions (a :class:`WettedFace` or ``[N, 2]``). The
    moment is exact for shape functions with linear completeness (Σ Φ_I x_I = x)."""
    x = face_or_nodes.problem.nodes if isinstance(face_or_nodes, WettedFace) else face_or_nodes
    x = jnp.asarray(x)
    f = jnp.reshape(f_ext, (-1, 2))
    return jnp.sum(f, 0), jnp.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0])


class ForceBalance(NamedTuple):
    """fluid [2], solid [2] resultants [N/m]; mismatch [] = |fluid − solid| / |fluid|
    (absolute |fluid − solid| where the fluid resultant is 0)."""

    fluid: jax.Array
    solid: jax.Array
    mismatch: jax.Array


def force_balance(fluid_force, f_ext) -> ForceBalance:
    """(c) Interface force balance: the fluid side's resultant ``fluid_force [2]`` (e.g.
    the sum of the loads the SPH particles put on the wall particles, or
    :func:`fluid_resultant`) against Σ_I f_I of ``f_ext [2N]``."""
    ff = jnp.asarray(fluid_force)
    fs = jnp.sum(jnp.reshape(f_ext, (-1, 2)), 0)
    d = jnp.sqrt(jnp.sum((ff - fs) ** 2))
    nf2 = jnp.sum(ff ** 2)
    ok = nf2 > 0
    nf = jnp.sqrt(jnp.where(ok, nf2, 1.0))  # clamp before the sqrt: NaN-free gradient
    return ForceBalance(ff, fs, jnp.where(ok, d / nf, d))


class FaceKinematics(NamedTuple):
    """u, v ``[n, 2]`` [m], [m/s] at the points; status ``[n]`` int32 (MLS flags)."""

    u: jax.Array
    v: jax.Array
    status: jax.Array


def make_face_kinematics(problem, points):
    """(b) ``kinematics(u_hat, v_hat, nodes=None, aux=None) -> FaceKinematics`` at fixed
    reference ``points [n, 2]`` [m] (hybrid / wall particles; may lie a few rows behind
    the face, inside the supports). u_hat, v_hat: nodal parameters ``[N, 2]`` or ``[2N]``
    (a StaticSolution's u, a DynState's u and v). Support lists are built once here
    (radii with the problem's margin); jit-able, differentiable in u_hat, v_hat, nodes,
    aux. A point no node covers raises ConfigError here; a singular moment matrix is
    flagged in ``status``."""
    p = np.asarray(points, float).reshape(-1, 2)
    if p.shape[0] == 0:
        raise ConfigError("points", "empty", "at least one point")
    idx = support_neighbors(p, problem.nodes, problem.support * (1.0 + problem.nbr_margin))
    N = problem.n_nodes
    if np.any(idx[:, 0] == N):
        bad = p[int(np.nonzero(idx[:, 0] == N)[0][0])].tolist()
        raise ConfigError("points", f"point {bad} in no node's support",
                          "points covered by the EFG nodes' supports")
    phi_fn = make_shape_functions(problem.basis, problem.weight, derivatives=0,
                                  distance_fn=problem.distance_fn)
    px, pidx, supp = jnp.asarray(p), jnp.asarray(idx), jnp.asarray(problem.support)

    def kinematics(u_hat, v_hat, nodes=None, aux=None) -> FaceKinematics:
        nd = jnp.asarray(problem.nodes) if nodes is None else nodes
        sd = phi_fn(px, nd, supp, pidx, problem.aux if aux is None else aux)

        def at(a):
            a = jnp.reshape(a, (N, 2))
            ap = jnp.concatenate([a, jnp.zeros((1, 2), a.dtype)], 0)[pidx]  # [n, K, 2]
            return jnp.einsum("nk,nki->ni", sd.phi, ap)

        return FaceKinematics(at(u_hat), at(v_hat), sd.status)

    return kinematics
