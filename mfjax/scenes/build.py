"""Turn a validated :class:`~mfjax.scenes.schema.Scene` into the SPH core's objects.

``build(scene) -> (config, params, state, extras)``:
``config`` a static :class:`mfjax.sph.SPHConfig`, ``params`` traced
:class:`mfjax.sph.SPHParams`, ``state`` an initial :class:`mfjax.sph.ParticleState`
(rates not yet evaluated), ``extras`` a :class:`BuildExtras` with the host-side particle set,
boundary lines, probe definitions and the output schedule.

Derived defaults (each documented in docs/scenes.md):
- c0 = "auto": c0_factor · max(√(2 g H), max|v0|), H = fluid height (seed 4.20, c0 ≈ 10√(2gH)).
- dt = "auto": the smallest of the acoustic CFL limit c_cfl·h_s/(1.05 c0 + v_est) (4.45),
  Monaghan's viscous limit λ1·h_s/(1.05 c0 (1 + 0.6 α) + 0.6 β v_est) (4.42) and, with a
  laminar term, λ1·0.125 h_s²/ν, and the force limit λ2·√(h_s/|a|) of gravity plus the
  body acceleration (4.43), where h_s = h/2 and v_est = max(√(2 g H), max|v0|); then
  shortened so that the output interval is a whole number of steps
  (:mod:`mfjax.scenes.preflight`, shared with the pre-flight estimate).
- wall particles carry the hydrostatic field continued from the fluid (Adami walls at rest)
  and masses ρ_w V with the same lattice volume V as the fluid, so the initial summation
  density of the fluid next to a wall is the intended density.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..sph import builders as B
from . import checks, preflight
from .schema import Scene


@dataclass(frozen=True)
class ProbeSpec:
    """Probe definitions (host arrays).

    pressure_names: tuple[str]; pressure_points: [m, 2] [m];
    gauge_names: tuple[str]; gauge_x: [g] [m]; gauge_lines: tuple of (y_lo, y_hi, n_samples);
    surge_front: record max x of the fluid [m].
    """

    pressure_names: tuple
    pressure_points: np.ndarray
    gauge_names: tuple
    gauge_x: np.ndarray
    gauge_lines: tuple
    surge_front: bool

    @property
    def n_signals(self) -> int:
        return len(self.pressure_names) + len(self.gauge_names) + int(self.surge_front)


@dataclass(frozen=True)
class BuildExtras:
    """Everything a run needs besides (config, params, state).

    particles: host :class:`mfjax.sph.builders.ParticleSet` (with p, normals, groups);
    segments: :class:`mfjax.sph.builders.BoundarySegments` of the tank/polyline walls (or None);
    kernel: the :class:`mfjax.kernels.Kernel`; h, dx [m]; c0 [m/s] and dt [s] as resolved;
    n_steps: steps to reach t_end; steps_per_frame: steps between output frames;
    frame_times: [f] output times [s] (0 and every interval up to t_end);
    probes: :class:`ProbeSpec`; scene: the source :class:`Scene`.
    """

    particles: B.ParticleSet
    segments: B.BoundarySegments | None
    kernel: object
    h: float
    dx: float
    c0: float
    dt: float
    n_steps: int
    steps_per_frame: int
    frame_times: np.ndarray
    probes: ProbeSpec
    scene: Scene


def _fluid_set(fl, i, sc: Scene, vol) -> tuple[B.ParticleSet, float]:
    """Particles of one [[geometry.fluid]] body, with pressure (not yet density), and its
    hydrostatic surface height (or -inf)."""
    dx = sc.resolution.dx
    pk = sc.resolution.packing
    g = -sc.physics.gravity[1]
    rho0 = sc.physics.eos.rho0
    where = f"geometry.fluid[{i}]"
    try:
        if fl.shape == "rectangle":
            x = B.fill_rectangle(fl.lo, fl.hi, dx, pk)
        elif fl.shape == "polygon":
            x = B.fill_polygon(fl.vertices, dx, pk)
        elif fl.initial == "elliptical_drop":
            d = B.elliptical_drop(fl.radius, dx, fl.A0, pk, rho0=rho0)
            x = d.x + np.asarray(fl.centre)
        else:
            d = B.elliptical_drop(fl.radius, dx, 0.0, pk, rho0=rho0, initial_pressure=False)
            x = d.x + np.asarray(fl.centre)
    except ConfigError as e:
        raise ConfigError(f"{where}.{e.field}" if e.field != "dx" else "resolution.dx",
                          e.value, e.allowed) from None
    if x.shape[0] == 0:
        raise ConfigError(where, fl.shape, f"a body containing at least one particle at dx = {dx}")
    v = np.broadcast_to(np.asarray(fl.velocity), x.shape).copy()
    p = np.zeros(x.shape[0])
    surface = -math.inf
    if fl.initial == "hydrostatic":
        surface = float(fl.surface_y) if fl.surface_y is not None else \
            float(x[:, 1].max() + 0.5 * B.row_spacing(dx, pk))
        p = B.hydrostatic_pressure(x[:, 1], surface, rho0, g)
    elif fl.initial == "elliptical_drop":
        r = x - np.asarray(fl.centre)
        v = v + np.stack([-fl.A0 * r[:, 0], fl.A0 * r[:, 1]], axis=1)
        p = 0.5 * rho0 * fl.A0 ** 2 * np.maximum(fl.radius ** 2 - np.sum(r * r, axis=1), 0.0)
    ps = B.make_particle_set(x, v=v, rho=rho0, p=p, mass=rho0 * vol, kind=B.FLUID, group=0)
    return ps, surface


def _wall_set(w, i, sc: Scene, vol_c) -> tuple[B.ParticleSet | None, np.ndarray | None]:
    dx = sc.resolution.dx
    rho0 = sc.physics.eos.rho0
    moving = any(abs(c) > 0 for c in w.velocity)
    kind = 2 if moving else B.WALL  # mfjax.sph.MOVING_WALL = 2
    group = i + 1
    where = f"geometry.walls[{i}]"
    poly = None
    try:
        if w.shape == "tank":
            poly = B.open_tank(w.width, w.height, w.origin)
            ps = B.wall_layers(poly, dx, w.layers, fluid_side="left") if w.layers else None
        elif w.shape == "polyline":
            poly = np.asarray(w.vertices)
            side = w.fluid_side or ("inside" if w.closed else None)
            ps = B.wall_layers(poly, dx, w.layers, closed=w.closed, fluid_side=side) \
                if w.layers else None
        else:
            x = B.fill_rectangle(w.lo, w.hi, dx, "cartesian")
            ps = B.make_particle_set(x, rho=rho0, mass=rho0 * vol_c, kind=B.WALL, normal=w.normal)
    except ConfigError as e:
        raise ConfigError(f"{where}.{e.field}" if e.field != "dx" else "resolution.dx",
                          e.value, e.allowed) from None
    if ps is not None:
        ps = ps.with_(kind=np.full(ps.n, kind, np.int32), group=np.full(ps.n, group, np.int32),
                      v=np.broadcast_to(np.asarray(w.velocity), (ps.n, 2)).copy(),
                      mass=np.full(ps.n, rho0 * vol_c))
    segs = None
    if poly is not None:
        side = "left" if w.shape == "tank" else (w.fluid_side or "inside")
        segs = B.boundary_segments(poly, closed=(w.shape == "polyline" and w.closed),
                                   fluid_side=side)
    return ps, segs


def resolve_dt_mode(t) -> str:
    """time.dt_mode "auto": the adaptive step (4.40–4.45 each step, carries impacts) when
    dt = "auto", the fixed step when a dt is given."""
    if t.dt_mode != "auto":
        return t.dt_mode
    return "adaptive" if t.dt == "auto" else "fixed"


def build(scene: Scene, *, force: bool = False, max_memory=None):
    """Scene -> (SPHConfig, SPHParams, ParticleState, BuildExtras). See module docstring.

    The pre-flight check (:func:`mfjax.scenes.preflight.check`) runs first: a scene whose
    estimated memory exceeds the available memory (or ``max_memory``: bytes or "4G"), or
    that needs more than ``preflight.MAX_STEPS`` steps, raises :class:`ConfigError` naming
    the field behind it before anything is allocated; ``force=True`` lifts the soft limits.
    The built particles are then checked (:func:`mfjax.scenes.particle_checks.check`).
    """
    import jax
    import jax.numpy as jnp

    from ..kernels import get_kernel
    from ..sph import SPHConfig, make_params, make_state
    from ..sph import eos as sph_eos

    if not isinstance(scene, Scene):
        raise ConfigError("scene", scene if isinstance(scene, (str, int, float)) else
                          type(scene).__name__, "a Scene from mfjax.scenes.load_scene(...)")
    if scene.kind == "solid":  # a coupled scene builds its SPH part here
        raise ConfigError("scene", scene.name, "an SPH scene (a solid scene is built by "
                          "mfjax.scenes.solid.build_solid)")
    preflight.check(scene, force=force, max_memory=max_memory)
    sc = scene
    res = sc.resolution
    dx, h = res.dx, sc.h
    kernel = get_kernel(res.kernel, 2)
    if res.kernel_correction == "lattice":
        # the kernel is normalised on the lattice (SPHConfig.kernel_correction): the
        # physical masses ρ V, V the area per particle
        vol = B.particle_volume(dx, res.packing)
        vol_c = B.particle_volume(dx, "cartesian")
    else:
        vol = B.lattice_volume(kernel, h, dx, res.packing)
        vol_c = B.lattice_volume(kernel, h, dx, "cartesian")
    ph = sc.physics
    g_abs = -ph.gravity[1]

    fluids, surfaces = [], []
    for i, fl in enumerate(sc.geometry.fluid):
        ps, surf = _fluid_set(fl, i, sc, vol)
        fluids.append(ps)
        surfaces.append(surf)
    fluid = B.concat(*fluids)
    walls, segs = [], []
    for i, w in enumerate(sc.geometry.walls):
        ps, sg = _wall_set(w, i, sc, vol_c)
        if ps is not None:
            walls.append((i, ps))
        if sg is not None:
            segs.append(sg)
    parts = B.concat(fluid, *(ps for _, ps in walls)) if walls else fluid

    # --- derived constants ------------------------------------------------------------
    fy = fluid.x[:, 1]
    H = float(fy.max() - fy.min() + dx)
    v_est, v_field = preflight.velocity_scale(
        sc, H, float(np.max(np.linalg.norm(fluid.v, axis=1))))
    c0, _ = preflight.sound_speed(sc, v_est, v_field)
    t = sc.time
    dt, _, _ = preflight.time_step(sc, c0, v_est, h)
    dt, spf, n_frames, n_steps = preflight.schedule(sc, dt)
    preflight.require_steps(sc, n_steps, dt, force)  # the exact count (the estimate was close)
    frame_times = np.arange(n_frames + 1) * (
        sc.output.interval if sc.output.interval is not None else t.t_end / 20)

    # --- pressures -> densities through the core's EOS (consistent with the solver) ---
    hp = make_params(2, jnp.float64, rho0=ph.eos.rho0, c0=c0, gamma=ph.eos.gamma, p0=ph.eos.p0)
    surf = max(surfaces) if surfaces else -math.inf
    p_all = parts.p.copy()
    is_wall = parts.kind != B.FLUID
    if math.isfinite(surf):
        # walls at rest next to hydrostatic water: the field continued (Adami extrapolation)
        p_all[is_wall] = B.hydrostatic_pressure(parts.x[is_wall, 1], surf, ph.eos.rho0, g_abs)
    rho = np.asarray(jax.jit(sph_eos.density, static_argnums=0)(
        ph.eos.kind, jnp.asarray(p_all + ph.eos.p0), hp))
    vols = np.where(is_wall, vol_c, vol)
    parts = parts.with_(p=p_all + ph.eos.p0, rho=rho, mass=rho * vols)

    # --- domain -------------------------------------------------------------------------
    d = sc.domain
    if d.lo is None:
        pad = 4 * h
        lo = tuple(float(a) for a in parts.x.min(axis=0) - pad)
        hi_ = parts.x.max(axis=0) + pad
        # room above the initial fluid for splashes: up to twice the fluid height
        hi_[1] = max(hi_[1], fy.max() + H)
        hi = tuple(float(a) for a in hi_)
    else:
        lo, hi = d.lo, d.hi
    checks.check_built(sc, fluids, walls, h, lo, hi)

    wall_segments = ()
    if ph.walls.repulsion == "lj_lines":
        wall_segments = tuple((tuple(map(float, a)), tuple(map(float, b)))
                              for sg in segs for a, b in zip(sg.a, sg.b))
    cfg = SPHConfig(dim=2, kernel=res.kernel, kernel_correction=res.kernel_correction,
                    packing=res.packing, h=float(h), dx=float(dx), dtype=t.dtype,
                    density=ph.density, eos=ph.eos.kind, viscosity=tuple(ph.viscosity.terms),
                    xsph=ph.xsph.enabled, delta_sph=ph.delta_sph.kind,
                    wall_pressure=ph.walls.pressure, no_slip=ph.walls.no_slip,
                    wall_no_tension=ph.walls.no_tension,
                    wall_artificial_viscosity=ph.walls.artificial_viscosity,
                    wall_shear=ph.walls.shear, wall_roughness=float(ph.walls.roughness),
                    repulsion=ph.walls.repulsion, wall_segments=wall_segments, lo=lo, hi=hi,
                    periodic=tuple(d.periodic), integrator=t.integrator, dt_mode=resolve_dt_mode(t),
                    c_cfl=t.c_cfl, lambda_visc=t.lambda_visc, lambda_force=t.lambda_force,
                    body_accel=ph.body.shape, walls_follow_body=ph.body.walls_follow,
                    skin=t.skin, capacity_factor=t.capacity_factor)
    lj_D = 2 * g_abs * H if ph.walls.lj_D == "auto" else ph.walls.lj_D
    lj_r0 = ph.walls.lj_r0_over_dx * dx if ph.walls.lj_r0 == "auto" else ph.walls.lj_r0
    params = make_params(2, cfg.jdtype, rho0=ph.eos.rho0, c0=c0, gamma=ph.eos.gamma,
                         p0=ph.eos.p0, alpha=ph.viscosity.alpha, beta=ph.viscosity.beta,
                         a1=ph.viscosity.a1, a2=ph.viscosity.a2, nu=ph.viscosity.nu,
                         eps_xsph=ph.xsph.eps if ph.xsph.enabled else 0.0,
                         delta=ph.delta_sph.delta, g=list(ph.gravity),
                         body_amp=list(ph.body.amplitude), body_freq=ph.body.frequency,
                         body_phase=ph.body.phase, body_table_t=list(ph.body.table_t),
                         body_table_a=list(ph.body.table_a), lj_D=lj_D, lj_r0=lj_r0, dt=dt)
    state = make_state(parts.x, parts.v, parts.rho, parts.mass, parts.kind, dtype=cfg.jdtype)
    state = state._replace(dt=jnp.asarray(dt, cfg.jdtype))

    pr = sc.probes
    probes = ProbeSpec(
        pressure_names=tuple(p.name for p in pr.pressure),
        pressure_points=np.array([p.position for p in pr.pressure], float).reshape(-1, 2),
        gauge_names=tuple(gg.name for gg in pr.gauge),
        gauge_x=np.array([gg.x for gg in pr.gauge], float),
        gauge_lines=tuple((gg.y_lo, gg.y_hi, gg.n_samples) for gg in pr.gauge),
        surge_front=pr.surge_front)
    allsegs = None
    if segs:
        allsegs = B.BoundarySegments(a=np.concatenate([s.a for s in segs]),
                                     b=np.concatenate([s.b for s in segs]),
                                     normal=np.concatenate([s.normal for s in segs]))
    extras = BuildExtras(particles=parts, segments=allsegs, kernel=kernel, h=float(h),
                         dx=float(dx), c0=float(c0), dt=float(dt), n_steps=n_steps,
                         steps_per_frame=spf, frame_times=frame_times, probes=probes, scene=sc)
    return cfg, params, state, extras
