"""Step factory, compiled runners and the host run loop of the SPH solver.

- ``make_step(cfg, spec) -> step(state, cache, params) -> (state, cache)``: one pure step
  (integrator + neighbour cache + runtime checks). Checks raise :class:`Status` flags in the
  state; once a flag is up the state is frozen (the failing step stays inspectable).
- ``init_state(cfg, state, params, spec)``: rates, density and dt at the initial state.
- ``make_runner(cfg, spec, n_steps, checkpoint_every=None) -> run(state, params, t_stop=None)``:
  jitted ``lax.scan`` over ``n_steps``; differentiable in ``params`` and the state;
  ``vmap``-able over parameter sets. ``checkpoint_every`` = k, a tuple of nested chunk
  lengths or "auto" sets the reverse-mode checkpoint schedule (:mod:`mfjax.remat`: "auto"
  picks the levels from n_steps, the carry size and one step's residuals, so a 5000-step
  gradient needs a few stored carries per level instead of 5000 steps' residuals).
- ``simulate(cfg, state, params, n_steps, chunk=…)``: host loop of chunks (the shared
  :func:`mfjax.runloop.run_chunks`, the SPH state as its ``_SPHChunks`` system); neighbour
  overflow → re-allocate with more capacity and RE-RUN the chunk (an overflowed chunk never
  returns results); any other flag (NaN, CFL/viscous/force limit of a fixed dt, particle
  out of the domain) raises :class:`mfjax.errors.SimulationError` with step and particle.
  ``t_end`` lands the last step on a time; ``checkpoint`` / ``restart_from`` write and
  continue restart files (:mod:`mfjax.sph.checkpoint`), bit-identically.
- ``simulate_frames(cfg, state, params, frame_times, steps_per_frame)``: the frame loop of
  a scene run (fixed step: steps_per_frame steps a frame; adaptive: chunks landing on each
  frame time).
"""
from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import SimulationError, Status
from .integrators import density_from_rates, make_integrator
from .cache import (NeighborCache, allocate, empty_cache, make_neighbor_fns, reallocate,
                    wall_slots)
from .rates import make_rates
from .state import FLUID, ParticleState
from .timestep import adaptive_dt, limits

_NAN, _CFL, _VISC, _FORCE = int(Status.NAN), int(Status.CFL), int(Status.VISCOUS_DT), int(Status.FORCE_DT)
_OVF, _OUT = int(Status.NEIGHBOR_OVERFLOW), int(Status.OUT_OF_DOMAIN)


def cast_floating(tree, dtype):
    """``tree`` with its floating leaves cast to ``dtype`` (others unchanged): the runners'
    precision policy applied to a state or params outside a runner."""
    return jax.tree_util.tree_map(
        lambda a: a.astype(dtype) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating) else a,
        tree)


def _checks(cfg, s: ParticleState, R, cache, p):
    """(flags, index) of the state just reached: first failing particle by priority
    NaN > dt limits > out of domain."""
    i32 = jnp.int32
    bad = ~(jnp.all(jnp.isfinite(s.x), -1) & jnp.all(jnp.isfinite(s.v), -1)
            & jnp.isfinite(s.rho))
    flags = jnp.where(jnp.any(bad), _NAN, 0)
    index = jnp.where(jnp.any(bad), jnp.argmax(bad), -1).astype(i32)
    if cfg.dt_mode == "fixed":
        lim = limits(cfg, s.rho, s.v, R.dvdt, R.mu_max, s.kind, p)
        for val, flag in ((lim.cfl, _CFL), (lim.visc, _VISC), (lim.force, _FORCE)):
            viol = s.dt > val
            hit = jnp.any(viol)
            flags = flags | jnp.where(hit, flag, 0)
            index = jnp.where((index < 0) & hit, jnp.argmin(val), index).astype(i32)
    flags = flags | jnp.where(cache.overflow, _OVF, 0)
    lo = jnp.asarray(cfg.lo, s.x.dtype)
    hi = jnp.asarray(cfg.hi, s.x.dtype)
    per = np.asarray(cfg.periodic)
    out = jnp.any(jnp.where(per, False, (s.x < lo) | (s.x >= hi)), axis=-1)
    hit = jnp.any(out) | (cache.n_out > 0)
    flags = flags | jnp.where(hit, _OUT, 0)
    index = jnp.where((index < 0) & jnp.any(out), jnp.argmax(out), index).astype(i32)
    return flags.astype(i32), index


