"""The TOML scene schema: declarative field table, validation, typed frozen ``Scene``.

The schema is one nested table (:data:`SCHEMA`) of :class:`Field` descriptions; validation
walks it, so every wrong, missing or unknown key fails at load with a
:class:`mfjax.errors.ConfigError` naming the dotted path (``physics.viscosity.alpha``,
``geometry.fluid[0].hi``), the value and what is allowed. ``docs/scenes.md`` documents the
same table (a test checks that every field is documented there).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from typing import Any

from ..errors import ConfigError

REQUIRED = object()


@dataclass(frozen=True)
class Field:
    """One scene key. kind: float | int | bool | str | name | vec2 | bool2 | strlist | points |
    floatlist | float_or_auto (name: a string safe as a file/folder/HDF5 name, :data:`NAME_RE`); choices for str/strlist; lo/hi bounds (``open_lo``: lo
    excluded) for numbers; doc: one line for docs/scenes.md."""

    kind: str
    default: Any = REQUIRED
    doc: str = ""
    choices: tuple = ()
    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    unit: str = ""
    open_hi: bool = False


F = Field
KERNELS = ("cubic_spline", "wendland_c2")
# names become folder names (mfjax_results/<scene name>) and HDF5 dataset names
# (probes/<name>): letters, digits, _ . + -, not starting with a dot, at most 64 characters
NAME_RE = re.compile(r"[A-Za-z0-9_+\-][A-Za-z0-9_.+\-]{0,63}")
NAME_ALLOWED = ("1-64 characters from letters, digits and _ . + - (not starting with '.'; "
                "no spaces or path separators)")
# the largest magnitude of any number in a scene (SI units): beyond it a value is a slip of
# units or a typo, and products such as ρ0·c0² would overflow float32 (3.4e38)
MAX_ABS = 1e15
# probe names the results already use: /probes/time and the built-in surge-front signal
RESERVED_PROBE_NAMES = ("time", "surge_front")

# name -> table of fields; a key mapping to a dict is a sub-table; "[]" marks an array of
# tables whose items follow the given item table.
SCHEMA: dict = {
    "scene": {
        "name": F("name", doc="scene name (output metadata and the default output folder "
                  "mfjax_results/<name>; letters, digits, _ . + -)"),
        "description": F("str", "", doc="free text"),
    },
    "resolution": {
        "dx": F("float", doc="initial particle spacing", lo=0, open_lo=True, unit="m"),
        "h_over_dx": F("float", 3.0, doc="kernel support radius h divided by dx (h = W's "
                       "support, seed 4.5; Monaghan's smoothing length is h/2); 3.0: a tank "
                       "at rest holds ρ g d within 0.4 % after its lattice rearranges "
                       "(2.6: up to 2.2 % low; docs/validation/hydrostatic_long_run.md)",
                       lo=1, open_lo=True),
        "kernel": F("str", "wendland_c2", doc="SPH kernel", choices=KERNELS),
        "kernel_correction": F("str", "lattice", doc="kernel-gradient correction: lattice "
                               "(∇W scaled by 1/m, m = tr M/2 of M = Σ V x_ji ⊗ ∇W on the "
                               "initial lattice: exact pressure gradient and viscous operator "
                               "there, free) or none", choices=("lattice", "none")),
        "packing": F("str", "cartesian", doc="fluid lattice (hexagonal = seed 4.48)",
                     choices=("cartesian", "hexagonal")),
    },
    "domain": {
        "lo": F("vec2", None, doc="lower corner of the neighbour-grid box (default: particle "
                "bounding box padded by 4h)", unit="m"),
        "hi": F("vec2", None, doc="upper corner of the box (default: as lo)", unit="m"),
        "periodic": F("bool2", [False, False], doc="periodic axes [x, y]"),
    },
    "geometry": {
        "fluid[]": {
            "shape": F("str", doc="fluid body shape", choices=("rectangle", "polygon", "circle")),
            "lo": F("vec2", None, doc="rectangle: lower-left corner", unit="m"),
            "hi": F("vec2", None, doc="rectangle: upper-right corner", unit="m"),
            "vertices": F("points", None, doc="polygon: corner list [[x, y], ...]", unit="m"),
            "centre": F("vec2", [0.0, 0.0], doc="circle: centre", unit="m"),
            "radius": F("float", None, doc="circle: radius", lo=0, open_lo=True, unit="m"),
            "velocity": F("vec2", [0.0, 0.0], doc="uniform initial velocity", unit="m/s"),
            "initial": F("str", "uniform", doc="initial pressure/density field: uniform "
                         "(p = 0, ρ = ρ0), hydrostatic (4.46), elliptical_drop (4.52–4.53: "
                         "v = (−A0 x, A0 y) about the centre, incompressible p)",
                         choices=("uniform", "hydrostatic", "elliptical_drop")),
            "surface_y": F("float", None, doc="hydrostatic: free-surface height (default: top "
                           "of the body)", unit="m"),
            "A0": F("float", 100.0, doc="elliptical_drop: initial strain rate A0", unit="1/s"),
        },
        "walls[]": {
            "shape": F("str", doc="wall shape", choices=("tank", "polyline", "rectangle")),
            "origin": F("vec2", [0.0, 0.0], doc="tank: inner lower-left corner", unit="m"),
            "width": F("float", None, doc="tank: inner width", lo=0, open_lo=True, unit="m"),
            "height": F("float", None, doc="tank: inner height of the side walls", lo=0,
                        open_lo=True, unit="m"),
            "vertices": F("points", None, doc="polyline: vertices [[x, y], ...]", unit="m"),
            "closed": F("bool", False, doc="polyline: join the last vertex to the first"),
            "fluid_side": F("str", None, doc="polyline: side of the fluid (left/right of the "
                            "direction of travel; inside/outside for closed)",
                            choices=("left", "right", "inside", "outside")),
            "lo": F("vec2", None, doc="rectangle: lower-left corner of a solid wall block", unit="m"),
            "hi": F("vec2", None, doc="rectangle: upper-right corner", unit="m"),
            "normal": F("vec2", None, doc="rectangle: unit normal pointing into the fluid"),
            "layers": F("int", 3, doc="wall particle rows (0: boundary line only, for "
                        "repulsion = lj_lines)", lo=0, hi=20),
            "velocity": F("vec2", [0.0, 0.0], doc="prescribed wall velocity (non-zero: a "
                          "moving wall, e.g. the Couette lid)", unit="m/s"),
        },
    },
    "physics": {
        "density": F("str", "continuity", doc="density evolution: continuity (4.51a), "
                     "summation (4.31) or continuity_renormalised (4.51a with the "
                     "M⁻¹-corrected kernel gradient: exact ∇·v for linear v on any "
                     "particle arrangement)",
                     choices=("continuity", "summation", "continuity_renormalised")),
        "gravity": F("vec2", [0.0, -9.81], doc="gravity vector", unit="m/s²"),
        "eos": {
            "kind": F("str", "tait", doc="equation of state (4.12 / linear 4.15)",
                      choices=("tait", "linear")),
            "rho0": F("float", 1000.0, doc="reference density ρ0", lo=0, open_lo=True, unit="kg/m³"),
            "c0": F("float_or_auto", "auto", doc="reference sound speed, or \"auto\" = "
                    "c0_factor·√(2 g H) with H the fluid height (seed 4.20)", lo=0,
                    open_lo=True, unit="m/s"),
            "c0_factor": F("float", 10.0, doc="factor of the automatic c0", lo=0, open_lo=True),
            "gamma": F("float", 7.0, doc="Tait exponent γ", lo=1),
            "p0": F("float", 0.0, doc="background pressure", unit="Pa"),
        },
        "viscosity": {
            "terms": F("strlist", ["monaghan"], doc="viscous terms switched on",
                       choices=("monaghan", "vnr", "laminar")),
            "alpha": F("float", 0.1, doc="Monaghan α_Π (4.21)", lo=0),
            "beta": F("float", 0.0, doc="Monaghan β_Π (4.21)", lo=0),
            "nu": F("float", 0.0, doc="kinematic viscosity of the laminar term (4.17)", lo=0,
                    unit="m²/s"),
            "a1": F("float", 1.0, doc="von Neumann–Richtmyer a1 (4.18)", lo=0),
            "a2": F("float", 1.0, doc="von Neumann–Richtmyer a2 (4.19)", lo=0),
        },
        "xsph": {
            "enabled": F("bool", False, doc="XSPH position correction (4.24–4.26)"),
            "eps": F("float", 0.5, doc="XSPH ε", lo=0, hi=1),
        },
        "delta_sph": {
            "kind": F("str", "none", doc="density diffusion", choices=("none", "molteni", "fourtakas", "antuono")),
            "delta": F("float", 0.1, doc="δ coefficient", lo=0),
        },
        "walls": {
            "pressure": F("str", "adami", doc="wall pressure model: adami = extrapolated from the "
                          "fluid, continuity = dynamic boundary particles (wall density by "
                          "continuity, floored at rho0: walls push, never pull), none",
                          choices=("adami", "continuity", "none")),
            "no_slip": F("bool", False, doc="Adami no-slip ghost velocities in viscous terms"),
            "no_tension": F("bool", False, doc="Adami walls: wall pressure max(p_w, p0), a "
                            "wall pushes but never pulls (continuity walls always floor "
                            "rho_w >= rho0)"),
            "artificial_viscosity": F("bool", True, doc="Monaghan's artificial viscosity also "
                                      "between fluid and wall particles (false: fluid pairs "
                                      "only, walls free-slip for it)"),
            "shear": F("str", "none", doc="wall shear of the fluid–wall pairs: log_law = "
                       "turbulent wall function ρ u*² at the first fluid row (smooth/rough log "
                       "law with physics.viscosity.nu; replaces Π there: needs "
                       "artificial_viscosity = false)", choices=("none", "log_law")),
            "roughness": F("float", 0.0, doc="equivalent sand roughness k_s of the log law "
                           "(0 = smooth), at most dx/2", lo=0, unit="m"),
            "repulsion": F("str", "none", doc="repulsive boundary force (4.27 particles / 4.28 lines)",
                           choices=("none", "lj_particles", "lj_lines")),
            "lj_D": F("float_or_auto", "auto", doc="Lennard-Jones strength D, or \"auto\" = "
                      "2 g H (≈ v_max²)", lo=0, unit="m²/s²"),
            "lj_r0_over_dx": F("float", 1.0, doc="reach r0 / dx when lj_r0 = \"auto\"", lo=0,
                               open_lo=True),
            "lj_r0": F("float_or_auto", "auto", doc="Lennard-Jones reach r0, or \"auto\" = "
                       "lj_r0_over_dx · dx",
                       lo=0, open_lo=True, unit="m"),
        },
        "body": {
            "shape": F("str", "none", doc="prescribed body acceleration a(t) on top of gravity",
                       choices=("none", "constant", "sinusoid", "table")),
            "amplitude": F("vec2", [0.0, 0.0], doc="amplitude of a(t)", unit="m/s²"),
            "frequency": F("float", 0.0, doc="sinusoid frequency", lo=0, unit="Hz"),
            "phase": F("float", 0.0, doc="sinusoid phase", unit="rad"),
            "table_t": F("floatlist", [0.0, 1.0], doc="table: sample times", unit="s"),
            "table_a": F("floatlist", [0.0, 0.0], doc="table: shape samples (× amplitude)"),
            "walls_follow": F("bool", False, doc="moving walls accelerate with a(t)"),
        },
    },
    "time": {
        "t_end": F("float", doc="simulated time span", lo=0, open_lo=True, unit="s"),
        "dt": F("float_or_auto", "auto", doc="time step, or \"auto\" = c_cfl·(h/2)/(1.1·c0 + "
                "v_est) (and the laminar limit)", lo=0, open_lo=True, unit="s"),
        "dt_mode": F("str", "auto", doc="auto (adaptive when dt = \"auto\", fixed when dt is "
                     "given), fixed (checked each step) or adaptive (4.40–4.45, recomputed "
                     "each step)", choices=("auto", "fixed", "adaptive")),
        "integrator": F("str", "leapfrog", doc="time integrator",
                        choices=("leapfrog", "predictor_corrector")),
        "c_cfl": F("float", 0.4, doc="CFL factor (4.45)", lo=0, open_lo=True, hi=1),
        "lambda_visc": F("float", 0.4, doc="viscous safety factor λ1 (4.44)", lo=0, open_lo=True, hi=1),
        "lambda_force": F("float", 0.25, doc="force safety factor λ2 (4.44)", lo=0, open_lo=True, hi=1),
        "dtype": F("str", "float32", doc="SPH floating-point precision", choices=("float32", "float64")),
        "skin": F("float", 0.0, doc="Verlet skin of the neighbour list (< h)", lo=0, unit="m"),
        "capacity_factor": F("float", 1.5, doc="neighbour-grid capacity head-room", lo=1),
    },
    "output": {
        "interval": F("float", None, doc="time between output frames (default t_end/20)",
                      lo=0, open_lo=True, unit="s"),
        "fields": F("strlist", ["x", "v", "rho", "p", "kind"], doc="particle fields per frame",
                    choices=("x", "v", "rho", "p", "kind", "mass")),
        "figures": F("bool", True, doc="write PNG figures"),
        "xdmf": F("bool", True, doc="write results.xdmf next to results.h5"),
    },
    "probes": {
        "surge_front": F("bool", False, doc="record the surge-front position max x of the fluid"),
        "pressure[]": {
            "name": F("name", doc="probe name (letters, digits, _ . + -; not time or "
                      "surge_front)"),
            "position": F("vec2", doc="probe point (Shepard-interpolated pressure, 4.32)", unit="m"),
        },
        "gauge[]": {
            "name": F("name", doc="gauge name (as a probe name)"),
            "x": F("float", doc="abscissa of the vertical gauge line", unit="m"),
            "y_lo": F("float", doc="bottom of the gauge line", unit="m"),
            "y_hi": F("float", doc="top of the gauge line", unit="m"),
            "n_samples": F("int", 100, doc="samples along the line", lo=2, hi=100000),
        },
    },
}

# [calibration]: what `mfjax calibrate` fits and against what (mfjax/calibrate/). The traced
# SPH constants a calibration may fit, each with the scene field that holds its start value
# (mfjax.sph.SPHParams leaves; dt, g and the body record are numerics or vectors, not fitted).
CALIBRATION_PARAMS = {
    "c0": "physics.eos.c0", "gamma": "physics.eos.gamma", "rho0": "physics.eos.rho0",
    "p0": "physics.eos.p0", "alpha": "physics.viscosity.alpha",
    "beta": "physics.viscosity.beta", "a1": "physics.viscosity.a1",
    "a2": "physics.viscosity.a2", "nu": "physics.viscosity.nu", "eps_xsph": "physics.xsph.eps",
    "delta": "physics.delta_sph.delta", "body_freq": "physics.body.frequency",
    "body_phase": "physics.body.phase", "lj_D": "physics.walls.lj_D",
}
# the traced constants of a solid scene (fracture: K_Ic from an arrest length) and of a
# coupled scene (the SPH ones above plus the dam's elastic constants), same role
SOLID_CALIBRATION_PARAMS = {"K_Ic": "solid.growth.K_Ic"}
COUPLED_CALIBRATION_PARAMS = {**CALIBRATION_PARAMS, "E": "solid.material.E",
                              "nu_solid": "solid.material.nu"}


def calibration_params(kind: str) -> dict:
    """{fit name: scene field of its start value} of a scene kind ("sph" | "solid" |
    "coupled")."""
    return {"solid": SOLID_CALIBRATION_PARAMS, "coupled": COUPLED_CALIBRATION_PARAMS}.get(
        kind, CALIBRATION_PARAMS)


_ALL_FIT = tuple(dict.fromkeys([*COUPLED_CALIBRATION_PARAMS, *SOLID_CALIBRATION_PARAMS]))
PROFILE_FIELDS = ("vx", "vy", "p", "rho")
SCHEMA["calibration"] = {
    "fit": F("strlist", [], doc="traced constants to fit (or --fit NAME,NAME)",
             choices=_ALL_FIT),
    "data": F("str", None, doc="data file (CSV or HDF5), relative to the working directory "
              "(or --data FILE)"),
    "window": F("floatlist", None, doc="[t0, t1]: only samples with t0 <= time <= t1 enter "
                "the loss (default: all)", unit="s"),
    "iterations": F("int", 50, doc="optimiser iterations at most", lo=1, hi=100000),
    "optimizer": F("str", "gauss_newton", doc="gauss_newton (Levenberg–Marquardt on the "
                   "residual Jacobian, forward mode) or adam (optax, reverse mode through "
                   "the checkpointed rollout)", choices=("gauss_newton", "adam")),
    "stages": F("int", 4, doc="gauss_newton: time-window continuation, stage k of K fits "
                "the samples up to t_max / 2^(K−k) (1: all at once)", lo=1, hi=20),
    "start_grid": F("int", 0, doc="n > 1: evaluate the start and an n^p lattice over the "
                    "box (uniform between bounds, ±1 in z otherwise) and start from the lowest "
                    "loss (multi-start for non-convex misfits; n^p extra rollouts)", lo=0, hi=50),
    "learning_rate": F("float", 0.05, doc="adam: step in the transformed variables",
                       lo=0, open_lo=True),
    "tol": F("float", 1e-9, doc="stop when a step changes every transformed variable by "
             "less than tol (relative to 1 + |z|)", lo=0),
    "interval": F("float", None, doc="model sampling interval: the model signal is "
                  "interpolated linearly between samples (default output.interval)",
                  lo=0, open_lo=True, unit="s"),
    "dt": F("float_or_auto", "auto", doc="fixed time step of the calibration runs; \"auto\": "
            "the scene's automatic step at the most restrictive bound of the fitted "
            "constants, × 0.9", lo=0, open_lo=True, unit="s"),
    "param[]": {
        "name": F("str", doc="one of calibration.fit", choices=_ALL_FIT),
        "start": F("float", None, doc="start value (default: the scene's value)"),
        "lo": F("float", None, doc="lower bound (or --bounds NAME=LO:HI)"),
        "hi": F("float", None, doc="upper bound"),
        "transform": F("str", "auto", doc="auto: bounded with both bounds, log for a "
                       "positive start without bounds, shifted log with one bound",
                       choices=("auto", "log", "bounded", "identity")),
    },
    "signal[]": {
        "name": F("name", doc="a probe or profile name in the data"),
        "weight": F("float", None, doc="weight w of the signal's squared residuals "
                    "(default 1 / RMS(data)², each signal counts alike)", lo=0, open_lo=True),
        "sigma": F("float", None, doc="measurement standard deviation (weight 1/σ²; "
                   "exclusive with weight)", lo=0, open_lo=True),
    },
    "profile[]": {
        "name": F("name", doc="profile name: the value column of a profile data file"),
        "field": F("str", doc="sampled field (Shepard-interpolated from the fluid, 4.32)",
                   choices=PROFILE_FIELDS),
    },
}

# The solid (EFG elastostatics / fracture) section: a scene with [solid] describes one EFG
# body instead of an SPH run (mfjax/scenes/solid.py runs it). Kept self-contained so that a
# coupled dam–reservoir scene (issue 12) can carry it next to the SPH sections.
SOLID: dict = {
    "h": F("float", doc="EFG node spacing (lattice nodes, background cells of the same "
           "size)", lo=0, open_lo=True, unit="m"),
    "plane": F("str", "strain", doc="plane strain or plane stress (3.38)",
               choices=("strain", "stress")),
    "basis": F("str", "quadratic", doc="MLS polynomial basis (3.4a–c)",
               choices=("linear", "quadratic", "cubic")),
    "alpha": F("float_or_auto", "auto", doc="support scale d_I = α · nodal spacing, or "
               "\"auto\" = the validated value of the basis on lattice nodes: 2 / 3 / 3.5 for "
               "linear / quadratic / cubic (mfjax.fracture.FRACTURE_ALPHA; the EFG default "
               "2.5 leaves singular moment matrices near the edges of a lattice_nodes body)", lo=1,
               open_lo=True, hi=4),
    "modifier": F("str", "visibility", doc="crack treatment of the MLS weights: visibility "
                  "(opaque faces) or diffraction around the tips (6.79)",
                  choices=("visibility", "diffraction")),
    "diffraction_lambda": F("float", 2.0, doc="diffraction exponent λ (6.79)", lo=0,
                            open_lo=True, hi=10),
    "r_sif": F("float_or_auto", "auto", doc="radius of the interaction-integral disc at "
               "each tip, or \"auto\" = 2 h (static runs; growth: the growth loop's "
               "default)", lo=0, open_lo=True, unit="m"),
    "reference": F("str", "none", doc="analytic reference written to metrics.json: "
                   "edge_crack = K_I of a single-edge-cracked strip in tension, σ√(πa) "
                   "F(a/W) (Gross & Srawley; rectangle body, one straight crack from a side "
                   "edge, traction on the top edge)", choices=("none", "edge_crack")),
    "body": {
        "shape": F("str", doc="body outline: rectangle (edges bottom, right, top, left), "
                   "polygon (edges edge0, edge1, ...: edge i joins vertex i to i+1) or dam "
                   "(gravity-dam profile; edges base, downstream, crest, upstream)",
                   choices=("rectangle", "polygon", "dam")),
        "lo": F("vec2", None, doc="rectangle: lower-left corner", unit="m"),
        "hi": F("vec2", None, doc="rectangle: upper-right corner", unit="m"),
        "vertices": F("points", None, doc="polygon: corners [[x, y], ...] (a simple "
                      "polygon, either orientation)", unit="m"),
        "height": F("float", None, doc="dam: height H", lo=0, open_lo=True, unit="m"),
        "crest_width": F("float", None, doc="dam: crest width b", lo=0, open_lo=True,
                         unit="m"),
        "base_width": F("float", None, doc="dam: base width B (the downstream slope "
                        "follows: (B − m_u H − b)/(H − crest_block))", lo=0, open_lo=True,
                        unit="m"),
        "upstream_slope": F("float", 0.0, doc="dam: upstream face slope m_u "
                            "(horizontal/vertical; 0 = vertical)", lo=0),
        "crest_block": F("float", 0.0, doc="dam: height of the vertical downstream face "
                         "below the crest", lo=0, unit="m"),
        "origin": F("vec2", [0.0, 0.0], doc="dam: position of the upstream heel", unit="m"),
    },
    "material": {
        "E": F("float", doc="Young's modulus", lo=0, open_lo=True, unit="Pa"),
        "nu": F("float", doc="Poisson's ratio", lo=-1, open_lo=True, hi=0.5, open_hi=True),
        "rho": F("float", 0.0, doc="density (self-weight with body_force.g)", lo=0,
                 unit="kg/m³"),
    },
    "dynamics": {
        "integrator": F("str", "newmark", doc="time integrator of a dynamic solid "
                        "(coupling.solid = dynamic): newmark = average acceleration (β = ¼, "
                        "γ = ½: no numerical damping; modes with ω Δt ≫ 1 ring undamped) or "
                        "generalized_alpha (Chung & Hulbert 1993: second order, damps the "
                        "unresolved modes to the spectral radius rho_inf)",
                        choices=("newmark", "generalized_alpha")),
        "rho_inf": F("float", 0.8, doc="generalized_alpha: spectral radius ρ∞ at ω Δt → ∞ "
                     "(1: no damping, the average-acceleration solution; 0: the unresolved "
                     "modes are annihilated in one step); α_m = (2ρ∞ − 1)/(ρ∞ + 1), "
                     "α_f = ρ∞/(ρ∞ + 1)", lo=0, hi=1),
    },
    "body_force": {
        "g": F("float", 0.0, doc="gravitational acceleration acting in −y (self-weight "
               "ρ g; needs material.rho > 0)", lo=0, unit="m/s²"),
        "a_h": F("float", 0.0, doc="horizontal ground acceleration in +x (pseudo-static "
                 "inertia −ρ a_h; needs material.rho > 0)", unit="m/s²"),
    },
    "supports[]": {
        "edge": F("str", None, doc="named edge of the body (see body.shape) carrying the "
                  "support"),
        "polyline": F("points", None, doc="or: any polyline [[x, y], ...] on the boundary",
                      unit="m"),
        "point": F("vec2", None, doc="or: a single point (components x, y or xy)", unit="m"),
        "components": F("str", "xy", doc="constrained displacement: x, y, xy (fixed) or n "
                        "(roller: normal displacement only)", choices=("x", "y", "xy", "n")),
        "value": F("vec2", [0.0, 0.0], doc="prescribed displacement ū", unit="m"),
    },
    "loads[]": {
        "edge": F("str", None, doc="named edge of the body carrying the load"),
        "polyline": F("points", None, doc="or: any polyline [[x, y], ...] on the boundary "
                      "(outward normal on the right of the direction of travel)", unit="m"),
        "kind": F("str", "traction", doc="traction (vector t̄), pressure (t̄ = −p n), "
                  "hydrostatic (p = ρ_w g (level − y) below the level, 0 above) or "
                  "westergaard (pseudo-static added hydrodynamic pressure of a ground "
                  "acceleration toward the water, seed 6.100: p = 7/8 ρ_w a √(H (level − y)), "
                  "H = level − bottom)",
                  choices=("traction", "pressure", "hydrostatic", "westergaard")),
        "traction": F("vec2", None, doc="traction: the traction vector t̄", unit="Pa"),
        "pressure": F("float", None, doc="pressure: the pressure p (> 0 pushes on the "
                      "face)", unit="Pa"),
        "level": F("float", None, doc="hydrostatic: water level (y of the free surface)",
                   unit="m"),
        "fluid_density": F("float", 1000.0, doc="hydrostatic: water density ρ_w", lo=0,
                           open_lo=True, unit="kg/m³"),
        "g": F("float", 9.81, doc="hydrostatic: gravitational acceleration", lo=0,
               unit="m/s²"),
        "acceleration": F("float", None, doc="westergaard: ground acceleration toward the "
                          "water a (≥ 0; the solid's body_force.a_h is then −a when the water "
                          "lies on the −x side)", lo=0, unit="m/s²"),
        "bottom": F("float", None, doc="westergaard: reservoir bottom y (default: the lowest "
                    "point of the loaded edge)", unit="m"),
    },
    "cracks[]": {
        "points": F("points", doc="crack polyline [[x, y], ...] (a mouth may start on or "
                    "outside the boundary)", unit="m"),
        "tips": F("str", "auto", doc="which ends are tips: auto (the ends inside the body), "
                  "start, end or both", choices=("auto", "start", "end", "both")),
    },
    "refinement": {
        "radius": F("float_or_auto", "auto", doc="radius of the refined disc at each tip in "
                    "units of h, or \"auto\" = min(3, d/h − 2) with d the tip's distance to "
                    "the boundary (the validated edge-crack setting)", lo=0, open_lo=True),
        "factor": F("int", 4, doc="node spacing in the disc = h / factor (1: no refinement)",
                    lo=1, hi=16),
        "rings": F("int", 0, doc="rings of extra nodes around each tip (Abb. 6.25; 0: none)",
                   lo=0, hi=10),
        "n_theta": F("int", 16, doc="nodes per ring", lo=4, hi=128),
        "ring_factor": F("float", 3.0, doc="ring spacing = (h/factor) / ring_factor", lo=1),
    },
    "growth": {
        "enabled": F("bool", False, doc="quasi-static crack growth (Tab. 6.7): solve, K_I, "
                     "K_II, grow the tips with K_eq ≥ K_Ic by Δa along the MTS angle, repeat"),
        "K_Ic": F("float", None, doc="fracture toughness K_Ic (required with growth)", lo=0,
                  open_lo=True, unit="Pa√m"),
        "da": F("float", None, doc="crack increment Δa (required with growth)", lo=0,
                open_lo=True, unit="m"),
        "max_increments": F("int", 50, doc="stop after this many increments", lo=1,
                            hi=10000),
        "initiation": F("str", "none", doc="none (grow the given cracks) or rankine (seed a "
                        "crack at the point of largest σ_1 once σ_1 ≥ f_t, 6.75)",
                        choices=("none", "rankine")),
        "f_t": F("float", None, doc="rankine: tensile strength f_t", lo=0, open_lo=True,
                 unit="Pa"),
        "a0": F("float", None, doc="rankine: length of the seeded crack", lo=0,
                open_lo=True, unit="m"),
        "window": F("float_or_auto", "auto", doc="reach of the refined zone beyond the tip "
                    "disc (auto = 4 da): the node set, hence the compiled program, is fixed "
                    "while the tips stay inside it; a window covering the whole path means "
                    "one compile", lo=0, unit="m"),
        "friction": F("float", 0.0, doc="Coulomb friction coefficient of closed crack "
                      "faces: a tip with K_I < 0 is closed, MTS acts on K_I = 0 and "
                      "max(abs(K_II) − μ abs(K_I), 0) (sliding-crack model; 0: frictionless contact)", lo=0),
        "kink_fraction": F("float", 0.8, doc="the interaction-integral disc at a tip is at "
                           "most this fraction of the straight part of the crack behind it "
                           "(its auxiliary fields are those of a straight crack; a disc "
                           "across a kink is not the interaction integral)", lo=0, hi=1,
                           open_lo=True, open_hi=True),
        "kink_tol_deg": F("float", 5.0, doc="a direction change sharper than this ends the "
                          "straight part behind a tip (kink_fraction)", lo=0, hi=90,
                          open_lo=True, open_hi=True, unit="deg"),
        "boundary_fraction": F("float", 0.8, doc="the disc is also at most this fraction of "
                               "the tip's distance to the body boundary (free faces and "
                               "supported edges: a disc across it integrates a region that is "
                               "not there)", lo=0, hi=1, open_lo=True, open_hi=True),
        "window_near_boundary": F("str", "none", doc="a refined tip window whose edge would "
                                  "end within 2 h of the body boundary: none (as it is), "
                                  "extend (2 h past the boundary) or shrink (2 h inside it); "
                                  "a thin strip of coarse nodes there has singular moment "
                                  "matrices", choices=("none", "extend", "shrink")),
        "load": F("str", "pseudo_static", doc="pseudo_static (the loads as given, constant: "
                  "the quasi-static loop) or dynamic (mfjax.fracture.dynamic: static "
                  "equilibrium under self-weight and the hydrostatic loads, then from t = 0 "
                  "the ground acceleration body_force.a_h as a step and the face pressure "
                  "history of face_pressure; growth in the time steps of a generalized-α "
                  "run with the consistent mass)", choices=("pseudo_static", "dynamic")),
        "t_end": F("float", 0.2, doc="dynamic: end of the run (the coupled reservoir's far "
                   "wall is felt from 0.2 s on)", lo=0, open_lo=True, hi=10.0, unit="s"),
        "dt": F("float", 5.0e-4, doc="dynamic: time step (≤ da / v_max lets the speed bound "
                "act; the dam's f1 ≈ 33 Hz needs ≤ ~2 ms)", lo=0, open_lo=True, hi=0.01,
                unit="s"),
        "v_max": F("float", 200.0, doc="dynamic: crack speed bound, one increment per "
                   "da / v_max at most (seed §6.2: 200–500 m/s in concrete; below the "
                   "Rayleigh wave speed)", lo=0, open_lo=True, hi=3000.0, unit="m/s"),
        "rho_inf": F("float", 0.6, doc="dynamic: generalized-α spectral radius (as the "
                     "coupled dam's solid.dynamics)", lo=0, hi=1),
        "damping_alpha": F("float", 0.0, doc="dynamic: Rayleigh mass coefficient α of C = "
                           "α M + β K (ξ(ω) = α/(2ω) + βω/2; ξ at two frequencies ω1, ω2: "
                           "α = 2ξω1ω2/(ω1 + ω2), β = 2ξ/(ω1 + ω2))", lo=0, unit="1/s"),
        "damping_beta": F("float", 0.0, doc="dynamic: Rayleigh stiffness coefficient β",
                          lo=0, unit="s"),
        "face_pressure": F("str", "coupled", doc="dynamic: the hydrodynamic pressure on the "
                           "westergaard load's edge — coupled (the history in face_history, "
                           "e.g. the dam_reservoir SPH run), westergaard (its profile "
                           "switched on at t = 0, incompressible) or none",
                           choices=("coupled", "westergaard", "none")),
        "face_history": F("str", "docs/validation/dam_crack_face_pressure.npz",
                          doc="dynamic, coupled: npz with t [nt], y [nq], pd [nt, nq] "
                          "(scripts/dam_crack_face_pressure.py), relative to the repository "
                          "root"),
    },
}
SCHEMA["solid"] = SOLID
# The coupling section (issue 12, seed ch. 5): a scene with the SPH sections, [solid] and
# [coupling] is one coupled fluid–structure run (mfjax/coupling/staggered.py runs it).
COUPLING: dict = {
    "variant": F("str", "hybrid", doc="hybrid: the wall rows behind the wetted face follow "
                 "the EFG displacement and the face pressure (5.7) loads the solid (5.3, 5.9), "
                 "seed §5.2; rigid: the fluid sees a rigid face (the SPH-only path) and the "
                 "solid takes its pressure one way; interaction_zone: the seed's simplified variant "
                 "(5.8–5.10): the face is a virtual line (Lennard-Jones line repulsion 4.28, "
                 "physics.walls.lj_D / lj_r0, moving with the solid), the pressure is sampled "
                 "(5.10, Shepard-normalised) on the line at distance dx from the face "
                 "(mfjax.coupling.interaction; straight face)",
                 choices=("hybrid", "rigid", "interaction_zone")),
    "solid": F("str", "dynamic", doc="dynamic: one time step (M ü + K u = f, 3.50–3.56; "
               "the integrator of solid.dynamics) every cycle; quasi_static: K u = f every cycle",
               choices=("dynamic", "quasi_static")),
    "substeps": F("int", 4, doc="SPH steps per solid update (the staggered cycle, Abb. 5.2–5.4)",
                  lo=1, hi=1000),
    "face_acceleration": F("str", "state", doc="acceleration the hybrid rows carry through a "
                           "cycle (Adami's wall pressure uses it): state = the solid's a_n; "
                           "step_average = the mean acceleration of the coming solid step, "
                           "(v*_{n+1} − v_n)/Δt of a predictor step under the last interface "
                           "load (one extra solve per cycle): at ω Δt ≫ 1 a_n is the "
                           "instantaneous value of modes that average out within the step",
                           choices=("state", "step_average")),
    "initial_acceleration": F("str", "consistent", doc="the dynamic solid's a0: consistent "
                              "(3.53, M a0 = f − K u0) or filtered ((M + κΔt²K) a0 = f − K u0, "
                              "κ = β(1 − α_f)/(1 − α_m), Δt the solid step: second order, the "
                              "modes the step does not resolve start at rest)",
                              choices=("consistent", "filtered")),
    "face": F("str", "upstream", doc="named edge of the solid body wetted by the fluid (dam: "
              "upstream; polygon: edgeI; rectangle: bottom/right/top/left)"),
    "sample_radius": F("float", 3.0, doc="support of the linear MLS fit of the face pressure "
                       "(5.7) in units of resolution.dx", lo=1.5, hi=10),
    "damping_alpha": F("float", 0.0, doc="Rayleigh mass coefficient of the solid (3.52)", lo=0,
                       unit="1/s"),
    "damping_beta": F("float", 0.0, doc="Rayleigh stiffness coefficient of the solid (3.52)",
                      lo=0, unit="s"),
    "probe_heights": F("floatlist", [0.0, 2.0, 4.0, 6.0, 8.0, 10.0], doc="heights above the "
                       "face's lowest point of the face-pressure histories (results.h5 "
                       "/probes/p_face_<h>m)", unit="m"),
}
SCHEMA["coupling"] = COUPLING
SPH_SECTIONS = ("resolution", "domain", "geometry", "physics", "time", "probes")
SPH_ONLY_OUTPUT = ("interval", "fields")  # [output] keys that only an SPH run uses


def _join(prefix, key):
    return f"{prefix}.{key}" if prefix else key


# ---------------------------------------------------------------------------------------
# Typed, frozen scene
# ---------------------------------------------------------------------------------------
def _frozen(name, keys):
    """A frozen dataclass type with the given field names (values validated upstream)."""
    from dataclasses import make_dataclass

    return make_dataclass(name, [(k, Any) for k in keys], frozen=True)


def _table_type(name: str, table: dict):
    keys = []
    for k in table:
        keys.append(k[:-2] if k.endswith("[]") else k)
    return _frozen(name, keys)


def _types(table: dict, prefix: str, out: dict):
    """Dotted table path -> frozen dataclass type, for every (sub-)table of the schema."""
    for k, v in table.items():
        if isinstance(v, dict):
            path = _join(prefix, k[:-2] if k.endswith("[]") else k)
            _types(v, path, out)
            tname = "".join(p.capitalize() for p in path.replace(".", "_").split("_"))
            out[path] = _table_type(tname, v)
    return out


_TYPES = _types(SCHEMA, "", {})


@dataclass(frozen=True)
class Scene:
    """A validated scene. Sections are frozen dataclasses mirroring :data:`SCHEMA`
    (``scene.physics.viscosity.alpha``); arrays of tables are tuples of items.
    ``source`` is the effective scene as TOML text (after overrides), echoed in outputs."""

    scene: Any
    resolution: Any
    domain: Any
    geometry: Any
    physics: Any
    time: Any
    output: Any
    probes: Any
    solid: Any = None  # the [solid] section (EFG body); None in an SPH scene
    calibration: Any = None  # the [calibration] section (mfjax calibrate)
    coupling: Any = None  # the [coupling] section (SPH + solid); None otherwise
    source: str = field(default="", compare=False)
    notices: tuple = field(default=(), compare=False)  # one-line messages for the user

    @property
    def name(self) -> str:
        return self.scene.name

    @property
    def kind(self) -> str:
        """"coupled" for SPH + [solid] + [coupling], "solid" for an EFG body scene
        ([solid]), "sph" otherwise."""
        if self.coupling is not None:
            return "coupled"
        return "sph" if self.solid is None else "solid"

    @property
    def h(self) -> float:
        """SPH (and coupled): kernel support radius [m]; solid: the EFG node spacing [m]."""
        if self.solid is not None and self.coupling is None:
            return self.solid.h
        return self.resolution.dx * self.resolution.h_over_dx


# ---------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------
def _num(path, v, f: Field, integer=False):
    ok = isinstance(v, int) and not isinstance(v, bool) if integer else \
        isinstance(v, (int, float)) and not isinstance(v, bool)
    if not ok or (not integer and not math.isfinite(v)) or abs(v) > MAX_ABS:
        raise ConfigError(path, v, ("an integer" if integer else "a finite number") + _range(f)
                          + f" (|value| <= {MAX_ABS:g})")
    if f.lo is not None and (v < f.lo or (f.open_lo and v == f.lo)):
        raise ConfigError(path, v, ("an integer" if integer else "a number") + _range(f))
    if f.hi is not None and (v > f.hi or (f.open_hi and v == f.hi)):
        raise ConfigError(path, v, ("an integer" if integer else "a number") + _range(f))
    return int(v) if integer else float(v)


def _range(f: Field) -> str:
    parts = []
    if f.lo is not None:
        parts.append(f"{'>' if f.open_lo else '>='} {f.lo:g}")
    if f.hi is not None:
        parts.append(f"{'<' if f.open_hi else '<='} {f.hi:g}")
    s = (" " + " and ".join(parts)) if parts else ""
    return s + (f" [{f.unit}]" if f.unit else "")


def plain(v):
    """Numpy scalars -> Python numbers/bools/strings, numpy arrays and tuples -> lists
    (recursively through dicts and lists), so API callers may pass ``np.float32(0.02)`` or
    ``np.array([0.0, -9.81])``; anything else is left for validation to accept or name."""
    import sys

    np = sys.modules.get("numpy")
    if np is not None:
        if isinstance(v, np.ndarray):
            return plain(v.tolist())
        if isinstance(v, np.generic):
            return v.item()
    if isinstance(v, dict):
        return {k: plain(a) for k, a in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(a) for a in v]
    return v


def _finite(a) -> bool:
    return isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a) \
        and abs(a) <= MAX_ABS


def _value(path: str, v, f: Field):
    k = f.kind
    if v is None:
        return None
    if k == "name":
        if not (isinstance(v, str) and NAME_RE.fullmatch(v)):
            raise ConfigError(path, v, NAME_ALLOWED)
        return v
    if k == "float":
        return _num(path, v, f)
    if k == "int":
        return _num(path, v, f, integer=True)
    if k == "float_or_auto":
        if v == "auto":
            return "auto"
        if isinstance(v, str):
            raise ConfigError(path, v, '"auto" or a number' + _range(f))
        return _num(path, v, f)
    if k == "bool":
        if not isinstance(v, bool):
            raise ConfigError(path, v, "true or false")
        return v
    if k == "str":
        if not isinstance(v, str) or (f.choices and v not in f.choices):
            raise ConfigError(path, v, f"one of {list(f.choices)}" if f.choices else "a string")
        return v
    if k == "vec2":
        if not (isinstance(v, list) and len(v) == 2 and all(_finite(a) for a in v)):
            raise ConfigError(path, v, f"a list of 2 finite numbers [x, y], |x|, |y| <= {MAX_ABS:g}" +
                              (f" [{f.unit}]" if f.unit else ""))
        return tuple(float(a) for a in v)
    if k == "bool2":
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(a, bool) for a in v)):
            raise ConfigError(path, v, "a list of 2 booleans [x, y]")
        return tuple(v)
    if k == "strlist":
        if not (isinstance(v, list) and all(isinstance(a, str) and a in f.choices for a in v)
                and len(set(v)) == len(v)):
            raise ConfigError(path, v, f"a list of distinct names from {list(f.choices)}")
        return tuple(v)
    if k == "floatlist":
        if not (isinstance(v, list) and all(_finite(a) for a in v)):
            raise ConfigError(path, v, f"a list of finite numbers, each |value| <= {MAX_ABS:g}")
        return tuple(float(a) for a in v)
    if k == "points":
        ok = isinstance(v, list) and len(v) >= 2 and all(
            isinstance(p, list) and len(p) == 2 and all(_finite(a) for a in p) for p in v)
        if not ok:
            raise ConfigError(path, v, f"a list of >= 2 points [[x, y], ...], |x|, |y| <= {MAX_ABS:g}" +
                              (f" [{f.unit}]" if f.unit else ""))
        return tuple(tuple(float(a) for a in p) for p in v)
    raise AssertionError(k)


def _validate_table(data, table: dict, path: str, typename: str, given_only: bool = False):
    """Validate one (sub-)table. ``given_only``: check only the keys that are there (no
    missing-field errors, nothing returned) — the first pass of :func:`validate`, so that a
    wrong value is named before a missing partner field is."""
    if not isinstance(data, dict):
        raise ConfigError(path or "<scene>", data, "a TOML table")
    known = {k[:-2] if k.endswith("[]") else k for k in table}
    for k in data:
        if k not in known:
            raise ConfigError(_join(path, k), data[k],
                              f"a known key of [{path or 'scene file'}]: {sorted(known)}")
    vals = {}
    for k, f in table.items():
        if isinstance(f, dict):
            if k.endswith("[]"):
                base = k[:-2]
                items = data.get(base, [])
                if not isinstance(items, list):
                    raise ConfigError(_join(path, base), items, "an array of tables [[...]]")
                vals[base] = tuple(
                    _validate_table(it, f, f"{_join(path, base)}[{i}]", _join(typename, base),
                                    given_only)
                    for i, it in enumerate(items))
            elif not given_only or k in data:
                vals[k] = _validate_table(data.get(k, {}), f, _join(path, k),
                                          _join(typename, k), given_only)
            continue
        p = _join(path, k)
        if given_only:
            if k in data:
                if data[k] is None:
                    raise ConfigError(p, None, "a value")
                _value(p, data[k], f)
            continue
        if k not in data:
            if f.default is REQUIRED:
                raise ConfigError(p, "<missing>", f"a value ({f.doc})" + _range(f))
            v = f.default
            vals[k] = _value(p, v, f) if v is not None else None
        else:
            if data[k] is None:
                raise ConfigError(p, None, "a value")
            vals[k] = _value(p, data[k], f)
    return None if given_only else _TYPES[typename](**vals)


def _need(item, path, shape, *keys):
    for k in keys:
        if getattr(item, k) is None:
            raise ConfigError(f"{path}.{k}", "<missing>", f"a value for shape = {shape!r}")


def _check_cross(sc: Scene):
    """Checks that involve several fields."""
    g = sc.geometry
    if not g.fluid:
        raise ConfigError("geometry.fluid", [], "at least one [[geometry.fluid]] body")
    for i, fl in enumerate(g.fluid):
        p = f"geometry.fluid[{i}]"
        if fl.shape == "rectangle":
            _need(fl, p, fl.shape, "lo", "hi")
            if not (fl.hi[0] > fl.lo[0] and fl.hi[1] > fl.lo[1]):
                raise ConfigError(f"{p}.hi", list(fl.hi), f"> lo = {list(fl.lo)} in both axes")
        elif fl.shape == "polygon":
            _need(fl, p, fl.shape, "vertices")
            if len(fl.vertices) < 3:
                raise ConfigError(f"{p}.vertices", fl.vertices, ">= 3 vertices")
        else:
            _need(fl, p, fl.shape, "radius")
        if fl.initial == "elliptical_drop" and fl.shape != "circle":
            raise ConfigError(f"{p}.initial", fl.initial, "'elliptical_drop' only with shape = 'circle'")
    for i, w in enumerate(g.walls):
        p = f"geometry.walls[{i}]"
        if w.shape == "tank":
            _need(w, p, w.shape, "width", "height")
        elif w.shape == "polyline":
            _need(w, p, w.shape, "vertices")
            if not w.closed and w.fluid_side not in ("left", "right"):
                raise ConfigError(f"{p}.fluid_side", w.fluid_side, "'left' or 'right' for an open polyline")
            if w.closed and w.fluid_side not in (None, "inside", "outside"):
                raise ConfigError(f"{p}.fluid_side", w.fluid_side, "'inside' or 'outside' for a closed polyline")
        else:
            _need(w, p, w.shape, "lo", "hi", "normal")
            if not (w.hi[0] > w.lo[0] and w.hi[1] > w.lo[1]):
                raise ConfigError(f"{p}.hi", list(w.hi), f"> lo = {list(w.lo)} in both axes")
            if abs(math.hypot(*w.normal) - 1.0) > 1e-6:
                raise ConfigError(f"{p}.normal", list(w.normal), "a unit vector")
    d = sc.domain
    if (d.lo is None) != (d.hi is None):
        raise ConfigError("domain.hi" if d.hi is None else "domain.lo", None,
                          "both domain.lo and domain.hi, or neither")
    if d.lo is not None and not (d.hi[0] > d.lo[0] and d.hi[1] > d.lo[1]):
        raise ConfigError("domain.hi", list(d.hi), f"> domain.lo = {list(d.lo)} in both axes")
    if any(d.periodic) and d.lo is None:
        raise ConfigError("domain.lo", None, "an explicit box when an axis is periodic")
    ph = sc.physics
    if ph.delta_sph.kind != "none" and ph.density == "summation":
        raise ConfigError("physics.delta_sph.kind", ph.delta_sph.kind,
                          "'none' with physics.density = 'summation'")
    if ph.walls.repulsion == "lj_lines" and not any(w.shape in ("tank", "polyline") for w in g.walls):
        raise ConfigError("physics.walls.repulsion", "lj_lines",
                          "lj_lines needs at least one tank or polyline wall")
    needs_particles = ph.walls.pressure != "none" or ph.walls.repulsion == "lj_particles"
    if ph.walls.shear != "none":
        if ph.walls.artificial_viscosity:
            raise ConfigError("physics.walls.artificial_viscosity", True,
                              f"false with physics.walls.shear = '{ph.walls.shear}' (the wall "
                              "function replaces Π on the fluid–wall pairs)")
        if not ph.viscosity.nu > 0:
            raise ConfigError("physics.viscosity.nu", ph.viscosity.nu,
                              f"> 0 m²/s with physics.walls.shear = '{ph.walls.shear}' (the "
                              "log law's ν; water 1e-6)")
        if not needs_particles:
            raise ConfigError("physics.walls.shear", ph.walls.shear,
                              "'none' without wall particles (physics.walls.pressure = 'none' "
                              "and repulsion not 'lj_particles')")
    if ph.walls.roughness > 0.5 * sc.resolution.dx:
        raise ConfigError("physics.walls.roughness", ph.walls.roughness,
                          f"0 <= k_s <= dx/2 = {0.5 * sc.resolution.dx:g} m")
    if needs_particles:
        for i, w in enumerate(g.walls):
            if w.layers == 0:
                raise ConfigError(f"geometry.walls[{i}].layers", 0,
                                  ">= 1 unless physics.walls.pressure = 'none' and repulsion "
                                  "is not 'lj_particles'")
    b = ph.body
    if len(b.table_t) != len(b.table_a) or len(b.table_t) < 2:
        raise ConfigError("physics.body.table_a", list(b.table_a),
                          f"as many samples as table_t ({len(b.table_t)}), at least 2")
    if any(t1 <= t0 for t0, t1 in zip(b.table_t, b.table_t[1:])):
        raise ConfigError("physics.body.table_t", list(b.table_t), "strictly increasing times")
    t = sc.time
    if t.skin >= sc.h:
        raise ConfigError("time.skin", t.skin, f"< h = {sc.h:g} m")
    kinds = [("pressure", i, p.name) for i, p in enumerate(sc.probes.pressure)] + \
        [("gauge", i, gg.name) for i, gg in enumerate(sc.probes.gauge)]
    for kind, i, n in kinds:
        if n in RESERVED_PROBE_NAMES:
            raise ConfigError(f"probes.{kind}[{i}].name", n,
                              f"a name other than the built-in signals {list(RESERVED_PROBE_NAMES)}")
    names = [n for _, _, n in kinds]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ConfigError("probes", sorted(dup), "unique probe names")
    for i, gg in enumerate(sc.probes.gauge):
        if gg.y_hi <= gg.y_lo:
            raise ConfigError(f"probes.gauge[{i}].y_hi", gg.y_hi, f"> y_lo = {gg.y_lo}")


def validate(data: dict, source: str = "") -> Scene:
    """Validate a raw scene dict (as parsed from TOML, numpy values allowed) into a
    :class:`Scene`; ``source`` defaults to the validated data written as TOML."""
    from . import checks

    if not isinstance(data, dict):
        raise ConfigError("<scene>", type(data).__name__, "a TOML table")
    data = plain(data)
    known = set(SCHEMA)
    for k in data:
        if k not in known:
            raise ConfigError(k, data[k], f"a known section: {sorted(known)}")
    if "scene" not in data:
        raise ConfigError("scene", "<missing>", "a [scene] table with name = \"...\"")
    # first pass: every value that is given, of either kind of scene, is checked as it
    # stands, so the error names the wrong field rather than a partner missing beside it
    for k in SCHEMA:
        if k in data:
            _validate_table(data[k], SCHEMA[k], k, k, given_only=True)
    if "coupling" in data:
        return _validate_coupled(data, source)
    if "solid" in data:
        return _validate_solid(data, source)
    for req in ("resolution", "time"):
        if req not in data:
            raise ConfigError(req, "<missing>", f"a [{req}] table")
    secs = {k: _validate_table(data.get(k, {}), SCHEMA[k], k, k) for k in SCHEMA
            if k not in ("solid", "coupling")}
    _check_calibration(secs["calibration"])
    if not source:  # every value is a plain TOML type now (validation accepted it)
        from .loader import to_toml

        source = to_toml(data)
    sc = Scene(**secs, source=source)
    _check_cross(sc)
    checks.check_lattice(sc)
    checks.check_polylines(sc)
    checks.check_domain(sc)
    sc, notes = checks.output_schedule(sc)
    return replace(sc, notices=sc.notices + notes) if notes else sc


def _check_calibration(c, kind: str | None = None) -> None:
    """Cross-field checks of [calibration] (names, bounds, window); ``kind`` ("sph",
    "solid"; None: decided later, a coupled scene) limits the fit names to that kind's."""
    if kind is not None:
        allowed = calibration_params(kind)
        for n in c.fit:
            if n not in allowed:
                raise ConfigError("calibration.fit", n, f"a traced constant of a {kind} scene: "
                                  f"{list(allowed)}")
    if c.window is not None:
        if len(c.window) != 2 or not (c.window[1] > c.window[0] >= 0):
            raise ConfigError("calibration.window", list(c.window), "[t0, t1] with 0 <= t0 < t1")
    seen = set()
    for i, pr in enumerate(c.param):
        p = f"calibration.param[{i}]"
        if pr.name not in c.fit:
            raise ConfigError(f"{p}.name", pr.name, f"one of calibration.fit = {list(c.fit)}")
        if pr.name in seen:
            raise ConfigError(f"{p}.name", pr.name, "one [[calibration.param]] per name")
        seen.add(pr.name)
        if pr.lo is not None and pr.hi is not None and not pr.hi > pr.lo:
            raise ConfigError(f"{p}.hi", pr.hi, f"> lo = {pr.lo}")
        if pr.transform == "bounded" and (pr.lo is None or pr.hi is None):
            raise ConfigError(f"{p}.transform", "bounded", "'bounded' with both lo and hi")
    for i, sg in enumerate(c.signal):
        if sg.weight is not None and sg.sigma is not None:
            raise ConfigError(f"calibration.signal[{i}].sigma", sg.sigma,
                              "either weight or sigma, not both")
    for what, items in (("signal", c.signal), ("profile", c.profile)):
        names = [it.name for it in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"calibration.{what}", dup, f"unique {what} names")
