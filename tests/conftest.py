"""Suite-wide settings.

- Hypothesis draws new cases on every run here; under CI (CI set) it draws the same cases
  every time, so a landing is never decided by the luck of one draw.
- The suite runs on 2 pytest-xdist workers (pyproject's addopts). A test that reads the wall
  clock against a tight bound (a deadline, a frame rate, a real-time factor) or starts a Ray
  cluster is ``exclusive``: it runs while the other worker waits, as in a serial run. The
  rest take a shared lock, so they never overlap an exclusive one. Tests that share a cache
  (MJWarp's kernels) or a heavy process (chromium) share an ``xdist_group``.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

EXCLUSIVE_MODULES = {
    "test_campaign_ray",  # a local Ray with 2 CPUs
    "test_campaign",  # a sweep killed part-way by the clock
    "test_perception_mission",  # replans under a wall-clock budget
    "test_perception_replanning",  # deadlines checked to a few ms
    "test_perception_governor",
    "test_viewer_unit",  # a paced real-time factor
    "test_export_live",  # a live server and its client
}
GROUPS = {
    "test_vehicle_warp": "warp",  # one MJWarp kernel cache
    "test_vehicle_warp_flights": "warp",
    "test_viewer_browser": "browser",  # one chromium at a time
    "test_viewer_navigation": "browser",
    "test_viewer_perception": "browser",
    "test_remus_everywhere": "browser",
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        module = Path(str(item.fspath)).stem
        if module in EXCLUSIVE_MODULES:
            item.add_marker(pytest.mark.exclusive)
        if module in GROUPS:
            item.add_marker(pytest.mark.xdist_group(GROUPS[module]))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run is None:  # one process: nothing to share
        yield
        return
    exclusive = item.get_closest_marker("exclusive") is not None
    path = Path(tempfile.gettempdir()) / f"uuv-mujoco-tests-{run}.lock"
    with path.open("a") as lock:  # set-up, call and teardown all inside the lock
        fcntl.flock(lock, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
