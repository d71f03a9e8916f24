"""Pre-flight resource check: what a scene will cost, estimated from its fields alone.

:func:`estimate` counts particles (from the body areas and wall lengths at the scene's
spacing), neighbour slots (kernel support area / particle area), memory, the time step and
the number of steps and frames, without allocating any particle array. :func:`check` refuses
with a :class:`~mfjax.errors.ConfigError` naming the field that drives the excess:

- memory above the machine's available memory (``/proc/meminfo`` MemAvailable; on a GPU
  also the device's free memory) or an explicit ``max_memory`` limit;
- more than :data:`MAX_STEPS` steps or :data:`MAX_FRAMES` output frames (soft limits:
  ``force=True`` / ``--force`` lifts them and the available-memory check);
- more than :data:`HARD_MAX_STEPS` steps (the int32 step counter; never lifted), and an
  equation of state whose stiffness B = ρ0 c0²/γ overflows the run's float type;
- with an output folder, a results file larger than the free disk space there.

A solid scene (``[solid]``) is estimated by :func:`estimate_solid` (EFG nodes of the body
and the tip discs, memory per node measured on the cracked plate; the dynamic growth adds
its dense [2N, 2N] matrices, :data:`DYNAMIC_DENSE_COPIES`) and refused the same way
by memory (naming ``solid.h`` or ``solid.refinement.factor``) and disk.

The memory model is calibrated on the dam break (CPU, float32; see docs/scenes.md):
:data:`BASE_BYTES` for the runtime and compilation, per particle
``(16 · slots + 64) · itemsize`` bytes (state, neighbour lists and the [n, slots] pair
temporaries of the rates), per grid cell 24 bytes, and the probes' dense [samples, N]
sums. It is an estimate (within 1-9 % above the peak RSS measured at 16k-218k
particles); ``--force`` exists for the cases it gets wrong.
"""
from __future__ import annotations

import math
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

MAX_STEPS = 1_000_000  # soft: ~1 h at 2k particles on 2 CPU cores (measured ~500 steps/s)
MAX_FRAMES = 100_000  # soft
HARD_MAX_STEPS = 2 ** 31 - 1  # the step counter and lax.scan lengths are int32
BASE_BYTES = 512 * 2 ** 20  # JAX runtime + compilation (measured ~440 MiB, dam break)
SLOT_WORDS, PARTICLE_WORDS = 16, 64  # per neighbour slot / per particle, × itemsize
CELL_BYTES = 24
PROBE_BYTES = 24  # per (sample point, particle) of the dense probe sums (measured 23-25)
FRAME_FIELD_BYTES = {"x": 16, "v": 16, "rho": 8, "p": 8, "kind": 4, "mass": 8}


@dataclass(frozen=True)
class Estimate:
    """What a scene costs (estimates from the fields; ``build`` gives the exact counts).

    n_fluid, n_wall: particles; slots: neighbour slots per particle; cells: grid cells;
    memory: bytes, with ``memory_terms`` {label: (field, bytes)}; c0 [m/s], dt [s];
    dt_limit: which criterion sets dt and ``dt_field`` the field behind it; n_steps,
    c0_field: the field that sets c0; n_frames; disk: bytes of results.h5; largest:
    (field, count) of the body or wall with the most particles.
    """

    n_fluid: int
    n_wall: int
    slots: int
    cells: int
    memory: int
    memory_terms: dict
    c0: float
    dt: float
    dt_limit: str
    dt_field: str
    c0_field: str
    n_steps: int
    n_frames: int
    disk: int
    largest: tuple = ("", 0)  # (body or wall, particles) contributing most particles

    @property
    def n_particles(self) -> int:
        return self.n_fluid + self.n_wall

    def summary(self) -> str:
        """One line for the user: particles, slots, memory, steps, frames."""
        return (f"~{self.n_particles:,} particles ({self.n_fluid:,} fluid), {self.slots} "
                f"neighbour slots, ~{fmt_bytes(self.memory)} memory, {self.n_steps:,} steps "
                f"(dt = {self.dt:.3g} s, {self.dt_limit}), {self.n_frames} frames "
                f"(~{fmt_bytes(self.disk)} results.h5)")


def free_disk(out_dir):
    """(the nearest existing folder of ``out_dir``, its free bytes or None if unknown)."""
    p = Path(out_dir).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return p, shutil.disk_usage(p).free
    except OSError:
        return p, None


def fmt_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.3g} PiB"


_UNITS = {"": 1, "b": 1, "k": 2 ** 10, "m": 2 ** 20, "g": 2 ** 30, "t": 2 ** 40}


