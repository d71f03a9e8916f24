"""Validation cases ``poiseuille`` and ``couette``: start-up plane channel flows against the
series solutions of Morris, Fox & Zhu (1997) (:mod:`mfjax.validation.sph_references.channel_flows`).

Setup: the shipped scenes ``scenes/poiseuille.toml`` / ``scenes/couette.toml`` — Morris et al.'s
parameters L = 1 mm, ν = 1e-6 m²/s, ρ0 = 1000 kg/m³, Poiseuille body force F = 2e-4 m/s²
(u_max = 2.5e-5 m/s), Couette lid speed u0 = 2.5e-5 m/s (Re = 2.5e-2), channel periodic in x
(10 dx long), 3 layers of Adami no-slip wall particles on each side, Morris laminar
viscosity, Tait EOS with c0 = 2.5e-3 m/s (100 u_max), the scenes' Wendland C2 with h = 3.0 dx (the schema default since the
hydrostatic long run, ``docs/validation/hydrostatic_long_run.md``) and the lattice kernel
correction (``SPHConfig.kernel_correction``; without it the Morris operator on the lattice
at h = 2.6 dx is 0.974 ν∇²u and Poiseuille ran 5.4 % fast at any ν and dx), float64.
dx = L/30 (Poiseuille) or L/20 (Couette), quick: L/10; run to t = 1 s (= L²/ν, the transient is then e^{−π²} ≈ 5e-5 of
the steady profile).

Metrics: ``u_err_max`` = max over fluid particles of |u_x,i − u_ref(y_i, t)| / max_y u_ref at
the final time (max error normalised by the maximum velocity; the reference is the series
at the particle's own y and the same t, so no interpolation enters), threshold 0.5 %;
``u_err_l2`` = ‖u − u_ref‖₂/‖u_ref‖₂ over fluid particles at the final time (reported);
``u_err_transient`` = the max-norm error over the earlier frames (Morris et al.'s transient
comparison, reported); ``v_y_max`` = max |u_y|/u_max at the final time (should be ≈ 0).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import CaseResult, register
from ..sph_references import channel_flows as ref

DOCS = Path(__file__).resolve().parents[3] / "docs" / "validation"
T_END = 1.0
TRANSIENT_TIMES = (0.0225, 0.045, 0.1125, 0.225)  # Morris et al. Fig. 3/4 times [s]


def reference(kind: str, y, t):
    if kind == "poiseuille":
        return ref.poiseuille(y, t, ref.F_BODY, ref.NU, ref.L_CH)
    return ref.couette(y, t, ref.U0_COUETTE, ref.NU, ref.L_CH)


def u_scale(kind: str, t):
    """max_y u_ref(y, t) (t > 0)."""
    y = np.linspace(0.0, ref.L_CH, 401)
    return float(np.max(np.abs(reference(kind, y, t))))


def channel_overrides(dx: float, n_layers: int = 3, n_long: int = 10) -> dict:
    """Scene overrides for spacing dx: 3 wall layers of dx each, channel n_long·dx long
    (a periodic axis needs ≥ 3 cut-offs = 9 dx at h = 3.0 dx), domain one spacing beyond the walls."""
    L, ln, w = ref.L_CH, n_long * dx, n_layers * dx
    return {"resolution.dx": dx, "domain.lo": [0.0, -w - dx], "domain.hi": [ln, L + w + dx],
            "geometry.fluid.0.hi": [ln, L],
            "geometry.walls.0.lo": [0.0, -w], "geometry.walls.0.hi": [ln, 0.0],
            "geometry.walls.1.lo": [0.0, L], "geometry.walls.1.hi": [ln, L + w]}


def run_one(kind: str, n_across: int, t_end: float = T_END):
    from ...scenes import build, load_scene
    from ...sph.cache import allocate
    from ...sph.run import init_state, simulate_frames

    dx = ref.L_CH / n_across
    # frames at the transient times (multiples of 0.0225 s) and the end
    interval = 0.0225 if t_end > 0.3 else t_end / 4
    n_frames = int(np.floor(t_end / interval + 1e-9))
    sc = load_scene(kind, channel_overrides(dx) | {"time.t_end": n_frames * interval,
                                                     "output.interval": interval})
    cfg, params, state, ex = build(sc)
    fluid = np.asarray(state.kind) == 0
    spec = allocate(cfg, np.asarray(state.x), kind=state.kind)
    t0 = time.perf_counter()
    state = init_state(cfg, state, params, spec)
    frames = []

    def record(s):
        frames.append((float(s.t), np.asarray(s.x)[fluid].copy(), np.asarray(s.v)[fluid].copy()))

    record(state)
    state, info = simulate_frames(cfg, state, params, ex.frame_times[1:], ex.steps_per_frame, spec=spec,
                           callback=record)
    return {"frames": frames, "dx": dx, "n": int(state.n), "n_fluid": int(fluid.sum()),
            "n_steps": int(state.step), "dt": ex.dt, "wall_s": time.perf_counter() - t0}


def errors(kind: str, t, x, v):
    """(max error / u_scale, relative L2 error, max |v_y| / u_scale) at one frame."""
    y = x[:, 1]
    u_ref = reference(kind, y, t)
    us = u_scale(kind, t)
    e = v[:, 0] - u_ref
    return (float(np.max(np.abs(e)) / us), float(np.linalg.norm(e) / np.linalg.norm(u_ref)),
            float(np.max(np.abs(v[:, 1])) / us))


def _figure(kind, r, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    yy = np.linspace(0, ref.L_CH, 200)
    for t, x, v in r["frames"]:
        if any(abs(t - tt) < 1e-9 for tt in TRANSIENT_TIMES) or t == r["frames"][-1][0]:
            ax.plot(reference(kind, yy, t) * 1e5, yy * 1e3, "k-", lw=0.8)
            ax.plot(v[:, 0] * 1e5, x[:, 1] * 1e3, "o", ms=3, mfc="none", label=f"t = {t:.4g} s")
    ax.set(xlabel="u [1e-5 m/s]", ylabel="y [mm]", title=f"{kind}: SPH (o) vs series (—)")
    ax.legend(fontsize=7)
    from ...io.figures import _save

    _save(fig, path, dpi=110)


#: particles across the channel. Poiseuille needs L/30: the Adami no-slip ghost velocity
#: leaves a residual acceleration of ≈ ½F on the first fluid row for the exact profile
#: (measured), i.e. a wall slip δu/u_max ≈ 4 (dx/L)² — 0.6 % at L/20, below 0.5 % at L/30.
#: Couette (linear profile) has no such residual and is converged at L/20.
N_ACROSS = {"poiseuille": 30, "couette": 20}
N_ACROSS_QUICK = 10


def _case(kind: str, quick: bool) -> CaseResult:
    n_across = N_ACROSS_QUICK if quick else N_ACROSS[kind]
    return evaluate(kind, run_one(kind, n_across), quick)


def evaluate(kind: str, r: dict, quick: bool = False) -> CaseResult:
    """Metrics, table and figure from the output of :func:`run_one`."""
    n_across = int(round(ref.L_CH / r["dx"]))
    t_f, x_f, v_f = r["frames"][-1]
    e_max, e_l2, vy = errors(kind, t_f, x_f, v_f)
    trans = {}
    for t, x, v in r["frames"]:
        for tt in TRANSIENT_TIMES:
            if abs(t - tt) < 1e-9:
                trans[tt] = errors(kind, t, x, v)
    metrics = {"u_err_max": e_max, "u_err_l2": e_l2, "v_y_max": vy,
               "u_err_transient": max((e[0] for e in trans.values()), default=float("nan"))}
    fig = DOCS / (f"{kind}_quick.png" if quick else f"{kind}.png")
    _figure(kind, r, fig)
    md = [f"dx = L/{n_across}, {r['n_fluid']} fluid / {r['n']} particles, {r['n_steps']} steps "
          f"(dt = {r['dt']:.3g} s), run {r['wall_s']:.1f} s. Errors normalised by max u_ref(t).",
          "", "| t [s] | max err / u_max | rel. L2 err | max abs(u_y) / u_max |", "|---|---|---|---|"]
    for tt, e in trans.items():
        md.append(f"| {tt:.4g} | {e[0]:.4f} | {e[1]:.4f} | {e[2]:.2e} |")
    md.append(f"| {t_f:.4g} | {e_max:.4f} | {e_l2:.4f} | {vy:.2e} |")
    md += ["", f"![{kind}](validation/{fig.name})"]
    return CaseResult(case=kind,
                      reference="Morris, Fox & Zhu 1997 series solution (eq. 21/22)",
                      metrics=metrics, thresholds={"u_err_max": 0.005}, n_particles=r["n"],
                      extra={"markdown": "\n".join(md)})


@register("poiseuille")
def run_poiseuille(quick: bool = False) -> CaseResult:
    return _case("poiseuille", quick)


@register("couette")
def run_couette(quick: bool = False) -> CaseResult:
    return _case("couette", quick)
