"""Persistent XLA compilation cache, on for every user of the package (not only the CLI).

EFG programs take seconds to minutes to compile (docs/performance.md, "EFG compile
size"); a second run of the same problem structure loads the executable from disk
instead. Folder: ``$MFJAX_CACHE_DIR``, default ``~/.cache/mfjax/xla``; ``MFJAX_NO_CACHE=1``
disables it. A user who has set ``jax_compilation_cache_dir`` already keeps theirs.
"""
from __future__ import annotations

import os
from pathlib import Path

# programs compiling faster than this are not written (jax's default is 1 s)
MIN_COMPILE_SECS = 0.5


def default_cache_dir() -> str:
    return os.environ.get("MFJAX_CACHE_DIR") or str(Path.home() / ".cache" / "mfjax" / "xla")


def enable_compile_cache(path: str | None = None, min_compile_secs: float = MIN_COMPILE_SECS,
                         force: bool = False) -> str | None:
    """Turn on jax's persistent compilation cache in ``path`` (default
    :func:`default_cache_dir`); returns the folder, or None if disabled
    (``MFJAX_NO_CACHE``) or not writable. Without ``force`` a cache folder the user
    configured for jax already is left as it is."""
    if os.environ.get("MFJAX_NO_CACHE") and not force:
        return None
    import jax

    current = jax.config.values.get("jax_compilation_cache_dir")
    if current and not force and path is None:
        return current
    d = path or default_cache_dir()
    try:  # a read-only home must not stop a run
        Path(d).mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", d)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_secs))
    return d


__all__ = ["enable_compile_cache", "default_cache_dir", "MIN_COMPILE_SECS"]
