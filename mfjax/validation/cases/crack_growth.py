"""Validation ``crack_growth``: quasi-static mixed-mode growth with the MTS criterion
(:func:`mfjax.fracture.loop.grow`) against what the mechanics requires of the path.

(a) Sheared block (seed Abb. 6.8: "the crack turns perpendicular to the resulting normal
    stress"). The seed gives no dimensions or loads, so the block is posed where the
    direction of σ_1 is known exactly: a square W × W whose edges carry the tractions of
    the uniform state σ = [[p, τ], [τ, p]] with p = τ (shear plus equal biaxial tension:
    σ_1 = 2τ along +45°, σ_2 = 0; rigid-body modes removed by two point supports), and a
    horizontal edge crack from the left edge (a = 0.3 W; in the infinite plate
    K_I = K_II: MTS kink −53.1°). Metric ``path_angle_err_deg``: |θ_c| at the final tip,
    the angle between the grown crack's direction and the normal to the maximum
    principal (hoop) stress at its tip (MTS: σ_rθ = 0 on the normal to σ_θθ,max) — the
    crack has turned perpendicular to σ_1 when the next kink vanishes.
    Why not the remote σ_1 normal (−45°): a branch from a crack of length a follows the
    main crack's near-tip field until its length l ≫ a (Cotterell & Rice, Int. J. Fract.
    16 (1980) 155: the first-order path after the kink is governed by K_I, K_II and T of
    the main crack; here T = σ_xx − σ_yy = 0, so the branch keeps its kink direction
    rather than turning to −45°). Measured over l = a = 0.3 m, Δa = 0.05 m, h = 0.05 m
    (2026-12-17): W = 1 m: increments at −45.5, −50.4, −51.4, −53.9, −55.2, −57.9°;
    W = 2 m (same crack): −50.4, −55.5, −56.1, −56.1, −57.4, −58.5° with |K_II/K_I| ≤
    0.011 after the second state and θ_c = 0.48° at the final tip — the path is mode I
    and the same in the larger body, 13° from the remote σ_1 normal, so −45° is not the
    answer at l ≈ a (it is the limit l/a → ∞). The deviation from −45° is reported as
    ``remote_angle_dev_deg`` (no threshold). In the 1 m block the final tip is still
    turning (θ_c per state −45.5, −4.8, −1.1, −2.4, −1.3, −2.7, −4.1°, K_II/K_I rising to
    0.036 as the ligament to the bottom edge shrinks), so the case uses the 2 m block
    (``BLOCK_SIZE``; θ_c −50.4, −5.1, −0.7, 0.07, −1.3, −1.1, 0.48°). The block is the
    shipped scene ``sheared_block`` (what ``mfjax run sheared_block`` grows) with only
    geometry, resolution and constants overridden (:func:`sheared_block_scene`).
    Pure shear alone (p = 0, σ_2 = −τ) was measured too: after the −71° kink (closed form
    −70.5°) the path kept −66…−70° over 0.2 W of growth, with K_II at the new tips at
    ±3 % of K_I.
(b) Inclined edge crack (a 2 h mouth segment normal to the edge, then 0.2 W at 45°) in a strip W × 2W under uniaxial tension σ
    along the strip: the path turns perpendicular to the load and runs in mode I,
    ``KII_over_KI_final`` = |K_II/K_I| of the final state ≤ 0.02.
(c) Path independence of Δa: (b) grown with Δa and Δa/2 over the same length; the largest
    distance between the two paths (each vertex of one to the other polyline), relative
    to W: ``path_dev_over_W`` ≤ 0.01.

Settings: the growth defaults (:class:`GrowthSettings`: window 4 Δa, disc r_out = 2 h)
except the window, which is chosen to cover each whole path (one compile per run, see
``loop.py``), quadratic basis, α = 3, visibility, tip disc of 3 h refined to h/REF_FACTOR;
plane strain, E = 30 GPa, ν = 0.2; K_Ic far below the applied K (the path under
constant load does not depend on K_Ic).
"""
from __future__ import annotations

import time

import jax.numpy as jnp
import numpy as np

from .. import CaseResult, register

E, NU, PLANE = 30.0e9, 0.2, "strain"
SIG = 1.0e6
W = 1.0
H_BASE = W / 20
REF_FACTOR = 2
DA = 0.05 * W
K_IC = 1.0e3  # [Pa√m] ≪ applied K: growth at every increment


def _refinement():
    from ...fracture import TipRefinement

    return TipRefinement(radius=3.0, factor=REF_FACTOR)


def _params():
    from ...efg import ElasticParams

    return ElasticParams(E=E, nu=NU)


def _half_row(y):
    """Shift y to half-way between fine node rows (both faces then keep a node row)."""
    hf = H_BASE / REF_FACTOR
    return (np.floor(y / hf) + 0.5) * hf


BLOCK_SIZE = 2.0  # (a): block edge / W (see the module docstring: W = 1 m keeps turning)
SCENE_BLOCK = "sheared_block"  # the shipped scene (a) runs


