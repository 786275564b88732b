"""Suite-wide settings: the time limit and the xdist group of tests marked ``slow``.

Every test has a time limit (``timeout`` in ``pyproject.toml``), so that a stuck one fails with
its stack instead of holding the suite. Tests marked ``slow`` start processes or fly whole
missions: they get :data:`SLOW_TIMEOUT_S` unless they set their own ``@pytest.mark.timeout``.

``make test`` runs the suite on two pytest-xdist workers with ``--dist loadgroup``. The ``slow``
tests share one group, so they run one after another on one worker, never two missions at
once, while the other worker takes the short tests beside them. A slow module with nothing on
real time (an in-process grid on simulated time, a wheel build) names its own group with
``pytest.mark.xdist_group("...")``: it then runs on whichever worker is free, its module
fixtures built once, beside the missions. A plain ``pytest`` runs everything in turn.
"""

from __future__ import annotations

import signal

import pytest

#: time limit of a ``slow`` test, s (a few times its duration on a loaded 2-core machine)
SLOW_TIMEOUT_S = 240


def pytest_configure(config: pytest.Config) -> None:
    # A run started in the background by a non-interactive shell (``make test &``, a CI runner)
    # inherits SIGINT ignored, and so would every process a test starts: an `emberline` command
    # then rightly ignores the Ctrl-C a test sends it. The tests want a terminal's Ctrl-C.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("slow") and not item.get_closest_marker("timeout"):
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT_S))
        if item.get_closest_marker("slow") and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group("processes"))
