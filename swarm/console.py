"""What ``emberline swarm`` shows a person: the live status line, the summary table and the
files written, and how Ctrl-C and SIGTERM stop a mission (exit 130 and 143)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["Interrupts", "StatusPrinter", "Terminated", "output_paths", "print_summary"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that both stop the mission the same way."""


class Interrupts:
    """While active, SIGTERM raises ``Terminated`` (once: a second one during the clean
    shutdown is ignored); ``code`` is the exit status an interruption should give."""

    def __init__(self) -> None:
        self.code = 130
        self._previous = None

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._on_term)
        return self

    def _on_term(self, signum, frame) -> None:
        import signal

        self.code = 128 + signum
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Terminated()

    def interrupted(self, exc: BaseException) -> int:
        if isinstance(exc, Terminated):
            self.code = 143
        return self.code

    def __exit__(self, *exc) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


class StatusPrinter:
    """Rewrites one stderr line on a terminal; prints a line every few seconds otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.count = 0

    def __call__(self, line: str) -> None:
        self.count += 1
        if self.tty:
            print("\r" + line + "\x1b[K", end="", file=sys.stderr, flush=True)
        elif self.count % 10 == 1:
            print(line, file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.tty and self.count:
            print(file=sys.stderr)


def print_summary(summary: dict, out_dir) -> None:
    from swarm.status import format_summary_table

    print(format_summary_table(summary))
    print("outputs: " + ", ".join(output_paths(out_dir)))


def output_paths(out_dir) -> list[str]:
    """Full paths of the files a mission wrote in ``out_dir`` (directories end in ``/``), in
    the order summary.json, events.jsonl, tracks.png, truth.jsonl, logs/."""
    out = Path(out_dir).resolve()
    paths = []
    names = ("summary.json", "events.jsonl", "tracks.png", "coverage.png", "truth.jsonl", "logs")
    for name in names:
        path = out / name
        if path.is_dir():
            paths.append(f"{path}/")
        elif path.exists():
            paths.append(str(path))
    return paths