def sheared_block_scene(n_inc: int, da: float = DA, h: float = H_BASE, biaxial: float = 1.0,
                        size: float = BLOCK_SIZE):
    """The shipped scene ``sheared_block`` with only the geometry (block edge ``size``·W,
    crack 0.3 W half-way between fine node rows), resolution (h, Δa, increments, the
    refined window covering the path) and constants (E, ν, τ = SIG, p = ``biaxial``·τ,
    K_Ic) overridden."""
    from ...scenes.loader import load_scene

    tau, p0 = SIG, biaxial * SIG
    L = size * W
    yc = _half_row(0.0)
    return load_scene(SCENE_BLOCK, {
        "solid.h": h, "solid.plane": PLANE, "solid.material.E": E, "solid.material.nu": NU,
        "solid.body.lo": [0.0, -0.5 * L], "solid.body.hi": [L, 0.5 * L],
        "solid.supports.0.point": [L, -0.5 * L], "solid.supports.1.point": [L, 0.5 * L],
        # t = σ n on top, bottom, right, left for σ = [[p0, τ], [τ, p0]]
        "solid.loads.0.traction": [tau, p0], "solid.loads.1.traction": [-tau, -p0],
        "solid.loads.2.traction": [p0, tau], "solid.loads.3.traction": [-p0, -tau],
        "solid.cracks.0.points": [[-0.01 * W, yc], [0.3 * W, yc]],
        "solid.refinement.factor": REF_FACTOR,
        "solid.growth.K_Ic": K_IC, "solid.growth.da": da,
        "solid.growth.max_increments": n_inc, "solid.growth.window": n_inc * da})


def sheared_block(n_inc: int, da: float = DA, h: float = H_BASE, biaxial: float = 1.0,
                  size: float = BLOCK_SIZE):
    """(a): grow the edge crack (0.3 W) in the square of edge ``size``·W under shear
    τ = SIG plus equal biaxial tension ``biaxial``·τ on all edges (``biaxial = 0``: pure
    shear): the shipped scene run as ``mfjax run`` runs it (:func:`sheared_block_scene`)."""
    from ...scenes.solid import run_growth, solid_model

    sc = sheared_block_scene(n_inc, da, h, biaxial, size)
    return run_growth(solid_model(sc), sc.solid.growth)


def inclined_edge(n_inc: int, da: float = DA, h: float = H_BASE, beta_deg: float = 45.0):
    """(b): edge crack at beta to the x axis in the strip [0, W] × [−W, W], tension σ in y."""
    from ...efg import PointSupport, Traction, rectangle
    from ...fracture import make_cracks
    from ...fracture.loop import GrowthSettings, grow

    Hs = W
    poly = rectangle((0.0, -Hs), (W, Hs))
    top = Traction(np.array([[W, Hs], [0.0, Hs]]), value=lambda x, p: jnp.array([0.0, SIG]), ds=h)
    bot = Traction(np.array([[0.0, -Hs], [W, -Hs]]), value=lambda x, p: jnp.array([0.0, -SIG]),
                   ds=h)
    sup = [PointSupport((W, Hs), "xy"), PointSupport((W, -Hs), "x")]
    b = np.deg2rad(beta_deg)
    # a horizontal mouth segment of 2 h, then the inclined part: a crack inclined right at
    # the edge leaves an acute material wedge at the mouth whose points see too few nodes
    # (measured: singular moment matrices at 45°, α = 3)
    y0 = _half_row(-0.1 * W)
    m = np.array([-0.01 * W, y0])
    k = np.array([2.0 * h, y0])
    cracks = make_cracks([np.stack([m, k, k + 0.2 * W * np.array([np.cos(b), np.sin(b)])])],
                         tips=[(False, True)])
    st = GrowthSettings(K_Ic=K_IC, da=da, max_increments=n_inc, window=n_inc * da)
    return grow(poly, cracks, h, [top, bot], sup, _params(), st, refinement=_refinement())


def _point_polyline_distance(p, poly):
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p[None] - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return float(np.min(np.linalg.norm(p[None] - (a + t[:, None] * ab), axis=1)))


def path_deviation(p1, p2):
    """Largest distance of the vertices of each path to the other polyline [m]."""
    d = [_point_polyline_distance(p, p2) for p in p1] + \
        [_point_polyline_distance(p, p1) for p in p2]
    return max(d)


def _segment_angles(path, start):
    d = np.diff(path[start:], axis=0)
    return np.rad2deg(np.arctan2(d[:, 1], d[:, 0]))


def _summary(res):
    return dict(n_increments=res.n_increments, stop=res.stop_reason,
                n_nodes=int(res.n_nodes[-1]), n_compiles=res.n_compiles,
                compile_s=res.compile_time_s, setup_s=float(np.sum(res.setup_time_s)),
                increment_s=float(np.median(res.increment_time_s)),
                K_I=(res.K_I[:, 0, 1] / 1e6).tolist(), K_II=(res.K_II[:, 0, 1] / 1e6).tolist(),
                theta_deg=np.rad2deg(res.theta[:, 0, 1]).tolist(),
                path=res.path().tolist())


