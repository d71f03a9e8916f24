"""Validation ``din19700_dam``: DIN 19700 section checks of an EFG gravity dam.

Dam (seed §6.3): 12.2 m high, crest 2 m, vertical upstream face, downstream slope 0.75,
plane strain, E = 21 GPa, ν = 0.3, ρ = 2200 kg/m³, fixed base; self-weight and the
earthquake load case of a ground acceleration of 1 m/s² toward the reservoir (a_h = −1 in the
+x convention of ElasticParams): the dam's d'Alembert inertia points downstream and the
Westergaard pressure adds to the hydrostatic pressure of the 10 m reservoir — the one
consistent worst case (the two belong to the same sign of the ground motion). Reference: the statics of the free body above each section (exact for the
applied loads). The section resultants N, T, M the checks use come from the EFG stress,
averaged over a band of ±2.5 h around the section (:func:`sections_from_efg`); the DIN
table (eccentricity vs b/6 | b/3, open joint, principal compression vs Tab 6.4, sliding vs
Tab 6.5) is reported per section and design situation.
"""
from __future__ import annotations

import numpy as np

from .. import CaseResult, register

H_DAM, H_W, RHO, RHO_W, G, A_H = 12.2, 10.0, 2200.0, 1000.0, 9.81, -1.0
HEIGHTS = (2.0, 4.0, 6.0, 8.0, 10.0)


def dam_sections(h: float):
    """(EFG sections, free-body (N, T, M) per section, node count) at node spacing h."""
    import jax
    import jax.numpy as jnp

    from ...coupling import din19700 as D
    from ...efg import (Dirichlet, ElasticParams, Pressure, build_problem, dam_profile,
                        domain_quadrature, lattice_nodes, solve_static)
    from ...errors import raise_on_failure

    poly = dam_profile(H_DAM, 2.0, 0.0, 0.75)

    def p_face(x, params):
        d = jnp.clip(H_W - x[1], 0.0, None)
        # ground accelerating toward the reservoir (a_h < 0) pushes the face into the water
        return RHO_W * params.g * d - 0.875 * RHO_W * params.a_h * jnp.sqrt(H_W * d)

    face = np.array([[0.0, H_DAM], [0.0, H_W], [0.0, 0.0]])
    nodes = lattice_nodes(poly, h)
    # ds below the node spacing: one Gauss piece per 10 m segment lumps the water load
    prob = build_problem(nodes, domain_quadrature(poly, h, None, basis="quadratic"),
                         tractions=[Pressure(face, value=p_face, ds=h / 2)],
                         essential=[Dirichlet(np.array([[0.0, 0.0], [poly[1, 0], 0.0]]), "xy")],
                         basis="quadratic", plane="strain", body_force=True)
    par = ElasticParams(E=21e9, nu=0.3, rho=RHO, g=G, a_h=A_H)
    sol = solve_static(prob, par)
    raise_on_failure(int(sol.status), detail="din19700_dam solve")
    delta = 2.5 * h
    secs = D.sections_from_efg(prob, sol, par, poly, HEIGHTS, band=delta)

    def pf(pts):
        return np.asarray(jax.vmap(lambda x: p_face(x, par))(jnp.asarray(pts)))

    exact = [D.free_body_band(poly, r.y, delta, rho=RHO, g=G, a_h=A_H, pressure=pf, face=face)
             for r in secs]
    return secs, exact, int(np.asarray(prob.nodes).shape[0])


@register("din19700_dam")
def run(quick: bool = False) -> CaseResult:
    import time

    from ...coupling import din19700 as D

    rows, t_s = [], {}
    errs = {}
    for h in ((0.8,) if quick else (0.8, 0.6, 0.4)):  # band ±2.5 h must stay above the base
        t0 = time.perf_counter()
        secs, exact, n = dam_sections(h)
        t_s[h] = time.perf_counter() - t0
        e_n = max(abs(r.N / N - 1) for r, (N, T, M) in zip(secs, exact))
        e_m = max(abs(r.M / M - 1) for r, (N, T, M) in zip(secs, exact))
        # T is small near the crest (little water, little mass): relative to the gross load
        e_t = max(abs(r.T - T) / (abs(RHO * A_H * abs(N) / (RHO * G)) + abs(T))
                  for r, (N, T, M) in zip(secs, exact))
        errs[h] = (e_n, e_t, e_m, n)
        rows.append((h, n, e_n, e_t, e_m, t_s[h]))
    h_fine = min(errs)  # the last run: ``secs`` are its sections
    table = D.din19700_table(secs, D.JointMaterial(f_c=20e6, friction_angle=45.0))
    md = ["| node spacing h [m] | nodes | max rel. err N | max err T / gross | max rel. err M | "
          "wall [s] (build + compile + solve) |", "|---|---|---|---|---|---|"]
    md += [f"| {h:g} | {n} | {a:.2e} | {b:.2e} | {c:.2e} | {w:.1f} |"
           for h, n, a, b, c, w in rows]
    md += ["", f"DIN 19700 checks at h = {h_fine:g} m (f_c = 20 MPa, φ = 45°, no cohesion):", "",
           "| y [m] | situation | b [m] | N [kN/m] | M [kNm/m] | e/b | e limit/b | open joint [m] | "
           "σ_2,min [MPa] | compression safety | sliding safety | ok |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        md.append(f"| {r['y']:g} | {r['situation']} | {r['b']:.2f} | {r['N'] / 1e3:.1f} | "
                  f"{r['M'] / 1e3:.1f} | {r['e_over_b']:.3f} | {r['e_limit'] / r['b']:.3f} | "
                  f"{r['open_joint_length']:.2f} | {r['sigma2_min'] / 1e6:.2f} | "
                  f"{r['compression_safety']:.1f} | {r['sliding_safety']:.2f} | {r['ok']} |")
    e_n, e_t, e_m, n = errs[h_fine]
    metrics = {"N_rel_err_max": e_n, "T_err_over_gross_max": e_t, "M_rel_err_max": e_m}
    thresholds = {"N_rel_err_max": 0.01, "T_err_over_gross_max": 0.01, "M_rel_err_max": 0.01}
    return CaseResult(case="din19700_dam",
                      reference="statics of the free body above each section (self-weight, "
                                "a_h inertia, hydrostatic + Westergaard face pressure)",
                      metrics=metrics, thresholds=thresholds, n_particles=n,
                      extra={"markdown": "\n".join(md), "din_table": table})
