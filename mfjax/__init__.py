"""mfjax — differentiable meshfree (SPH, EFG) solvers for hydraulic structures, on JAX.

Precision policy (DESIGN rule 9): float64 is enabled globally at import so that EFG,
fracture and every gradient check run in double precision. SPH chooses its dtype
explicitly per scene (``float32`` for speed where validated, ``float64`` for gradients);
no module relies on JAX's default dtype.
"""
import jax

jax.config.update("jax_enable_x64", True)

# persistent compile cache for library users as for the CLI (MFJAX_NO_CACHE=1: off)
from .cache import enable_compile_cache as _enable_compile_cache  # noqa: E402

_enable_compile_cache()

__version__ = "0.1.0"