def parse_memory(value, field_name: str = "--max-memory") -> int | None:
    """Bytes from ``4G``, ``512MiB``, ``1.5e9`` or a number (None stays None)."""
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
    else:
        m = re.fullmatch(r"\s*([0-9.]+(?:e[+-]?[0-9]+)?)\s*([kmgt]?)(?:i?b)?\s*", str(value),
                         re.IGNORECASE)
        if not m:
            raise ConfigError(field_name, value, "a size such as 4G, 512M, 2GiB or bytes")
        try:
            v = float(m.group(1)) * _UNITS[m.group(2).lower()]
        except ValueError:
            raise ConfigError(field_name, value, "a size such as 4G, 512M, 2GiB or bytes") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(field_name, value, "a positive size such as 4G")
    return int(v)


def available_memory() -> tuple[int | None, str]:
    """(bytes, source) of the memory a run may use: the host's MemAvailable and, when JAX's
    default device reports a limit (GPU), the smaller of it and the device's free memory."""
    host, src = None, ""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                host, src = int(line.split()[1]) * 1024, "available host memory"
    except OSError:
        try:
            host = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
            src = "available host memory"
        except (ValueError, OSError, AttributeError):
            pass
    try:
        import jax

        st = jax.local_devices()[0].memory_stats() or {}
        if "bytes_limit" in st:
            dev = int(st["bytes_limit"]) - int(st.get("bytes_in_use", 0))
            if host is None or dev < host:
                host, src = dev, f"free memory of {jax.local_devices()[0].device_kind}"
    except Exception:  # no device information: the host figure stands
        pass
    return host, src


# ---------------------------------------------------------------------------------------
# Counts from geometry
# ---------------------------------------------------------------------------------------
def _polyline_length(v, closed):
    pts = list(v) + ([v[0]] if closed else [])
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))


def _fluid_count(fl, dx, dy):
    """Particles of one fluid body: exact for rectangles, area / (dx·dy) otherwise."""
    if fl.shape == "rectangle":
        return max(0, round((fl.hi[0] - fl.lo[0]) / dx)) * \
            max(0, math.floor((fl.hi[1] - fl.lo[1]) / dy + 1e-9))
    if fl.shape == "polygon":
        v = fl.vertices
        a = 0.5 * abs(sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(v, v[1:] + v[:1])))
    else:
        a = math.pi * fl.radius ** 2
    return int(math.ceil(a / (dx * dy)))


def _wall_count(w, dx):
    if w.shape == "rectangle":
        return int(math.ceil((w.hi[0] - w.lo[0]) / dx) * math.ceil((w.hi[1] - w.lo[1]) / dx))
    if w.shape == "tank":
        length, corners = 2 * w.height + w.width, 2
    else:
        length = _polyline_length(w.vertices, w.closed)
        corners = len(w.vertices) - (0 if w.closed else 2)
    return int(math.ceil(length / dx)) * w.layers + corners * w.layers ** 2


def _host_geometry_bytes(sc, dx, dy, nw):
    """Peak of the host-side fills (numpy, before JAX): a polygon is filled by testing its
    bounding-box lattice against every edge ([points, edges] temporaries), wall layers by
    distances of every candidate point to every segment."""
    peak = 0.0
    for fl in sc.geometry.fluid:
        if fl.shape == "polygon":
            xs, ys = zip(*fl.vertices)
            pts = ((max(xs) - min(xs)) / dx + 3) * ((max(ys) - min(ys)) / dy + 3)
            peak = max(peak, pts * (32 + 40 * len(fl.vertices)))
        elif fl.shape == "rectangle":
            peak = max(peak, _fluid_count(fl, dx, dy) * 48.0)
    for w, n in zip(sc.geometry.walls, nw):
        m = len(w.vertices) if w.shape == "polyline" else 3
        peak = max(peak, 3.0 * n * (32 + 48 * m))  # candidates ~3x the kept points
    return peak


def fluid_extent(sc):
    """(height H of the fluid [m], bounding box lo, hi) from the bodies' geometry."""
    from .checks import body_bounds

    bb = [body_bounds(fl) for fl in sc.geometry.fluid]
    lo = (min(b[0][0] for b in bb), min(b[0][1] for b in bb))
    hi = (max(b[1][0] for b in bb), max(b[1][1] for b in bb))
    return hi[1] - lo[1], lo, hi


# ---------------------------------------------------------------------------------------
# Sound speed and time step: the one place build() and the estimate share
# ---------------------------------------------------------------------------------------
def velocity_scale(sc, H: float, v_max: float) -> tuple[float, str]:
    """v_est = max(√(2 g H), max |v0|) [m/s] and the field behind it."""
    g = -sc.physics.gravity[1]
    vg = math.sqrt(2 * max(g, 0.0) * H)
    return (vg, "physics.gravity") if vg >= v_max else (v_max, "geometry.fluid")


def sound_speed(sc, v_est: float, v_field: str) -> tuple[float, str]:
    """c0 [m/s] as resolved (seed 4.20 for "auto") and the field that sets it."""
    eos = sc.physics.eos
    if eos.c0 != "auto":
        return float(eos.c0), "physics.eos.c0"
    if v_est <= 0:
        raise ConfigError("physics.eos.c0", "auto",
                          "a number when there is neither gravity nor initial motion")
    return eos.c0_factor * v_est, v_field


