"""Fracture studies written to docs/validation/ (issue 14 §2 cross-checks, §5 convergence).

Usage:  PYTHONPATH=. python3 scripts/fracture_studies.py crosscheck    # -> j_path_crosscheck.md
        PYTHONPATH=. python3 scripts/fracture_studies.py convergence   # -> inclined_crack_convergence.md/.png
        (--quick: fewer / coarser runs, for a smoke test; --json PATH: raw rows)

crosscheck: the energy release rate of one EFG solution by every route in mfjax.fracture —
interaction integral (K_I² + K_II²)/E', domain J (6.50), contour J (6.39) on circles and
squares, displacement extrapolation (6.42), virtual crack extension G = −dΠ/da (6.44–6.46,
central differences and autodiff) — on the edge-cracked strip (a/W = 0.5, handbook K) and the
inclined centre crack (β = 30°, exact K), with visibility and with diffraction.

convergence: K_I, K_II errors of the inclined centre crack (β = 30°, exact K) vs node spacing
with and without tip refinement (log–log, observed rates), and visibility vs diffraction vs
transparency at one spacing (error and cost).

The models are those of the validation cases (mfjax.validation.cases.fracture_sif), only the
spacing, refinement and modifier change.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
FRAG = ROOT / "docs" / "validation"

import jax.numpy as jnp  # noqa: E402

import mfjax  # noqa: E402,F401
from mfjax.efg import evaluate_at, solve_static  # noqa: E402
from mfjax.errors import raise_on_failure  # noqa: E402
from mfjax.fracture import (Diffraction, TipRefinement, Transparency, Visibility,  # noqa: E402
                            effective_modulus, sif, tip_directions, tip_positions)
from mfjax.fracture.model import FRACTURE_ALPHA  # noqa: E402
from mfjax.fracture.tips import evaluate_tips  # noqa: E402
from mfjax.fracture.vce import make_vce, vce_release_rate  # noqa: E402
from mfjax.validation.cases import fracture_sif as F  # noqa: E402
from mfjax.validation.references import cracks as ref  # noqa: E402

EP = float(effective_modulus(F.E, F.NU, F.PLANE))
R_J = 0.1  # domain / contour size [m] (the validation cases' interaction-integral disc)


def machine() -> str:
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, shared "
            f"with other jobs (timings noisy), {datetime.date.today()}")


def _modifier(name, h, ref_factor=4):
    if name == "visibility":
        return Visibility()
    if name == "diffraction":
        return Diffraction(lam=2.0)
    if name == "transparency":
        # opaque from 2 tip spacings behind the tip; d = the coarse nodes' support radius,
        # so every node is hidden beyond s̄ (seed 6.80: s̄ = κ_h h)
        return Transparency(s_bar=2.0 * h / ref_factor, support=FRACTURE_ALPHA["quadratic"] * h)
    raise ValueError(name)


def _solve(prob):
    p = F._params()
    t0 = time.perf_counter()
    sol = solve_static(prob, p)
    raise_on_failure(sol.status, detail="cracked EFG solve")
    return p, sol, time.perf_counter() - t0


def _tip(cracks, crack=0, end=1):
    return (jnp.asarray(tip_positions(cracks)[crack, end]),
            jnp.asarray(tip_directions(cracks)[crack, end]))


# ---------------------------------------------------------------- §2 cross-checks
class _Rows(list):
    def __init__(self, save):
        super().__init__()
        self._save = save

    def append(self, row):
        super().append(row)
        if self._save:
            self._save(list(self))


def crosscheck_case(name, prob, cracks, G_ref, ref_kind, h_tip, modifier):
    p, sol, t_solve = _solve(prob)
    row = dict(case=name, modifier=modifier, n=int(prob.n_nodes), G_ref=G_ref, ref=ref_kind,
               t_solve=t_solve)
    tip, d = _tip(cracks)
    t0 = time.perf_counter()
    s = evaluate_tips(prob, sol.u, p, cracks, R_J)
    kI, kII = float(s.K_I[0, 1]), float(s.K_II[0, 1])
    row.update(G_K=(kI ** 2 + kII ** 2) / EP, J_dom=float(s.J[0, 1]),
               t_K=time.perf_counter() - t0)
    for shape in ("circle", "square"):
        for r in (0.5 * R_J, R_J):
            t0 = time.perf_counter()
            pts, nrm, w = sif.contour_quadrature(tip, d, r, shape, n_panels=32)
            f = evaluate_at(prob, sol, p, np.asarray(pts), aux=cracks)
            raise_on_failure(int(np.bitwise_or.reduce(np.asarray(f.status))),
                             detail=f"contour {shape} r = {r}")
            row[f"J_{shape}_{r:g}"] = float(sif.j_contour(pts, nrm, w, f.stress, f.grad_u, tip, d))
            row[f"t_{shape}_{r:g}"] = time.perf_counter() - t0
    # displacement extrapolation: 16 face-point pairs from 2 to 8 tip-node supports behind
    # the tip (α h_tip each; nearer, the MLS cannot carry the √r opening), quadratic in r
    t0 = time.perf_counter()
    r = sif.extrapolation_radii(h_tip, FRACTURE_ALPHA["quadratic"])
    up, lo = sif.face_points(tip, d, r, 1e-6 * h_tip)
    fu = evaluate_at(prob, sol, p, np.asarray(up), aux=cracks).u
    fl = evaluate_at(prob, sol, p, np.asarray(lo), aux=cracks).u
    dI, dII = sif.displacement_extrapolation(r, fu, fl, d, F.E, F.NU, F.PLANE)
    # the former sampling (8 pairs at 1…8 h_tip, linear), kept as a row for comparison
    r1 = jnp.linspace(h_tip, 8 * h_tip, 8)
    up1, lo1 = sif.face_points(tip, d, r1, 1e-6 * h_tip)
    oI, oII = sif.displacement_extrapolation(
        r1, evaluate_at(prob, sol, p, np.asarray(up1), aux=cracks).u,
        evaluate_at(prob, sol, p, np.asarray(lo1), aux=cracks).u, d, F.E, F.NU, F.PLANE,
        order=1)
    row.update(G_DE=(float(dI) ** 2 + float(dII) ** 2) / EP, K_DE=[float(dI), float(dII)],
               G_DE_old=(float(oI) ** 2 + float(oII) ** 2) / EP, K_ia=[kI, kII],
               t_DE=time.perf_counter() - t0)
    fns = make_vce(prob)
    for delta in (1e-4 * h_tip, 0.5 * h_tip):
        t0 = time.perf_counter()
        row[f"G_VCE_fd_{delta / h_tip:g}"] = vce_release_rate(prob, p, cracks, method="central",
                                                              delta=delta, fns=fns).G
        row[f"t_VCE_fd_{delta / h_tip:g}"] = time.perf_counter() - t0
    if modifier != "visibility":  # refused under visibility: Π(a) is a step function
        t0 = time.perf_counter()
        row["G_VCE_ad"] = vce_release_rate(prob, p, cracks, method="autodiff", fns=fns).G
        row["t_VCE_ad"] = time.perf_counter() - t0
    if modifier != "visibility":  # the VCE to use (continuous modifiers only)
        row.update(vce_domain(prob, cracks, modifier, h_tip))
    print(json.dumps(row), flush=True)
    return row


def vce_domain(prob, cracks, modifier, h_tip):
    """The domain-perturbation VCE (nodes and quadrature moved with the tip, q disc
    r_in = R_J/2 .. r_out = R_J) of one model: central differences, and autodiff for a
    continuous modifier."""
    p = F._params()
    dom = (0.5 * R_J, R_J)
    fns = make_vce(prob, domain=dom)
    out = {}
    for delta in (1e-4 * h_tip, 0.5 * h_tip):
        t0 = time.perf_counter()
        out[f"G_VCEdom_fd_{delta / h_tip:g}"] = vce_release_rate(
            prob, p, cracks, method="central", delta=delta, fns=fns, domain=dom).G
        out[f"t_VCEdom_fd_{delta / h_tip:g}"] = time.perf_counter() - t0
    if modifier != "visibility":
        t0 = time.perf_counter()
        out["G_VCEdom_ad"] = vce_release_rate(prob, p, cracks, fns=fns, domain=dom).G
        out["t_VCEdom_ad"] = time.perf_counter() - t0
    return out


def vce_domain_row(case, modifier):
    """:func:`vce_domain` of one crosscheck model (printed)."""
    if case.startswith("edge"):
        aw = 0.5 + 0.37 * F.H_NODE / 4
        prob, cracks = F.edge_crack_model(aw, h=F.H_NODE, modifier=_modifier(modifier, F.H_NODE))
    else:
        prob, cracks = F.inclined_crack_model(30.0, h=F.H_NODE,
                                              modifier=_modifier(modifier, F.H_NODE))
    out = vce_domain(prob, cracks, modifier, F.H_NODE / 4)
    print(json.dumps(dict(case=case, modifier=modifier, **out)), flush=True)
    return out


CROSS_COLS = [("G_K", "(K_I²+K_II²)/E' (interaction)"), ("J_dom", "domain J (6.50)"),
              (f"J_circle_{R_J:g}", f"contour J, circle r = {R_J:g}"),
              (f"J_circle_{0.5 * R_J:g}", f"contour J, circle r = {0.5 * R_J:g}"),
              (f"J_square_{R_J:g}", f"contour J, square {R_J:g}"),
              (f"J_square_{0.5 * R_J:g}", f"contour J, square {0.5 * R_J:g}"),
              ("G_DE", "displacement extrapolation (6.42), 2…8 supports, quadratic"),
              ("G_DE_old", "same, former sampling 1…8 h_tip, linear"),
              ("G_VCE_fd_0.5", "VCE, central Δ, δ = h_tip/2"),
              ("G_VCE_fd_0.0001", "VCE, central Δ, δ = 1e-4 h_tip"),
              ("G_VCE_ad", "VCE, autodiff"),
              ("G_VCEdom_fd_0.5", "VCE moving nodes + quadrature, central Δ, δ = h_tip/2"),
              ("G_VCEdom_fd_0.0001", "VCE moving nodes + quadrature, central Δ, δ = 1e-4 h_tip"),
              ("G_VCEdom_ad", "VCE moving nodes + quadrature, autodiff")]


def run_crosscheck(quick=False, save=None):
    """The four cross-check rows (``save(rows)`` after each: a long run keeps its rows)."""
    rows = _Rows(save)
    mods = ("visibility", "diffraction")
    h_edge = F.H_NODE  # W/20 (the validated edge case uses W/40; cost)
    # the tip between two fine node columns (a/W = 0.5 puts a node at the tip; moving the
    # tip past it puts that node on the crack: Π is not smooth there, measured VCE
    # central differences −6.9 % at δ = 1e-4 m and +12.8 % at 1e-3 m with diffraction)
    aw = 0.5 + 0.37 * h_edge / 4
    k = F.SIG * np.sqrt(np.pi * aw * F.W) * float(ref.edge_crack_F(aw))
    for m in mods:
        prob, cracks = F.edge_crack_model(aw, h=h_edge, modifier=_modifier(m, h_edge))
        rows.append(crosscheck_case(f"edge a/W = {aw:.4f}", prob, cracks, k ** 2 / EP,
                                    "handbook (±1 %)", h_edge / 4, m))
    if not quick:
        beta = 30.0
        kI, kII = ref.inclined_crack_K(F.SIG, 0.3, np.deg2rad(beta))
        for m in mods:
            prob, cracks = F.inclined_crack_model(beta, h=F.H_NODE, modifier=_modifier(m, F.H_NODE))
            rows.append(crosscheck_case(f"inclined β = {beta:.0f}°", prob, cracks,
                                        (kI ** 2 + kII ** 2) / EP, "exact", F.H_NODE / 4, m))
    return rows


def crosscheck_markdown(rows):
    md = ["## Energy release rate: every route on the same solution (issue 14 §2)", "",
          f"Written by `scripts/fracture_studies.py crosscheck` ({machine()}). One EFG solution "
          "per row (the validation models of `edge_crack` / `inclined_crack`: quadratic basis, "
          "α = 3, disc of 3 h at h/4 around the tip, h = W/20, plane strain); every column is a "
          "relative error G/G_ref − 1 of the energy release rate of the tip at the crack's "
          "end 1, G_ref = K_ref²/E' (edge: Gross–Srawley, itself ±0.5 % in K, ±1 % in G; "
          "inclined: exact). Domain and interaction integrals on the disc r = 0.1 m; contour "
          "J on a circle / square path (32 panels × 6 Gauss points), σ and ∇u evaluated on "
          "the path; displacement extrapolation (`sif.extrapolation_radii`) from 16 face-point "
          "pairs at 2…8 tip-node supports (6…24 h_tip, h_tip = h/4) behind the tip, "
          "quadratic fit in r to r = 0 (the former 8 pairs at 1…8 h_tip with a linear fit in "
          "the row below it); VCE: G = −dΠ/da, Π = −½ bᵀx of the "
          "solved system, the tip moved along the crack with nodes and quadrature fixed or "
          "moved with it (`mfjax.fracture.vce`; diffraction only).", "",
          "| route | " + " | ".join(f"{r['case']}, {r['modifier']}" for r in rows) + " |",
          "|---|" + "---|" * len(rows)]
    md.append("| nodes | " + " | ".join(str(r.get("n", "—")) for r in rows) + " |")
    for key, label in CROSS_COLS:
        md.append(f"| {label} | " + " | ".join(
            f"{r[key] / r['G_ref'] - 1:+.4f}" if key in r else "—" for r in rows) + " |")
    def t(r, k):
        return f"{r[k]:.1f}" if k in r else "—"

    md.append("| solve [s] | " + " | ".join(t(r, "t_solve") for r in rows) + " |")
    md.append("| VCE autodiff [s] / central Δ (3 solves) [s], nodes fixed | " + " | ".join(
        f"{t(r, 't_VCE_ad')} / {t(r, 't_VCE_fd_0.5')}" for r in rows) + " |")
    md.append("| same, nodes + quadrature moved | " + " | ".join(
        f"{t(r, 't_VCEdom_ad')} / {t(r, 't_VCEdom_fd_0.5')}" for r in rows) + " |")
    vis = [r for r in rows if r["modifier"] == "visibility"]
    dif = [r for r in rows if r["modifier"] == "diffraction"]
    md += ["", "Reading the table:", "",
           "- With **visibility** the shape functions do not depend on the tip position "
           "continuously at all: a pair (node, point) is either seen or hidden, so Π(a) is a "
           "step function. Its derivative is 0 almost everywhere (autodiff is refused "
           "there) and a central difference with a small δ is 0 too (" + ", ".join(
               f"{r['G_VCE_fd_0.0001']:+.3g} N/m" for r in vis) +
           "); only a step of the order of the tip spacing (δ = h_tip/2) sees the jumps, and "
           "the secant through them depends on how many it catches (" + ", ".join(
               f"{r['G_VCE_fd_0.5'] / r['G_ref'] - 1:+.3f}" for r in vis) + "): VCE is no "
           "route under visibility.",
           "- With **diffraction** Π(a) is continuous and autodiff gives its exact "
           "derivative (equal to the δ = 1e-4 h_tip central difference: " + ", ".join(
               f"{r['G_VCE_ad'] / r['G_ref'] - 1:+.4f} vs {r['G_VCE_fd_0.0001'] / r['G_ref'] - 1:+.4f}"
               for r in dif if "G_VCE_ad" in r) + "). But with the nodes and quadrature fixed while the tip "
           "moves (rows 'VCE, …'), the discrete Π(a) oscillates with the period of the tip "
           "node spacing (the tip's position relative to the nodes changes the "
           "approximation near it): its local slope is not G, and a secant depends on the "
           "step. Moving the nodes and quadrature points near the tip with it (rows 'VCE "
           "moving nodes + quadrature': x → x + δa q(x) e1 with the cubic disc weight q, "
           f"r_in = {0.5 * R_J:g} m, r_out = {R_J:g} m, weights × det; deLorenzi 1982, the "
           "discrete form of the domain integral) removes the oscillation: autodiff and "
           "central differences agree, and G is as close to the reference as the domain "
           "integrals. That is the VCE to use: autodiff, exact for the discrete Π and about "
           "two solves (one forward + one adjoint) against two extra solves for a central "
           "difference, with a continuous modifier.",
           "- Contour J needs σ and ∇u on the path itself and is the least smooth of the "
           "integral routes; the domain forms average over the ring.",
           "- Displacement extrapolation, K from the face opening vs the interaction "
           "integral of the same solution (K_I, K_II relative differences): " + "; ".join(
               f"{r['case']}, {r['modifier']}: {r['K_DE'][0] / r['K_ia'][0] - 1:+.3f}"
               + (f", {r['K_DE'][1] / r['K_ia'][1] - 1:+.3f}" if abs(r['K_ia'][1]) >
                  0.05 * abs(r['K_ia'][0]) else "") for r in rows if "K_DE" in r) +
           ". The former sampling (1…8 h_tip, linear: " + ", ".join(
               f"{r['G_DE_old'] / r['G_ref'] - 1:+.2f}" for r in rows if "G_DE_old" in r) +
           " in G) read the opening within one support of the tip, where an MLS "
           "approximation cannot carry √r and the visibility cut (or diffraction's "
           "smoothing) distorts the faces: measured on the inclined crack (β = 30°, visibility) "
           "against the exact opening, K(r)/K was +0.77 / +1.82 (mode I / II) too high at 0.1 h_tip, +0.03 / "
           "+0.15 at 2 h_tip, +0.009 / +0.06 at 5 h_tip, +0.003 / +0.013 at 24 h_tip. "
           "Beyond two supports what is left is the error of the face displacements "
           "themselves; in mode II (the sliding) it is larger than in mode I. The routine "
           "recovers K from exact Williams fields with r^{3/2} and r^{5/2} terms to 1e-8 "
           "(`tests/test_fracture_sif.py`)."]
    return md


# ---------------------------------------------------------------- §5 convergence
def convergence_row(h, refined, modifier, beta=30.0):
    ref_ = TipRefinement() if refined else TipRefinement(factor=1)
    t0 = time.perf_counter()
    prob, cracks = F.inclined_crack_model(beta, h=h, refinement=ref_,
                                          modifier=_modifier(modifier, h, ref_.factor))
    t_build = time.perf_counter() - t0
    p, sol, t_solve = _solve(prob)
    t0 = time.perf_counter()
    s = evaluate_tips(prob, sol.u, p, cracks, F.R_Q)
    t_sif = time.perf_counter() - t0
    kI, kII = ref.inclined_crack_K(F.SIG, 0.3, np.deg2rad(beta))
    k0 = F.SIG * np.sqrt(np.pi * 0.3)
    row = dict(h=h, refined=refined, modifier=modifier, n=int(prob.n_nodes),
               eI=float(np.max(np.abs(np.asarray(s.K_I) - kI))) / k0,
               eII=float(np.max(np.abs(np.asarray(s.K_II) - kII))) / k0,
               t_build=t_build, t_solve=t_solve, t_sif=t_sif)
    print(json.dumps(row), flush=True)
    return row


def _rate(rows, key, x="h"):
    """Observed order: least-squares slope of log e over log h (or −slope over log N:
    the rate per node count), and the same for the last pair."""
    v = np.array([r[x] for r in rows], float)
    e = np.array([r[key] for r in rows], float)
    sgn = 1.0 if x == "h" else -1.0
    sl = np.polyfit(np.log(v), np.log(e), 1)[0]
    last = np.log(e[-1] / e[-2]) / np.log(v[-1] / v[-2])
    return sgn * sl, sgn * last


def run_convergence(quick=False):
    hs = (0.1, 0.07) if quick else (0.1, 0.07, 0.05, 0.035)
    rows = [convergence_row(h, ref_, "visibility") for ref_ in (False, True) for h in hs]
    hm = 0.07 if quick else 0.05
    for m in ("diffraction", "transparency"):
        rows.append(convergence_row(hm, True, m))
    return rows


def convergence_markdown(rows, png):
    md = ["## K convergence with node density; crack modifiers side by side (issue 14 §5)", "",
          f"Written by `scripts/fracture_studies.py convergence` ({machine()}). Inclined centre "
          "crack β = 30° (a = 0.3 m, square [−1, 1]² m with the exact infinite-plate "
          "displacements on its boundary: exact K_I = 0.75, K_II = 0.433 σ√(πa)), "
          "quadratic basis, α = 3, interaction integral on the disc r = 0.1 m; errors "
          "|K − K_exact|/σ√(πa), worst of the two tips. Refined: disc of 3 h at h/4 around "
          "each tip (the validation setting); uniform: the lattice at h only (split face "
          "nodes). Transparency: s̄ = 2 tip spacings, d = α h (every node hidden beyond "
          "s̄), κ = 2. Times are wall seconds of one fresh run each under heavy load from "
          "other jobs, with the persistent compile cache on (build = nodes, quadrature, "
          "structure; solve and SIF include their compile unless the cache held the "
          "program — e.g. the visibility SIF at h = 0.05 ran before in the validation "
          "case): compare errors, and costs only roughly.", "",
          "| node set | modifier | h [m] | nodes | K_I error | K_II error | build [s] | "
          "solve [s] | SIF [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {'refined' if r['refined'] else 'uniform'} | {r['modifier']} | {r['h']:g} | "
                  f"{r['n']} | {r['eI']:.2e} | {r['eII']:.2e} | {r['t_build']:.1f} | "
                  f"{r['t_solve']:.1f} | {r['t_sif']:.1f} |")
    md += ["", "Observed rates (error ∝ h^p; and ∝ N^−q per node count; least squares over "
           "all spacings, last pair in brackets):", ""]
    for refined in (False, True):
        sel = [r for r in rows if r["refined"] == refined and r["modifier"] == "visibility"]
        if len(sel) >= 2:
            (aI, lI), (aII, lII) = _rate(sel, "eI"), _rate(sel, "eII")
            (nI, mI), (nII, mII) = _rate(sel, "eI", "n"), _rate(sel, "eII", "n")
            md.append(f"- {'refined' if refined else 'uniform'}, visibility: K_I p = {aI:.2f} "
                      f"({lI:.2f}), q = {nI:.2f} ({mI:.2f}); K_II p = {aII:.2f} ({lII:.2f}), "
                      f"q = {nII:.2f} ({mII:.2f})")
    md += ["", f"![K error vs nodes]({png.name})"]
    return md


def convergence_figure(rows, path):
    from mfjax.io.figures import _plt, _save

    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    for refined, mk in ((False, "o-"), (True, "s-")):
        sel = [r for r in rows if r["refined"] == refined and r["modifier"] == "visibility"]
        n = [r["n"] for r in sel]
        ax[0].loglog(n, [r["eI"] for r in sel], mk, label=f"K_I, {'refined' if refined else 'uniform'}")
        ax[0].loglog(n, [r["eII"] for r in sel], mk, mfc="none",
                     label=f"K_II, {'refined' if refined else 'uniform'}")
    ax[0].set_xlabel("nodes"); ax[0].set_ylabel("|K − K_exact| / σ√(πa)")
    ax[0].set_title("visibility, inclined crack β = 30°"); ax[0].legend(); ax[0].grid(True, which="both", alpha=0.3)
    side = [r for r in rows if r["refined"]]
    hm = max(set(r["h"] for r in side if r["modifier"] != "visibility"), default=None)
    side = [r for r in side if r["h"] == hm]
    for r in side:
        t = r["t_build"] + r["t_solve"] + r["t_sif"]
        ax[1].loglog(t, r["eI"], "o", label=f"{r['modifier']} K_I")
        ax[1].loglog(t, r["eII"], "x", label=f"{r['modifier']} K_II")
    ax[1].set_xlabel("build + solve + SIF [s] (noisy)"); ax[1].set_ylabel("error")
    ax[1].set_title(f"modifiers at h = {hm} m, refined"); ax[1].legend(fontsize=7)
    ax[1].grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("crosscheck", "convergence", "vce-domain"))
    ap.add_argument("--case", default=None, help="vce-domain: 'edge' | 'inclined'")
    ap.add_argument("--modifier", default=None, help="vce-domain: visibility | diffraction")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--from-json", default=None,
                    help="re-write the fragment from rows saved with --json (no runs)")
    a = ap.parse_args(argv)
    saved = json.loads(Path(a.from_json).read_text()) if a.from_json else None
    if a.study == "vce-domain":  # one supplementary row part (printed; merged by hand)
        vce_domain_row(a.case, a.modifier)
        return
    if a.study == "crosscheck":
        save = (lambda rs: Path(a.json).write_text(json.dumps(rs, indent=1))) if a.json else None
        rows = saved or run_crosscheck(a.quick, save)
        out = FRAG / "j_path_crosscheck.md"
        out.write_text("\n".join(crosscheck_markdown(rows)) + "\n")
    else:
        rows = saved or run_convergence(a.quick)
        png = FRAG / "inclined_crack_convergence.png"
        convergence_figure(rows, png)
        out = FRAG / "inclined_crack_convergence.md"
        out.write_text("\n".join(convergence_markdown(rows, png)) + "\n")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    print(out)


if __name__ == "__main__":
    main()
