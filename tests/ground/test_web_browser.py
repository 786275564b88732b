"""The live map in a real browser: Debian's chromium, headless, driven by Playwright. The page
draws the fire map and every UAV, moves them when the picture changes (Server-Sent Events), and
reconnects when the bridge restarts. Skipped where chromium is not installed (``.ci/run``
installs it, so CI always runs it)."""

from __future__ import annotations

import json
import math
import shutil
import socket

import pytest

import codec
from ground.picture import TeamPicture
from ground.web import WebMap

pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def _picture(t_ms: int, dx: float, radius: float) -> TeamPicture:
    pic = TeamPicture(map_cell_m=1.0)
    for i in range(3):
        st = codec.State(
            sender=i, seq=1, ts_ms=t_ms, term=1, leader=0, role=codec.Role(1 if i == 0 else 0),
            mode=codec.Mode.NOMINAL, pose=codec.Pose(-80.0 + 20 * i + dx, -90.0, 80.0, 0.0),
            vx_mps=8.0, vy_mps=0.0, vz_mps=0.0, health=1.0, gnss=codec.GnssStatus.NOMINAL,
            battery_frac=0.9, pos_sigma_m=0.5,
        )  # fmt: skip
        pic.offer(f"state/{i}", i, codec.encode(st), t_ms / 1000)
    ring = tuple(
        (radius * math.cos(a), radius * math.sin(a)) for a in (k * math.pi / 24 for k in range(48))
    )
    g = codec.Guidance(
        sender=0, seq=t_ms % 65536, ts_ms=t_ms, term=1, gsd_m=0.2, eps_m=0.4,
        pose=codec.Pose(-80.0 + dx, -90.0, 80.0, 0.0), v_mps=8.0,
        polylines=(codec.Polyline(ring, True),),
        footprint=((-120.0, -120.0), (120.0, -120.0), (120.0, 120.0), (-120.0, 120.0)),
    )  # fmt: skip
    pic.offer("guidance", 0, codec.encode(g), t_ms / 1000)
    return pic


def _publish(web: WebMap, pic: TeamPicture, now_s: float) -> None:
    web.publish(json.dumps(pic.snapshot(now_s)).encode())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs it)")
def test_the_live_map_draws_the_fire_and_each_uav_moves_them_and_reconnects(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    port = _free_port()
    web = WebMap("127.0.0.1", port).start()
    _publish(web, _picture(1000, 0.0, 50.0), 1.0)
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.goto(web.url)
            page.wait_for_function("document.querySelectorAll('g.uav').length === 3", timeout=20000)
            assert page.locator("path.fire-map").get_attribute("d").count("M") >= 1
            assert page.locator("path.stretch.fresh").count() >= 1
            assert page.locator("path.view").count() == 1
            x0 = page.locator("g.uav[data-id='1']").get_attribute("transform")
            page.screenshot(path=str(tmp_path / "live-map.png"))
            # the team moves on and the fire grows: pushed over the event stream
            _publish(web, _picture(3000, 40.0, 70.0), 3.0)
            page.wait_for_function(
                "document.querySelector(\"g.uav[data-id='1']\").getAttribute('transform')"
                f" !== '{x0}'",
                timeout=20000,
            )
            assert page.locator("#link").text_content() == "live"
            # the bridge restarts on the same port: the page reconnects by itself
            web.close()
            page.wait_for_function(
                "document.getElementById('link').textContent !== 'live'", timeout=20000
            )
            web = WebMap("127.0.0.1", port).start()
            _publish(web, _picture(5000, 80.0, 75.0), 5.0)
            page.wait_for_function(
                "document.querySelector(\"g.uav[data-id='0']\").dataset.x === '0.0' || "
                "Number(document.querySelector(\"g.uav[data-id='0']\").dataset.x) === 0",
                timeout=30000,
            )
            assert page.locator("#link").text_content() == "live"
            browser.close()
    finally:
        web.close()
    shot = tmp_path / "live-map.png"
    assert shot.exists() and shot.stat().st_size > 10_000
