"""The perception overlay: the sonar fan's outline, the latest returns, the occupied map cells
and every replanned path (the newest highlighted), with a "sonar & map" checkbox.

Built only for a mission (or a run) with ``[perception]`` active. The render loop calls
``update`` inside its ``server.atomic()`` batch; the data is the snapshot's
``PerceptionView`` (copied on the simulation thread, so nothing here reads the flight), and a
node is re-sent only when its part of the view changed. The geometry is in
``perception_track`` (no viser there).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser

from .perception_track import ARC_POINTS, PerceptionView, fan_outline
from .runner import Snapshot

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .replay import SavedRun

FAN_RGB = (80, 230, 210)
RETURNS_RGB = (255, 70, 70)
CELLS_RGB = (255, 170, 40)
REPLAN_RGB = (150, 110, 220)  # earlier replans
LATEST_RGB = (255, 40, 255)  # the newest replan
RETURN_SIZE = 0.25  # m, a return's dot
PERCEPTION_LABEL = "sonar & map"
_FAN_SEGMENTS = 4 + 4 * (ARC_POINTS - 1)
_ONE = np.zeros((1, 3), np.float32)


def has_perception(scenario: Scenario, run: SavedRun | None) -> bool:
    """Does the replayed ``run`` (or else the live mission of ``scenario``) sense?"""
    if run is not None:
        return run.perception is not None
    return scenario.perception.active


class PerceptionNodes:
    def __init__(self, scene: viser.SceneApi):
        self.scene = scene
        self.show = True
        self._avail = {"fan": False, "returns": False, "cells": False, "latest": False}
        self._gen = -1
        self._pose: tuple[float, ...] | None = None
        self._view: PerceptionView | None = None
        self.fan = scene.add_line_segments(
            "/perception/fan", np.zeros((_FAN_SEGMENTS, 2, 3), np.float32), FAN_RGB,
            thickness=1.5, thickness_units="screen", visible=False,
        )  # fmt: skip
        self.returns = scene.add_point_cloud(
            "/perception/returns", _ONE, RETURNS_RGB, point_size=RETURN_SIZE,
            point_shape="circle", precision="float32", visible=False,
        )  # fmt: skip
        self.cells = scene.add_point_cloud(
            "/perception/cells", _ONE, CELLS_RGB, point_size=0.5, point_shape="square",
            precision="float32", point_shading="flat", visible=False,
        )  # fmt: skip
        self.latest = scene.add_line_segments(
            "/perception/replan_latest", np.zeros((1, 2, 3), np.float32), LATEST_RGB,
            thickness=4.0, thickness_units="screen", visible=False,
        )  # fmt: skip
        self.replans: list[viser.LineSegmentsHandle] = []  # one per replan, oldest first
        self.checkbox: viser.GuiCheckboxHandle | None = None

    def add_checkbox(self, gui: viser.GuiApi) -> viser.GuiCheckboxHandle:
        self.checkbox = gui.add_checkbox(PERCEPTION_LABEL, True)
        self.checkbox.on_update(lambda _: self.set_visible(bool(self.checkbox.value)))
        return self.checkbox

    def set_visible(self, show: bool) -> None:
        self.show = show
        self._apply()

    def _apply(self) -> None:
        for name in self._avail:
            handle = getattr(self, name)
            want = self.show and self._avail[name]
            if handle.visible != want:
                handle.visible = want
        for h in self.replans:
            if h.visible != self.show:
                h.visible = self.show

    def _clear_replans(self) -> None:
        for h in self.replans:
            h.remove()
        self.replans.clear()

    def update(self, snap: Snapshot) -> None:
        """Bring the nodes to the snapshot: only the parts that changed are sent."""
        view = snap.perception
        if snap.generation != self._gen:  # a reset or a new plan: a new flight
            self._gen, self._view, self._pose = snap.generation, None, None
            self._clear_replans()
            self._avail = dict.fromkeys(self._avail, False)
        if view is None:
            self._avail = dict.fromkeys(self._avail, False)
            self._apply()
            return
        old = self._view
        if view.fan is not None and snap.pose != self._pose:
            self._pose = snap.pose
            self.fan.points = fan_outline(snap.pose, view.fan)
            self._avail["fan"] = True
        if old is None or view.scans != old.scans or view.returns is not old.returns:
            self._set_cloud(self.returns, view.returns, "returns")
        if old is None or view.cells_version != old.cells_version or view.cells is not old.cells:
            self.cells.point_size = float(view.resolution)
            self._set_cloud(self.cells, view.cells, "cells")
        if old is None or len(view.paths) != len(self.replans):
            self._set_replans(view.paths)
        self._view = view
        self._apply()

    def _set_cloud(self, handle: viser.PointCloudHandle, points: np.ndarray, name: str) -> None:
        if len(points):
            handle.points = points
        self._avail[name] = len(points) > 0

    def _set_replans(self, paths: tuple[np.ndarray, ...]) -> None:
        if len(paths) < len(self.replans):  # a replay seek back in time
            for h in self.replans[len(paths) :]:
                h.remove()
            del self.replans[len(paths) :]
        for i in range(len(self.replans), len(paths)):
            self.replans.append(self.scene.add_line_segments(
                f"/perception/replans/{i}", _segments(paths[i]), REPLAN_RGB, thickness=1.5,
                thickness_units="screen", visible=self.show,
            ))  # fmt: skip
        if paths:
            self.latest.points = _segments(paths[-1])
        self._avail["latest"] = bool(paths)


def _segments(polyline: np.ndarray) -> np.ndarray:
    """A viewer polyline (k, 3) as (k - 1, 2, 3) segments (one degenerate for a point)."""
    p = np.asarray(polyline, dtype=np.float32).reshape(-1, 3)
    if len(p) < 2:
        p = np.repeat(p[:1], 2, axis=0) if len(p) else np.zeros((2, 3), np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)
