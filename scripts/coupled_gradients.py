"""Gradient check of the coupled dam–reservoir rollout (issue 12 §5) -> a doc fragment.

jax.grad (reverse mode, float64) of the dam-face impulse and the crest displacement with
respect to c0, α (fluid) and log E (solid), against central finite differences, on the
small case of the slow test (tests/test_coupled.py::test_grad_of_impulse_and_crest_...):
both call :func:`mfjax.coupling.gradients.gradient_check` with the same overrides.

Usage:  PYTHONPATH=. python3 scripts/coupled_gradients.py
        -> docs/validation/dam_reservoir_gradients.md (+ .json with the raw rows)
"""
from __future__ import annotations

import datetime
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

from mfjax.coupling.gradients import gradient_check  # noqa: E402

# the slow test's small case (tests/test_coupled.py: SMALL + t_end)
SMALL = {"resolution.dx": 0.5, "solid.h": 1.0, "time.t_end": 0.016,
         "physics.body.amplitude": [5.0, 0.0]}
TOL = 1e-4


def main() -> int:
    from validation_report import machine

    t0 = time.perf_counter()
    rows, info = gradient_check(SMALL)
    total = time.perf_counter() - t0
    out = ROOT / "docs" / "validation"
    (out / "dam_reservoir_gradients.json").write_text(json.dumps(
        {"overrides": SMALL, "info": info, "rows": [r._asdict() for r in rows],
         "total_wall_s": total}, indent=1) + "\n")
    lines = ["## `dam_reservoir` gradients (issue 12 §5)", "",
             "jax.grad (reverse mode, float64) through the coupled rollout — SPH sub-steps, "
             "face sampling, EFG assembly and Newmark steps — against central finite "
             "differences on a small case: scene `dam_reservoir` with "
             f"`{json.dumps(SMALL)}` ({info['n_particles']} particles, {info['n_nodes']} EFG "
             f"nodes, {info['n_cycles']} cycles of {info['substeps']} SPH steps, "
             f"dt = {info['dt']:.4g} s, a_h = 5 m/s² step). Face impulse = ∫ F_x dt of the "
             "fluid on the face since t = 0; crest displacement = u_x at the upstream crest "
             "after the last cycle. Written by `scripts/coupled_gradients.py`; the slow test "
             "`tests/test_coupled.py::test_grad_of_impulse_and_crest_displacement_vs_central_fd` "
             f"asserts the same numbers to ≤ {TOL:g}.", "",
             f"Values at the base point: impulse {info['value'][0]:.6g} N s/m, crest u_x "
             f"{info['value'][1]:.6g} µm. Wall time: the reverse-mode Jacobian (all three "
             "parameters, compile included) and the two forward runs of each central "
             f"difference; total {total:.0f} s ({machine()}, {datetime.date.today()}, shared "
             "machine: noisy).", "",
             "| quantity | parameter | jax.grad | central FD | FD step | rel. difference | "
             "wall grad [s] | wall FD [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.quantity} | {r.parameter} | {r.grad:.10g} | {r.fd:.10g} | "
                     f"{r.step:g} | {r.rel_diff:.2e} | {r.wall_grad_s:.0f} | "
                     f"{r.wall_fd_s:.0f} |")
    (out / "dam_reservoir_gradients.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if all(r.rel_diff <= TOL for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