def _finish(cfg, s: ParticleState, x, v, rho, R, cache, p, t, step):
    """New state from kinematics + rates, with dt for the next step and the checks."""
    new = s._replace(x=x, v=v, rho=rho, dvdt=R.dvdt, drhodt=R.drhodt, dxdt=R.dxdt, t=t,
                     step=step)
    if cfg.dt_mode == "adaptive":
        dt = adaptive_dt(limits(cfg, rho, v, R.dvdt, R.mu_max, s.kind, p)).astype(s.dt.dtype)
    else:
        dt = jnp.asarray(p.dt, s.dt.dtype)
    new = new._replace(dt=dt)
    flags, index = _checks(cfg, new, R, cache, p)
    first = (s.status == 0) & (flags != 0)
    return new._replace(status=s.status | flags,
                        fail_step=jnp.where(first, step, s.fail_step).astype(jnp.int32),
                        fail_index=jnp.where(first, index, s.fail_index).astype(jnp.int32),
                        n_out=cache.n_out)


def first_dt(cfg, s: ParticleState, p):
    """Δt of a state without a step size yet (dt == 0, fresh from make_state): the fixed
    params.dt, or the adaptive limits from the state and its cached rates (zero at first,
    so only the CFL and ν criteria bite)."""
    if cfg.dt_mode == "fixed":
        return jnp.asarray(p.dt, s.dt.dtype)
    lim = limits(cfg, s.rho, s.v, s.dvdt, jnp.zeros_like(s.rho), s.kind, p)
    return adaptive_dt(lim).astype(s.dt.dtype)


def _rates_for(cfg, spec, n_fluid, extra_terms=(), load=False):
    """The rate function that reads the lists built for ``spec`` (split wall rows when
    :func:`wall_slots` gives them; ``spec=None``: full rows)."""
    slots = None if spec is None else wall_slots(cfg, spec, n_fluid)
    return make_rates(cfg, n_fluid=n_fluid, wall_slots=slots, extra_terms=extra_terms,
                      load=load)


_FROM_SPEC = object()


