"""Throughput of ``mfjax.mls.shape_functions`` (points/s) vs neighbour count K and basis.

EFG evaluates shape functions at ~10^5 quadrature points with K ≈ 20–40 neighbours each.
Nodes: a perturbed regular grid on the unit square (spacing h); points: uniform random.
K is set by α (d_I = α·c_I, seed 3.22–3.23). For every (basis, α, derivatives) the compiled
function is timed (best of ``--repeat`` after one warm-up call), and the compile time, K and
the partition-of-unity error are recorded. Writes a Markdown table to
``docs/validation/bench_mls.md`` (or ``--out``).

    nice -n 10 timeout 1200 python3 benchmarks/bench_mls.py --n 100000
"""
from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import mfjax  # noqa: F401  (float64)
from mfjax.mls import (interpolate, make_shape_functions, n_terms, shape_functions,
                       support_neighbors, support_radii)
from mfjax.validation.references.smooth_field import grad_u as du, u


def run_case(nodes, pts, basis, alpha, derivatives, repeat):
    d = support_radii(nodes, alpha=alpha, basis=basis)
    idx = support_neighbors(pts, nodes, d)
    f = make_shape_functions(basis, "cubic_spline", derivatives=derivatives)
    args = (jnp.asarray(pts), jnp.asarray(nodes), jnp.asarray(d), jnp.asarray(idx))
    t0 = time.perf_counter()
    compiled = f.lower(*args).compile()
    t_compile = time.perf_counter() - t0
    sd = jax.block_until_ready(compiled(*args))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        sd = jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    ok = np.asarray(sd.status) == 0  # failed points carry Φ = 0 by design: report apart
    pu = float(np.abs(np.asarray(sd.phi.sum(1))[ok] - 1.0).max())
    n_bad = int(np.count_nonzero(~ok))
    return dict(basis=basis, m=n_terms(basis, 2), alpha=alpha, derivatives=derivatives,
                K=idx.shape[1], mean_support=float(np.mean(np.asarray(sd.n_support))),
                t_compile=t_compile, t_run=best, pts_per_s=len(pts) / best, pu_err=pu,
                n_bad=n_bad)


def convergence(basis, levels, n_pts=500):
    """Max error of u^h = Σ Φ_I u(x_I) and of its gradient for u = sin 2x cos 3y on regular
    grids (points in [0.25, 0.75]², away from the boundary); returns rows and fitted orders."""
    pts = np.random.default_rng(11).uniform(0.25, 0.75, (n_pts, 2))
    rows = []
    for n in levels:
        g = np.linspace(0.0, 1.0, n)
        X, Y = np.meshgrid(g, g, indexing="ij")
        nodes = np.c_[X.ravel(), Y.ravel()]
        d = support_radii(nodes, basis=basis)
        idx = support_neighbors(pts, nodes, d)
        sd = shape_functions(pts, nodes, d, idx, basis=basis)
        U, dU, _ = interpolate(sd, u(nodes))
        rows.append((1.0 / (n - 1), float(np.abs(np.asarray(U) - u(pts)).max()),
                     float(np.abs(np.asarray(dU) - du(pts)).max())))
    # fit the three finest levels: the coarsest grid (h = 1/8) is pre-asymptotic
    h, e0, e1 = (np.array(c)[-3:] for c in zip(*rows))
    return rows, np.polyfit(np.log(h), np.log(e0), 1)[0], np.polyfit(np.log(h), np.log(e1), 1)[0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=100_000, help="number of evaluation points")
    ap.add_argument("--nodes-per-side", type=int, default=101)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--alphas", type=float, nargs="+", default=[2.0, 2.5, 3.0])
    ap.add_argument("--bases", nargs="+", default=["linear", "quadratic", "cubic"])
    ap.add_argument("--second", action="store_true", help="also time derivatives=2")
    ap.add_argument("--levels", type=int, nargs="*", default=[9, 17, 33, 65],
                    help="nodes per side of the convergence study (empty: skip it)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1]
                                         / "docs" / "validation" / "bench_mls.md"))
    a = ap.parse_args(argv)

    rng = np.random.default_rng(0)
    g = np.linspace(0.0, 1.0, a.nodes_per_side)
    X, Y = np.meshgrid(g, g, indexing="ij")
    h = g[1] - g[0]
    nodes = np.c_[X.ravel(), Y.ravel()] + rng.uniform(-0.2 * h, 0.2 * h, (g.size**2, 2))
    pts = rng.uniform(0.0, 1.0, (a.n, 2))

    rows = []
    for basis in a.bases:
        for alpha in a.alphas:
            for der in ([1, 2] if a.second else [1]):
                r = run_case(nodes, pts, basis, alpha, der, a.repeat)
                rows.append(r)
                print(f"{basis:9s} m={r['m']:2d} alpha={alpha:.1f} der={der} K={r['K']:3d} "
                      f"<n_s>={r['mean_support']:5.1f} compile={r['t_compile']:6.2f}s "
                      f"run={r['t_run']:7.3f}s {r['pts_per_s']:10.0f} pts/s "
                      f"PU err={r['pu_err']:.1e} failed={r['n_bad']}", flush=True)

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    dev = jax.devices()[0]
    lines = [
        "# MLS shape-function throughput (`benchmarks/bench_mls.py`)",
        "",
        f"{a.n} random points in the unit square, {len(nodes)} nodes (perturbed "
        f"{a.nodes_per_side}×{a.nodes_per_side} grid), cubic-spline weight (3.29), float64, "
        f"first derivatives via the γ-solve (3.17–3.21). Device: {dev.platform} "
        f"({platform.processor() or platform.machine()}, {os.cpu_count()} cores), "
        f"jax {jax.__version__}; load average during the run {load[0]:.1f} "
        "(the machine is shared: absolute numbers are pessimistic, ratios are meaningful).",
        "",
        "| basis | m | α | derivs | K (slots) | mean supporting nodes | compile [s] | run [s] "
        "| points/s | max abs(ΣΦ−1) over OK points | failed points (SINGULAR_MOMENT) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['basis']} | {r['m']} | {r['alpha']:.1f} | {r['derivatives']} | "
                     f"{r['K']} | {r['mean_support']:.1f} | {r['t_compile']:.2f} | "
                     f"{r['t_run']:.3f} | {r['pts_per_s']:.3g} | {r['pu_err']:.1e} | "
                     f"{r['n_bad']} |")
    lines.append("")
    if a.levels:
        lines += ["## Convergence of the MLS approximation (cubic-spline weight, default α)",
                  "",
                  "u = sin(2x)·cos(3y), nodes on regular grids of the unit square, 500 random "
                  "points in [0.25, 0.75]²; expected orders p + 1 (values) and p (gradients) "
                  "for a complete basis of order p.",
                  "",
                  "| basis | h | max abs error u | max abs error ∇u |", "|---|---|---|---|"]
        orders = []
        for basis in a.bases:
            rows_c, p0, p1 = convergence(basis, a.levels)
            for h_, e0, e1 in rows_c:
                lines.append(f"| {basis} | {h_:.4g} | {e0:.3e} | {e1:.3e} |")
            orders.append(f"{basis}: {p0:.2f} / {p1:.2f}")
            print(f"convergence {basis}: orders {p0:.2f} (u), {p1:.2f} (grad)", flush=True)
        lines += ["", "Fitted log–log orders over the three finest grids (u / ∇u): "
                  + "; ".join(orders) + ".", ""]
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
