"""A router caps each link's radio traffic (``emberline router``'s default): a link flooding
``guidance`` is cut to the cap at the router, and another link's guidance still passes whole.
Real router process, raw Zenoh sessions; bounded waits only."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from transport.router import READY_PREFIX, free_tcp_endpoint
from transport.zenoh_config import GUIDANCE_CAP_HZ, radio_rate_limits, zenoh_config

zenoh = pytest.importorskip("zenoh")


def test_the_caps_cover_guidance_and_each_agents_beacons():
    (entry,) = radio_rate_limits(3)
    assert entry["flows"] == ["ingress"] and entry["messages"] == ["put", "delete"]
    keys = [(r["key_expr"], r["freq"]) for r in entry["rules"]]
    assert keys == [
        ("emberline/*/guidance", 40.0),
        ("emberline/*/state/0", 100.0),
        ("emberline/*/state/1", 100.0),
        ("emberline/*/state/2", 100.0),
        ("emberline/*/state/*", 300.0),
    ]
    assert [r["key_expr"] for r in radio_rate_limits()[0]["rules"]] == [
        "emberline/*/guidance",
        "emberline/*/state/*",
    ]


@pytest.fixture
def router():
    endpoint = free_tcp_endpoint()
    proc = subprocess.Popen(
        [sys.executable, "-m", "emberline", "router", "--listen", endpoint, "--agents", "2"],
        stdout=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()
    if not line.startswith(READY_PREFIX):
        proc.kill()
        pytest.fail(f"router did not start: {line!r}")
    yield endpoint
    proc.terminate()
    proc.wait(timeout=10)


def test_a_flooding_link_is_cut_to_the_cap_and_the_others_pass(router):
    key = "emberline/caps/guidance"
    got = {b"bad": 0, b"good": 0}
    lock = threading.Lock()

    def on(sample):
        with lock:
            got[sample.payload.to_bytes()[:4].rstrip(b"!")] += 1

    cfg = lambda: zenoh_config(mode="client", connect=[router])  # noqa: E731
    with zenoh.open(cfg()) as rx, zenoh.open(cfg()) as good, zenoh.open(cfg()) as bad:
        sub = rx.declare_subscriber(key, on)
        gp, bp = good.declare_publisher(key), bad.declare_publisher(key)
        # wait until the path works at all (bounded), then measure
        deadline = time.monotonic() + 10
        while got[b"good"] == 0 and time.monotonic() < deadline:
            gp.put(b"good")
            time.sleep(0.05)
        with lock:
            got.update({b"bad": 0, b"good": 0})
        t0 = time.monotonic()
        sent_good = sent_bad = 0
        next_good = t0
        while time.monotonic() - t0 < 2.0:
            bp.put(b"bad!")
            sent_bad += 1
            if time.monotonic() >= next_good:  # 10 Hz from the good link, under the cap
                gp.put(b"good")
                sent_good += 1
                next_good += 0.1
            time.sleep(0.0005)
        span = time.monotonic() - t0
        time.sleep(0.5)
        sub.undeclare()
    assert sent_bad > 4 * GUIDANCE_CAP_HZ * span  # the flood far exceeds the cap
    assert got[b"bad"] <= GUIDANCE_CAP_HZ * (span + 0.5) + 2
    assert got[b"good"] >= sent_good - 1
