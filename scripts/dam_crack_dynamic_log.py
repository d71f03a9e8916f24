"""The record of an unfinished dam_crack_dynamic_growth.py run from its log: the K_I, K_II
of the last step of every chunk and of every growth step (printed to 1e-3 MPa√m), the chunk
maxima of K_eq, the tip after each growth step (printed to 1 mm; older logs without it: the
same growth_step — MTS, closure rule, Δa — applied to the initial flaw), the RSS. Writes
docs/validation/<out>.json (default dam_crack_dynamic_growth_partial.json).

Run: PYTHONPATH=. python3 scripts/dam_crack_dynamic_log.py LOG --a0 1.0 --da 0.1 [--out NAME]
"""
import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import dam_crack_dynamic as D  # noqa: E402

PAT = re.compile(r"step (\d+) t ([\d.]+) s: K_I ([-\d.]+), K_II ([-\d.]+) MPa√m, "
                 r"increments (\d+)( \(grew\))? \[(\d+) s\]"
                 r"(?: tip \(([-\d.]+), ([-\d.]+)\) chunk max K_eq ([-\d.]+) at ([\d.]+) s, "
                 r"(\d+) nodes, RSS ([\d.]+) GB peak ([\d.]+) GB)?")


def main():
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    from mfjax.fracture.criteria import mts
    from mfjax.fracture.growth import growth_step
    from mfjax.fracture.loop import repad

    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("--a0", type=float, default=1.0)
    ap.add_argument("--da", type=float, default=0.1)
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--v-max", type=float, default=200.0)
    ap.add_argument("--out", default="dam_crack_dynamic_growth_partial")
    ap.add_argument("--stop", default="unfinished")
    ap.add_argument("--inertia", choices=("log", "true", "false"), default="log",
                    help="the K read-out of the run (log: from its first line; logs written "
                         "before the flag was printed: say it)")
    a = ap.parse_args()
    text = Path(a.log).read_text()
    head = re.search(r"rho_inf ([\d.]+) damping \(([-\de.+]+), ([-\de.+]+)\).*?"
                     r"(?:inertia (True|False))?$", text.splitlines()[0]) if text else None
    rows = [m.groups() for m in map(PAT.search, text.splitlines()) if m]
    cr = repad(D.flaw(a.a0), 200)
    poly = D.setup()[1].polygon
    t, KI, KII, grew, wall, keq_max, rss, nodes = [], [], [], [], [], [], [], []
    path = [[-0.01, D.Y0], [a.a0, D.Y0]]
    for step, ts, ki, kii, n, g, w, tx, ty, km, tkm, nn, r, rp in rows:
        t.append(float(ts)), KI.append(float(ki) * 1e6), KII.append(float(kii) * 1e6)
        grew.append(bool(g)), wall.append(float(w))
        if km is not None:
            keq_max.append([float(tkm), float(km) * 1e6])
            rss.append([float(w), float(r), float(rp)])
            nodes.append(int(nn))
        if g and tx is None:  # an older log: rebuild the tip
            K1 = jnp.zeros((1, 2)).at[0, 1].set(float(ki) * 1e6)
            K2 = jnp.zeros((1, 2)).at[0, 1].set(float(kii) * 1e6)
            cr = growth_step(cr, K1, K2, 1e6, a.da, poly, snap=0.5).cracks
    if rows and rows[0][7] is not None:
        # the tip printed with a growth line is the one K was read on (before that growth)
        tips = [(float(x[7]), float(x[8])) for x in rows]
        for p in tips:
            if np.hypot(p[0] - path[-1][0], p[1] - path[-1][1]) > 1e-6:
                path.append(list(p))
    else:
        path = np.asarray(cr.vertices[0, :int(cr.n_vertices[0])]).tolist()
    P = np.asarray(path)
    keq = np.asarray(mts(np.array(KI), np.array(KII), True, 0.0)[1])
    out = dict(a0=a.a0, da=a.da, dt=a.dt, v_max=a.v_max, load="SPH", stop=a.stop,
               n_increments=int(sum(grew)), path=path,
               length=[float(np.sum(np.linalg.norm(np.diff(P[:k + 2], axis=0), axis=1)))
                       for k in range(len(P) - 1)],
               t_growth=[0.0] + [x for x, g in zip(t, grew) if g], domain_ok=[None],
               t=t, K_I=KI, K_II=KII, K_eq=keq.tolist(), wall_s=wall[-1] if wall else 0.0,
               keq_chunk_max=keq_max, rss=rss, n_nodes=nodes,
               rss_peak_gb=max((x[2] for x in rss), default=None),
               rho_inf=float(head.group(1)) if head else None,
               damping=[float(head.group(2)), float(head.group(3))] if head else None,
               inertia=(a.inertia == "true") if a.inertia != "log" else
               bool(head and head.group(4) == "True"),
               t_end=D.T_END, note="from the log of an unfinished run (K to 1e-3 MPa√m, "
               "at chunk ends and growth steps)")
    (D.DOCS / f"{a.out}.json").write_text(json.dumps(out))
    print(f"{out['n_increments']} increments to t = {t[-1]:.4f} s, length {out['length'][-1]:.3f} m, "
          f"tip {path[-1]}")


if __name__ == "__main__":
    main()
