"""A dependency-free progress bar for long runs (stderr): simulated time, steps/s, ETA."""
from __future__ import annotations

import sys
import time


def _fmt_s(s: float) -> str:
    if s != s or s == float("inf"):
        return "--"
    s = int(round(s))
    return f"{s // 60}:{s % 60:02d}" if s >= 60 else f"{s}s"


class Progress:
    """``update(t, step)`` redraws one line ``[####....] t = 0.120/0.600 s  812 steps/s
    ETA 0:12``. The rate is measured from the first update (so compilation is not counted
    in the ETA). ``enabled=False`` makes it silent; on a non-terminal stream only every
    ``10 %`` is written, each on its own line, to keep logs short."""

    def __init__(self, t_end: float, stream=None, width: int = 28, enabled: bool = True,
                 label: str = ""):
        self.t_end = float(t_end)
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.enabled = enabled
        self.label = label
        self.t0 = None
        self.s0 = 0
        self.t_sim0 = 0.0
        self.last_decile = -1
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self, t: float, step: int, now: float | None = None) -> str:
        now = time.perf_counter() if now is None else now
        frac = min(max(t / self.t_end, 0.0), 1.0) if self.t_end > 0 else 1.0
        fill = int(round(frac * self.width))
        el = now - self.t0 if self.t0 is not None else 0.0
        rate = (step - self.s0) / el if el > 0 else float("nan")
        sim_rate = (t - self.t_sim0) / el if el > 0 else float("nan")
        eta = (self.t_end - t) / sim_rate if sim_rate and sim_rate > 0 else float("nan")
        rate_s = f"{rate:7.0f} steps/s" if rate == rate else "    -- steps/s"
        return (f"{self.label}[{'#' * fill}{'.' * (self.width - fill)}] "
                f"t = {t:.4g}/{self.t_end:.4g} s  {rate_s}  ETA {_fmt_s(eta)}")

    def update(self, t: float, step: int) -> None:
        now = time.perf_counter()
        if self.t0 is None:
            self.t0, self.s0, self.t_sim0 = now, step, t
        if not self.enabled:
            return
        text = self.line(t, step, now)
        if self.tty:
            self.stream.write("\r" + text)
        else:
            dec = int(10 * min(max(t / self.t_end, 0.0), 1.0)) if self.t_end > 0 else 10
            if dec == self.last_decile:
                return
            self.last_decile = dec
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


class IterationProgress:
    """Progress of an iterative fit (``mfjax calibrate``): ``iteration(it, total, loss,
    values)`` redraws one line ``[####....] iter 3/50  loss 1.2e-03  c0 = 15.1  0:42`` on a
    terminal and writes one plain line per iteration otherwise (logs keep the history);
    calling the object with a message (``bar("compiled ...")``) writes that message on its
    own line (on a terminal below the bar, which is redrawn at the next iteration).
    ``enabled=False``: silent."""

    def __init__(self, stream=None, width: int = 20, enabled: bool = True, label: str = ""):
        self.stream = sys.stderr if stream is None else stream
        self.width, self.enabled, self.label = width, enabled, label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._open = False  # a bar line without its newline is on the terminal
        self._last = 0

    def line(self, it: int, total: int, loss: float, values: dict, now=None) -> str:
        now = time.perf_counter() if now is None else now
        frac = min(max(it / total, 0.0), 1.0) if total else 1.0
        fill = int(round(frac * self.width))
        vals = "  ".join(f"{k} = {v:.6g}" for k, v in values.items())
        return (f"{self.label}[{'#' * fill}{'.' * (self.width - fill)}] iter {it}/{total}  "
                f"loss {loss:.6e}  {vals}  {_fmt_s(now - self.t0)}")

    def iteration(self, it: int, total: int, loss: float, values: dict) -> None:
        if not self.enabled:
            return
        text = self.line(it, total, loss, values)
        if self.tty:
            pad = max(0, self._last - len(text))
            self.stream.write("\r" + text + " " * pad)
            self._open, self._last = True, len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def __call__(self, message: str) -> None:
        if not self.enabled:
            return
        if self._open:
            self.stream.write("\n")
            self._open, self._last = False, 0
        self.stream.write(message + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
