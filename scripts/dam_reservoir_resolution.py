"""Resolution study of the coupled dam–reservoir case (issue 12 §3): the shipped scene at
a_h = 1 m/s² (flexible dam, hybrid coupling) for dx = 10/33, 0.2, 0.1 m — error of the face
pressure at 0.17 s against the exact acoustic solution and the incompressible series, the
interface force mismatch and the wall time of one run — written after every resolution
(docs/validation/dam_reservoir_resolution.{md,json,png}), so a run cut short keeps what it
measured. The same rows as the full `mfjax validate dam_reservoir`, runnable on its own.

Usage: PYTHONPATH=. python3 scripts/dam_reservoir_resolution.py [dx ...]
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mfjax.validation.cases import dam_reservoir as dr  # noqa: E402

DX = (10.0 / 33.0, 0.2, 0.1)


def main():
    dxs = [float(a) for a in sys.argv[1:]] or list(DX)
    dst = ROOT / "docs" / "validation"
    rows = []
    for dx in dxs:
        t0 = time.perf_counter()
        s = dr.study(dx, (1.0,), rigid=False)
        r = s[1.0]
        rows.append({"dx": dx, "n_fluid": s["n_fluid"], "n_nodes": s["n_nodes"],
                     "steps": int(s["n_cycles"] * s["substeps"]), "e_c": r["e_c"],
                     "e_i": r["e_i"], "mismatch": r["mismatch"], "wall_s": r["wall_s"],
                     "total_s": time.perf_counter() - t0})
        print(rows[-1], flush=True)
        md = ["## `dam_reservoir`: resolution study", "",
              "Written by `scripts/dam_reservoir_resolution.py`: the shipped scene, flexible "
              "dam, a_h = 1 m/s², c0 = 99.05 m/s; p_d at 0.17 s (instantaneous) against the "
              "exact acoustic solution (same tank, same c0) and the incompressible series; "
              "wall time of one compiled run and of the whole resolution (set-up, the run at "
              "rest, compilation) on the shared 2-core machine under load (noisy).", "",
              "| dx [m] | fluid particles | EFG nodes | SPH steps | L2 vs acoustic | L2 vs "
              "incompressible | force mismatch max | wall one run [s] | wall total [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
        for q in rows:
            md.append(f"| {q['dx']:.3g} | {q['n_fluid']} | {q['n_nodes']} | {q['steps']} | "
                      f"{q['e_c']:.4f} | {q['e_i']:.4f} | {q['mismatch']:.4f} | "
                      f"{q['wall_s']:.0f} | {q['total_s']:.0f} |")
        md += ["", "![error vs cost](dam_reservoir_resolution.png)"]
        (dst / "dam_reservoir_resolution.md").write_text("\n".join(md) + "\n")
        (dst / "dam_reservoir_resolution.json").write_text(json.dumps(rows, indent=1))
        dr._cost_figure(rows, dst / "dam_reservoir_resolution.png")


if __name__ == "__main__":
    main()
