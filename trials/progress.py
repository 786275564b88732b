"""The grid's one-line progress bar with an ETA (stderr)."""

from __future__ import annotations

import time
from typing import TextIO

from trials.grid import Trial

__all__ = ["ProgressBar", "fmt_duration"]


class ProgressBar:
    """A one-line progress bar; the ETA extrapolates the wall time per cell executed so far
    (reused cells excluded), which also accounts for the number of workers and the machine's
    load."""

    def __init__(self, stream: TextIO, total: int, *, width: int = 24, clock=time.monotonic):
        self._stream, self._total, self._width, self._clock = stream, total, width, clock
        self._start = clock()
        self._executed = 0
        self._tty = getattr(stream, "isatty", lambda: False)()
        self._failed = 0

    def step(
        self, done: int, total: int, label: str, *, failed: bool = False, reused: bool = False
    ) -> None:
        """One more cell finished (``done`` of ``total``); ``label`` ends the line."""
        elapsed_s = self._clock() - self._start
        self._executed += not reused
        self._failed += failed
        remaining = total - done
        per_cell_s = elapsed_s / self._executed if self._executed else None
        eta = "--" if per_cell_s is None else fmt_duration(per_cell_s * remaining)
        filled = int(self._width * done / max(total, 1))
        bar = "#" * filled + "." * (self._width - filled)
        line = (
            f"[{bar}] {done}/{total} {100 * done / max(total, 1):3.0f}% "
            f"elapsed {fmt_duration(elapsed_s)} ETA {eta} failed {self._failed} | {label}"
        )
        self._stream.write(("\r" + line + "\x1b[K") if self._tty else line + "\n")
        self._stream.flush()

    def update(self, done: int, total: int, trial: Trial, row: dict) -> None:
        """One more run of the trial grid, labelled with its coordinates and status."""
        label = (
            f"loss={trial.loss:g} burst={trial.burst:g} beacon={trial.beacon_hz:g}Hz "
            f"seed={trial.seed} {row.get('status')}"
        )
        failed = row.get("status") != "ok"
        self.step(done, total, label, failed=failed, reused=bool(row.get("reused")))

    def close(self) -> None:
        if self._tty:
            self._stream.write("\n")
            self._stream.flush()


def fmt_duration(seconds: float) -> str:
    seconds = max(0, round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m{secs:02d}s" if hours else f"{minutes}m{secs:02d}s"
