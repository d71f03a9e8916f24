"""Peak RSS of a dam-break rollout: forward vs jax.grad under a checkpoint schedule.

Each measurement runs in a fresh subprocess (peak RSS = ru_maxrss of that process, the JAX
runtime included), float64, fixed dt, the shipped dam break at spacing DX:

    PYTHONPATH=. python3 benchmarks/bench_grad_memory.py DX N_STEPS [SCHEDULE ...]

SCHEDULE: fwd (forward only), auto, none (plain scan), k (checkpoint every k) or
k1/k2/... (nested chunk lengths). Prints one JSON line per measurement.
"""
from __future__ import annotations

import json
import resource
import subprocess
import sys
import time


def measure(dx: float, n_steps: int, sched: str) -> dict:
    import jax
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    from mfjax.scenes import build, load_scene
    from mfjax.sph import allocate, make_runner

    sc = load_scene("dam_break", {"resolution.dx": dx, "time.dtype": "float64",
                                  "time.dt_mode": "fixed"})
    cfg, params, state, ex = build(sc)
    from mfjax.sph import init_state, simulate
    # capacities that hold for the whole rollout: a forward host run re-allocates as needed
    spec = allocate(cfg, np.asarray(state.x), kind=state.kind)
    state = init_state(cfg, state, params, spec)
    spec = simulate(cfg, state, params, n_steps, chunk=n_steps, spec=spec,
                    initialise=False)[1].spec
    ck = {"fwd": None, "none": None, "auto": "auto"}.get(sched)
    if sched not in ("fwd", "none", "auto"):
        ck = tuple(int(b) for b in sched.split("/"))
        ck = ck[0] if len(ck) == 1 else ck
    run = make_runner(cfg, spec, n_steps, checkpoint_every=ck)
    nf = int(np.sum(np.asarray(state.kind) == 0))

    def loss(c0, alpha):
        p = params._replace(c0=c0, alpha=alpha)
        out = run(state, p)
        return jnp.sum(out.x[:nf, 0] * out.mass[:nf]) / jnp.sum(out.mass[:nf]), out.status

    th = (jnp.asarray(params.c0), jnp.asarray(params.alpha))
    plan = run.plan(state, params)
    t0 = time.perf_counter()
    if sched == "fwd":
        val, st = jax.jit(loss)(*th)
        g = None
    else:
        (val, st), g = jax.jit(jax.value_and_grad(loss, argnums=(0, 1), has_aux=True))(*th)
        g = [float(a) for a in g]
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"dx": dx, "n_particles": int(state.n), "n_steps": n_steps, "schedule": sched,
            "blocks": list(plan.blocks) if sched != "fwd" else None,
            "plan_memory": plan.memory if sched != "fwd" else None,
            "carry_bytes": plan.carry_bytes, "residual_bytes": plan.residual_bytes,
            "peak_rss": rss, "wall_s": wall, "value": float(val), "grad": g,
            "status": int(st)}


def main(argv):
    if argv and argv[0] == "--one":
        print(json.dumps(measure(float(argv[1]), int(argv[2]), argv[3])), flush=True)
        return 0
    dx, n = argv[0], argv[1]
    for sched in argv[2:] or ["fwd", "auto"]:
        r = subprocess.run([sys.executable, __file__, "--one", dx, n, sched],
                           capture_output=True, text=True)
        line = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else \
            json.dumps({"schedule": sched, "error": r.stderr.strip().splitlines()[-1:]})
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
