"""SPH initial-condition builders (host side, pure numpy).

Everything here runs once, before compilation, and returns plain numpy arrays or a
:class:`ParticleSet` (a frozen bundle of ``[n, dim]`` / ``[n]`` arrays) that the SPH core turns
into its ``ParticleState``. 2-D throughout; SI units.

Lattices (seed §4.9.2)
    ``cartesian``: square lattice, spacing dx, particle volume dx².
    ``hexagonal``: close packing, rows offset by dx/2, row spacing dy = dx·√3/2 (4.48),
    particle volume dx·dy = the hexagon area 3/2·a²·√3 with a = dx/√3.
    Fill points are *cell-centred*: a rectangle [lo, hi] of a Cartesian fill has its
    particles dx/2 inside every edge, so a wall line on the edge sits half a spacing from
    the fluid and the wall layers (at dx/2, 3dx/2, … behind the line) continue the lattice.

Masses
    m_i = ρ_i · V with the geometric V (dx² cartesian): the physical mass of the lattice
    cell, so a column of water weighs ρ g d. The SPH core's default kernel correction
    (:class:`mfjax.sph.SPHConfig` ``kernel_correction = "lattice"``) normalises W and ∇W on
    the same lattice (:func:`lattice_factors`), so the summation density ρ_i = Σ_j m_j W'_ij
    equals ρ_i at every particle whose full support lies on the lattice. With the plain
    kernel (``kernel_correction = "none"``) the masses are ρ_i · V with V = 1 / Σ_j W(|x_i −
    x_j|, h) over the *infinite* lattice (:func:`lattice_volume`) instead, which makes the
    plain summation density exact but the fluid lighter by V ΣW − 1 (1 % for Wendland C2 at
    h = 2.6 dx: a tank settles 1 % under ρ g d).

Walls
    :func:`wall_layers`: ``n_layers`` rows of fixed particles behind a polyline (the side away
    from the fluid), on the fluid's lattice, with miter-filled corners and unit normals
    pointing *out of the wall into the fluid* (the wall's outward normal; Adami et al. 2012
    type walls). :func:`boundary_segments`: the same polyline as segment arrays for the
    virtual boundary line of the seed (4.28), again with normals pointing into the fluid.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np

from ..errors import require

FLUID = 0
WALL = 1
PACKINGS = ("cartesian", "hexagonal")


# ---------------------------------------------------------------------------------------
# Containers
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParticleSet:
    """A host-side set of particles (numpy), to be converted into the SPH core's state.

    x: [n, 2] positions [m]; v: [n, 2] velocities [m/s]; rho: [n] densities [kg/m³];
    p: [n] pressures [Pa]; mass: [n] masses [kg] (per unit depth in 2-D: kg/m);
    kind: [n] int32, :data:`FLUID` or :data:`WALL`; normal: [n, 2] unit wall normals pointing
    into the fluid (zero for fluid particles); group: [n] int32, a user label (e.g. 0 = bottom
    wall, 1 = top wall of a channel) so a scene can move one wall.
    """

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    normal: np.ndarray
    group: np.ndarray

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    @property
    def n_fluid(self) -> int:
        return int(np.sum(self.kind == FLUID))

    def select(self, mask) -> "ParticleSet":
        """The subset where ``mask`` ([n] bool) holds."""
        return ParticleSet(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})

    def with_(self, **kw) -> "ParticleSet":
        return replace(self, **kw)


def make_particle_set(x, *, v=None, rho, p=None, mass, kind=FLUID, normal=None,
                      group=0) -> ParticleSet:
    """Build a :class:`ParticleSet`, broadcasting scalars to ``[n]`` / ``[n, 2]``."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 2)
    n = x.shape[0]

    def vec(a):
        return np.zeros((n, 2)) if a is None else np.broadcast_to(np.asarray(a, float), (n, 2)).copy()

    def sca(a, dtype=np.float64):
        return np.broadcast_to(np.asarray(0.0 if a is None else a, dtype), (n,)).copy()

    return ParticleSet(x=x, v=vec(v), rho=sca(rho), p=sca(p), mass=sca(mass),
                       kind=sca(kind, np.int32), normal=vec(normal), group=sca(group, np.int32))


def concat(*sets: ParticleSet) -> ParticleSet:
    """Concatenate particle sets (fluid first by convention of the caller)."""
    return ParticleSet(**{f.name: np.concatenate([getattr(s, f.name) for s in sets])
                          for f in fields(ParticleSet)})


# ---------------------------------------------------------------------------------------
# Lattices and fills
# ---------------------------------------------------------------------------------------
def _check_dx(dx):
    require(np.isfinite(dx) and dx > 0, "dx", dx, "a finite spacing > 0 [m]")


def _check_packing(packing):
    require(packing in PACKINGS, "packing", packing, f"one of {list(PACKINGS)}")


def row_spacing(dx: float, packing: str = "cartesian") -> float:
    """Vertical row spacing: dx (cartesian) or dx·√3/2 (hexagonal, seed 4.48)."""
    _check_packing(packing)
    return dx if packing == "cartesian" else math.sqrt(dx * dx - (dx / 2) ** 2)


