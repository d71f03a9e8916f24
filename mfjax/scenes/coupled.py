"""Coupled scenes (SPH sections + ``[solid]`` + ``[coupling]``, issue 12): checks, build, run.

- :func:`check_coupling` (at load): what a coupled scene may not hold (cracks, loads of its
  own, a pseudo-static a_h — the earthquake is the SPH body record), the wetted face, the
  fixed step, the probe heights.
- :func:`build_coupled`: the SPH part (:func:`mfjax.scenes.build`), the solid's EFG problem
  (lattice nodes, supports; no body force or loads: the cycle supplies them), the wetted
  face (:func:`mfjax.coupling.build_wetted_face`), the hybrid rows (the wall particles
  inside the solid behind the face, ≥ 2 rows) and the face sampler →
  (:class:`mfjax.coupling.staggered.CoupledModel`, CoupledParams, ParticleState, extras).
- :func:`run_coupled`: the run (:func:`mfjax.coupling.staggered.simulate_coupled`) and its
  outputs (``results.h5``, ``metrics.json`` with the DIN 19700 table and the force
  mismatch, figures).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError

COUPLED_FILES = ("face_pressure.png", "dam_stress.png", "face_histories.png")


def check_coupling(sc) -> None:
    """Checks of a coupled scene that involve several sections (after field validation)."""
    from .build import resolve_dt_mode
    from .solid_model import body_polygon, named_edges

    s, c = sc.solid, sc.coupling
    if s.cracks:
        raise ConfigError("solid.cracks", f"{len(s.cracks)} crack(s)", "none in a coupled "
                          "scene (the coupled crack run is not built; use a solid scene)")
    if s.growth.enabled:
        raise ConfigError("solid.growth.enabled", True, "false in a coupled scene")
    if s.loads:
        raise ConfigError("solid.loads", f"{len(s.loads)} load(s)", "none in a coupled scene "
                          "(the fluid loads the wetted face)")
    if s.body_force.a_h != 0:
        raise ConfigError("solid.body_force.a_h", s.body_force.a_h, "0 in a coupled scene (the "
                          "ground motion of dam and tank is physics.body)")
    if s.material.rho <= 0:
        raise ConfigError("solid.material.rho", s.material.rho, "> 0 in a coupled scene (the "
                          "solid's inertia)")
    edges = named_edges(s.body)
    if c.face not in edges:
        raise ConfigError("coupling.face", c.face, f"an edge of the {s.body.shape}: {list(edges)}")
    if resolve_dt_mode(sc.time) != "fixed":
        raise ConfigError("time.dt_mode", sc.time.dt_mode, "'fixed' in a coupled scene (the "
                          "solid's step substeps·dt is then constant: one factorisation)")
    if sc.physics.body.walls_follow:
        raise ConfigError("physics.body.walls_follow", True, "false in a coupled scene (the "
                          "run is in the tank frame: walls at rest, the face moves with the solid)")
    face = np.asarray(edges[c.face], float)
    lo, hi = float(face[:, 1].min()), float(face[:, 1].max())
    for i, hk in enumerate(c.probe_heights):
        if not 0.0 <= hk <= hi - lo:
            raise ConfigError(f"coupling.probe_heights[{i}]", hk, f"0 … {hi - lo:g} m (the "
                              f"height of coupling.face = {c.face!r})")
    if abs(float(np.ptp(face[:, 1]))) <= 0:
        raise ConfigError("coupling.face", c.face, "an edge with a vertical extent")
    del body_polygon


def _face_points(face, heights):
    """Points on the polyline at the given heights above its lowest point (first hit)."""
    y0 = face[:, 1].min()
    out = []
    for hk in heights:
        y = y0 + hk
        for a, b in zip(face[:-1], face[1:]):
            if min(a[1], b[1]) - 1e-12 <= y <= max(a[1], b[1]) + 1e-12 and a[1] != b[1]:
                t = (y - a[1]) / (b[1] - a[1])
                out.append(a + t * (b - a))
                break
    return np.asarray(out, float).reshape(-1, 2)


def _constraints(problem, split, params):
    """G [2N, n_c] (host) of the problem's essential BCs (3.42), by one jitted assembly."""
    import jax

    from ..efg import dynamics as dyn

    return np.asarray(jax.jit(lambda p: dyn.efg_stiffness(problem, split, p)[1])(params))