def time_step(sc, c0: float, v_est: float, h: float) -> tuple[float, str, str]:
    """(dt [s], criterion, field): ``time.dt`` or the automatic step, the smallest of the
    acoustic CFL limit (4.45), Monaghan's viscous limit (4.42), the laminar limit and the
    force limit λ2 √(h_s / |a|) of the prescribed accelerations (gravity + body, 4.43)."""
    t = sc.time
    if t.dt != "auto":
        return float(t.dt), "time.dt", "time.dt"
    hs = 0.5 * h
    vis = sc.physics.viscosity
    c = 1.05 * c0  # Tait: c grows like (ρ/ρ0)^3; a ~1.6 % compression gives +5 %
    lims = [(t.c_cfl * hs / (c + v_est), "acoustic CFL limit", "c0")]
    if "monaghan" in vis.terms:
        lims.append((t.lambda_visc * hs / (c * (1 + 0.6 * vis.alpha) + 0.6 * vis.beta * v_est),
                     "viscous limit", "c0"))
    if "laminar" in vis.terms and vis.nu > 0:
        lims.append((t.lambda_visc * 0.125 * hs * hs / vis.nu, "laminar limit",
                     "physics.viscosity.nu"))
    b = sc.physics.body
    a = math.hypot(*sc.physics.gravity) + (math.hypot(*b.amplitude) *
                                            max([1.0] + [abs(x) for x in b.table_a])
                                            if b.shape != "none" else 0.0)
    if a > 0:
        lims.append((t.lambda_force * math.sqrt(hs / a), "force limit",
                     "physics.gravity" if b.shape == "none" else "physics.body.amplitude"))
    dt, what, f = min(lims)
    return dt, what, f


def schedule(sc, dt: float) -> tuple[float, int, int, int]:
    """(dt shortened so the output interval is a whole number of steps, steps per frame,
    frames, steps). Steps are counted in floats first so a huge count cannot overflow."""
    t_end = sc.time.t_end
    interval = sc.output.interval if sc.output.interval is not None else t_end / 20
    n_frames = max(1, int(math.floor(t_end / interval + 1e-9)))
    spf_f = math.ceil(interval / dt - 1e-9) if interval / dt < 1e300 else math.inf
    if not math.isfinite(spf_f) or spf_f * n_frames > HARD_MAX_STEPS:
        return dt, HARD_MAX_STEPS + 1, n_frames, HARD_MAX_STEPS + 1
    spf = max(1, int(spf_f))
    return interval / spf, spf, n_frames, n_frames * spf


