"""The pressure next to the virtual boundary line of the interaction-zone coupling (issue 12
§1, seed 5.8–5.10; mfjax.coupling.interaction): the rest run (a_h = 0) of the shipped scene
with ``coupling.variant = "interaction_zone"`` to 0.18 s, fluid particles binned by their
distance from the face line in columns of dx, pressure against hydrostatic ρ0 g (H − y),
at heights 2–8 m (away from the bed and the free surface); at several dx, to see whether
the layer's thickness and size scale with dx. Writes docs/validation/
dam_reservoir_izone_layer.md (rows appended per call with ``--append``).

Usage: PYTHONPATH=. python3 scripts/dam_reservoir_izone_layer.py [--label TEXT] [--append]
       [--seed-only] DX ...
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mfjax.validation.cases import dam_reservoir as dr  # noqa: E402

N_COL = 6
DST = ROOT / "docs" / "validation" / "dam_reservoir_izone_layer.md"


def layer(dx: float, t_end: float = 0.15) -> dict:
    from mfjax.sph import eos

    t0 = time.perf_counter()
    model, params, state, ex = dr.setup(dx, {"coupling.variant": "interaction_zone"}, t_end)
    r, _, fin = dr.run(model, params, state, ex, 0.0, final=True)
    s = fin.sph
    x = np.asarray(s.x, float)
    fl = np.asarray(s.kind) == 0
    p = np.asarray(eos.pressure(model.cfg.eos, s.rho, params.sph), float) - float(params.sph.p0)
    g = -float(np.asarray(params.sph.g)[1])
    rho0 = float(params.sph.rho0)
    xf = float(np.mean(np.asarray(model.izone.vertices)[:, 0]))  # the face line (x = const)
    d = xf - x[:, 0]
    sel = fl & (x[:, 1] > 2.0) & (x[:, 1] < 8.0)
    rel = (p - rho0 * g * (dr.H - x[:, 1])) / (rho0 * g * (dr.H - x[:, 1]))
    col = np.rint(d / dx).astype(int)  # column k at distance ≈ k dx (the first: k = 1)
    out = {"dx": dx, "n_fluid": int(fl.sum()), "cols": [], "far": None,
           "d_first": float(np.median(d[sel & (col == 1)])) / dx,
           "wall_s": time.perf_counter() - t0,
           "rest_sampled_over_fluid": _read_out(model, r) / float(r.fluid_force[-1, 0])}
    for k in range(1, N_COL + 1):
        m = sel & (col == k)
        out["cols"].append(float(np.mean(rel[m])) if m.any() else float("nan"))
    far = sel & (d > 1.5) & (d < 4.5)  # the bulk, ahead of the far wall's start-up wave
    out["far"] = float(np.mean(rel[far]))
    return out


def _read_out(model, r) -> float:
    """F_x [N/m] of the face pressure read-out at the last record by the face quadrature
    (the seed's variant hands it to the solid; with the wall term the solid takes the
    line's reaction and this is the read-out only)."""
    w = np.asarray(model.face.weights)
    nx = np.asarray(model.face.normals)[:, 0]
    return float(-np.sum(w * nx * np.asarray(r.p_face[-1])))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dx", type=float, nargs="+")
    ap.add_argument("--label", default="")
    ap.add_argument("--append", action="store_true")
    ap.add_argument("--dst", default=str(DST), help="the page to write")
    ap.add_argument("--seed-only", action="store_true",
                    help="the seed's line alone: no missing-support wall term, the read-out "
                         "at dx not carried to the fluid's edge")
    a = ap.parse_args()
    if a.seed_only:
        import functools

        import mfjax.coupling.interaction as ia

        ia.prepare_interaction_zone = functools.partial(ia.prepare_interaction_zone,
                                                        wall_term=False)
    rows = []
    for dx in a.dx:
        o = layer(dx)
        print(o, flush=True)
        rows.append(f"| {a.label} | {dx:.3g} | {o['n_fluid']} | {o['d_first']:.3f} | " +
                    " | ".join(f"{100 * c:+.1f}" for c in o["cols"]) +
                    f" | {100 * o['far']:+.2f} | {o['rest_sampled_over_fluid']:.4f} | "
                    f"{o['wall_s']:.0f} |")
    head = ["## `dam_reservoir_izone`: the pressure next to the virtual boundary line", "",
            "Written by `scripts/dam_reservoir_izone_layer.py`. The rest run (a_h = 0) of the "
            "shipped scene `dam_reservoir` with `coupling.variant = \"interaction_zone\"` at "
            "t = 0.15 s (the far wall's start-up wave, from the lattice's dx/2 shift at the "
            "set-up, c0 t = 14.9 m from it: not yet in the columns shown); fluid particles at heights 2–8 m binned by their distance d from the "
            "face line in columns k = round(d/dx) (the first column at d ≈ dx, the zone's "
            "edge); mean (p − ρ0 g (H − y)) / (ρ0 g (H − y)) per column [%], and at 1.5–4.5 m "
            "from the face (the bulk). d₁/dx: the first column's median distance from the line. "
            "Read-out / line: the resultant of the face pressure read-out (the face "
            "quadrature) over the line's reaction at the end of the run (the seed's variant "
            "hands the read-out to the solid; with the wall term the solid takes the "
            "reaction itself, `coupling.interaction.line_load`, and the read-out is at the "
            "fluid's edge, each particle's pressure carried there by Adami's extrapolation). "
            "Wall: the whole call (set-up, "
            "compilation, run; shared 2-core machine: noisy).", "",
            "| code | dx [m] | fluid particles | d₁/dx | " +
            " | ".join(f"k = {k}" for k in range(1, N_COL + 1)) +
            " | bulk | read-out / line | wall [s] |",
            "|---|---|---|---|" + "---|" * N_COL + "---|---|---|"]
    dst = Path(a.dst)
    if a.append and dst.exists():
        text = dst.read_text().rstrip("\n").split("\n")
    else:
        text = head
    dst.write_text("\n".join(text + rows) + "\n")


if __name__ == "__main__":
    main()
