"""Batched sweep vs the same members run one after another (``mfjax run --sweep``).

Default: a 16-member dam-break sweep over the Monaghan α (0.02 … 0.32), dam_break at
dx = a/10 = 0.025 m, t_end = 0.1 s, adaptive step, no output files. Each round times

- ``batch``      :func:`mfjax.batch.run_sweep` (one vmapped program, all 16 members);
- ``sequential`` :func:`mfjax.scenes.run.run_scene` of every member in turn (one process,
                 so the members after the first reuse its compiled program, as a loop of
                 runs in one session would);

after one untimed warm-up of each (which holds the compilations; its wall time is listed
as ``first``). Rounds alternate which goes first (interleaved); medians over rounds. The
members' results are compared too (max |Δx| of the final positions, batch vs sequential).

Other sweeps: ``--scene``, ``--sweep KEY=V1,...`` (repeatable) and ``--set KEY=VALUE``
take the CLI's syntax. The dam–reservoir sweep of four horizontal accelerations is the
hook for the coupled case, e.g. ``--scene dam_reservoir_rigid --sweep
physics.body.amplitude.0=-0.5,-1,-2,-4`` (rigid face, SPH only, runs today); the coupled
dam (EFG body + reservoir, mfjax/coupling) runs batched once its scene kind has a
batched runner — until then run_sweep runs it sequentially and says so.

Usage:  nice -n 10 python benchmarks/bench_batch.py [--rounds 3] [--quick] [--json FILE]
Prints a markdown table (kept in docs/validation/bench_batch.md, assembled into docs/validation.md).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT_SWEEP = "physics.viscosity.alpha=" + ",".join(f"{0.02 * (i + 1):g}" for i in range(16))
DEFAULT_SET = {"resolution.dx": 0.025, "time.t_end": 0.1, "output.interval": 0.02,
               "output.figures": False, "output.xdmf": False}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="dam_break")
    ap.add_argument("--sweep", action="append", default=[])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="4 members, t_end = 0.04 s")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    a = ap.parse_args(argv)

    import jax
    import numpy as np

    from mfjax.batch import parse_sweeps, run_sweep
    from mfjax.batch import sph as B
    from mfjax.batch.run import vector_overrides
    from mfjax.batch.sweep import members
    from mfjax.scenes import build, load_scene, parse_override
    from mfjax.scenes.run import run_scene
    from mfjax.sph.cache import allocate
    from mfjax.sph.run import init_state, simulate_frames

    sets = dict(DEFAULT_SET) if not a.sets else {}
    sets.update(dict(parse_override(s) for s in a.sets))
    items = a.sweep or [DEFAULT_SWEEP]
    if a.quick and not a.sweep:
        items = ["physics.viscosity.alpha=0.05,0.1,0.15,0.2"]
        sets["time.t_end"] = 0.04
    sweeps = parse_sweeps(items)
    mem = members(sweeps)
    scene0 = load_scene(a.scene, sets)
    scenes = [load_scene(a.scene, {**sets, **vector_overrides(scene0, m)}) for m in mem]

    def batch():
        t = time.perf_counter()
        r = run_sweep(a.scene, sweeps, None, overrides=sets, progress=False)
        return time.perf_counter() - t, r

    built = [build(sc) for sc in scenes]

    def stepping():  # the members' compiled chunks only (simulate_frames), one by one
        out, tot = [], 0.0
        for cfg, params, state, ex in built:
            spec = allocate(cfg, np.asarray(state.x), kind=state.kind)
            s0 = init_state(cfg, state, params, spec)
            jax.block_until_ready(s0.x)
            t = time.perf_counter()
            s1, _ = simulate_frames(cfg, s0, params, ex.frame_times[1:], ex.steps_per_frame,
                                    spec=spec)
            jax.block_until_ready(s1.x)
            tot += time.perf_counter() - t
            out.append(s1)
        return tot, out

    def sequential():
        t = time.perf_counter()
        rs = [run_scene(sc, None, progress=False, checkpoint=False) for sc in scenes]
        return time.perf_counter() - t, rs

    n0 = B.trace_count()
    first_b, rb = batch()
    first_s, rs = sequential()
    stepping()
    assert rb.batched, rb.reason
    dxmax = max(float(np.max(np.abs(np.asarray(rb.final_states.x[i]) - np.asarray(r.state.x))))
                for i, r in enumerate(rs))
    times = {"batch": [], "sequential": [], "batch_stepping": [], "sequential_stepping": []}
    for k in range(a.rounds):
        order = (("batch", batch), ("sequential", sequential),
                 ("sequential_stepping", stepping))
        for name, fn in (order if k % 2 == 0 else order[::-1]):
            dt, r = fn()
            times[name].append(dt)
            if name == "batch":
                times["batch_stepping"].append(r.metrics["step_s"])
    med = {k: statistics.median(v) for k, v in times.items()}
    steps = [int(s) for s in np.asarray(rb.final_states.step)]
    res = {"scene": a.scene, "members": len(mem), "sweep": items, "set": sets,
           "n_particles": rb.metrics["n_particles"], "steps_per_member": [min(steps), max(steps)],
           "first_batch_s": first_b, "first_sequential_s": first_s,
           "median_batch_s": med["batch"], "median_sequential_s": med["sequential"],
           "rounds": a.rounds, "times": times, "speedup": med["sequential"] / med["batch"],
           "median_batch_stepping_s": med["batch_stepping"],
           "median_sequential_stepping_s": med["sequential_stepping"],
           "speedup_stepping": med["sequential_stepping"] / med["batch_stepping"],
           "batch_compiles": B.trace_count() - n0, "max_dx_batch_vs_sequential": dxmax,
           "devices": [str(d) for d in jax.devices()], "machine": platform.processor() or
           platform.machine(), "cpus": os.cpu_count()}
    print(f"| scene | members | particles | steps/member | batch | sequential | speed-up "
          f"| stepping only: batch / sequential (speed-up) | first batch / sequential "
          f"(compile incl.) | max Δx |\n|---|---|---|---|---|---|---|---|---|---|\n"
          f"| {a.scene} | {len(mem)} | {res['n_particles']} | {min(steps)}–{max(steps)} | "
          f"{med['batch']:.2f} s | {med['sequential']:.2f} s | {res['speedup']:.2f}× | "
          f"{med['batch_stepping']:.2f} s / {med['sequential_stepping']:.2f} s "
          f"({res['speedup_stepping']:.2f}×) | {first_b:.1f} s / {first_s:.1f} s | "
          f"{dxmax:.2g} m |")
    print(json.dumps(res))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
