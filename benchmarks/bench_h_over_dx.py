#!/usr/bin/env python
"""Cost of the kernel support h/dx (issue 15 §2): the shipped ``hydrostatic`` scene at
≈ 5k fluid particles (1 m × 0.5 m at dx = 0.01 m), one SPH step timed at h = 2.6 dx and
h = 3.0 dx in interleaved rounds (medians; compile excluded), with the step size each
resolves to (the CFL step grows with h, so the cost per simulated second is the figure).

    PYTHONPATH=. python3 benchmarks/bench_h_over_dx.py --rounds 3 --steps 400

Prints one JSON line per run and a summary line; the machine is shared (timings noisy)."""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def setup(h_over_dx: float, steps: int):
    from mfjax.scenes import build, load_scene
    from mfjax.sph.cache import allocate
    from mfjax.sph.run import simulate

    sc = load_scene("hydrostatic", {"resolution.dx": 0.01, "resolution.h_over_dx": h_over_dx,
                                    "time.t_end": 1.0})
    cfg, p, s, ex = build(sc)
    spec = allocate(cfg, s.x.__array__(), kind=s.kind)
    # warm-up run (compile) of the same chunk length, then the timed runs continue from it
    st, _ = simulate(cfg, s, p, steps, chunk=steps, spec=spec)
    st.x.block_until_ready()
    return cfg, p, st, spec, ex


def timed(case, steps):
    from mfjax.sph.run import simulate

    cfg, p, st, spec, ex = case
    t0 = time.perf_counter()
    out, _ = simulate(cfg, st, p, steps, chunk=steps, spec=spec, initialise=False)
    out.x.block_until_ready()
    return time.perf_counter() - t0, float(out.t - st.t) / steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--h", type=float, nargs="+", default=[2.6, 3.0])
    a = ap.parse_args(argv)
    cases = {h: setup(h, a.steps) for h in a.h}
    res = {h: [] for h in a.h}
    for k in range(a.rounds):
        for h, case in cases.items():
            w, dt = timed(case, a.steps)
            res[h].append((w / a.steps, dt))
            n_fluid = int((case[2].kind == 0).sum())
            print(json.dumps(dict(round=k, h_over_dx=h, n_fluid=n_fluid, step_s=w / a.steps,
                                  dt=dt, load=os.getloadavg())), flush=True)
    med = {h: (statistics.median(x[0] for x in r), statistics.median(x[1] for x in r))
           for h, r in res.items()}
    h0 = a.h[0]
    print(json.dumps({"summary": {str(h): dict(step_s=m[0], dt=m[1],
                                              step_cost_ratio=m[0] / med[h0][0],
                                              cost_per_sim_s_ratio=(m[0] / m[1]) / (med[h0][0] / med[h0][1]))
                                  for h, m in med.items()}}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
