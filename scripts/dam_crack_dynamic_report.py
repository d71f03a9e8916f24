"""docs/validation/dam_crack_dynamic.md + .png from the json files of
scripts/dam_crack_dynamic.py (stationary K(t)) and scripts/dam_crack_dynamic_growth.py
(growth runs, docs/validation/dam_crack_dynamic_growth_*.json).

Run: PYTHONPATH=. python3 scripts/dam_crack_dynamic_report.py
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

DOCS = Path(__file__).resolve().parents[1] / "docs" / "validation"
K_IC = 1.0e6


def _keq(KI, KII):
    from mfjax.fracture.criteria import mts

    return np.asarray(mts(np.asarray(KI), np.asarray(KII), True, 0.0)[1])


def figure(d, growth):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(d["cases"])
    fig, ax = plt.subplots(2, n, figsize=(3.6 * n, 6.4), sharex=True, squeeze=False)
    for i, c in enumerate(d["cases"]):
        t = np.asarray(c["t"]) * 1e3
        for k, st in (("SPH", "-"), ("Westergaard", "--"), ("inertia", ":")):
            ax[0, i].plot(t, np.asarray(c[k]["K_eq"]) / 1e6, st, lw=1, label=k)
            ax[1, i].plot(t, np.asarray(c[k]["K_I"]) / 1e6, st, lw=1, label=k)
        ps = _keq(*c["Westergaard"]["K_pseudo"]) / 1e6
        ax[0, i].axhline(1.0, color="k", lw=0.8, label="K_Ic")
        ax[0, i].axhline(ps, color="r", lw=0.8, ls="-.", label="pseudo-static")
        ax[1, i].axhline(0.0, color="k", lw=0.5)
        ax[0, i].set(title=f"a0 = {c['a0']:g} m (f1 = {c['f1_hz']:.1f} Hz)")
        ax[1, i].set(xlabel="t [ms]")
    ax[0, 0].set_ylabel("K_eq [MPa√m] (closure rule)")
    ax[1, 0].set_ylabel("K_I [MPa√m] (open crack, no contact)")
    ax[0, 0].legend(fontsize=7)
    fig.suptitle("dam_crack: stationary flaw at y = 2 m under the dynamic earthquake load")
    fig.tight_layout()
    fig.savefig(DOCS / "dam_crack_dynamic.png", dpi=110)
    plt.close(fig)
    if growth:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
        from mfjax.scenes import load_scene
        from mfjax.scenes.solid import solid_model

        poly = solid_model(load_scene("dam_crack")).polygon
        P = np.vstack([poly, poly[:1]])
        ax[0].plot(P[:, 0], P[:, 1], "k-", lw=1)
        for name, g in growth.items():
            p = np.asarray(g["path"])
            ax[0].plot(p[:, 0], p[:, 1], ".-", ms=2, label=name)
            ax[1].plot(np.asarray(g["t"]) * 1e3, np.asarray(g["K_eq"]) / 1e6, lw=1, label=name)
        ax[1].axhline(1.0, color="k", lw=0.8)
        ax[0].set(aspect="equal", xlim=(-0.5, 8), ylim=(-0.3, 4.5), xlabel="x [m]",
                  ylabel="y [m]", title="crack paths (dynamic load)")
        ax[1].set(xlabel="t [ms]", ylabel="K_eq at the current tip [MPa√m]")
        ax[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(DOCS / "dam_crack_dynamic_growth.png", dpi=110)
        plt.close(fig)


# measured by the RSS of the runs and of /tmp probes (VmHWM per phase), 2026-12-18
MEMORY = ["**Memory of the dynamic growth.** The earlier run (a0 1 m, static-form K) was "
          "killed at 18.9 GB RSS at a re-allocation. Measured per phase (VmHWM reset between "
          "phases, a 1081-node stage, 150 408 Gauss points): stage set-up 0.60 GB, the "
          "compiled crack-state program 1.3–1.4 GB (XLA temporaries 0.39 GB), static solve "
          "and factors ≈ 1.0 GB — and the L2 projection's host support query of the new "
          "Gauss points in the old node set **5.04 GB** (one query over all points holds "
          "every fine node within the largest support radius as a candidate of each point; "
          "at the 3379-node window ≈ 19 GB: the kill). The old stage's matrices were not "
          "the cause. Queried in slices of 4096 points: 1.29 GB. The same re-allocation "
          "sequence (a0 1 m: 662 → 758 → 893 → 1066 nodes) peaked at 1.41, 2.76, 4.57, "
          "6.10 GB before the fix; with it the 3379-node dam run's peak is in the table "
          "(first stage 3.95 GB). Pre-flight: `mfjax.scenes.preflight` adds "
          "`DYNAMIC_DENSE_COPIES` = 6 dense [2N, 2N] float64 matrices for growth.load = "
          "\"dynamic\" (3383 nodes: 2.2 GB, estimate 4.0 GB vs 3.95 GB measured at the "
          "first stage) and `run_dynamic_growth` refuses, naming solid.h / "
          "solid.refinement.factor, before anything is built.", ""]


# the growth runs' conclusions (numbers from the table above and the logs)
CONCLUSIONS = [
    "4. **Growth with the dynamic K from a0 = 2 m** (Δa 0.1 m, v_max 200 m/s, dt 0.5 ms, "
    "SPH, ρ∞ 0.6, no Rayleigh damping; a0 = 2 m instead of 1 m for cost: at 1 m the refined "
    "window is cut back at the mouth, so each of the first increments re-allocates — 662 → "
    "758 → 893 → 1066 nodes, 117–360 s each on the loaded machine — while at 2 m the full "
    "3379-node window holds 8 increments; 2 m is statically sub-critical too, K_eq 0.75): "
    "the crack grows at every step the speed bound allows from t = 13.0 ms, K_eq at the "
    "growth steps 1.03–2.2 MPa√m; the path runs down toward the base (≈ −10° after the first "
    "kink, ≈ −30° at 2.6 m, ≈ −37° past 3.5 m: table, figure). As the tip nears the base "
    "the window is shrunk to stay 2 h inside the body (window_near_boundary = \"shrink\": "
    "3379 → 2430 → 1533 → 928 → 836 nodes), so the tip loses its fine nodes and the "
    "re-allocations come every increment. The run **stopped by itself** at t = 24.0 ms after "
    "23 increments (tip ≈ (3.90, 1.12) m + one more 0.1 m, ≈ 1.1 m above the base): the "
    "23rd crack state's assembly flagged SINGULAR_MOMENT (844 nodes; the shrunk window's "
    "coarse strip near the base, the failure the scene comment describes) with the tip "
    "still farther from the base than its disc, so no ligament stop: a runtime failure, "
    "raised with step and location. No arrest: K_eq never fell below K_Ic between growth "
    "steps (1.03–2.2 MPa√m at every one of the 23), wall 1 h 01 min, peak RSS 4.32 GB.",
    "5. **The K_II sign flips are not the missing inertia term.** With the dynamic K, the "
    "first 7 increments of the 2 m run have |K_II| ≤ 0.22 MPa√m and 2 sign changes (the "
    "static-form 1 m run: 6 in 7, |K_II| up to 0.46), but from the 8th on the alternation "
    "returns (−0.64, +0.26, −0.03, +0.29, −0.17, +0.23, +0.29 MPa√m; over all growth steps "
    "13 sign changes in the 23 of the whole run; the 1 m run 9 in 12). At the stationary 1 m "
    "flaw the dynamic term changes K by < 0.005 MPa√m over the first 50 ms (check above): "
    "too small to flip K_II by 0.2–0.6. The flips come with the small discs after each kink "
    "(0.8 × the 0.1 m straight segment = 0.08 m, two tip spacings) and the carried-over "
    "field of the uncut body at each release (finding 4 of the earlier run); not resolved.",
    "6. **No valid arrest in any run so far**: the shipped scene keeps load = "
    "\"pseudo_static\". Rayleigh damping (ξ = 5 % at f1 = 32.9 Hz and 5 f1: α = 17.2 1/s, "
    "β = 8.07e-5 s; scene fields solid.growth.damping_alpha/beta): no growth run; stationary flaws of 2–5 m with it still reach "
    "K_Ic at 177–200 ms (dam_crack_damped.md).",
]


def findings(d, growth):
    """The measured conclusions, numbers from the runs."""
    c = {x["a0"]: x for x in d["cases"]}
    F = ["Findings (measured above):", ""]
    a1 = c.get(1.0)
    ps = {a: float(_keq(*x["Westergaard"]["K_pseudo"])) for a, x in c.items()}
    mx = {a: {k: max(x[k]["K_eq"]) for k in d["names"]} for a, x in c.items()}
    first = {a: {k: float(np.asarray(x["t"])[np.argmax(np.asarray(x[k]["K_eq"]) >= K_IC)])
                 for k in d["names"]} for a, x in c.items()}
    F.append("1. **The dynamic load is far more severe at the flaw than the pseudo-static one.** "
             "Pseudo-static K_eq (constant 1 g + Westergaard) = " +
             ", ".join(f"{ps[a] / 1e6:.2f}" for a in sorted(ps)) + " MPa√m at a0 = " +
             ", ".join(f"{a:g}" for a in sorted(ps)) + " m (the closure study's 0.53, 0.75, "
             "0.91, 1.03). Under the step base acceleration the largest K_eq in 0.2 s is " +
             "; ".join(f"{a:g} m: SPH {mx[a]['SPH'] / 1e6:.2f}, Westergaard "
                       f"{mx[a]['Westergaard'] / 1e6:.2f}, inertia alone "
                       f"{mx[a]['inertia'] / 1e6:.2f}" for a in sorted(mx)) +
             f" MPa√m: {min(mx[a][k] / ps[a] for a in mx for k in mx[a]):.1f}–"
             f"{max(mx[a][k] / ps[a] for a in mx for k in mx[a]):.1f} × the pseudo-static "
             "value. The step is the cause: at rest the "
             "flaw is closed (K_I < 0 under self-weight and the hydrostatic water: " +
             ", ".join(f"{c[a]['K_static'][0] / 1e6:.2f}" for a in sorted(c)) +
             " MPa√m), the step response swings the section about that state to about twice "
             "the dynamic increment (an undamped SDOF: 2×; here more, the higher modes add at "
             "the flaw), and K_eq (which counts only the opening) rises from a closed start.")
    if a1 is not None:
        F.append(f"2. **Even a 1 m flaw grows** (the static critical length is ≈ 3.8 m): "
                 f"K_eq first reaches K_Ic at t = {first[1.0]['SPH'] * 1e3:.2f} ms (SPH), "
                 f"{first[1.0]['Westergaard'] * 1e3:.2f} ms (Westergaard), "
                 f"{first[1.0]['inertia'] * 1e3:.2f} ms (inertia alone) — in the first half "
                 "period of the dam (f1 ≈ 31 Hz with the flaw), when the SPH face pressure is "
                 "still small (it builds up over ~0.1 s: p_d ≈ ρ c0 a t at the face until the "
                 "surface and the bed reflections arrive). The first crossing is driven by "
                 "the dam's own inertia; the hydrodynamic pressure sets the later peaks "
                 "(SPH max at 0.15–0.18 s, near the seed's read-out 0.17 s).")
    F.append("3. **The crack changes the dam's dynamics strongly**: f1 " +
             f"{d.get('f1_uncracked_hz', float('nan')):.1f} Hz uncracked → " +
             ", ".join(f"{c[a]['f1_hz']:.1f}" for a in sorted(c)) + " Hz with the open "
             "flaw of 1–4 m (linear, no face contact). The one-way coupling (the SPH "
             "pressure of the uncracked dam) therefore has an error of the order of the "
             "dam's flexibility effect on the face pressure — flexible vs rigid dam ≈ 2 % of "
             "p_d for the uncracked dam (rel. L2 0.0195–0.0199, dam_reservoir_lagrangian) — "
             "growing with the crack (f1 −7 % at 1 m, −21 % at 2 m); and the open-crack model itself is the larger approximation: at rest "
             "and in every back-swing the flaw is pressed shut (K_I < 0), where the real dam "
             "has the uncracked stiffness (a bilinear oscillator, not built).")
    F += CONCLUSIONS
    return F + [""]


def write(d, growth=None):
    if growth is None:
        growth = {}
        for f in sorted(DOCS.glob("dam_crack_dynamic_growth_*.json")):
            g = json.loads(f.read_text())
            growth[f"a0 {g['a0']:g} m, Δa {g['da']:g} m, v_max {g['v_max']:g} m/s, "
                   f"dt {g['dt'] * 1e3:g} ms, {g['load']}"] = g
    face = d.get("face", {})
    L = ["### dam_crack: the crack under the dynamic earthquake load (stationary K(t), growth)", "",
         "Written by `scripts/dam_crack_dynamic.py` / `scripts/dam_crack_dynamic_report.py` "
         "(`mfjax.fracture.dynamic`).", "",
         "**Model.** The dam_crack scene's section (E = 21 GPa, ν = 0.3, ρ = 2200 kg/m³, "
         "plane strain, base clamped, h = 0.4 m, tip nodes h/10 in a 0.4 m disc, SIF disc "
         "r = 0.8 m bounded by 0.8 × the straight part and the boundary distance), a "
         "straight flaw from the upstream face at y = 2 m. Dense stiffness and the "
         "**consistent** mass of the cracked EFG body; generalized α, ρ∞ = 0.6 (the coupled "
         f"dam's), dt = {d['dt'] * 1e3:g} ms, no Rayleigh damping. t < 0: static "
         "equilibrium under self-weight and the hydrostatic water (10 m). From t = 0: the "
         "ground accelerates by 10 m/s² toward the reservoir, a step (the dam's d'Alembert "
         "force ρ a_h downstream, −a_h M ι), and the hydrodynamic face pressure p_d(y, t) "
         "is one of", "",
         f"- **SPH**: the shipped `dam_reservoir` scene's coupled SPH–EFG run at a_h = "
         f"10 m/s² (scene default dx = {face.get('dx', float('nan')):.4g} m, "
         f"{face.get('n_fluid', 0)} fluid particles, c0 = {face.get('c0', float('nan')):g} "
         "m/s, t_end 0.2 s; p_d = p(a_h) − p(rest run) at the 100 face Gauss points of its "
         "uncracked h = 0.5 m dam, on hats every 0.25 m of the face; "
         "`scripts/dam_crack_face_pressure.py` → `dam_crack_face_pressure.npz`). "
         "**One-way**: the crack's feedback on the fluid is left out;",
         "- **Westergaard**: 7/8 ρ_w a √(H (H − y)) switched on at t = 0 (incompressible, "
         "as the pseudo-static scene's load, now with the dam's dynamics);",
         "- **inertia**: no hydrodynamic pressure (the step inertia alone).", "",
         "K(t): the interaction integral is linear in u, so the rows L of K_I and K_II "
         "(`jax.jacrev` of the tip rule `make_tip_sif` at the crack state) give K = L u at "
         "every step. **The stationary table below is that static form** (the static "
         "integral of the dynamic field, computed before the dynamic term was wired in). "
         "The **growth runs marked `dynamic K`** read the dynamic interaction integral, "
         "K = L u + L_a ü + a_h(t) k_ah + g k_g: the domain term −∫ (b − ρü)·u^aux_,1 q dA "
         "with the body force b = ρ(−a_h, −g) (self-weight and the ground's d'Alembert "
         "force) and the inertia ρü (`CrackMatrices.k`, rows by `jax.jacrev` in ü; checked "
         "against the tip rule with `accel=` to 1e-10 in tests/test_fracture_dynamic.py, "
         "and against Freund in dynamic_sif.md). K_eq by MTS with the closed-crack rule "
         "(K_I < 0: K_I = 0, K_II). The crack faces have **no contact** in the dynamics: "
         "K_I < 0 is an interpenetrating (open-crack) solution.", ""]
    L += ["| a0 [m] | nodes | f1 [Hz] | K_I, K_II at rest [MPa√m] | pseudo-static K_eq "
          "(constant 1 g + Westergaard) | load | max K_eq [MPa√m] | at t [ms] | first K_eq ≥ "
          "K_Ic at t [ms] | steps with K_eq ≥ K_Ic | max / pseudo-static |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in d["cases"]:
        t = np.asarray(c["t"])
        ps = float(_keq(*c["Westergaard"]["K_pseudo"]))
        for k in d["names"]:
            ke = np.asarray(c[k]["K_eq"])
            j = int(np.argmax(ke))
            hit = np.nonzero(ke >= K_IC)[0]
            L.append(f"| {c['a0']:g} | {c['n_nodes']} | {c['f1_hz']:.2f} | "
                     f"{c['K_static'][0] / 1e6:.3f}, {c['K_static'][1] / 1e6:.3f} | "
                     f"{ps / 1e6:.3f} | {k} | {ke[j] / 1e6:.3f} | {t[j] * 1e3:.1f} | "
                     f"{t[hit[0]] * 1e3:.2f} | {len(hit)} | {ke[j] / ps:.2f} |"
                     if len(hit) else
                     f"| {c['a0']:g} | {c['n_nodes']} | {c['f1_hz']:.2f} | "
                     f"{c['K_static'][0] / 1e6:.3f}, {c['K_static'][1] / 1e6:.3f} | "
                     f"{ps / 1e6:.3f} | {k} | {ke[j] / 1e6:.3f} | {t[j] * 1e3:.1f} | — | 0 | "
                     f"{ke[j] / ps:.2f} |")
    L += ["", "![dam crack dynamic](validation/dam_crack_dynamic.png)", ""]
    chk = [c for c in d["cases"] if "direct_check" in c]
    notes = []
    for c in chk:
        dc = c["direct_check"]
        rel = max(abs(a - b) / max(abs(b), 1.0) for a, b in zip(dc["Lu"], dc["direct"]))
        notes.append(f"K = L u against the tip rule evaluated on the same u (a0 = {c['a0']:g} m, "
                     f"SPH, t = {dc['t'] * 1e3:.2f} ms, the peak): K_I {dc['Lu'][0] / 1e6:.6f} "
                     f"vs {dc['direct'][0] / 1e6:.6f}, K_II {dc['Lu'][1] / 1e6:.6f} vs "
                     f"{dc['direct'][1] / 1e6:.6f} MPa√m (largest relative difference "
                     f"{rel:.1e}).")
        if "dt_half" in c:
            th = np.asarray(c["dt_half"]["t"])
            for k in ("SPH", "Westergaard"):
                a = np.asarray(c[k]["K_eq"])
                b = np.asarray(c["dt_half"][k])
                bi = np.interp(np.asarray(c["t"]), th, b)
                notes.append(f"Time step (a0 = {c['a0']:g} m, {k}): max K_eq {a.max() / 1e6:.3f} "
                             f"(dt = {d['dt'] * 1e3:g} ms) vs {b.max() / 1e6:.3f} MPa√m "
                             f"(dt/2); largest |ΔK_eq| over the run "
                             f"{np.max(np.abs(a - bi)) / 1e6:.3f} MPa√m; first K_eq ≥ K_Ic at "
                             f"{np.asarray(c['t'])[np.argmax(a >= K_IC)] * 1e3:.2f} vs "
                             f"{th[np.argmax(b >= K_IC)] * 1e3:.2f} ms.")
    f0 = d.get("f1_uncracked_hz")
    f1s = ", ".join(f"{c['f1_hz']:.2f} ({c['a0']:g} m)" for c in d["cases"])
    notes.append(f"Lowest natural frequency (consistent mass, clamped base, the open crack): "
                 f"uncracked {f0:.2f} Hz at h = 0.4 m (dam_modes: 32.9 Hz at h = 0.5 m), "
                 f"cracked {f1s} Hz.")
    fi = DOCS / "dam_crack_dynamic_inertia.json"
    if fi.is_file():  # scripts/dam_crack_dynamic_inertia.py
        di = json.loads(fi.read_text())
        for c in di["cases"]:
            dI = np.max(np.abs(np.subtract(c["K_I_dyn"], c["K_I_static_form"])))
            dII = np.max(np.abs(np.subtract(c["K_II_dyn"], c["K_II_static_form"])))
            notes.append(f"Size of the dynamic term (stationary a0 = {c['a0']:g} m, SPH, dt = "
                         f"{di['dt'] * 1e3:g} ms, 0–{di['t_end'] * 1e3:g} ms, same u): "
                         f"max |K_dyn − L u| = {dI / 1e6:.4f} (K_I), {dII / 1e6:.4f} (K_II) "
                         f"MPa√m; max K_eq {max(c['K_eq_dyn']) / 1e6:.3f} vs "
                         f"{max(c['K_eq_static_form']) / 1e6:.3f} MPa√m.")
    L += ["Checks:", ""] + [f"- {n}" for n in notes] + [""]
    if growth:
        L += ["**Growth in time** (`grow_dynamic`, `scripts/dam_crack_dynamic_growth.py`: at "
              "a step with K_eq ≥ K_Ic the tip advances by Δa along the MTS angle, at most once "
              "per Δa / v_max; the crack state's matrices and K rows are rebuilt, u, v carried, "
              "a re-balanced; the scene's tip window of 0.8 m, h/10 at the tip: 3379 nodes "
              "once the window is no longer cut back at the mouth; ρ∞ = 0.6, no Rayleigh "
              "damping unless stated). Logs: `docs/validation/dam_crack_dynamic_growth_*.log` "
              "(a line per chunk of 20 steps and per growth step: t, tip, K_I, K_II, chunk "
              "max K_eq, nodes, RSS).", "",
              "| run | K read-out | stop | last t [ms] | increments | length [m] | last tip "
              "[m] | K_eq at growth [MPa√m] | K_II sign changes / growth steps | max K_eq "
              "after the last growth [MPa√m] | peak RSS [GB] | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, g in growth.items():
            t = np.asarray(g["t"])
            tg = np.asarray(g["t_growth"][1:])
            jg = [int(np.argmin(np.abs(t - x))) for x in tg]
            k2 = np.asarray(g["K_II"])[jg] if jg else np.zeros(0)
            flips = int(np.sum(np.sign(k2[1:]) * np.sign(k2[:-1]) < 0)) if len(k2) > 1 else 0
            ke = np.asarray(g["K_eq"])[jg] if jg else np.zeros(0)
            after = [v for tt, v in g.get("keq_chunk_max", []) if tt > (tg[-1] if len(tg) else 0)]
            if not g.get("keq_chunk_max"):
                after = list(np.asarray(g["K_eq"])[t > (tg[-1] if len(tg) else 0)])
            tip = np.asarray(g["path"])[-1]
            rss = g.get("rss_peak_gb")
            L.append(f"| {name} | {'dynamic K' if g.get('inertia') else 'L u (static form)'} | "
                     f"{g['stop']} | {t[-1] * 1e3:.1f} | {g['n_increments']} | "
                     f"{g['length'][-1]:.3f} | ({tip[0]:.2f}, {tip[1]:.2f}) | "
                     + (f"{ke.min() / 1e6:.2f}–{ke.max() / 1e6:.2f}" if len(ke) else "—")
                     + f" | {flips} / {len(k2)} | "
                     + (f"{max(after) / 1e6:.3f}" if after else "—")
                     + f" | {rss if rss is not None else 'n/a'} | {g['wall_s']:.0f} |")
        L += ["", "![dam crack dynamic growth](validation/dam_crack_dynamic_growth.png)", ""]
        L += MEMORY
    L += findings(d, growth)
    figure(d, growth)
    (DOCS / "dam_crack_dynamic.md").write_text("\n".join(L) + "\n")
    return "\n".join(L)


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    print(write(json.loads((DOCS / "dam_crack_dynamic.json").read_text())))
