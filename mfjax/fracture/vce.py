"""Energy release rate by virtual crack extension (seed §6.2.6, 6.44–6.46; Parks, Int. J.
Fract. 10 (1974) 487; Hellen, IJNME 9 (1975) 187): G = −dΠ/da, Π the total potential
energy of the discrete solution, a the length of one crack at one tip.

Π of the solved EFG system: the assembled system A x = b (stiffness with the symmetric
Lagrange-multiplier rows, or penalty terms) is the stationarity condition of
Π_L(x) = ½ xᵀA x − bᵀx, whose value at the solution is Π = −½ bᵀx (= ½ uᵀKu − fᵀu when the
essential conditions hold; a penalty adds a constant ½ α ∫ ū², which has no derivative in a).
The crack is extended by moving its tip vertex along the tip direction, either alone
(``domain = None``: nodes and quadrature points stay, only ``aux`` changes) or with the
discretisation around it (``domain = (r_in, r_out)``, :func:`perturb_domain`: nodes and
quadrature points x → x + δa q(x) e1, weights × det, deLorenzi, Int. J. Fract. 19 (1982)
183 — the discrete counterpart of the domain J integral). With the nodes fixed the
discrete Π(a) carries an oscillation with the period of the tip node spacing (the tip's
position relative to the nodes changes the approximation), so its local slope is not G
(measured −11.8 % with diffraction at h = W/20, +6.9 % at W/10); moving the nodes with
the tip removes it (−1.4 % at W/10): use ``domain``. Two ways to the derivative:

- ``method = "autodiff"``: jax.grad of Π with respect to the extension δa at 0, through the
  assembly (shape functions depend on the tip through the distance hook) and the sparse
  solve (its adjoint). Exact for the discrete Π and one forward + one reverse pass (about
  the cost of two solves). It needs Π differentiable in the tip position, i.e. a
  continuous modifier (:class:`Diffraction`, :class:`Transparency`): with
  :class:`Visibility` a node is either seen or hidden, Π(a) is a step function (it jumps
  each time the line from a node to a quadrature point sweeps past the tip) and its
  derivative is exactly 0 — refused with a ConfigError (measured in
  docs/validation/j_path_crosscheck.md).
- ``method = "central"``: (Π(a − δ) − Π(a + δ))/(2δ), two solves; O(δ²) for a smooth Π.
  With visibility it averages the jumps over ±δ (a secant of a step function: use δ of
  the order of the tip node spacing, not a small one).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..efg.problem import assemble_system, problem_aux
from ..errors import ConfigError, raise_on_failure
from .geometry import Cracks, tip_directions

VCE_METHODS = ("autodiff", "central")


class VCEResult(NamedTuple):
    """G [N/m] by virtual crack extension, Π [J/m] of the unextended crack, the method."""

    G: float
    Pi: float
    method: str


def _has_visibility(fn) -> bool:
    from .modifiers import Combined, Visibility

    if isinstance(fn, Combined):
        return any(_has_visibility(f) for f in fn.parts)
    return isinstance(fn, Visibility)


def potential_energy(problem, params, aux=None, nodes=None, samples=None, arrays=None):
    """Π = −½ bᵀx of the solved system of ``problem`` [J/m] and the solve status (traced;
    arguments as :func:`mfjax.efg.solve_static`). Differentiable in params, nodes, aux."""
    data, rhs, st, _ = assemble_system(problem, params, samples, nodes, aux, arrays)
    x, st2 = problem.solver(data, rhs)
    return -0.5 * jnp.dot(rhs, x), st | st2


def extend_tip(cracks: Cracks, crack: int, end: int, da):
    """The cracks with the vertex of end ``end`` (0 | 1) of crack ``crack`` moved by ``da``
    [m] (traced) along that tip's direction: the last segment grows by da (no new vertex)."""
    n = cracks.n_vertices[crack]
    j = 0 if end == 0 else n - 1
    d = tip_directions(cracks)[crack, end]
    v = cracks.vertices[crack, j]
    return cracks._replace(vertices=cracks.vertices.at[crack, j].set(v + da * d))


