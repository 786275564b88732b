"""What the long-running commands (``swarm``, ``agent``, ``ground``) show a person while they
run, and how a signal ends them.

:class:`StatusPrinter` is the one live status line: rewritten in place on a terminal, one line
every ``period_s`` otherwise (a log file gets a line every few seconds, not one per update).
:func:`signal_exit_code` is the one rule for the exit status after a stop on a signal,
:data:`STOP_HELP` the sentence each command's ``--help`` says it in.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["STATUS_PERIOD_S", "STOP_HELP", "StatusPrinter", "signal_exit_code"]

#: Off a terminal, one status line at most this often, s.
STATUS_PERIOD_S = 5.0

#: How a command ends on a signal, as every ``--help`` says it.
STOP_HELP = (
    "Ctrl-C (SIGINT) stops it cleanly and exits 130, SIGTERM likewise with 143 (128 + the "
    "signal); a process that 'emberline swarm' started exits 0 when the launcher stops it."
)


def signal_exit_code(signum: int | None, *, launched: bool = False) -> int:
    """The exit status after a clean stop: 0 without a signal or, for a process a launcher
    started (``--parent-pid``), on the SIGTERM that ends its mission; else 128 + the signal
    (130 for Ctrl-C, 143 for SIGTERM)."""
    if signum is None or (launched and signum == signal.SIGTERM):
        return 0
    return 128 + int(signum)


class StatusPrinter:
    """The live status line on ``stream`` (stderr): on a terminal every call rewrites it; off
    one, a call prints a line when ``period_s`` has passed since the last one printed.

    Call :meth:`end` before printing anything else, so that the last line is kept whole.
    """

    def __init__(
        self,
        *,
        stream: TextIO | None = None,
        tty: bool | None = None,
        period_s: float = STATUS_PERIOD_S,
        prefix: str = "",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.period_s = period_s
        self.prefix = prefix
        self._clock = clock
        self._printed_at: float | None = None
        self.count = 0  # lines shown

    def __call__(self, line: str) -> None:
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            now = self._clock()
            if self._printed_at is not None and now - self._printed_at < self.period_s:
                return
            self._printed_at = now
            self.stream.write(self.prefix + line + "\n")
        self.count += 1
        self.stream.flush()

    def end(self) -> None:
        """Finish the rewritten line on a terminal (nothing to do off one)."""
        if self.tty and self.count:
            self.stream.write("\n")
            self.stream.flush()
