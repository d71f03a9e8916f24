"""Run a solid scene (``[solid]``): EFG elastostatics of one body, crack-tip parameters and,
optionally, quasi-static crack growth; outputs through the shared writers (:mod:`mfjax.io`).

- :func:`solid_model` (host): the scene's body polygon, named-edge supports and loads as
  :class:`mfjax.efg.Dirichlet` / :class:`~mfjax.efg.PointSupport` /
  :class:`~mfjax.efg.Traction` / :class:`~mfjax.efg.Pressure`, the cracks
  (:func:`mfjax.fracture.make_cracks`), the traced :class:`mfjax.efg.ElasticParams` and the
  tip refinement — plain factory arguments, no scene object below this layer.
- :func:`build_solid`: the EFG problem — :func:`mfjax.fracture.model.cracked_problem` for a
  cracked body (visibility or diffraction hook, tip discs), :func:`mfjax.efg.build_problem`
  on :func:`~mfjax.efg.lattice_nodes` otherwise.
- :func:`run_solid`: static solve (:func:`mfjax.efg.solve_static`), nodal u, σ and principal
  stresses, K_I, K_II at every tip (:func:`mfjax.fracture.tips.evaluate_tips`) — or the
  growth loop (:func:`mfjax.fracture.loop.grow`) — then ``results.h5`` (one frame of node
  fields per increment, the crack path per increment under ``/cracks``, the K history under
  ``/solid``), ``results.xdmf``, ``metrics.json`` and the figures ``stress.png`` (deformed
  body coloured by σ_1), ``crack_path.png`` and ``K_history.png``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .schema import Scene
from .solid_model import (body_polygon, crack_tips, edge_crack_reference, named_edges,
                          refinement_radius)

NODE_FIELDS = ("x", "u", "sigma_xx", "sigma_yy", "sigma_xy", "sigma_1", "sigma_2", "theta_1")


@dataclass(frozen=True)
class SolidModel:
    """Host description of a solid scene's body (everything the EFG/fracture factories
    take). polygon ``[m, 2]`` CCW [m]; edges {name: polyline}; cracks: Cracks or None;
    tips [(first, last)] per crack; tractions / essential: BC objects; params:
    ElasticParams; body_force: bool; refinement: TipRefinement; modifier: distance hook or
    None; r_sif: disc radius [m] or None ("auto" in a growth run: the loop's default)."""

    polygon: np.ndarray
    edges: dict
    cracks: Any
    tips: tuple
    tractions: tuple
    essential: tuple
    params: Any
    body_force: bool
    refinement: Any
    modifier: Any
    r_sif: float | None
    alpha: float | None
    h: float
    basis: str
    plane: str


def _const_vec(v):
    import jax.numpy as jnp

    vec = tuple(float(a) for a in v)
    return lambda x, p: jnp.asarray(vec, dtype=float) + 0.0 * x


def _const_scalar(v):
    return lambda x, p: float(v) + 0.0 * x[0]


def _hydrostatic(level, rho_w, g):
    import jax.numpy as jnp

    return lambda x, p: rho_w * g * jnp.maximum(level - x[1], 0.0)


def _westergaard(level, bottom, rho_w, a):
    """Westergaard's added pressure (seed 6.100, errata: h is the height above the base):
    p = 7/8 ρ_w a √(H (level − y)) below the level, H = level − bottom; the pseudo-static
    load of a rigid dam whose ground accelerates toward the water with a (incompressible
    water, infinite reservoir; Westergaard 1933)."""
    import jax.numpy as jnp

    H = level - bottom
    return lambda x, p: 0.875 * rho_w * a * jnp.sqrt(H * jnp.maximum(level - x[1], 0.0))


def solid_model(sc: Scene) -> SolidModel:
    """The scene's solid section as EFG/fracture objects (host; see module docstring)."""
    from ..efg import Dirichlet, ElasticParams, PointSupport, Pressure, Traction
    from ..fracture import Diffraction, Visibility, make_cracks
    from ..fracture.model import FRACTURE_ALPHA, TipRefinement

    s = sc.solid
    poly = body_polygon(s.body)
    edges = named_edges(s.body)
    h = s.h

    def line(item):
        return edges[item.edge] if item.edge is not None else np.asarray(item.polyline, float)

    essential = []
    for sup in s.supports:
        val = None if not any(sup.value) else _const_vec(sup.value)
        if sup.point is not None:
            essential.append(PointSupport(tuple(sup.point), sup.components, value=val))
        else:
            essential.append(Dirichlet(line(sup), sup.components, value=val, ds=h))
    tractions = []
    for i, ld in enumerate(s.loads):
        if ld.kind == "traction":
            tractions.append(Traction(line(ld), value=_const_vec(ld.traction), ds=h,
                                      name=f"load{i}"))
        elif ld.kind == "pressure":
            tractions.append(Pressure(line(ld), value=_const_scalar(ld.pressure), ds=h,
                                      name=f"load{i}"))
        elif ld.kind == "hydrostatic":
            tractions.append(Pressure(line(ld), value=_hydrostatic(ld.level, ld.fluid_density,
                                                                   ld.g), ds=h, name=f"load{i}"))
        else:
            pl = line(ld)
            bottom = float(np.min(pl[:, 1])) if ld.bottom is None else float(ld.bottom)
            tractions.append(Pressure(pl, value=_westergaard(ld.level, bottom,
                                                             ld.fluid_density, ld.acceleration),
                                      ds=h, name=f"load{i}"))
    tips = tuple(crack_tips(c, poly) for c in s.cracks)
    cracks = None
    if s.cracks:
        longest = max(len(c.points) for c in s.cracks)
        grow = s.growth.max_increments + 1 if s.growth.enabled else 0
        cracks = make_cracks([np.asarray(c.points, float) for c in s.cracks], tips=list(tips),
                             capacity=longest + grow, field="solid.cracks")
    ref = s.refinement
    refinement = TipRefinement(radius=refinement_radius(sc, poly), factor=ref.factor,
                               rings=ref.rings, n_theta=ref.n_theta,
                               ring_factor=ref.ring_factor)
    modifier = None
    if s.cracks or s.growth.enabled:
        modifier = Visibility() if s.modifier == "visibility" else \
            Diffraction(lam=s.diffraction_lambda)
    m, bf = s.material, s.body_force
    params = ElasticParams(E=m.E, nu=m.nu, rho=m.rho, g=bf.g, a_h=bf.a_h)
    r_sif = None if s.r_sif == "auto" and s.growth.enabled else \
        (2.0 * h if s.r_sif == "auto" else float(s.r_sif))
    return SolidModel(polygon=poly, edges=edges, cracks=cracks, tips=tips,
                      tractions=tuple(tractions), essential=tuple(essential), params=params,
                      body_force=bool(m.rho > 0 and (bf.g != 0 or bf.a_h != 0)),
                      refinement=refinement, modifier=modifier, r_sif=r_sif,
                      alpha=FRACTURE_ALPHA[s.basis] if s.alpha == "auto" else float(s.alpha),
                      h=h,
                      basis=s.basis, plane=s.plane)


def build_solid(sc: Scene, *, force: bool = False, max_memory=None, model=None):
    """(problem, nodes [N, 2], model): the pre-flight check, then the EFG problem of the
    scene's body (cracked or not; see module docstring)."""
    from ..efg import build_problem, domain_quadrature, lattice_nodes
    from ..fracture.model import cracked_problem
    from . import preflight

    if not isinstance(sc, Scene) or sc.solid is None:
        raise ConfigError("scene", type(sc).__name__, "a solid Scene (with a [solid] section)")
    preflight.check(sc, force=force, max_memory=max_memory)
    md = solid_model(sc) if model is None else model
    kw = dict(basis=md.basis, plane=md.plane, body_force=md.body_force)
    if md.cracks is not None:
        prob, nodes, _ = cracked_problem(md.polygon, md.cracks, md.h, md.tractions,
                                         md.essential, alpha=md.alpha, modifier=md.modifier,
                                         refinement=md.refinement, **kw)
    else:
        ns = lattice_nodes(md.polygon, md.h)
        quad = domain_quadrature(md.polygon, md.h, basis=md.basis)
        prob = build_problem(ns, quad, md.tractions, md.essential, alpha=md.alpha, **kw)
        nodes = ns.x
    return prob, np.asarray(nodes), md


# ---------------------------------------------------------------------------------------
# Node fields, tips, growth
# ---------------------------------------------------------------------------------------
def node_fields(problem, u, params, aux=None) -> dict:
    """{x, u, σ components, σ_1, σ_2, θ_1} at the problem's nodes (host numpy)."""
    from ..efg import make_evaluator, principal_stresses
    from ..errors import raise_on_failure

    f = make_evaluator(problem, problem.nodes)(u, params, aux=aux)
    st = int(np.bitwise_or.reduce(np.asarray(f.status))) if np.size(f.status) else 0
    raise_on_failure(st, detail="node fields (MLS at the nodes)")
    s1, s2, th = principal_stresses(f.stress)
    sig = np.asarray(f.stress, np.float64)
    return {"x": np.asarray(problem.nodes, np.float64), "u": np.asarray(f.u, np.float64),
            "sigma_xx": sig[:, 0], "sigma_yy": sig[:, 1], "sigma_xy": sig[:, 2],
            "sigma_1": np.asarray(s1, np.float64), "sigma_2": np.asarray(s2, np.float64),
            "theta_1": np.asarray(th, np.float64)}


def crack_polylines(cracks) -> list:
    """Host list of the crack polylines ``[p_c, 2]`` of a :class:`Cracks`."""
    V = np.asarray(cracks.vertices)
    n = np.asarray(cracks.n_vertices)
    return [V[c, :int(n[c])].copy() for c in range(V.shape[0]) if int(n[c]) >= 2]


def tip_table(cracks, K_I, K_II, friction: float = 0.0) -> list:
    """One dict per tip: crack, end, position, K_I, K_II, K_eq, MTS kink angle θ_c, closed
    (K_I < 0: K_eq and θ_c of the growth loop's closed-crack rule, face friction μ)."""
    import jax.numpy as jnp

    from ..fracture import mts, tip_mask, tip_positions

    KI, KII = jnp.asarray(K_I), jnp.asarray(K_II)
    th, keq, closed = (np.asarray(v) for v in mts(KI, KII, True, friction))
    pos = np.asarray(tip_positions(cracks))
    mask = np.asarray(tip_mask(cracks))
    out = []
    for c, e in zip(*np.nonzero(mask)):
        out.append({"crack": int(c), "end": "start" if e == 0 else "end",
                    "x": pos[c, e].tolist(), "K_I": float(np.asarray(KI)[c, e]),
                    "K_II": float(np.asarray(KII)[c, e]), "K_eq": float(keq[c, e]),
                    "theta_deg": float(np.rad2deg(th[c, e])), "closed": bool(closed[c, e])})
    return out


def growth_loop():
    """(GrowthSettings, grow) of :mod:`mfjax.fracture.loop`, or a ConfigError naming
    ``solid.growth.enabled`` when this build has no growth loop."""
    try:
        from ..fracture.loop import GrowthSettings, grow
    except ImportError as e:  # the loop lands with the growth work of issue 14 §3
        raise ConfigError("solid.growth.enabled", True, "false: this build has no growth "
                          f"loop (mfjax.fracture.loop: {e})") from None
    return GrowthSettings, grow


def run_growth(md: SolidModel, growth, callback=None):
    """The growth loop of a solid scene: one call of :func:`mfjax.fracture.loop.grow`
    (contract: ``GrowthSettings(K_Ic, da, max_increments, r_out, initiation, f_t, a0)``,
    ``grow(polygon, cracks, h, tractions, essential, params, settings, *, basis, plane,
    modifier, refinement, callback) -> GrowthResult``)."""
    GrowthSettings, grow = growth_loop()
    settings = GrowthSettings(K_Ic=growth.K_Ic, da=growth.da,
                              max_increments=growth.max_increments, r_out=md.r_sif,
                              initiation=growth.initiation, f_t=growth.f_t, a0=growth.a0,
                              window=None if growth.window == "auto" else float(growth.window),
                              friction=float(growth.friction),
                              kink_fraction=float(growth.kink_fraction),
                              kink_tol_deg=float(growth.kink_tol_deg),
                              boundary_fraction=float(growth.boundary_fraction),
                              window_near_boundary=growth.window_near_boundary)
    return grow(md.polygon, md.cracks, md.h, list(md.tractions), list(md.essential),
                md.params, settings, basis=md.basis, plane=md.plane, modifier=md.modifier,
                refinement=md.refinement, callback=callback, alpha=md.alpha,
                body_force=md.body_force)


def _frame_source(*args, **kw):
    """The (problem, u, cracks) a growth callback hands over, when it does: the first
    argument with ``problem`` and ``u`` attributes (the loop's per-increment state)."""
    for a in list(args) + list(kw.values()):
        if hasattr(a, "problem") and hasattr(a, "u"):
            return a.problem, a.u, getattr(a, "cracks", None)
    return None


# ---------------------------------------------------------------------------------------
@dataclass
class SolidRunResult:
    """Outcome of :func:`run_solid`: ``metrics`` (also metrics.json), ``fields`` (the last
    frame's node fields), ``paths`` {name: Path}, ``problem`` and ``u`` (final), ``growth``
    (the GrowthResult, None for a static run)."""

    metrics: dict
    fields: dict
    problem: Any = None
    u: Any = None
    growth: Any = None
    paths: dict = field(default_factory=dict)


SOLID_FILES = ("stress.png", "crack_path.png", "K_history.png")


def _max_principal(fields: dict) -> dict:
    i = int(np.argmax(fields["sigma_1"]))
    return {"value": float(fields["sigma_1"][i]), "x": fields["x"][i].tolist()}


def run_solid(scene: Scene, out_dir=None, *, progress: bool = True, figures: bool | None = None,
              force: bool = False, max_memory=None, notify=None) -> SolidRunResult:
    """Build, solve (or grow) and write the outputs of a solid scene (module docstring).

    The pre-flight check and the output folder are checked before any work (a refused run
    raises ConfigError and leaves no file). ``notify(line)`` receives the plan line and,
    with ``progress``, one line per growth increment. A runtime failure (singular moment
    matrix, failed factorisation, MLS failure at a ring point) raises SimulationError after
    results.h5 and metrics.json were written with ``status = "failed: ..."``.
    """
    from ..io import ResultsWriter, check_out_dir, start_out_dir
    from ..io.figures import plot_crack_path, plot_k_history, plot_solid
    from ..io.outdir import OUTPUT_FILES, finish_results, run_status
    from . import preflight

    t0 = time.perf_counter()
    if not isinstance(scene, Scene) or scene.solid is None:
        raise ConfigError("scene", type(scene).__name__, "a solid Scene (with a [solid] section)")
    if out_dir is not None and not isinstance(out_dir, (str, Path)):
        raise ConfigError("out_dir", type(out_dir).__name__, "a folder path (str or Path)")
    say = notify if notify is not None else (lambda line: None)
    files = OUTPUT_FILES + SOLID_FILES
    out = check_out_dir(out_dir, files) if out_dir is not None else None
    est = preflight.check(scene, force=force, max_memory=max_memory, out_dir=out)
    s = scene.solid
    if s.growth.enabled:
        growth_loop()  # refused before any work when the build has none
    say(f"{scene.name}: {est.summary()}")
    md = solid_model(scene)
    metrics: dict = {"scene": scene.name, "kind": "solid", "plane": s.plane, "basis": s.basis,
                     "h": s.h, "E": s.material.E, "nu": s.material.nu, "notices": []}
    writer, paths = None, {}
    if out is not None:
        start_out_dir(out, files)
        paths["results.h5"] = out / "results.h5"
        writer = ResultsWriter(paths["results.h5"], scene.source, scene.name, None,
                               NODE_FIELDS, attrs={"kind": "solid", "h": s.h,
                                                   "plane": s.plane, "basis": s.basis})
    frames: list = []  # (increment, fields, crack polylines)

    def add_frame(k, fields, polylines):
        frames.append((k, fields, polylines))
        if writer is not None:
            writer.write_frame(float(k), int(k), fields)
            writer.write_cracks(k, polylines)

    err, res, prob, u, cr_last = None, None, None, None, md.cracks
    try:
        if not s.growth.enabled:
            from ..efg import solve_static
            from ..errors import raise_on_failure

            prob, nodes, _ = build_solid(scene, force=force, max_memory=max_memory, model=md)
            t1 = time.perf_counter()
            metrics.update(n_nodes=int(prob.n_nodes), n_dof=int(prob.n_dof),
                           build_s=t1 - t0)
            sol = solve_static(prob, md.params)
            u = sol.u.block_until_ready()
            raise_on_failure(sol.status, detail="EFG static solve")
            t2 = time.perf_counter()
            fields = node_fields(prob, u, md.params)
            metrics["solve_s"] = t2 - t1
            tips = []
            if md.cracks is not None:
                from ..fracture.tips import evaluate_tips

                sif = evaluate_tips(prob, u, md.params, md.cracks, md.r_sif)
                tips = tip_table(md.cracks, sif.K_I, sif.K_II,
                                  float(scene.solid.growth.friction))
                metrics["sif_s"] = time.perf_counter() - t2
                metrics["r_sif"] = md.r_sif
            polylines = crack_polylines(md.cracks) if md.cracks is not None else []
            add_frame(0, fields, polylines)
            metrics.update(tips=tips, stop_reason="static", n_increments=0,
                           crack_paths=[p.tolist() for p in polylines])
        else:
            n_cb = [0]

            def callback(*args, **kw):
                n_cb[0] += 1
                src = _frame_source(*args, **kw)
                if src is not None:
                    p_, u_, c_ = src
                    add_frame(len(frames), node_fields(p_, u_, md.params, aux=c_),
                              crack_polylines(c_) if c_ is not None else [])
                if progress:
                    say(f"{scene.name}: growth increment {n_cb[0]} done "
                        f"({time.perf_counter() - t0:.1f} s)")

            if s.growth.load == "dynamic":
                raise ConfigError("solid.growth.load", "dynamic", "'pseudo_static' in a "
                                  "solid run (the dynamic growth runs through `mfjax validate "
                                  "dam_crack` / mfjax.scenes.solid.run_dynamic_growth)")
            res = run_growth(md, s.growth, callback)
            prob, u = res.problem, res.u
            cr_last = res.cracks[-1]
            if not frames or frames[-1][0] != len(res.cracks) - 1:
                # the loop handed no state for the last increment: its frame from the result
                add_frame(len(res.cracks) - 1, node_fields(prob, u, md.params, aux=cr_last),
                          crack_polylines(cr_last))
            tips_hist = []
            K_I, K_II = np.asarray(res.K_I), np.asarray(res.K_II)
            for k, ck in enumerate(res.cracks):
                tips_hist.append(tip_table(ck, K_I[k], K_II[k],
                                           float(scene.solid.growth.friction)))
            metrics.update(
                n_nodes=int(np.asarray(res.nodes).shape[0]), tips=tips_hist[-1],
                tips_history=tips_hist, stop_reason=str(res.stop_reason),
                n_increments=len(res.cracks) - 1,
                crack_paths=[p.tolist() for p in crack_polylines(cr_last)],
                increment_time_s=_listify(res.increment_time_s),
                compile_time_s=_listify(res.compile_time_s))
            if writer is not None:
                writer.write_arrays("solid", {"K_I": K_I, "K_II": K_II,
                                              "K_eq": np.asarray(res.K_eq),
                                              "theta": np.asarray(res.theta)},
                                    {"K_I": "Pa m^0.5", "K_II": "Pa m^0.5",
                                     "K_eq": "Pa m^0.5", "theta": "rad"})
            for k, ck in enumerate(res.cracks):
                if writer is not None and not any(f[0] == k for f in frames):
                    writer.write_cracks(k, crack_polylines(ck))
        last = frames[-1][1]
        metrics["max_principal_stress"] = _max_principal(last)
        metrics["max_displacement"] = float(np.max(np.hypot(last["u"][:, 0], last["u"][:, 1])))
        if s.reference == "edge_crack":
            metrics["reference"] = _edge_reference(scene, metrics["tips"])
        if not s.growth.enabled and md.cracks is not None and writer is not None:
            writer.write_arrays("solid", _k_arrays(md.cracks, metrics["tips"]),
                                {"K_I": "Pa m^0.5", "K_II": "Pa m^0.5", "K_eq": "Pa m^0.5",
                                 "theta": "rad"})
    except BaseException as e:  # write what we have (interrupted too), then re-raise
        err = e
    metrics["wall_s"] = time.perf_counter() - t0
    metrics["status"] = run_status(err)
    metrics["n_frames"] = len(frames)
    finish_results(writer, out, paths, metrics, scene.output.xdmf)
    if writer is not None:
        if frames and (scene.output.figures if figures is None else figures):
            k, f, pl = frames[-1]
            paths["stress.png"] = plot_solid(
                f["x"], f["u"], f["sigma_1"], md.polygon, pl, out / "stress.png",
                title=f"{scene.name}: σ_1 on the deformed body" +
                      (f" (increment {k})" if s.growth.enabled else ""))
            if md.cracks is not None or res is not None:
                hist = [crack_polylines(c) for c in res.cracks] if res is not None else [pl]
                paths["crack_path.png"] = plot_crack_path(md.polygon, hist, out / "crack_path.png",
                                                          title=f"{scene.name}: crack path")
            if res is not None:
                paths["K_history.png"] = plot_k_history(
                    np.asarray(res.K_I), np.asarray(res.K_II), np.asarray(res.K_eq),
                    s.growth.K_Ic, out / "K_history.png", title=f"{scene.name}: K history")
    if err is not None:
        raise err
    return SolidRunResult(metrics=metrics, fields=frames[-1][1], problem=prob, u=u,
                          growth=res, paths=paths)


def _listify(v):
    if v is None:
        return None
    a = np.asarray(v, dtype=float)
    return a.tolist()


def _k_arrays(cracks, tips) -> dict:
    """[1, C, 2] K arrays of a static run (the growth history's layout)."""
    C = np.asarray(cracks.vertices).shape[0]
    out = {k: np.zeros((1, C, 2)) for k in ("K_I", "K_II", "K_eq", "theta")}
    for t in tips:
        e = 0 if t["end"] == "start" else 1
        for k in ("K_I", "K_II", "K_eq"):
            out[k][0, t["crack"], e] = t[k]
        out["theta"][0, t["crack"], e] = np.deg2rad(t["theta_deg"])
    return out


def _edge_reference(sc, tips) -> dict:
    """K_I of the single-edge-cracked strip, σ√(πa) F(a/W) (Gross & Srawley 1965; Tada et
    al. 2000: 0.5 % for a/W ≤ 0.6 with a half-length ≥ W), against the computed tip."""
    from ..validation.references.cracks import edge_crack_F

    W, a, sig, _ = edge_crack_reference(sc)
    F = float(edge_crack_F(a / W))
    k_ref = sig * np.sqrt(np.pi * a) * F
    k = tips[0]["K_I"] if tips else float("nan")
    return {"kind": "edge_crack", "source": "Gross & Srawley 1965 / Tada et al. 2000 F(a/W)",
            "a_over_W": a / W, "F": F, "sigma": sig, "K_I_ref": k_ref, "K_I": k,
            "K_I_rel_err": k / k_ref - 1.0}


def dynamic_load(sc: Scene, md: SolidModel | None = None):
    """(static tractions, DynamicLoad, face polyline) of a solid scene with
    ``solid.growth.load = "dynamic"`` (:mod:`mfjax.fracture.dynamic`): the static part is
    every load but the westergaard one (self-weight comes from body_force.g); the dynamic
    part the step ground acceleration body_force.a_h and, on the westergaard load's edge,
    the face pressure of ``growth.face_pressure`` (coupled: the recorded p_d(y, t) of
    ``growth.face_history``; westergaard: that load's profile switched on at t = 0)."""
    from pathlib import Path

    from ..fracture.dynamic import DynamicLoad

    md = solid_model(sc) if md is None else md
    s, g = sc.solid, sc.solid.growth
    static, wl = [], None
    for i, (t, ld) in enumerate(zip(md.tractions, s.loads)):
        if ld.kind == "westergaard":
            if wl is not None:
                raise ConfigError(f"solid.loads[{i}].kind", "westergaard", "one westergaard "
                                  "load with growth.load = 'dynamic' (its edge is the face)")
            wl = (i, ld, t)
        else:
            static.append(t)
    a_h = float(s.body_force.a_h)
    if g.face_pressure == "none" or wl is None:
        if g.face_pressure != "none":
            raise ConfigError("solid.growth.face_pressure", g.face_pressure, "'none' (the "
                              "scene has no westergaard load whose edge the pressure loads)")
        return static, DynamicLoad.step(a_h), None
    i, ld, tr = wl
    face = np.asarray(md.edges[ld.edge] if ld.edge is not None else ld.polyline, float)
    y0, y1 = float(face[:, 1].min()), float(face[:, 1].max())
    # hats every 0.25 m (the coupled run's face points lie 0.12 m apart)
    fy = np.unique(np.round(np.append(np.arange(y0, y1, 0.25), y1), 9))
    if g.face_pressure == "westergaard":
        p = np.array([float(tr.value(np.array([0.0, y]), md.params)) for y in fy])
        return static, DynamicLoad.step(a_h, fy, p), face
    path = Path(g.face_history)
    if not path.is_absolute():
        path = Path(__file__).resolve().parents[2] / path
    if not path.is_file():
        raise ConfigError("solid.growth.face_history", str(g.face_history), "an existing npz "
                          "(t, y, pd; scripts/dam_crack_face_pressure.py writes it)")
    d = np.load(path)
    return static, DynamicLoad.from_records(a_h, d["t"], d["y"], d["pd"], fy), face


def run_dynamic_growth(sc: Scene, md: SolidModel | None = None, callback=None,
                       max_memory=None, force: bool = False):
    """:func:`mfjax.fracture.dynamic.grow_dynamic` of a solid scene with
    ``solid.growth.load = "dynamic"`` (the settings of :func:`run_growth` plus t_end, dt,
    v_max, rho_inf, the Rayleigh damping_alpha, damping_beta). Before anything is built, the memory pre-flight
    (:func:`mfjax.scenes.preflight.check`: the dense [2N, 2N] matrices of the largest
    stage against the available memory or ``max_memory``; ``force`` skips the
    available-memory check) refuses a resolution that cannot fit."""
    from ..fracture.dynamic import grow_dynamic
    from . import preflight

    g = sc.solid.growth
    if g.load != "dynamic":
        raise ConfigError("solid.growth.load", g.load, "'dynamic' (run_dynamic_growth)")
    preflight.check(sc, force=force, max_memory=max_memory)
    md = solid_model(sc) if md is None else md
    GrowthSettings, _ = growth_loop()
    settings = GrowthSettings(K_Ic=g.K_Ic, da=g.da, max_increments=g.max_increments,
                              r_out=md.r_sif, initiation="none",
                              window=None if g.window == "auto" else float(g.window),
                              friction=float(g.friction), kink_fraction=float(g.kink_fraction),
                              kink_tol_deg=float(g.kink_tol_deg),
                              boundary_fraction=float(g.boundary_fraction),
                              window_near_boundary=g.window_near_boundary)
    if md.cracks is None:
        raise ConfigError("solid.cracks", [], "a crack (growth.load = 'dynamic' grows given "
                          "cracks; initiation is not built for it)")
    static, load, face = dynamic_load(sc, md)
    return grow_dynamic(md.polygon, md.cracks, md.h, static, list(md.essential), md.params,
                        settings, load, face, t_end=float(g.t_end), dt=float(g.dt),
                        v_max=float(g.v_max), rho_inf=float(g.rho_inf), basis=md.basis,
                        damping=(float(g.damping_alpha), float(g.damping_beta)),
                        plane=md.plane, modifier=md.modifier, refinement=md.refinement,
                        alpha=md.alpha, callback=callback)
