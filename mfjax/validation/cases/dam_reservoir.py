"""Validation case ``dam_reservoir``: the coupled dam–reservoir earthquake case (seed §6.3–6.5,
issue 12 §3): gravity dam (EFG, 12.2 m, E = 21 GPa) and reservoir (SPH, 20 m × 10 m), dam and
tank shaken by a step a_h = 0.5, 1, 5, 10 m/s², staggered hybrid coupling (mfjax.coupling).

Set-up: the shipped scene ``scenes/dam_reservoir.toml`` (its defaults), overriding only dx
(quick: 10/33 m; full: 0.2 m) and a_h. One build per resolution (with a_h = 10 m/s², so the
fixed dt meets the force limit of every a_h); a_h is a traced parameter.

Read-out (as ``dam_reservoir_rigid``): the hydrodynamic face pressure p_d = p(a_h) − p(0),
p(0) the same run at rest (the model's own hydrostatic state), at the face Gauss points,
**instantaneous** at the cycle nearest t = 0.17 s (cycles every substeps·dt ≈ 5 ms; the
reference is evaluated at that cycle's time).

References and metrics:
- ``face_p_rel_l2_max`` (threshold 0.03): the largest over a_h of the relative L2 error of
  p_d over the wetted height vs the **exact acoustic solution for a rigid dam** at c0
  (Chopra 1967, :func:`mfjax.validation.references.reservoir.compressible`, closed tank of
  length L). At c0 = 99 m/s the incompressible series (seed 6.97) is 0.45 away from the
  acoustic solution itself at 0.17 s (see ``dam_reservoir_rigid``: the acoustic period
  4H/c0 = 0.40 s exceeds the window before the far wall's signal), so the 0.03 of the issue
  against the incompressible series is physically unreachable at the scene's c0; the
  distance to it is reported (``face_p_rel_l2_incompressible_max``). The flexible dam's own
  effect is part of the error against the rigid-dam reference and is reported separately:
  ``flex_vs_rigid_rel_l2_max`` (hybrid vs the rigid variant, same resolution).
- ``interface_force_mismatch_max`` (threshold 0.01): the largest over a_h and cycles of
  |F_SPH − Σ_I f_I| / |F_SPH|, F_SPH the force of the fluid on the hybrid rows (the cycle's
  last sub-step, at t_{n+1} − dt/2),
  Σ f_I the resultant the dam receives from the sampled face pressure (5.7, 5.9).
- resolution study at a_h = 1 m/s² (full: dx = 10/33, 0.2, 0.1 m; quick: 10/33 m only): errors,
  mismatch and wall time.
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from .. import CaseResult, register
from ..references import reservoir as ref

H, L = 10.0, 20.0
T_READ = 0.17
A_H = (0.5, 1.0, 5.0, 10.0)
DX = {True: 10.0 / 33.0, False: 0.2}                      # main resolution (quick, full)
# 0.3 m does not divide the 10 m x 20 m reservoir (the scene refuses it): 10/33 m stands in
DX_STUDY = {True: (10.0 / 33.0,), False: (10.0 / 33.0, 0.2, 0.1)}  # resolution study, a_h = 1
DOCS = Path(__file__).resolve().parents[3] / "docs" / "validation"


def setup(dx: float, overrides: dict | None = None, t_end: float = 0.18):
    """(model, params, state, extras) of the shipped scene at spacing dx (built with
    a_h = 10 m/s²)."""
    from ...scenes import load_scene
    from ...scenes.coupled import build_coupled

    sc = load_scene("dam_reservoir", {"resolution.dx": dx, "time.t_end": t_end,
                                      "physics.body.amplitude": [10.0, 0.0],
                                      **(overrides or {})})
    return build_coupled(sc)


def with_a_h(params, a_h: float):
    import jax.numpy as jnp

    amp = jnp.zeros_like(params.sph.body_amp).at[0].set(a_h)
    return params._replace(sph=params.sph._replace(body_amp=amp))


def run(model, params, state, ex, a_h: float):
    """One coupled run; returns (records, wall time [s])."""
    from ...coupling.staggered import simulate_coupled

    t0 = time.perf_counter()
    r = simulate_coupled(model, with_a_h(params, a_h), state, ex.n_cycles,
                         chunk=max(1, ex.n_cycles), mats=ex.mats).records
    return r, time.perf_counter() - t0


def profile(model, r, r0, params):
    """(y [m], p_d [Pa], acoustic reference [Pa], t_read [s]) on the wetted face."""
    from ...scenes.coupled import hydrodynamic_profile, record_at

    y, pd = hydrodynamic_profile(model, r, T_READ, rest=r0)
    t = float(r.t[record_at(r, T_READ)])
    wet = y <= H
    return y[wet], pd[wet], t


def errors(model, r, r0, params, a_h):
    y, pd, t = profile(model, r, r0, params)
    pc = ref.compressible(y, H, a_h, t, float(params.sph.c0), L=L)
    pi = ref.incompressible(y, H, a_h)
    return ref.face_profile_l2(y, pd, pc), ref.face_profile_l2(y, pd, pi), y, pd, pc


def study(dx: float, a_values=A_H, rigid: bool = True):
    """Runs at one resolution: rest, every a_h (hybrid) and, with ``rigid``, the rigid
    variant; returns a dict of records, errors and costs."""
    model, params, state, ex = setup(dx)
    out = {"dx": dx, "n_fluid": int(np.sum(np.asarray(state.kind) == 0)),
           "n_nodes": model.problem.n_nodes, "n_cycles": ex.n_cycles,
           "substeps": model.substeps, "dt": ex.sph.dt, "model": model, "params": params}
    out["rest"], _ = run(model, params, state, ex, 0.0)
    rigid_model = dataclasses.replace(model, variant="rigid") if rigid else None
    if rigid:
        out["rigid_rest"], _ = run(rigid_model, params, state, ex, 0.0)
    for a in a_values:
        r, w = run(model, params, state, ex, a)
        e_c, e_i, y, pd, pc = errors(model, r, out["rest"], params, a)
        row = {"records": r, "wall_s": w, "e_c": e_c, "e_i": e_i, "y": y, "pd": pd, "pc": pc,
               "mismatch": float(np.max(r.mismatch[1:]))}
        if rigid:
            rr, _ = run(rigid_model, params, state, ex, a)
            e_cr, e_ir, _, pdr, _ = errors(model, rr, out["rigid_rest"], params, a)
            row.update(e_c_rigid=e_cr, e_i_rigid=e_ir, pd_rigid=pdr,
                       flex_vs_rigid=ref.face_profile_l2(y, pd, pdr),
                       mismatch_rigid=float(np.max(rr.mismatch[1:])))
        out[a] = row
    return out


def _figure(s, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    yy = np.linspace(0, H, 201)
    for a in A_H:
        row = s[a]
        sc = 1000.0 * a * H
        ln, = ax[0].plot(row["pd"] / sc, row["y"] / H, "o", ms=2.5, label=f"flexible a_h = {a:g}")
        if "pd_rigid" in row:
            ax[0].plot(row["pd_rigid"] / sc, row["y"] / H, "x", ms=3, color=ln.get_color())
        ax[0].plot(row["pc"] / sc, row["y"] / H, ":", color=ln.get_color())
    ax[0].plot(ref.incompressible(yy, H, 1.0) / (1000.0 * H), yy / H, "k-", lw=2,
               label="incompressible series (6.97)")
    ax[0].plot(ref.westergaard(yy, H, 1.0) / (1000.0 * H), yy / H, "k--", label="Westergaard")
    ax[0].set(xlabel="p_d / (ρ a_h H)", ylabel="y / H",
              title=f"t = 0.17 s, dx = {s['dx']:.3g} m (o flexible, x rigid, : exact acoustic)")
    for a in A_H:
        r = s[a]["records"]
        ax[1].plot(r.t[1:], r.mismatch[1:], label=f"a_h = {a:g}")
    ax[1].axhline(0.01, color="k", ls="--", lw=0.8)
    ax[1].set(xlabel="t [s]", ylabel="|F_SPH − Σ f_I| / |F_SPH|", yscale="log",
              title="interface force mismatch per cycle")
    for a_ in ax:
        a_.grid(alpha=0.3)
        a_.legend(fontsize=7)
    from ...io.figures import _save

    _save(fig, path, dpi=110)


@register("dam_reservoir")
def case(quick: bool = False) -> CaseResult:
    dx_main = DX[quick]
    s = study(dx_main)
    metrics, rows = {}, []
    for a in A_H:
        row = s[a]
        tag = f"a{a:g}"
        metrics[f"face_p_rel_l2_{tag}"] = row["e_c"]
        metrics[f"face_p_rel_l2_incompressible_{tag}"] = row["e_i"]
        metrics[f"face_p_rel_l2_rigid_{tag}"] = row["e_c_rigid"]
        metrics[f"flex_vs_rigid_rel_l2_{tag}"] = row["flex_vs_rigid"]
        metrics[f"interface_force_mismatch_{tag}"] = row["mismatch"]
        rows.append(f"| {a:g} | {row['e_c']:.4f} | {row['e_c_rigid']:.4f} | {row['e_i']:.4f} | "
                    f"{row['flex_vs_rigid']:.4f} | {row['pd'][0] / 1e3:.2f} | "
                    f"{row['pd_rigid'][0] / 1e3:.2f} | {row['pc'][0] / 1e3:.2f} | "
                    f"{row['mismatch']:.4f} | {row['wall_s']:.0f} |")
    metrics["face_p_rel_l2_max"] = max(metrics[f"face_p_rel_l2_a{a:g}"] for a in A_H)
    metrics["face_p_rel_l2_incompressible_max"] = max(
        metrics[f"face_p_rel_l2_incompressible_a{a:g}"] for a in A_H)
    metrics["flex_vs_rigid_rel_l2_max"] = max(metrics[f"flex_vs_rigid_rel_l2_a{a:g}"] for a in A_H)
    metrics["interface_force_mismatch_max"] = max(
        metrics[f"interface_force_mismatch_a{a:g}"] for a in A_H)
    thresholds = {"face_p_rel_l2_max": 0.03, "interface_force_mismatch_max": 0.01}
    res_rows = []
    for dx in DX_STUDY[quick]:
        if abs(dx - dx_main) < 1e-12:
            sr = s
        else:
            sr = study(dx, (1.0,), rigid=False)
        row = sr[1.0]
        metrics[f"resolution_face_p_rel_l2_dx{dx:.3g}"] = row["e_c"]
        metrics[f"resolution_mismatch_dx{dx:.3g}"] = row["mismatch"]
        res_rows.append(f"| {dx:.3g} | {sr['n_fluid']} | {sr['n_nodes']} | {sr['n_cycles']} × "
                        f"{sr['substeps']} | {row['e_c']:.4f} | {row['e_i']:.4f} | "
                        f"{row['mismatch']:.4f} | {row['wall_s']:.0f} |")
    _figure(s, DOCS / "dam_reservoir.png")
    md = [("**Quick mode** (`--quick`: dx = 10/33 m, no resolution study (only 10/33 m); the "
           "full run uses dx = 0.2 m and the study 10/33, 0.2, 0.1 m). " if quick else "") +
          f"Coupled gravity dam (EFG, {s['n_nodes']} nodes, E = 21 GPa) and reservoir "
          f"{H:g} m × {L:g} m (SPH, dx = {dx_main:.3g} m, {s['n_fluid']} fluid particles, "
          f"c0 = {float(s['params'].sph.c0):.2f} m/s), hybrid staggered coupling with "
          f"{s['substeps']} SPH steps per Newmark step, step a_h at t = 0. p_d = p(a_h) − "
          "p(0) (run at rest) at the face Gauss points, **instantaneous** at the cycle "
          "nearest 0.17 s, relative L2 over the wetted height: vs the exact acoustic solution "
          "for a rigid dam (the threshold 0.03), the same for the rigid-dam variant, vs the "
          "incompressible series (reported: 0.45 apart from the acoustic solution itself at "
          "this c0), and flexible vs rigid. Mismatch: the largest over the cycles of "
          "|F_SPH − Σ f_I| / |F_SPH| (threshold 0.01). Wall time of one run (shared 2-core "
          "machine under load, noisy; incl. compilation).", "",
          "| a_h [m/s²] | L2 flexible vs acoustic | L2 rigid vs acoustic | L2 flexible vs "
          "incompressible | flexible vs rigid | p_d base flexible [kPa] | rigid [kPa] | "
          "acoustic [kPa] | force mismatch max | wall [s] |",
          "|---|---|---|---|---|---|---|---|---|---|"] + rows + [
          "", "Resolution study, a_h = 1 m/s² (flexible dam):", "",
          "| dx [m] | fluid particles | EFG nodes | cycles × SPH steps | L2 vs acoustic | "
          "L2 vs incompressible | force mismatch max | wall [s] |",
          "|---|---|---|---|---|---|---|---|"] + res_rows + ["",
          "![dam reservoir](dam_reservoir.png)"]
    return CaseResult(case="dam_reservoir",
                      reference="exact acoustic face pressure of a rigid dam, step a_h "
                      "(Chopra 1967); incompressible series (Westergaard 1933, seed 6.97); "
                      "interface force balance", metrics=metrics, thresholds=thresholds,
                      n_particles=s["n_fluid"], extra={"markdown": "\n".join(md)})
