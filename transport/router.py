"""A Zenoh router process for a swarm: ``emberline router --listen ENDPOINT``.

Agents (in client mode) connect to it; it forwards their publications and liveliness tokens
to each other. Routing is Zenoh's own (native threads), so this process does nothing but hold
the session open until SIGTERM/SIGINT. It prints one line ``emberline router: listening on
<endpoints>`` on stdout once the session is open, which a launcher can wait for.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import socket
import sys
import threading
from collections.abc import Sequence

__all__ = ["READY_PREFIX", "free_tcp_endpoint", "run_router"]

#: The line a launcher waits for on the router's stdout.
READY_PREFIX = "emberline router: listening on "
_PR_SET_PDEATHSIG = 1


def run_router(
    listen: Sequence[str],
    *,
    connect: Sequence[str] = (),
    scouting: bool = False,
    parent_pid: int | None = None,
    stop: threading.Event | None = None,
    tls=None,
    access_control: dict | None = None,
    downsampling: list | None = None,
) -> int:
    """Open a Zenoh router session on ``listen`` and hold it until ``stop`` or a signal; the
    exit status (``transport.console.signal_exit_code``).

    Parameters
    ----------
    listen : sequence of str
        Endpoints to listen on, e.g. ``["tcp/127.0.0.1:7447"]``.
    connect : sequence of str
        Other routers to join (to span hosts).
    scouting : bool
        Multicast scouting (off by default: agents connect explicitly).
    parent_pid : int, optional
        Exit when this parent process dies (Linux ``PR_SET_PDEATHSIG`` plus a check).
    stop : threading.Event, optional
        Set it to stop (tests); by default SIGTERM/SIGINT stop the router.
    tls : transport.tls.TlsIdentity, optional
        Mutual TLS on every link (the router's certificate).
    access_control : dict, optional
        Rules the router enforces on every link (``transport.acl``).
    downsampling : list, optional
        Per-link rate caps (``transport.zenoh_config.radio_rate_limits``).

    Raises
    ------
    transport.zenoh_config.ZenohBusError
        The session cannot be opened (a port in use, a bad endpoint, a TLS file).
    """
    import zenoh

    from transport.console import signal_exit_code
    from transport.zenoh_config import ZenohBusError, zenoh_config

    if parent_pid is not None and sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent_pid:
            return 1
    stop = stop or threading.Event()
    signalled: list[int] = []
    if threading.current_thread() is threading.main_thread():

        def on_signal(signum, _frame) -> None:
            signalled.append(signum)
            stop.set()

        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, on_signal)
    cfg = zenoh_config(
        mode="router",
        listen=listen,
        connect=connect,
        scouting=scouting,
        tls=tls,
        access_control=access_control,
        downsampling=downsampling,
    )
    if tls is not None:
        from transport.tls import tls_endpoint

        listen = [tls_endpoint(e) for e in listen]
    try:
        session = zenoh.open(cfg)
    except Exception as exc:  # zenoh.ZError: an endpoint in use, malformed, a TLS file
        raise ZenohBusError.from_zenoh(exc, listen) from exc
    with session:
        print(READY_PREFIX + " ".join(listen), flush=True)
        while not stop.wait(0.5):
            if parent_pid is not None and os.getppid() != parent_pid:
                break
    return signal_exit_code(signalled[0] if signalled else None, launched=parent_pid is not None)


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A ``tcp/host:port`` endpoint on a port that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind((host, 0))
        port = sock.getsockname()[1]
    return f"tcp/{host}:{port}"
