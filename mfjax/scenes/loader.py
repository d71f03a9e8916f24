"""Loading scenes: TOML (stdlib ``tomllib``) or dict, dotted overrides, lookup of shipped scenes.

Shipped scenes live in ``mfjax/scenes/data/*.toml`` (package data, so a non-editable install
has them); the repository's top-level ``scenes/`` is a symlink to that folder, so there is
one hand-maintained copy. :func:`scene_dir` prefers ``<repo>/scenes`` when it exists
(editable install / checkout) and falls back to the package folder.
"""
from __future__ import annotations

import copy
import datetime
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

from ..errors import ConfigError
from .schema import Scene, validate

PACKAGE_SCENES = Path(__file__).resolve().parent / "data"
REPO_SCENES = Path(__file__).resolve().parents[2] / "scenes"
DEFAULT_SCENE = "dam_reservoir"  # the seed's headline case (issue 12)


def scene_dir() -> Path:
    """Folder of the shipped scenes: ``<repo>/scenes`` if present, else the package copy."""
    if REPO_SCENES.is_dir() and any(REPO_SCENES.glob("*.toml")):
        return REPO_SCENES
    return PACKAGE_SCENES


def list_scenes() -> list[str]:
    """Names of the shipped scenes (file stems)."""
    return sorted(p.stem for p in scene_dir().glob("*.toml"))


def find_scene(name_or_path: str | Path | None = None) -> Path:
    """Path of a scene: an existing file path, or the name of a shipped scene
    (``"dam_break"``, with or without ``.toml``); ``None`` gives the default scene."""
    if name_or_path is None:
        name_or_path = DEFAULT_SCENE
    try:
        p = Path(name_or_path)
        if p.is_file():
            return p
        stem = p.name[:-5] if p.name.endswith(".toml") else p.name
        cand = scene_dir() / f"{stem}.toml"
        if p.parent == Path(".") and cand.is_file():
            return cand
    except (OSError, ValueError):  # an embedded NUL, a name too long for the file system
        pass
    raise ConfigError("scene", str(name_or_path),
                      f"an existing .toml file or a shipped scene name {list_scenes()}")


def parse_override(item: str) -> tuple[str, Any]:
    """``"resolution.dx=0.01"`` -> ("resolution.dx", 0.01); the value is parsed as TOML
    (strings need quotes unless they are a bare word)."""
    if "=" not in item:
        raise ConfigError("--set", item, "KEY=VALUE, e.g. resolution.dx=0.01")
    key, val = item.split("=", 1)
    key, val = key.strip(), val.strip()
    if not key:
        raise ConfigError("--set", item, "KEY=VALUE with a dotted scene field as KEY")
    try:
        v = tomllib.loads(f"v = {val}")["v"]
    except tomllib.TOMLDecodeError:
        v = val  # a bare word such as hexagonal
    if isinstance(v, (datetime.date, datetime.time)):
        v = val  # TOML reads 2024-01-01 or 12:00 as a date/time; no scene field is one
    return key, v


def apply_overrides(data: dict, overrides: Mapping[str, Any] | None) -> dict:
    """Copy of ``data`` with dotted-path overrides applied (``"geometry.fluid.0.hi"``: an
    integer segment indexes an array of tables). Unknown keys are caught by validation."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ConfigError("overrides", type(overrides).__name__,
                          'a mapping {"dotted.field": value}, e.g. {"resolution.dx": 0.02}')
    out = copy.deepcopy(data)
    for key, val in (overrides or {}).items():
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise ConfigError("overrides", key, 'dotted field names such as "resolution.dx"')
        parts = key.split(".")
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            here = ".".join(parts[:i + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(key, val, f"an index < {len(node)} at {here}")
                node = node[int(part)]
            else:
                nxt = node.setdefault(part, {})
                if not isinstance(nxt, (dict, list)):
                    raise ConfigError(key, val, f"a path through tables ({here} is a value)")
                node = nxt
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise ConfigError(key, val, f"an index < {len(node)}")
            node[int(last)] = val
        else:
            node[last] = val
    return out


def load_scene(path_or_dict: str | Path | Mapping, overrides: Mapping[str, Any] | None = None
               ) -> Scene:
    """Load and validate a scene.

    path_or_dict: a TOML file path, a shipped scene name, or an already parsed dict.
    overrides: {dotted path: value}, applied before validation (e.g. a coarser
    ``{"resolution.dx": 0.05}`` for a quick run). Raises :class:`ConfigError` naming the
    field for any invalid, missing or unknown key, and for TOML syntax errors.
    """
    if isinstance(path_or_dict, Mapping):
        data = dict(path_or_dict)
    elif path_or_dict is None or isinstance(path_or_dict, (str, Path)):
        data = read_toml(find_scene(path_or_dict))
    else:
        raise ConfigError("path_or_dict", type(path_or_dict).__name__,
                          "a scene file path, a shipped scene name or a dict")
    data = apply_overrides(data, overrides)
    return validate(data)


def read_toml(path: Path) -> dict:
    """Parse a scene file; unreadable, binary, non-UTF-8 or malformed files raise
    :class:`ConfigError` naming the path."""
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ConfigError(str(path), "<file>", f"a readable file ({e.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        enc = " (it looks like UTF-16)" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise ConfigError(str(path), "<file>", f"a UTF-8 TOML text file{enc}: byte "
                          f"{e.start} is not UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(str(path), "<file>", f"valid TOML ({e})") from None


# ---------------------------------------------------------------------------------------
# A minimal TOML writer (the subset scenes use), for echoing the effective scene
# ---------------------------------------------------------------------------------------
def _scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(a) for a in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(a, dict) for a in v)


def to_toml(data: Mapping, _prefix: str = "") -> str:
    """Serialise nested dicts / arrays of tables / scalars / lists to TOML text
    (``tomllib.loads(to_toml(d)) == d`` for scene-like data)."""
    lines = []
    simple = {k: v for k, v in data.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in simple.items():
        lines.append(f"{k} = {_scalar(v)}")
    for k, v in data.items():
        name = f"{_prefix}.{k}" if _prefix else k
        if isinstance(v, dict):
            body = to_toml(v, name)
            lines += ["", f"[{name}]", body] if body.strip() or not v else ["", f"[{name}]"]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{name}]]", to_toml(item, name)]
    return "\n".join(line for line in lines if line is not None).strip("\n") + "\n"
