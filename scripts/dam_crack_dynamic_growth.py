"""Crack growth in the dam_crack scene's dam under the dynamic earthquake load
(:func:`mfjax.fracture.dynamic.grow_dynamic`): the straight flaw from the upstream face at
y = 2 m, the scene's growth settings (Δa, K_Ic, tip refinement h/10 in the window, kink
and boundary bounds of the SIF disc), the coupled SPH face pressure of dam_reservoir at
a_h = 10 m/s² with the step inertia (see scripts/dam_crack_dynamic.py). Writes
docs/validation/dam_crack_dynamic_growth.json (+ a line per chunk on stdout).

Every chunk and growth step prints a line: step, t, tip, K_I, K_II of the last step, the
chunk's largest K_eq, increments, the process RSS and its peak (VmHWM), wall time. A watchdog
thread ends the run (exit 3, logged) when the RSS passes --rss-limit GB, so a run that
would exhaust the shared machine stops with a record instead of being killed.

Run: PYTHONPATH=. python3 scripts/dam_crack_dynamic_growth.py --a0 1.0 --dt 5e-4 --v-max 200
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import dam_crack_dynamic as D  # noqa: E402


def rss_gb():
    """(current, peak) resident set size of this process [GB] (/proc/self/status)."""
    d = dict(line.split(":", 1) for line in open("/proc/self/status"))
    return int(d["VmRSS"].split()[0]) / 1e6, int(d["VmHWM"].split()[0]) / 1e6


def watchdog(limit_gb, t0, period=0.2):
    def loop():
        while True:
            cur, peak = rss_gb()
            if cur > limit_gb:
                print(f"WATCHDOG: RSS {cur:.2f} GB > {limit_gb} GB at {time.perf_counter() - t0:.0f} s: "
                      "stopped", flush=True)
                os._exit(3)
            time.sleep(period)

    threading.Thread(target=loop, daemon=True).start()


def main():
    from mfjax.fracture.dynamic import grow_dynamic
    from mfjax.fracture.geometry import tip_positions

    ap = argparse.ArgumentParser()
    ap.add_argument("--a0", type=float, default=1.0)
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--v-max", type=float, default=200.0)
    ap.add_argument("--da", type=float, default=None)
    ap.add_argument("--load", default="SPH")
    ap.add_argument("--t-end", type=float, default=D.T_END)
    ap.add_argument("--out", default=None)
    ap.add_argument("--rho-inf", type=float, default=None, help="default: the scene's")
    ap.add_argument("--damping", type=float, nargs=2, default=(0.0, 0.0),
                    metavar=("ALPHA", "BETA"), help="Rayleigh α [1/s], β [s]")
    ap.add_argument("--window", type=float, default=None, help="default: the scene's")
    ap.add_argument("--rss-limit", type=float, default=11.0)
    ap.add_argument("--no-inertia", action="store_true",
                    help="K = L u only (the static integral of the dynamic field)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    watchdog(a.rss_limit, t0)
    sc0 = D.setup()[0]
    sc, md, st, static, face = D.setup(window=float(sc0.solid.growth.window if a.window is None
                                                    else a.window))
    rho_inf = float(sc0.solid.growth.rho_inf if a.rho_inf is None else a.rho_inf)
    if a.da is not None:
        import dataclasses

        st = dataclasses.replace(st, da=a.da)
    L, _ = D.loads()
    print(f"a0 {a.a0} dt {a.dt} v_max {a.v_max} da {st.da} load {a.load} rho_inf {rho_inf} "
          f"damping {tuple(a.damping)} window {st.window} t_end {a.t_end} "
          f"inertia {not a.no_inertia}", flush=True)

    def cb(done, t, KI, KII, n_inc, grew, info):
        tip = np.asarray(tip_positions(info["cracks"]))[0, 1]
        cur, peak = rss_gb()
        print(f"step {done} t {t:.5f} s: K_I {KI[0, 1] / 1e6:.3f}, K_II {KII[0, 1] / 1e6:.3f} "
              f"MPa√m, increments {n_inc}{' (grew)' if grew else ''} [{time.perf_counter() - t0:.0f} s]"
              f" tip ({tip[0]:.3f}, {tip[1]:.3f}) chunk max K_eq {info['keq_max'] / 1e6:.3f} at "
              f"{info['t_keq_max']:.5f} s, {info['n_nodes']} nodes, RSS {cur:.2f} GB peak {peak:.2f} GB",
              flush=True)

    r = grow_dynamic(md.polygon, D.flaw(a.a0), md.h, static, list(md.essential), md.params, st,
                     L[a.load], face, t_end=a.t_end, dt=a.dt, v_max=a.v_max, basis=md.basis,
                     rho_inf=rho_inf, damping=tuple(a.damping),
                     plane=md.plane, modifier=md.modifier, refinement=md.refinement,
                     alpha=md.alpha, callback=cb, chunk=20, inertia=not a.no_inertia)
    out = dict(a0=a.a0, dt=a.dt, v_max=a.v_max, da=st.da, load=a.load, stop=r.stop_reason,
               n_increments=r.n_increments, path=r.path().tolist(),
               length=r.crack_length()[:, 0].tolist(), t_growth=r.t_growth.tolist(),
               domain_ok=r.domain_ok[:, 0, 1].tolist(), r_disc=r.r_disc[:, 0, 1].tolist(),
               n_nodes=r.n_nodes.tolist(), t=r.t.tolist(), K_I=r.K_I[:, 0, 1].tolist(),
               K_II=r.K_II[:, 0, 1].tolist(), K_eq=r.K_eq[:, 0, 1].tolist(),
               state=r.state.tolist(), wall_s=r.wall_s, n_reallocations=r.n_reallocations,
               matrices_time_s=r.matrices_time_s, rho_inf=rho_inf, damping=list(a.damping),
               rss_peak_gb=rss_gb()[1], inertia=not a.no_inertia, t_end=a.t_end)
    name = a.out or f"dam_crack_dynamic_growth_a{a.a0:g}_v{a.v_max:g}_da{st.da:g}_{a.load}.json"
    (D.DOCS / name).write_text(json.dumps(out))
    print(f"stop {r.stop_reason}, {r.n_increments} increments, length {r.crack_length()[-1, 0]:.3f} m, "
          f"wall {r.wall_s:.0f} s -> {name}")


if __name__ == "__main__":
    main()
