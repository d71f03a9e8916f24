#!/usr/bin/env python
"""Which formulation difference costs mfjax's dam-break front resolution (issue 15 §1)?

Runs the shipped ``dam_break`` scene at coarse resolution with one formulation change at a
time and prints one JSON line per run: the judged front metrics against Martin & Moyce
2.25 in (speed error over 1.9 ≤ T ≤ 3.4, delayed max error for 1 ≤ T ≤ 3.2 with ΔT = 0.24),
the penetration count and the wall time of the run (compile included; shared machine).

    PYTHONPATH=. python3 scripts/dam_break_formulation.py 30 shipped h3.0 xsph
    PYTHONPATH=. python3 scripts/dam_break_formulation.py 20 '{"physics.walls.no_tension": false}'

A variant is a name of :data:`VARIANTS` or a JSON object of scene overrides."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: name -> scene overrides; the scene's own settings are the 'shipped' row
VARIANTS = {
    "shipped": {},
    "tension": {"physics.walls.no_tension": False},
    "h3.0": {"resolution.h_over_dx": 3.0},
    "xsph": {"physics.xsph.enabled": True, "physics.xsph.eps": 0.5},
    "continuity": {"physics.walls.pressure": "continuity"},
    "no_delta": {"physics.delta_sph.kind": "none"},
    "alpha0.05": {"physics.viscosity.alpha": 0.05},
    "no_lj": {"physics.walls.repulsion": "none"},
    "av_fluid_only": {"physics.walls.artificial_viscosity": False},
}
T_END = 0.40  # T = 3.54 covers the speed window 1.9 ≤ T ≤ 3.4


def main(argv) -> int:
    from mfjax.validation.cases import dam_break as db

    n = int(argv[0])
    for v in argv[1:]:
        ov = VARIANTS[v] if v in VARIANTS else json.loads(v)
        t0 = time.perf_counter()
        r = db.run_one(n, t_end=T_END, overrides=ov, gauges=False)
        fm = db.front_metrics(r["t"], r["front"])
        sp, dl = fm[db.MM]
        print(json.dumps(dict(n_per_a=n, variant=v, overrides=ov, speed_err_mm=round(float(sp), 4),
                              delayed_err_mm=round(float(dl), 4),
                              Z_T2_72=round(float(np.interp(2.72, db.ref.front_time(r["t"], db.A),
                                                            r["front"] / db.A)), 4),
                              n_out=int(np.max(r["n_out"])), steps=r["n_steps"],
                              wall_s=round(time.perf_counter() - t0, 1))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
