"""Validation case ``dam_reservoir_izone``: the seed's simplified coupling (virtual boundary
line + interaction zone, seed §5.2, 5.8–5.10; :mod:`mfjax.coupling.interaction`) on the
coupled dam–reservoir case, next to the hybrid variant, against the same references.

Set-up, read-out and references are those of ``dam_reservoir`` (its ``setup``, ``run``,
``errors`` and ``nonlinear_reference``: the shipped scene at dx, step a_h = 0.5, 1, 5, 10
m/s², p_d = p(a_h) − p(0) of the same variant's run at rest, instantaneous at the cycle
nearest 0.17 s, relative L2 over the wetted height), with ``coupling.variant =
"interaction_zone"`` the only change. Both variants run here, on the same machine in the
same session, so the costs compare. The interaction-zone face pressure is read at the
fluid's edge, dx/2 from the face, with Adami's extrapolation of each particle's pressure
(a read-out: the solid's load is the reaction of the line terms, :func:`mfjax.coupling.
interaction.line_load`).

Metrics: ``face_p_rel_l2_max`` (≤ 0.03, as ``dam_reservoir``): the largest over a_h of the
interaction zone's error against the **nonlinear reference of the same model** (the
Lagrangian grid solver coupled to the model's own EFG dam, 160 × 80 cells: the main case's
reference, run the same way, once per a_h for every variant here); the exact acoustic
(``face_p_rel_l2_acoustic_*``) and incompressible errors reported beside it.
``interface_force_mismatch_max`` (≤ 0.01): the largest over a_h and cycles of |F_line −
Σ f_I| / |F_line| (F_line the reaction of the line terms, the whole force the face exerts
on the water; Σ f_I the same reaction handed to the solid, so this checks the transfer);
``rest_interface_force_mismatch_max`` the rest run's. The hybrid variant's
and the quasi-static solid's (the seed's choice for this variant; a_h = 1 and 10) are
reported.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .. import CaseResult, register
from . import dam_reservoir as D

IZ = {"coupling.variant": "interaction_zone"}
A_QS = (1.0, 10.0)


def _resultants(model, params, r, r0, a):
    """Hydrodynamic face resultants F_x [N/m] at the cycle nearest 0.17 s: the fluid's own
    (hybrid: SPH force on the rows; interaction zone: the line's reaction), the sampled
    traction's (Σ f_I), the exact acoustic one (the same Gauss quadrature), and the rest
    run's sampled / fluid ratio (1 for a face read without bias)."""
    from ...scenes.coupled import record_at
    from ..references import reservoir as ref

    k = record_at(r, D.T_READ)
    k0 = record_at(r0, D.T_READ)
    y, w = np.asarray(model.face.points)[:, 1], np.asarray(model.face.weights)
    wet = y <= D.H
    pc = ref.compressible(y[wet], D.H, a, float(r.t[k]), float(params.sph.c0), L=D.L)
    nx = np.asarray(model.face.normals)[:, 0]
    ro = lambda rr, kk: float(-np.sum(w * nx * np.asarray(rr.p_face[kk])))  # noqa: E731
    return {"F_fluid_d": float(r.fluid_force[k, 0] - r0.fluid_force[k0, 0]),
            "F_sampled_d": float(r.solid_force[k, 0] - r0.solid_force[k0, 0]),
            "F_readout_d": ro(r, k) - ro(r0, k0),
            "F_acoustic": float(np.sum(w[wet] * pc)),
            "rest_sampled_over_fluid": float(r0.solid_force[k0, 0] / r0.fluid_force[k0, 0]),
            "rest_readout_over_fluid": ro(r0, k0) / float(r0.fluid_force[k0, 0])}


def _study(model, params, state, ex, a_values, refs):
    """Rest run and one run per a_h; errors vs the exact acoustic solution, the
    incompressible series and the nonlinear flexible reference of ``refs`` (a dict a_h ->
    (t, y, p_d), filled here by the first study that needs it: the same reference for every
    variant of the same scene and read-out time)."""
    out = {"rest": D.run(model, params, state, ex, 0.0)}
    for a in a_values:
        r, w = D.run(model, params, state, ex, a)
        e_c, e_i, y, pd, pc = D.errors(model, r, out["rest"][0], params, a)
        t = D.profile(model, r, out["rest"][0], params)[2]
        if a not in refs or abs(refs[a][0] - t) > 1e-9:
            # the main case's reference, run the same way (dam_reservoir.nonlinear_reference)
            refs[a] = (t, y, D.nonlinear_reference(model, ex, params, a, t, y,
                                                   D.lagrangian_dam(model, ex),
                                                   D.NL_GRID[False])[1])
        out[a] = {"records": r, "wall_s": w, "e_c": e_c, "e_i": e_i, "y": y, "pd": pd, "pc": pc,
                  "e_nl": ref_l2(y, pd, refs[a][2]), "nl": refs[a][2],
                  "mismatch": float(np.max(r.mismatch[1:])), "cycles": len(r.t) - 1,
                  "F_nl": _quadrature(model, refs[a][2]),
                  **_resultants(model, params, r, out["rest"][0], a)}
    return out


def _quadrature(model, p_wet):
    """F_x [N/m] of a face pressure p_wet on the wetted Gauss points (sorted by height, as
    :func:`~mfjax.scenes.coupled.hydrodynamic_profile`) by the face quadrature."""
    y, w = np.asarray(model.face.points)[:, 1], np.asarray(model.face.weights)
    o = np.argsort(y)
    ww = w[o][y[o] <= D.H]
    return float(np.sum(ww * np.asarray(p_wet)))


def ref_l2(y, pd, pref):
    from ..references import reservoir as ref

    return ref.face_profile_l2(y, pd, pref)


def _figure(iz, hy, dx, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...io.figures import _save

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for a in D.A_H:
        sc = 1000.0 * a * D.H
        ln, = ax[0].plot(iz[a]["pd"] / sc, iz[a]["y"] / D.H, "o", ms=2.5,
                         label=f"interaction zone a_h = {a:g}")
        ax[0].plot(hy[a]["pd"] / sc, hy[a]["y"] / D.H, "x", ms=3, color=ln.get_color())
        ax[0].plot(iz[a]["pc"] / sc, iz[a]["y"] / D.H, ":", color=ln.get_color())
        ax[0].plot(iz[a]["nl"] / sc, iz[a]["y"] / D.H, "-", lw=0.8, color=ln.get_color())
        ax[1].plot(iz[a]["records"].t[1:], iz[a]["records"].mismatch[1:], color=ln.get_color(),
                   label=f"interaction zone a_h = {a:g}")
        ax[1].plot(hy[a]["records"].t[1:], hy[a]["records"].mismatch[1:], "--",
                   color=ln.get_color(), lw=0.8)
    ax[0].set(xlabel="p_d / (ρ a_h H)", ylabel="y / H",
              title=f"t = 0.17 s, dx = {dx:.3g} m: o interaction zone, x hybrid,\n"
                    "— nonlinear flexible ref., : exact acoustic (rigid)")
    ax[1].axhline(0.01, color="k", ls="--", lw=0.8)
    ax[1].set(xlabel="t [s]", ylabel="|F_fluid − Σ f_I| / |F_fluid|", yscale="log",
              title="force mismatch per cycle (solid: interaction zone, dashed: hybrid)")
    for a_ in ax:
        a_.grid(alpha=0.3)
        a_.legend(fontsize=7)
    _save(fig, path, dpi=110)


@register("dam_reservoir_izone")
def case(quick: bool = False) -> CaseResult:
    dx = D.DX[quick]
    refs = {}
    mi, pi, si, exi = D.setup(dx, IZ)
    iz = _study(mi, pi, si, exi, D.A_H, refs)
    mh, ph, sh, exh = D.setup(dx)
    hy = _study(mh, ph, sh, exh, D.A_H, refs)
    qs_model = dataclasses.replace(mi, solid_mode="quasi_static")
    qs = _study(qs_model, pi, si, exi, A_QS, refs)
    metrics, rows, res_rows = {}, [], []
    for a in D.A_H:
        t = f"a{a:g}"
        # the threshold's error, as in dam_reservoir: vs the nonlinear flexible reference
        metrics[f"face_p_rel_l2_{t}"] = iz[a]["e_nl"]
        metrics[f"face_p_rel_l2_acoustic_{t}"] = iz[a]["e_c"]
        metrics[f"face_p_rel_l2_incompressible_{t}"] = iz[a]["e_i"]
        metrics[f"interface_force_mismatch_{t}"] = iz[a]["mismatch"]
        metrics[f"hybrid_face_p_rel_l2_{t}"] = hy[a]["e_nl"]
        metrics[f"hybrid_face_p_rel_l2_acoustic_{t}"] = hy[a]["e_c"]
        metrics[f"hybrid_interface_force_mismatch_{t}"] = hy[a]["mismatch"]
        metrics[f"izone_vs_hybrid_rel_l2_{t}"] = float(
            np.linalg.norm(iz[a]["pd"] - hy[a]["pd"]) / np.linalg.norm(hy[a]["pd"]))
        for k in ("F_fluid_d", "F_sampled_d", "F_readout_d"):
            metrics[f"{k}_over_acoustic_{t}"] = iz[a][k] / iz[a]["F_acoustic"]
            metrics[f"hybrid_{k}_over_acoustic_{t}"] = hy[a][k] / hy[a]["F_acoustic"]
        metrics[f"F_nonlinear_d_over_acoustic_{t}"] = iz[a]["F_nl"] / iz[a]["F_acoustic"]
        res_rows.append(f"| {a:g} | {iz[a]['F_acoustic'] / 1e3:.1f} | "
                        f"{iz[a]['F_nl'] / 1e3:.1f} | "
                        f"{iz[a]['F_fluid_d'] / 1e3:.1f} | {iz[a]['F_sampled_d'] / 1e3:.1f} | "
                        f"{iz[a]['F_readout_d'] / 1e3:.1f} | "
                        f"{hy[a]['F_fluid_d'] / 1e3:.1f} | {hy[a]['F_sampled_d'] / 1e3:.1f} | "
                        f"{iz[a]['rest_sampled_over_fluid']:.4f} | "
                        f"{iz[a]['rest_readout_over_fluid']:.4f} | "
                        f"{hy[a]['rest_sampled_over_fluid']:.4f} |")
        qrow = qs.get(a)
        if qrow is not None:
            metrics[f"quasi_static_face_p_rel_l2_{t}"] = qrow["e_nl"]
            metrics[f"quasi_static_face_p_rel_l2_acoustic_{t}"] = qrow["e_c"]
            metrics[f"quasi_static_interface_force_mismatch_{t}"] = qrow["mismatch"]
        rows.append(
            f"| {a:g} | {iz[a]['e_nl']:.4f} | {hy[a]['e_nl']:.4f} | "
            f"{'' if qrow is None else format(qrow['e_nl'], '.4f')} | {iz[a]['e_c']:.4f} | "
            f"{hy[a]['e_c']:.4f} | {iz[a]['e_i']:.4f} | "
            f"{hy[a]['e_i']:.4f} | {metrics[f'izone_vs_hybrid_rel_l2_{t}']:.4f} | "
            f"{iz[a]['mismatch']:.4f} | {hy[a]['mismatch']:.4f} | "
            f"{'' if qrow is None else format(qrow['mismatch'], '.4f')} | "
            f"{iz[a]['wall_s']:.0f} | {hy[a]['wall_s']:.0f} |")
    for k in ("face_p_rel_l2", "interface_force_mismatch", "hybrid_face_p_rel_l2",
              "hybrid_interface_force_mismatch", "face_p_rel_l2_incompressible",
              "face_p_rel_l2_acoustic", "hybrid_face_p_rel_l2_acoustic"):
        metrics[f"{k}_max"] = max(metrics[f"{k}_a{a:g}"] for a in D.A_H)
    metrics["wall_per_cycle_izone_s"] = float(np.mean([iz[a]["wall_s"] / iz[a]["cycles"]
                                                       for a in D.A_H]))
    metrics["wall_per_cycle_hybrid_s"] = float(np.mean([hy[a]["wall_s"] / hy[a]["cycles"]
                                                        for a in D.A_H]))
    metrics["rest_interface_force_mismatch_max"] = float(np.max(iz["rest"][0].mismatch[1:]))
    thresholds = {"face_p_rel_l2_max": 0.03, "interface_force_mismatch_max": 0.01}
    dev_fl = [iz[a]["F_fluid_d"] / iz[a]["F_nl"] - 1 for a in D.A_H]
    dev_ro = [iz[a]["F_readout_d"] / iz[a]["F_nl"] - 1 for a in D.A_H]
    _figure(iz, hy, dx, D.DOCS / "dam_reservoir_izone.png")
    n_iz = int(np.sum(np.asarray(si.kind) == 0))
    n_walls = (int(si.x.shape[0]) - n_iz, int(sh.x.shape[0]) - int(np.sum(np.asarray(sh.kind) == 0)))
    md = [("**Quick mode** (`--quick`: dx = 10/33 m; full: 0.2 m). " if quick else "") +
          f"Scene `dam_reservoir` at dx = {dx:.3g} m ({n_iz} fluid particles, {mi.problem.n_nodes} "
          f"EFG nodes, {exi.n_cycles} cycles × {mi.substeps} SPH step"
          f"{'s' if mi.substeps != 1 else ''}, dynamic solid unless "
          "noted), `coupling.variant = \"interaction_zone\"` against the shipped hybrid variant, "
          "same read-out as `dam_reservoir` (p_d = p(a_h) − p(0) of the variant's own run at "
          "rest, instantaneous at the cycle nearest 0.17 s; relative L2 over the wetted height). "
          "Interaction zone: the face is a Lennard-Jones line (4.28, D = "
          f"{float(pi.sph.lj_D):.4g} m²/s², r0 = {float(pi.sph.lj_r0):.4g} m) moving with the "
          "EFG face; the fluid starts at distance dx from it, its first column placed where the "
          "repulsion balances its acceleration at rest; **not in the seed**, the fluid's kernel "
          "support missing behind the line is filled analytically (the fluid's lattice "
          "continued behind its edge, dx/2 from the line, with Adami's extrapolated pressure; "
          "Adami et al. 2012, Marrone et al. 2011; `coupling.interaction`). **The load on the "
          "solid** (not in the seed, which integrates the sampled 5.10 pressure, 5.9): the "
          "reaction of the line terms pair by pair — each fluid particle's repulsion at its "
          "foot and each of its virtual-lattice pair forces where the virtual point lies "
          "along the face, split between the two neighbouring face Gauss points, then "
          "f_I = Σ_q Φ_I(x_q) F_q (`coupling.interaction.line_load`, `coupling.interface.nodal_forces`): "
          "Newton's third law between the discrete fluid and the wall, as loads on bodies "
          "are summed from fluid–boundary pair forces (Bouscasse et al. 2013, J. Fluids "
          "Struct. 42; Fourey et al. 2017, Comput. Phys. Commun. 217), so the force the "
          "solid receives is the force the line applies to the fluid by construction (the "
          "mismatch is the shape functions' partition of unity and round-off). **The face "
          "pressure** (the read-out the metric scores, no longer the load): at the fluid's "
          "edge, dx/2 from the face, each particle's pressure carried there by the momentum "
          "balance, Σ_j [p_j + ρ_j (g + a_body − a_face)·(x − x_j)] V_j W / Σ_j V_j W "
          "(Adami et al. 2012, eq. 27), at the shifted face Gauss points. Wall rows: "
          f"{n_walls[0]} (interaction zone; no face rows) vs {n_walls[1]} (hybrid). Wall time "
          "of one run after its compilation (shared 2-core machine under load: noisy).", "",
          "**Why the seed's line alone fails** (measured, `dam_reservoir_izone_layer.md`): "
          "without the missing-support term the symmetric SPH pressure sum pulls every "
          "particle within one kernel support toward the line (≈ 2 p/ρ × the kernel "
          "gradient's integral over the empty zone and solid); the line's repulsion holds "
          "only the first column, so the next ones are pressed onto it until their own "
          "pressure gradient balances the pull: an over-pressure layer two columns thick, "
          "+17 % / +6 % of ρ g (H − y) at the first / second column, the same at dx = 0.4, "
          "10/33 and 0.2 m (thickness ∝ dx, size independent of it), which 5.10 at dx reads "
          "(before the fix, this case: face error 0.21, force mismatch 0.27). With the term "
          "the first column is the bulk's to 0.4 %.", "",
          "**Force balance.** The rest run's line reaction is "
          f"{1 / iz[D.A_H[0]]['rest_readout_over_fluid']:.4f} × the read-out's resultant: the "
          "reaction is the momentum the discrete fluid exchanges with the line, for a "
          "uniform p that p times the lattice's second kernel moment (0.974 at h = 2.6 dx, Wendland "
          "C2), while the Shepard read-out gives p itself; at rest the read-out / reaction "
          "is 1.021 / 1.017 / 1.012 at dx = 0.4 / 10/33 / 0.2 m "
          "(dam_reservoir_izone_layer.md): a difference of O(dx), which the dynamic "
          "resultants share — at 0.17 s the reaction is "
          f"{100 * min(dev_fl):.1f}–{100 * max(dev_fl):.1f} % above the nonlinear "
          "reference's resultant, the read-out "
          f"{100 * min(dev_ro):+.1f} to {100 * max(dev_ro):+.1f} % from it (table below). "
          "With the read-out as the load "
          "(the seed's 5.9/5.10, the previous version of this variant) that lattice factor "
          "and the start-up transient at a_h = 10 were the mismatch (0.019 at a_h ≤ 1, "
          "0.047 at a_h = 10, quick, 2026-12-18); with the reaction as the load it is "
          f"{metrics['interface_force_mismatch_max']:.1e}.", "",
          "**What still fails: the face pressure** "
          f"({metrics['face_p_rel_l2_max']:.4f} against the nonlinear reference, limit "
          f"0.03; hybrid {metrics['hybrid_face_p_rel_l2_max']:.4f}, same session). Measured "
          "(quick, dx = 10/33 m): the error is not the read-out's — it is a wave-like "
          "pattern along the height, ± 0.03–0.05 ρ a_h H at 4–5 m, 6–7 m and 8.5–9.5 m, "
          "with the same shape and the same scaled size at a_h = 0.5 and 10 (linear "
          "response) and shared by the hybrid variant (its errors there: ± 0.03–0.045), "
          "larger for the interaction zone near the surface (8.2–9.6 m: −0.06 to −0.08 ρ a_h H "
          "against the hybrid's −0.03 to −0.05). The read-outs tried: 5.10 at dx carried "
          "dx/2 (the previous one): 0.0376 / 0.0391 at a_h = 0.5 / 10; Adami's "
          "extrapolation to the edge (this one): p_d + 0.008 ρ a_h H nearly uniformly (the "
          "one-sided support's centroid bias it removes), 0.0380 / 0.0374 with the load as "
          "the reaction. The shortfall is in the fluid's response next to the line (the "
          "virtual lattice and the zone, dx/2 wider than the hybrid's face gap), not in how "
          "the face is read (the read-out's resultant is the reference's to "
          f"{100 * max(abs(d) for d in dev_ro):.1f} %; the load, the reaction, is "
          f"{100 * max(dev_fl):.1f} % above it at most). Use `hybrid` where the face "
          "pressure matters.", "",
          "| a_h [m/s²] | L2 vs nonlinear ref.: interaction zone | hybrid | interaction zone, "
          "quasi-static | L2 vs acoustic: interaction zone | hybrid | L2 vs incompressible: "
          "interaction zone | hybrid | interaction zone vs hybrid | force mismatch max: "
          "interaction zone | hybrid | interaction zone, quasi-static | wall [s]: interaction "
          "zone | hybrid |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"] + rows + [
          "", "Hydrodynamic face resultant F_x at 0.17 s [kN/m] (run minus rest run): the exact "
          "acoustic one and the nonlinear reference's (same Gauss quadrature), the fluid's own "
          "force on the face (interaction zone: the reaction of the line terms — the whole "
          "force the face exerts on the water; hybrid: the SPH force on the hybrid rows), the "
          "solid's load Σ f_I and (interaction zone) the read-out's quadrature; and, in the "
          "rest run at 0.17 s, load or read-out / fluid.", "",
          "| a_h [m/s²] | acoustic | nonlinear ref. | interaction zone: line reaction | "
          "solid's load (Σ f_I) | read-out | hybrid: SPH rows | sampled (MLS) | rest load / "
          "fluid: interaction zone | rest read-out / fluid: interaction zone | rest sampled / "
          "fluid: hybrid |",
          "|---|---|---|---|---|---|---|---|---|---|---|"] + res_rows + [
          "", "![interaction zone vs hybrid](dam_reservoir_izone.png)"]
    return CaseResult(case="dam_reservoir_izone",
                      reference="nonlinear face pressure of the same model, flexible dam "
                      "(Lagrangian grid solver coupled to the EFG dam, as dam_reservoir); exact "
                      "acoustic face pressure of a rigid dam, step a_h (Chopra 1967); "
                      "incompressible series (seed 6.97); interface force balance; the hybrid "
                      "variant (same scene, same session)",
                      metrics=metrics, thresholds=thresholds, n_particles=n_iz,
                      extra={"markdown": "\n".join(md)})
