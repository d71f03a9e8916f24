"""jit for the gradient programs of the EFG autodiff-vs-finite-difference tests.

Their cost is XLA compiling a large unrolled MLS program that then runs once or twice
(85-566 nodes: 0.2-12 s of run against 30-55 s of compile, 2026-12-18). At XLA's backend
optimisation level 0 (LLVM's passes skipped; the HLO, and so the computation, is the same)
the compile takes about half as long; the derivative checked against finite differences is
the same to round-off (identical to 8 digits in the measured cases). Only for programs
whose value is checked, not their speed."""
import jax

O0 = {"xla_backend_optimization_level": 0}


def jit_o0(fn, **kw):
    """``jax.jit(fn, **kw)`` compiled at XLA backend optimisation level 0."""
    return jax.jit(fn, compiler_options=O0, **kw)
