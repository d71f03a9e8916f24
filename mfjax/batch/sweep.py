"""Sweep specifications: ``KEY=V1,V2,...`` items, their cartesian product, member labels.

A sweep key is a dotted scene field, exactly as ``--set`` takes it (``physics.eos.c0``,
``physics.viscosity.alpha``, ``physics.gravity.1``, ``physics.body.amplitude.0``, …);
whether a key is a traced constant or structure is decided by building the members
(:mod:`mfjax.batch.run`), not by a list kept here, so a new traced field needs no change.
"""
from __future__ import annotations

import itertools
import math
from typing import NamedTuple

from ..errors import ConfigError

FIELD = "--sweep"


class Sweep(NamedTuple):
    """One swept field: ``key`` (dotted scene field) and its ``values`` (floats, in order)."""

    key: str
    values: tuple


def parse_sweep(item: str) -> Sweep:
    """``"physics.eos.c0=20,30,40"`` -> Sweep("physics.eos.c0", (20.0, 30.0, 40.0)).

    Values are finite numbers (ints stay ints, so an integer field such as
    ``geometry.walls.0.layers`` keeps its type). Bad input (no ``=``, empty key, empty
    list or item, a non-numeric or non-finite value) raises ConfigError naming the item."""
    if not isinstance(item, str) or "=" not in item:
        raise ConfigError(FIELD, item, "KEY=V1,V2,... e.g. physics.eos.c0=20,30,40")
    key, _, rest = item.partition("=")
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ConfigError(FIELD, item, "a dotted scene field as KEY, e.g. physics.eos.c0")
    parts = [p.strip() for p in rest.split(",")]
    if not rest.strip() or any(not p for p in parts):
        raise ConfigError(f"{FIELD} {key}", rest, "a comma-separated list of numbers, none empty")
    vals = []
    for p in parts:
        try:
            v = int(p)
        except ValueError:
            try:
                v = float(p)
            except ValueError:
                raise ConfigError(f"{FIELD} {key}", p, "a number (int or float)") from None
        if not math.isfinite(v):
            raise ConfigError(f"{FIELD} {key}", p, "a finite number")
        vals.append(v)
    return Sweep(key, tuple(vals))


def parse_sweeps(items) -> tuple:
    """Sweeps from ``--sweep`` items; a key given twice raises ConfigError."""
    sw = tuple(parse_sweep(s) for s in items)
    keys = [s.key for s in sw]
    for k in keys:
        if keys.count(k) > 1:
            raise ConfigError(FIELD, k, "each key once (list all its values in one item)")
    return sw


def members(sweeps) -> list:
    """The cartesian product: one ``{key: value}`` override dict per member, the last
    sweep varying fastest."""
    if not sweeps:
        raise ConfigError(FIELD, [], "at least one KEY=V1,V2,... item")
    keys = [s.key for s in sweeps]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(s.values for s in sweeps))]


def label(member: dict) -> str:
    """``"physics.eos.c0=20, physics.viscosity.alpha=0.05"`` (for tables and messages)."""
    return ", ".join(f"{k}={v:g}" for k, v in member.items())
