"""Checkpoint schedules for differentiated scans: the reverse-mode memory of long rollouts.

Reverse mode through ``lax.scan`` stores every step's residuals (the intermediates the
backward pass needs): memory ∝ n·R, R = residual bytes of one step (about 65 MB per step for
a 4.9k-particle float64 dam break, so 400 steps ask 26 GB). Nested checkpointing
(Griewank & Walther 2000, "Algorithm 799: revolve", ch. 3 of *Evaluating Derivatives*;
the √n two-level scheme is Chen et al. 2016) trades memory for recomputation:

    blocks = (b1, b2, ..., bL), b1 > b2 > ... >= 1

level 1 scans chunks of b1 steps, each under ``jax.checkpoint`` (only its input carry is
stored); inside a chunk, level 2 scans chunks of b2 steps, checkpointed again, and so on;
the innermost b_L steps are a plain scan. Reverse mode then holds

    M = S · (⌈n/b1⌉ + ⌈b1/b2⌉ + ... + ⌈b_{L-1}/b_L⌉) + b_L · R          (S = carry bytes)

and runs the forward pass L + 1 times in all. ``blocks = (k,)`` is the classical
"checkpoint every k steps" (M = (n/k)·S + k·R); ``()`` a plain scan (M = n·R). With b_L = 1
the residuals of a single step are live at a time, and M grows like L·n^(1/L)·S: a
5000-step rollout needs ~140 stored carries with two levels, ~50 with three.

:func:`plan` picks the schedule with the fewest recomputations whose M fits a budget
(default: four times the reverse footprint of one step, 4·(R + 2S) — so the gradient's
peak stays a small multiple of the forward run's, whatever n); :func:`scan_steps` runs
it; :func:`carry_bytes` / :func:`residual_bytes` measure S and R from shapes alone
(``jax.eval_shape``, nothing is computed).
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import jax

__all__ = ["Plan", "plan", "scan_steps", "memory", "carry_bytes", "residual_bytes",
           "normalise_blocks"]


class Plan(NamedTuple):
    """A checkpoint schedule: ``blocks`` (outer→inner chunk lengths), its estimated
    reverse-mode memory ``memory`` [bytes] (stored carries + live residuals, without the
    runtime and the forward state), ``passes`` forward evaluations per gradient
    (1 + levels), and the inputs ``carry_bytes`` S, ``residual_bytes`` R, ``n_steps``."""

    blocks: tuple
    memory: int
    passes: int
    carry_bytes: int
    residual_bytes: int
    n_steps: int

    def describe(self) -> str:
        from .scenes.preflight import fmt_bytes

        lv = len(self.blocks)
        kind = ("no checkpointing" if lv == 0 else
                f"{lv}-level checkpointing, chunks {'/'.join(map(str, self.blocks))}")
        return (f"{self.n_steps} steps, {kind}: ~{fmt_bytes(self.memory)} for the reverse "
                f"pass (carry {fmt_bytes(self.carry_bytes)}, one step's residuals "
                f"{fmt_bytes(self.residual_bytes)}), {self.passes} forward passes")


def _nbytes(tree) -> int:
    return int(sum(math.prod(a.shape) * jax.numpy.dtype(a.dtype).itemsize
                   for a in jax.tree_util.tree_leaves(tree)))


def _abstract(tree):
    return jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype), tree)


def carry_bytes(carry) -> int:
    """S: bytes of a scan carry (arrays, tracers or ShapeDtypeStructs)."""
    return _nbytes(_abstract(carry))


def residual_bytes(step: Callable, carry) -> int:
    """R: bytes of the residuals reverse mode stores for one ``step(carry) -> carry``
    (the leaves of the ``jax.vjp`` closure, from shapes: ``jax.eval_shape``)."""
    res = jax.eval_shape(lambda c: jax.vjp(step, c)[1], _abstract(carry))
    return _nbytes(res)


def normalise_blocks(blocks, n_steps: int) -> tuple:
    """Blocks clipped to n_steps, strictly decreasing, >= 1 (duplicates dropped)."""
    out = []
    for b in blocks:
        b = min(int(b), int(n_steps))
        if b >= 1 and (not out or b < out[-1]):
            out.append(b)
    return tuple(out)


def memory(n_steps: int, blocks, S: int, R: int) -> int:
    """M of the module docstring for ``blocks`` (after :func:`normalise_blocks`)."""
    blocks = normalise_blocks(blocks, n_steps)
    if not blocks:
        return int(n_steps * R)
    stored = math.ceil(n_steps / blocks[0])
    for a, b in zip(blocks, blocks[1:]):
        stored += math.ceil(a / b)
    return int(stored * S + blocks[-1] * R)


def _candidates(n: int, S: int, R: int, levels: int, top: int | None):
    """Schedules with ``levels`` levels (geometric chunk ratios; innermost chunk 1 or the
    one balancing S against R), the first chunk fixed to ``top`` when given."""
    n = max(int(n), 1)
    S, R = max(S, 1), max(R, 1)
    inners = {1, max(1, round(math.sqrt(n * S / R)))} if levels == 1 else {1}
    if levels >= 2:
        inners |= {max(1, round(S / R * k)) for k in (1, 2, 4)}
    for bl in sorted(inners):
        if levels == 1:
            yield (top,) if top else (bl,)
            continue
        if top:  # fixed outer chunk: the levels below split it geometrically
            span, lv, head = top, levels - 1, (top,)
        else:
            span, lv, head = n, levels, ()
        r = max(span / bl, 1.0) ** (1.0 / lv)
        bs = [max(bl, round(bl * r ** (lv - i))) for i in range(1, lv)] + [bl]
        yield head + tuple(bs)


def plan(n_steps: int, S: int, R: int, budget: int | None = None, *, top: int | None = None,
         max_levels: int = 4) -> Plan:
    """The schedule with the fewest forward passes whose memory fits ``budget`` [bytes]
    (default 4·(R + 2S)); the least memory among those with as many levels when none fits
    (the caller compares :attr:`Plan.memory` with what it has). ``top``: a fixed
    outermost chunk length (e.g. the steps of one output frame)."""
    n = int(n_steps)
    budget = 4 * (R + 2 * S) if budget is None else int(budget)
    best = None
    for lv in range(0 if top is None else 1, max_levels + 1):
        cands = [()] if lv == 0 else [normalise_blocks(b, n) for b in _candidates(n, S, R, lv, top)]
        for b in cands:
            m = memory(n, b, S, R)
            p = Plan(b, m, 1 + len(b), int(S), int(R), n)
            if best is None or (m <= budget and (best.memory > budget or p.passes < best.passes
                                                  or (p.passes == best.passes and m < best.memory))) \
                    or (best.memory > budget and m < best.memory):
                best = p
        if best is not None and best.memory <= budget:
            return best
    return best


def scan_steps(step: Callable, carry, n_steps: int, blocks=()):
    """``step`` applied ``n_steps`` times to ``carry`` under the nested checkpoint
    schedule ``blocks`` (a remainder chunk, n mod b, is one more checkpointed chunk of the
    same inner structure). Same values as a plain scan; only reverse-mode memory differs."""
    n = int(n_steps)
    if n <= 0:
        return carry
    blocks = normalise_blocks(blocks, n)
    if not blocks:
        return jax.lax.scan(lambda c, _: (step(c), None), carry, None, length=n)[0]
    b, rest = blocks[0], blocks[1:]
    q, r = divmod(n, b)

    @jax.checkpoint
    def chunk(c):
        return scan_steps(step, c, b, rest)

    if b == 1 and not rest:  # one checkpointed step: the step itself is the chunk
        chunk = jax.checkpoint(step)
    carry = jax.lax.scan(lambda c, _: (chunk(c), None), carry, None, length=q)[0]
    if r:
        carry = jax.checkpoint(lambda c: scan_steps(step, c, r, rest))(carry)
    return carry
