"""The viewer in a real headless Chromium (Debian's, via Playwright; never `playwright install`).

Skips when /usr/bin/chromium is absent, unless UUV_REQUIRE_BROWSER=1 (CI), then fails.
Artifacts: tests/artifacts/viewer.png (screenshot), tests/artifacts/viewer_rate.json.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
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
        raise RuntimeError(
            f"UUV_REQUIRE_BROWSER=1 but {CHROMIUM} is missing (apt-get install chromium)"
        )
    pytest.skip(f"{CHROMIUM} not found (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import Browser, Page, Playwright, sync_playwright  # noqa: E402
from test_viewer_unit import SCENARIO_TOML  # noqa: E402

from uuv_mujoco.scenario import Scenario, load_scenario  # noqa: E402
from uuv_mujoco.viewer import ViewerApp, write_html_recording  # noqa: E402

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
def playwright() -> Iterator[Playwright]:
    with sync_playwright() as p:
        yield p


def launch(playwright: Playwright) -> Browser:
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)


@pytest.fixture(scope="module")
def browser(playwright: Playwright) -> Iterator[Browser]:
    b = launch(playwright)
    yield b
    b.close()


@pytest.fixture()
def other_browser(playwright: Playwright) -> Iterator[Browser]:
    """A second Chromium for extra pages: pages of one browser share its GPU process, and
    software WebGL there starves a second live page on a small machine."""
    b = launch(playwright)
    yield b
    b.close()


@pytest.fixture(scope="module")
def app(scenario: Scenario) -> Iterator[ViewerApp]:
    a = ViewerApp(scenario, port=free_port(), speed=10.0)
    yield a
    assert not a.runner.stats.errors, a.runner.stats.errors
    a.stop()


def open_page(browser: Browser, url: str) -> Page:
    # A small viewport: software WebGL (swiftshader) cost grows with the pixel count.
    ctx = browser.new_context(viewport={"width": 1100, "height": 700})
    ctx.add_init_script(COUNT_SCRIPT)
    page = ctx.new_page()
    page.goto(url)
    wait_scene_canvas(page)
    page.get_by_role("button", name="Step").wait_for(timeout=30_000)  # the GUI is there
    return page


# The 3D view is the largest canvas (uPlot charts draw on small ones).
_LARGEST_CANVAS = """() => {
  const cs = [...document.querySelectorAll('canvas')];
  let best = -1, area = 0;
  cs.forEach((c, i) => {
    const a = c.clientWidth * c.clientHeight;
    if (a > area) { area = a; best = i; }
  });
  return area > 10000 ? best : -1;
}"""


def wait_scene_canvas(page: Page) -> None:
    page.wait_for_function(f"({_LARGEST_CANVAS})() >= 0", timeout=30_000)


def screenshot_png(page: Page) -> bytes:
    # CDP directly: Playwright's screenshot waits for web fonts, which a file:// recording
    # (offline) may never get, and for stable frames, which software WebGL gives slowly.
    cdp = page.context.new_cdp_session(page)
    try:
        return base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
    finally:
        cdp.detach()


def scene_canvas_pixels(page: Page) -> np.ndarray:
    i = page.evaluate(_LARGEST_CANVAS)
    box = page.locator("canvas").nth(i).bounding_box()
    assert box is not None
    img = pixels(screenshot_png(page))
    x, y = int(box["x"]), int(box["y"])
    return img[y : y + int(box["height"]), x : x + int(box["width"])]


@pytest.fixture(scope="module")
def page(browser: Browser, app: ViewerApp) -> Iterator[Page]:
    p = open_page(browser, app.url)
    yield p
    p.context.close()


@pytest.fixture()
def fresh(app: ViewerApp) -> ViewerApp:
    """The shared app, paused at t = 0 (tests share one server and page to stay fast)."""
    app.runner.set_playing(False)
    app.runner.request_reset()
    assert wait_for(lambda: app.runner.snapshot.t == 0.0 and app.runner.snapshot.rows == 0)
    app.runner.set_speed(10.0)
    return app


def click(page: Page, name: str) -> None:
    # force: skip Playwright's "stable" check, which waits on animation frames that software
    # WebGL delivers slowly while the scene streams; the button is there (checked on load).
    page.get_by_role("button", name=name, exact=True).click(force=True)


def wait_for(cond, timeout: float = 15.0) -> bool:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False


def pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


# Tests with their own server come first: the shared live page, once open, keeps
# streaming until the module ends, and software WebGL shares the CPU.
def test_html_recording_plays_without_python(
    other_browser: Browser, scenario: Scenario, tmp_path: Path
) -> None:
    from uuv_mujoco.mission import run_mission

    res = run_mission(scenario)
    html = write_html_recording(res, scenario, tmp_path / "rec.html", speed=20.0, fps=10.0)
    ctx = other_browser.new_context(viewport={"width": 1000, "height": 700})
    try:
        page = ctx.new_page()
        page.goto(html.as_uri())
        wait_scene_canvas(page)
        time.sleep(2.0)
        img = scene_canvas_pixels(page)
        assert img.std() > 10.0
    finally:
        ctx.close()


def telemetry_t(page: Page) -> float:
    """The simulation time the page's telemetry shows."""
    text = page.locator("p", has_text="cross-track").first.inner_text()
    m = re.search(r"\bt\s+(-?[\d.]+)\s*s", text)
    assert m, text
    return float(m.group(1))