def make_step(cfg, spec, n_fluid=_FROM_SPEC, *, extra_terms=(), boundary=None) -> Callable:
    """Factory: pure ``step(state, cache, params, t_stop=None) -> (state, cache)`` for
    static cfg/spec.

    n_fluid: static fluid count of fluid-first states (see :func:`make_rates`); default
    the spec's ``n_head`` (:func:`allocate` with ``kind``), None: generic rates over all
    rows. The step then requires ``kind[:n_fluid] == FLUID`` and all others walls.

    extra_terms: :class:`mfjax.sph.physics.PairTerm` / ``ParticleTerm`` objects added to
    the config's built-in terms (same fused evaluation; see docs/architecture.md).

    boundary: :class:`mfjax.sph.boundary.Boundary` — wall particles whose motion the
    caller prescribes (e.g. the wetted face of a solid). The step is then
    ``step(state, cache, params, t_stop=None, drive=...) -> (state, cache, BoundaryLoad)``
    with ``drive`` whatever ``boundary.motion`` reads (default: a
    :class:`BoundaryKinematics` at the start of the step); the load is the force of the
    fluid on the driven particles from the step's rates (a frozen state: zeros)."""
    from .boundary import BoundaryLoad, zero_load

    if n_fluid is _FROM_SPEC:
        n_fluid = None if spec is None else spec.n_head
    rates_fn = _rates_for(cfg, spec, n_fluid, extra_terms, load=boundary is not None)
    _, maybe_update = make_neighbor_fns(cfg, spec, n_fluid)
    advance = make_integrator(cfg, rates_fn, maybe_update, boundary)
    rows = None if boundary is None else jnp.asarray(boundary.rows)

    def live(s, cache, p, t_stop, drive):
        dt = jnp.where(s.dt > 0, s.dt, first_dt(cfg, s, p))
        if t_stop is not None:  # land on the output time (the stored next dt is unclipped)
            dt = jnp.minimum(dt, (t_stop - s.t).astype(dt.dtype))
        x, v, rho, R, cache1 = advance(s, cache, dt, p, drive)
        new = _finish(cfg, s._replace(dt=dt), x, v, rho, R, cache1, p, s.t + dt, s.step + 1)
        if boundary is None:
            return new, cache1
        f = R.load[rows]
        return new, cache1, BoundaryLoad(f, jnp.sum(f, axis=0))

    def step(s: ParticleState, cache: NeighborCache, p, t_stop=None, drive=None):
        # never advance past a failure (the failing step stays inspectable). A cond, not a
        # select of old and new state: no copies of every array per step, and a frozen
        # state costs nothing (under vmap a batched cond becomes the select again).
        # t_stop (optional, traced []): steps end exactly at t_stop, later ones are no-ops
        frozen = s.status != 0
        if t_stop is not None:
            frozen = frozen | (s.t >= t_stop)
        if boundary is None:
            return jax.lax.cond(frozen, lambda: (s, cache),
                                lambda: live(s, cache, p, t_stop, None))
        if drive is None:
            raise TypeError("step: a boundary was given to make_step, pass drive=...")
        z = zero_load(rows.shape[0], s.x.shape[1], s.x.dtype)
        return jax.lax.cond(frozen, lambda: (s, cache, z),
                            lambda: live(s, cache, p, t_stop, drive))

    return step


def make_refresh(cfg, n_fluid=None, spec=None, *, extra_terms=()):
    """Factory: ``refresh(state, cache, params) -> state``: rates, density (summation /
    Adami walls) and dt at the state's own time, with the step-0 checks. ``spec``: the
    grid spec the cache was built with (split wall rows, :func:`wall_slots`);
    ``extra_terms`` as in :func:`make_step`."""
    rates_fn = _rates_for(cfg, spec, n_fluid, extra_terms)

    def refresh(s: ParticleState, cache: NeighborCache, p):
        R = rates_fn(s.x, s.v, s.rho, s.mass, s.kind, s.t, cache.idx, p)
        rho = jnp.where(density_from_rates(cfg, s.kind), R.rho, s.rho)
        s0 = s._replace(status=jnp.asarray(0, jnp.int32))
        return _finish(cfg, s0, s.x, s.v, rho, R, cache, p, s.t, s.step)

    return refresh


def make_init(cfg, spec, n_fluid=None, *, extra_terms=()) -> Callable:
    """Factory: ``init(state, params) -> state`` with rates, density and dt at t0
    (``extra_terms`` as in :func:`make_step`)."""
    refresh = make_refresh(cfg, n_fluid, spec, extra_terms=extra_terms)
    build, _ = make_neighbor_fns(cfg, spec, n_fluid)

    def init(s: ParticleState, p):
        s = cast_floating(s, cfg.jdtype)
        p = cast_floating(p, cfg.jdtype)
        return refresh(s, build(s.x), p)

    return init


def init_state(cfg, state: ParticleState, params, spec=None) -> ParticleState:
    """Rates, density (summation / Adami walls), dt and checks of ``state`` at its own time
    (inspection: e.g. the initial accelerations of a hydrostatic state). Running from the
    returned state uses these rates as the midpoint predictors of the first step."""
    spec = allocate(cfg, np.asarray(state.x), kind=state.kind) if spec is None else spec
    return _jit_init(cfg, spec, spec.n_head)(state, params)