def particle_volume(dx: float, packing: str = "cartesian") -> float:
    """Geometric area per lattice point [m²]: dx² or dx²·√3/2 (hexagon area, seed §4.9.2)."""
    return dx * row_spacing(dx, packing)


def lattice_points(origin: Sequence[float], i: np.ndarray, j: np.ndarray, dx: float,
                   packing: str = "cartesian") -> np.ndarray:
    """Cell-centred lattice point (i, j) anchored at ``origin`` [m] (integer arrays i, j).

    Cartesian: o + ((i + ½)dx, (j + ½)dx). Hexagonal (4.48): o + ((i + ¼ + ½·(j mod 2))dx,
    (j + ½)dy), dy = dx√3/2, so neighbouring rows are offset by dx/2. Returns [len(i), 2].
    """
    o = np.asarray(origin, float)
    i = np.asarray(i).ravel()
    j = np.asarray(j).ravel()
    if packing == "cartesian":
        xi = i + 0.5
    else:
        xi = i + 0.25 + 0.5 * np.mod(j, 2)
    dy = row_spacing(dx, packing)
    return np.stack([o[0] + xi * dx, o[1] + (j + 0.5) * dy], axis=1)


def fill_rectangle(lo: Sequence[float], hi: Sequence[float], dx: float,
                   packing: str = "cartesian") -> np.ndarray:
    """Cell-centred lattice points filling the rectangle [lo, hi].

    Cartesian: x = lo + (i + ½)dx with nx = round(Lx/dx) columns (dx must divide the side
    lengths up to 1e-6 relative, so that walls on the edges continue the lattice).
    Hexagonal (4.48): rows at y = lo_y + (j + ½)dy, dy = dx√3/2, ny = floor(Ly/dy) rows;
    even rows at x = lo_x + (i + ¼)dx, odd rows at lo_x + (i + ¾)dx (offset dx/2 between
    rows, symmetric about the block centre).

    Returns x: [n, 2] [m], row-major from the bottom-left.
    """
    _check_dx(dx)
    _check_packing(packing)
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    require(lo.shape == (2,) and hi.shape == (2,), "lo/hi", (lo.tolist(), hi.tolist()),
            "2-D corners [x, y]")
    L = hi - lo
    require(bool(np.all(L > 0)), "hi - lo", L.tolist(), "positive side lengths")
    nx = int(round(L[0] / dx))
    require(nx >= 1 and abs(nx * dx - L[0]) <= 1e-6 * L[0], "dx", dx,
            f"a divisor of the block width {L[0]:g} m")
    if packing == "cartesian":
        ny = int(round(L[1] / dx))
        require(ny >= 1 and abs(ny * dx - L[1]) <= 1e-6 * L[1], "dx", dx,
                f"a divisor of the block height {L[1]:g} m")
    else:
        ny = int(math.floor(L[1] / row_spacing(dx, packing) + 1e-9))
        require(ny >= 1, "dx", dx, f"a spacing giving at least one row in height {L[1]:g} m")
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    return lattice_points(lo, i, j, dx, packing)


