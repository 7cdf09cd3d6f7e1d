"""run.mcap and the ROS 2 bag, read back with other libraries than the writers: the ``mcap``
reader (the file is written by the Foxglove SDK's Rust writer) and rosbags' reader, with a
small protobuf wire decoder of our own for Foxglove's messages.

One short EKF mission (a planned route of about 30 s, with sensors and the estimate) is run
once through ``uuv-sim run`` and shared by the tests here.
"""

from __future__ import annotations

import csv
import errno
import json
import math
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
pytest.importorskip("mcap")
pytest.importorskip("rosbags")

from mcap.reader import make_reader

from uuv_mujoco.cli import main
from uuv_mujoco.paths import default_scenario

EKF = default_scenario("paper_mission_ekf")
STEP_TOPICS = ("/vehicle/pose", "/vehicle/state", "/guidance", "/current", "/navigation/estimate")
SCHEMAS = {  # topic -> (schema name, schema encoding, message encoding)
    "/tf": ("foxglove.FrameTransform", "protobuf", "protobuf"),
    "/scene": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/plan/path": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/plan/tree": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/flown_path": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/vehicle/pose": ("foxglove.PoseInFrame", "protobuf", "protobuf"),
    "/vehicle/state": ("uuv_mujoco.VehicleState", "jsonschema", "json"),
    "/guidance": ("uuv_mujoco.Guidance", "jsonschema", "json"),
    "/current": ("uuv_mujoco.Current", "jsonschema", "json"),
    "/events": ("foxglove.Log", "protobuf", "protobuf"),
    "/navigation/estimate": ("uuv_mujoco.NavigationEstimate", "jsonschema", "json"),
    "/sensors/imu": ("uuv_mujoco.sensors.imu", "jsonschema", "json"),
    "/sensors/dvl": ("uuv_mujoco.sensors.dvl", "jsonschema", "json"),
    "/sensors/depth": ("uuv_mujoco.sensors.depth", "jsonschema", "json"),
    "/sensors/heading": ("uuv_mujoco.sensors.heading", "jsonschema", "json"),
}


def short_scenario(directory: Path) -> Path:
    """The EKF paper mission with a goal before the reef (a planned route, ~3000 steps)."""
    text = EKF.read_text().replace("goal = [110.0, -40.0, 12.0]", "goal = [24.0, 6.0, 5.0]")
    rock = EKF.parent.parent / "obstacles" / "rock.stl"
    path = directory / "short_ekf.toml"
    path.write_text(text.replace('file = "../obstacles/rock.stl"', f'file = "{rock}"'))
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("export")
    out = base / "run"
    argv = ["run", str(short_scenario(base)), "--out", str(out), "--quiet", "--no-plots"]
    assert main(argv) == 0
    return out


