#!/usr/bin/env python
"""mfjax's shipped dam break and PySPH's at the same resolutions, timed back to back in
one window (rounds interleaved, medians), for the dam-break curve of
``bench_speed_error.py`` when the machine is shared: the stored runs of the two codes
were made on different days under different loads.

    PYTHONPATH=. python3 benchmarks/dam_break_same_window.py --mfjax 20 40 80 --pysph 20 30 40

(resolutions a/dx per code; each round runs the i-th mfjax resolution, then the i-th PySPH
one, so both codes see the same load history)

Prints one JSON line per run and writes docs/validation/dam_break_same_window.json
(mfjax: wall time of the time loop less the compile estimate, delayed front error;
PySPH: its solver-loop time and the same error; both to T = 3.05 so PySPH's 4a tank is not
reached)."""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import speed_error_common as C  # noqa: E402

G = 9.81
T_RUN = 3.05  # PySPH's front reaches its 4a tank's far wall after T ≈ 3.1


def run_mfjax(n, a=0.25, overrides=None, variant=None):
    """The shipped ``dam_break`` scene (column width a = 0.25 m) at dx = a/n through the
    public API (:func:`bench_speed_error.timed_run`), front every 2.5 ms; ``overrides``:
    further scene overrides of a named ``variant`` (e.g. the wall shear)."""
    import jax.numpy as jnp

    import bench_speed_error as BS
    from mfjax.sph import probes

    dx = a / n
    T, Z, fl = [], [], []

    def rec(s):
        if not fl:
            fl.append(jnp.asarray(np.asarray(s.kind) == 0))
        T.append(float(s.t) * math.sqrt(2 * G / a))
        Z.append(float(probes.surge_front(jnp.asarray(s.x, jnp.float64), fl[0], 0, dx)) / a)

    nf, nt, steps, wall, comp = BS.timed_run("dam_break", {
        "resolution.dx": dx, "time.skin": 0.3 * dx, "output.interval": 0.0025,
        "time.t_end": round(T_RUN / math.sqrt(2 * G / a) / 0.0025 + 1) * 0.0025,
        "probes.gauge": [], "probes.pressure": [], **(overrides or {})}, rec)
    out = dict(code="mfjax", n_per_a=n, n_fluid=nf, steps=steps, wall_s=wall,
               compile_s=comp, error=C.dam_break_error(T, Z))
    return out if variant is None else dict(out, variant=variant, overrides=overrides)


def run_pysph(n, python):
    import bench_sph as B

    script = ROOT / "benchmarks" / "external" / "run_pysph.py"
    log = Path(os.environ.get("TMPDIR", "/tmp")) / "dam_break_same_window_pysph.log"
    r = B.run_sub([python, str(script), "--nx", str(n), "--t-end", repr(T_RUN / math.sqrt(2 * G)),
                   "--front-every", "0.0025"], 1, None, log)
    if "error" in r:
        return dict(code="pysph", n_per_a=n, failed=r["error"])
    f = np.asarray(r["front"], float)
    return dict(code="pysph", n_per_a=n, n_fluid=r["n_fluid"], steps=r["steps"],
                wall_s=r["wall_s"], error=C.dam_break_error(f[:, 0] * math.sqrt(2 * G), f[:, 1]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mfjax", nargs="*", type=int, default=[20, 40, 80])
    ap.add_argument("--pysph", nargs="*", type=int, default=[20, 30, 40])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=JSON",
                    help="mfjax scene overrides of a named variant (repeatable; each mfjax "
                    "resolution runs every variant; rows carry 'variant'); none: the shipped scene")
    ap.add_argument("--out", default=str(ROOT / "docs" / "validation" / "dam_break_same_window.json"))
    ap.add_argument("--pysph-python", default="/opt/venvs/pysph/bin/python")
    a = ap.parse_args(argv)
    variants = [(v.split("=", 1)[0], json.loads(v.split("=", 1)[1])) for v in a.variant]
    out = []
    jobs = []
    for i in range(max(len(a.mfjax), len(a.pysph))):
        if i < len(a.mfjax):
            if not variants:
                jobs.append(lambda n=a.mfjax[i]: run_mfjax(n))
            for name, ov in variants:
                jobs.append(lambda n=a.mfjax[i], name=name, ov=ov: run_mfjax(n, overrides=ov,
                                                                           variant=name))
        if i < len(a.pysph):
            jobs.append(lambda n=a.pysph[i]: run_pysph(n, a.pysph_python))
    for k in range(a.rounds):
        for fn in jobs:
            load0 = os.getloadavg()
            r = fn()
            r.update(round=k, load_start=load0, load=os.getloadavg(),
                     date=time.strftime("%Y-%m-%d %H:%M"))
            print(json.dumps(r), flush=True)
            out.append(r)
            # written after every run: a stopped benchmark keeps what it measured
            Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