# ---------------------------------------------------------------------------------------
def estimate(sc) -> Estimate:
    """Resource estimate of a validated scene (no particle arrays are made)."""
    import numpy as np

    from ..sph.builders import row_spacing

    res = sc.resolution
    dx, h = res.dx, sc.h
    dy = row_spacing(dx, res.packing)
    nf = [_fluid_count(fl, dx, dy) for fl in sc.geometry.fluid]
    nw = [_wall_count(w, dx) for w in sc.geometry.walls]
    n = sum(nf) + sum(nw)
    cut = h + sc.time.skin
    slots = int(math.ceil(1.15 * (math.pi * cut * cut / (dx * dy) + 1)))
    cell_cap = int(math.ceil(sc.time.capacity_factor * 3 * cut * cut / (dx * dy)))
    itemsize = 8 if sc.time.dtype == "float64" else 4

    H, flo, fhi = fluid_extent(sc)
    d = sc.domain
    if d.lo is not None:
        ext = (d.hi[0] - d.lo[0], d.hi[1] - d.lo[1])
        cell_field = "domain.hi"
    else:  # as build(): particles' box + 4h, room above the fluid for splashes
        wl, wh = list(flo), list(fhi)
        for w in sc.geometry.walls:
            if w.shape == "tank":
                pts = [(w.origin[0], w.origin[1]), (w.origin[0] + w.width, w.origin[1] + w.height)]
            elif w.shape == "polyline":
                pts = w.vertices
            else:
                pts = [w.lo, w.hi]
            for p in pts:
                wl = [min(wl[0], p[0]), min(wl[1], p[1])]
                wh = [max(wh[0], p[0]), max(wh[1], p[1])]
        wh[1] = max(wh[1], fhi[1] + H)
        ext = (wh[0] - wl[0] + 8 * h + 2 * res.dx * 20, wh[1] - wl[1] + 8 * h + 2 * res.dx * 20)
        cell_field = "resolution.dx"
    cells = float(max(1.0, ext[0] / cut)) * float(max(1.0, ext[1] / cut))

    pr = sc.probes
    samples = len(pr.pressure) + sum(g.n_samples for g in pr.gauge)
    # the dense probe sums scale with N: dx drives them unless the samples are unusual
    probe_field = "resolution.dx"
    if samples > 1000:
        gi = max(range(len(pr.gauge)), key=lambda i: pr.gauge[i].n_samples, default=None)
        probe_field = (f"probes.gauge[{gi}].n_samples" if gi is not None and
                       pr.gauge[gi].n_samples >= len(pr.pressure) else "probes.pressure")
    big = int(np.argmax(nf)) if nf else 0
    terms = {  # label: (the field that scales it, bytes)
        "particle state": ("resolution.dx", n * PARTICLE_WORDS * itemsize),
        # an unusual support (h_over_dx, skin) rather than the particle count
        "neighbour lists": ("resolution.h_over_dx" if slots > 200 else "resolution.dx",
                            n * SLOT_WORDS * slots * itemsize),
        "neighbour candidates": ("time.capacity_factor" if sc.time.capacity_factor > 4
                                 else "resolution.dx", n * cell_cap * 4 * 3),
        "grid cells": (cell_field, cells * CELL_BYTES),
        "probes": (probe_field, samples * n * PROBE_BYTES),
        "host geometry": ("resolution.dx", _host_geometry_bytes(sc, dx, dy, nw)),
    }
    memory = BASE_BYTES + sum(b for _, b in terms.values())

    v_max = 0.0
    for fl in sc.geometry.fluid:
        v = math.hypot(*fl.velocity)
        if fl.initial == "elliptical_drop":
            v += fl.A0 * fl.radius * math.sqrt(2)
        v_max = max(v_max, v)
    v_est, v_field = velocity_scale(sc, H + dx, v_max)
    c0, c0_field = sound_speed(sc, v_est, v_field)
    dt, crit, dt_field = time_step(sc, c0, v_est, h)
    if dt_field == "c0":
        dt_field = c0_field if c0_field != "geometry.fluid" else f"geometry.fluid[{big}].velocity"
    dt0 = dt
    dt, spf, n_frames, n_steps = schedule(sc, dt)
    if spf == 1 and dt < 0.5 * dt0:  # the output interval, not a stability limit, sets dt
        crit, dt_field = "one step per output interval", "output.interval"
    per_frame = sum(FRAME_FIELD_BYTES.get(f, 8) for f in sc.output.fields) * n
    disk = (n_frames + 1) * per_frame + 8 * (n_frames + 1) * (samples + 2)
    counts = [(f"geometry.fluid[{i}]", c) for i, c in enumerate(nf)] + \
        [(f"geometry.walls[{i}]", c) for i, c in enumerate(nw)]
    largest = max(counts, key=lambda kv: kv[1])
    return Estimate(n_fluid=sum(nf), n_wall=sum(nw), slots=slots, cells=int(min(cells, 2 ** 62)),
                    memory=int(min(memory, 2 ** 62)), memory_terms=terms, c0=c0, dt=dt,
                    dt_limit=crit, dt_field=dt_field, c0_field=c0_field, n_steps=n_steps,
                    n_frames=n_frames, disk=int(min(disk, 2 ** 62)), largest=largest)


def _field_value(sc, f: str):
    """The value of a dotted field of the scene (for messages); None when not a plain path."""
    node = sc
    for part in f.replace("]", "").replace("[", ".").split("."):
        if part.isdigit() and isinstance(node, tuple):
            node = node[int(part)]
        elif hasattr(node, part):
            node = getattr(node, part)
        else:
            return None
    return list(node) if isinstance(node, tuple) else node


def _eos_check(sc, est: Estimate) -> None:
    import numpy as np

    eos = sc.physics.eos
    big = float(np.finfo(np.float32 if sc.time.dtype == "float32" else np.float64).max)
    B = eos.rho0 * est.c0 ** 2 / eos.gamma
    # ρ/ρ0 reaches ~1.1 in violent flows: (1.1)^γ·B must stay finite, with head-room
    grow = math.exp(min(eos.gamma * math.log(1.1), 700.0))  # 1.1**γ without OverflowError
    if not (math.isfinite(B) and B * grow < big * 1e-6):
        f = est.c0_field
        raise ConfigError(f, _field_value(sc, f),
                          f"an equation of state whose stiffness B = ρ0 c0²/γ = {B:.3g} Pa "
                          f"is representable in {sc.time.dtype} (c0 ≈ {est.c0:.3g} m/s is "
                          "absurd)")


