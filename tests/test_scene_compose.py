"""Scene composition: bundled scenarios compile and step cleanly; export loads in plain MuJoCo;
MuJoCo's collisions with the concave tunnel wall agree with fcl on the exact mesh."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from uuv_mujoco import frames, paths
from uuv_mujoco.scenario import load_scenario, scenario_from_dict
from uuv_mujoco.scenario.obstacles import planning_world
from uuv_mujoco.scenario.scene import (
    OBSTACLE_PREFIX,
    compose_spec,
    export_scene,
    geom_obstacle_ids,
    obstacle_contacts,
    obstacle_index,
)
from uuv_mujoco.vehicle.simulator import Simulator

BUNDLED = sorted(paths.scenarios_dir().glob("*.toml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_composed_scene_compiles_and_steps(path: Path) -> None:
    s = load_scenario(path)
    spec = compose_spec(s)
    with Simulator(s.vehicle_config(), s.timing.control_dt, s.current_ned, spec=spec) as sim:
        sim.reset(position_ned=s.initial_position())
        for _ in range(round(1.0 / s.timing.control_dt)):
            sim.step(0.0, 0.0, 0.0)
        assert all(w.number == 0 for w in sim.data.warning)
        assert sim.contacts() == []
        m = sim.model
        ids = geom_obstacle_ids(m)
        # Every obstacle has at least one colliding geom, and names map back to indices.
        colliding = {int(ids[g]) for g in range(m.ngeom) if ids[g] >= 0 and m.geom_contype[g]}
        assert colliding == set(range(len(s.obstacles)))
        seabed = m.geom("seabed")
        assert seabed.pos[2] == pytest.approx(-s.workspace.seabed_depth)
        surf = m.geom("water_surface")
        assert surf.contype[0] == 0 and surf.conaffinity[0] == 0


def test_primitive_poses_and_sizes() -> None:
    data = {
        "workspace": {"x": [0.0, 50.0], "y": [-20.0, 20.0], "depth": [0.0, 20.0]},
        "route": {"start": [0.0, 0.0, 2.0], "goal": [45.0, 0.0, 2.0]},
        "obstacles": [
            {"type": "box", "name": "b", "position": [10.0, 3.0, 8.0], "size": [2.0, 4.0, 6.0],
             "orientation_deg": [0.0, 0.0, 90.0]},
            {"type": "cylinder", "position": [20.0, -5.0, 9.0], "radius": 1.5, "length": 4.0},
            {"type": "capsule", "position": [30.0, 5.0, 10.0], "radius": 1.0, "length": 3.0,
             "orientation_deg": [0.0, 90.0, 0.0]},
            {"type": "sphere", "position": [40.0, -8.0, 11.0], "radius": 2.5},
        ],
    }  # fmt: skip
    s = scenario_from_dict(data)
    model = compose_spec(s).compile()
    box = model.geom(f"{OBSTACLE_PREFIX}0/b")
    np.testing.assert_allclose(box.size, [1, 2, 3])  # half-extents
    np.testing.assert_allclose(box.pos, frames.ned_to_mj(np.array([10.0, 3.0, 8.0])))
    cyl = model.geom(f"{OBSTACLE_PREFIX}1/cylinder1")
    np.testing.assert_allclose(cyl.size[:2], [1.5, 2.0])  # radius, half-length
    # Vertical in NED (local z down) is vertical in MuJoCo.
    R = frames.matrix_from_quat(model.geom_quat[cyl.id])
    assert abs(R[2, 2]) == pytest.approx(1.0)
    cap = model.geom(f"{OBSTACLE_PREFIX}2/capsule2")
    R = frames.matrix_from_quat(model.geom_quat[cap.id])
    # Pitched 90 deg: the capsule's axis is horizontal, along north.
    assert abs(R[0, 2]) == pytest.approx(1.0, abs=1e-9)
    assert obstacle_index(f"{OBSTACLE_PREFIX}3/sphere3") == 3
    assert obstacle_index("hull_collision") is None and obstacle_index(None) is None


def test_contact_maps_to_obstacle() -> None:
    data = {
        "workspace": {"x": [0.0, 50.0], "y": [-20.0, 20.0], "depth": [0.0, 20.0]},
        "route": {"start": [0.0, 0.0, 5.0], "goal": [45.0, 0.0, 5.0]},
        "obstacles": [
            {"type": "sphere", "position": [30.0, 10.0, 5.0], "radius": 2.0},
            {"type": "sphere", "name": "target", "position": [20.0, 0.0, 5.0], "radius": 2.0},
        ],
    }
    s = scenario_from_dict(data)
    with Simulator(s.vehicle_config(), 0.01, spec=compose_spec(s)) as sim:
        sim.reset(position_ned=(17.5, 0.0, 5.0))  # the nose is inside sphere 1
        sim.step(0.0, 0.0, 0.0)
        ids = geom_obstacle_ids(sim.model)
        assert obstacle_contacts(sim.model, sim.data, ids) == [1]


def test_export_loads_in_plain_mujoco(tmp_path: Path) -> None:
    s = load_scenario(paths.scenarios_dir() / "arch_tunnel.toml")
    xml = export_scene(s, tmp_path / "out")
    assert xml == tmp_path / "out" / "scene.xml"
    stls = list((tmp_path / "out" / "assets").glob("*.stl"))
    assert len(stls) >= 3 and all(p.stat().st_size > 0 for p in stls)
    code = (
        "import sys, mujoco\n"
        f"m = mujoco.MjModel.from_xml_path({str(xml)!r})\n"
        "d = mujoco.MjData(m)\n"
        "mujoco.mj_step(m, d, 100)\n"
        "assert not any(w.number for w in d.warning)\n"
        # Only the plugin's loader (the mujoco.plugins entry point) comes from this package.
        "assert m.nplugin == 1 and 'uuv_mujoco.scenario' not in sys.modules\n"
        "print(m.nq, m.ngeom)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    nq, ngeom = map(int, out.stdout.split())
    assert nq == 5 and ngeom == compose_spec(s).compile().ngeom


# ---- MuJoCo (convex parts) against fcl (exact mesh) on the tunnel wall ------------------------
PROBE_R = 0.8
MARGIN = 0.35  # > coacd's approximation error at convex_threshold 0.02 (~0.2 m on the bore)


def test_tunnel_wall_mujoco_agrees_with_fcl() -> None:
    s = load_scenario(paths.scenarios_dir() / "arch_tunnel.toml")
    wall = s.obstacles[0]
    spec = compose_spec(s)
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[PROBE_R, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    parts = [g for g in range(model.ngeom) if geom_obstacle_ids(model)[g] == 0
             and model.geom_contype[g]]  # fmt: skip
    pid = model.geom("probe").id
    world = planning_world(s.obstacles)
    axis = wall.position + np.array([0.0, 10.0, 0.0])  # tunnel axis point (NED)
    rng = np.random.default_rng(0)
    # Probes in a box around the tunnel: its bore, the wall around it, and open water.
    pts = axis + rng.uniform([-8, -9, -7], [8, 9, 7], size=(700, 3))
    # Plus probes along the bore itself, the case a convex hull would get wrong.
    t = rng.uniform(0, 2 * np.pi, 150)
    r = rng.uniform(0, 4.5 - PROBE_R - MARGIN, 150)
    bore = axis + np.c_[rng.uniform(-5, 5, 150), r * np.cos(t), r * np.sin(t)]
    pts = np.vstack([pts, bore])
    d_fcl = world.distances(pts) - PROBE_R  # < 0: the probe sphere overlaps the wall
    keep = np.abs(d_fcl) > MARGIN
    counts = {"free": 0, "hit": 0, "in_bore": 0}
    fromto = np.zeros(6)
    for p, d in zip(pts[keep], d_fcl[keep], strict=True):
        data.mocap_pos[0] = frames.ned_to_mj(p)
        mujoco.mj_kinematics(model, data)
        d_mj = min(mujoco.mj_geomDistance(model, data, pid, g, 10.0, fromto) for g in parts)
        assert (d_mj < 0) == (d < 0), f"probe at {p}: MuJoCo {d_mj:.3f}, fcl {d:.3f}"
        counts["hit" if d < 0 else "free"] += 1
        if d > 0 and abs(p[0] - axis[0]) < 4 and np.hypot(*(p - axis)[1:]) < 4.5:
            counts["in_bore"] += 1
    assert counts["free"] > 100 and counts["hit"] > 100 and counts["in_bore"] > 50, counts