def _csv(run_dir: Path) -> tuple[list[str], list[list[float]]]:
    with (run_dir / "trajectory.csv").open() as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def _messages(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(
            log_time_order=True
        ):
            out.setdefault(channel.topic, []).append(message)
    return out


# ---- a protobuf wire decoder (no protobuf library): {field number: [values]} -------------
def _varint(b: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        byte = b[i]
        value |= (byte & 0x7F) << shift
        i += 1
        if byte < 0x80:
            return value, i
        shift += 7


def _fields(b: bytes) -> dict[int, list]:
    out: dict[int, list] = {}
    i = 0
    while i < len(b):
        key, i = _varint(b, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(b, i)
        elif wire == 1:
            value, i = struct.unpack_from("<d", b, i)[0], i + 8
        elif wire == 2:
            n, i = _varint(b, i)
            value, i = b[i : i + n], i + n
        elif wire == 5:
            value, i = struct.unpack_from("<f", b, i)[0], i + 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(number, []).append(value)
    return out


def _pose(msg: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(position xyz, quaternion wxyz) of a foxglove.PoseInFrame (proto3 drops zeros)."""
    pose = _fields(_fields(msg)[3][0])
    pos, quat = _fields(pose.get(1, [b""])[0]), _fields(pose.get(2, [b""])[0])
    p = np.array([pos.get(k, [0.0])[0] for k in (1, 2, 3)])
    return p, np.array([quat.get(k, [0.0])[0] for k in (4, 1, 2, 3)])


def _expected_enu(row: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The ENU/FLU pose of a NED state, worked out here independently of frames.py:
    ENU = (east, north, up) and the attitude q_z(pi/2 - psi) q_y(-theta) q_x(phi)."""
    p = np.array([row["y"], row["x"], -row["z"]])

    def q(axis: int, a: float) -> np.ndarray:
        out = np.zeros(4)
        out[0], out[1 + axis] = math.cos(a / 2), math.sin(a / 2)
        return out

    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
        return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])

    quat = mul(mul(q(2, math.pi / 2 - row["psi"]), q(1, -row["theta"])), q(0, row["phi"]))
    return p, quat * np.sign(quat[0])


# ---- run.mcap -------------------------------------------------------------------------------
def test_run_mcap_has_every_topic_with_its_schema_and_valid_crcs(run_dir: Path) -> None:
    with (run_dir / "run.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        found = {}
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            found[ch.topic] = (sc.name, sc.encoding, ch.message_encoding)
            assert sc.data, ch.topic  # the schema itself travels with the file
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert found == SCHEMAS
    assert meta["uuv_mujoco"]["vehicle_rate_hz"] == "10.0"
    assert "ENU" in meta["uuv_mujoco"]["world_frame"]
    # Reading every message validates each chunk's CRC too.
    assert sum(len(v) for v in _messages(run_dir / "run.mcap").values()) == sum(
        summary.statistics.channel_message_counts.values()
    )


def test_counts_follow_the_control_steps_at_the_documented_rate(run_dir: Path) -> None:
    from uuv_mujoco.export.cli import DEFAULT_MCAP_RATE
    from uuv_mujoco.export.mcap_writer import DEFAULT_RATE_HZ

    assert DEFAULT_MCAP_RATE == DEFAULT_RATE_HZ == 10.0  # the CLI's copy (no SDK import there)
    _, rows = _csv(run_dir)
    n = len(rows)
    stride = 10  # 10 Hz of a 100 Hz control loop; the last row is always written
    expected_rows = list(range(0, n, stride)) + ([n - 1] if (n - 1) % stride else [])
    msgs = _messages(run_dir / "run.mcap")
    for topic in STEP_TOPICS:
        assert len(msgs[topic]) == len(expected_rows), topic
    times = [m.log_time for m in msgs["/vehicle/state"]]
    assert times == [round(rows[i][0] * 1e9) for i in expected_rows]  # simulation time, ns
    # /tf: the hull and the estimate at each written step, and the fixed world -> ned.
    assert len(msgs["/tf"]) == 2 * len(expected_rows) + 1
    with np.load(run_dir / "sensors.npz") as z:
        for name in ("imu", "dvl", "depth", "heading"):
            assert len(msgs[f"/sensors/{name}"]) == len(z[f"{name}_t"]) > 0, name
    for topic in ("/scene", "/plan/path", "/plan/tree"):
        assert len(msgs[topic]) == 1
    assert len(msgs["/flown_path"]) == math.ceil((rows[-1][0] - rows[0][0]) / 2.0)


def test_last_vehicle_state_is_the_last_csv_row_to_the_float(run_dir: Path) -> None:
    header, rows = _csv(run_dir)
    msgs = _messages(run_dir / "run.mcap")
    last = json.loads(msgs["/vehicle/state"][-1].data)
    assert list(last) == header
    assert [last[k] for k in header] == rows[-1]  # exact equality, every column
    first = json.loads(msgs["/vehicle/state"][0].data)
    assert [first[k] for k in header] == rows[0]
    # The pose of the last step in ENU/FLU, decoded from its protobuf bytes.
    p, q = _pose(msgs["/vehicle/pose"][-1].data)
    p_ref, q_ref = _expected_enu(dict(zip(header, rows[-1], strict=True)))
    assert np.allclose(p, p_ref, atol=1e-12) and np.allclose(q, q_ref, atol=1e-12)


def test_events_end_with_the_verdict(run_dir: Path) -> None:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    events = json.loads((run_dir / "events.json").read_text())
    logs = [_fields(m.data) for m in _messages(run_dir / "run.mcap")["/events"]]
    assert len(logs) == len(events) + 1
    verdict = logs[-1]
    assert verdict[4][0] == b"verdict"
    assert verdict[3][0].decode().startswith("SUCCESS" if metrics["success"] else "FAILED")
    assert sum(b"reached" in log[3][0] for log in logs) == len(metrics["waypoints_reached"])


def test_navigation_estimate_and_guidance_are_consistent(run_dir: Path) -> None:
    msgs = _messages(run_dir / "run.mcap")
    with np.load(run_dir / "navigation.npz") as z:
        est_last = z["position_ned"][-1]
    last = json.loads(msgs["/navigation/estimate"][-1].data)
    assert [last["x"], last["y"], last["z"]] == est_last.tolist()
    assert isinstance(last["dvl_lock"], bool)
    g = json.loads(msgs["/guidance"][-1].data)
    state = json.loads(msgs["/vehicle/state"][-1].data)
    assert g["psi_d"] == state["psi_d"] and g["waypoint"] == int(state["waypoint"])


# ---- the ROS 2 bag ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bag_dir(run_dir: Path) -> Path:
    out = run_dir.parent / "bag"
    assert main(["export-bag", str(run_dir), "--out", str(out), "--quiet"]) == 0
    return out


def test_the_bag_opens_in_rosbags_with_standard_types(bag_dir: Path, run_dir: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    header, rows = _csv(run_dir)
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        odom = [c for c in reader.connections if c.topic == "/odometry"]
        *_, (conn, _, raw) = reader.messages(connections=odom)
        last = reader.deserialize(raw, conn.msgtype)
    assert types == {
        "/odometry": "nav_msgs/msg/Odometry",
        "/navigation/odometry": "nav_msgs/msg/Odometry",
        "/vehicle/pose": "geometry_msgs/msg/PoseStamped",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/plan/path": "nav_msgs/msg/Path",
        "/flown_path": "nav_msgs/msg/Path",
        "/scene/markers": "visualization_msgs/msg/MarkerArray",
        "/plan/tree": "visualization_msgs/msg/MarkerArray",
        "/imu": "sensor_msgs/msg/Imu",
        "/dvl": "geometry_msgs/msg/TwistWithCovarianceStamped",
    }
    assert counts["/odometry"] == counts["/tf"] == len(rows)  # every control step by default
    with np.load(run_dir / "sensors.npz") as z:
        assert counts["/imu"] == len(z["imu_t"])
        assert counts["/dvl"] == int(z["dvl_lock"].sum())
    # The last Odometry is the true final state in ENU (map) / FLU (base_link).
    row = dict(zip(header, rows[-1], strict=True))
    p_ref, q_ref = _expected_enu(row)
    pose = last.pose.pose
    p = np.array([pose.position.x, pose.position.y, pose.position.z])
    o = pose.orientation
    q = np.array([o.w, o.x, o.y, o.z]) * np.sign(o.w)
    assert last.header.frame_id == "map" and last.child_frame_id == "base_link"
    assert np.allclose(p, p_ref, atol=1e-12) and np.allclose(q, q_ref, atol=1e-12)
    tw = last.twist.twist
    assert np.allclose([tw.linear.x, tw.linear.y, tw.linear.z], [row["u"], -row["v"], -row["w"]])
    assert np.allclose([tw.angular.x, tw.angular.y, tw.angular.z], [row["p"], -row["q"], -row["r"]])
    stamp = last.header.stamp
    assert stamp.sec * 10**9 + stamp.nanosec == round(row["t"] * 1e9)


def test_bag_rate_option_and_refusals(run_dir: Path, tmp_path: Path, capsys) -> None:
    from rosbags.highlevel import AnyReader

    out = tmp_path / "bag10"
    assert main(["export-bag", str(run_dir), "--out", str(out), "--rate", "10", "--quiet"]) == 0
    n = len(_csv(run_dir)[1])
    with AnyReader([out]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/odometry"] == len(range(0, n, 10)) + (1 if (n - 1) % 10 else 0)
    # An existing bag is refused without --force and replaced with it; a folder that holds
    # anything else is never deleted.
    assert main(["export-bag", str(run_dir), "--out", str(out), "--quiet"]) == 2
    assert main(["export-bag", str(run_dir), "--out", str(out), "--quiet", "--force"]) == 0
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    assert main(["export-bag", str(run_dir), "--out", str(tmp_path / "mine"), "--force"]) == 2
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"
    assert main(["export-bag", str(tmp_path / "nope"), "--out", str(tmp_path / "b2")]) == 2
    with pytest.raises(SystemExit) as bad_rate:  # argparse's own exit, one line
        main(["export-bag", str(run_dir), "--out", str(tmp_path / "b3"), "--rate", "-1"])
    assert bad_rate.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(e.startswith("uuv-sim") for e in err)
    assert "Traceback" not in "".join(err)


# ---- uuv-sim run: --no-mcap, a failed write, no SDK --------------------------------------------
def _run(tmp_path: Path, *extra: str) -> tuple[int, Path]:
    out = tmp_path / "run"
    sc = short_scenario(tmp_path)
    sc.write_text(sc.read_text().replace("time_limit = 400.0", "time_limit = 5.0"))
    code = main(["run", str(sc), "--out", str(out), "--no-plots", "--force", *extra])
    return code, out


def test_run_mcap_is_reproducible_and_no_mcap_writes_none(tmp_path: Path) -> None:
    code, out = _run(tmp_path, "--quiet")
    assert code == 1 and (out / "run.mcap").is_file()  # a 5 s time limit fails the verdict
    before, mcap = (out / "trajectory.csv").read_bytes(), (out / "run.mcap").read_bytes()
    assert _run(tmp_path, "--quiet")[0] == 1
    assert (out / "run.mcap").read_bytes() == mcap  # a run's MCAP is the same byte for byte
    code, out = _run(tmp_path, "--quiet", "--no-mcap")  # --force replaces the run, run.mcap too
    assert code == 1 and not (out / "run.mcap").exists()
    assert (out / "trajectory.csv").read_bytes() == before  # the MCAP never touches the flight


def test_a_failed_mcap_write_is_one_line_exit_2_and_the_run_is_kept(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    from uuv_mujoco.export import mcap_writer

    def read_only(path: Path, data: bytes) -> None:
        raise OSError(errno.EROFS, "Read-only file system", str(path))

    monkeypatch.setattr(mcap_writer, "write_atomic", read_only)
    code, out = _run(tmp_path)
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "run.mcap" in err[0] and "Read-only file system" in err[0]
    for name in ("trajectory.csv", "trajectory.npz", "metrics.json", "navigation.npz"):
        assert (out / name).is_file(), name
    assert not (out / "run.mcap").exists()


def test_without_the_sdk_run_mcap_is_skipped_with_a_note(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    monkeypatch.setitem(sys.modules, "foxglove", None)  # import foxglove now fails
    code, out = _run(tmp_path)
    assert code == 1 and not (out / "run.mcap").exists()
    notes = [line for line in capsys.readouterr().err.splitlines() if "run.mcap" in line]
    assert len(notes) == 1 and notes[0].startswith("uuv-sim: note:") and "export" in notes[0]


def test_an_older_run_without_run_mcap_exports_and_replays(run_dir: Path, tmp_path: Path) -> None:
    import shutil

    from uuv_mujoco.export import RunData, mcap_bytes
    from uuv_mujoco.viewer.replay import load_run

    old = tmp_path / "old"
    shutil.copytree(run_dir, old)
    (old / "run.mcap").unlink()
    (old / "trajectory.npz").unlink()  # only the CSV: the oldest runs
    assert len(load_run(old).log) == len(_csv(run_dir)[1])
    data = RunData.from_run_dir(old)
    assert mcap_bytes(data)[:8] == b"\x89MCAP0\r\n"
    assert main(["export-bag", str(old), "--out", str(tmp_path / "bag"), "--quiet"]) == 0


def test_the_shipped_layout_is_generated_and_reads_topics_the_file_has(run_dir: Path) -> None:
    from uuv_mujoco.export import json_topics
    from uuv_mujoco.export.layout import LAYOUT_TOPICS, layout_json

    shipped = Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json"
    assert shipped.read_text() == layout_json()  # regenerate: python -m uuv_mujoco.export.layout
    with (run_dir / "run.mcap").open("rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert set(LAYOUT_TOPICS) <= topics
    fields = {"/vehicle/state": json_topics.STATE, "/guidance": json_topics.GUIDANCE}
    text = shipped.read_text()
    plotted = [v.split('"')[0] for v in text.split('"value": "')[1:]]
    assert plotted  # depth, heading, cross-track
    for path in plotted:
        topic, _, field = path.partition(".")
        assert field in fields[topic]["properties"], path
