"""The viewer in a real headless Chromium (Debian's, driven by Playwright; never `playwright install`).

Skips when /usr/bin/chromium is absent, unless UUV_REQUIRE_BROWSER=1 (CI), then fails.
Artifacts: tests/artifacts/viewer.png (screenshot), tests/artifacts/viewer_rate.json.
"""

from __future__ import annotations

import io
import json
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = Path(__file__).parent / "artifacts"
pytestmark = pytest.mark.browser

if not CHROMIUM.exists():
    if os.environ.get("UUV_REQUIRE_BROWSER") == "1":
        raise RuntimeError(f"UUV_REQUIRE_BROWSER=1 but {CHROMIUM} is missing (apt-get install chromium)")
    pytest.skip(f"{CHROMIUM} not found (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import Browser, Page, sync_playwright  # noqa: E402

from uuv_mujoco.scenario import Scenario, load_scenario  # noqa: E402
from uuv_mujoco.viewer import ViewerApp, write_html_recording  # noqa: E402

from test_viewer_unit import SCENARIO_TOML  # noqa: E402

# Counts, in the page, the message batches the websocket worker hands to the main thread
# (viser's socket lives in a Web Worker, which Playwright's websocket events do not see),
# and how many of them carry a hull update.
COUNT_SCRIPT = """
window.__uuv = {batches: [], hull: []};
const W = window.Worker;
window.Worker = class extends W {
  constructor(...a) {
    super(...a);
    this.addEventListener('message', (e) => {
      const now = performance.now();
      const d = e.data;
      if (!d || d.type !== 'message_batch') return;
      window.__uuv.batches.push(now);
      if (d.messages.some((m) => m && m.name === '/hull')) window.__uuv.hull.push(now);
    });
  }
};
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Scenario:
    p = tmp_path_factory.mktemp("sc") / "viewer_test.toml"
    p.write_text(SCENARIO_TOML)
    return load_scenario(p)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


@pytest.fixture()
def app(scenario: Scenario) -> Iterator[ViewerApp]:
    a = ViewerApp(scenario, port=free_port(), speed=10.0)
    yield a
    assert not a.runner.stats.errors, a.runner.stats.errors
    a.stop()


def open_page(browser: Browser, url: str) -> Page:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    ctx.add_init_script(COUNT_SCRIPT)
    page = ctx.new_page()
    page.goto(url)
    page.wait_for_selector("canvas", timeout=30_000)
    page.get_by_role("button", name="Play").wait_for(timeout=30_000)
    return page


def wait_for(cond, timeout: float = 15.0) -> bool:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False


def pixels(page: Page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"), dtype=float)


def test_page_loads_and_canvas_is_not_blank(browser: Browser, app: ViewerApp) -> None:
    page = open_page(browser, app.url)
    try:
        time.sleep(1.5)  # let the scene arrive and render
        canvas = page.locator("canvas").first
        from PIL import Image

        img = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB"), dtype=float)
        assert img.std() > 10.0, "the WebGL canvas is blank"
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    finally:
        page.context.close()


def test_play_advances_the_simulation(browser: Browser, app: ViewerApp) -> None:
    page = open_page(browser, app.url)
    try:
        assert app.runner.snapshot.t == 0.0
        page.get_by_role("button", name="Play").click()
        assert wait_for(lambda: app.runner.snapshot.t > 2.0), "Play did not start the sim"
        # The telemetry in the page follows.
        page.get_by_text("status running").wait_for(timeout=10_000)
        page.get_by_role("button", name="Pause").click()
        assert wait_for(lambda: not app.runner.playing)
        t = app.runner.snapshot.t
        time.sleep(0.3)
        assert app.runner.snapshot.t == t
        page.get_by_role("button", name="Step").click()
        assert wait_for(lambda: app.runner.snapshot.t > t)
    finally:
        page.context.close()


def test_update_rate_and_screenshot(browser: Browser, app: ViewerApp) -> None:
    page = open_page(browser, app.url)
    try:
        page.get_by_role("button", name="Play").click()
        assert wait_for(lambda: app.runner.snapshot.t > 1.0)
        w0, t0, f0 = time.perf_counter(), app.runner.snapshot.t, app.flushes
        js0 = page.evaluate("performance.now()")
        time.sleep(3.0)
        js1 = page.evaluate("performance.now()")
        w1, t1, f1 = time.perf_counter(), app.runner.snapshot.t, app.flushes
        counts = page.evaluate("window.__uuv")
        hull = [x for x in counts["hull"] if js0 <= x <= js1]
        batches = [x for x in counts["batches"] if js0 <= x <= js1]
        rate = {
            "speed_requested": 10.0,
            "sim_real_time_factor": (t1 - t0) / (w1 - w0),
            "server_flushes_hz": (f1 - f0) / (w1 - w0),
            "browser_batches_hz": len(batches) / ((js1 - js0) / 1000),
            "browser_hull_updates_hz": len(hull) / ((js1 - js0) / 1000),
        }
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "viewer_rate.json").write_text(json.dumps(rate, indent=2))
        page.screenshot(path=str(ARTIFACTS / "viewer.png"))
        print(rate)
        assert rate["sim_real_time_factor"] >= 9.0
        assert rate["server_flushes_hz"] >= 30.0
        assert rate["browser_hull_updates_hz"] >= 30.0, rate
    finally:
        page.context.close()


def test_replan_changes_the_path(browser: Browser, app: ViewerApp) -> None:
    page = open_page(browser, app.url)
    try:
        before = app.runner.plan.waypoints.copy()
        seed = page.get_by_label("Seed")
        seed.fill("12")
        seed.press("Enter")
        assert wait_for(lambda: app.seed_in.value == 12), "the seed input did not reach the server"
        assert app.runner.plan.seed != 12  # editing the seed alone does not replan
        page.get_by_role("button", name="Replan").click()
        assert wait_for(lambda: app.runner.plan.seed == 12), "Replan did not replan"
        after = app.runner.plan.waypoints
        assert after.shape != before.shape or not np.allclose(after, before)
        page.get_by_text("rrt seed 12").wait_for(timeout=10_000)
    finally:
        page.context.close()


def test_disconnecting_a_client_mid_run_leaves_the_sim_running(
    browser: Browser, app: ViewerApp
) -> None:
    first = open_page(browser, app.url)
    second = open_page(browser, app.url)
    try:
        first.get_by_role("button", name="Play").click()
        assert wait_for(lambda: app.runner.snapshot.t > 1.0)
        second.context.close()  # one viewer leaves mid-run
        t = app.runner.snapshot.t
        assert wait_for(lambda: app.runner.snapshot.t > t + 3.0), "sim stalled"
        assert wait_for(lambda: len(app.server.get_clients()) == 1)
        # A new client joins mid-run and gets the scene.
        third = open_page(browser, app.url)
        third.get_by_text("status running").wait_for(timeout=10_000)
        third.context.close()
        t = app.runner.snapshot.t
        assert wait_for(lambda: app.runner.snapshot.t > t + 1.0)
        assert app.runner.alive
    finally:
        first.context.close()


def test_html_recording_plays_without_python(
    browser: Browser, scenario: Scenario, tmp_path: Path
) -> None:
    from uuv_mujoco.mission import run_mission

    res = run_mission(scenario)
    html = write_html_recording(res, scenario, tmp_path / "rec.html", speed=20.0, fps=10.0)
    ctx = browser.new_context(viewport={"width": 1000, "height": 700})
    try:
        page = ctx.new_page()
        page.goto(html.as_uri())
        page.wait_for_selector("canvas", timeout=30_000)
        time.sleep(2.0)
        img = pixels(page)
        assert img.std() > 10.0
    finally:
        ctx.close()