def perturb_domain(nodes, arrays, cracks: Cracks, crack: int, end: int, da, r_in, r_out):
    """The discretisation moved with the tip (deLorenzi's virtual extension): every node
    and domain quadrature point x → x + δa q(x) e1 with the "cubic" disc weight q of
    :func:`mfjax.fracture.sif.q_weight` about the tip (1 inside r_in, 0 beyond r_out), the
    weights × det(I + δa e1 ⊗ ∇q) = 1 + δa e1·∇q, the tip vertex by δa e1. Inside r_in the
    tip, its nodes and points translate together, so Π(δa) has no lattice-relative part.
    The disc must stay inside the body (boundary points are not moved). → (nodes, arrays,
    cracks)."""
    from .sif import q_weight

    tip = cracks.vertices[crack, 0 if end == 0 else cracks.n_vertices[crack] - 1]
    d = tip_directions(cracks)[crack, end]
    R = jnp.stack([d, jnp.stack([-d[1], d[0]])])

    def move(x):
        q, dq = q_weight((x - tip) @ R.T, r_in, r_out, "cubic", "disc")
        return x + da * q[..., None] * d, 1.0 + da * jnp.sum((dq @ R) * d, axis=-1)

    xn, _ = move(nodes)
    sh, stf = dict(arrays["shapes"]), dict(arrays["stiffness"])
    sh["x"], det = move(sh["x"])
    sh["w"] = sh["w"] * det
    stf["w"] = stf["w"] * det  # the same [chunks, points] layout (checked in make_vce)
    return xn, dict(arrays, shapes=sh, stiffness=stf), extend_tip(cracks, crack, end, da)


def make_vce(problem, crack: int = 0, end: int = 1, domain: tuple | None = None):
    """Compiled ``(pi, dpi)`` for ``problem``: ``pi(params, cracks, da, arrays) -> (Π,
    status)`` at the crack extended by ``da``, ``dpi(params, cracks, arrays) -> (Π, dΠ/da,
    status)`` at da = 0 (autodiff). ``arrays`` = ``problem.arrays`` (an argument, not a
    compiled constant). ``domain = (r_in, r_out)`` [m]: move nodes and quadrature with the
    tip (:func:`perturb_domain`); None: the tip alone, nodes fixed."""
    if end not in (0, 1):
        raise ConfigError("end", end, "0 or 1")
    if domain is not None:
        r_in, r_out = map(float, domain)
        if not (0.0 <= r_in < r_out):
            raise ConfigError("domain", domain, "(r_in, r_out) with 0 <= r_in < r_out [m]")
        a = problem.arrays
        if a["shapes"]["w"].shape != a["stiffness"]["w"].shape or not bool(
                jnp.all(a["shapes"]["w"] == a["stiffness"]["w"])):
            raise ConfigError("problem", "stiffness weights in another layout",
                              "the shapes' and stiffness' quadrature weights in one layout")

    def pi(params, cracks, da, arrays):
        if domain is None:
            return potential_energy(problem, params, extend_tip(cracks, crack, end, da),
                                    arrays=arrays)
        x, arr, cr = perturb_domain(jnp.asarray(problem.nodes), arrays, cracks, crack, end,
                                    da, r_in, r_out)
        return potential_energy(problem, params, cr, nodes=x, arrays=arr)

    def dpi(params, cracks, arrays):
        (val, st), g = jax.value_and_grad(lambda d: pi(params, cracks, d, arrays),
                                          has_aux=True)(jnp.float64(0.0))
        return val, g, st

    return jax.jit(pi), jax.jit(dpi)


def vce_release_rate(problem, params, cracks: Cracks | None = None, crack: int = 0,
                     end: int = 1, method: str = "autodiff", delta: float | None = None,
                     fns=None, domain: tuple | None = None) -> VCEResult:
    """Host: G = −dΠ/da at one tip (module docstring). ``delta`` [m]: the half step of
    ``method = "central"`` (required there). ``domain = (r_in, r_out)``: move the nodes and
    quadrature with the tip (:func:`perturb_domain`, the recommended form); None: the tip
    alone. ``fns``: a :func:`make_vce` pair to reuse (built with the same ``domain``).
    Raises SimulationError if a solve fails."""
    if method not in VCE_METHODS:
        raise ConfigError("method", method, f"one of {VCE_METHODS}")
    if method == "autodiff" and _has_visibility(problem.distance_fn):
        # Π(a) is a step function under visibility: its derivative is exactly 0, not −G
        # (with ``domain`` the pairs that translate together keep their visibility, but a
        # coarse node outside the disc still sees points near the tip: jumps remain)
        raise ConfigError("method", method, "'central' with delta ≈ the tip node spacing "
                          "for a Visibility modifier, or a continuous modifier "
                          "(Diffraction, Transparency) for 'autodiff'")
    cracks = problem_aux(problem, cracks)
    pi, dpi = make_vce(problem, crack, end, domain) if fns is None else fns
    arrays = problem.arrays
    if method == "autodiff":
        val, g, st = dpi(params, cracks, arrays)
        raise_on_failure(int(st), detail="virtual crack extension (autodiff)")
        return VCEResult(-float(g), float(val), method)
    if delta is None or not (math.isfinite(delta) and delta > 0):
        raise ConfigError("delta", delta, "> 0 [m] (half step of the central difference)")
    vals = []
    for d in (-delta, 0.0, delta):
        v, st = pi(params, cracks, jnp.float64(d), arrays)
        raise_on_failure(int(st), detail=f"virtual crack extension (δa = {d:g} m)")
        vals.append(float(v))
    return VCEResult((vals[0] - vals[2]) / (2.0 * delta), vals[1], method)
