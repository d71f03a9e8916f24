"""Viscous terms: Monaghan's artificial viscosity Π_ij (4.21–4.23, a ∇W coefficient, with
μ_ij for the time-step criterion 4.42) and the Morris laminar operator (4.17 / Morris,
Fox & Zhu 1997). Both use the no-slip ghost velocity of walls ("vv")."""
from __future__ import annotations

from .. import terms as T
from .base import PairTerm


def make_monaghan(cfg) -> PairTerm | None:
    if "monaghan" not in cfg.viscosity:
        return None
    hs = cfg.h_smooth

    def pair(P, p, _):
        pi, mu = T.monaghan_pi(P.vv_ij, P.x_ij, P.r2, 0.5 * (P.i["c"] + P.j["c"]),
                               0.5 * (P.i["rho"] + P.j["rho"]), hs, p.alpha, p.beta)
        return T.viscous_coef(P.j["m"], pi), mu

    # wall_artificial_viscosity False: fluid pairs only (walls free-slip for Π)
    return PairTerm("monaghan", "grad_coef", pair, reads=("m", "vv", "c", "rho"),
                    pairs="all" if cfg.wall_artificial_viscosity else "fluid", mu_max=True)


def make_laminar(cfg) -> PairTerm | None:
    if "laminar" not in cfg.viscosity:
        return None

    def pair(P, p, _):
        return T.laminar_morris(P.j["m"], P.i["rho"], P.j["rho"], p.nu, P.vv_ij, P.F)

    return PairTerm("laminar", "accel", pair, reads=("m", "vv", "rho"))