def points_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Even–odd ray-casting test. points [n, 2], vertices [m, 2] (closed implicitly) -> [n] bool."""
    px, py = points[:, 0:1], points[:, 1:2]
    a = np.asarray(vertices, float)
    b = np.roll(a, -1, axis=0)
    ax, ay, bx, by = a[None, :, 0], a[None, :, 1], b[None, :, 0], b[None, :, 1]
    crosses = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = ax + (py - ay) * (bx - ax) / (by - ay)
    return np.sum(crosses & (px < xint), axis=1) % 2 == 1


def _polygon_vertices(vertices, name="vertices", closed=True) -> np.ndarray:
    v = np.asarray(vertices, float)
    require(v.ndim == 2 and v.shape[1] == 2 and v.shape[0] >= (3 if closed else 2), name,
            np.asarray(vertices).tolist(), f"a list of >= {3 if closed else 2} [x, y] vertices")
    require(bool(np.all(np.isfinite(v))), name, v.tolist(), "finite coordinates")
    seg = np.diff(np.vstack([v, v[:1]]) if closed else v, axis=0)
    require(bool(np.all(np.hypot(seg[:, 0], seg[:, 1]) > 0)), name, v.tolist(),
            "no repeated consecutive vertices")
    return v


def fill_polygon(vertices: Sequence[Sequence[float]], dx: float, packing: str = "cartesian",
                 origin: Sequence[float] | None = None, margin: float = 0.0) -> np.ndarray:
    """Lattice points inside a simple polygon.

    The lattice is the cell-centred lattice of :func:`fill_rectangle` anchored at ``origin``
    (default: the polygon's bounding-box corner), so blocks and tanks built with the same
    origin share one lattice. Points closer than ``margin`` [m] to the boundary are dropped
    (the seed removes particles whose support crosses a body boundary, §4.9.2).

    vertices: [m, 2] polygon corners (either orientation). Returns x: [n, 2] [m].
    """
    v = _polygon_vertices(vertices)
    _check_dx(dx)
    _check_packing(packing)
    lo, hi = v.min(axis=0), v.max(axis=0)
    o = lo if origin is None else np.asarray(origin, float)
    dy = row_spacing(dx, packing)
    i0 = math.floor((lo[0] - o[0]) / dx) - 1
    j0 = math.floor((lo[1] - o[1]) / dy) - 1
    i1 = math.ceil((hi[0] - o[0]) / dx) + 1
    j1 = math.ceil((hi[1] - o[1]) / dy) + 1
    i, j = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="xy")
    pts = lattice_points(o, i, j, dx, packing)
    inside = points_in_polygon(pts, v)
    if margin > 0:
        inside &= _distance_to_polyline(pts, v, closed=True) >= margin
    return pts[inside]


def lattice_volume(kernel, h: float, dx: float, packing: str = "cartesian") -> float:
    """Particle volume V = 1 / Σ_j W(|x_j|, h) over the infinite lattice (self included) [m²].

    kernel: an :class:`mfjax.kernels.Kernel` (dim 2); h: support radius [m] (seed 4.5).
    Using V instead of dx² makes the interior summation density Σ_j ρ0 V W_ij equal ρ0.
    """
    _check_dx(dx)
    require(np.isfinite(h) and h > 0, "h", h, "a support radius > 0 [m]")
    dy = row_spacing(dx, packing)
    k = int(math.ceil(h / min(dx, dy))) + 2
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="xy")
    off = 0.5 * (j % 2) if packing == "hexagonal" else 0.0
    x = (i + off) * dx
    y = j * dy
    r = np.hypot(x, y).ravel()
    return 1.0 / float(np.sum(_kernel_values(kernel, r, h)))


def _kernel_values(kernel, r, h) -> np.ndarray:
    """W(r, h) as float64 numpy; one jit-compiled call instead of a chain of eager ops."""
    import jax
    import jax.numpy as jnp

    return np.asarray(jax.jit(kernel.w)(jnp.asarray(r, jnp.float64), jnp.asarray(h, jnp.float64)))


@functools.lru_cache(maxsize=64)
def _lattice_factors(kernel_name: str, dim: int, h_over_dx: float, packing: str):
    import jax
    import jax.numpy as jnp

    from ..kernels import get_kernel

    kern = get_kernel(kernel_name, dim)
    h = float(h_over_dx)  # dimensionless: dx = 1
    k = int(math.ceil(h)) + 2
    axes = np.meshgrid(*([np.arange(-k, k + 1)] * dim), indexing="ij")
    pts = np.stack([a.ravel() for a in axes], axis=1).astype(float)
    vol = 1.0
    if packing == "hexagonal":
        pts[:, 0] += 0.5 * (pts[:, 1] % 2)
        pts[:, 1] *= row_spacing(1.0, "hexagonal")
        vol = particle_volume(1.0, "hexagonal")
    r = np.sqrt(np.sum(pts * pts, axis=1))
    w = np.asarray(jax.jit(kern.w)(jnp.asarray(r, jnp.float64), jnp.asarray(h, jnp.float64)))
    f = np.asarray(jax.jit(kern.f_ij)(jnp.asarray(r, jnp.float64), jnp.asarray(h, jnp.float64)))
    # i at the origin, j at pts: x_ji = pts, ∇_iW_ij = F x_ij = −F pts; tr M = −V Σ F r²
    m = -vol * float(np.sum(f * r * r)) / dim
    return 1.0 / (vol * float(np.sum(w))), 1.0 / m


def lattice_factors(kernel: str, dim: int, h: float, dx: float,
                    packing: str = "cartesian") -> tuple[float, float]:
    """Discrete normalisation of a kernel on the initial lattice: (w_scale, grad_scale).

    With the geometric particle volume V (:func:`particle_volume`, dx^dim for cartesian
    packing, dx²√3/2 hexagonal), summed over the infinite lattice of spacing dx:
    w_scale = 1/(V Σ_j W_ij), so that Σ_j V W'_ij = 1 (the summation density of the lattice
    is ρ exactly, with the physical masses ρ V); grad_scale = 1/m with m = tr(M)/dim,
    M = Σ_j V x_ji ⊗ ∇_iW_ij. By the lattice symmetry M = m I, so 1/m is Bonet & Lok's (1999)
    correction matrix L = M⁻¹ of the reference configuration; with it the SPH pressure
    gradient, the Morris viscous operator and ∇·v are exact on that lattice. Both depend on
    h/dx only: Wendland C2 at h = 2.6 dx, cartesian: V ΣW = 1.0105, m = 0.9739; cubic
    spline at h = 4 dx: 1.0000, 0.9991.

    kernel: a name of :data:`mfjax.kernels.SPH_KERNELS`; h: support radius [m]; dx [m];
    packing: cartesian (any dim) or hexagonal (2-D)."""
    _check_dx(dx)
    require(np.isfinite(h) and h > dx, "h", h, f"a support radius > dx = {dx} [m]")
    _check_packing(packing)
    if packing == "hexagonal":
        require(dim == 2, "packing", packing, "'cartesian' unless dim = 2")
    return _lattice_factors(str(kernel), int(dim), round(float(h) / float(dx), 12), packing)


def particle_mass(rho, dx: float, packing: str = "cartesian", kernel=None,
                  h: float | None = None, kernel_correction: str = "lattice") -> np.ndarray:
    """Masses m = ρ·V [kg/m in 2-D]. V is the geometric :func:`particle_volume` (the
    physical mass of the lattice cell), unless ``kernel_correction = "none"`` and ``kernel``
    and ``h`` are given: then V from :func:`lattice_volume` (summation density with the
    plain kernel then reproduces ρ; the fluid is lighter than ρ by V ΣW − 1, 1 % for Wendland
    C2 at h = 2.6 dx). The default matches :class:`mfjax.sph.SPHConfig`'s default
    ``kernel_correction = "lattice"``, whose normalised kernel makes Σ_j V W_ij = 1 with
    the geometric V."""
    require(kernel_correction in ("lattice", "none"), "kernel_correction", kernel_correction,
            "'lattice' or 'none'")
    if kernel is not None and kernel_correction == "none":
        require(h is not None, "h", h, "a support radius when a kernel is given")
        vol = lattice_volume(kernel, h, dx, packing)
    else:
        vol = particle_volume(dx, packing)
    return np.asarray(rho, float) * vol


def summation_density(x: np.ndarray, mass: np.ndarray, kernel, h: float,
                      targets: np.ndarray | None = None) -> np.ndarray:
    """Brute-force ρ_i = Σ_j m_j W(|x_i − x_j|, h) (seed 4.29), for checks of built states.

    x: [n, 2], mass: [n]; targets: indices [k] to evaluate at (default all). Returns [k].
    """
    targets = np.arange(x.shape[0]) if targets is None else np.asarray(targets)
    out = np.empty(targets.shape[0])
    for s in range(0, targets.shape[0], 512):  # chunked to bound the n×k distance matrix
        t = targets[s:s + 512]
        r = np.linalg.norm(x[t, None, :] - x[None, :, :], axis=-1)
        out[s:s + 512] = _kernel_values(kernel, r, h) @ mass
    return out


# ---------------------------------------------------------------------------------------
# Polylines, walls, boundary lines
# ---------------------------------------------------------------------------------------
def _segments(v: np.ndarray, closed: bool):
    a = v
    b = np.roll(v, -1, axis=0)
    if not closed:
        a, b = a[:-1], b[:-1]
    return a, b


def polyline_crossings(vertices, closed: bool = False, rtol: float = 1e-9) -> list:
    """Segment pairs ``(i, j)``, i < j, of a polyline that cross or touch anywhere other than
    at the vertex two consecutive segments share; consecutive segments that double back
    (collinear, overlapping) count too. Segment s joins vertex s to s+1 (closed: the last
    joins the last vertex to the first). Distances below ``rtol`` · the polyline's extent
    count as touching. The code base's one segment-intersection test (walls, fluid polygons).

    Candidate pairs are those whose bounding boxes overlap (a sort along x, then y), so a
    long simple polyline costs O(m log m), not O(m²). vertices: [m, 2] [m]. Returns a sorted
    list of index pairs (empty: a simple polyline).
    """
    v = np.asarray(vertices, float)
    a, b = _segments(v, closed)
    m = a.shape[0]
    if m < 2:
        return []
    eps = rtol * max(float(np.ptp(v, axis=0).max()), np.finfo(float).tiny)
    d = b - a
    L = np.maximum(np.hypot(d[:, 0], d[:, 1]), np.finfo(float).tiny)
    t = d / L[:, None]
    lo, hi = np.minimum(a, b) - eps, np.maximum(a, b) + eps
    order = np.argsort(lo[:, 0], kind="stable")
    xs = lo[order, 0]
    k = np.arange(m)
    cnt = np.maximum(np.searchsorted(xs, hi[order, 0], side="right") - k - 1, 0)
    Is = np.repeat(k, cnt)
    Js = Is + 1 + np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    I, J = order[Is], order[Js]
    keep = (lo[I, 1] <= hi[J, 1]) & (lo[J, 1] <= hi[I, 1])
    I, J = I[keep], J[keep]
    I, J = np.minimum(I, J), np.maximum(I, J)

    def side(i_seg, p):  # signed distance of points p [.., 2] from the line of segments i_seg
        return t[i_seg, 0] * (p[..., 1] - a[i_seg, 1]) - t[i_seg, 1] * (p[..., 0] - a[i_seg, 0])

    def on(i_seg, p):  # p lies on segment i_seg (within eps)
        s = t[i_seg, 0] * (p[..., 0] - a[i_seg, 0]) + t[i_seg, 1] * (p[..., 1] - a[i_seg, 1])
        return (np.abs(side(i_seg, p)) <= eps) & (s >= -eps) & (s <= L[i_seg] + eps)

    aj, bj, ai, bi = a[J], b[J], a[I], b[I]
    s1, s2 = side(I, aj), side(I, bj)
    s3, s4 = side(J, ai), side(J, bi)
    proper = (((s1 > eps) & (s2 < -eps)) | ((s1 < -eps) & (s2 > eps))) & \
        (((s3 > eps) & (s4 < -eps)) | ((s3 < -eps) & (s4 > eps)))
    touch = on(I, aj) | on(I, bj) | on(J, ai) | on(J, bi)
    adjacent = (J == I + 1) | (closed & (I == 0) & (J == m - 1))
    # neighbours share a vertex, and two non-collinear segments meet at one point only: they
    # fail only by doubling back (collinear, opposite directions)
    back = (np.abs(t[I, 0] * t[J, 1] - t[I, 1] * t[J, 0]) <= 1e-9) & \
        (np.sum(t[I] * t[J], axis=1) < 0)
    bad = np.where(adjacent, back, proper | touch)
    return sorted((int(i), int(j)) for i, j in zip(I[bad], J[bad]))


def _closest_on_segments(p, a, b):
    """Closest points of each p [n,2] on each segment (a,b) [m,2] -> (dist [n,m], q [n,m,2])."""
    ab = b - a
    t = np.sum((p[:, None, :] - a[None]) * ab[None], axis=-1) / np.sum(ab * ab, axis=-1)[None]
    t = np.clip(t, 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(p[:, None, :] - q, axis=-1)
    return d, q


def _distance_to_polyline(p, v, closed):
    a, b = _segments(v, closed)
    d, _ = _closest_on_segments(p, a, b)
    return d.min(axis=1)


def _fluid_left(v: np.ndarray, closed: bool, fluid_side: str | None) -> bool:
    """True if the fluid lies to the left of the polyline's direction of travel."""
    if fluid_side is None:
        require(closed, "fluid_side", fluid_side, "'left' or 'right' for an open polyline")
        x, y = v[:, 0], v[:, 1]
        area2 = np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        return area2 > 0  # counter-clockwise closed polygon: fluid inside = left
    require(fluid_side in ("left", "right", "inside", "outside"), "fluid_side", fluid_side,
            "'left', 'right' (open polylines), 'inside' or 'outside' (closed polygons)")
    if fluid_side in ("inside", "outside"):
        require(closed, "fluid_side", fluid_side, "'left' or 'right' for an open polyline")
        ccw = _fluid_left(v, True, None)
        return ccw if fluid_side == "inside" else not ccw
    return fluid_side == "left"


