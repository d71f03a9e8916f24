"""Fit loop, Gauss–Newton covariance and the up-front memory check of a calibration.

Two optimisers over the transformed variables z (each parameter's log / bounded
transform, :class:`mfjax.calibrate.model.ParamSpec`):

- ``gauss_newton`` (default): Levenberg–Marquardt (Marquardt 1963, scaled damping
  diag(JᵀJ)) on the residuals r(z): the Jacobian J [m, p] comes from forward mode
  (``jax.jacfwd``, p tangents through one rollout, no stored history), a step solves
  (JᵀJ + λ diag JᵀJ) δ = −Jᵀr; a step that does not lower the loss raises λ ×4 and is
  retried, an accepted one lowers it ÷3; a step is shortened to at most
  :data:`MAX_STEP` in every transformed variable (a trust region: a weakly determined
  constant cannot jump into the flat end of its logistic transform). One iteration = one
  accepted step; each trial costs one forward-mode evaluation (residuals and J together).
  Stops: a step below ``tol``, a relative loss decrease below :data:`FTOL`, or a loss
  below :data:`LOSS_FLOOR` × the stage's start (an exact fit at round-off, where every
  further trial would be rejected at the cost of a rollout).
- ``adam``: optax.adam on L(z) = ½ Σ r² with ``jax.value_and_grad`` — reverse mode through
  the nested-checkpoint rollout (:mod:`mfjax.remat`).

At the optimum the Gauss–Newton / Fisher approximation of the covariance of the physical
parameters θ is

    C = s² (J_θᵀ J_θ)⁻¹,  J_θ = J_z · diag(dz/dθ),  s² = Σ r² / (m − p)

(residual variance from the fit, as scipy's curve_fit with absolute_sigma=False; with
weights 1/σ² of the true noise s² ≈ 1). A problem whose weights are 1/σ² of declared
measurement σ (``problem.absolute_sigma``: every signal has ``sigma``) uses s² = 1 — the
only definition for a single datum (m = p, no residual variance; otherwise NaN).
Standard errors √C_kk, correlations C_kl/(σ_k σ_l).

Before the first evaluation the compiled program's memory (XLA ``memory_analysis``:
arguments, outputs and temporaries) is compared with the available memory
(:func:`mfjax.scenes.preflight.available_memory`) or ``max_memory``; a gradient that cannot
fit is refused with the estimate (ConfigError naming ``calibration``).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError, SimulationError, Status

STAGE_TOL, STAGE_FTOL = 1e-4, 1e-4  # looser ends of the earlier continuation stages
FTOL = 1e-10  # stop when an accepted step lowers the loss by less than this fraction
# stop when the loss fell below this fraction of the loss at the start of the stage: the
# residuals are then at ~1e-9 of their start, round-off of a model that fits exactly (data
# made by the model); further trials only compare round-off and each costs a rollout
LOSS_FLOOR = 1e-18
MAX_STEP = 1.0  # largest Gauss–Newton step in any transformed variable (trust region)


@dataclass
class FitResult:
    """Outcome of :func:`fit`: ``values`` {name: θ}, ``start`` {name: θ0}, ``stderr``
    {name: σ}, ``correlation`` [p, p], ``covariance`` [p, p], ``loss`` (½ Σ r²),
    ``history`` [{iteration, loss, values, lambda?}], ``iterations`` (Jacobians or
    gradient steps), ``evaluations`` (rollouts), ``converged`` and ``reason``,
    ``residuals`` r [m] at the fit, ``memory`` {label: bytes}, ``wall_s``."""

    names: list
    values: dict
    start: dict
    stderr: dict
    correlation: np.ndarray
    covariance: np.ndarray
    loss: float
    history: list
    iterations: int
    evaluations: int
    converged: bool
    reason: str
    residuals: np.ndarray
    z: np.ndarray
    memory: dict = field(default_factory=dict)
    wall_s: float = 0.0


def compiled_bytes(compiled) -> int | None:
    """Arguments + outputs + temporaries of a compiled XLA program (None if unknown)."""
    try:
        m = compiled.memory_analysis()
        return int(m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes
                   - m.alias_size_in_bytes)
    except Exception:  # a backend without memory analysis
        return None


def check_memory(nbytes: int | None, what: str, max_memory=None, plan=None) -> None:
    """ConfigError when ``nbytes`` exceeds ``max_memory`` or the available memory."""
    from ..scenes.preflight import available_memory, fmt_bytes, parse_memory

    if nbytes is None:
        return
    lim = parse_memory(max_memory) if max_memory is not None else None
    avail, src = available_memory()
    cap, cap_src = (lim, "--max-memory") if lim is not None else (avail, src)
    if cap is not None and nbytes > cap:
        extra = f"; checkpoint plan: {plan.describe()}" if plan is not None else ""
        raise ConfigError("calibration", f"{what} needs ~{fmt_bytes(nbytes)}",
                          f"at most the {cap_src} ({fmt_bytes(cap)}): shorten the window "
                          f"(--window), coarsen resolution.dx or fit fewer constants{extra}")


def _levenberg_marquardt(call, z, r, J, loss, it, iterations, tol, ftol, record):
    """LM iterations from (z, r, J) until converged or ``iterations`` in all; returns
    (z, r, J, loss, it, evaluations, converged, reason)."""
    lam, n_eval = 1e-3, 0
    converged, reason = False, f"iteration limit ({iterations})"
    floor = LOSS_FLOOR * loss
    while it < iterations:
        g = J.T @ r
        A = J.T @ J
        D = np.diag(np.maximum(np.diag(A), 1e-300))
        accepted = False
        for _ in range(12):  # λ up to 4^12 ≈ 1.7e7 × the last: a steepest-descent crawl
            try:
                dz = -np.linalg.solve(A + lam * D, g)
            except np.linalg.LinAlgError:
                lam *= 4
                continue
            # trust region in the transformed variables: at most a factor e (log) or one
            # logit unit per step, so a weakly determined constant cannot jump into a
            # saturated end of its bounded transform
            big = float(np.max(np.abs(dz)))
            if big > MAX_STEP:
                dz = dz * (MAX_STEP / big)
            z_new = z + dz
            r_new, J_new, _ = call("jac", z_new)
            n_eval += 1
            r_new, J_new = np.asarray(r_new), np.asarray(J_new)
            loss_new = 0.5 * float(r_new @ r_new)
            if np.isfinite(loss_new) and loss_new <= loss:
                accepted = True
                break
            lam *= 4
        if not accepted:
            return z, r, J, loss, it, n_eval, True, "no step lowers the loss (a minimum to round-off)"
        small = bool(np.all(np.abs(dz) <= tol * (1 + np.abs(z))))
        flat = loss - loss_new <= ftol * loss
        z, r, J, loss = z_new, r_new, J_new, loss_new
        lam = max(lam / 3, 1e-12)
        it += 1
        record(it, loss, z, lam)
        if small:
            return z, r, J, loss, it, n_eval, True, f"step below tol = {tol:g}"
        if loss <= floor:
            return z, r, J, loss, it, n_eval, True, (f"loss below {LOSS_FLOOR:g} × its start "
                                                     "(residuals at round-off)")
        if flat:
            return z, r, J, loss, it, n_eval, True, f"relative loss decrease below {ftol:g}"
    return z, r, J, loss, it, n_eval, converged, reason


def compile_program(residuals_of, kind: str, p: int, m: int):
    """AOT-compile ``residuals_of(z, D, SW) -> (r, aux)`` as "jac" (r, J, aux) or "vg"
    (½Σr², ∇, r, aux) for p parameters and m data."""
    zs = jax.ShapeDtypeStruct((p,), jnp.float64)
    ds = jax.ShapeDtypeStruct((m,), jnp.float64)
    if kind == "jac":
        def f(z, D, SW):
            (r, aux), J = _jac_with_aux(lambda zz: residuals_of(zz, D, SW), z)
            return r, J, aux
    else:
        def f(z, D, SW):
            return _loss_and_grad(lambda zz: residuals_of(zz, D, SW), z)
    return jax.jit(f).lower(zs, ds, ds).compile()


def fit(problem, *, iterations: int = 50, optimizer: str = "gauss_newton",
        learning_rate: float = 0.05, tol: float = 1e-9, progress=None, max_memory=None,
        max_reallocations: int = 4, stages: int = 4, start_grid: int = 0) -> FitResult:
    """Minimise ½ Σ r(z)² of ``problem`` (:class:`mfjax.calibrate.model.Problem`).
    ``progress(line)`` receives one line per iteration (an object with an
    ``iteration(it, total, loss, values)`` method, e.g.
    :class:`mfjax.io.progress.IterationProgress`, gets those calls instead); ``stages``: time-window
    continuation stages of gauss_newton (1: the whole record at once); ``start_grid``
    n > 1: start from the best of the start and an n^p lattice over the box."""
    from ..errors import require

    require(optimizer in ("gauss_newton", "adam"), "calibration.optimizer", optimizer,
            "'gauss_newton' or 'adam'")
    require(int(iterations) >= 1, "calibration.iterations", iterations, ">= 1")
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    names = [p.name for p in problem.params]
    mem = {}

    def call(kind, z):
        out = problem.evaluate(kind, z, max_reallocations, say)
        return out[:-1] + (out[-1],)

    for kind in ("jac",) + (("vg",) if optimizer == "adam" else ()):
        prog = problem.program(kind)
        label = "jacobian (forward mode)" if kind == "jac" else "gradient (reverse mode)"
        mem[label] = compiled_bytes(prog)
        check_memory(mem[label], "the residual Jacobian" if kind == "jac" else "the gradient",
                     max_memory, getattr(problem, "plan", None))
    plan = getattr(problem, "plan", None)
    say(f"compiled in {time.perf_counter() - t0:.1f} s"
        + (f"; {plan.describe()}" if plan is not None else ""))
    z = np.asarray(problem.z0, np.float64).copy()
    hist = []
    n_eval = 0
    converged, reason = False, f"iteration limit ({iterations})"

    bar = getattr(progress, "iteration", None)  # a progress bar (mfjax.io.progress)

    def record(it, loss, z, **kw):
        vals = problem.x_of(z)
        hist.append({"iteration": it, "loss": float(loss), "values": vals, **kw})
        if bar is not None:
            bar(it, int(iterations), float(loss), vals)
        else:
            say(f"iter {it:3d}  loss {loss:.6e}  " + "  ".join(f"{k} = {v:.6g}"
                                                              for k, v in vals.items()))

    if int(start_grid) > 1:
        # multi-start: the start and a start_grid^p lattice over the box (uniform in the
        # bounded constants' u = (θ − lo)/(hi − lo), ±1 around the start in the others'
        # z), the lowest loss on the whole record is where the optimiser starts. For a
        # non-convex misfit (a mis-phased oscillation, a damping constant at a bound)
        # this picks the basin; the lattice costs start_grid^p rollouts, reported as
        # evaluations, not iterations.
        import itertools

        n = int(start_grid)
        axes = []
        for i, pp in enumerate(problem.params):
            if pp.transform == "bounded":
                u = (np.arange(n) + 0.5) / n
                axes.append(np.log(u / (1 - u)))
            else:
                axes.append(z[i] + np.linspace(-1.0, 1.0, n))
        best_z, best_l = z.copy(), None
        for cand in itertools.chain([tuple(z)], itertools.product(*axes)):
            rr = np.asarray(call("jac", np.asarray(cand))[0])
            n_eval += 1
            ll = 0.5 * float(rr @ rr)
            if np.isfinite(ll) and (best_l is None or ll < best_l):
                best_z, best_l = np.asarray(cand, np.float64), ll
        say(f"start grid {n}^{len(axes)}: best start " + ", ".join(
            f"{k} = {v:.6g}" for k, v in problem.x_of(best_z).items()) + f" (loss {best_l:.6e})")
        z = best_z
    if optimizer == "gauss_newton":
        # time-window continuation: stage k of K fits the samples with t <= t_max / 2^(K−k)
        # (weights of later samples 0, same compiled program), so the phase of an
        # oscillatory record (acoustic waves: their period is set by c0) is matched from
        # the start of the record on — where a wrong c0 shows as a wrong arrival time, not
        # yet as a wrong cycle — and a start far off does not lock onto a wrong minimum
        # (e.g. maximal damping α that flattens a mis-phased oscillation)
        D_all, SW_all = problem.holder["data"]
        t_s = problem.sample_times
        t_max = float(t_s.max())
        it = 0
        try:
            for k in range(1, int(stages) + 1):
                last = k == int(stages)
                mask = t_s <= t_max / 2.0 ** (int(stages) - k) * (1 + 1e-12)
                if not np.any(mask):
                    continue
                problem.holder["data"] = (D_all, SW_all * jnp.asarray(mask, SW_all.dtype))
                r, J, _ = call("jac", z)
                n_eval += 1
                r, J = np.asarray(r), np.asarray(J)
                loss = 0.5 * float(r @ r)
                if not hist:
                    record(0, loss, z, **{"lambda": 1e-3, "stage": k})
                z, r, J, loss, it, ne, converged, reason = _levenberg_marquardt(
                    call, z, r, J, loss, it, int(iterations), tol if last else STAGE_TOL,
                    FTOL if last else STAGE_FTOL, lambda i, l, zz, lam: record(
                        i, l, zz, **{"lambda": lam, "stage": k}))
                n_eval += ne
                if it >= int(iterations) and not last:
                    problem.holder["data"] = (D_all, SW_all)
                    r, J, _ = call("jac", z)
                    n_eval += 1
                    r, J = np.asarray(r), np.asarray(J)
                    loss = 0.5 * float(r @ r)
                    converged, reason = False, f"iteration limit ({iterations}) in stage {k}"
                    break
        finally:
            problem.holder["data"] = (D_all, SW_all)
    else:
        import optax

        opt = optax.adam(learning_rate)
        state = opt.init(jnp.asarray(z))
        it = 0
        best = (math.inf, z)
        while True:
            loss, g, r, _ = call("vg", z)
            n_eval += 1
            loss = float(loss)
            record(it, loss, z)
            if loss < best[0]:
                best = (loss, z.copy())
            if it >= int(iterations):
                break
            upd, state = opt.update(g, state, jnp.asarray(z))
            z_new = np.asarray(optax.apply_updates(jnp.asarray(z), upd))
            small = bool(np.all(np.abs(z_new - z) <= tol * (1 + np.abs(z))))
            z = z_new
            it += 1
            if small:
                converged, reason = True, f"step below tol = {tol:g}"
                break
        z = best[1]
        r, J, _ = call("jac", z)
        n_eval += 1
        r, J = np.asarray(r), np.asarray(J)
        loss = 0.5 * float(r @ r)
    cov, se, corr = covariance(problem, z, r, J)
    vals = problem.x_of(z)
    return FitResult(names=names, values=vals, start={p.name: p.start for p in problem.params},
                     stderr=dict(zip(names, se.tolist())), correlation=corr, covariance=cov,
                     loss=loss, history=hist, iterations=it, evaluations=n_eval,
                     converged=converged, reason=reason, residuals=r, z=z, memory=mem,
                     wall_s=time.perf_counter() - t0)


def _jac_with_aux(res, z):
    """(r, aux), ∂r/∂z [m, p] by forward mode (``jax.jacfwd``: p tangents, one rollout)."""
    J, out = jax.jacfwd(lambda zz: _dup(res(zz)), has_aux=True)(z)
    return out, J


def _loss_and_grad(res, z):
    """(L, ∇_z L, r, aux) of L = ½ Σ r² for residuals ``res(z) -> (r, aux)``, by reverse mode
    (the adam path of every problem kind)."""
    def L(zz):
        r, aux = res(zz)
        return 0.5 * jnp.sum(r * r), (r, aux)

    (l, (r, aux)), g = jax.value_and_grad(L, has_aux=True)(z)
    return l, g, r, aux


def _dup(out):
    r, aux = out
    return r, (r, aux)


def covariance(problem, z, r, J_z):
    """(C [p, p], σ [p], correlation [p, p]) of the physical parameters (module doc)."""
    m, p = J_z.shape
    Jt = J_z / problem.dx_dz(z)[None, :]  # ∂r/∂θ = ∂r/∂z · dz/dθ
    if getattr(problem, "absolute_sigma", False):
        s2 = 1.0  # weights 1/σ² of declared measurement σ (curve_fit's absolute_sigma)
    elif m > p:
        s2 = float(r @ r) / (m - p)
    else:  # no residual degree of freedom: the noise level cannot be estimated
        s2 = math.nan
    try:
        C = s2 * np.linalg.inv(Jt.T @ Jt)
    except np.linalg.LinAlgError:
        C = np.full((p, p), np.nan)
    se = np.sqrt(np.clip(np.diag(C), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = C / np.outer(se, se)
    return C, se, corr


def print_line(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
