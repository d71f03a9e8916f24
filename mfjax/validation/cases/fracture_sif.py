"""Validation ``edge_crack``, ``inclined_crack``, ``j_path``: stress-intensity factors of
cracked EFG plates (visibility criterion, tip refinement, domain interaction integral)
against handbook and exact solutions (references: :mod:`mfjax.validation.references.cracks`).

- ``edge_crack``: single-edge-cracked strip, width W = 1 m, half-length H = 2 W, uniform
  tension σ on both ends, a/W = 0.2 … 0.6, vs K_I = σ√(πa) F(a/W) (Gross & Srawley; Tada et
  al.: 0.5 % for a/W ≤ 0.6, H ≥ W). Metric ``KI_rel_err_max`` ≤ 0.01. The strip is the
  shipped scene ``edge_crack_plate`` (what ``mfjax run`` builds) with only its geometry
  (H, a), h and constants overridden (:func:`edge_crack_scene`);
  ``test_edge_crack_case_runs_the_shipped_scene`` checks it against a hand-built model.
- ``inclined_crack``: centre crack, half-length a = 0.3 m, at β = 0 … 90° between the load
  and the crack normal, in the square [−1, 1]² m whose whole boundary carries the exact
  displacements of the infinite plate under remote tension σ (Westergaard), so no
  finite-width correction enters: K_I = σ√(πa) cos²β, K_II = σ√(πa) sin β cos β.
  Metrics ``KI_rel_err_max``, ``KII_rel_err_max`` (errors relative to σ√(πa)) ≤ 0.01 and
  the MTS kink angle from the computed K against the closed form from the exact K,
  ``kink_angle_err_deg_max`` ≤ 1 (β = 90° excluded: K_I = K_II = 0, no kink angle).
- ``j_path``: J of the domain integral (6.50) over discs of 0.1, 0.15, 0.2 m at the tips of
  the inclined crack (β = 30°, mixed mode) and of the edge crack (a/W = 0.5):
  ``J_path_spread`` = (max − min)/mean ≤ 0.01; ``J_vs_K_rel_err`` = |J − (K_I² + K_II²)/E'|
  /((K_I² + K_II²)/E') ≤ 0.01, with the exact K for the centre crack and, for the edge
  crack (whose handbook K is itself good to 0.5 %, 1 % in J), the interaction-integral K of
  the same solution and disc; J against the handbook K is reported beside it.

Settings are the defaults of :func:`mfjax.fracture.model.cracked_problem` (quadratic
basis, α = 3, visibility, disc of 3 h refined to h/4 at each tip) with h = W/20 (centre
crack) and W/40 (edge crack; at W/20 its error is +1.0–1.3 % for a/W ≥ 0.4, at W/40
+0.8 %; a strip twice as long, H = 4 W, changed nothing: 1.26 % and 1.16 % at a/W = 0.6, 0.4); plane
strain, E = 30 GPa, ν = 0.2, σ = 1 MPa.
"""
from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from .. import CaseResult, register
from ..references import cracks as ref

E, NU, SIG, PLANE = 30.0e9, 0.2, 1.0e6, "strain"
W, H = 1.0, 2.0
H_NODE = W / 20   # centre crack
H_EDGE = W / 40   # edge crack: at W/20 the error is +1.0–1.3 % for a/W ≥ 0.4 (measured)
R_Q = 0.1  # interaction-integral disc radius [m]


def _params():
    from ...efg import ElasticParams

    return ElasticParams(E=E, nu=NU)


SCENE_EDGE = "edge_crack_plate"  # the shipped scene the edge_crack case runs