def _left_normals(a, b):
    t = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    return np.stack([-t[:, 1], t[:, 0]], axis=1), t


def wall_layers(vertices: Sequence[Sequence[float]], dx: float, n_layers: int = 3, *,
                closed: bool = False, fluid_side: str | None = None, rho0: float = 1000.0,
                mass: float | None = None, group: int = 0) -> ParticleSet:
    """``n_layers`` rows of fixed wall particles behind a polyline, with fluid-facing normals.

    Along each segment of length L the particles sit at tangential positions (i + ½)·ds,
    ds = L / round(L/dx), and at depths (k + ½)·dx, k = 0 … n_layers−1, behind the line (the
    side away from the fluid), i.e. on the fluid's cell-centred lattice when the vertices lie
    on lattice cell edges. At a corner whose outside is convex (e.g. the outer side of a tank's
    bottom corners) each segment's rows are extended and clipped on the corner bisector, so a
    90° corner receives the full n×n square; a miter limit of √2·n·dx from the polyline cuts
    the spikes of sharper corners. Where the outside is concave the overlapping rows are
    clipped on the bisector. Points closer than dx/2 to an already placed point are dropped.

    vertices: [m, 2] polyline [m]; closed: polygon (last vertex joins the first);
    fluid_side: 'left'/'right' of the direction of travel (open), 'inside'/'outside' (closed,
    default 'inside'). rho0: wall density [kg/m³]; mass: per-particle mass (default ρ0·dx²,
    use :func:`particle_mass` with the kernel for the summation-exact value).

    Returns a :class:`ParticleSet` of kind :data:`WALL`; ``normal`` is the unit vector from
    the nearest point of the polyline towards the fluid (the wall's outward normal; radial
    in a corner square).
    """
    v = _polygon_vertices(vertices, closed=closed)
    _check_dx(dx)
    require(isinstance(n_layers, (int, np.integer)) and 1 <= n_layers <= 20, "n_layers",
            n_layers, "an integer in [1, 20]")
    if closed and fluid_side is None:
        fluid_side = "inside"
    left = _fluid_left(v, closed, fluid_side)
    a, b = _segments(v, closed)
    nrm, tan = _left_normals(a, b)
    if not left:
        nrm = -nrm
    out_dir = -nrm  # wall side
    m = a.shape[0]
    pts = []
    for s in range(m):
        L = float(np.linalg.norm(b[s] - a[s]))
        nt = max(1, int(round(L / dx)))
        ds = L / nt
        ext = 2 * n_layers + 1  # room for the corner squares / miters
        i = np.arange(-ext, nt + ext)
        k = np.arange(n_layers)
        ii, kk = np.meshgrid(i, k, indexing="xy")
        p = a[s] + ((ii + 0.5) * ds)[..., None] * tan[s] + ((kk + 0.5) * dx)[..., None] * out_dir[s]
        p = p.reshape(-1, 2)
        t = (p - a[s]) @ tan[s]
        keep = np.ones(p.shape[0], bool)
        # Clip at each end. With a neighbouring segment: on the miter line through the corner
        # (direction n_s + n_nb, i.e. normal t_s + t_nb), which splits a convex corner's
        # square between the two segments and trims the overlap at a concave one. At an open
        # end: flush with the end point.
        for end in (0, 1):
            nb = s - 1 if end == 0 else s + 1
            has_nb = closed or 0 <= nb < m
            tsum = tan[s] + tan[nb % m]
            if not has_nb or np.linalg.norm(tsum) < 1e-9:  # open end or a 180° reversal
                keep &= (t >= 0) if end == 0 else (t <= L)
                continue
            side = (p - (a[s] if end == 0 else b[s])) @ tsum
            keep &= (side >= -1e-9 * dx) if end == 0 else (side <= 1e-9 * dx)
        pts.append(p[keep])
    p = np.concatenate(pts)
    # Drop near-duplicates (points on a bisector are produced by both segments).
    p = _dedupe(p, 0.5 * dx)
    dist = _distance_to_polyline(p, v, closed)
    p = p[dist <= math.sqrt(2.0) * n_layers * dx + 1e-9]
    dseg, q = _closest_on_segments(p, a, b)
    jmin = np.argmin(dseg, axis=1)
    qn = q[np.arange(p.shape[0]), jmin]
    to_fluid = qn - p
    to_fluid /= np.linalg.norm(to_fluid, axis=1, keepdims=True)
    if mass is None:
        mass = rho0 * dx * dx
    return make_particle_set(p, rho=rho0, mass=mass, kind=WALL, normal=to_fluid, group=group)


