"""Validation case ``elliptical_drop`` (Monaghan 1994; seed 4.52–4.53).

Setup: the shipped scene ``scenes/elliptical_drop.toml`` — circle R = 1 m, v = (−A0 x, A0 y),
A0 = 100 s⁻¹, ρ0 = 1000 kg/m³, c0 = 1400 m/s (Monaghan's values; the seed quotes c0 and
1884 particles), initial pressure ½ρA0²(R² − r²) (the incompressible solution at t = 0),
no gravity, float64; run to t = 0.0076 s. dx = 0.04 m gives 1941 particles (Monaghan:
1884); quick: dx = 0.08.

Numerics, and why: the flow maps the initial lattice by diag(a, b)/R, so by 7.6 ms the
spacing is 0.51 dx along x and 1.95 dx along y. With the plain continuity sum
Σ m_j v_ij·∇W = ρ tr(M ∇v), M = Σ V_j x_ji ⊗ ∇_iW_ij, the stretched lattice gives
M_yy ≈ 0.34, M_xx ≈ 1.13 (Wendland C2, h = 2.6 dx, measured on the affine lattice), i.e. a
spurious compression ρ̇ ≈ ρA(M_xx − M_yy) of an incompressible flow; the pressure rises and
the drop bloats along x (a 8.1 % too large at dx = 0.04, area +7.5 % while ρ stays within
1.2 %). The scene therefore uses density = "continuity_renormalised" (∇W corrected by M⁻¹:
exact ∇·v for linear v), h = 4 dx (the stretched spacing still ≈ 2 per support at the end),
δ-SPH (Antuono et al. 2010, δ = 0.1) against free-surface density noise and no artificial
viscosity (the ODE is inviscid; Monaghan's Π_ij is active on every approaching pair of this
pure-strain flow and resists the contraction of a: 0.65 % vs 0.13 % error at dx = 0.04).

Semi-axis a(t) (along x, contracting) from the particles' second moment: for a uniformly
filled ellipse ⟨x²⟩ = a²/4, so a = 2√⟨x²⟩ (mass-weighted, about the centre of mass). The
lattice representation of the circle has ⟨x²⟩ ≠ R²/4 by O(dx) boundary-cell effects, so
the moment estimate is divided by its value at t = 0 and multiplied by R = 1 (the exact
a(0)): this removes the quadrature bias of the initial lattice, not any dynamics.
Also reported (no threshold): a from the extreme particle, max|x| + dx/2.

Metrics: ``a_err_max`` = max over output times of |a_sph − a_ode|/a_ode (threshold 0.5 %);
``b_err_max`` likewise; ``density_fluctuation`` = max over frames and fluid particles of
|ρ/ρ0 − 1| (threshold 1 %).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import CaseResult, register
from ..sph_references import elliptical_drop as ref

DOCS = Path(__file__).resolve().parents[3] / "docs" / "validation"


def semi_axes(x, mass):
    """(a, b) = 2√⟨x²⟩, 2√⟨y²⟩ about the centre of mass (uniform ellipse moments)."""
    x = np.asarray(x, float)
    w = np.asarray(mass, float) / np.sum(mass)
    c = w @ x
    d = x - c
    return 2.0 * np.sqrt(w @ d[:, 0] ** 2), 2.0 * np.sqrt(w @ d[:, 1] ** 2)


def run_one(dx: float, t_end: float = ref.T_END, n_frames: int = 19):
    from ...scenes import build, load_scene
    from ...sph.cache import allocate
    from ...sph.run import init_state, simulate_frames

    interval = t_end / n_frames
    sc = load_scene("elliptical_drop", {"resolution.dx": dx, "time.t_end": t_end,
                                        "output.interval": interval})
    cfg, params, state, ex = build(sc)
    rho0 = float(params.rho0)
    mass = np.asarray(state.mass)
    spec = allocate(cfg, np.asarray(state.x), kind=state.kind)
    t0 = time.perf_counter()
    state = init_state(cfg, state, params, spec)
    rec = {"t": [], "a_mom": [], "b_mom": [], "a_ext": [], "b_ext": [], "drho": []}

    def record(s):
        x = np.asarray(s.x)
        a, b = semi_axes(x, mass)
        rec["t"].append(float(s.t))
        rec["a_mom"].append(a)
        rec["b_mom"].append(b)
        rec["a_ext"].append(np.max(np.abs(x[:, 0])) + 0.5 * dx)
        rec["b_ext"].append(np.max(np.abs(x[:, 1])) + 0.5 * dx)
        rec["drho"].append(float(np.max(np.abs(np.asarray(s.rho) / rho0 - 1.0))))

    record(state)
    state, info = simulate_frames(cfg, state, params, ex.frame_times[1:], ex.steps_per_frame, spec=spec,
                           callback=record)
    out = {k: np.asarray(v) for k, v in rec.items()}
    out.update(dx=dx, n=int(state.n), n_steps=int(state.step), wall_s=time.perf_counter() - t0,
               x_final=np.asarray(state.x), dt=ex.dt)
    return out


def metrics_of(r):
    sol = ref.solve(r["t"])
    a = r["a_mom"] / r["a_mom"][0] * ref.R0
    b = r["b_mom"] / r["b_mom"][0] * ref.R0
    return {"a_err_max": float(np.max(np.abs(a - sol.a) / sol.a)),
            "b_err_max": float(np.max(np.abs(b - sol.b) / sol.b)),
            "a_ext_err_max": float(np.max(np.abs(r["a_ext"] - sol.a) / sol.a)),
            "density_fluctuation": float(np.max(r["drho"]))}, sol, a, b


def _figure(r, sol, a, b, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    tt = np.linspace(0, r["t"].max(), 200)
    s = ref.solve(tt)
    ax[0].plot(tt * 1e3, s.a, "k-", label="ODE a(t)")
    ax[0].plot(tt * 1e3, s.b, "k--", label="ODE b(t)")
    ax[0].plot(r["t"] * 1e3, a, "o", mfc="none", label="SPH a (moments)")
    ax[0].plot(r["t"] * 1e3, b, "s", mfc="none", label="SPH b (moments)")
    ax[0].set(xlabel="t [ms]", ylabel="semi-axis [m]")
    ax[0].legend(fontsize=8)
    x = r["x_final"]
    ax[1].plot(x[:, 0], x[:, 1], ".", ms=2)
    th = np.linspace(0, 2 * np.pi, 200)
    ax[1].plot(sol.a[-1] * np.cos(th), sol.b[-1] * np.sin(th), "r-", lw=1, label="exact ellipse")
    ax[1].set(aspect="equal", title=f"t = {r['t'][-1] * 1e3:.2f} ms")
    ax[1].legend(fontsize=8)
    from ...io.figures import _save

    _save(fig, path, dpi=110)


DX, DX_QUICK = 0.04, 0.08


@register("elliptical_drop")
def run(quick: bool = False) -> CaseResult:
    return evaluate(run_one(DX_QUICK if quick else DX), quick)


def evaluate(r: dict, quick: bool = False) -> CaseResult:
    """Metrics, table and figure from the output of :func:`run_one`."""
    dx = r["dx"]
    m, sol, a, b = metrics_of(r)
    fig = DOCS / ("elliptical_drop_quick.png" if quick else "elliptical_drop.png")
    _figure(r, sol, a, b, fig)
    md = [f"dx = {dx} m, {r['n']} particles, {r['n_steps']} steps (dt = {r['dt']:.3g} s), "
          f"run {r['wall_s']:.1f} s. a from second moments normalised at t = 0; "
          f"max error of the extreme-particle estimate {m['a_ext_err_max']:.4f}.", "",
          "| t [ms] | a ODE | a SPH | b ODE | b SPH | max abs(ρ/ρ0 − 1) |", "|---|---|---|---|---|---|"]
    for i in range(0, len(r["t"]), max(1, len(r["t"]) // 6)):
        md.append(f"| {r['t'][i] * 1e3:.3f} | {sol.a[i]:.5f} | {a[i]:.5f} | {sol.b[i]:.5f} | "
                  f"{b[i]:.5f} | {r['drho'][i]:.4f} |")
    md += ["", f"![elliptical drop](validation/{fig.name})"]
    return CaseResult(case="elliptical_drop",
                      reference="Monaghan 1994 semi-axis ODE (seed 4.53, corrected), "
                                "scipy DOP853 rtol 1e-12",
                      metrics=m, thresholds={"a_err_max": 0.005, "b_err_max": 0.005,
                                             "density_fluctuation": 0.01},
                      n_particles=r["n"], extra={"markdown": "\n".join(md)})
