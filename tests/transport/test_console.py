"""The one live status line (rewritten on a terminal, periodic off one) and the one rule for
the exit status after a signal."""

from __future__ import annotations

import io
import signal

from transport.console import StatusPrinter, signal_exit_code


class _Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_off_a_terminal_a_line_is_printed_at_most_every_period():
    out, clock = io.StringIO(), _Clock()
    status = StatusPrinter(stream=out, tty=False, period_s=5.0, prefix="p: ", clock=clock)
    for k in range(40):  # 20 s of updates twice a second
        status(f"line {k}")
        clock.now_s += 0.5
    status.end()
    lines = out.getvalue().splitlines()
    assert lines == ["p: line 0", "p: line 10", "p: line 20", "p: line 30"]
    assert "\r" not in out.getvalue()


def test_on_a_terminal_every_update_rewrites_the_line_and_end_keeps_the_last():
    out = io.StringIO()
    status = StatusPrinter(stream=out, tty=True, prefix="ignored on a tty: ")
    status("one")
    status("two")
    status.end()
    assert out.getvalue() == "\rone\x1b[K\rtwo\x1b[K\n"


def test_end_prints_nothing_when_no_line_was_shown():
    out = io.StringIO()
    StatusPrinter(stream=out, tty=True).end()
    assert out.getvalue() == ""


def test_a_signal_exits_128_plus_it_unless_the_launcher_ends_the_mission():
    assert signal_exit_code(None) == 0
    assert signal_exit_code(signal.SIGINT) == 130
    assert signal_exit_code(signal.SIGTERM) == 143
    assert signal_exit_code(signal.SIGTERM, launched=True) == 0
    assert signal_exit_code(signal.SIGINT, launched=True) == 130
