"""The live uPlot charts of the viewer: built once, fed decimated log columns at 10 Hz."""

from __future__ import annotations

import math

import numpy as np
import viser

from ..mission.log import INDEX

CHART_POINTS = 600  # decimate chart histories to about this many points
_DEG = 180.0 / math.pi
# key, title, series labels, and how to get each series from the log columns.
CHARTS = (
    ("psi", "yaw [deg]", ("psi", "psi_d")),
    ("theta", "pitch [deg]", ("theta", "theta_d")),
    ("tau5", "tau_q (tau5) [N m]", ("tau5",)),
    ("tau6", "tau_r (tau6) [N m]", ("tau6",)),
    ("depth", "depth [m]", ("z",)),
    ("cross_track", "cross-track [m] (+ starboard / below)", ("cross_track_h", "cross_track_v")),
)
_SCALE = {"psi": _DEG, "psi_d": _DEG, "theta": _DEG, "theta_d": _DEG}


class Charts:
    """One uPlot handle per chart in ``CHARTS``."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.handles = {key: _add_chart(gui, title, labels) for key, title, labels in CHARTS}

    def update(self, log: np.ndarray) -> None:
        stride = max(1, math.ceil(len(log) / CHART_POINTS))
        d = log[::stride]
        if (len(log) - 1) % stride:
            d = np.vstack([d, log[-1:]])
        t = d[:, INDEX["t"]]
        for key, _, labels in CHARTS:
            cols = (d[:, INDEX[c]] * _SCALE.get(c, 1.0) for c in labels)
            self.handles[key].data = (t, *cols)


def _add_chart(gui: viser.GuiApi, title: str, labels: tuple[str, ...]) -> viser.GuiUplotHandle:
    colours = ("#1f77b4", "#ff7f0e")
    series = [{"label": "t [s]"}] + [
        {"label": lab, "stroke": colours[i], "width": 1.5, "dash": [6, 4] if i else None}
        for i, lab in enumerate(labels)
    ]
    series = [{k: v for k, v in s.items() if v is not None} for s in series]
    data = tuple(np.zeros(1) for _ in range(len(labels) + 1))
    return gui.add_uplot(
        data, tuple(series), title=title, height=150,
        scales={"x": {"time": False, "auto": True}},
    )  # fmt: skip
