"""The live Foxglove server: a plain ``websockets`` client speaks Foxglove's WebSocket
protocol to it (subprotocol foxglove.sdk.v1, formerly foxglove.websocket.v1), sees the
channels advertised and gets /vehicle/pose messages while the mission flies; then
``uuv-sim view --foxglove`` end to end.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove")
websockets_sync = pytest.importorskip("websockets.sync.client")

from uuv_mujoco.errors import UserInputError  # noqa: E402
from uuv_mujoco.scenario import load_scenario  # noqa: E402

# Foxglove's WebSocket protocol: the SDK (0.30) names it foxglove.sdk.v1, the older servers
# foxglove.websocket.v1; the Foxglove app offers both, and so does this client.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
SCENARIO = """
name = "live_test"
seed = 3
[workspace]
x = [0.0, 60.0]
y = [-20.0, 20.0]
depth = [0.0, 20.0]
[route]
start = [2.0, 0.0, 5.0]
goal = [50.0, 6.0, 8.0]
[[obstacles]]
type = "sphere"
position = [25.0, 2.0, 6.0]
radius = 4.0
[planner]
algorithm = "rrt"
max_iterations = 1500
[timing]
time_limit = 120.0
"""
STEP_TOPICS = {"/tf", "/vehicle/pose", "/vehicle/state", "/guidance", "/current"}
STATIC_TOPICS = {"/scene", "/plan/path", "/plan/tree", "/flown_path", "/events"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("live") / "live_test.toml"
    p.write_text(SCENARIO)
    return p


def _receive_poses(port: int, want: int = 3, timeout: float = 30.0) -> tuple[dict, list]:
    """Connect, subscribe to every channel, return (topic -> channel, /vehicle/pose payloads)."""
    deadline = time.monotonic() + timeout
    with websockets_sync.connect(
        f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10, close_timeout=1
    ) as ws:
        assert ws.subprotocol in SUBPROTOCOLS
        channels: dict[str, dict] = {}
        subs: dict[int, str] = {}
        poses: list[bytes] = []
        while time.monotonic() < deadline and len(poses) < want:
            msg = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(msg, str):
                op = json.loads(msg)
                if op["op"] == "advertise":
                    new = []
                    for ch in op["channels"]:
                        channels[ch["topic"]] = ch
                        sid = len(subs) + 1
                        subs[sid] = ch["topic"]
                        new.append({"id": sid, "channelId": ch["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif msg[0] == 0x01:  # message data: opcode, u32 subscription, u64 time, payload
                sid, _log_time = struct.unpack_from("<IQ", msg, 1)
                if subs.get(sid) == "/vehicle/pose":
                    poses.append(bytes(msg[13:]))
        return channels, poses


def test_live_server_advertises_the_channels_and_streams_poses(scenario_file: Path) -> None:
    from uuv_mujoco.export.live import FoxgloveLive
    from uuv_mujoco.viewer.runner import SimRunner

    runner = SimRunner(load_scenario(scenario_file), speed=20.0, playing=True)
    runner.start()
    port = free_port()
    try:
        with FoxgloveLive(runner, lambda: runner.scenario, port=port) as live:
            assert live.url == f"ws://127.0.0.1:{port}"
            channels, poses = _receive_poses(port)
            # A busy port is a one-line user error, not a traceback from the SDK.
            with pytest.raises(UserInputError, match="busy"):
                FoxgloveLive(runner, runner.scenario, port=port)
    finally:
        runner.stop()
    assert set(channels) >= STEP_TOPICS | STATIC_TOPICS
    pose = channels["/vehicle/pose"]
    assert pose["schemaName"] == "foxglove.PoseInFrame" and pose["encoding"] == "protobuf"
    assert channels["/vehicle/state"]["encoding"] == "json"
    assert len(poses) >= 3
    assert b"world" in poses[-1]  # PoseInFrame.frame_id
    assert live.published > 0


def test_view_foxglove_end_to_end(scenario_file: Path) -> None:
    """``uuv-sim view SCENARIO --foxglove`` next to the viser page; Ctrl-C stops both."""
    fox, web = free_port(), free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "uuv_mujoco.cli",
        "view",
        str(scenario_file),
        "--port",
        str(web),
        "--foxglove",
        "--foxglove-port",
        str(fox),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            lines.append(line)
            if "Foxglove" in line:
                break
        assert any(f"ws://127.0.0.1:{fox}" in x for x in lines), lines
        assert any(f"http://127.0.0.1:{web}" in x for x in lines), lines
        channels, poses = _receive_poses(fox, want=1)
        assert "/vehicle/pose" in channels and poses
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, proc.stderr.read()  # type: ignore[union-attr]


def test_view_foxglove_on_a_busy_port_is_one_line_exit_2(scenario_file: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "uuv_mujoco.cli",
                "view",
                str(scenario_file),
                "--foxglove-only",
                "--foxglove-port",
                str(busy),
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "busy" in err[0] and "--foxglove-port" in err[0]
