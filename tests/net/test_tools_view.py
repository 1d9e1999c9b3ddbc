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
from netutil import hosting, serving

from ais.server.hosting import open_host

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
                pos = Position2dProxy(client, robot="pioneer")
                pos.take_control()  # the holder steps a lockstep world
                client.reset(0)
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


BEHAVIOURS = {1: "wander one way", 2: "wander both ways", 3: "turn forwards", 4: "turn on the spot",
              5: "turn backwards", 6: "track the target"}


def _colored_pixels(png: Path, box: dict, colors: list[tuple[int, int, int]], tol: int = 40) -> int:
    """Pixels of the screenshot inside ``box`` (a DOM bounding box) near one of ``colors``."""
    import matplotlib.image as mpimg
    import numpy as np

    img = (mpimg.imread(png)[..., :3] * 255).astype(int)
    x0, y0 = int(box["x"]), int(box["y"])
    crop = img[y0:y0 + int(box["height"]), x0:x0 + int(box["width"])]
    hits = np.zeros(crop.shape[:2], bool)
    for c in colors:
        hits |= (np.abs(crop - np.array(c)).max(axis=2) <= tol)
    return int(hits.sum())


def test_the_recording_page_plots_the_network_and_names_behaviours(page, tmp_path: Path) -> None:
    out = tmp_path / "trial.mcap"
    with serving(world="W2") as node, PlayerClient(node.endpoints[0], timeout_s=10) as client:
        with trial_hooks(client, "pioneer", record=out) as on_step:
            run_trial(client, TrialSpec(robot="pioneer", controller="idiotypic", max_time_s=20.0, seed=2), on_step=on_step)
    source = RecordingSource(out)
    server = ViewServer(source, port=0).start()
    try:
        page.goto(server.url)
        page.wait_for_function("window.aisView.frames > 2", timeout=20_000)
        page.click("#play")  # pause, then show the whole trial
        page.evaluate("document.getElementById('slider').value = 20.0;"
                      " document.getElementById('slider').dispatchEvent(new Event('input'))")
        page.wait_for_function("window.aisView.frame.play_t >= 19.9 && window.aisView.plots.pioneer", timeout=10_000)
        plots = page.evaluate("window.aisView.plots.pioneer")
        history = source.history["pioneer"]
        states = len(history)
        # c per set for the antigen presented now, at each of its presentations; e at every selection.
        now = history[-1]["antigen"]
        assert plots["antigen"] == now and plots["sets"] == 5
        assert plots["c"] == 5 * sum(1 for h in history if h["antigen"] == now) > 0 and plots["e"] == states > 3
        assert f"for antigen {now}" in page.inner_text(f"#plot-c-title-pioneer")
        # The behaviour's type has its Table 1 name beside its number.
        ctl = page.evaluate("window.aisView.frame.robots.pioneer.ctl")
        panel = page.inner_text("#panel")
        assert f"type {ctl['behaviour_type']} {BEHAVIOURS[ctl['behaviour_type']]}" in panel
        assert ctl["concentrations"] and len(ctl["concentrations"]) == 5
        # Trial time against the limit, a legend and a scale bar.
        assert page.inner_text("#clock").startswith("t = 20.0 / 900 s")
        legend = page.evaluate("window.aisView.legend")
        assert {"wall", "door sign", "goal zone", "pioneer trail (fades)"} <= set(legend)
        bar = page.evaluate("window.aisView.scalebar")
        assert bar["px"] == pytest.approx(bar["metres"] * page.evaluate("window.aisView.drawn.pioneer.scale"))
        # The screenshot shows the concentration plot: its canvas holds the sets' line colours.
        shot = _shot(page, tmp_path, "view-plots.png")
        box = page.locator("#plot-c-pioneer").bounding_box()
        sets = [(0x4E, 0x9C, 0xFF), (0xFF, 0xB3, 0x47), (0x7B, 0xD8, 0x8F), (0xFF, 0x6B, 0x8B), (0xC7, 0x92, 0xEA)]
        assert _colored_pixels(shot, box, sets) > 150
        # Seek back: the plots show only what had happened by then.
        page.evaluate("document.getElementById('slider').value = 2.0;"
                      " document.getElementById('slider').dispatchEvent(new Event('input'))")
        page.wait_for_function("Math.abs(window.aisView.frame.play_t - 2.0) < 1e-6", timeout=10_000)
        early = page.evaluate("window.aisView.plots.pioneer.e")
        assert early == sum(1 for h in source.history["pioneer"] if h["play_t"] <= 2.0 + 1e-6) < states
    finally:
        server.stop()


def test_the_live_page_shows_the_camera_with_blobs_and_zooms_and_pans(page, tmp_path: Path) -> None:
    host = open_host(["pioneer"], world="W2", driver_options={"sim": {"image_hz": 10.0}})
    with hosting(host, lockstep=True) as node, Bus(node.endpoints[0]) as bus:
        source = LiveSource(bus)
        server = ViewServer(source, port=0).start()
        try:
            with PlayerClient(node.endpoints[0], timeout_s=10) as client:
                Position2dProxy(client, robot="pioneer").take_control()
                client.read()
                page.goto(server.url)
                page.wait_for_function("window.aisView.drawn['pioneer/camera/0'] &&"
                                       " window.aisView.drawn['pioneer/camera/0'].image", timeout=20_000)
                cam = page.evaluate("window.aisView.cameras['pioneer/camera/0']")
                assert (cam["width"], cam["height"]) == (80, 60)
                before = page.evaluate("window.aisView.drawn.pioneer")
                box = page.locator("#world").bounding_box()
                x, y = box["x"] + before["cx"], box["y"] + before["cy"]
                page.mouse.move(x, y)
                page.mouse.wheel(0, -300)  # zoom in about the robot
                client.read()
                page.wait_for_function(f"window.aisView.drawn.pioneer.scale > {before['scale'] * 1.5}", timeout=10_000)
                zoomed = page.evaluate("window.aisView.drawn.pioneer")
                assert abs(zoomed["cx"] - before["cx"]) < 3 and abs(zoomed["cy"] - before["cy"]) < 3  # stays put
                page.mouse.move(x, y)
                page.mouse.down()
                page.mouse.move(x - 100, y + 40, steps=5)
                page.mouse.up()
                client.read()
                page.wait_for_function(f"window.aisView.drawn.pioneer.seq === {client.seq}", timeout=10_000)
                panned = page.evaluate("window.aisView.drawn.pioneer")
                assert panned["cx"] - zoomed["cx"] == pytest.approx(-100, abs=2)
                assert panned["cy"] - zoomed["cy"] == pytest.approx(40, abs=2)
                _shot(page, tmp_path, "view-camera.png")
        finally:
            server.stop()
            source.close()
