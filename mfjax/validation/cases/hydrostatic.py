"""Validation ``hydrostatic``: a 10 m deep water tank at rest (seed §4.9.2, Abb. 4.15–4.17).

Set-up: the shipped scene ``scenes/hydrostatic.toml`` with its defaults (Wendland C2,
h = 3.0 dx, kernel normalised on the initial lattice, Tait EOS with the seed's
c0 = 10 √(2 g H) (4.20), Monaghan viscosity α = 0.1, Fourtakas δ-SPH, 3 layers of Adami
wall particles, automatic dt, leapfrog), overriding only the geometry (fluid
W × H = 5 m × 10 m, tank 12 m high), the resolution (dx = 0.25 m) and, for run 2, the
initial field, and float64 (see :func:`_run`). Until the lattice correction (``SPHConfig.kernel_correction``) the shipped
defaults settled 3 % over ρ0 g d (Σ V x_ji ⊗ ∇W = 0.974 I on the lattice), and this case
switched to the cubic spline with h = 4 dx to pass.

Two runs, as in the seed:
1. hydrostatic initial density (4.46) — the tank must stay at rest: settled pressure at
   probes at depths d = 2, 4, 6, 8 m within 0.5 % of ρ0 g d and fluid volume V = Σ m/ρ
   constant within 0.1 % over the whole run;
2. uniform initial density ρ0 — the column first collapses (seed Abb. 4.16): the volume
   loss is reported next to its linear-acoustics estimate ΔV/V ≈ ⟨p⟩/(ρ0 c0²) =
   g H / (2 c0²), and the contrast with run 1 must be large (≥ 10×).
Pressure probes: Shepard-normalised fluid interpolation (4.29–4.32) from
:mod:`mfjax.sph.probes`, averaged over the last quarter of the run.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ...sph import eos, simulate
from ...sph import probes
from .. import CaseResult, register

H = 10.0
G = 9.81
RHO0 = 1000.0
DEPTHS = (2.0, 4.0, 6.0, 8.0)


def tank_overrides(depth: float, width: float, dx: float, t_end: float, n_samples: int = 40,
                   hydrostatic_init: bool = True) -> dict:
    """Overrides of the shipped ``hydrostatic`` scene: fluid width × depth in a tank 1.2×
    as high, spacing dx, run to t_end with n_samples frames, no scene probes."""
    return {"resolution.dx": dx, "geometry.fluid.0.hi": [width, depth],
            "geometry.fluid.0.initial": "hydrostatic" if hydrostatic_init else "uniform",
            "geometry.walls.0.width": width, "geometry.walls.0.height": 1.2 * depth,
            "time.t_end": t_end, "output.interval": t_end / n_samples,
            "probes.pressure": [], "probes.gauge": []}


def run_tank(depth: float, width: float, dx: float, t_end: float, hydrostatic_init: bool = True,
             depths=None, n_samples: int = 40, overrides: dict | None = None):
    """Run the shipped scene as a tank ``width`` × ``depth``; returns (series, n_fluid, c0,
    config) with series = [(t, pressure at the probe depths [Pa], fluid volume, column
    weight at the probe depths [Pa])] per frame. Probes at x = width/2, depths ``depths``
    below the nominal surface (default :data:`DEPTHS`)."""
    from ...scenes import build, load_scene

    depths = DEPTHS if depths is None else tuple(depths)
    sc = load_scene("hydrostatic", tank_overrides(depth, width, dx, t_end, n_samples,
                                                  hydrostatic_init) | (overrides or {}))
    cfg, p, s, ex = build(sc)
    kind = np.asarray(s.kind)
    n_f = int((kind == 0).sum())
    fluid = jnp.asarray(kind == 0)
    pts = jnp.asarray([[0.5 * width, depth - d] for d in depths])
    g = float(-np.asarray(p.g)[1])
    series = []

    def record(st):
        pr = eos.pressure(cfg.eos, st.rho, p)
        pp = probes.pressure_probe(pts, st.x.astype(jnp.float64), st.mass.astype(jnp.float64),
                                   st.rho.astype(jnp.float64), pr.astype(jnp.float64),
                                   ex.kernel, ex.h, fluid=fluid)
        m = np.asarray(st.mass, float)[:n_f]
        vol = float(np.sum(m / np.asarray(st.rho, float)[:n_f]))
        # the exact equilibrium of the discrete column: g × (fluid mass above the probe) per
        # unit width; it exceeds ρ0 g d by the compressibility of the water above (≈ 0.2 %
        # at 8 m for c0 = 10 √(2gH)), which ρ0 g d ignores
        y = np.asarray(st.x, float)[:n_f, 1]
        wgt = np.array([g * m[y > depth - d].sum() / width for d in depths])
        series.append((float(st.t), np.asarray(pp), vol, wgt))

    record(s)
    s, info = simulate(cfg, s, p, ex.n_steps, chunk=ex.steps_per_frame, callback=record)
    return series, n_f, ex.c0, cfg


def _run(dx: float, width: float, t_end: float, hydrostatic_init: bool, n_samples: int = 40):
    # float64: the square lattice at rest is unstable (it rearranges after ~10 acoustic
    # periods, the pressure then drops ~2 %); float32 round-off seeds that earlier (measured
    # in this tank: settled error 1.2 % in float32 from t ≈ 3 s, 0.13 % in float64)
    series, n_f, c0, _ = run_tank(H, width, dx, t_end, hydrostatic_init, n_samples=n_samples,
                                  overrides={"time.dtype": "float64"})
    return series, n_f, c0


def _scene_h_over_dx() -> float:
    from ...scenes import load_scene

    return float(load_scene("hydrostatic").resolution.h_over_dx)


def _summarise(series):
    t = np.array([r[0] for r in series])
    P = np.stack([r[1] for r in series])
    V = np.array([r[2] for r in series])
    late = t >= 0.75 * t[-1]
    p_settled = P[late].mean(axis=0)
    ref = RHO0 * G * np.asarray(DEPTHS)
    weight = np.stack([r[3] for r in series])[late].mean(axis=0)
    return t, P, V, p_settled, ref, weight


@register("hydrostatic")
def run(quick: bool = False) -> CaseResult:
    # ``quick`` runs the full case (2 × ~15 s on an idle core; measured with the former
    # cubic-spline set-up, cheaper variants missed the 0.5 % threshold at d = 2 m).
    dx, width, t_end = 0.25, 5.0, 4.0
    hyd, n_f, c0 = _run(dx, width, t_end, True)
    uni, _, _ = _run(dx, width, t_end, False)
    t, P, V, p_set, ref, weight = _summarise(hyd)
    tu, Pu, Vu, pu_set, _, _ = _summarise(uni)
    err = np.abs(p_set - ref) / ref
    dv_h = float(np.max(np.abs(V / V[0] - 1.0)))
    dv_u = float(np.max(np.abs(Vu / Vu[0] - 1.0)))
    est = G * H / (2.0 * c0**2)
    metrics = {
        "max_rel_pressure_error": float(err.max()),
        "max_rel_pressure_error_vs_column_weight": float(np.max(np.abs(p_set - weight) / weight)),
        "max_volume_change_hydrostatic_init": dv_h,
        "max_volume_change_uniform_init": dv_u,
        "collapse_estimate_gH_over_2c0sq": est,
        "collapse_contrast_min": dv_u / max(dv_h, 1e-300),
        "max_rel_pressure_error_uniform_init": float(np.max(np.abs(pu_set - ref) / ref)),
    }
    thresholds = {"max_rel_pressure_error": 5e-3, "max_volume_change_hydrostatic_init": 1e-3,
                  "collapse_contrast_min": 10.0}
    rows = ["| depth [m] | ρ0 g d [Pa] | column weight [Pa] | p settled, hydrostatic init [Pa] "
            "| rel. error vs ρ0 g d | p settled, uniform init [Pa] |",
            "|---|---|---|---|---|---|"]
    for k, d in enumerate(DEPTHS):
        rows.append(f"| {d:g} | {ref[k]:.1f} | {weight[k]:.1f} | {p_set[k]:.1f} | {err[k]:.2e} "
                    f"| {pu_set[k]:.1f} |")
    idx = np.unique(np.linspace(0, len(t) - 1, 9).astype(int))
    ts = ["", "Pressure history at d = 8 m (seed Abb. 4.16/4.17), p / (ρ0 g d):", "",
          "| t [s] | hydrostatic init | uniform init | V/V0 − 1 hydrostatic | V/V0 − 1 uniform |",
          "|---|---|---|---|---|"]
    for i in idx:
        ts.append(f"| {t[i]:.2f} | {P[i, -1] / ref[-1]:.4f} | {Pu[i, -1] / ref[-1]:.4f} | "
                  f"{V[i] / V[0] - 1:.2e} | {Vu[i] / Vu[0] - 1:.2e} |")
    md = "\n".join([f"dx = {dx} m, tank width {width} m, H = {H} m, c0 = {c0:.1f} m/s, "
                    f"the shipped scene's defaults (Wendland C2, h = {_scene_h_over_dx():g} dx, lattice kernel "
                    f"correction), t_end = {t_end} s, {n_f} fluid particles.", ""]
                   + rows + ts)
    return CaseResult(case="hydrostatic",
                      reference="p = ρ0 g d (hydrostatics); seed §4.9.2 Abb. 4.15–4.17",
                      metrics=metrics, thresholds=thresholds, n_particles=n_f,
                      extra={"markdown": md})