def _validate_coupled(data: dict, source: str) -> Scene:
    """A coupled scene: the SPH sections, [solid] and [coupling], each validated as in its
    own kind of scene, then the checks that involve both (mfjax.coupling.model)."""
    from .solid_model import check_solid

    for req in ("resolution", "time", "solid"):
        if req not in data:
            raise ConfigError(req, "<missing>", f"a [{req}] table (a scene with [coupling] "
                              "needs the SPH sections and a [solid] section)")
    sph = {k: v for k, v in data.items() if k not in ("solid", "coupling")}
    sc = validate(sph, source)  # the SPH part, every SPH check
    sol = _validate_table(data["solid"], SCHEMA["solid"], "solid", "solid")
    cpl = _validate_table(data["coupling"], SCHEMA["coupling"], "coupling", "coupling")
    if not source:
        from .loader import to_toml

        source = to_toml(data)
    sc = replace(sc, solid=sol, coupling=cpl, source=source)
    check_solid(sc)
    from .coupled import check_coupling

    check_coupling(sc)
    return sc


def _validate_solid(data: dict, source: str) -> Scene:
    """A solid scene: [scene], [solid] and [output] (figures, xdmf); the SPH sections and
    the SPH-only output keys are refused by name (a coupled SPH + solid scene is not a
    kind of scene yet)."""
    from .solid_model import check_solid

    for k in SPH_SECTIONS:
        if k in data:
            raise ConfigError(k, "<section>", "no SPH section in a solid scene (a scene has "
                              "either SPH sections or a [solid] section)")
    for k in SPH_ONLY_OUTPUT:
        if k in data.get("output", {}):
            raise ConfigError(f"output.{k}", data["output"][k], "no SPH output key in a solid "
                              "scene (it writes one frame per growth increment)")
    secs = {k: _validate_table(data.get(k, {}), SCHEMA[k], k, k)
            for k in ("scene", "output", "solid", "calibration")}
    _check_calibration(secs["calibration"], "solid")
    if not source:
        from .loader import to_toml

        source = to_toml(data)
    sc = Scene(scene=secs["scene"], resolution=None, domain=None, geometry=None, physics=None,
               time=None, output=secs["output"], probes=None, solid=secs["solid"],
               calibration=secs["calibration"], source=source)
    check_solid(sc)
    return sc


def iter_fields(table: dict = SCHEMA, prefix: str = ""):
    """(dotted path, Field) for every leaf of the schema (arrays of tables as ``a.b[].c``)."""
    for k, v in table.items():
        if isinstance(v, dict):
            yield from iter_fields(v, _join(prefix, k))
        else:
            yield _join(prefix, k), v