def test_replay_time_slider_moves_the_hull(
    other_browser: Browser, scenario: Scenario, tmp_path: Path
) -> None:
    from uuv_mujoco.mission import run_mission
    from uuv_mujoco.mission.run_dir import write_run

    run_dir = tmp_path / "run"
    write_run(run_dir, run_mission(scenario), plots=False)
    app = ViewerApp(None, port=free_port(), run_dir=run_dir)
    try:
        assert app.replay is not None
        page = open_page(other_browser, app.url)
        assert wait_for(lambda: telemetry_t(page) == 0.0)
        pose0 = app.replay.snapshot.pose
        time.sleep(1.0)  # let the scene render
        before = scene_canvas_pixels(page)
        # Click the middle of the slider's track, as a user would.
        track = page.locator(".mantine-Slider-root").first
        box = track.bounding_box()
        assert box is not None
        track.click(position={"x": box["width"] * 0.5, "y": box["height"] / 2}, force=True)
        half = app.replay.duration / 2
        assert wait_for(lambda: abs(app.replay.snapshot.t - half) < 10.0), "no seek"
        t = app.replay.snapshot.t
        assert abs(float(app.time_slider.value) - t) < 0.02
        assert np.linalg.norm(np.subtract(app.replay.snapshot.pose[:3], pose0[:3])) > 10.0
        # The page follows: its telemetry shows the new time, and the scene changed.
        assert wait_for(lambda: abs(telemetry_t(page) - t) < 0.01), telemetry_t(page)
        time.sleep(1.0)
        after = scene_canvas_pixels(page)
        changed = (np.abs(after - before).max(axis=2) > 40).sum()
        assert changed > 200, f"the scene did not change ({changed} pixels)"
        page.context.close()
    finally:
        app.stop()


