"""Validation ``timoshenko``: EFG cantilever with parabolic end shear vs the exact
Timoshenko & Goodier solution (seed §3.6, eqs. 3.57–3.60 with errata; reference module
:mod:`mfjax.validation.references.timoshenko_beam`).

Setup (Belytschko, Lu & Gu 1994; seed): L = 48 m, D = 12 m, E = 3e7 Pa, ν = 0.3, P = 1000 N,
plane stress. Exact displacements prescribed on x = 0 with Lagrange multipliers (linear
Lagrange polynomials, 3.31–3.42), exact parabolic traction on x = L, free top and bottom.
Regular (nx × ny with nx − 1 = 4 (ny − 1)) and randomly perturbed nodes (interior nodes
moved by U(−0.2, 0.2)·h), linear and quadratic bases, cubic-spline weight (3.29); background
cells of edge h with the library's default Gauss rule of each basis for the convergence study
(:func:`mfjax.efg.quadrature.default_order`: 4×4 linear, 6×6 quadratic). The seed's 4×4 rule (kept for the
seed-like rows) is too weak for the quadratic basis: measured at 65 × 17 nodes its energy
error is 8.8e-4 against 5.5e-4 with 6×6 (and 5.5e-4 with 4×4 on cells of h/2), and with 4×4
the quadratic rate stalls (8.8e-4 → 6.3e-4 from 1105 to 4257 nodes) — quadrature error, not
approximation error. Errors are measured with an independent 8×8 Gauss rule on cells of h:

    e_L2 = ‖u − u^h‖_L2 / ‖u‖_L2,   e_E = sqrt(∫(ε − ε^h)ᵀ D (ε − ε^h) dΩ / (2 U_exact)).

Rates are least-squares slopes of log e vs log h.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import CaseResult, register
from ..references import timoshenko_beam as tb

L_BEAM, D_BEAM, E_BEAM, NU_BEAM, P_BEAM = 48.0, 12.0, 3.0e7, 0.3, 1000.0


def beam_of(params) -> tb.TimoshenkoBeam:
    """Exact-solution data for traced params (P scaled by ``params.load_scale``)."""
    return tb.TimoshenkoBeam(L_BEAM, D_BEAM, params.E, params.nu, P_BEAM * params.load_scale,
                             "stress")


def _traction(x, params):
    # the problem multiplies tractions by load_scale itself
    return tb.end_traction(beam_of(params), x) / params.load_scale


def _ubar(x, params):
    return tb.displacement(beam_of(params), x)


def timoshenko_problem(nx: int, ny: int, basis: str = "quadratic", perturb: float = 0.0,
                       seed: int = 0, method: str = "lagrange", order: int | None = None,
                       cell_factor: float = 1.0, alpha=None, nbr_margin: float = 0.02,
                       distance_fn=None, aux=None):
    """EFG model of the beam: (problem, nodes, quad). Cells of edge ``cell_factor · h``
    with the library's default Gauss rule for the basis (``order`` None) or
    ``order × order``; ``distance_fn``/``aux``: an MLS distance hook and its data."""
    from ...efg import (Dirichlet, Traction, build_problem, domain_quadrature, grid_nodes,
                        rectangle)

    lo, hi = (0.0, -D_BEAM / 2), (L_BEAM, D_BEAM / 2)
    nodes = grid_nodes(lo, hi, nx, ny, perturb=perturb, seed=seed)
    hx = L_BEAM / (nx - 1)
    hy = D_BEAM / (ny - 1)
    cell = cell_factor * min(hx, hy)
    quad = domain_quadrature(rectangle(lo, hi), cell, order, basis=basis)
    tip = Traction(np.array([[L_BEAM, -D_BEAM / 2], [L_BEAM, D_BEAM / 2]]), value=_traction,
                   ds=hy)
    root = Dirichlet(np.array([[0.0, D_BEAM / 2], [0.0, -D_BEAM / 2]]), "xy", value=_ubar,
                     ds=hy)
    prob = build_problem(nodes, quad, [tip], [root], basis=basis, plane="stress",
                         method=method, alpha=alpha, nbr_margin=nbr_margin,
                         distance_fn=distance_fn, aux=aux)
    return prob, nodes, quad


def timoshenko_errors(prob, sol, params, h: float, order: int = 8):
    """(relative L2 displacement error, relative energy-norm error) on an independent
    ``order × order`` Gauss rule with cells of edge h."""
    from ...efg import domain_quadrature, make_evaluator, rectangle

    q = domain_quadrature(rectangle((0.0, -D_BEAM / 2), (L_BEAM, D_BEAM / 2)), h, order)
    beam = beam_of(params)
    fl = make_evaluator(prob, q.x)(sol.u, params)
    ue = np.asarray(tb.displacement(beam, q.x))
    de = np.asarray(fl.strain) - np.asarray(tb.strain(beam, q.x))
    dsig = np.asarray(fl.stress) - np.asarray(tb.stress(beam, q.x))
    du = np.asarray(fl.u) - ue
    e_l2 = np.sqrt(np.sum(q.w * np.sum(du ** 2, 1)) / np.sum(q.w * np.sum(ue ** 2, 1)))
    e_en = np.sqrt(np.sum(q.w * np.sum(de * dsig, 1)) / (2.0 * float(tb.strain_energy(beam))))
    return float(e_l2), float(e_en)


def run_one(ny: int, basis: str, perturb: float = 0.0, seed: int = 0, nx: int | None = None,
            method: str = "lagrange", order: int | None = None):
    """Solve one configuration (the default Gauss rule of the basis, or ``order`` ×
    ``order`` per cell); returns a dict row."""
    import jax

    from ...efg import ElasticParams, solve_static
    from ...errors import raise_on_failure

    nx = 4 * (ny - 1) + 1 if nx is None else nx
    t0 = time.perf_counter()
    prob, nodes, quad = timoshenko_problem(nx, ny, basis, perturb, seed, method, order=order)
    order = int(round(np.sqrt(quad.group))) if order is None else order
    t_build = time.perf_counter() - t0
    params = ElasticParams(E=E_BEAM, nu=NU_BEAM)
    solve = jax.jit(lambda p: solve_static(prob, p))
    t0 = time.perf_counter()
    sol = jax.block_until_ready(solve(params))
    t_first = time.perf_counter() - t0
    raise_on_failure(sol.status, detail=f"timoshenko ny={ny} {basis}")
    t0 = time.perf_counter()
    sol = jax.block_until_ready(solve(params))
    t_solve = time.perf_counter() - t0
    h = min(L_BEAM / (nx - 1), D_BEAM / (ny - 1))
    e_l2, e_en = timoshenko_errors(prob, sol, params, h)
    return dict(nx=nx, ny=ny, n=nodes.n, nq=quad.n, h=h, basis=basis, perturb=perturb, order=order,
                e_l2=e_l2, e_en=e_en, t_build=t_build, t_first=t_first, t_solve=t_solve)


def fitted_rate(h, e) -> float:
    """Least-squares slope of log e against log h."""
    return float(np.polyfit(np.log(np.asarray(h)), np.log(np.asarray(e)), 1)[0])


def _figure(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.8))
    for (basis, pert), mk in zip(sorted({(r["basis"], r["perturb"]) for r in rows}),
                                 ["o-", "s--", "^-", "v--"]):
        rr = [r for r in rows if r["basis"] == basis and r["perturb"] == pert]
        h = [r["h"] for r in rr]
        lab = f"{basis}, {'perturbed' if pert else 'regular'}"
        ax[0].loglog(h, [r["e_l2"] for r in rr], mk, label=lab)
        ax[1].loglog(h, [r["e_en"] for r in rr], mk, label=lab)
    for a, t in zip(ax, ["relative L2 displacement error", "relative energy-norm error"]):
        a.set_xlabel("nodal spacing h [m]")
        a.set_title(t)
        a.grid(True, which="both", alpha=0.3)
        a.invert_xaxis()
    ax[1].axhline(1e-3, color="k", lw=0.8, ls=":")
    ax[0].legend(fontsize=8)
    from ...io.figures import _save

    _save(fig, path, dpi=110)


@register("timoshenko")
def run(quick: bool = False) -> CaseResult:
    """Convergence study (≥ 4 densities × {regular, perturbed} × {linear, quadratic}) plus
    the seed's own model (191 nodes, 4×4 Gauss) as a comparison row."""
    nys = [3, 5, 9, 17] if quick else [5, 9, 17, 33]
    rows = []
    for basis in ("linear", "quadratic"):
        for pert in (0.0, 0.2):
            for ny in nys:
                rows.append(run_one(ny, basis, pert, seed=1))
    # seed §3.6: 191 nodes = 19 × ... the seed does not give the layout; 191 is prime, so the
    # closest regular layout of that size is used: 27 × 7 = 189 nodes (h = 1.85 m × 2 m).
    seed_row = run_one(7, "linear", 0.0, nx=27, order=4)
    seed_row_q = run_one(7, "quadratic", 0.0, nx=27, order=4)

    rates = {}
    for basis in ("linear", "quadratic"):
        for pert in (0.0, 0.2):
            rr = [r for r in rows if r["basis"] == basis and r["perturb"] == pert]
            key = f"{basis}_{'perturbed' if pert else 'regular'}"
            rates[key] = (fitted_rate([r["h"] for r in rr], [r["e_l2"] for r in rr]),
                          fitted_rate([r["h"] for r in rr], [r["e_en"] for r in rr]))
    quad_rows = [r for r in rows if r["basis"] == "quadratic" and r["n"] <= 5000]
    best_en = min(r["e_en"] for r in quad_rows)
    finest = max(rows, key=lambda r: r["n"])

    fig_path = Path(__file__).resolve().parents[3] / "docs" / "validation" / "timoshenko_convergence.png"
    _figure(rows, fig_path)
    md = ["### Convergence (EFG, cubic-spline weight, the default Gauss rule of the basis on "
          "cells of edge h: 4×4 linear, 6×6 quadratic (seed-like rows: 4×4), "
          "exact u on x = 0 by Lagrange multipliers)", "",
          "| basis | nodes | nx × ny | h [m] | quad. pts | e_L2 | e_energy | solve [s] |",
          "|---|---|---|---|---|---|---|---|"]
    for r in rows + [dict(seed_row, basis="linear (seed-like)"),
                     dict(seed_row_q, basis="quadratic (seed-like)")]:
        kind = r["basis"] + (", perturbed" if r["perturb"] else "")
        md.append(f"| {kind} | {r['n']} | {r['nx']} × {r['ny']} | {r['h']:.3g} | {r['nq']} | "
                  f"{r['e_l2']:.3e} | {r['e_en']:.3e} | {r['t_solve']:.2f} |")
    md += ["", "Fitted log–log rates (expected ≈ p + 1 in L2 and p in energy for basis "
           "degree p):", "", "| basis / nodes | L2 rate | energy rate |", "|---|---|---|"]
    for k, (a, b) in rates.items():
        md.append(f"| {k} | {a:.2f} | {b:.2f} |")
    md += ["", "The seed's own model (§3.6: 191 nodes, 4×4 Gauss) has no published layout; the "
           "rows marked *seed-like* use 27 × 7 = 189 regular nodes.", "",
           f"![convergence](validation/{fig_path.name})", ""]

    metrics = {
        "energy_error_quadratic_le5000": best_en,
        "l2_error_finest_quadratic": min(r["e_l2"] for r in quad_rows),
        "rate_l2_linear_regular_min": rates["linear_regular"][0],
        "rate_energy_linear_regular_min": rates["linear_regular"][1],
        "rate_l2_quadratic_regular_min": rates["quadratic_regular"][0],
        "rate_energy_quadratic_regular_min": rates["quadratic_regular"][1],
        "rate_energy_quadratic_perturbed_min": rates["quadratic_perturbed"][1],
        "seed_model_energy_error": seed_row["e_en"],
    }
    thresholds = {"energy_error_quadratic_le5000": 1e-3,
                  "rate_energy_linear_regular_min": 0.8,
                  "rate_energy_quadratic_regular_min": 1.6}
    return CaseResult(case="timoshenko",
                      reference="Timoshenko & Goodier (1970) §21 exact cantilever; seed §3.6 "
                                "(3.57–3.60, errata); Belytschko, Lu & Gu (1994)",
                      metrics=metrics, thresholds=thresholds, n_particles=finest["n"],
                      extra={"markdown": "\n".join(md), "rows": rows, "rates": rates})