@functools.lru_cache(maxsize=64)
def _jit_init(cfg, spec, n_fluid=None):
    return jax.jit(make_init(cfg, spec, n_fluid))


def make_runner(cfg, spec, n_steps: int, checkpoint_every=None) -> Callable:
    """Jitted ``run(state, params, t_stop=None) -> state`` taking ``n_steps`` steps from
    ``state`` (fresh from :func:`make_state`, or a previous run's output). Each call starts
    with a fresh neighbour build, so with a Verlet skin the list rebuilds of a run depend
    on its chunk boundaries (round-off only); a run continued from a chunk boundary with
    the same chunk length is bit-identical. Flags in ``state.status`` (incl.
    NEIGHBOR_OVERFLOW: results invalid, re-allocate) are left to the caller;
    :func:`simulate` handles them.

    t_stop: optional time [s] (traced): the step that would pass it is shortened to end
    on it and the remaining steps of the call are no-ops (adaptive runs landing on their
    output times). None: no limit.

    checkpoint_every: the reverse-mode checkpoint schedule (:mod:`mfjax.remat`): None =
    a plain scan (reverse mode stores every step's residuals); k > 0 dividing n_steps →
    blocks of k steps under ``jax.checkpoint`` (memory ∝ n_steps/k carries + k steps'
    residuals); a tuple of chunk lengths → nested checkpointing at several levels; "auto"
    → :func:`mfjax.remat.plan` picks the levels from n_steps, the carry size and one step's
    residual size (measured from shapes when the runner is traced), so the gradient of a
    5000-step rollout stays within a small multiple of the forward run's memory.
    ``run.plan(state, params)`` returns the :class:`mfjax.remat.Plan` a call would use.

    The fluid count the rates are specialised to is the spec's static ``n_head``
    (:func:`allocate` with ``kind`` of a fluid-first set: wall and fluid rows in
    separate passes, :func:`make_rates` ``n_fluid``); the states run must be ordered so
    (``kind[:n_head] == FLUID``, the rest walls). A spec without ``n_head`` runs the
    generic rates. Results are the same to round-off.
    """
    from ..errors import require

    n_steps = int(n_steps)
    require(n_steps >= 1, "n_steps", n_steps, ">= 1")
    ck = checkpoint_every
    if isinstance(ck, (tuple, list)):
        require(len(ck) > 0 and all(isinstance(b, (int, np.integer)) and b >= 1 for b in ck),
                "checkpoint_every", ck, "a non-empty tuple of chunk lengths >= 1")
        ck = tuple(int(b) for b in ck)
    elif ck is not None and ck != "auto":
        require(isinstance(ck, (int, np.integer)) and int(ck) >= 1 and n_steps % int(ck) == 0,
                "checkpoint_every", ck, f"None, 'auto', a tuple of chunk lengths or a divisor "
                f"of n_steps = {n_steps}")
        ck = (int(ck),)

    step = make_step(cfg, spec, spec.n_head)
    jitted = {stop: jax.jit(functools.partial(_run_body, cfg, spec, n_steps, ck, step, stop))
              for stop in (False, True)}

    def run(s: ParticleState, p, t_stop=None):
        if t_stop is None:
            return jitted[False](s, p)
        return jitted[True](s, p, t_stop)

    # ahead-of-time compilation like a jax.jit object: run.lower(state, params).compile()
    run.lower = lambda s, p, *t: jitted[bool(t)].lower(s, p, *t)
    run.plan = lambda s, p: step_plan(cfg, spec, step, n_steps, ck,
                                      cast_floating(s, cfg.jdtype), cast_floating(p, cfg.jdtype))
    return run


