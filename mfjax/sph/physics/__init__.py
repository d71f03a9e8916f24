"""Composable SPH rate terms: the protocol (:mod:`.base`) and one module per built-in
term. :func:`builtin_terms` is the static term list of a config; callers append their
own terms (``make_rates(..., extra_terms=...)``, ``make_step(..., extra_terms=...)``)."""
from __future__ import annotations

from . import (body_force, continuity, delta_sph, pressure, repulsion, viscosity, wall_shear,
               xsph)
from .base import ADDS, COLUMNS, Pair, PairTerm, Particle, ParticleTerm

#: the built-in term factories in evaluation order (each make(cfg) -> term or None)
BUILTIN = (continuity.make, pressure.make, viscosity.make_monaghan, viscosity.make_laminar,
           wall_shear.make,
           repulsion.make_particles, delta_sph.make, xsph.make, repulsion.make_lines,
           body_force.make)


def builtin_terms(cfg) -> tuple:
    """The terms ``cfg`` (SPHConfig) switches on, in evaluation order."""
    return tuple(t for t in (f(cfg) for f in BUILTIN) if t is not None)


def term_list(cfg, extra_terms=()) -> tuple:
    """Built-in terms of ``cfg`` followed by ``extra_terms``; names must be unique and the
    columns a term reads must exist in this config (ConfigError otherwise)."""
    from ...errors import ConfigError

    out = builtin_terms(cfg) + tuple(extra_terms or ())
    names = [t.name for t in out]
    for t in out:
        if not isinstance(t, (PairTerm, ParticleTerm)):
            raise ConfigError("extra_terms", repr(t), "PairTerm or ParticleTerm objects")
        if names.count(t.name) > 1:
            raise ConfigError("extra_terms", t.name, f"a name not already used in {names}")
        reads = getattr(t, "reads", ())
        if "c" in reads and "monaghan" not in cfg.viscosity:
            raise ConfigError(f"term {t.name}: reads", "c",
                              "columns available without Monaghan viscosity (no 'c')")
        if "grho" in reads and cfg.delta_sph != "antuono":
            raise ConfigError(f"term {t.name}: reads", "grho",
                              "columns available without delta_sph = 'antuono' (no 'grho')")
    return out


__all__ = ["Pair", "Particle", "PairTerm", "ParticleTerm", "ADDS", "COLUMNS", "BUILTIN",
           "builtin_terms", "term_list"]