def test_replay_of_an_ekf_run_shows_the_navigation_estimate(
    other_browser: Browser, tmp_path: Path
) -> None:
    from uuv_mujoco import paths
    from uuv_mujoco.cli import EXIT_BAD_INPUT, main
    from uuv_mujoco.viewer.navigation_nodes import NAV_LABEL

    run_dir = tmp_path / "ekf"
    toml = paths.scenarios_dir() / "paper_mission_ekf.toml"
    argv = ["run", str(toml), "--out", str(run_dir), "--force", "--quiet", "--no-plots"]
    assert main(argv) != EXIT_BAD_INPUT and (run_dir / "navigation.npz").is_file()
    app = ViewerApp(None, port=free_port(), run_dir=run_dir)
    try:
        nodes = app.nav_nodes
        assert app.replay is not None and nodes is not None
        app.replay.seek(60.0)
        app.follow_cb.value = True  # behind the hull: the ghost and the ellipsoid fill the view
        page = open_page(other_browser, app.url)
        assert wait_for(lambda: abs(telemetry_t(page) - 60.0) < 0.05), telemetry_t(page)
        box = page.get_by_role("checkbox", name=NAV_LABEL)
        box.wait_for(timeout=15_000)
        assert box.is_checked()
        page.get_by_text("navigation error").first.wait_for(timeout=15_000)  # the chart
        assert wait_for(lambda: nodes.ghost.visible and nodes.ellipsoid.visible)
        time.sleep(1.5)  # let the scene render
        shown = scene_canvas_pixels(page)
        assert shown.std() > 10.0, "the WebGL canvas is blank"
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "viewer_navigation.png").write_bytes(screenshot_png(page))
        box.click(force=True)  # hide the estimate, as a user would
        assert wait_for(lambda: app.nav_cb.value is False), "the checkbox did not reach the server"
        assert not (nodes.ghost.visible or nodes.ellipsoid.visible or nodes.beams.visible)
        time.sleep(1.5)
        hidden = scene_canvas_pixels(page)
        changed = (np.abs(shown - hidden).max(axis=2) > 30).sum()
        assert changed > 500, f"hiding the estimate changed {changed} pixels"
        box.click(force=True)
        assert wait_for(lambda: app.nav_cb.value is True and nodes.ghost.visible)
        page.context.close()
    finally:
        app.stop()


def test_a_perception_mission_shows_the_sonar_and_the_map(other_browser: Browser) -> None:
    from test_viewer_perception import DOC, SCENARIOS

    from uuv_mujoco.scenario.loader import scenario_from_dict
    from uuv_mujoco.viewer.perception_nodes import PERCEPTION_LABEL

    app = ViewerApp(scenario_from_dict(DOC, base_dir=SCENARIOS), port=free_port(), speed=20.0)
    try:
        nodes = app.perception_nodes
        assert nodes is not None
        # The scene-node names the page receives (the messages the websocket worker passes).
        names_script = COUNT_SCRIPT.replace(
            "window.__uuv.batches.push(now);",
            "window.__uuv.batches.push(now); d.messages.forEach((m) => m && m.name &&"
            " m.name.startsWith('/perception') && window.__uuv.names.add(m.name));",
        ).replace("hull: []}", "hull: [], names: new Set()}")
        ctx = other_browser.new_context(viewport={"width": 1100, "height": 700})
        ctx.add_init_script(names_script)
        page = ctx.new_page()
        page.goto(app.url)
        wait_scene_canvas(page)
        box = page.get_by_role("checkbox", name=PERCEPTION_LABEL)
        box.wait_for(timeout=30_000)
        assert box.is_checked()
        app.follow_cb.value = True  # behind the hull: the fan and the returns fill the view
        app.runner.set_playing(True)
        assert wait_for(lambda: app.runner.snapshot.status == "time_limit", timeout=60.0)
        assert wait_for(lambda: nodes.cells.visible and nodes.latest.visible)
        want = {"/perception/fan", "/perception/returns", "/perception/cells",
                "/perception/replan_latest", "/perception/replans/0"}  # fmt: skip
        got: set[str] = set()
        for _ in range(100):
            got = set(page.evaluate("[...window.__uuv.names]"))
            if want <= got:
                break
            time.sleep(0.1)
        assert want <= got, f"the page got {sorted(got)}"
        time.sleep(1.5)  # let the scene render
        shown = scene_canvas_pixels(page)
        box.click(force=True)  # hide the overlay, as a user would
        assert wait_for(lambda: app.perception_cb.value is False)
        time.sleep(1.5)
        changed = (np.abs(shown - scene_canvas_pixels(page)).max(axis=2) > 30).sum()
        assert changed > 300, f"hiding the sonar and the map changed {changed} pixels"
        ARTIFACTS.mkdir(exist_ok=True)
        box.click(force=True)
        assert wait_for(lambda: app.perception_cb.value is True and nodes.fan.visible)
        time.sleep(1.0)
        (ARTIFACTS / "viewer_perception.png").write_bytes(screenshot_png(page))
        ctx.close()
    finally:
        app.stop()


