"""Stationary flaws in the dam under the dynamic load with concrete-dam damping: is there a
crack length at which a crack could stay arrested for the rest of the 0.2 s window?

Same model and load as scripts/dam_crack_dynamic.py (the dam_crack scene's section, a straight
flaw from the upstream face at y = 2 m, static equilibrium under self-weight and hydrostatic
water, then the step a_h = 10 m/s² with the coupled SPH face pressure), here with Rayleigh
damping ξ at f1 and 5 f1 of the uncracked dam (ξ = 5 %: the usual value for concrete dams
in linear analysis) besides ρ∞ = 0.6, and the dynamic interaction integral (inertia term on).

A crack that arrests at length a at time t_a stays arrested only if K_eq(a, t) < K_Ic for
all t > t_a. The table gives, per flaw length, the largest K_eq and the last time K_eq ≥ K_Ic
in the window: a flaw whose K_eq still reaches K_Ic late in the window cannot be an
arrest length there (the stationary state differs from a grown crack's by its start-up:
a bound in spirit, not a growth run). Writes docs/validation/dam_crack_damped.md/.json.

Run: PYTHONPATH=. python3 scripts/dam_crack_damped.py [--a0 2 3 4 5] [--xi 0.05]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dam_crack_dynamic import DOCS, T_END, flaw, loads, setup  # noqa: E402

F1_UNCRACKED = 32.87  # Hz, h = 0.4 m, consistent mass (docs/validation/dam_crack_dynamic.md)


def rayleigh(xi: float, f1: float, f2: float):
    """(α [1/s], β [s]) with damping ratio xi at f1 and f2 (Chopra, eq. 11.4.9)."""
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    return 2 * xi * w1 * w2 / (w1 + w2), 2 * xi / (w1 + w2)


def _k_eq(K_I, K_II, friction):
    """MTS K_eq with the closed-crack rule (the growth loops' criterion) [MPa√m]."""
    from mfjax.fracture.criteria import mts

    return float(np.asarray(mts(K_I, K_II, friction=friction)[1])) / 1e6


def main():
    from mfjax.fracture.dynamic import stationary_response

    ap = argparse.ArgumentParser()
    ap.add_argument("--a0", type=float, nargs="*", default=[2.0, 3.0, 4.0, 5.0])
    ap.add_argument("--xi", type=float, default=0.05)
    ap.add_argument("--dt", type=float, default=1.25e-3)
    args = ap.parse_args()
    alpha_r, beta_r = rayleigh(args.xi, F1_UNCRACKED, 5 * F1_UNCRACKED)
    sc, md, st, static, face = setup()
    L, _ = loads()
    K_Ic = float(sc.solid.growth.K_Ic)
    rows = []
    for a0 in args.a0:
        t0 = time.perf_counter()
        r = stationary_response(md.polygon, flaw(a0), md.h, static, list(md.essential),
                                md.params, st, [L["SPH"]], face, t_end=T_END, dt=args.dt,
                                damping=(alpha_r, beta_r), basis=md.basis, plane=md.plane,
                                modifier=md.modifier, refinement=md.refinement, alpha=md.alpha)
        t = np.asarray(r.t)
        K = np.asarray(r.K_eq[0, :, 0, 1]) / 1e6
        over = np.nonzero(K >= K_Ic / 1e6)[0]
        late = t >= 0.1
        rows.append(dict(a0=a0, n_nodes=int(r.stage.problem.n_nodes),
                         K_pseudo=_k_eq(*np.asarray(r.K_pseudo[0, :, 0, 1]), st.friction),
                         K_max=float(K.max()), t_max=float(t[int(K.argmax())]),
                         K_max_late=float(K[late].max()),
                         t_first=float(t[over[0]]) if over.size else None,
                         t_last=float(t[over[-1]]) if over.size else None,
                         n_over=int(over.size), wall_s=time.perf_counter() - t0))
        print(rows[-1], flush=True)
    out = dict(xi=args.xi, alpha=alpha_r, beta=beta_r, dt=args.dt, K_Ic=K_Ic, rows=rows)
    (DOCS / "dam_crack_damped.json").write_text(json.dumps(out, indent=1))
    lines = [
        "### dam_crack: stationary flaws under the dynamic load with 5 % damping",
        "",
        "Written by `scripts/dam_crack_damped.py` (model and load of `dam_crack_dynamic.md`: "
        "static equilibrium under self-weight + hydrostatic, then the step a_h = 10 m/s² with "
        "the coupled SPH face pressure, one way; dynamic interaction integral). Rayleigh "
        f"damping ξ = {args.xi:.0%} at f1 = {F1_UNCRACKED} Hz and 5 f1 (α = {alpha_r:.2f} 1/s, "
        f"β = {beta_r:.3e} s) besides generalized α ρ∞ = 0.6; dt = {args.dt * 1e3:.2f} ms; "
        f"K_Ic = {K_Ic / 1e6:.1f} MPa√m. \"Final load held\": K_eq of the static solution "
        "under the load's final values (a_h and the SPH pressure at 0.2 s).",
        "",
        "| a0 [m] | nodes | K_eq under the final load held [MPa√m] | max K_eq [MPa√m] | at t [ms] "
        "| max K_eq for t ≥ 0.1 s | first / last t with K_eq ≥ K_Ic [ms] | steps ≥ K_Ic | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for w in rows:
        tt = "— / —" if w["t_first"] is None else f"{w['t_first'] * 1e3:.1f} / {w['t_last'] * 1e3:.1f}"
        lines.append(f"| {w['a0']:g} | {w['n_nodes']} | {w['K_pseudo']:.3f} | {w['K_max']:.3f} | "
                     f"{w['t_max'] * 1e3:.1f} | {w['K_max_late']:.3f} | {tt} | {w['n_over']} | "
                     f"{w['wall_s']:.0f} |")
    lines += ["", "A crack can stay arrested at a length only if K_eq stays below K_Ic for "
              "the rest of the window; the last column pair says until when it does not "
              "(stationary flaws: a bound in spirit, the grown crack's start-up differs).",
              "", "Timings on a shared 2-core machine (noisy)."]
    (DOCS / "dam_crack_damped.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
