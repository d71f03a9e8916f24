"""Observation files of a calibration: probe time series and field profiles.

Two kinds of file, told apart by their columns (CSV: a header line, ``#`` comments;
HDF5: datasets):

- **time series**: ``time`` [s] and one column per probe, named after the scene's probes
  (``[[probes.pressure]]`` / ``[[probes.gauge]]`` names, ``surge_front``); times strictly
  increasing. HDF5: datasets ``time`` and ``<probe>`` at the root or in a ``probes`` group —
  so the ``results.h5`` of ``mfjax run`` is itself a data file. A missing value is an empty
  CSV cell or NaN (that sample is left out of the loss).
- **profile**: ``time`` [s], ``x``, ``y`` [m] and one value column per declared
  ``[[calibration.profile]]`` (the field it samples, e.g. the velocity u_x across a channel
  at t = 0.1 s); one row per point and time, any number of times.

:func:`read_observations` returns :class:`Observations` (host arrays); every defect — an
unreadable file, a column that is no probe of the scene, a non-monotonic or non-finite
time, a window that leaves no sample — is a :class:`~mfjax.errors.ConfigError` naming the
file and the column or row.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

PROFILE_COORDS = ("x", "y")


@dataclass(frozen=True)
class Series:
    """One observed signal: ``name`` (probe or profile), ``kind`` ("probe" | "profile"),
    ``time`` [m] [s], ``value`` [m], ``points`` [m, 2] [m] (profiles; None for probes),
    ``source`` the file it came from."""

    name: str
    kind: str
    time: np.ndarray
    value: np.ndarray
    points: np.ndarray | None
    source: str

    @property
    def n(self) -> int:
        return int(self.value.shape[0])


@dataclass(frozen=True)
class Observations:
    """The observed signals of a calibration (:class:`Series`, one per probe / profile)."""

    series: tuple

    @property
    def names(self) -> tuple:
        return tuple(s.name for s in self.series)

    @property
    def t_max(self) -> float:
        return max(float(s.time.max()) for s in self.series)

    def get(self, name: str) -> Series:
        for s in self.series:
            if s.name == name:
                return s
        raise KeyError(name)

    def select(self, names, window=None, where: str = "--fit") -> "Observations":
        """Only the signals ``names`` (None: all), samples with time in ``window``
        = (t0, t1) [s] (None: all)."""
        out = []
        for s in self.series:
            if names is not None and s.name not in names:
                continue
            keep = np.isfinite(s.value)
            if window is not None:
                keep &= (s.time >= window[0]) & (s.time <= window[1])
            if not np.any(keep):
                raise ConfigError("window" if window is not None else s.source,
                                  list(window) if window is not None else s.name,
                                  f"a time window containing samples of {s.name!r} (its data "
                                  f"span {float(s.time.min()):g} to {float(s.time.max()):g} s)")
            out.append(Series(s.name, s.kind, s.time[keep], s.value[keep],
                              None if s.points is None else s.points[keep], s.source))
        if names is not None:
            have = {s.name for s in out}
            for n in names:
                if n not in have:
                    raise ConfigError("calibration.signal", n,
                                      f"a signal present in the data files: {list(self.names)}")
        return Observations(tuple(out))


def _read_csv(path: Path) -> dict:
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(line for line in f if not line.lstrip().startswith("#"))
                    if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError("--data", str(path), f"a readable CSV file ({e})") from None
    if len(rows) < 2:
        raise ConfigError("--data", str(path), "a CSV file with a header line and >= 1 data row")
    head = [c.strip() for c in rows[0]]
    if len(set(head)) != len(head):
        dup = sorted({c for c in head if head.count(c) > 1})
        raise ConfigError(f"{path}: header", dup, "distinct column names")
    cols = {h: [] for h in head}
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(head):
            raise ConfigError(f"{path}: row {i}", r, f"{len(head)} comma-separated values "
                              f"(columns {head})")
        for h, c in zip(head, r):
            c = c.strip()
            if c == "":
                cols[h].append(math.nan)
                continue
            try:
                cols[h].append(float(c))
            except ValueError:
                raise ConfigError(f"{path}: row {i}, column {h!r}", c, "a number") from None
    return {h: np.asarray(v, np.float64) for h, v in cols.items()}


def _read_h5(path: Path) -> dict:
    try:
        import h5py

        with h5py.File(path, "r") as f:
            g = f["probes"] if "probes" in f and isinstance(f["probes"], h5py.Group) else f
            cols = {k: np.asarray(g[k][...], np.float64).reshape(-1) for k in g
                    if isinstance(g[k], h5py.Dataset) and g[k].ndim <= 1}
    except (OSError, KeyError, ValueError, TypeError) as e:
        raise ConfigError("--data", str(path), f"a readable HDF5 file ({e})") from None
    if not cols:
        raise ConfigError("--data", str(path), "an HDF5 file with 1-D datasets time and <probe>")
    n = {k: v.shape[0] for k, v in cols.items()}
    if len(set(n.values())) != 1:
        raise ConfigError(f"{path}: datasets", n, "datasets of one common length")
    return cols


def read_table(path) -> dict:
    """{column: float64 array} of a CSV or HDF5 data file (by suffix: .h5/.hdf5 = HDF5)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("--data", str(path), "an existing CSV or HDF5 file")
    return _read_h5(p) if p.suffix.lower() in (".h5", ".hdf5", ".he5") else _read_csv(p)


