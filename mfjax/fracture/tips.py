"""Crack-tip parameters of an EFG solution: the interaction-integral rule placed at every
tip, filled with σ and ∇u of the cracked approximation (the problem's distance hook with
the traced crack arrays), → K_I, K_II, J per tip (seed 6.61–6.68, 6.50).

``make_tip_sif(problem, cracks, r_out)`` builds, on the host, the static support lists of
the rule's points for the tips of ``cracks`` (radii (1 + margin)·d_I plus ``slack`` so the
tips may move by ``slack`` — a finite-difference step, a derivative — without new lists)
and returns a pure, jit-able, differentiable ``sif(u, params, cracks) -> TipSIF``.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..efg.material import elasticity_matrix
from ..errors import ConfigError
from ..mls.support import support_neighbors
from .geometry import Cracks, tip_directions, tip_mask, tip_positions
from .sif import interaction_integral, ring_quadrature_local


class TipSIF(NamedTuple):
    """Per active tip (order of ``tips``): K_I, K_II [Pa√m], J [N/m], status [int32]."""

    K_I: jax.Array
    K_II: jax.Array
    J: jax.Array
    status: jax.Array
    tips: tuple  # static ((crack, end), ...)


def active_tips(cracks: Cracks) -> tuple:
    m = np.asarray(tip_mask(cracks))
    return tuple((int(c), int(e)) for c, e in zip(*np.nonzero(m)))


def make_tip_sif(problem, cracks: Cracks, r_out: float, n_r: int = 4, n_theta: int = 16,
                 order: int = 6, slack: float | None = None, q_profile: str = "cubic"):
    """Interaction integral over the disc of radius ``r_out`` [m] at every tip of
    ``cracks`` (host set-up; see module docstring). ``slack`` defaults to r_out/4."""
    if not (np.isfinite(r_out) and r_out > 0):
        raise ConfigError("r_out", r_out, "> 0 [m]")
    tips = active_tips(cracks)
    if not tips:
        raise ConfigError("cracks", "no tip", "at least one crack end marked as a tip")
    loc, w = ring_quadrature_local(0.0, r_out, n_r=n_r, n_theta=n_theta, order=order)
    slack = 0.25 * r_out if slack is None else float(slack)
    tp = np.asarray(tip_positions(cracks))
    td = np.asarray(tip_directions(cracks))
    idx = []
    for c, e in tips:
        R = np.stack([td[c, e], [-td[c, e, 1], td[c, e, 0]]])  # rows e1, e2
        pts = tp[c, e] + loc @ R
        idx.append(support_neighbors(pts, problem.nodes,
                                     problem.support * (1.0 + problem.nbr_margin) + slack))
    K = max(i.shape[1] for i in idx)
    N = problem.nodes.shape[0]
    idx = np.stack([np.pad(i, ((0, 0), (0, K - i.shape[1])), constant_values=N) for i in idx])
    loc_j, w_j, idx_j = jnp.asarray(loc), jnp.asarray(w), jnp.asarray(idx)
    supp = jnp.asarray(problem.support)

    def sif(u, params, cracks: Cracks, nodes=None) -> TipSIF:
        nodes_ = jnp.asarray(problem.nodes) if nodes is None else nodes
        P = tip_positions(cracks)
        Dn = tip_directions(cracks)
        D = elasticity_matrix(params.E, params.nu, problem.plane)
        up = jnp.concatenate([u, jnp.zeros((1, 2), u.dtype)], 0)
        out = []
        for k, (c, e) in enumerate(tips):
            tip, d = P[c, e], Dn[c, e]
            e2 = jnp.stack([-d[1], d[0]])
            pts = tip + loc_j[:, :1] * d + loc_j[:, 1:] * e2
            sd = problem.shape_fn(pts, nodes_, supp, idx_j[k], cracks)
            uk = up[idx_j[k]]
            grad = jnp.einsum("nkj,nki->nij", sd.dphi, uk)
            eps = jnp.stack([grad[:, 0, 0], grad[:, 1, 1], grad[:, 0, 1] + grad[:, 1, 0]], -1)
            tpar = interaction_integral(pts, w_j, eps @ D.T, grad, tip, d, 0.0, r_out,
                                        params.E, params.nu, problem.plane,
                                        q_profile=q_profile)
            out.append((tpar.K_I, tpar.K_II, tpar.J, jax.lax.reduce(sd.status, np.int32(0), jax.lax.bitwise_or, (0,))))
        KI, KII, J, st = (jnp.stack(v) for v in zip(*out))
        return TipSIF(KI, KII, J, st, tips)

    return sif
