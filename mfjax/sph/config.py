"""Static structure of an SPH run (``SPHConfig``, a frozen hashable dataclass).

Everything here changes the *shape* of the computation (which terms exist, kernel,
dimension, capacities, integrator) and is therefore a compile-time constant; physical
constants that may be calibrated live in :class:`mfjax.sph.params.SPHParams` (traced).
Validation happens in ``__post_init__``: bad input raises :class:`mfjax.errors.ConfigError`
naming the field, the value and the allowed range.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax.numpy as jnp

from ..errors import ConfigError, require

DENSITY_MODES = ("continuity", "summation", "continuity_renormalised")
EOS_KINDS = ("tait", "linear")
VISCOSITIES = ("monaghan", "vnr", "laminar")
DELTA_SPH = ("none", "molteni", "fourtakas", "antuono")
KERNEL_CORRECTIONS = ("lattice", "none")
PACKINGS = ("cartesian", "hexagonal")
WALL_PRESSURE = ("adami", "continuity", "none")
REPULSION = ("none", "lj_particles", "lj_lines")
WALL_SHEAR = ("none", "log_law")
INTEGRATORS = ("leapfrog", "predictor_corrector")
DT_MODES = ("fixed", "adaptive")
BODY_SHAPES = ("none", "constant", "sinusoid", "table")
DTYPES = ("float32", "float64")


@dataclass(frozen=True)
class SPHConfig:
    """Static configuration of the weakly-compressible SPH solver.

    dim: 1, 2 or 3.  kernel: ``mfjax.kernels`` name ("cubic_spline", "wendland_c2").
    kernel_correction: "lattice" (default): the kernel is normalised discretely on the
       initial particle lattice (``packing``, spacing dx): W' = W/(V Σ_j W_ij) and
       ∇W' = ∇W/m, m = tr(M)/d, M = Σ_j V x_ji ⊗ ∇_iW_ij, V the geometric particle volume
       (dx² cartesian) — Bonet & Lok's (1999) correction evaluated once on the reference
       lattice, where M = m I (:func:`mfjax.sph.builders.lattice_factors`). It makes the
       summation density, the pressure gradient, the Morris viscous operator and ∇·v exact
       on that lattice with the physical masses ρ V (uncorrected, Wendland C2 at h = 2.6 dx
       has m = 0.974: a tank settles ≈ 3 % over ρ g d and Poiseuille runs 5.4 % fast,
       independent of dx), keeps the pair antisymmetry (momentum conservation) and costs
       nothing (two constants in W and ∇W). Particles must then carry masses ρ V with the
       geometric V (the scene builder does). "none": the plain kernel (the builders'
       masses ρ/Σ_j W_ij then make the summation density exact instead).
    packing: the initial fluid lattice of ``kernel_correction`` ("cartesian", "hexagonal").
    h: kernel **support radius** [m] (seed 4.5: W = 0 for r ≥ h). Literature criteria
       written with Monaghan's smoothing length use h_s = h / 2 (both kernels here have
       support 2 h_s), see :attr:`h_smooth`.
    dx: initial particle spacing [m] (used for the vNR length scale and defaults).
    dtype: "float32" (speed) or "float64" (gradients, validation).
    density: "continuity" (4.51a), "summation" (4.31) or "continuity_renormalised" (4.51a
       with the kernel gradient corrected by M_i⁻¹, exact ∇·v for linear v; see
       :mod:`mfjax.sph.rates`).
    eos: "tait" (4.12/4.14, B = ρ0 c0²/γ) or "linear" (p = c0² (ρ − ρ0), cf. 4.15).
    viscosity: subset of ("monaghan" 4.21–4.23, "vnr" 4.18–4.19, "laminar" 4.17/Morris).
    xsph: XSPH position correction (4.25, with ρ̄_ij).
    delta_sph: density diffusion "none", "molteni" (Molteni & Colagrossi 2009),
       "fourtakas" (Molteni's term less its hydrostatic part, Fourtakas et al. 2019: zero
       for water at rest, also at the free surface and the walls) or "antuono" (Antuono et
       al. 2010, renormalised density gradient; needs an extra pass over the fluid).
    wall_pressure: how wall particles get a pressure: "adami" (Adami, Hu & Adams 2012,
       extrapolated from the fluid each step), "continuity" (the seed's simpler variant
       4.7.3: wall particles evolve their own density by continuity, i.e. Crespo et al.
       2007 dynamic boundaries), "none" (walls exert no pressure, repulsion only).
    no_slip: walls use Adami's ghost velocity 2 v_w − ṽ_f in the viscous terms.
    wall_no_tension: Adami walls take max(p_w, p0): a wall pushes but never pulls (the
       extrapolated tension held fluid on the dam break's back wall and drew one particle
       through it at a/80). Continuity walls always have it (ρ_w ≥ ρ0).
    wall_artificial_viscosity: Monaghan's Π also between fluid and wall particles (False:
       fluid pairs only, the walls free-slip for the artificial viscosity; its wall friction
       ∝ α h c0 is a resolution error of the dam-break front, see
       scripts/dam_break_formulation.py). Off on the dam face: with water sliding along a
       wall, Π puts a spurious oblique force on it (0.9 % of the dam-face load at
       a_h = 10 m/s², measured, dam_reservoir).
    wall_shear: "none" or "log_law": a turbulent wall traction ρ u*² from the smooth/rough
       log law at the first fluid row (:mod:`mfjax.sph.physics.wall_shear`, ν = params.nu),
       the physical replacement of Π's wall friction; needs wall particles and
       wall_artificial_viscosity False (it replaces Π on the fluid–wall pairs).
    wall_roughness: equivalent sand roughness k_s [m] of the log law, 0 ≤ k_s ≤ dx/2 (0:
       hydraulically smooth).
    repulsion: "none", "lj_particles" (4.27 from WALL particles, n1 = 12, n2 = 4) or
       "lj_lines" (4.28, from the polygon ``wall_segments`` — no wall particles needed).
    wall_segments: tuple of ((x1, y1), (x2, y2)) segments for "lj_lines" (2-D only).
    lo, hi: domain box [m] of the neighbour grid (particles leaving it are reported).
    periodic: per-axis periodicity (minimum image + wrapping into [lo, hi)).
    integrator: "leapfrog" (drift-kick-drift midpoint form, one rate evaluation and one
       neighbour update per step) or
       "predictor_corrector" (Monaghan 1989, two evaluations).
    dt_mode: "fixed" (params.dt; every step checks the limits below and flags a
       violation) or "adaptive" (dt = min of the limits, eq. 4.44/4.45).
    c_cfl: acoustic CFL factor of (4.45) (dt ≤ c_cfl h_s/(c + |v|)).
    lambda_visc, lambda_force: safety factors λ1, λ2 of (4.44) (Monaghan: 0.4, 0.25);
       λ1 multiplies the viscous criteria (4.42 and 0.125 h_s²/ν), λ2 the force one (4.43).
    body_accel: time shape of the prescribed body acceleration: "none", "constant",
       "sinusoid" (sin(2π f t + φ)), "table" (linear interpolation of a record).
    walls_follow_body: MOVING_WALL particles accelerate with a(t) (shaking tank).
    skin: Verlet skin [m]; the neighbour cutoff is h + skin and the list is rebuilt inside
       the scan only when some particle moved more than skin/2 (skin = 0: every step).
    capacity_factor: head-room of the neighbour grid's cell (run) occupancy (≥ 1).
    neighbor_factor: head-room of the neighbour slots per particle (≥ 1). Smaller than
       capacity_factor because every slot costs work in each rate evaluation (the [n, K]
       slab), while overflow is detected and the chunk re-run with more room (1.15:
       21 → 25 slots at h = 2.6 dx; 1.5 gave 32 and made the rates ~1.8× slower).
    """

    dim: int = 2
    kernel: str = "wendland_c2"
    kernel_correction: str = "lattice"
    packing: str = "cartesian"
    h: float = 0.0
    dx: float = 0.0
    dtype: str = "float32"
    density: str = "continuity"
    eos: str = "tait"
    viscosity: tuple = ("monaghan",)
    xsph: bool = False
    delta_sph: str = "none"
    wall_pressure: str = "adami"
    no_slip: bool = False
    wall_no_tension: bool = False
    wall_artificial_viscosity: bool = True
    wall_shear: str = "none"
    wall_roughness: float = 0.0
    repulsion: str = "none"
    wall_segments: tuple = ()
    lo: tuple = ()
    hi: tuple = ()
    periodic: tuple = ()
    integrator: str = "leapfrog"
    dt_mode: str = "fixed"
    c_cfl: float = 0.4
    lambda_visc: float = 0.4
    lambda_force: float = 0.25
    body_accel: str = "none"
    walls_follow_body: bool = False
    skin: float = 0.0
    capacity_factor: float = 1.5
    neighbor_factor: float = 1.15

    def __post_init__(self):
        require(self.dim in (1, 2, 3), "dim", self.dim, "1, 2 or 3")
        from ..kernels import SPH_KERNELS

        require(self.kernel in SPH_KERNELS, "kernel", self.kernel, str(sorted(SPH_KERNELS)))
        require(isinstance(self.h, (int, float)) and math.isfinite(self.h) and self.h > 0,
                "h", self.h, "support radius > 0 [m]")
        require(isinstance(self.dx, (int, float)) and math.isfinite(self.dx)
                and 0 < self.dx < self.h, "dx", self.dx, f"0 < dx < h = {self.h}")
        require(self.kernel_correction in KERNEL_CORRECTIONS, "kernel_correction",
                self.kernel_correction, str(KERNEL_CORRECTIONS))
        require(self.packing in PACKINGS, "packing", self.packing, str(PACKINGS))
        require(self.dtype in DTYPES, "dtype", self.dtype, str(DTYPES))
        require(self.density in DENSITY_MODES, "density", self.density, str(DENSITY_MODES))
        require(self.eos in EOS_KINDS, "eos", self.eos, str(EOS_KINDS))
        require(isinstance(self.viscosity, tuple) and all(v in VISCOSITIES for v in self.viscosity)
                and len(set(self.viscosity)) == len(self.viscosity), "viscosity",
                self.viscosity, f"a tuple of distinct names from {VISCOSITIES}")
        require(self.delta_sph in DELTA_SPH, "delta_sph", self.delta_sph, str(DELTA_SPH))
        require(not (self.delta_sph != "none" and self.density == "summation"), "delta_sph",
                self.delta_sph, "'none' with density = 'summation' (diffusion acts on dρ/dt)")
        require(self.wall_pressure in WALL_PRESSURE, "wall_pressure", self.wall_pressure,
                str(WALL_PRESSURE))
        require(self.wall_shear in WALL_SHEAR, "wall_shear", self.wall_shear, str(WALL_SHEAR))
        require(isinstance(self.wall_roughness, (int, float)) and math.isfinite(self.wall_roughness)
                and 0 <= self.wall_roughness <= 0.5 * self.dx, "wall_roughness",
                self.wall_roughness, f"0 <= k_s <= dx/2 = {0.5 * self.dx} [m]")
        if self.wall_shear != "none":
            require(not self.wall_artificial_viscosity, "wall_artificial_viscosity",
                    self.wall_artificial_viscosity,
                    f"False with wall_shear = {self.wall_shear!r} (it replaces Π on wall pairs)")
            require(self.wall_pressure != "none" or self.repulsion == "lj_particles",
                    "wall_shear", self.wall_shear, "'none' without wall particles")
        require(self.repulsion in REPULSION, "repulsion", self.repulsion, str(REPULSION))
        if self.repulsion == "lj_lines":
            require(self.dim == 2, "repulsion", self.repulsion, "'lj_lines' only with dim = 2")
            ok = len(self.wall_segments) > 0 and all(
                len(s) == 2 and all(len(p) == 2 for p in s) for s in self.wall_segments)
            require(ok, "wall_segments", self.wall_segments,
                    "a non-empty tuple of ((x1, y1), (x2, y2)) segments")
        require(len(self.lo) == self.dim and len(self.hi) == self.dim
                and all(b > a for a, b in zip(self.lo, self.hi)), "hi", (self.lo, self.hi),
                f"lo, hi: {self.dim} coordinates each with hi > lo")
        per = self.periodic or (False,) * self.dim
        require(len(per) == self.dim, "periodic", self.periodic, f"{self.dim} booleans")
        object.__setattr__(self, "periodic", tuple(bool(p) for p in per))
        object.__setattr__(self, "lo", tuple(float(v) for v in self.lo))
        object.__setattr__(self, "hi", tuple(float(v) for v in self.hi))
        require(self.integrator in INTEGRATORS, "integrator", self.integrator, str(INTEGRATORS))
        require(self.dt_mode in DT_MODES, "dt_mode", self.dt_mode, str(DT_MODES))
        for name in ("c_cfl", "lambda_visc", "lambda_force"):
            val = getattr(self, name)
            require(0 < val <= 1, name, val, "0 < value <= 1")
        require(self.body_accel in BODY_SHAPES, "body_accel", self.body_accel, str(BODY_SHAPES))
        require(math.isfinite(self.skin) and 0 <= self.skin < self.h, "skin", self.skin,
                f"0 <= skin < h = {self.h}")
        require(self.capacity_factor >= 1, "capacity_factor", self.capacity_factor, ">= 1")
        require(isinstance(self.neighbor_factor, (int, float))
                and math.isfinite(self.neighbor_factor) and self.neighbor_factor >= 1,
                "neighbor_factor", self.neighbor_factor, ">= 1")

    # ---- derived static quantities ---------------------------------------------------
    @property
    def h_smooth(self) -> float:
        """Monaghan's smoothing length h_s = h / 2 (support radius = 2 h_s)."""
        return 0.5 * self.h

    @property
    def kernel_scales(self) -> tuple:
        """Static factors (of W, of ∇W) of ``kernel_correction``; (1, 1) for "none"."""
        if self.kernel_correction == "none":
            return (1.0, 1.0)
        from .builders import lattice_factors

        return lattice_factors(self.kernel, self.dim, self.h, self.dx, self.packing)

    @property
    def cutoff(self) -> float:
        """Neighbour-list radius h + skin [m]."""
        return self.h + self.skin

    @property
    def jdtype(self):
        return jnp.float32 if self.dtype == "float32" else jnp.float64

    @property
    def has_walls_by_particles(self) -> bool:
        return self.wall_pressure != "none" or self.repulsion == "lj_particles"