@register("crack_growth")
def run(quick: bool = False) -> CaseResult:
    n_a = 3 if quick else 6
    n_b = 3 if quick else 6
    t0 = time.perf_counter()
    ra = sheared_block(n_a)
    ta = time.perf_counter() - t0
    ang_a = _segment_angles(ra.path(), 1)
    err_a = abs(float(np.rad2deg(ra.theta[-1, 0, 1])))  # next kink at the final tip
    remote_a = abs(ang_a[-1] - (-45.0))
    t0 = time.perf_counter()
    rb = inclined_edge(n_b)
    tb = time.perf_counter() - t0
    kII_kI = abs(rb.K_II[-1, 0, 1] / rb.K_I[-1, 0, 1])
    t0 = time.perf_counter()
    rc = inclined_edge(2 * n_b, da=0.5 * DA)
    tc = time.perf_counter() - t0
    dev = path_deviation(rb.path()[1:], rc.path()[1:]) / W
    metrics = {"path_angle_err_deg": err_a, "KII_over_KI_final": kII_kI,
               "path_dev_over_W": dev, "remote_angle_dev_deg": remote_a}
    md = ["### Crack growth (MTS, constant load, Δa = %.3g m)" % DA, "",
          f"(a) block {BLOCK_SIZE * W:g} m × {BLOCK_SIZE * W:g} m (the shipped scene "
          f"`{SCENE_BLOCK}`); (b), (c) strip W × 2W.", "",
          f"h = {H_BASE} m, tip disc 3 h at h/{REF_FACTOR}, refined window covering the path "
          "(one compile per run), quadratic basis, α = 3, visibility, r_out = 2 h.", "",
          "(a) sheared block, τ plus biaxial p = τ: direction of each increment [°] (remote σ_1 "
          "normal −45°, reached only for growth ≫ a): " + ", ".join(f"{v:.1f}" for v in ang_a)
          + "; MTS kink θ_c at each state [°] (0 = perpendicular to σ_1 at the tip): "
          + ", ".join(f"{v:.2f}" for v in np.rad2deg(ra.theta[:, 0, 1])), "",
          "(b) inclined edge crack 45°, tension: K_II/K_I per state: "
          + ", ".join(f"{kII / kI:+.3f}" for kI, kII in zip(rb.K_I[:, 0, 1], rb.K_II[:, 0, 1])),
          "", "(c) Δa vs Δa/2: largest path distance / W = %.4f" % dev, "",
          "| run | increments | nodes | compile [s] | set-up [s] | median increment [s] | "
          "total [s] |", "|---|---|---|---|---|---|---|"]
    for name, r, t in (("(a)", ra, ta), ("(b) Δa", rb, tb), ("(c) Δa/2", rc, tc)):
        md.append(f"| {name} | {r.n_increments} | {int(r.n_nodes[-1])} | {r.compile_time_s:.1f} | "
                  f"{np.sum(r.setup_time_s):.1f} | {np.median(r.increment_time_s):.2f} | {t:.1f} |")
    md += ["", "Timings on a shared 2-core machine under load (noisy)."]
    _figure(ra, rb, rc)
    return CaseResult("crack_growth", "crack perpendicular to σ_1 at its tip (MTS kink → 0); "
                      "mode-I path (K_II → 0); Δa-independence",
                      metrics, {"path_angle_err_deg": 2.0, "KII_over_KI_final": 0.02,
                                "path_dev_over_W": 0.01},
                      n_particles=int(max(ra.n_nodes[-1], rb.n_nodes[-1], rc.n_nodes[-1])),
                      extra={"markdown": "\n".join(md),
                             "runs": {"a": _summary(ra), "b": _summary(rb), "c": _summary(rc)}})


def _figure(ra, rb, rc):
    """docs/validation/crack_growth.png: the three paths (best effort: no matplotlib, no plot)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    from pathlib import Path

    fig, ax = plt.subplots(1, 2, figsize=(9, 4.5))
    p = ra.path()
    ax[0].plot(p[:, 0], p[:, 1], "o-", ms=3, label="grown path")
    x0 = p[1]
    ax[0].plot([x0[0], x0[0] + 0.6], [x0[1], x0[1] - 0.6], "k--", lw=0.8,
               label="remote σ_1 normal (−45°)")
    ax[0].set(xlim=(0, BLOCK_SIZE * W), ylim=(-0.5 * BLOCK_SIZE * W, 0.5 * BLOCK_SIZE * W),
              aspect="equal", title="(a) shear + biaxial tension")
    ax[0].legend(fontsize=8)
    for r, lab in ((rb, "Δa"), (rc, "Δa/2")):
        q = r.path()
        ax[1].plot(q[:, 0], q[:, 1], "o-", ms=3, label=lab)
    ax[1].set(xlim=(0, W), ylim=(-0.5 * W, 0.5 * W), aspect="equal",
              title="(b, c) inclined edge crack, tension")
    ax[1].legend(fontsize=8)
    out = Path(__file__).resolve().parents[3] / "docs" / "validation" / "crack_growth.png"
    if out.parent.is_dir():
        fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
