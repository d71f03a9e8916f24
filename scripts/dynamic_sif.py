"""Dynamic stress-intensity factor of a stationary crack: Freund's semi-infinite crack under
suddenly applied crack-face pressure, by EFG elastodynamics and the interaction integral
with its inertia term (``mfjax.fracture.sif``, f = −ρü).

Reference (plane strain; Freund, *Dynamic Fracture Mechanics*, 1990, §2.4–2.5; the same
closed form as code_aster's benchmark V2.04.123 after Thau & Lu 1971)::

    K_I(t) = 2 σ0 / (1 − ν) · √(c_d t (1 − 2ν) / π),     c_d² = (λ + 2μ)/ρ

valid until the first wave from the outer boundary reaches the tip. Model: an edge crack of
length a in the plate [0, 1.5 a] × [−a/2, a/2] — the faces' plane waves come back from
y = ±a/2 at 2H/c_d = a/c_d, the mouth corner's wave reaches the tip at a/c_d and the tip's
own diffracted wave returns from x = 1.5 a at 2 · 0.5 a/c_d: one window t < a/c_d for all
three. No essential BCs (a free body; the face loads are self-equilibrated). EFG with the
fracture defaults (quadratic basis, α = 3, visibility, tip disc 3 h at h/4), consistent
mass (HRZ lumping is wrong for MLS, docs/validation/dam_modes.md), generalized α
(ρ∞ = 0.5; average acceleration for comparison) at a fixed Δt, the host sparse LU
(``solver="splu"``). K(t) from ``make_tip_sif(..., face_pressure=σ0)`` (the faces in the
disc are loaded) with ``accel`` = the nodal accelerations of each state (inertia term).

Usage: ``PYTHONPATH=. python3 scripts/dynamic_sif.py [--quick]`` → docs/validation/dynamic_sif.md
(+ .json, .png).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import mfjax  # noqa: F401  (float64)

ROOT = Path(__file__).resolve().parents[1]
E, NU, RHO, SIG0, A = 30.0e9, 0.25, 2400.0, 1.0e6, 1.0  # Pa, -, kg/m³, Pa, m
W_PLATE, H_PLATE = 1.5 * A, 0.5 * A  # width, half-height [m]


def wave_speed(E=E, nu=NU, rho=RHO):
    """Plane-strain dilatational wave speed c_d [m/s]."""
    return math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu) * rho))


def t_window(a=A):
    """End of the reference window [s]: the first boundary wave at the tip."""
    return min(a, 2 * H_PLATE, 2 * (W_PLATE - a)) / wave_speed()


def build(h: float, a: float = A):
    """(problem, cracks, system pieces) of the edge-cracked plate at base spacing h [m]."""
    from mfjax.efg import ElasticParams, Pressure, rectangle
    from mfjax.efg.dynamics import efg_stiffness, saddle_split
    from mfjax.fracture import make_cracks
    from mfjax.fracture.model import cracked_problem

    poly = rectangle((0.0, -H_PLATE), (W_PLATE, H_PLATE))
    cracks = make_cracks([[[-0.01 * a, 0.0], [a, 0.0]]], tips=[(False, True)])
    # the face load: boundary points a hair off the crack line, so that visibility gives
    # each face's traction to that face's nodes only; the body's outward normal on the
    # upper face is −y (right of the travel direction), on the lower face +y
    eps = 1e-6 * h
    load = lambda x, p: SIG0  # noqa: E731  (x, params) -> p [Pa]
    faces = [Pressure(np.array([[0.0, eps], [a, eps]]), value=load, name="upper", ds=h / 4),
             Pressure(np.array([[a, -eps], [0.0, -eps]]), value=load, name="lower", ds=h / 4)]
    prob, _, _ = cracked_problem(poly, cracks, h, faces, [], plane="strain")
    from mfjax.efg.mass import efg_mass, efg_mass_structure

    params = ElasticParams(E=E, nu=NU, rho=RHO)
    K, G, f, _ = efg_stiffness(prob, saddle_split(prob), params)
    # the shared consistent mass: assembled on the stiffness's node pairs (0.43 GB peak
    # at h = a/10; docs/performance.md, "EFG consistent mass")
    M = efg_mass(prob, efg_mass_structure(prob), RHO)
    return prob, cracks, params, M, K, f, poly


def freund_K(t, E=E, nu=NU, rho=RHO, sig0=SIG0):
    from mfjax.validation.references.cracks import freund_face_pressure_K
    return freund_face_pressure_K(t, sig0, E, nu, rho)


def simulate(model, h: float, cfl: float, scheme: str = "galpha:0.5", a: float = A):
    """Newmark run at Δt = cfl · h / c_d over the reference window from rest, the face
    load switched on at t = 0 (a step: the initial acceleration solves M a0 = f).
    ``scheme``: "average" (average acceleration) or "galpha:ρ∞" (generalized α; its state's
    a is ü at t_n + (α_m − α_f) Δt, a second-order value). → (t [n], u [n, 2N], a [n, 2N],
    info dict)."""
    from mfjax.efg.dynamics import (AVERAGE_ACCELERATION, NewmarkScheme, StructuralSystem,
                                    check_state, make_newmark)

    prob, cracks, params, M, K, f, poly = model
    sc = AVERAGE_ACCELERATION if scheme == "average" else NewmarkScheme.generalized_alpha(
        float(scheme.split(":")[1]))
    T = t_window(a)
    n_steps = int(math.ceil(T / (cfl * h / wave_speed())))
    dt = T / n_steps
    n = f.shape[0]
    t1 = time.perf_counter()
    loop = make_newmark(sc, dt, n_steps, force=lambda t: f, solver="splu",
                        observe=lambda s: (s.u, s.a, s.t))
    state, (us, acs, ts) = loop(StructuralSystem(M, K), jnp.zeros(n), jnp.zeros(n))
    check_state(state, detail="Freund plate")
    return np.asarray(ts), us, acs, dict(h=h, cfl=cfl, dt=dt, scheme=scheme, T=T,
                                         n_steps=n_steps, n_nodes=int(prob.n_nodes),
                                         t_run=time.perf_counter() - t1)


def tip_history(model, ts, us, acs, r_disc: float, n_out: int = 24):
    """K_I(t) at ``n_out`` evenly spaced states, with the inertia term (``accel``) and
    without it (the static form), both with the loaded-face term. → dict."""
    from mfjax.errors import raise_on_failure
    from mfjax.fracture.tips import make_tip_sif

    prob, cracks, params = model[:3]
    every = max(1, len(ts) // n_out)
    sel = np.arange(every - 1, len(ts), every)
    # the faces inside the disc carry σ0: the loaded-face term of the interaction integral
    sif = make_tip_sif(prob, r_disc, face_pressure=lambda x, p: SIG0 + 0.0 * x[0])
    fdyn = jax.jit(lambda u, acc: sif(u, params, cracks, accel=acc))
    fst = jax.jit(lambda u: sif(u, params, cracks))
    t2 = time.perf_counter()
    K_dyn, K_st, st = [], [], 0
    for i in sel:
        u = us[i].reshape(-1, 2)
        r1 = fdyn(u, acs[i].reshape(-1, 2))
        r0 = fst(u)
        st |= int(r1.status) | int(r0.status)
        K_dyn.append(float(r1.K_I[0, 1]))
        K_st.append(float(r0.K_I[0, 1]))
    raise_on_failure(st, detail=f"Freund plate, tip rule r = {r_disc}")
    t = ts[sel]
    return dict(r=r_disc, t=t.tolist(), K=K_dyn, K_static=K_st,
                ref=[float(freund_K(x)) for x in t], t_sif=time.perf_counter() - t2)


def run(h: float, cfl: float, r_disc: float, scheme: str = "galpha:0.5", n_out: int = 24,
        a: float = A, model=None):
    """One case: build (unless ``model``), :func:`simulate`, :func:`tip_history`."""
    t0 = time.perf_counter()
    model = build(h, a) if model is None else model
    t_build = time.perf_counter() - t0
    ts, us, acs, info = simulate(model, h, cfl, scheme, a)
    res = tip_history(model, ts, us, acs, r_disc, n_out)
    return {**info, **res, "t_build": t_build}


def window_error(res, lo: float = 0.3, hi: float = 0.9, key: str = "K"):
    """(max |K/K_ref − 1|, mean K/K_ref − 1) over lo·a ≤ c_d t ≤ hi·a."""
    ct = np.asarray(res["t"]) * wave_speed() / A
    m = (ct >= lo - 1e-9) & (ct <= hi + 1e-9)
    e = np.asarray(res[key])[m] / np.asarray(res["ref"])[m] - 1.0
    return float(np.max(np.abs(e))), float(np.mean(e))


PARTIAL = Path("/tmp/dynamic_sif_partial.json")
LO, HI = 0.3, 0.9  # the reported window in c_d t / a (early: the front is a few h wide)


def study(quick: bool = False):
    """Resolution, time-step, scheme and disc-radius sweeps → list of result dicts."""
    out = []
    hs = (A / 10, A / 20) if quick else (A / 10, A / 20, A / 30, A / 40)
    models = {}
    for h in hs:
        t0 = time.perf_counter()
        models[h] = build(h)
        tb = time.perf_counter() - t0
        cfls = (0.5,) if h != A / 20 else (1.0, 0.5, 0.25)
        for cfl in cfls:
            schemes = ("galpha:0.5",) if (h != A / 20 or cfl == 1.0) else ("galpha:0.5",
                                                                            "average")
            for sc in schemes:
                ts, us, acs, info = simulate(models[h], h, cfl, sc)
                radii = (0.2,) if (h != hs[-1] or cfl != 0.5) else (0.1, 0.15, 0.2, 0.25)
                for r in radii:
                    res = {**info, **tip_history(models[h], ts, us, acs, r), "t_build": tb}
                    res["err"], res["bias"] = window_error(res, LO, HI)
                    res["err_static"], res["bias_static"] = window_error(res, LO, HI,
                                                                         "K_static")
                    out.append(res)
                    PARTIAL.write_text(json.dumps(out))  # a killed run keeps its rows
                    print(f"h = a/{round(A / h)}, cfl {cfl}, {sc}, r {r}: max err "
                          f"{res['err']:.4f} (static form {res['err_static']:.4f}), "
                          f"build {tb:.0f} s, run {info['t_run']:.1f} s, SIF "
                          f"{res['t_sif']:.1f} s", flush=True)
                del us, acs
        del models[h]
    return out


def write(rows, path=ROOT / "docs" / "validation" / "dynamic_sif.md"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cd = wave_speed()
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.with_suffix(".json")).write_text(json.dumps(rows, indent=1))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    tt = np.linspace(0, t_window(), 200)
    ax[0].plot(tt * cd / A, freund_K(tt) / (SIG0 * math.sqrt(A)), "k-", lw=2,
               label="Freund (1990)")
    for r in rows:
        if r["cfl"] == 0.5 and r["scheme"] == "galpha:0.5" and r["r"] == 0.2:
            ct = np.asarray(r["t"]) * cd / A
            ax[0].plot(ct, np.asarray(r["K"]) / (SIG0 * math.sqrt(A)), "o-", ms=3,
                       label=f"EFG h = a/{round(A / r['h'])}")
    fin = [r for r in rows if r["h"] == min(x["h"] for x in rows) and r["r"] == 0.2
           and r["cfl"] == 0.5][0]
    ct = np.asarray(fin["t"]) * cd / A
    ax[0].plot(ct, np.asarray(fin["K_static"]) / (SIG0 * math.sqrt(A)), "x--", ms=4,
               label=f"h = a/{round(A / fin['h'])}, no inertia term")
    ax[0].set_xlabel("c_d t / a")
    ax[0].set_ylabel("K_I / (σ0 √a)")
    ax[0].legend(fontsize=8)
    for r in rows:
        if r["h"] == fin["h"] and r["cfl"] == 0.5:
            ct = np.asarray(r["t"]) * cd / A
            ax[1].plot(ct, np.asarray(r["K"]) / np.asarray(r["ref"]) - 1, "o-", ms=3,
                       label=f"r = {r['r']} a")
            ax[1].plot(ct, np.asarray(r["K_static"]) / np.asarray(r["ref"]) - 1, ":",
                       label=f"r = {r['r']} a, no inertia term")
    ax[1].axvspan(LO, HI, color="0.9")
    ax[1].set_ylim(-0.3, 0.3)
    ax[1].set_xlabel("c_d t / a")
    ax[1].set_ylabel("K_I / K_Freund − 1")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=110)
    L = ["## `dynamic_sif`: Freund's suddenly loaded semi-infinite crack (EFG dynamics)", "",
         "Reference: K_I(t) = 2σ0/(1 − ν) · √(c_d t (1 − 2ν)/π), plane strain, crack-face "
         "pressure σ0 applied as a step at t = 0 (Freund, *Dynamic Fracture Mechanics*, "
         "1990, §2.5; code_aster V2.04.123), valid until the first boundary wave reaches "
         "the tip. Model (`scripts/dynamic_sif.py`): edge crack a = 1 m in the free plate "
         "[0, 1.5a] × [−a/2, a/2] (boundary waves reach the tip at c_d t = a), E = 30 GPa, "
         f"ν = {NU}, ρ = {RHO:g} kg/m³ (c_d = {cd:.0f} m/s), EFG fracture defaults "
         "(quadratic basis, α = 3, visibility, tip disc 3h at h/4), consistent mass, "
         "host sparse LU, Δt = cfl·h/c_d. K_I from the interaction integral with the "
         "loaded-face term and the inertia term −∫ (−ρü)·u^aux_,1 q dA (`make_tip_sif(..., "
         "face_pressure=…)`, `sif(..., accel=state.a)`); 'no inertia' is the same "
         f"solution without the term. Errors: over {LO} ≤ c_d t/a ≤ {HI} (before: the "
         "front is a few h wide), at 24 evenly spaced states; max |K/K_F − 1| and the "
         "mean of K/K_F − 1. Times: build (problem, K, M), run (all steps), SIF (all "
         "evaluations, both forms, compile included), on the shared 2-core machine under "
         "load from other jobs (noisy).", "",
         "| h | nodes | scheme | cfl | Δt [µs] | steps | disc r/a | max err | mean err | "
         "max err, no inertia | build [s] | run [s] | SIF [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| a/{round(A / r['h'])} | {r['n_nodes']} | {r['scheme']} | {r['cfl']} | "
                 f"{r['dt'] * 1e6:.2f} | {r['n_steps']} | {r['r']} | {r['err']:.4f} | "
                 f"{r['bias']:+.4f} | {r['err_static']:.4f} | {r['t_build']:.0f} | "
                 f"{r['t_run']:.1f} | {r['t_sif']:.1f} |")
    L += ["", "Reading the table: 'max err, no inertia' is the same solution and disc "
          "without the inertia term; the scheme rows at one h compare the integrators "
          "(generalized α damps the modes the step does not resolve, average acceleration "
          "keeps them, and their noise in ü enters K through the inertia term; a smaller "
          "cfl resolves more of them, so it is not automatically better); the disc rows at "
          "the finest h show the path (in)dependence with and without the term. h = a/40 "
          "is not in the table: its build exceeded the 3 GB a job may use on the shared "
          "machine.", "", f"![K(t)]({path.with_suffix('.png').name})", ""]
    path.write_text("\n".join(L) + "\n")
    return path


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--from-json", help="write the report from saved rows (no runs)")
    args = ap.parse_args()
    rows = json.loads(Path(args.from_json).read_text()) if args.from_json else \
        study(args.quick)
    print(f"wrote {write(rows)}")
