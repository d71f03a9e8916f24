"""Neighbour-grid benchmark: ``update`` time vs N on a typical 2-D SPH particle set.

Particles on a jittered square lattice (spacing dx, jitter 5 % dx) in the unit box, cutoff
= support radius h = 2 dx (the seed's support convention, ~12 neighbours). For each N:
median and minimum over repeats of the jitted ``update`` (float64 and float32 positions),
the Verlet variant (cutoff h + skin, skin = 0.2 h) and its rebuild test, and for small N a
dense O(N²) jitted brute force with the same output format. Times are wall-clock per call
after compilation. Writes the Markdown table to ``docs/validation/bench_neighbors.md``.

    nice -n 10 python3 benchmarks/bench_neighbors.py [--quick]
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import jax
import jax.numpy as jnp

import mfjax  # noqa: F401  (float64)
from mfjax.neighbors import allocate, brute_force_neighbors, update
from mfjax.neighbors.grid import compact_bits
from mfjax.neighbors.verlet import needs_rebuild, verlet_allocate


def lattice(n_side, rng):
    dx = 1.0 / n_side
    g = (np.arange(n_side) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    return np.clip(x + rng.normal(0, 0.05 * dx, x.shape), 0, 1 - 1e-12), dx


def timeit(f, *args, repeats):
    jax.block_until_ready(f(*args))  # compile + warm
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), float(np.min(ts))


def make_brute(n, cutoff, K):
    """Dense all-pairs search with the grid's output format (sentinel n, K slots)."""

    @jax.jit
    def brute(x):
        d2 = jnp.zeros((n, n), x.dtype)
        for a in range(x.shape[1]):
            d = x[:, a, None] - x[None, :, a]
            d2 = d2 + d * d
        mask = d2 < cutoff**2
        words, bases = [], []
        for k in range(0, n, 32):
            part = mask[:, k:k + 32].astype(jnp.uint32)
            words.append(jnp.sum(part << jnp.arange(part.shape[1], dtype=jnp.uint32), axis=1,
                                 dtype=jnp.uint32))
            bases.append(jnp.full((n,), k, jnp.int32))
        slot, _ = compact_bits(words, bases, K, n)
        return slot

    return brute


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N up to 20k, fewer repeats")
    args = ap.parse_args()
    sides = [32, 64, 100, 141, 224, 316] if not args.quick else [32, 64, 141]
    repeats = 5 if args.quick else 9
    rng = np.random.default_rng(0)
    rows = []
    for side in sides:
        x, dx = lattice(side, rng)
        n = len(x)
        h = 2 * dx
        spec = allocate(x, h, (0, 0), (1, 1))
        nl = update(spec, jnp.asarray(x))
        assert not bool(nl.overflow)
        if n <= 5000:  # correctness of the timed configuration
            ref = brute_force_neighbors(x, x, h)
            got = np.asarray(nl.idx)
            assert all(np.array_equal(np.sort(r[r < n]), e) for r, e in zip(got, ref))
        t64 = timeit(update, spec, jnp.asarray(x), repeats=repeats)
        t32 = timeit(update, spec, jnp.asarray(x, jnp.float32), repeats=repeats)
        vspec = verlet_allocate(x, h, 0.2 * h, (0, 0), (1, 1))
        tv = timeit(update, vspec.grid, jnp.asarray(x, jnp.float32), repeats=repeats)
        chk = jax.jit(lambda a, b: needs_rebuild(vspec, a, b))
        xf = jnp.asarray(x, jnp.float32)
        tc = timeit(chk, xf, xf + 1e-4, repeats=repeats)
        tb = None
        if n <= 5000:
            brute = make_brute(n, h, spec.max_neighbors)
            tb = timeit(brute, jnp.asarray(x), repeats=repeats)
        rows.append(dict(n=n, C=spec.cell_capacity, K=spec.max_neighbors, t64=t64, t32=t32,
                         tv=tv, Kv=vspec.grid.max_neighbors, tc=tc, tb=tb))
        r = rows[-1]
        print(f"N={n:6d} C={r['C']:3d} K={r['K']:3d}  f64 {t64[0]*1e3:8.2f} ms  "
              f"f32 {t32[0]*1e3:8.2f} ms  verlet-build {tv[0]*1e3:8.2f} ms  "
              f"check {tc[0]*1e3:6.3f} ms"
              + ("" if tb is None else f"  brute {tb[0]*1e3:8.2f} ms"), flush=True)

    def ms(t):
        return "–" if t is None else f"{t[0]*1e3:.2f} ({t[1]*1e3:.2f})"

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "# Neighbour grid: `update` cost vs N",
        "",
        "2-D jittered lattice (spacing dx, jitter 5 % dx), cutoff = support radius h = 2 dx.",
        "Wall time per call after compilation: median (min) of "
        f"{repeats} repeats, in ms. C = run capacity, K = neighbour slots. Verlet build: "
        "cutoff 1.2 h (skin 0.2 h), float32; check = jitted max-displacement test.",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPU(s), jax {jax.__version__}, "
        f"{jax.devices()[0].platform}; 1-min load average at the end {load:.1f} "
        "(shared machine: the min is the better estimate of the unloaded cost).",
        "Generated by `benchmarks/bench_neighbors.py`.",
        "",
        "| N | C | K | update f64 | update f32 | ns/particle (f32, min) | Verlet build f32 "
        "(K) | rebuild check | dense brute force |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n']} | {r['C']} | {r['K']} | {ms(r['t64'])} | {ms(r['t32'])} | "
            f"{r['t32'][1] / r['n'] * 1e9:.0f} | {ms(r['tv'])} ({r['Kv']}) | {ms(r['tc'])} | "
            f"{ms(r['tb'])} |")
    text = "\n".join(lines) + "\n"
    print(text)
    out = os.path.join(os.path.dirname(__file__), "..", "docs", "validation",
                       "bench_neighbors.md")
    with open(out, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