def _dedupe(p: np.ndarray, tol: float) -> np.ndarray:
    key = np.round(p / tol).astype(np.int64)
    keep = np.ones(p.shape[0], bool)
    seen: dict = {}
    for idx in range(p.shape[0]):
        kx, ky = key[idx]
        clash = False
        for ox in (-1, 0, 1):
            for oy in (-1, 0, 1):
                for jdx in seen.get((kx + ox, ky + oy), ()):
                    if np.sum((p[idx] - p[jdx]) ** 2) < tol * tol:
                        clash = True
                        break
                if clash:
                    break
            if clash:
                break
        if clash:
            keep[idx] = False
        else:
            seen.setdefault((kx, ky), []).append(idx)
    return p[keep]


@dataclass(frozen=True)
class BoundarySegments:
    """Virtual boundary lines (seed 4.28): a: [m, 2] and b: [m, 2] end points [m];
    normal: [m, 2] unit normals pointing into the fluid (the repulsion direction of 4.27)."""

    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray

    @property
    def n(self) -> int:
        return int(self.a.shape[0])


def boundary_segments(vertices: Sequence[Sequence[float]], *, closed: bool = False,
                      fluid_side: str | None = None,
                      max_length: float | None = None) -> BoundarySegments:
    """Segment arrays of a boundary polyline for the repulsive-line boundary (4.27–4.28).

    Segments longer than ``max_length`` [m] are split evenly ("their length follows the
    desired resolution", seed §4.7.3). fluid_side as in :func:`wall_layers`.
    """
    v = _polygon_vertices(vertices, closed=closed)
    if closed and fluid_side is None:
        fluid_side = "inside"
    left = _fluid_left(v, closed, fluid_side)
    a, b = _segments(v, closed)
    if max_length is not None:
        require(max_length > 0, "max_length", max_length, "> 0 [m]")
        aa, bb = [], []
        for s in range(a.shape[0]):
            k = max(1, int(math.ceil(np.linalg.norm(b[s] - a[s]) / max_length - 1e-9)))
            t = np.linspace(0.0, 1.0, k + 1)[:, None]
            pts = a[s] + t * (b[s] - a[s])
            aa.append(pts[:-1])
            bb.append(pts[1:])
        a, b = np.concatenate(aa), np.concatenate(bb)
    nrm, _ = _left_normals(a, b)
    return BoundarySegments(a=a, b=b, normal=nrm if left else -nrm)


