"""Which sound speed c0 lets the dam-face pressure of the coupled case be compared with the
exact incompressible series (seed 6.97), and what a closed 20 m tank does to that comparison
(issue 12 §3: "instantaneous, or averaged over one acoustic period 4H/c0 around 0.17 s").

Writes docs/validation/dam_reservoir_c0.md (+ .json):
1. analytic (exact acoustic step response, Chopra 1967, mfjax.validation.references.reservoir):
   rel. L2 over the wetted height at t = 0.17 s of the instantaneous profile and of its mean
   over [0.17 − 2H/c0, 0.17 + 2H/c0] against the incompressible series, for an infinite
   reservoir and for the scene's closed 20 m tank (far wall moving with the tank);
2. SPH (the shipped coupled scene, quick resolution dx = 10/33 m, hybrid flexible dam) at
   c0 = 600 m/s for a_h = 1 m/s²: in the 20 m tank, and in a reservoir long enough that the
   far wall's signal misses the window (L = 410 dx = 124.2 m > c0 (0.17 + 2H/c0) = 122 m; a
   whole number of particles); the window
   mean of the measured p_d against the incompressible series and against the exact acoustic
   window mean of the same tank; wall times.

Usage: PYTHONPATH=. python3 scripts/dam_reservoir_c0.py [--analytic-only | --from-json]
(--from-json: rewrite the Markdown from the stored JSON, no runs)
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mfjax.validation.cases import dam_reservoir as dr  # noqa: E402
from mfjax.validation.references import reservoir as ref  # noqa: E402

H, T = 10.0, 0.17
C0S = (99.05, 150.0, 200.0, 300.0, 400.0, 500.0, 600.0, 800.0, 1000.0, 1483.0)


def analytic():
    y = np.linspace(0.0, H, 201)
    inc = ref.incompressible(y, H, 1.0)
    rows = []
    for c in C0S:
        kw = dict(n_terms=200, k_terms=2000)
        rows.append({
            "c0": c, "period": 4 * H / c,
            "inst_inf": ref.face_profile_l2(y, ref.compressible(y, H, 1.0, T, c), inc),
            "avg_inf": ref.face_profile_l2(y, ref.compressible_window(y, H, 1.0, T, c), inc),
            "inst_tank": ref.face_profile_l2(y, ref.compressible(y, H, 1.0, T, c, L=20.0, **kw), inc),
            "avg_tank": ref.face_profile_l2(y, ref.compressible_window(y, H, 1.0, T, c, L=20.0,
                                                                       **kw), inc)})
    return rows


def sph(c0: float, L: float, a_h: float = 1.0, dx: float = 10.0 / 33.0):
    w = 4 * H / c0
    t0 = time.perf_counter()
    model, params, state, ex = dr.setup(dx, dr.reservoir_overrides(c0=c0, L=L),
                                        t_end=T + w / 2 + 0.002)
    t_setup = time.perf_counter() - t0
    r0, w0 = dr.run(model, params, state, ex, 0.0)
    r, wa = dr.run(model, params, state, ex, a_h)
    y, mean = dr.window_mean_profile(model, r, r0, T, w)
    y_i, inst, t_i = dr.profile(model, r, r0, params)
    inc = ref.incompressible(y, H, a_h)
    kw = dict(n_terms=200, k_terms=2000)
    ac_win = ref.compressible_window(y, H, a_h, T, c0, L=L, **kw)
    ac_inst = ref.compressible(y_i, H, a_h, t_i, c0, L=L, **kw)
    return {"c0": c0, "L": L, "a_h": a_h, "dx": dx, "n_fluid": int(np.sum(np.asarray(state.kind) == 0)),
            "n_steps": int(ex.n_cycles * model.substeps), "dt": float(ex.sph.dt),
            "avg_vs_inc": ref.face_profile_l2(y, mean, inc),
            "avg_vs_acoustic_avg": ref.face_profile_l2(y, mean, ac_win),
            "acoustic_avg_vs_inc": ref.face_profile_l2(y, ac_win, inc),
            "inst_vs_acoustic": ref.face_profile_l2(y_i, inst, ac_inst),
            "inst_vs_inc": ref.face_profile_l2(y_i, inst, ref.incompressible(y_i, H, a_h)),
            "mismatch": float(np.max(r.mismatch[1:])), "base_mean_kPa": float(mean[0] / 1e3),
            "base_inc_kPa": float(inc[0] / 1e3), "setup_s": t_setup, "wall_rest_s": w0,
            "wall_s": wa}


def main():
    dst = ROOT / "docs" / "validation"
    if "--from-json" in sys.argv:
        out = json.loads((dst / "dam_reservoir_c0.json").read_text())
    else:
        out = {"analytic": analytic()}
    if "--analytic-only" not in sys.argv and "--from-json" not in sys.argv:
        out["sph"] = []
        for L in (20.0, 410 * 10.0 / 33.0):
            out["sph"].append(sph(600.0, L))
            print(out["sph"][-1], flush=True)
    md = ["## `dam_reservoir`: which c0 for the comparison with the incompressible series",
          "", "Written by `scripts/dam_reservoir_c0.py`. Exact acoustic step response (Chopra "
          "1967) at t = 0.17 s, H = 10 m, rel. L2 over the wetted height against the exact "
          "incompressible series (seed 6.97, infinite reservoir): instantaneous, and averaged "
          "over one acoustic period 4H/c0 around 0.17 s (exact: the mean of a step response "
          "is a ramp response, `reservoir.compressible_window`); for an infinite reservoir "
          "and for the scene's closed 20 m tank (far wall moving with the tank).", "",
          "| c0 [m/s] | 4H/c0 [s] | instantaneous, infinite | window mean, infinite | "
          "instantaneous, 20 m tank | window mean, 20 m tank |", "|---|---|---|---|---|---|"]
    for r in out["analytic"]:
        md.append(f"| {r['c0']:g} | {r['period']:.4f} | {r['inst_inf']:.4f} | "
                  f"{r['avg_inf']:.4f} | {r['inst_tank']:.4f} | {r['avg_tank']:.4f} |")
    md += ["", "A step acceleration excites the acoustic modes with O(1) amplitude at any c0 "
           "(the mode factor ∫₀^{ωt} J₀ overshoots to 1.47 and rings with amplitude "
           "√(2/(π ω t))), so the instantaneous profile is off the incompressible series by "
           "an amount that depends on the phase of the ringing at 0.17 s — 2–45 % for an "
           "infinite reservoir (a small value at c0 = 150 or 500 m/s is a phase accident), "
           "still 11 % at real water's c = 1483 m/s (4H/c = 0.027 s). Averaged over one "
           "period, the infinite reservoir converges (≤ 0.5 % from c0 ≈ 600 m/s). The closed "
           "20 m tank does not: its standing modes Ω_nk = c √((λ_n/H)² + ((2k−1)π/L)²) do not "
           "radiate, the lowest one (√2 ω₁ at L = 2H) has 0.64 of the first mode's static "
           "amplitude and 4H/c0 is not its period, so the window mean stays 3–22 % off at "
           "every c0 (and the far wall's signal, L/c0 after the step, is inside the window "
           "for any c0 since L = 2H)."]
    if "sph" in out:
        md += ["", "SPH, the coupled scene (flexible dam, hybrid coupling, dx = 10/33 m, "
               "a_h = 1 m/s²) at c0 = 600 m/s (a case constant here: `physics.eos.c0`), window "
               "mean of the measured p_d over [0.17 − 2H/c0, 0.17 + 2H/c0] (every cycle "
               "record in it, trapezoid). Wall times on the shared 2-core machine under load "
               "(noisy; incl. compilation).", "",
               "| L [m] | fluid particles | SPH steps | window mean vs incompressible | "
               "window mean vs exact acoustic window mean (same L) | exact acoustic window "
               "mean vs incompressible | instantaneous vs exact acoustic | force mismatch "
               "max | p_d base mean / incompressible [kPa] | wall rest + a_h [s] |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for r in out["sph"]:
            md.append(f"| {r['L']:.1f} | {r['n_fluid']} | {r['n_steps']} | {r['avg_vs_inc']:.4f} | "
                      f"{r['avg_vs_acoustic_avg']:.4f} | {r['acoustic_avg_vs_inc']:.4f} | "
                      f"{r['inst_vs_acoustic']:.4f} | {r['mismatch']:.4f} | "
                      f"{r['base_mean_kPa']:.2f} / {r['base_inc_kPa']:.2f} | "
                      f"{r['wall_rest_s']:.0f} + {r['wall_s']:.0f} |")
    if "sph" in out and len(out["sph"]) == 2:
        a, b = out["sph"]
        md += ["", "Measured: in the 20 m tank the SPH window mean is "
               f"{a['avg_vs_inc']:.3f} off the series — as the exact acoustic window mean of "
               f"that tank is ({a['acoustic_avg_vs_inc']:.3f}); in the {b['L']:.0f} m "
               "reservoir the far wall is out of the window and the exact mean is "
               f"{b['acoustic_avg_vs_inc']:.4f} off the series, but the SPH mean is "
               f"{b['avg_vs_inc']:.3f} off it ({b['avg_vs_acoustic_avg']:.3f} off its own exact "
               "mean): at fixed dx = 10/33 m the SPH's own error grows with c0 (instantaneous vs "
               f"the exact acoustic solution {b['inst_vs_acoustic']:.3f} at c0 = 600 m/s, "
               "0.017 at the scene's c0 = 99 m/s, `dam_reservoir` above; weakly compressible "
               "pressure noise scales with c0 — not separated further here), at "
               f"{a['n_steps']} SPH steps instead of 144 and, in the long reservoir, "
               f"{b['n_fluid'] / a['n_fluid']:.1f}× the particles. "
               "**Decision**: the shipped scene keeps c0 = 10 √(gH) = 99.05 m/s (a higher c0 "
               "buys nothing against the series in the 20 m tank, costs its steps in the "
               "default `mfjax run`, and at 99 m/s the far end does not matter before "
               "L/c0 = 0.20 s), and `dam_reservoir`'s threshold compares instantaneously "
               "with the exact acoustic solution of the scene's own tank, the incompressible "
               "distances reported beside it. The c0 = 600 m/s runs were made at commit "
               "74812e1 (before the initial face load was read from the input state: at "
               "a_h = 1 m/s² that changes the dam's initial equilibrium load by ≈ 1 %)."]
    (dst / "dam_reservoir_c0.md").write_text("\n".join(md) + "\n")
    (dst / "dam_reservoir_c0.json").write_text(json.dumps(out, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
