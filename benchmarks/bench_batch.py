"""Batched sweep vs the same members run one after another (``mfjax run --sweep``).

Two cases (``--case``; default both):

- ``dam_break``: a 16-member sweep over the Monaghan α (0.02 … 0.32), dam_break at
  dx = a/10 = 0.025 m, t_end = 0.1 s, adaptive step, no output files;
- ``dam_reservoir``: the coupled dam (EFG) and reservoir (SPH) of the shipped scene under
  the four horizontal accelerations a_h = 0.5, 1, 5, 10 m/s² (physics.body.amplitude.0;
  dt = "auto", so each member has its own fixed dt and cycle count — one program, member
  targets, :mod:`mfjax.batch.coupled`); ``--coupled-set`` overrides (default: the shipped
  scene, t_end = 0.2 s).

Each round times

- ``batch``      :func:`mfjax.batch.run_sweep` (one vmapped program for all members),
                 end to end: builds, compile, run, metrics;
- ``sequential`` :func:`mfjax.scenes.run.run_scene` of every member in turn in one
                 process — what a loop of runs pays (the persistent XLA cache on, as for
                 any user; a coupled run builds its own model, so its programs are traced
                 again per member and loaded from that cache when they match);
- ``… stepping`` the compiled chunks only, on pre-built, initialised members: the batch
                 (dam break: ``metrics["step_s"]``; coupled:
                 :func:`mfjax.batch.coupled.simulate_coupled_batch` on member 0's model)
                 and each member alone (``simulate_frames`` / ``simulate_coupled`` on the
                 same model, so nothing is recompiled).

after one untimed warm-up of each (compilations; listed as ``first``). Rounds alternate
the order (interleaved); medians over rounds. The members' results are compared too
(batch vs sequential: max |Δx| of the final SPH positions).

Usage:  nice -n 10 python benchmarks/bench_batch.py [--case dam_reservoir] [--rounds 3]
        [--quick] [--json FILE] [--write]   (--write: docs/validation/bench_batch.md)
        python benchmarks/bench_batch.py --merge a.json b.json --write  (cases run apart)
Other sweeps: ``--scene``, ``--sweep KEY=V1,...`` and ``--set KEY=VALUE`` (dam-break case).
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
COUPLED_SWEEP = "physics.body.amplitude.0=0.5,1,5,10"
COUPLED_SET = {"output.figures": False}
FRAGMENT = ROOT / "docs" / "validation" / "bench_batch.md"
FORCE = [False]  # --force: skip the pre-flight memory check (a shared machine's free memory)


def _interleave(fns, rounds):
    """{name: [seconds per round]} of ``fns`` {name: f() -> (seconds, result)}, the order
    reversed every other round."""
    times = {k: [] for k in fns}
    order = list(fns.items())
    for k in range(rounds):
        for name, fn in (order if k % 2 == 0 else order[::-1]):
            times[name].append(fn()[0])
    return times


def bench_sph(scene, items, sets, rounds):
    import jax
    import numpy as np

    from mfjax.batch import parse_sweeps, run_sweep
    from mfjax.batch import sph as B
    from mfjax.batch.run import vector_overrides
    from mfjax.batch.sweep import members
    from mfjax.scenes import build, load_scene
    from mfjax.scenes.run import run_scene
    from mfjax.sph.cache import allocate
    from mfjax.sph.run import init_state, simulate_frames

    sweeps = parse_sweeps(items)
    mem = members(sweeps)
    scene0 = load_scene(scene, sets)
    scenes = [load_scene(scene, {**sets, **vector_overrides(scene0, m)}) for m in mem]
    last = {}

    def batch():
        t = time.perf_counter()
        r = run_sweep(scene, sweeps, None, overrides=sets, progress=False)
        last["batch"] = r
        return time.perf_counter() - t, r

    built = [build(sc) for sc in scenes]

    def batch_stepping():  # the batch's own clock of its compiled chunks
        return batch()[1].metrics["step_s"], None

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
    for k in range(rounds):
        order = (("batch", batch), ("sequential", sequential), ("sequential_stepping", stepping))
        for name, fn in (order if k % 2 == 0 else order[::-1]):
            dt, r = fn()
            times[name].append(dt)
            if name == "batch":
                times["batch_stepping"].append(r.metrics["step_s"])
    steps = [int(s) for s in np.asarray(rb.final_states.step)]
    return _result(scene, items, sets, len(mem), rb.metrics["n_particles"],
                   f"{min(steps)}–{max(steps)} steps", first_b, first_s, times,
                   B.trace_count() - n0, dxmax, rounds)


def bench_coupled(scene, items, sets, rounds):
    import jax
    import numpy as np

    from mfjax.batch import coupled as C
    from mfjax.batch import parse_sweeps, run_sweep
    from mfjax.batch import sph as B
    from mfjax.batch.coupled_scene import build_members
    from mfjax.batch.run import vector_overrides
    from mfjax.batch.sweep import members
    from mfjax.coupling.staggered import simulate_coupled
    from mfjax.scenes import load_scene
    from mfjax.scenes.run import run_scene

    sweeps = parse_sweeps(items)
    mem = members(sweeps)
    scene0 = load_scene(scene, sets)
    scenes = [load_scene(scene, {**sets, **vector_overrides(scene0, m)}) for m in mem]

    def batch():
        t = time.perf_counter()
        r = run_sweep(scene, sweeps, None, overrides=sets, progress=False, force=FORCE[0])
        return time.perf_counter() - t, r

    def sequential():
        t = time.perf_counter()
        rs = [run_scene(sc, None, progress=False, checkpoint=False, force=FORCE[0])
              for sc in scenes]
        return time.perf_counter() - t, rs

    reason, bl = build_members(scenes, mem, force=FORCE[0])
    assert not reason, reason
    model, params, states, mats, ex0, exs, n_cyc, every = bl
    stk = [B.stack(v) for v in (params, states, mats)]

    def batch_stepping():
        t = time.perf_counter()
        res = C.simulate_coupled_batch(model, *stk, n_cyc, every)
        jax.block_until_ready(res.states.sph.x)
        return time.perf_counter() - t, res

    def sequential_stepping():
        tot, out = 0.0, []
        for p, s, m, n, e in zip(params, states, mats, n_cyc, every):
            t = time.perf_counter()
            r = simulate_coupled(model, p, s, int(n), chunk=int(e), mats=m)
            jax.block_until_ready(r.state.sph.x)
            tot += time.perf_counter() - t
            out.append(r)
        return tot, out

    n0 = C.trace_count()
    first_b, rb = batch()
    first_s, rs = sequential()
    batch_stepping()
    sequential_stepping()
    assert rb.batched, rb.reason
    bad = [r["status"] for r in rb.metrics["members"] if r["status"] != "ok"]
    assert not bad, bad
    dxmax = max(float(np.max(np.abs(np.asarray(rb.final_states[i].sph.x) -
                                    np.asarray(r.run.state.sph.x)))) for i, r in enumerate(rs))
    times = _interleave({"batch": batch, "sequential": sequential,
                         "batch_stepping": batch_stepping,
                         "sequential_stepping": sequential_stepping}, rounds)
    res = _result(scene, items, sets, len(mem), rb.metrics["n_particles"],
                  f"{int(n_cyc.min())}–{int(n_cyc.max())} cycles "
                  f"({int(model.substeps)} SPH steps each)", first_b, first_s, times,
                  C.trace_count() - n0, dxmax, rounds)
    res["n_nodes"] = int(model.problem.n_nodes)
    res["members_table"] = [{k: r.get(k) for k in ("values", "status", "n_cycles",
                                                   "interface_force_mismatch_max",
                                                   "wave_height_face", "base_shear_max",
                                                   "face_p_rel_l2_compressible_t0.17",
                                                   "din19700_ok")}
                            for r in rb.metrics["members"]]
    return res


def _result(scene, items, sets, n_mem, n_part, work, first_b, first_s, times, compiles,
            dxmax, rounds):
    import jax

    med = {k: statistics.median(v) for k, v in times.items()}
    return {"scene": scene, "members": n_mem, "sweep": items, "set": sets,
            "n_particles": n_part, "work_per_member": work, "first_batch_s": first_b,
            "first_sequential_s": first_s, "rounds": rounds, "times": times,
            "median": med, "speedup": med["sequential"] / med["batch"],
            "speedup_stepping": med["sequential_stepping"] / med["batch_stepping"],
            "batch_traces": compiles, "max_dx_batch_vs_sequential": dxmax,
            "devices": [str(d) for d in jax.devices()],
            "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count()}


HEAD = ("| case | members | particles | work per member | batch | sequential | speed-up "
        "| stepping only: batch / sequential (speed-up) | first batch / sequential "
        "(compile incl.) | max Δx batch vs sequential |\n"
        "|---|---|---|---|---|---|---|---|---|---|")


def row(r) -> str:
    m = r["median"]
    return (f"| {r['scene']} ({r['sweep'][0].split('=')[0]}) | {r['members']} | "
            f"{r['n_particles']} | {r['work_per_member']} | {m['batch']:.1f} s | "
            f"{m['sequential']:.1f} s | {r['speedup']:.2f}× | {m['batch_stepping']:.1f} s / "
            f"{m['sequential_stepping']:.1f} s ({r['speedup_stepping']:.2f}×) | "
            f"{r['first_batch_s']:.0f} s / {r['first_sequential_s']:.0f} s | "
            f"{r['max_dx_batch_vs_sequential']:.2g} m |")


def fragment(results, load: str, notes=()) -> str:
    out = ["## Benchmark `bench_batch`: batched sweep vs the same members one after another",
           "",
           "`benchmarks/bench_batch.py --write` (issue 13 §3) wrote this section. `batch` = "
           "`run_sweep` (one vmapped program for all members, end to end: builds, compile, "
           "run, metrics); `sequential` = `run_scene` of each member in turn in one process "
           "(what a loop of runs pays; persistent XLA cache on, as for any user). \"stepping "
           "only\" = the compiled chunks alone on pre-built members (batch: the batched "
           "program; sequential: each member alone on the same compiled program). Medians of "
           "interleaved rounds (their number per case below) after one untimed warm-up of "
           "each (the warm-up, compilations included, is the \"first\" column).",
           "",
           f"Machine: {results[0]['machine']}, {results[0]['cpus']} CPU cores, "
           f"devices {', '.join(results[0]['devices'])}. {load}",
           "", HEAD] + [row(r) for r in results]
    for r in results:
        out += ["", f"- `{r['scene']}` ({r['rounds']} timed round(s)): sweep "
                f"`{' '.join(r['sweep'])}`, `--set` "
                f"{json.dumps(r['set'])}; {r['batch_traces']} trace(s) of the batched chunk "
                f"program over all calls ("
                + ("one per `run_sweep` call: each call builds its own model; the programs "
                   "are then loaded from the persistent XLA cache" if "members_table" in r
                   else "cached across calls; one more per grid re-allocation")
                + "); per-round times "
                + "; ".join(f"{k} {', '.join(f'{v:.1f}' for v in vs)} s"
                            for k, vs in r["times"].items()) + "."]
        if "members_table" in r:
            out += ["", "  | member | status | cycles | force mismatch max | wave height at "
                    "face [m] | peak base shear [N/m] | face p error (compressible, 0.17 s) "
                    "| DIN 19700 |", "  |---|---|---|---|---|---|---|---|"]
            for t in r["members_table"]:
                v = ", ".join(f"{k.split('.')[-2]}.{k.split('.')[-1]}={x:g}"
                              for k, x in t["values"].items())
                f = lambda x, s=".3g": "-" if x is None else format(x, s)  # noqa: E731
                out.append(f"  | {v} | {t['status']} | {t['n_cycles']} | "
                           f"{f(t['interface_force_mismatch_max'])} | "
                           f"{f(t['wave_height_face'])} | {f(t['base_shear_max'], '.4g')} | "
                           f"{f(t['face_p_rel_l2_compressible_t0.17'])} | "
                           f"{'-' if t['din19700_ok'] is None else ('ok' if t['din19700_ok'] else 'fails')} |")
    for n in notes:
        out += ["", n]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=("dam_break", "dam_reservoir", "all"), default="all")
    ap.add_argument("--scene", default="dam_break")
    ap.add_argument("--sweep", action="append", default=[])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--coupled-set", dest="csets", action="append", default=[])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="4 members, t_end = 0.04 s (dam "
                    "break); coupled: dx = 0.5 m, solid.h = 1 m, t_end = 0.04 s")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    ap.add_argument("--write", action="store_true", help=f"write {FRAGMENT.relative_to(ROOT)}")
    ap.add_argument("--load", default="The machine was shared with other jobs while "
                    "measured: times are noisy (compare within a row, interleaved).",
                    help="a line on the machine's load for the fragment")
    ap.add_argument("--note", action="append", default=[],
                    help="a paragraph for the fragment (the reading of the figures)")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="no run: the results of earlier --json files (one case each)")
    ap.add_argument("--force", action="store_true", help="skip the pre-flight memory check")
    a = ap.parse_args(argv)
    FORCE[0] = a.force
    from mfjax.scenes import parse_override

    results = []
    if a.merge:
        for f in a.merge:
            results += json.loads(Path(f).read_text())
        a.case = "none"
    if a.case in ("dam_break", "all"):
        sets = dict(DEFAULT_SET) if not a.sets else {}
        sets.update(dict(parse_override(s) for s in a.sets))
        items = a.sweep or [DEFAULT_SWEEP]
        if a.quick and not a.sweep:
            items = ["physics.viscosity.alpha=0.05,0.1,0.15,0.2"]
            sets["time.t_end"] = 0.04
        results.append(bench_sph(a.scene, items, sets, a.rounds))
        print(row(results[-1]), flush=True)
    if a.case in ("dam_reservoir", "all"):
        sets = dict(COUPLED_SET)
        if a.quick:
            sets.update({"resolution.dx": 0.5, "solid.h": 1.0, "time.t_end": 0.04})
        sets.update(dict(parse_override(s) for s in a.csets))
        results.append(bench_coupled("dam_reservoir", [COUPLED_SWEEP], sets, a.rounds))
        print(row(results[-1]), flush=True)
    print(HEAD)
    for r in results:
        print(row(r))
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    if a.write:
        FRAGMENT.write_text(fragment(results, a.load, a.note))
        print(f"wrote {FRAGMENT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