def step_plan(cfg, spec, step, n_steps: int, checkpoint, s, p, budget=None):
    """The :class:`mfjax.remat.Plan` of ``n_steps`` steps of ``step`` from ``s`` with params
    ``p`` (arrays or tracers; only shapes are used): ``checkpoint`` None → no
    checkpointing, a tuple → those chunks, "auto" → :func:`mfjax.remat.plan`."""
    from .. import remat

    carry = (s, empty_cache(spec, s.x))

    def one(c):
        return step(c[0], c[1], p)

    S, R = remat.carry_bytes(carry), remat.residual_bytes(one, carry)
    if checkpoint == "auto":
        return remat.plan(n_steps, S, R, budget)
    blocks = remat.normalise_blocks(checkpoint or (), n_steps)
    return remat.Plan(blocks, remat.memory(n_steps, blocks, S, R), 1 + len(blocks), S, R,
                      n_steps)


def _run_body(cfg, spec, n_steps, checkpoint_every, step, stop, s: ParticleState, p,
              t_stop=None):
    """The scan of :func:`make_runner` (jitted there with ``step`` bound; ``stop``: static,
    whether ``t_stop`` is given)."""
    s = cast_floating(s, cfg.jdtype)
    p = cast_floating(p, cfg.jdtype)
    t_stop = jnp.asarray(t_stop, s.t.dtype) if stop else None

    def body(carry, _):
        st, c = carry
        return step(st, c, p, t_stop), None

    carry = (s, empty_cache(spec, s.x))
    if checkpoint_every is None:
        carry, _ = jax.lax.scan(body, carry, None, length=n_steps)
    else:
        from .. import remat

        blocks = checkpoint_every
        if blocks == "auto":  # shapes only: planned while tracing
            blocks = step_plan(cfg, spec, step, n_steps, "auto", s, p).blocks
        carry = remat.scan_steps(lambda c: body(c, None)[0], carry, n_steps, blocks)
    return carry[0]


@functools.lru_cache(maxsize=64)
def _cached_runner(cfg, spec, n):
    return make_runner(cfg, spec, n)


class RunInfo(NamedTuple):
    """Host-side summary of :func:`simulate`: final grid spec, number of re-allocations
    (overflowed chunks that were re-run) and chunks run."""

    spec: object
    n_reallocations: int
    n_chunks: int


def diagnose(cfg, state: ParticleState, params, spec):
    """Host: per-particle dt limits (timestep.Limits, numpy) at ``state`` (for messages)."""
    nf = spec.n_head
    rates_fn = _rates_for(cfg, spec, nf)
    build, _ = make_neighbor_fns(cfg, spec, nf)

    @jax.jit
    def f(s, p):
        R = rates_fn(s.x, s.v, s.rho, s.mass, s.kind, s.t, build(s.x).idx, p)
        return limits(cfg, s.rho, s.v, R.dvdt, R.mu_max, s.kind, p)

    return jax.tree_util.tree_map(np.asarray, f(cast_floating(state, cfg.jdtype), cast_floating(params, cfg.jdtype)))


def failure(cfg, state, params, spec) -> SimulationError:
    """The SimulationError of a failed ParticleState (host): which limit, by how much, the
    step, particle and its position. The one failure message of the SPH package: a single
    run raises it (:func:`simulate`), a batch (:mod:`mfjax.batch.sph`) and the coupled run
    (:mod:`mfjax.coupling.staggered`) report it per member / per cycle."""
    st = int(state.status)
    i = int(state.fail_index)
    detail = [f"t = {float(state.t):.6g} s, dt = {float(state.dt):.6g} s"]
    if st & (_CFL | _VISC | _FORCE) and i >= 0:
        lim = diagnose(cfg, state, params, spec)
        for name, flag, val in (("CFL", _CFL, lim.cfl), ("viscous", _VISC, lim.visc),
                                ("force", _FORCE, lim.force)):
            if st & flag:
                detail.append(f"{name} limit {float(val[i]):.4g} s at particle {i} "
                              f"(min over particles {float(np.min(val)):.4g} s)")
        detail.append("the step is fixed (time.dt_mode = \"fixed\"): lower time.dt (or, with "
                      "dt = \"auto\", time.c_cfl / time.lambda_visc / time.lambda_force), or set "
                      "time.dt_mode = \"adaptive\"")
    if st & _OUT:
        lo, hi = np.asarray(cfg.lo), np.asarray(cfg.hi)
        x = np.asarray(state.x)
        per = np.asarray(cfg.periodic)
        n_out = int(np.sum(np.any(~per & ((x < lo) | (x >= hi)), axis=1)))
        detail.append(f"{n_out} particle(s) left the domain {cfg.lo}–{cfg.hi}")
    if st & _NAN:
        detail.append("non-finite position/velocity/density")
    loc = tuple(float(v) for v in np.asarray(state.x)[i]) if i >= 0 else None
    return SimulationError(st, int(state.fail_step), i if i >= 0 else None, loc,
                           "; ".join(detail))


