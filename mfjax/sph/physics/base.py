"""The protocol of a composable SPH rate term (DESIGN rule 3).

A term says what it reads, where it acts and what it adds; :mod:`mfjax.sph.rates`
generates the fused slab evaluation from the static term list, and
:mod:`mfjax.sph.reference` lifts the same per-pair functions with ``vmap`` over the
neighbour slots (the equality of both is a test). A new term is one module with a factory
``make(cfg) -> PairTerm | ParticleTerm | None`` plus its config field (and the traced
constants it needs in :class:`mfjax.sph.params.SPHParams`).

Passes. Pass 1 (built in, :mod:`mfjax.sph.rates`) makes the per-particle fields the rate
terms read: density (summation 4.31 or the input), pressure (EOS, Adami-extrapolated on
walls, + the vNR q), the ghost velocity of no-slip walls, the sound speed and Antuono's
renormalised density gradient. Pass 2 evaluates the :class:`PairTerm` s on one gathered
slab per row block and the :class:`ParticleTerm` s per row (``pass_ = 2``, the only pass
open to terms today).

Columns a pair term may read (``reads``; each is gathered once per slab, whoever asks):
  "m" mass [kg], "rho" pass-1 density [kg/m³], "p" pass-1 pressure incl. vNR q [Pa],
  "v" velocity [m/s], "vv" viscous velocity (the no-slip ghost velocity on walls, else v),
  "c" sound speed [m/s] (only with Monaghan viscosity on), "grho" Antuono's ⟨∇ρ⟩ [kg/m⁴]
  (only with delta_sph = "antuono").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

from .. import terms as T

ADDS = ("grad_coef", "accel", "drho", "dxdt")
PAIRS = ("all", "fluid", "wall")
ROWS = ("fluid", "all")
COLUMNS = ("m", "rho", "p", "v", "vv", "c", "grho")


class Pair(NamedTuple):
    """Everything a pair term sees of the pair i–j (x_ij = x_i − x_j).

    Fused path: scalars [m, K] (i-side values [m, 1]), vectors tuples of d such arrays;
    reference path: scalars [] and vectors [d] (one pair). Term code uses the
    representation-agnostic helpers of :mod:`mfjax.sph.terms` (``dot``, ``scale``, ...).

    x_ij, r2 = |x_ij|², r, W (kernel value), F (∇_iW_ij = F x_ij), valid (a real
    neighbour slot), fl_i / fl_j (fluid particle i / j; fl_j includes valid), i / j
    ({column: value}), g (gravity + body acceleration [d])."""

    x_ij: Any
    r2: Any
    r: Any
    W: Any
    F: Any
    valid: Any
    fl_i: Any
    fl_j: Any
    i: dict
    j: dict
    g: Any

    @property
    def gradW(self):
        return T.scale(self.F, self.x_ij)

    @property
    def v_ij(self):
        return T.vadd(self.i["v"], T.neg(self.j["v"]))

    @property
    def vv_ij(self):
        """Velocity difference of the viscous terms (ghost velocity of no-slip walls)."""
        return T.vadd(self.i["vv"], T.neg(self.j["vv"]))


class Particle(NamedTuple):
    """What a particle term sees of its rows: x [..., d], v [..., d], rho [...] (pass-1
    density), t [] time, g [d] gravity + body acceleration."""

    x: Any
    v: Any
    rho: Any
    t: Any
    g: Any


@dataclass(frozen=True, eq=False)
class PairTerm:
    """A rate contribution summed over the neighbours j of row i.

    name: unique within a term list.
    adds: "grad_coef" (a factor times ∇_iW_ij, added to dv_i/dt: the generator sums all
       such factors and multiplies ∇W = F x_ij once), "accel" (a vector [m/s²] added to
       dv_i/dt), "drho" (a scalar [kg/(m³ s)] added to dρ_i/dt), "dxdt" (a vector [m/s]
       added to the XSPH drift correction).
    pair(P, p, row) -> value: per pair (:class:`Pair`), params p, ``row`` the result of
       ``row_finish`` (None without it). With ``mu_max``: returns (value, μ_ij), the
       approaching −μ of the viscous time-step criterion (4.42), maxed over j.
    reads: the neighbour columns of :data:`COLUMNS` it reads (i and j side).
    pairs: which neighbours count: "all", "fluid" (fluid i and fluid j), "wall" (wall j).
    rows: "fluid" (fluid rows only) or "all" (also wall rows that evolve a density:
       continuity walls).
    row_sums(P, p) -> a pair value (scalar, vector, matrix) or a dict of them, summed over
       the valid neighbours of ``pairs``, then
       row_finish(S, fl_i, p) -> the row value handed to ``pair`` (e.g. a per-row
       correction matrix built from the same slab); both optional.
    pass_: 2 (rate terms; pass 1 is built in, see the module docstring)."""

    name: str
    adds: str
    pair: Callable
    reads: tuple = ()
    pairs: str = "all"
    rows: str = "fluid"
    row_sums: Callable | None = None
    row_finish: Callable | None = None
    mu_max: bool = False
    pass_: int = 2

    def __post_init__(self):
        from ...errors import require

        require(self.adds in ADDS, f"term {self.name}: adds", self.adds, str(ADDS))
        require(self.pairs in PAIRS, f"term {self.name}: pairs", self.pairs, str(PAIRS))
        require(self.rows in ROWS, f"term {self.name}: rows", self.rows, str(ROWS))
        require(all(c in COLUMNS for c in self.reads), f"term {self.name}: reads",
                self.reads, f"columns from {COLUMNS}")
        require(self.pass_ == 2, f"term {self.name}: pass_", self.pass_, "2")
        require((self.row_sums is None) == (self.row_finish is None),
                f"term {self.name}: row_finish", self.row_finish, "given with row_sums")


@dataclass(frozen=True, eq=False)
class ParticleTerm:
    """A rate contribution of each fluid row on its own (no neighbour sum): gravity,
    forces from analytic boundaries. fn(I, p) -> [..., d] ("accel", "dxdt") or [...]
    ("drho"), I a :class:`Particle`; elementwise over leading axes."""

    name: str
    adds: str
    fn: Callable
    pass_: int = 2

    def __post_init__(self):
        from ...errors import require

        require(self.adds in ("accel", "drho", "dxdt"), f"term {self.name}: adds",
                self.adds, "'accel', 'drho' or 'dxdt'")


Term = PairTerm | ParticleTerm
