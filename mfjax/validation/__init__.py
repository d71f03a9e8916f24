"""Registry of named validation cases (``mfjax validate NAME``).

A case is a function ``run(quick: bool = False) -> CaseResult`` registered with
:func:`register`. Each case lives in its own module under ``mfjax/validation/cases/`` and is
imported lazily by name, so ``mfjax validate hydrostatic`` pays only for that case.

``CaseResult.to_json()`` is the object printed by ``mfjax validate NAME --json``:
``{"case", "reference", "metrics", "thresholds", "passed", "wall_s", "n_particles"}``.
``passed`` is derived: every metric that has a threshold must satisfy it (metrics whose
name ends in ``_min`` must be >= their threshold, all others <=).
"""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field
from typing import Callable

# name -> module under mfjax.validation.cases that registers it
CASE_MODULES: dict[str, str] = {
    "hydrostatic": "hydrostatic",
    "dam_break": "dam_break",
    "elliptical_drop": "elliptical_drop",
    "poiseuille": "channel_flows",
    "couette": "channel_flows",
    "timoshenko": "timoshenko",
    "cantilever_vibration": "cantilever_vibration",
    "patch_test": "patch_test",
    "edge_crack": "fracture_sif",
    "inclined_crack": "fracture_sif",
    "j_path": "fracture_sif",
    "crack_growth": "crack_growth",
    "dam_reservoir_rigid": "dam_reservoir_rigid",
    "din19700_dam": "din19700_dam",
    "calibrate_tait": "calibrate",
    "calibrate_viscosity": "calibrate",
    "calibrate_kic": "calibrate",
    "calibrate_dam": "calibrate",
    "dam_crack": "dam_crack",
    "dam_reservoir": "dam_reservoir",
    "dam_reservoir_izone": "dam_reservoir_izone",
}

_REGISTRY: dict[str, Callable] = {}


@dataclass
class CaseResult:
    case: str
    reference: str
    metrics: dict
    thresholds: dict
    n_particles: int
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)  # tables/series for docs and figures

    @property
    def passed(self) -> bool:
        for name, thr in self.thresholds.items():
            val = self.metrics.get(name)
            if val is None or val != val:  # missing or NaN
                return False
            if name.endswith("_min"):
                if val < thr:
                    return False
            elif val > thr:
                return False
        return True

    def to_json(self) -> dict:
        return {"case": self.case, "reference": self.reference,
                "metrics": {k: float(v) for k, v in self.metrics.items()},
                "thresholds": {k: float(v) for k, v in self.thresholds.items()},
                "passed": bool(self.passed), "wall_s": float(self.wall_s),
                "n_particles": int(self.n_particles)}


def register(name: str):
    """Decorator: register ``fn(quick=False) -> CaseResult`` under ``name``."""

    def deco(fn):
        _REGISTRY[name] = fn
        return fn

    return deco


def list_cases() -> list[str]:
    return sorted(CASE_MODULES)


def run_case(name: str, quick: bool = False) -> CaseResult:
    """Run a registered case, timing it; unknown names raise ValueError listing the allowed."""
    if name not in CASE_MODULES:
        raise ValueError(f"validation case {name!r} is unknown: allowed {list_cases()}")
    importlib.import_module(f"mfjax.validation.cases.{CASE_MODULES[name]}")
    t0 = time.perf_counter()
    res = _REGISTRY[name](quick=quick)
    res.wall_s = time.perf_counter() - t0
    return res