def edge_crack_scene(aw: float, h: float = H_EDGE):
    """The shipped scene ``edge_crack_plate`` with only the case's geometry (H, a = aw·W),
    resolution h and constants (E, ν, σ, plane) overridden."""
    from ...scenes.loader import load_scene

    return load_scene(SCENE_EDGE, {
        "solid.h": h, "solid.plane": PLANE, "solid.material.E": E, "solid.material.nu": NU,
        "solid.body.lo": [0.0, -H], "solid.body.hi": [W, H],
        "solid.supports.0.point": [W, H], "solid.supports.1.point": [W, -H],
        "solid.loads.0.traction": [0.0, SIG], "solid.loads.1.traction": [0.0, -SIG],
        "solid.cracks.0.points": [[-0.01 * W, 0.0], [aw * W, 0.0]]})


def edge_crack_model(aw: float, h: float = H_EDGE, refinement=None, modifier=None):
    """(problem, cracks) of the edge-cracked strip with a = aw·W, built from the shipped
    scene (:func:`edge_crack_scene`; self-equilibrated end tractions, two point supports
    against the rigid-body modes, the scene's "auto" tip disc: radius min(3, d/h − 2) h,
    d the tip's distance to the boundary — where the finer nodes reach the mouth a point
    on the lower face next to the edge sees two node columns only, measured at a/W = 0.2).
    ``refinement`` / ``modifier`` replace the scene's (studies only: a distance hook the
    scene schema does not offer, e.g. transparency; the case passes neither)."""
    import dataclasses

    from ...scenes.solid import build_solid, solid_model

    sc = edge_crack_scene(aw, h)
    md = solid_model(sc)
    md = dataclasses.replace(md, refinement=md.refinement if refinement is None else refinement,
                             modifier=md.modifier if modifier is None else modifier)
    prob, _, md = build_solid(sc, model=md)
    return prob, md.cracks


def inclined_crack_model(beta_deg: float, a: float = 0.3, L: float = 1.0, h: float = H_NODE,
                         refinement=None, modifier=None):
    """(problem, cracks) of the centre crack at β to the load normal, exact BCs."""
    from ...efg import Dirichlet, rectangle
    from ...fracture import make_cracks
    from ...fracture.model import cracked_problem

    ang = np.deg2rad(beta_deg)  # crack line angle from x; load along y
    t = np.array([np.cos(ang), np.sin(ang)])
    cracks = make_cracks([np.stack([-a * t, a * t])])

    def ubar(x, p):
        return ref.inclined_plate_field(x[None], (0.0, 0.0), a, SIG, np.pi / 2, ang, E, NU,
                                        PLANE).u[0]

    poly = rectangle((-L, -L), (L, L))
    edges = [Dirichlet(np.array([poly[i], poly[(i + 1) % 4]]), "xy", value=ubar, ds=h)
             for i in range(4)]
    prob, nodes, _ = cracked_problem(poly, cracks, h, [], edges, plane=PLANE,
                                     refinement=refinement, modifier=modifier)
    return prob, cracks


def solve_tips(prob, cracks, radii=(R_Q,)):
    """Solve and return {r: TipSIF} plus the timing (s) of solve and SIF."""
    from ...efg import solve_static
    from ...errors import raise_on_failure
    from ...fracture.tips import evaluate_tips

    params = _params()
    t0 = time.perf_counter()
    sol = solve_static(prob, params)
    raise_on_failure(sol.status, detail="cracked EFG solve")
    out = {}
    for r in radii:
        out[r] = evaluate_tips(prob, sol.u, params, cracks, r)
    return out, time.perf_counter() - t0


def edge_crack_rows(aws, h=H_EDGE, refinement=None):
    rows = []
    for aw in aws:
        t0 = time.perf_counter()
        prob, cracks = edge_crack_model(aw, h, refinement)
        t_build = time.perf_counter() - t0
        res, t_solve = solve_tips(prob, cracks)
        s = res[R_Q]
        k_ref = SIG * np.sqrt(np.pi * aw * W) * float(ref.edge_crack_F(aw))
        rows.append(dict(aw=aw, n=prob.nodes.shape[0], KI=float(s.K_I[0, 1]), KII=float(s.K_II[0, 1]),
                         K_ref=k_ref, err=float(s.K_I[0, 1]) / k_ref - 1.0,
                         t_build=t_build, t_solve=t_solve))
    return rows


