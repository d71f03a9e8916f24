"""Validation ``hydrostatic``: a 10 m deep water tank at rest (seed §4.9.2, Abb. 4.15–4.17).

Set-up: fluid [0, W] × [0, H], H = 10 m, in an open tank of Adami et al. (2012) wall
particles (4 layers, pressure extrapolated from the fluid), Tait EOS with the seed's
c0 = 10 √(2 g H) (4.20), Monaghan artificial viscosity (α = 0.1) to damp the acoustic
transient, cubic spline with support h = 4 dx (smoothing length 2 dx: the lattice moment
Σ V_j x_ji ⊗ ∇W_ij is within 0.1 % of I, so the SPH pressure gradient is unbiased; at
h = 2.6 dx it is 3.6 % short and the settled pressure would be 3.6 % above ρ g d), fixed
dt = 0.25 h_s / c0, drift-kick-drift leapfrog, float64.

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

import math

import jax.numpy as jnp
import numpy as np

from ...kernels import get_kernel
from ...sph import SPHConfig, eos, make_params, make_state, simulate
from ...sph import builders as B
from ...sph import probes
from .. import CaseResult, register

H = 10.0
G = 9.81
RHO0 = 1000.0
DEPTHS = (2.0, 4.0, 6.0, 8.0)


def _run(dx: float, width: float, t_end: float, hydrostatic_init: bool, n_samples: int = 40):
    c0 = 10.0 * math.sqrt(2.0 * G * H)
    h = 4.0 * dx
    kern = get_kernel("cubic_spline", 2)
    hyd = {"surface_y": H, "g": G, "c0": c0, "gamma": 7.0} if hydrostatic_init else None
    fl = B.fluid_block([0.0, 0.0], [width, H], dx, kernel=kern, h=h, hydrostatic=hyd)
    walls, _ = B.tank_walls(width, 1.2 * H, dx, 4, mass=float(np.mean(fl.mass)))
    ps = B.concat(fl, walls)
    n_f = fl.x.shape[0]
    cfg = SPHConfig(dim=2, kernel="cubic_spline", h=h, dx=dx, dtype="float64",
                    viscosity=("monaghan",), wall_pressure="adami",
                    lo=(-5 * dx, -5 * dx), hi=(width + 5 * dx, 1.3 * H))
    dt = 0.25 * cfg.h_smooth / c0
    p = make_params(dtype=jnp.float64, rho0=RHO0, c0=c0, gamma=7.0, alpha=0.1, g=[0.0, -G],
                    dt=dt)
    s = make_state(ps.x, rho=ps.rho, mass=ps.mass, kind=ps.kind, dtype=jnp.float64)
    n_steps = int(round(t_end / dt))
    chunk = max(1, n_steps // n_samples)
    pts = jnp.asarray([[0.5 * width, H - d] for d in DEPTHS])
    fluid = jnp.arange(ps.x.shape[0]) < n_f
    series = []

    def record(st):
        pr = eos.pressure("tait", st.rho, p)
        pp = probes.pressure_probe(pts, st.x, st.mass, st.rho, pr, kern, h, fluid=fluid)
        vol = float(jnp.sum(st.mass[:n_f] / st.rho[:n_f]))
        # the exact equilibrium of the discrete column: g × (fluid mass above the probe) per
        # unit width; it exceeds ρ0 g d by the compressibility of the water above (≈ 0.2 %
        # at 8 m for c0 = 10 √(2gH)), which ρ0 g d ignores
        y = np.asarray(st.x[:n_f, 1])
        m = np.asarray(st.mass[:n_f])
        wgt = np.array([G * m[y > H - d].sum() / width for d in DEPTHS])
        series.append((float(st.t), np.asarray(pp), vol, wgt))

    record(s)
    s, info = simulate(cfg, s, p, chunk * n_samples, chunk=chunk, callback=record)
    return series, n_f, c0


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
    # ``quick`` runs the full case (2 × ~22 s on one core). Cheaper variants all miss the
    # 0.5 % threshold at the shallowest probe (d = 2 m), measured: dx = 0.5 m (h = 2 m =
    # d) 1.1 %; dx = 1/3 m 0.58 %; dx = 0.25 m in a 2.5 m wide tank to t = 3 s 0.64 %
    # (too short to settle); the full case gives 0.38 %.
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
                    f"h = 4 dx (cubic spline), t_end = {t_end} s, {n_f} fluid particles.", ""]
                   + rows + ts)
    return CaseResult(case="hydrostatic",
                      reference="p = ρ0 g d (hydrostatics); seed §4.9.2 Abb. 4.15–4.17",
                      metrics=metrics, thresholds=thresholds, n_particles=n_f,
                      extra={"markdown": md})
