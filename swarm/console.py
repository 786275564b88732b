"""What ``emberline swarm`` shows a person: the live status line (``transport.console``'s
:class:`StatusPrinter`, the one every long-running command uses), the summary table and the
files written, and how Ctrl-C and SIGTERM stop a mission (exit 130 and 143,
``transport.console.signal_exit_code``)."""

from __future__ import annotations

from pathlib import Path

from transport.console import StatusPrinter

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


def print_summary(summary: dict, out_dir) -> None:
    from swarm.status import format_summary_table

    print(format_summary_table(summary))
    print("outputs: " + ", ".join(output_paths(out_dir)))


def output_paths(out_dir) -> list[str]:
    """Full paths of the files a mission wrote in ``out_dir`` (directories end in ``/``), in
    the order summary.json, events.jsonl, tracks.png, coverage.png, truth.jsonl, mission.mcap,
    foxglove-layout.json, logs/."""
    out = Path(out_dir).resolve()
    paths = []
    names = (
        "summary.json",
        "events.jsonl",
        "tracks.png",
        "coverage.png",
        "truth.jsonl",
        "mission.mcap",
        "foxglove-layout.json",
        "logs",
    )
    for name in names:
        path = out / name
        if path.is_dir():
            paths.append(f"{path}/")
        elif path.exists():
            paths.append(str(path))
    return paths