def require_steps(sc, n_steps: int, dt: float, force: bool, est: Estimate | None = None):
    """Refuse more than :data:`MAX_STEPS` steps (unless ``force``) or :data:`HARD_MAX_STEPS`
    (always), naming the field that makes the run long and the numbers behind it."""
    hard = n_steps > HARD_MAX_STEPS
    if not hard and (n_steps <= MAX_STEPS or force):
        return
    t = sc.time
    est = est or estimate(sc)
    f = est.dt_field
    a = math.hypot(*sc.physics.gravity) + math.hypot(*sc.physics.body.amplitude)
    if f in ("physics.gravity", "physics.body.amplitude") and a < 1e3:
        f = "time.t_end"  # a plausible acceleration: the span is what is long
    val = _field_value(sc, f)
    if val is None:
        f, val = "time.t_end", t.t_end
    n_txt = f"{n_steps:,}" if not hard else f"more than {HARD_MAX_STEPS:,}"
    raise ConfigError(f, val, f"a run of at most {HARD_MAX_STEPS if hard else MAX_STEPS:,} "
                      f"steps: time.t_end = {t.t_end:g} s at dt = {dt:.3g} s ({est.dt_limit}, "
                      f"c0 = {est.c0:.3g} m/s, h = {sc.h:.3g} m from resolution.dx) is "
                      f"{n_txt} steps"
                      + ("" if hard else "; pass --force (force=True) to run it anyway"))


# ---------------------------------------------------------------------------------------
# Solid scenes (EFG bodies)
# ---------------------------------------------------------------------------------------
# Measured peak RSS of a cracked EFG plate (quadratic basis, 6×6 Gauss, tip disc refined to
# h/4, solve + node fields + interaction integral; CPU, float64): see docs/scenes.md
# (1278 / 3699 / 13379 nodes: 1432 / 1705 / 3287 MiB; the estimate: 1450 / 1828 / 3340 MiB)
SOLID_BASE_BYTES = 1250 * 2 ** 20  # runtime + the compiled assembly, solve and SIF programs
SOLID_NODE_BYTES = 160 * 2 ** 10  # per node (shape functions at ~40 Gauss points per node,
#                                   the sparse system and its LU factors)
SOLID_FRAME_BYTES = 96  # per node and frame in results.h5 (x, u: 16 B each, 6 scalars)
# the dynamic growth (solid.growth.load = "dynamic", mfjax.fracture.dynamic) holds dense
# float64 [2N, 2N] matrices: K and M of the crack state, the Cholesky factor of the
# step matrix, and at a solve the matrix being factorised, its factor and G Gᵀ (static
# state) — at most this many at once
DYNAMIC_DENSE_COPIES = 6


@dataclass(frozen=True)
class SolidEstimate:
    """What a solid scene costs: n_nodes (estimated EFG nodes, including the tip discs),
    n_steps (static solves: growth increments + 1), memory [bytes] with ``memory_terms``
    {label: (field, bytes)}, disk [bytes] of results.h5, largest: (field, nodes) of the
    part with the most nodes; n_nodes_peak: with growth the largest stage (memory and disk
    are of it)."""

    n_nodes: int
    n_steps: int
    memory: int
    memory_terms: dict
    disk: int
    largest: tuple = ("", 0)
    n_nodes_peak: int = 0  # growth: the largest stage (a later, uncut window); else n_nodes

    @property
    def n_particles(self) -> int:  # the name the shared messages use
        return self.n_nodes

    @property
    def n_frames(self) -> int:
        return self.n_steps

    def summary(self) -> str:
        more = (f" (up to ~{self.n_nodes_peak:,} in later growth stages)"
                if self.n_nodes_peak > 1.05 * self.n_nodes else "")
        return (f"~{self.n_nodes:,} EFG nodes{more}, ~{fmt_bytes(self.memory)} memory, "
                f"{self.n_steps:,} solve{'s' if self.n_steps != 1 else ''} "
                f"(~{fmt_bytes(self.disk)} results.h5)")


# the estimate's stated accuracy: |estimate − built| ≤ SOLID_NODE_MARGIN × built for the
# node set the run builds first (tests/test_preflight_solid.py: shipped solid scenes, other
# spacings, off-lattice rectangles, a skewed polygon; worst measured 1.1 %)
SOLID_NODE_MARGIN = 0.03
_AXIS_TOL = 1e-9  # an edge with |Δx| or |Δy| below this × its length is axis-aligned


def _edge_gaps(poly, origin, h):
    """Per edge of ``poly``: the width [m] of the strip next to it that holds no lattice
    node of :func:`mfjax.efg.lattice_nodes` (lattice at ``origin`` + (k + ½) h, interior
    nodes closer than h/2 to the boundary dropped). An axis-aligned edge has its exact
    width (first kept row at δ ≥ h/2: δ − h/2, 0 when a row sits at exactly h/2); another
    edge cuts the rows at every offset, h/2 on average."""
    from ..efg.geometry import signed_area

    orient = 1.0 if signed_area(poly) > 0 else -1.0  # CCW: the body lies left of each edge
    a, b = poly, np.roll(poly, -1, axis=0)
    w = np.full(len(poly), 0.5 * h)
    for i, (p, q) in enumerate(zip(a, b)):
        d = q - p
        L = float(np.hypot(*d))
        for ax in (0, 1):  # ax: the coordinate the edge holds fixed
            if L > 0 and abs(d[ax]) <= _AXIS_TOL * L:
                # the body side along ax: left of the direction (−d_y, d_x) × orientation
                side = np.sign(orient * (-d[1] if ax == 0 else d[0]))
                u = (p[ax] - origin[ax]) / h  # the edge in row units (rows at k + ½)
                if side > 0:
                    delta = (math.ceil(u - 1e-9) + 0.5 - u) * h
                else:
                    delta = (u - math.floor(u - 1.0 + 1e-9) - 0.5) * h
                w[i] = max(delta - 0.5 * h, 0.0)
    return w