def test_page_loads_and_canvas_is_not_blank(page: Page, fresh: ViewerApp) -> None:
    time.sleep(1.0)  # let the scene render
    img = scene_canvas_pixels(page)
    assert img.std() > 10.0, "the WebGL canvas is blank"
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50


def test_play_advances_the_simulation(page: Page, fresh: ViewerApp) -> None:
    app = fresh
    app.runner.set_speed(2.0)  # slow enough that the mission cannot end during the test
    click(page, "Play")
    assert wait_for(lambda: app.runner.snapshot.t > 0.5), "Play did not start the sim"
    page.get_by_text("status running").wait_for(timeout=15_000)  # the page's telemetry follows
    click(page, "Pause")
    assert wait_for(lambda: not app.runner.playing)
    time.sleep(0.2)
    t = app.runner.snapshot.t
    time.sleep(0.3)
    assert app.runner.snapshot.t == t
    click(page, "Step")
    assert wait_for(lambda: app.runner.snapshot.t > t)
    assert not app.runner.playing


@pytest.mark.exclusive  # frame rates against fixed floors
def test_update_rate_and_screenshot(page: Page, fresh: ViewerApp) -> None:
    app = fresh
    click(page, "Play")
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
        "load_average_1min": os.getloadavg()[0],
    }
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "viewer_rate.json").write_text(json.dumps(rate, indent=2))
    (ARTIFACTS / "viewer.png").write_bytes(screenshot_png(page))
    print(rate)
    assert rate["sim_real_time_factor"] >= 9.0, rate
    assert rate["server_flushes_hz"] >= 30.0, rate
    assert rate["browser_hull_updates_hz"] >= 30.0, rate


def test_replan_changes_the_path(page: Page, fresh: ViewerApp) -> None:
    app = fresh
    before = app.runner.plan.waypoints.copy()
    seed = page.get_by_label("Seed")
    seed.fill("12")
    seed.press("Enter")
    assert wait_for(lambda: app.seed_in.value == 12), "the seed input did not reach the server"
    assert app.runner.plan.seed != 12  # editing the seed alone does not replan
    click(page, "Replan")
    assert wait_for(lambda: app.runner.plan.seed == 12), "Replan did not replan"
    after = app.runner.plan.waypoints
    assert after.shape != before.shape or not np.allclose(after, before)
    page.get_by_text("rrt seed 12").wait_for(timeout=15_000)


def test_clients_connect_and_disconnect_mid_run(
    other_browser: Browser, page: Page, fresh: ViewerApp
) -> None:
    app = fresh
    app.runner.set_speed(1.0)  # the mission must outlast a page load on a slow machine
    click(page, "Play")
    assert wait_for(lambda: app.runner.snapshot.t > 0.5)
    second = open_page(other_browser, app.url)  # joins mid-run and gets the live scene
    second.get_by_text("status running").wait_for(timeout=30_000)
    assert wait_for(lambda: len(app.server.get_clients()) == 2)
    second.context.close()  # and leaves mid-run
    t = app.runner.snapshot.t
    assert wait_for(lambda: app.runner.snapshot.t > t + 1.0), "the sim stalled"
    assert wait_for(lambda: len(app.server.get_clients()) == 1)
    t = app.runner.snapshot.t
    assert wait_for(lambda: app.runner.snapshot.t > t + 1.0)
    assert app.runner.alive and app.runner.playing