@register("edge_crack")
def run_edge(quick: bool = False) -> CaseResult:
    aws = (0.3, 0.5) if quick else (0.2, 0.3, 0.4, 0.5, 0.6)
    rows = edge_crack_rows(aws)
    md = ["### Single-edge-cracked strip in tension (K_I vs Gross–Srawley F(a/W))", "",
          f"W = {W} m, H = {H} m, h = {H_EDGE} m (disc of 3 h, at most a − 2 h, at h/4 around "
          "the tip), "
          f"quadratic basis, α = 3, visibility, interaction integral on a disc of {R_Q} m.",
          "", "| a/W | nodes | K_I [MPa√m] | reference | rel. error | K_II/K_ref | build [s] | "
          "solve + SIF [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['aw']:.1f} | {r['n']} | {r['KI'] / 1e6:.4f} | {r['K_ref'] / 1e6:.4f} | "
                  f"{r['err']:+.4f} | {r['KII'] / r['K_ref']:+.1e} | {r['t_build']:.1f} | "
                  f"{r['t_solve']:.1f} |")
    return CaseResult("edge_crack", "Gross & Srawley 1965 / Tada et al. 2000 F(a/W)",
                      {"KI_rel_err_max": max(abs(r["err"]) for r in rows)},
                      {"KI_rel_err_max": 0.01}, n_particles=max(r["n"] for r in rows),
                      extra={"rows": rows, "markdown": "\n".join(md)})


def inclined_rows(betas, h=H_NODE, refinement=None, a=0.3):
    from ...fracture import kink_angle

    rows = []
    k0 = SIG * np.sqrt(np.pi * a)
    for b in betas:
        t0 = time.perf_counter()
        prob, cracks = inclined_crack_model(b, a=a, h=h, refinement=refinement)
        t_build = time.perf_counter() - t0
        res, t_solve = solve_tips(prob, cracks)
        s = res[R_Q]
        kI_ref, kII_ref = ref.inclined_crack_K(SIG, a, np.deg2rad(b))
        # both tips; the second tip's frame is turned by π: K_II keeps its sign
        eI = float(np.max(np.abs(np.asarray(s.K_I) - kI_ref))) / k0
        eII = float(np.max(np.abs(np.asarray(s.K_II) - kII_ref))) / k0
        th = np.rad2deg(np.asarray(kink_angle(s.K_I, s.K_II))).reshape(-1)
        th_ref = float(np.rad2deg(kink_angle(jnp.asarray(kI_ref), jnp.asarray(kII_ref))))
        rows.append(dict(beta=b, n=prob.nodes.shape[0], KI=np.asarray(s.K_I).reshape(-1).tolist(),
                         KII=np.asarray(s.K_II).reshape(-1).tolist(), KI_ref=kI_ref, KII_ref=kII_ref,
                         eI=eI, eII=eII, theta=th.tolist(), theta_ref=th_ref,
                         eth=float(np.max(np.abs(th - th_ref))) if b < 90 else float("nan"),
                         t_build=t_build, t_solve=t_solve))
    return rows