def _disc_share(poly, centre, radius, n: int = 96):
    """(area [m²] of the disc ∩ the body, [length [m] of each edge inside the disc]) by
    sampling (n × n points over the disc's box, n points per edge): a few % is enough."""
    from ..efg.geometry import points_in_polygon

    c = np.asarray(centre, float)
    t = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    g = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2)
    g = g[np.sum(g * g, 1) <= 1.0] * radius + c
    area = math.pi * radius ** 2 * float(np.mean(points_in_polygon(g, poly))) if len(g) else 0.0
    s = (np.arange(n) + 0.5) / n
    lens = []
    for p, q in zip(poly, np.roll(poly, -1, axis=0)):
        x = p[None] + s[:, None] * (q - p)[None]
        inside = np.linalg.norm(x - c, axis=1) <= radius
        lens.append(float(np.hypot(*(q - p))) * float(np.mean(inside)))
    return area, np.asarray(lens)


def _tip_zones(sc, poly, later: bool = False):
    """[(centre, radius [m])] of the refined discs of the node set the run builds first:
    the tip discs (``solid.refinement.radius`` × h), or with growth the growth loop's
    windows (:class:`mfjax.fracture.loop` ``_Stage``: tip disc + window, kept 2 h from a
    crack mouth). ``later``: a later growth stage, its tip far from the mouth (the window
    not cut back; placed at the initial tip, whose share of the body stands for it)."""
    from .solid_model import crack_tips, refinement_radius

    s = sc.solid
    rho_tip = refinement_radius(sc, poly) * s.h
    zones = []
    for c in s.cracks:
        pts = np.asarray(c.points, float)
        ends = crack_tips(c, poly)
        mouths = [pts[k] for k, tip in zip((0, -1), ends) if not tip]
        for k, tip in zip((0, -1), ends):
            if not tip:
                continue
            rho = rho_tip
            if s.growth.enabled:
                win = 4.0 * s.growth.da if s.growth.window == "auto" else float(s.growth.window)
                rho = rho_tip + win
                rule = s.growth.window_near_boundary  # as fracture.loop._Stage does
                if rule != "none" and int(s.refinement.factor) > 1:
                    from ..fracture.loop import _boundary_distance

                    d_b = _boundary_distance(pts[k], poly)
                    if d_b - rho < 2.0 * s.h * (1.0 - 1e-9):
                        rho = d_b + 2.0 * s.h if rule == "extend" else max(d_b - 2.0 * s.h, 0.0)
                if mouths and not later:
                    rho = min(rho, min(float(np.linalg.norm(m - pts[k])) for m in mouths)
                              - 2.0 * s.h)
            zones.append((pts[k], rho))
    if not s.cracks and s.growth.enabled and s.growth.initiation == "rankine":
        # cracks seeded later at unknown places: two discs of the tip radius inside the body
        zones = [(None, rho_tip)] * 2
    return zones


def _node_count(sc, poly, zones):
    """(body lattice nodes, nodes the refined ``zones`` and split crack faces add): see
    :func:`estimate_solid`."""
    from ..efg.geometry import signed_area

    s = sc.solid
    h = s.h
    lo = poly.min(0)
    area = abs(signed_area(poly))
    lens = np.hypot(*(np.roll(poly, -1, axis=0) - poly).T)
    w = _edge_gaps(poly, lo, h)
    ref = s.refinement
    hf = h / ref.factor
    h_edge = np.full(len(lens), h)  # an edge touched by a disc is divided at h_f throughout
    n_tip_total = 0.0
    face_rows = []  # (zone lattice origin, spacing, centre, radius) of the fine levels
    for centre, rho in zones:
        n_tip = ref.rings * ref.n_theta
        if ref.factor > 1 and rho > hf:
            if centre is None:
                a_in, l_in, wf = min(math.pi * rho * rho, area), np.zeros_like(lens), w
            else:
                a_in, l_in = _disc_share(poly, centre, rho)
                zlo = np.maximum(lo, np.asarray(centre, float) - rho)
                wf = _edge_gaps(poly, zlo, hf)
                face_rows.append((zlo, hf, np.asarray(centre, float), rho))
            n_tip += (a_in - float(l_in @ wf)) / (hf * hf) - (a_in - float(l_in @ w)) / (h * h)
            h_edge = np.where(l_in > 0, hf, h_edge)
        n_tip_total += max(n_tip, 0.0)
    n_edges_h = float(np.sum(np.ceil(lens / h - 1e-9)))
    n_body = (area - float(lens @ w)) / (h * h) + n_edges_h
    n_tip_total += float(np.sum(np.ceil(lens / h_edge - 1e-9))) - n_edges_h
    return n_body, n_tip_total + _split_face_nodes(s.cracks, lo, h, face_rows)


