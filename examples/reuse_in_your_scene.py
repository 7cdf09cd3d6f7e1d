"""Reuse the UUV in your own MuJoCo scene: its hydrodynamics come along in the MJCF.

    python examples/reuse_in_your_scene.py

A harbour of your own (a floor and a dock) gets the hull from models/uuv/uuv.xml attached
with MjSpec, then plain ``mujoco.mj_step`` moves it: the ``uuv.hydrodynamics`` engine plugin
in uuv.xml applies buoyancy, added mass and drag at every integrator stage. Nothing of
uuv-mujoco runs here but the plugin (``import mujoco`` loads it once uuv-mujoco is installed)
and the path of the model file. Exits 1 if a check fails.
"""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np

from uuv_mujoco.paths import uuv_xml

HARBOUR = """
<mujoco model="my harbour">
  <!-- MuJoCo's default gravity (9.81): the vehicle's buoyancy rho V |g| follows it. -->
  <option timestep="0.01" integrator="RK4"/>
  <worldbody>
    <light pos="0 0 10" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="50 50 0.1" pos="0 0 -20" rgba="0.7 0.65 0.5 1"/>
    <body name="dock" pos="40 0 -6">
      <geom name="dock_deck" type="box" size="2 6 0.5" pos="0 0 4" rgba="0.5 0.4 0.3 1"/>
      <geom name="dock_pile" type="cylinder" size="0.3 5" rgba="0.4 0.3 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
"""
PREFIX = "auv1-"  # attach renames the vehicle's elements; the plugin follows the prefix


def build() -> tuple[mujoco.MjModel, mujoco.MjData]:
    scene = mujoco.MjSpec.from_string(HARBOUR)
    vehicle = mujoco.MjSpec.from_file(str(uuv_xml()))
    frame = scene.worldbody.add_frame(pos=[0.0, 0.0, -5.0])  # 5 m deep, heading north
    frame.attach_body(vehicle.body("hull"), PREFIX, "")
    model = scene.compile()
    return model, mujoco.MjData(model)


def body_surge_speed(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    hull = model.body(f"{PREFIX}hull")
    R = data.xmat[hull.id].reshape(3, 3)  # after mj_forward, consistent with qpos
    return float(R[:, 0] @ data.qvel[:3])


def roll_pitch(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    R = data.xmat[model.body(f"{PREFIX}hull").id].reshape(3, 3)
    return math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0])))


def main() -> int:
    model, data = build()
    ok = True
    # At rest with zero thrust: neutral, level, stays put.
    z0 = float(data.qpos[2])
    while data.time < 60.0:
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    dz = abs(float(data.qpos[2]) - z0)
    roll, pitch = roll_pitch(model, data)
    rest_ok = dz < 1e-3 and abs(roll) < 1e-6 and abs(pitch) < 1e-6
    print(f"at rest 60 s: |dz| = {dz:.2e} m, roll {roll:.1e} rad, pitch {pitch:.1e} rad"
          f" -> {'ok' if rest_ok else 'FAIL'}")  # fmt: skip
    ok &= rest_ok
    # 100 N of surge: the speed settles where the drag 70 u + 100 u^2 equals the thrust.
    mujoco.mj_resetData(model, data)
    data.ctrl[model.actuator(f"{PREFIX}surge_force").id] = 100.0
    while data.time < 30.0:
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    u = body_surge_speed(model, data)
    u_star = (-70.0 + math.sqrt(70.0**2 + 4 * 100.0 * 100.0)) / 200.0
    rel = abs(u - u_star) / u_star
    surge_ok = rel < 0.005
    print(f"surge 100 N: u = {u:.5f} m/s, drag-limited {u_star:.5f} m/s, off by {rel:.1e}"
          f" -> {'ok' if surge_ok else 'FAIL'}")  # fmt: skip
    ok &= surge_ok
    contacts = [model.geom(int(c.geom2)).name for c in data.contact[: data.ncon]]
    print(f"x after 30 s: {data.qpos[0]:.2f} m (the dock is at 38-42 m); contacts: {contacts}")
    assert np.all(np.isfinite(data.qpos))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