@register("inclined_crack")
def run_inclined(quick: bool = False) -> CaseResult:
    betas = (0.0, 30.0, 60.0) if quick else (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
    rows = inclined_rows(betas)
    md = ["### Inclined centre crack, exact infinite-plate boundary displacements", "",
          "Square [−1, 1]² m, a = 0.3 m, load σ along y, β = angle between load and crack "
          "normal; errors relative to σ√(πa), worst of the two tips; θ_c: MTS kink angle.", "",
          "| β [°] | nodes | K_I/σ√(πa) | exact | K_II/σ√(πa) | exact | θ_c [°] | exact | "
          "solve + SIF [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        k0 = SIG * np.sqrt(np.pi * 0.3)
        md.append(f"| {r['beta']:.0f} | {r['n']} | {r['KI'][1] / k0:.4f} | {r['KI_ref'] / k0:.4f} "
                  f"| {r['KII'][1] / k0:.4f} | {r['KII_ref'] / k0:.4f} | "
                  + (f"{r['theta'][1]:.2f} | {r['theta_ref']:.2f}" if r["beta"] < 90 else
                     "— | — (K = 0)") + f" | {r['t_solve']:.1f} |")
    ang = [r["eth"] for r in rows if r["beta"] < 90]
    metrics = {"KI_rel_err_max": max(r["eI"] for r in rows),
               "KII_rel_err_max": max(r["eII"] for r in rows),
               "kink_angle_err_deg_max": max(ang)}
    return CaseResult("inclined_crack", "Westergaard centre crack, infinite plate (exact)",
                      metrics, {"KI_rel_err_max": 0.01, "KII_rel_err_max": 0.01,
                                "kink_angle_err_deg_max": 1.0},
                      n_particles=max(r["n"] for r in rows),
                      extra={"rows": rows, "markdown": "\n".join(md)})


@register("j_path")
def run_j_path(quick: bool = False) -> CaseResult:
    from ...fracture import effective_modulus, tip_mask

    radii = (0.1, 0.15, 0.2)
    Ep = float(effective_modulus(E, NU, PLANE))
    cases = []
    prob, cracks = inclined_crack_model(30.0)
    res, _ = solve_tips(prob, cracks, radii)
    kI, kII = ref.inclined_crack_K(SIG, 0.3, np.deg2rad(30.0))
    g_exact = (kI ** 2 + kII ** 2) / Ep
    cases.append(("inclined β = 30°", res, cracks, g_exact, g_exact, "exact"))
    if not quick:
        prob, cracks = edge_crack_model(0.5)
        res, _ = solve_tips(prob, cracks, radii)
        k = SIG * np.sqrt(np.pi * 0.5) * float(ref.edge_crack_F(0.5))
        cases.append(("edge a/W = 0.5", res, cracks, None, k ** 2 / Ep, "handbook"))
    md = ["### J-integral path independence (domain form 6.50)", "",
          "| case | tip | J(0.1 m) | J(0.15 m) | J(0.2 m) | spread | (K_I²+K_II²)/E' used | "
          "J vs K | (K²)/E' reference | J vs reference |", "|---|---|---|---|---|---|---|---|---|---|"]
    spread, vs = [], []
    for name, res, cr, g_cmp, g_ref, kind in cases:
        tipm = np.asarray(tip_mask(cr))
        J = np.array([np.asarray(res[r].J)[tipm] for r in radii])  # [radii, tips]
        for t in range(J.shape[1]):
            if g_cmp is None:  # K of the same solution, same discs
                gk = np.array([(np.asarray(res[r].K_I)[tipm][t] ** 2 +
                                np.asarray(res[r].K_II)[tipm][t] ** 2) / Ep for r in radii])
                label = "interaction integral"
            else:
                gk, label = np.full(len(radii), g_cmp), "exact"
            sp = float((J[:, t].max() - J[:, t].min()) / J[:, t].mean())
            e = float(np.max(np.abs(J[:, t] - gk) / gk))
            e_ref = float(np.max(np.abs(J[:, t] - g_ref)) / g_ref)
            spread.append(sp)
            vs.append(e)
            md.append(f"| {name} | {t} | " + " | ".join(f"{j:.4e}" for j in J[:, t]) +
                      f" | {sp:.4f} | {label} | {e:.4f} | {g_ref:.4e} ({kind}) | {e_ref:.4f} |")
    return CaseResult("j_path", "path independence; J = (K_I² + K_II²)/E' (exact K: centre "
                      "crack; interaction-integral K: edge crack)",
                      {"J_path_spread": max(spread), "J_vs_K_rel_err": max(vs)},
                      {"J_path_spread": 0.01, "J_vs_K_rel_err": 0.01},
                      n_particles=int(prob.nodes.shape[0]), extra={"markdown": "\n".join(md)})