def estimate_solid(sc) -> SolidEstimate:
    """Node count and memory of a solid scene from its fields (no nodes are made), for the
    node set the run builds first (a static solve, or the growth loop's first stage):

    - body lattice: (area − Σ edge length × its empty strip) / h² interior nodes (the strip
      per edge from :func:`_edge_gaps`: exact on axis-aligned edges, where the h/2-offset
      lattice puts a row at exactly h/2 or not, h/2 elsewhere) plus ⌈length / h⌉ nodes per
      edge;
    - each refined disc (:func:`_tip_zones`) of spacing h_f = h / factor: the same count at
      h_f minus the one at h over the disc's share of the body and its boundary
      (:func:`_disc_share`), plus the rings; an edge a disc touches is divided at h_f
      along its whole length (as :func:`mfjax.efg.lattice_nodes` does);
    - crack faces: nodes on an axis-aligned crack that lies on a lattice row are split in
      two (the shipped scenes put cracks half-way between rows: none).

    Overlapping discs are counted twice (an overestimate). Accuracy: within
    :data:`SOLID_NODE_MARGIN` of the built node set (see the test). With growth the later
    stages' windows are no longer cut back at the mouth and may hold more nodes
    (``n_nodes_peak``: the uncut window at the initial tip; memory and disk use it)."""
    from .solid_model import body_polygon

    s = sc.solid
    poly = body_polygon(s.body)
    n_body, n_tips = _node_count(sc, poly, _tip_zones(sc, poly))
    n = n_body + n_tips
    peak = n
    if s.growth.enabled and s.cracks:  # a later stage's window, no longer cut at the mouth
        peak = max(n, sum(_node_count(sc, poly, _tip_zones(sc, poly, later=True))))
    big = max([("solid.h", n_body), ("solid.refinement.factor", n_tips + peak - n)],
              key=lambda kv: kv[1])
    n_steps = (s.growth.max_increments + 1) if s.growth.enabled else 1
    terms = {"EFG nodes": (big[0], peak * SOLID_NODE_BYTES)}
    memory = SOLID_BASE_BYTES + peak * SOLID_NODE_BYTES
    if s.growth.enabled and getattr(s.growth, "load", "pseudo_static") == "dynamic":
        dense = DYNAMIC_DENSE_COPIES * (2.0 * peak) ** 2 * 8.0
        terms["dense matrices (dynamic growth)"] = (big[0], dense)
        memory += dense
    disk = peak * SOLID_FRAME_BYTES * n_steps
    return SolidEstimate(n_nodes=int(round(min(n, 2 ** 62))), n_steps=n_steps,
                         n_nodes_peak=int(round(min(peak, 2 ** 62))),
                         memory=int(min(memory, 2 ** 62)), memory_terms=terms,
                         disk=int(min(disk, 2 ** 62)), largest=(big[0], int(min(big[1], 2 ** 62))))


def _split_face_nodes(cracks, lo, h, fine, n: int = 64) -> float:
    """Nodes added by splitting the lattice nodes that lie on a crack (one more per node):
    an axis-aligned crack segment on a base row (outside the discs) or on a disc's fine
    row (inside it); any other segment meets lattice nodes only by chance."""
    out = 0.0
    s = (np.arange(n) + 0.5) / n
    for c in cracks:
        pts = np.asarray(c.points, float)
        for p, q in zip(pts[:-1], pts[1:]):
            d = q - p
            L = float(np.hypot(*d))
            ax = [a for a in (0, 1) if L > 0 and abs(d[a]) <= _AXIS_TOL * L]
            if not ax:
                continue
            ax = ax[0]
            x = p[None] + s[:, None] * d[None]
            in_disc = np.zeros(n, bool)
            for zlo, hf, centre, rho in fine:
                inz = np.linalg.norm(x - centre, axis=1) <= rho
                in_disc |= inz
                u = (p[ax] - zlo[ax]) / hf - 0.5
                if abs(u - round(u)) < 1e-6:
                    out += L * float(np.mean(inz)) / hf
            u = (p[ax] - lo[ax]) / h - 0.5
            if abs(u - round(u)) < 1e-6:
                out += L * float(np.mean(~in_disc)) / h
    return out