def _raise(cfg, state, params, spec):
    raise failure(cfg, state, params, spec)


def simulate(cfg, state: ParticleState | None, params, n_steps: int | None = None, *,
             chunk: int = 200, spec=None, callback: Callable | None = None,
             initialise: bool = True, max_reallocations: int = 8, t_end: float | None = None,
             checkpoint=None, restart_from=None):
    """Run chunks of ``chunk`` steps (the shared host loop :func:`mfjax.runloop.run_chunks`).
    Returns (state, RunInfo).

    Stops after ``n_steps`` scheduled steps, or with ``t_end`` [s] when the time reaches
    it (the step that would pass ``t_end`` is shortened to land on it; steps after it in
    the last chunk are no-ops), whichever comes first; at least one of them is needed.

    callback(state) is called after every chunk (output, progress). Neighbour overflow:
    capacities are re-measured on the overflowed positions (grown by ×1.5 at least) and the
    chunk is re-run from its start. Any other flag raises SimulationError (step, particle,
    which limit). ``initialise`` clears cached rates and dt (set False to continue a run:
    results are then identical to one long run with the same chunk boundaries).

    checkpoint: a file or directory; after every chunk the state, the grid spec, params
    and the loop's position are written there atomically (:mod:`mfjax.sph.checkpoint`).
    restart_from: a checkpoint written so (file or directory): ``state`` (may be None)
    and ``spec`` are taken from it and the run continues on the same chunk schedule to
    the same ``n_steps`` / ``t_end`` as the run that wrote it, bit-identically to the
    uninterrupted run. A checkpoint of another config, params or chunk length raises
    ConfigError naming the file.
    """
    from ..errors import ConfigError, require
    from ..runloop import LoopPosition, run_chunks
    from . import checkpoint as ck

    require(n_steps is not None or t_end is not None, "n_steps", n_steps,
            "a step count >= 0, or t_end given")
    if n_steps is not None:
        require(int(n_steps) >= 0, "n_steps", n_steps, ">= 0")
    require(int(chunk) >= 1, "chunk", chunk, ">= 1")
    done, n_re, n_chunks = 0, 0, 0
    if restart_from is not None:
        c = ck.load_checkpoint(restart_from, cfg=cfg, params=params)
        if state is not None:
            ck.check_particles(c, state)
        m = c.meta
        for key, val in (("chunk", int(chunk)), ("n_steps", n_steps), ("t_end", t_end)):
            if m.get(key) != val:
                raise ConfigError("restart", str(c.path),
                                  f"a checkpoint of a run with {key} = {val!r} "
                                  f"(it holds {key} = {m.get(key)!r})")
        state, spec = c.state, c.spec
        done, n_re, n_chunks = int(m["done"]), int(m["n_reallocations"]), int(m["n_chunks"])
        initialise = False
    elif state is None:
        raise ConfigError("state", None, "a ParticleState (or restart_from a checkpoint)")
    spec = allocate(cfg, np.asarray(state.x), kind=state.kind) if spec is None else spec
    if initialise:  # forget cached rates/dt: the first step starts afresh
        state = state._replace(dt=jnp.zeros_like(state.dt), dvdt=jnp.zeros_like(state.dvdt),
                               drhodt=jnp.zeros_like(state.drhodt),
                               dxdt=jnp.zeros_like(state.dxdt))
    t_stop = None if t_end is None else np.asarray(t_end, state.t.dtype)
    save = None
    if checkpoint is not None:
        def save(s, sp, pos):
            ck.save_checkpoint(checkpoint, s, sp, cfg=cfg, params=params,
                               meta={"done": pos.done, "n_reallocations": pos.n_reallocations,
                                     "n_chunks": pos.n_chunks, "chunk": int(chunk),
                                     "n_steps": n_steps, "t_end": t_end})
    # the stop test compares in the state's dtype (t lands on float32(t_end), not t_end)
    finished = None if t_stop is None else (lambda s: not float(s.t) < float(t_stop))
    res = run_chunks(_SPHChunks(cfg, params, t_stop), state, chunk=int(chunk),
                     n_steps=n_steps, finished=finished, structure=spec,
                     position=LoopPosition(done, n_re, n_chunks),
                     max_reallocations=max_reallocations, checkpoint=save,
                     on_chunk=None if callback is None else (lambda s, _o, _p: callback(s)))
    pos = res.position
    return res.state, RunInfo(res.structure, pos.n_reallocations, pos.n_chunks)


