"""SPH ↔ EFG coupling (seed ch. 5).

- :mod:`.interface` — the EFG side of the wetted face: the fluid pressure at the face's
  boundary Gauss points as nodal forces (:func:`traction_force`, 5.3/5.7/5.9), the face
  displacement and velocity at particle positions (:func:`make_face_kinematics`), and the
  interface force balance (:func:`force_balance`, :func:`fluid_resultant`,
  :func:`solid_resultant`). Set up with :func:`build_wetted_face`.
- :mod:`.sampling` — the fluid pressure at points on a wall (5.7) by a linear MLS fit
  (:func:`make_face_sampler`, :func:`face_pressure`).
- :mod:`.staggered` — the staggered SPH ↔ EFG cycle (Abb. 5.2–5.4): :class:`CoupledModel`,
  :class:`CoupledParams`, :class:`CoupledState`, :func:`make_cycle`, :func:`make_rollout`,
  :func:`simulate_coupled` (through the shared host loop :func:`mfjax.runloop.run_chunks`);
  a scene builds it with :func:`mfjax.scenes.coupled.build_coupled`.
- :mod:`.interaction` — the seed's simplified variant (virtual boundary line + interaction
  zone, 5.8–5.10), ``variant = "interaction_zone"``, dispatched to by :mod:`.staggered`.
- :mod:`.gradients` — jax.grad vs central differences through the coupled rollout (§5).
- :mod:`.din19700` — DIN 19700 checks on horizontal sections of a gravity dam (section
  resultants, eccentricity, open joint, principal compressive stress, sliding).
"""
from .interface import (FaceKinematics, ForceBalance, WettedFace, build_wetted_face,
                        fluid_resultant, force_balance, make_face_kinematics, solid_resultant,
                        traction_force)
from .sampling import face_pressure, make_face_sampler
from .staggered import (CoupledModel, CoupledParams, CoupledState, make_cycle, make_rollout,
                        simulate_coupled)

__all__ = ["FaceKinematics", "ForceBalance", "WettedFace", "build_wetted_face",
           "fluid_resultant", "force_balance", "make_face_kinematics", "solid_resultant",
           "traction_force", "face_pressure", "make_face_sampler", "CoupledModel",
           "CoupledParams", "CoupledState", "make_cycle", "make_rollout", "simulate_coupled"]
