"""aisc view in a real browser: headless Chromium (Debian's package) through Playwright.

The page is opened on a running lockstep world; the test steps the world and reads the
robot's drawn position back from the page (``window.aisView.drawn``), then checks a recording
page's pause and seek. Screenshots land in the test's tmp dir (or ``$AIS_VIEW_SHOTS``).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from ais.client.bus import Bus
from ais.client.trial import TrialSpec, run_trial
from ais.client.player import PlayerClient
from ais.client.proxies import Position2dProxy
from ais.client.tools.mcapfile import read_recording
from ais.client.tools.trialhooks import trial_hooks
from ais.client.tools.view.server import ViewServer
from ais.client.tools.view.sources import LiveSource, RecordingSource
from ais.proto import decode
from ais.proto.sim import Clock, Frame
from netutil import serving

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def _browser_or_skip():
    if not os.path.exists(CHROMIUM):
        pytest.skip("no chromium browser here (Debian: apt-get install -y chromium); .ci/run installs it")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is in the test extra")
    return sync_api


@pytest.fixture
def page(tmp_path: Path) -> Iterator[object]:
    """A headless Chromium page (the system browser; Playwright downloads none)."""
    sync_api = _browser_or_skip()
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            pg = browser.new_page(viewport={"width": 1200, "height": 760})
            errors: list[str] = []
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.errors = errors  # type: ignore[attr-defined]
            yield pg
            assert not errors, errors
        finally:
            browser.close()


def _shot(page, tmp_path: Path, name: str) -> Path:
    folder = Path(os.environ.get("AIS_VIEW_SHOTS", tmp_path))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    page.screenshot(path=str(path))
    assert path.stat().st_size > 10_000  # a drawn page, not a blank one
    return path


DRAWN_AT = "(seq) => { const d = window.aisView.drawn.pioneer; return d !== undefined && d.seq === seq; }"


def test_the_live_page_draws_the_robot_where_the_world_has_it(page, tmp_path: Path) -> None:
    with serving(world="W1") as node, Bus(node.endpoints[0]) as bus:
        source = LiveSource(bus)
        server = ViewServer(source, port=0).start()
        try:
            with PlayerClient(node.endpoints[0], timeout_s=10) as client:
                client.reset(0)
                pos = Position2dProxy(client, robot="pioneer")
                client.read()
                page.goto(server.url)
                page.wait_for_function(DRAWN_AT, arg=client.seq, timeout=20_000)
                first = page.evaluate("window.aisView.drawn.pioneer")
                world = page.evaluate("window.aisView.world")
                assert world["map"]["world"] == "W1" and len(world["map"]["segments_m"]) > 4
                assert world["robots"]["pioneer"]["body"]["size_x"] == pytest.approx(0.44)
                for turn in (0.0, 0.6, -0.6):
                    pos.set_speed(0.4, turn)
                    for _ in range(15):
                        client.read()
                    truth = client.task_state("pioneer").pose
                    page.wait_for_function(DRAWN_AT, arg=client.seq, timeout=20_000)
                    drawn = page.evaluate("window.aisView.drawn.pioneer")
                    assert (drawn["x"], drawn["y"], drawn["yaw"]) == pytest.approx((truth.x, truth.y, truth.yaw))
                    # On the canvas: the same displacement, scaled, with y pointing up.
                    s = drawn["scale"]
                    assert drawn["cx"] - first["cx"] == pytest.approx((truth.x - first["x"]) * s, abs=1e-6)
                    assert drawn["cy"] - first["cy"] == pytest.approx(-(truth.y - first["y"]) * s, abs=1e-6)
                assert abs(drawn["x"] - first["x"]) + abs(drawn["y"] - first["y"]) > 0.5  # it did move
                trail = page.evaluate("window.aisView.trails.pioneer.length")
                assert trail >= 5
                _shot(page, tmp_path, "view-live.png")
        finally:
            server.stop()
            source.close()


def test_a_recording_page_pauses_and_seeks(page, tmp_path: Path) -> None:
    out = tmp_path / "trial.mcap"
    with serving(world="W2") as node, PlayerClient(node.endpoints[0], timeout_s=10) as client:
        with trial_hooks(client, "pioneer", record=out) as on_step:
            run_trial(client, TrialSpec(robot="pioneer", controller="idiotypic", max_time_s=10.0, seed=2), on_step=on_step)
    poses = {}
    for rec in read_recording(out):
        if rec.key == "ais/sim/frame" and rec.kind == "sample":
            clock = decode(decode(rec.payload, Frame).clock, Clock)
            poses[clock.seq] = clock.tasks["pioneer"].pose
    source = RecordingSource(out)
    server = ViewServer(source, port=0).start()
    try:
        page.goto(server.url)
        page.wait_for_function("window.aisView.frames > 2", timeout=20_000)
        assert page.is_visible("#controls")
        page.click("#play")  # pause
        page.wait_for_function("window.aisView.frame.playing === false", timeout=10_000)
        page.evaluate("document.getElementById('slider').value = 5.0;"
                      " document.getElementById('slider').dispatchEvent(new Event('input'))")
        page.wait_for_function("Math.abs(window.aisView.frame.play_t - 5.0) < 1e-6", timeout=10_000)
        drawn = page.evaluate("window.aisView.drawn.pioneer")
        truth = poses[drawn["seq"]]
        assert drawn["t"] == pytest.approx(5.0, abs=0.051)
        assert (drawn["x"], drawn["y"]) == pytest.approx((truth.x, truth.y))
        ctl = page.evaluate("window.aisView.frame.robots.pioneer.ctl")
        assert ctl is not None and 1 <= ctl["antigen"] <= 8  # the controller's state is shown
        _shot(page, tmp_path, "view-recording.png")
    finally:
        server.stop()