class _SPHChunks:
    """The SPH particle system as a :class:`mfjax.runloop.ChunkedSystem`: structure = the
    neighbour grid spec, retried on NEIGHBOR_OVERFLOW."""

    retry_flags = _OVF

    def __init__(self, cfg, params, t_stop):
        self.cfg, self.params, self.t_stop = cfg, params, t_stop

    def run_chunk(self, spec, state, n):
        return _cached_runner(self.cfg, spec, n)(state, self.params, self.t_stop), None

    def status(self, state):
        return int(state.status)

    def reallocate(self, spec, state):
        return reallocate(self.cfg, spec, np.asarray(state.x))

    def raise_failure(self, spec, state):
        raise failure(self.cfg, state, self.params, spec)

    def clock(self, state):
        return float(state.t), int(state.step)


def simulate_frames(cfg, state: ParticleState, params, frame_times, steps_per_frame: int, *,
                    spec=None, callback: Callable | None = None, max_reallocations: int = 8):
    """The frame loop of a scene run: from ``state`` to each time of ``frame_times`` [s]
    (increasing, all after ``state.t``), ``callback(state)`` at each. Returns
    (state, RunInfo) with the re-allocations and chunks summed over the frames.

    A fixed step (``cfg.dt_mode == "fixed"``) takes ``steps_per_frame`` steps per frame
    (the frame times are then multiples of ``steps_per_frame · dt``); an adaptive step
    runs chunks of ``steps_per_frame`` steps whose last step lands on the frame time
    (:func:`simulate` ``t_end``). Cached rates and dt of ``state`` are kept (continue a
    run, or a state from :func:`init_state`): the chunk schedule restarts at every frame,
    so a run continued from any frame is bit-identical to the uninterrupted one."""
    n_re, n_chunks = 0, 0
    info = RunInfo(spec, 0, 0)
    for t_k in frame_times:
        if cfg.dt_mode == "fixed":
            state, info = simulate(cfg, state, params, int(steps_per_frame),
                                   chunk=int(steps_per_frame), spec=spec, initialise=False,
                                   max_reallocations=max_reallocations)
        else:
            state, info = simulate(cfg, state, params, None, chunk=int(steps_per_frame),
                                   spec=spec, initialise=False, t_end=float(t_k),
                                   max_reallocations=max_reallocations)
        spec = info.spec
        n_re += info.n_reallocations
        n_chunks += info.n_chunks
        if callback is not None:
            callback(state)
    return state, RunInfo(info.spec, n_re, n_chunks)
