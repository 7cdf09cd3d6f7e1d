"""The Foxglove layout shipped as docs/foxglove_layout.json, built with the SDK's layout types
(so its keys are the ones the app reads): a 3D view following the hull, plots of depth,
heading and cross-track, and the event log.

Regenerate it with ``python -m uuv_mujoco.export.layout docs/foxglove_layout.json``; a test
checks that the shipped file is what this module builds.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

# The topics the layout reads (a test checks each is in run.mcap).
LAYOUT_TOPICS = ("/tf", "/scene", "/plan/path", "/plan/tree", "/flown_path", "/vehicle/pose",
                 "/vehicle/state", "/guidance", "/events")  # fmt: skip


def layout_json() -> str:
    import foxglove.layouts as fl

    def plot(title: str, *series: tuple[str, str]) -> fl.PlotPanel:
        paths = [
            fl.PlotSeries(value=value, label=label, timestamp_method="receiveTime")
            for value, label in series
        ]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=paths, show_legend=True))

    scene = fl.BaseRendererSceneUpdateTopicSettings(visible=True)
    three_d = fl.ThreeDeePanel(
        title="Mission (ENU world, hull FLU)",
        config=fl.ThreeDeeConfig(
            follow_tf="hull",
            follow_mode="follow-position",
            camera_state=fl.ThreeDeeCameraState(distance=60.0, phi=55.0, theta_offset=-60.0),
            topics={
                "/scene": scene,
                "/plan/path": scene,
                "/plan/tree": fl.BaseRendererSceneUpdateTopicSettings(visible=False),
                "/flown_path": scene,
                "/vehicle/pose": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow"),
            },
        ),
    )
    plots = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(content=plot("Depth [m]", ("/vehicle/state.z", "depth"))),
            fl.SplitItem(
                content=plot(
                    "Heading [rad]",
                    ("/vehicle/state.psi", "psi"),
                    ("/vehicle/state.psi_d", "psi_d"),
                )
            ),
            fl.SplitItem(
                content=plot(
                    "Cross-track [m]",
                    ("/guidance.cross_track_h", "horizontal"),
                    ("/guidance.cross_track_v", "vertical"),
                )
            ),
        ],
    )
    log = fl.LogPanel(title="Events", config=fl.LogConfig(topic_to_render="/events"))
    layout = fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=3, content=three_d),
                fl.SplitItem(
                    proportion=2,
                    content=fl.SplitContainer(
                        direction="column",
                        items=[
                            fl.SplitItem(proportion=3, content=plots),
                            fl.SplitItem(proportion=1, content=log),
                        ],
                    ),
                ),
            ],
        )
    )
    return json.dumps(json.loads(layout.to_json()), indent=2) + "\n"


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/foxglove_layout.json")
    out.write_text(layout_json())
    print(f"wrote {out}")
