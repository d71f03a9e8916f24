"""Restart checkpoints of an SPH run: everything the next chunk needs, written atomically.

A checkpoint is taken at a chunk boundary of the host loop (:func:`mfjax.sph.run.simulate`,
:func:`mfjax.scenes.run.run_scene`) and holds

- the whole :class:`ParticleState` bit for bit in its own dtype: positions, velocities,
  densities, the integrator's cached rates (``dvdt``, ``drhodt``, ``dxdt`` — the midpoint
  predictors of the next step), ``dt`` (the adaptive step the next step takes), time,
  step counter and status;
- the neighbour grid spec (capacities after any re-allocation: the slot count changes the
  summation order, hence the round-off);
- the traced params and a fingerprint of the static config (a checkpoint of another
  scene or structure is refused, :class:`mfjax.errors.ConfigError` naming the file);
- the host loop's position in its chunk schedule and any caller data (probe signals so far,
  the effective scene text) as ``meta`` (JSON) and ``extra`` (arrays).

The neighbour cache is not stored: every chunk starts with a fresh build (an empty cache,
:func:`mfjax.sph.cache.empty_cache`), so a run continued from a chunk boundary with the same
chunk length rebuilds exactly where the uninterrupted run does. There is no random state.

Atomicity: the file is written to a temporary name in the same directory, flushed and
fsync-ed, then ``os.replace``-d over the previous checkpoint (atomic on POSIX), and the
directory is fsync-ed; an interrupted write leaves the last good checkpoint untouched.
"""
from __future__ import annotations

import dataclasses
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Callable, NamedTuple

import jax.numpy as jnp
import numpy as np

from ..errors import ConfigError
from ..neighbors.types import GridSpec
from .state import ParticleState

CHECKPOINT_NAME = "checkpoint.npz"
FORMAT = "mfjax-sph-checkpoint/1"


class Checkpoint(NamedTuple):
    """A loaded checkpoint: ``state`` (jax arrays, the stored dtypes), ``spec`` (GridSpec),
    ``params`` (SPHParams, numpy leaves) or None, ``meta`` (dict, JSON values), ``extra``
    ({name: numpy array}) and the ``path`` it was read from."""

    state: ParticleState
    spec: GridSpec
    params: object
    meta: dict
    extra: dict
    path: Path


def atomic_write(path, write: Callable) -> Path:
    """Write ``path`` atomically: ``write(fileobj)`` fills a temporary file in the same
    directory, which is fsync-ed and renamed over ``path``; on any exception the temporary
    file is removed and ``path`` keeps its previous content."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return path


def config_fingerprint(cfg) -> dict:
    """{field: repr(value)} of a static config dataclass (exact: floats repr round-trip)."""
    return {f.name: repr(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}


def _spec_to_json(spec: GridSpec) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(spec).items()}


def _spec_from_json(d: dict) -> GridSpec:
    return GridSpec(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})


def save_checkpoint(path, state: ParticleState, spec: GridSpec, *, cfg=None, params=None,
                    meta: dict | None = None, extra: dict | None = None) -> Path:
    """Write a checkpoint file (atomically). ``path``: a file, or a directory (then
    ``path / CHECKPOINT_NAME``). ``meta``: JSON-serialisable; ``extra``: {name: array}."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    arrays = {f"state.{k}": np.asarray(v) for k, v in state._asdict().items()}
    if params is not None:
        arrays.update({f"params.{k}": np.asarray(v) for k, v in params._asdict().items()})
    for k, v in (extra or {}).items():
        arrays[f"extra.{k}"] = np.asarray(v)
    head = {"format": FORMAT, "spec": _spec_to_json(spec),
            "config": None if cfg is None else config_fingerprint(cfg),
            "params_type": None if params is None else type(params).__name__,
            "meta": meta or {}}
    arrays["__head__"] = np.asarray(json.dumps(head))
    return atomic_write(path, lambda f: np.savez(f, **arrays))


def find_checkpoint(path) -> Path:
    """The checkpoint file of a run directory (or the file itself); ConfigError naming the
    path when there is none."""
    p = Path(path)
    if p.is_dir():
        p = p / CHECKPOINT_NAME
    if not p.is_file():
        raise ConfigError("restart", str(path),
                          f"a run directory holding {CHECKPOINT_NAME} (written by a run with an "
                          "output directory) or a checkpoint file")
    return p


def load_checkpoint(path, *, cfg=None, params=None) -> Checkpoint:
    """Read a checkpoint (file or run directory). With ``cfg`` / ``params`` given, a
    checkpoint of another configuration or other constants raises ConfigError naming the
    file and the first differing field."""
    p = find_checkpoint(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        head = json.loads(str(data.pop("__head__")))
        if head.get("format") != FORMAT:
            raise ValueError(f"format {head.get('format')!r}")
        st = {k[6:]: v for k, v in data.items() if k.startswith("state.")}
        state = ParticleState(**{k: jnp.asarray(st[k]) for k in ParticleState._fields})
        spec = _spec_from_json(head["spec"])
    except ConfigError:
        raise
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as e:
        raise ConfigError("restart", str(p), f"a readable {FORMAT} file ({e})") from None
    pr = {k[7:]: v for k, v in data.items() if k.startswith("params.")}
    stored_params = None
    if pr and params is not None:
        stored_params = type(params)(**{k: pr[k] for k in type(params)._fields})
    extra = {k[6:]: v for k, v in data.items() if k.startswith("extra.")}
    if cfg is not None and head.get("config") is not None:
        now, then = config_fingerprint(cfg), head["config"]
        for k in sorted(set(now) | set(then)):
            if now.get(k) != then.get(k):
                raise ConfigError("restart", str(p),
                                  f"a checkpoint of the same configuration: config.{k} is "
                                  f"{then.get(k)} in the checkpoint, {now.get(k)} in this run")
    if params is not None and stored_params is not None:
        for k in type(params)._fields:
            a, b = np.asarray(getattr(params, k)), getattr(stored_params, k)
            if a.shape != b.shape or not np.array_equal(a.astype(b.dtype), b):
                raise ConfigError("restart", str(p),
                                  f"a checkpoint with the same constants: params.{k} is "
                                  f"{b.tolist()} in the checkpoint, {a.tolist()} in this run")
    return Checkpoint(state, spec, stored_params, head.get("meta", {}), extra, p)


def check_particles(ck: Checkpoint, state: ParticleState) -> None:
    """ConfigError unless the checkpoint holds the same particle set structure as
    ``state`` (count, dimension, kinds, masses, dtype)."""
    s = ck.state
    same = (s.x.shape == state.x.shape and s.x.dtype == state.x.dtype
            and np.array_equal(np.asarray(s.kind), np.asarray(state.kind))
            and np.array_equal(np.asarray(s.mass), np.asarray(state.mass)))
    if not same:
        raise ConfigError("restart", str(ck.path),
                          f"a checkpoint of the same particle set ({state.n} particles in "
                          f"{state.dim}-D, {state.x.dtype}); it holds {s.n} in {s.dim}-D, "
                          f"{s.x.dtype} (or other kinds / masses)")