def open_tank(width: float, height: float, origin: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """Polyline of an open-top rectangular tank: [[x0, y0+H], [x0, y0], [x0+W, y0], [x0+W, y0+H]].

    The fluid lies to the *left* of the direction of travel (pass ``fluid_side='left'``).
    """
    require(width > 0, "width", width, "> 0 [m]")
    require(height > 0, "height", height, "> 0 [m]")
    x0, y0 = origin
    return np.array([[x0, y0 + height], [x0, y0], [x0 + width, y0], [x0 + width, y0 + height]],
                    float)


def tank_walls(width: float, height: float, dx: float, n_layers: int = 3,
               origin: Sequence[float] = (0.0, 0.0), rho0: float = 1000.0,
               mass: float | None = None) -> tuple[ParticleSet, BoundarySegments]:
    """Wall particles and boundary segments of an open-top tank (see :func:`open_tank`)."""
    poly = open_tank(width, height, origin)
    walls = wall_layers(poly, dx, n_layers, closed=False, fluid_side="left", rho0=rho0,
                        mass=mass)
    return walls, boundary_segments(poly, closed=False, fluid_side="left")


# ---------------------------------------------------------------------------------------
# Physical initial fields
# ---------------------------------------------------------------------------------------
def tait_B(rho0: float, c0: float, gamma: float) -> float:
    """Tait stiffness B = ρ0 c0² / γ [Pa] (4.14; with c0² = 200 g H this is 4.47)."""
    return rho0 * c0 * c0 / gamma


def hydrostatic_pressure(y, surface_y: float, rho0: float = 1000.0, g: float = 9.81):
    """p = ρ0 g (H − y) [Pa] below the free surface at height ``surface_y`` (0 above)."""
    return rho0 * g * np.maximum(surface_y - np.asarray(y, float), 0.0)


def hydrostatic_density(y, surface_y: float, rho0: float = 1000.0, g: float = 9.81,
                        c0: float = 20.0, gamma: float = 7.0):
    """Depth-dependent initial density (seed 4.46): ρ = ρ0 (1 + ρ0 g (H − y)/B)^(1/γ).

    y: [n] heights above the tank floor [m], surface_y: free-surface height H [m],
    B = ρ0 c0²/γ (4.14/4.47). The seed calls y "depth below the surface", but with (H − y)
    in the formula y must be the height above the floor for density to grow with depth; we
    use the latter. This is the Tait EOS (4.12) inverted at p = ρ0 g (H − y), so
    :func:`tait_pressure` of the result returns :func:`hydrostatic_pressure` exactly.
    """
    B = tait_B(rho0, c0, gamma)
    return rho0 * (1.0 + hydrostatic_pressure(y, surface_y, rho0, g) / B) ** (1.0 / gamma)


def tait_pressure(rho, rho0: float = 1000.0, c0: float = 20.0, gamma: float = 7.0):
    """p = B [(ρ/ρ0)^γ − 1] (4.12) [Pa]."""
    return tait_B(rho0, c0, gamma) * ((np.asarray(rho, float) / rho0) ** gamma - 1.0)


def tait_density(p, rho0: float = 1000.0, c0: float = 20.0, gamma: float = 7.0):
    """Inverse of :func:`tait_pressure`: ρ = ρ0 (1 + p/B)^(1/γ) [kg/m³]."""
    return rho0 * (1.0 + np.asarray(p, float) / tait_B(rho0, c0, gamma)) ** (1.0 / gamma)


# ---------------------------------------------------------------------------------------
# Canonical set-ups
# ---------------------------------------------------------------------------------------
def fluid_block(lo, hi, dx, packing="cartesian", *, rho0=1000.0, kernel=None, h=None,
                hydrostatic=None, v=None, group=0, kernel_correction="lattice") -> ParticleSet:
    """A rectangular block of fluid particles with consistent masses.

    hydrostatic: None, or a dict ``{"surface_y", "g", "c0", "gamma"}`` giving the depth
    dependent density (4.46) and pressure; masses then are m_i = ρ_i V so that the
    summation density reproduces ρ_i (V as in :func:`particle_mass`: geometric, or from
    :func:`lattice_volume` with ``kernel_correction = "none"`` and kernel, h given).
    """
    x = fill_rectangle(lo, hi, dx, packing)
    if hydrostatic is None:
        rho = np.full(x.shape[0], float(rho0))
        p = np.zeros(x.shape[0])
    else:
        hs = dict(hydrostatic)
        rho = hydrostatic_density(x[:, 1], hs["surface_y"], rho0, hs.get("g", 9.81),
                                  hs["c0"], hs.get("gamma", 7.0))
        p = hydrostatic_pressure(x[:, 1], hs["surface_y"], rho0, hs.get("g", 9.81))
    mass = particle_mass(rho, dx, packing, kernel, h, kernel_correction)
    return make_particle_set(x, v=v, rho=rho, p=p, mass=mass, kind=FLUID, group=group)


@dataclass(frozen=True)
class PeriodicChannel:
    """Fluid between two walls, periodic in x (Poiseuille / Couette).

    particles: fluid (group 0) then bottom wall (group 1) then top wall (group 2);
    lo, hi: the box for a neighbour grid periodic in x ([m]); periodic: (True, False);
    length, height: the fluid channel [m] (walls at y = 0 and y = height).
    """

    particles: ParticleSet
    lo: tuple
    hi: tuple
    periodic: tuple
    length: float
    height: float


BOTTOM_WALL_GROUP = 1
TOP_WALL_GROUP = 2


def periodic_channel(length: float, height: float, dx: float, n_layers: int = 3, *,
                     rho0: float = 1000.0, kernel=None, h=None,
                     kernel_correction: str = "lattice") -> PeriodicChannel:
    """Cartesian fluid lattice in [0, L) × (0, H) with ``n_layers`` wall rows below y = 0 and
    above y = H, all at x = (i + ½)dx so the lattice is periodic with period L (dx | L)."""
    _check_dx(dx)
    fluid = fluid_block([0.0, 0.0], [length, height], dx, "cartesian", rho0=rho0,
                        kernel=kernel, h=h, kernel_correction=kernel_correction)
    mass = float(fluid.mass[0])
    bottom = fill_rectangle([0.0, -n_layers * dx], [length, 0.0], dx, "cartesian")
    top = fill_rectangle([0.0, height], [length, height + n_layers * dx], dx, "cartesian")
    walls = [make_particle_set(bottom, rho=rho0, mass=mass, kind=WALL, normal=[0.0, 1.0],
                               group=BOTTOM_WALL_GROUP),
             make_particle_set(top, rho=rho0, mass=mass, kind=WALL, normal=[0.0, -1.0],
                               group=TOP_WALL_GROUP)]
    parts = concat(fluid, *walls)
    margin = (n_layers + 1) * dx
    return PeriodicChannel(particles=parts, lo=(0.0, -margin), hi=(length, height + margin),
                           periodic=(True, False), length=float(length), height=float(height))


def elliptical_drop(radius: float, dx: float, A0: float = 100.0, packing: str = "cartesian", *,
                    rho0: float = 1000.0, c0: float = 1400.0, gamma: float = 7.0,
                    kernel=None, h=None, initial_pressure: bool = True,
                    kernel_correction: str = "lattice") -> ParticleSet:
    """Initially circular drop of radius R centred at 0 (seed 4.52–4.53, Monaghan 1994).

    Velocity v = (−A0·x, +A0·y) [m/s]: (4.52) with da/dt = −a·A and ab constant (A0 > 0
    squeezes the x axis). With ``initial_pressure`` the incompressible pressure at t = 0,
    p = ½ρ0 A0² (R² − r²) (Euler with Dv/Dt = A0² x at t = 0, p = 0 on the rim), is set and
    ρ follows from the Tait EOS (4.12); otherwise p = 0, ρ = ρ0.
    Lattice points with |x| < R are kept, on a lattice with a particle at the centre.
    Returns fluid particles; masses as in :func:`particle_mass`.
    """
    require(radius > 0, "radius", radius, "> 0 [m]")
    _check_dx(dx)
    _check_packing(packing)
    # A lattice with a point at the centre (origin shifted by the cell-centring offsets of
    # :func:`lattice_points`) is symmetric about both axes for either packing.
    origin = (-0.5 * dx, -0.5 * dx) if packing == "cartesian" else \
        (-0.25 * dx, -0.5 * row_spacing(dx, packing))
    pts = fill_polygon([[-radius, -radius], [radius, -radius], [radius, radius],
                        [-radius, radius]], dx, packing, origin=origin)
    x = pts
    r2 = np.sum(x * x, axis=1)
    x = x[r2 < radius * radius]
    r2 = r2[r2 < radius * radius]
    v = np.stack([-A0 * x[:, 0], A0 * x[:, 1]], axis=1)
    if initial_pressure:
        p = 0.5 * rho0 * A0 * A0 * (radius * radius - r2)
        rho = tait_density(p, rho0, c0, gamma)
    else:
        p = np.zeros(x.shape[0])
        rho = np.full(x.shape[0], float(rho0))
    mass = particle_mass(rho, dx, packing, kernel, h, kernel_correction)
    return make_particle_set(x, v=v, rho=rho, p=p, mass=mass, kind=FLUID)


def dam_break(column_width: float, column_height: float, tank_width: float, tank_height: float,
              dx: float, n_layers: int = 3, packing: str = "cartesian", *, rho0: float = 1000.0,
              g: float = 9.81, c0: float | None = None, gamma: float = 7.0, kernel=None,
              h=None, kernel_correction: str = "lattice") -> tuple[ParticleSet, BoundarySegments]:
    """Water column [0, a] × [0, H] at rest (hydrostatic, 4.46) in an open tank [0, W] × [0, D].

    c0 defaults to 10·√(2 g H) (seed 4.20). Returns (fluid + wall particles, boundary lines).
    The wall lattice is Cartesian (it continues a Cartesian fluid lattice exactly).
    """
    require(tank_width >= column_width, "tank_width", tank_width,
            f">= column_width = {column_width}")
    require(tank_height >= column_height, "tank_height", tank_height,
            f">= column_height = {column_height}")
    if c0 is None:
        c0 = 10.0 * math.sqrt(2 * g * column_height)
    fluid = fluid_block([0.0, 0.0], [column_width, column_height], dx, packing, rho0=rho0,
                        kernel=kernel, h=h, kernel_correction=kernel_correction,
                        hydrostatic={"surface_y": column_height, "g": g, "c0": c0, "gamma": gamma})
    walls, segs = tank_walls(tank_width, tank_height, dx, n_layers, rho0=rho0)
    # Walls carry the hydrostatic field continued below the floor / beside the column (what
    # Adami-type pressure extrapolation gives at rest), and masses ρ_w·V, so the summation
    # density of the fluid next to a wall is the intended ρ_i as well.
    rho_w = hydrostatic_density(walls.x[:, 1], column_height, rho0, g, c0, gamma)
    walls = walls.with_(rho=rho_w, p=hydrostatic_pressure(walls.x[:, 1], column_height, rho0, g),
                        mass=particle_mass(rho_w, dx, "cartesian", kernel, h, kernel_correction))
    return concat(fluid, walls), segs


__all__ = [
    "FLUID", "WALL", "PACKINGS", "ParticleSet", "make_particle_set", "concat", "row_spacing",
    "particle_volume", "fill_rectangle", "fill_polygon", "points_in_polygon", "lattice_volume",
    "particle_mass", "summation_density", "wall_layers", "BoundarySegments",
    "boundary_segments", "open_tank", "tank_walls", "tait_B", "hydrostatic_pressure",
    "hydrostatic_density", "tait_pressure", "tait_density", "fluid_block", "PeriodicChannel",
    "periodic_channel", "BOTTOM_WALL_GROUP", "TOP_WALL_GROUP", "elliptical_drop", "dam_break",
]
