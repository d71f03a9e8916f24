"""Batched sweeps sharded over two (emulated) devices agree with the unsharded batch
(its own file: a subprocess with XLA_FLAGS, run on its own xdist worker)."""
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = {"resolution.dx": 0.05, "time.skin": 0.01, "time.dtype": "float64",
             "output.interval": 0.01, "output.figures": False, "output.xdmf": False,
             "time.t_end": 0.01, "time.dt_mode": "fixed"}


SHARD = r"""
import json, sys
import numpy as np, jax
from mfjax.batch import parse_sweeps, run_sweep
ov = json.loads(sys.argv[1])
assert len(jax.devices()) == 2
sw = parse_sweeps(["physics.viscosity.alpha=0.05,0.2"])
a = run_sweep("dam_break", sw, None, overrides=ov, progress=False)
b = run_sweep("dam_break", sw, None, overrides=ov, progress=False, devices=jax.devices()[:1])
print(json.dumps({"n_dev": a.metrics["n_devices"], "n_dev_b": b.metrics["n_devices"],
                  "dx": float(np.max(np.abs(np.asarray(a.final_states.x) - np.asarray(b.final_states.x)))),
                  "drho": float(np.max(np.abs(np.asarray(a.final_states.rho) - np.asarray(b.final_states.rho)))),
                  "steps": [int(v) for v in a.final_states.step]}))
"""


def test_sharded_over_two_devices_equals_unsharded():
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2",
           "JAX_PLATFORMS": "cpu", "PYTHONPATH": str(ROOT)}
    ov = OVERRIDES
    out = subprocess.run([sys.executable, "-c", SHARD, json.dumps(ov)], env=env, cwd=ROOT,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    d = json.loads(out.stdout.strip().splitlines()[-1])
    assert d["n_dev"] == 2 and d["n_dev_b"] == 1
    assert min(d["steps"]) > 0
    assert d["dx"] <= 1e-12 and d["drho"] <= 1e-9