def _check_time(path, t, rows_from: int, strict: bool):
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ConfigError(f"{path}: column 'time', row {int(bad[0]) + rows_from}",
                          float(t[bad[0]]), "a finite time [s]")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0) if strict else np.flatnonzero(d < 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ConfigError(f"{path}: column 'time', row {i + rows_from}", float(t[i]),
                          f"{'strictly increasing' if strict else 'non-decreasing'} times "
                          f"(the row before has {float(t[i - 1]):g} s)")
    if t.size and t[0] < 0:
        raise ConfigError(f"{path}: column 'time', row {rows_from}", float(t[0]), ">= 0 s")


def read_observations(paths, probe_names, profile_names=()) -> Observations:
    """Observed signals of the files ``paths``: a time-series file's columns must be
    probes of the scene (``probe_names``), a profile file's (``time, x, y, ...``) declared
    profiles (``profile_names``). A signal in two files is refused."""
    out, seen = [], {}
    probe_names, profile_names = tuple(probe_names), tuple(profile_names)
    for path in ([paths] if isinstance(paths, (str, Path)) else list(paths)):
        cols = read_table(path)
        src = str(path)
        row0 = 2 if Path(path).suffix.lower() not in (".h5", ".hdf5", ".he5") else 0
        if "time" not in cols:
            raise ConfigError(f"{src}: columns", sorted(cols), "a 'time' column [s]")
        t = cols.pop("time")
        profile = all(c in cols for c in PROFILE_COORDS) and any(c in profile_names for c in cols)
        if profile:
            pts = np.stack([cols.pop(c) for c in PROFILE_COORDS], axis=1)
            _check_time(src, t, row0, strict=False)
            if not np.all(np.isfinite(pts)):
                i = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
                raise ConfigError(f"{src}: row {i + row0}", pts[i].tolist(), "finite x, y [m]")
        else:
            _check_time(src, t, row0, strict=True)
        allowed = profile_names if profile else probe_names
        what = "a declared [[calibration.profile]]" if profile else "a probe of the scene"
        for name, v in cols.items():
            if name not in allowed:
                raise ConfigError(f"{src}: column {name!r}", name,
                                  f"{what}: {list(allowed)}" + ("" if profile else
                                  " (and 'time'); a profile file has columns time, x, y"))
            if name in seen:
                raise ConfigError(f"{src}: column {name!r}", name,
                                  f"a signal given once (it is also in {seen[name]})")
            seen[name] = src
            out.append(Series(name, "profile" if profile else "probe", t.copy(), v,
                              pts if profile else None, src))
        if not cols:
            raise ConfigError(f"{src}: columns", ["time"], f"at least one signal column ({what})")
    if not out:
        raise ConfigError("--data", [str(p) for p in ([paths] if isinstance(paths, (str, Path)) else paths)],
                          "at least one data file")
    return Observations(tuple(out))


ARREST_COLUMNS = ("arrest_length", "crack", "end")


def read_arrest(paths) -> tuple:
    """(Observations, crack, end) of an arrest-length file of a solid scene: columns
    ``arrest_length`` [m] (the observed length of the crack where it stopped, measured
    along its path as :func:`mfjax.fracture.crack_lengths`), optional ``crack`` (index of
    the scene's [[solid.cracks]], default 0) and ``end`` (0: its first point, 1: its last,
    default 1); one data row. The Series is named ``arrest_length`` (kind "arrest",
    time 0)."""
    plist = [paths] if isinstance(paths, (str, Path)) else list(paths)
    if len(plist) != 1:
        raise ConfigError("--data", [str(p) for p in plist], "one arrest-length file (a solid "
                          "scene has one datum: columns arrest_length[, crack, end])")
    path = plist[0]
    cols = read_table(path)
    src = str(path)
    extra = sorted(set(cols) - set(ARREST_COLUMNS))
    if extra:
        raise ConfigError(f"{src}: column {extra[0]!r}", extra[0],
                          f"a column of an arrest-length file: {list(ARREST_COLUMNS)}")
    if "arrest_length" not in cols:
        raise ConfigError(f"{src}: columns", sorted(cols), "an 'arrest_length' column [m]")
    a = cols["arrest_length"]
    if a.shape[0] != 1:
        raise ConfigError(f"{src}: rows", int(a.shape[0]), "exactly one data row (one arrest "
                          "length of one crack tip)")
    if not (np.isfinite(a[0]) and a[0] > 0):
        raise ConfigError(f"{src}: column 'arrest_length'", float(a[0]), "a length > 0 [m]")
    idx = {}
    for k, default, ok in (("crack", 0, lambda v: v >= 0), ("end", 1, lambda v: v in (0, 1))):
        v = cols.get(k, np.array([float(default)]))[0]
        if not (np.isfinite(v) and float(v).is_integer() and ok(int(v))):
            raise ConfigError(f"{src}: column {k!r}", float(v), "an integer crack index >= 0"
                              if k == "crack" else "0 (first point) or 1 (last point)")
        idx[k] = int(v)
    s = Series("arrest_length", "arrest", np.zeros(1), a.copy(), None, src)
    return Observations((s,)), idx["crack"], idx["end"]


def write_csv(path, columns: dict) -> Path:
    """A CSV file from {name: 1-D array} (all of one length), full float precision."""
    names = list(columns)
    arrs = [np.asarray(columns[n], np.float64).reshape(-1) for n in names]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*arrs):
            w.writerow(["" if not math.isfinite(v) else repr(float(v)) for v in row])
    return Path(path)