def _check_solid(sc, force, max_memory, out_dir) -> SolidEstimate:
    limit = parse_memory(max_memory, "max_memory (--max-memory)")
    est = estimate_solid(sc)
    avail, src = (None, "") if force and limit is None else available_memory()
    cap, cap_src = (limit, "the max_memory limit") if limit is not None else (avail, src)
    if limit is not None and avail is not None and not force and avail < limit:
        cap, cap_src = avail, src
    if cap is not None and est.memory > cap:
        f = est.largest[0]
        if limit is not None and cap == limit and cap < 1.05 * SOLID_BASE_BYTES:
            raise ConfigError("max_memory (--max-memory)", max_memory,
                              f"at least the runtime's own ~{fmt_bytes(SOLID_BASE_BYTES)} plus "
                              f"the run's; this scene needs ~{fmt_bytes(est.memory)}")
        hint = ""
        share = (cap - SOLID_BASE_BYTES) / max(est.memory - SOLID_BASE_BYTES, 1)
        dense = "dense matrices (dynamic growth)" in est.memory_terms
        if f == "solid.h" and 0 < share < 1:  # nodes ∝ h^-2 (dense matrices ∝ nodes²)
            hint = f"; h >= {sc.solid.h / share ** (0.25 if dense else 0.5):.3g} m would fit"
        parts = ", ".join(f"{k} {fmt_bytes(b)}" for k, (_, b) in est.memory_terms.items())
        raise ConfigError(f, _field_value(sc, f), f"a run that fits in {fmt_bytes(cap)} "
                          f"({cap_src}): estimated {fmt_bytes(est.memory)} for "
                          f"~{est.n_nodes_peak:,} EFG nodes ({est.largest[1]:,} from {f}; "
                          f"{parts}){hint}"
                          + ("; a coarser solid.h or a smaller solid.refinement.factor / "
                             "radius or solid.growth.window" if dense else "")
                          + ("" if limit is not None else "; --force skips this check"))
    if out_dir is not None and not force:
        p, free = free_disk(out_dir)
        if free is not None and est.disk > free:
            raise ConfigError("solid.growth.max_increments", sc.solid.growth.max_increments,
                              f"results that fit on the disk of {p}: ~{fmt_bytes(est.disk)}, "
                              f"{fmt_bytes(free)} free")
    return est


def check(sc, *, force: bool = False, max_memory=None, out_dir=None) -> Estimate:
    """Estimate ``sc`` and refuse what cannot run (see the module docstring). Returns the
    :class:`Estimate` (a :class:`SolidEstimate` for a solid scene)."""
    if getattr(sc, "solid", None) is not None and getattr(sc, "coupling", None) is None:
        return _check_solid(sc, force, max_memory, out_dir)
    limit = parse_memory(max_memory, "max_memory (--max-memory)")
    est = estimate(sc)
    _eos_check(sc, est)
    avail, src = (None, "") if force and limit is None else available_memory()
    cap, cap_src = (limit, "the max_memory limit") if limit is not None else (avail, src)
    if limit is not None and avail is not None and not force and avail < limit:
        cap, cap_src = avail, src
    if cap is not None and est.memory > cap:
        f, _ = max(est.memory_terms.values(), key=lambda fb: fb[1])
        val = _field_value(sc, f)
        if val is None:
            val = f"{len(sc.probes.pressure)} pressure probes, " \
                  f"{sum(g.n_samples for g in sc.probes.gauge)} gauge samples"
        if limit is not None and cap == limit and cap < 1.05 * BASE_BYTES:
            raise ConfigError("max_memory (--max-memory)", max_memory,
                              f"at least the runtime's own ~{fmt_bytes(BASE_BYTES)} plus the "
                              f"run's; this scene needs ~{fmt_bytes(est.memory)}")
        hint = ""
        if f == "resolution.dx":
            # memory ∝ N ∝ dx^-2 beyond the fixed base
            share = (cap - BASE_BYTES) / max(est.memory - BASE_BYTES, 1)
            if 0 < share < 1:
                hint = f"; dx >= {sc.resolution.dx / math.sqrt(share):.3g} m would fit"
            hint = (f"; most particles in {est.largest[0]} ({est.largest[1]:,})" + hint)
        parts = ", ".join(f"{k} {fmt_bytes(b)}" for k, (_, b) in est.memory_terms.items()
                          if b >= 0.01 * est.memory)
        raise ConfigError(f, val, f"a run that fits in {fmt_bytes(cap)} ({cap_src}): estimated "
                          f"{fmt_bytes(est.memory)} for ~{est.n_particles:,} particles × "
                          f"{est.slots} neighbour slots ({parts}){hint}"
                          + ("" if limit is not None else "; --force skips this check"))
    require_steps(sc, est.n_steps, est.dt, force, est)
    if est.n_frames > MAX_FRAMES and not force:
        raise ConfigError("output.interval", sc.output.interval,
                          f"at most {MAX_FRAMES:,} output frames ({est.n_frames:,} requested); "
                          "pass --force (force=True) to write them anyway")
    if out_dir is not None:
        p, free = free_disk(out_dir)
        if free is not None and est.disk > free and not force:
            raise ConfigError("output.interval", sc.output.interval,
                              f"results that fit on the disk of {p}: ~{fmt_bytes(est.disk)} "
                              f"for {est.n_frames} frames of ~{est.n_particles:,} particles, "
                              f"{fmt_bytes(free)} free (fewer frames, fewer output.fields or a "
                              "coarser resolution.dx)")
    return est