@dataclass(frozen=True)
class CoupledExtras:
    """Host side of a coupled build: sph (the SPH BuildExtras), solid (SolidModel), nodes
    [N, 2], probe_points [np, 2], probe_heights, n_cycles, cycle_dt [s], frames_every
    (cycles per output frame), scene, mats (the SolidMatrices at the built params)."""

    sph: Any
    solid: Any
    nodes: np.ndarray
    probe_points: np.ndarray
    probe_heights: tuple
    n_cycles: int
    cycle_dt: float
    frames_every: int
    scene: Any
    mats: Any = None


def build_coupled(sc, *, force: bool = False, max_memory=None):
    """Scene -> (CoupledModel, CoupledParams, ParticleState, CoupledExtras)."""
    import jax.numpy as jnp

    from ..coupling.interface import build_wetted_face, make_face_kinematics
    from ..coupling.sampling import make_face_sampler
    from ..coupling.staggered import CoupledModel, CoupledParams, _solid_fn
    from ..efg import build_problem, domain_quadrature, lattice_nodes
    from ..efg import dynamics as dyn
    from ..efg.geometry import distance_to_boundary, points_in_polygon
    from ..efg.mass import efg_mass_structure
    from .build import build
    from .solid import solid_model

    if getattr(sc, "kind", None) != "coupled":
        raise ConfigError("scene", getattr(sc, "name", type(sc).__name__),
                          "a coupled scene (SPH sections, [solid] and [coupling])")
    cfg, sph_params, state, ex = build(sc, force=force, max_memory=max_memory)
    c = sc.coupling
    md = solid_model(sc)
    ns = lattice_nodes(md.polygon, md.h)
    quad = domain_quadrature(md.polygon, md.h, basis=md.basis)
    problem = build_problem(ns, quad, (), md.essential, alpha=md.alpha, basis=md.basis,
                            plane=md.plane, body_force=False)
    split = dyn.saddle_split(problem)
    G = _constraints(problem, split, md.params)
    face_line = np.asarray(md.edges[c.face], float)
    face = build_wetted_face(problem, face_line, md.polygon)
    # hybrid rows: the wall particles inside the solid (behind the wetted face)
    x = np.asarray(state.x, float)
    kind = np.asarray(state.kind)
    inside = points_in_polygon(x, md.polygon) & (kind != 0)
    d = distance_to_boundary(x, md.polygon)
    dface = np.asarray(__import__("mfjax.coupling.sampling", fromlist=["x"]).segment_distance(
        jnp.asarray(x), face_line))
    rows = np.nonzero(inside & (dface <= d + 1e-9))[0]
    dx = sc.resolution.dx
    if rows.size == 0:
        raise ConfigError("geometry.walls", "no wall particle inside the solid",
                          f"wall rows behind coupling.face = {c.face!r} (≥ 2 rows at the fluid "
                          "spacing, seed §5.2: e.g. a tank wall along the face)")
    n_rows = int(np.round(np.ptp(dface[rows]) / dx)) + 1
    if n_rows < 2:
        raise ConfigError("geometry.walls", f"{n_rows} row(s) behind the face",
                          ">= 2 wall rows at the fluid spacing behind coupling.face (seed §5.2)")
    ref = x[rows]
    kin = make_face_kinematics(problem, ref)
    probes = _face_points(face_line, c.probe_heights)
    radius = float(c.sample_radius) * dx
    pts = np.concatenate([face.points, probes], 0)
    sampler = make_face_sampler(pts, radius)
    top = face_line[int(np.argmax(face_line[:, 1]))]
    crest = int(np.argmin(np.sum((np.asarray(problem.nodes) - top) ** 2, 1)))
    model = CoupledModel(cfg=cfg, variant=c.variant, solid_mode=c.solid,
                         substeps=int(c.substeps), problem=problem, split=split,
                         G=np.asarray(G), mass_structure=efg_mass_structure(problem),
                         face=face, driven_rows=rows.astype(np.int32), driven_ref=ref,
                         kinematics=kin, sampler=sampler, sample_points=pts,
                         n_probes=len(probes), sample_radius=radius, face_polyline=face_line,
                         crest_node=crest)
    sp = md.params._replace(a_h=0.0)
    params = CoupledParams(sph_params, sp, float(c.damping_alpha), float(c.damping_beta))
    n_sub = int(c.substeps)
    n_cycles = int(np.ceil(ex.n_steps / n_sub))
    every = max(1, int(round(ex.steps_per_frame / n_sub)))
    extras = CoupledExtras(sph=ex, solid=md, nodes=np.asarray(problem.nodes), probe_points=probes,
                           probe_heights=tuple(c.probe_heights), n_cycles=n_cycles,
                           cycle_dt=n_sub * ex.dt, frames_every=every, scene=sc,
                           mats=_solid_fn(model)(sp))
    return model, params, state, extras
