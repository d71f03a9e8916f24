"""Memory of mfjax's 2-D dam break at large particle counts, measured up to the 24 GB machine.

    PYTHONPATH=. python3 benchmarks/bench_memory.py [--nx 1000 2000 2800] [--threads 2]

Each size is a separate process (``bench_sph.py --worker mfjax-mem``: build the case of
``bench_sph.py`` with nx particles across the column (2 nx² fluid), allocate the neighbour
grid, compile a 2-step runner, run it) and reports its peak RSS and XLA's temp buffer.

Those runs start from rest, where the lattice gives K = 24 neighbour slots; a developed dam
break needs K = 32 (measured at 20k particles, `bench_sph.md`), and the run loop re-allocates
to that. The slab memory of the compiled step at K = 32 is measured at a small size
(``memory_analysis`` of the compiled runner, K = 24 and K = 32 on the same state) and the
difference is scaled to the largest run: that is the estimate for a full run.

Writes ``docs/validation/bench_memory.md``.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_sph as B  # noqa: E402  (the shared case, worker runner and subprocess helpers)

DOCS = ROOT / "docs" / "validation"
MACHINE_GB = 24.0


def worker_slots(nx: int) -> dict:
    """XLA temp memory of the compiled 2-step runner at K = allocated and K = 32."""
    import numpy as np

    from mfjax.sph import allocate, init_state, make_runner

    cfg, params, state, ps, fluid = B.build_mfjax(nx, "float32", 0.15)
    spec0 = allocate(cfg, np.asarray(state.x), kind=state.kind)
    state = init_state(cfg, state, params, spec0)
    out = dict(n_total=int(len(fluid)), k_alloc=spec0.max_neighbors)
    for k in (spec0.max_neighbors, 32):
        spec = dataclasses.replace(spec0, max_neighbors=k)
        ma = make_runner(cfg, spec, 2).lower(state, params).compile().memory_analysis()
        out[f"temp_mb_k{k}"] = ma.temp_size_in_bytes / 2**20
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, nargs="*", default=[1000, 2000, 2800])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--slots-nx", type=int, default=400)
    ap.add_argument("--timeout", type=int, default=1800, help="[s] per process")
    ap.add_argument("--worker-slots", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker_slots:
        print("RESULT " + json.dumps(worker_slots(a.worker_slots)), flush=True)
        return 0

    log = Path(os.environ.get("TMPDIR", "/tmp")) / f"bench_memory_{_dt.datetime.now():%Y%m%d_%H%M%S}.log"
    sub = argparse.Namespace(dtype="float32", skin=0.15, threads=a.threads, timeout=a.timeout)
    runs = B.mem_runs(a.nx, sub, log, chunk=2)
    slots = B.run_sub([sys.executable, str(Path(__file__)), "--worker-slots", str(a.slots_nx)],
                       a.threads, a.timeout, log)
    print(f"[slots] {slots}", flush=True)

    L = ["## Memory: largest 2-D dam break in 24 GB (mfjax, float32)", "",
         f"Written by `benchmarks/bench_memory.py` on {_dt.date.today()} ({os.cpu_count()} cores, "
         f"{a.threads} thread(s)). Each row is one process: build, allocate, compile and run "
         "2 steps from rest of the `bench_sph.py` case (column nx × 2nx particles, 3 wall "
         "layers, Wendland C2 h = 2.6 dx, Verlet skin 0.15 dx).", ""] + B.mem_table(runs)
    ok = [r for r in runs if "error" not in r]
    if ok and "error" not in slots:
        big = ok[-1]
        k0 = slots["k_alloc"]
        grow = slots["temp_mb_k32"] / slots[f"temp_mb_k{k0}"]
        extra = big["xla_memory"]["temp_mb"] * (grow - 1.0)
        full = big["peak_rss_mb"] + extra
        per = full / big["n_total"]
        n_max = MACHINE_GB * 1024 / per  # RSS per particle from the largest run (intercept in it)
        L += ["", f"Largest measured: **{big['n_total']:,} particles ({big['n_fluid']:,} fluid) "
              f"ran in {big['peak_rss_mb'] / 1024:.1f} GB** (peak RSS, {k0}-slot lists from rest).", "",
              f"A developed dam break needs 32 slots. The compiled runner's temp memory at "
              f"{slots['n_total']:,} particles is {slots[f'temp_mb_k{k0}']:.0f} MB with K = {k0} "
              f"and {slots['temp_mb_k32']:.0f} MB with K = 32 (×{grow:.2f}); scaled to the "
              f"largest run that adds {extra / 1024:.1f} GB: a full run of "
              f"{big['n_total']:,} particles would need ≈ {full / 1024:.1f} GB "
              f"({per * 1024:.2f} kB per particle), so the largest full run in {MACHINE_GB:g} GB "
              f"is ≈ {n_max / 1e6:.1f} M particles — an estimate from the measured slab "
              "growth, not a measured run (`free` shows 23 GiB on this machine, which leaves "
              "no margin to measure it)."]
    elif "error" in slots:
        L += ["", f"Slot-growth measurement failed: {slots['error']}"]
    dst = DOCS / "bench_memory.md"
    dst.write_text("\n".join(L) + "\n")
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
