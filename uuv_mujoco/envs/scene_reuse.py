"""A new episode's open-water world on the last episode's compiled model (no compile).

``compose_spec`` builds an open-water scene (no obstacles) from the bundled scene and the
workspace alone: the seabed's position, the water surface plane's position and size, and the
free camera's ``stat`` differ from one workspace to the next, and MuJoCo's compiler derives
one thing more from them, the world body's bounding-volume root (it holds the seabed plane;
a model of that one plane, compiled in half a millisecond, gives it).
Every other MjModel array is the same for the same ``VehicleConfig`` and control period, so
writing those few fields into the compiled model gives the model a fresh compile would give,
bit for bit (tests/test_envs_scene_reuse.py compares every MjModel field against a compile),
in microseconds instead of tens of milliseconds.

The simulator is then put back where a new ``Simulator`` starts (still water, no external
force, ``reset()``), so the episode's own ``reset`` finds the same MjData as after a compile.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from .. import frames
from ..scenario import Scenario
from ..scenario.scene import SEABED, WATER_SURFACE
from ..vehicle.model import VehicleConfig
from .world import World


def _world_root(seabed: Any) -> np.ndarray:
    """The world body's bounding-volume root as the compiler makes it: from the seabed alone
    (the only colliding world geom), so a model of that one geom gives it (~0.5 ms; the
    compiler's rounding of it is its own, not worth re-deriving)."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom(int(seabed.type[0])), size=seabed.size.tolist(),
                            pos=seabed.pos.tolist(), quat=seabed.quat.tolist())  # fmt: skip
    return spec.compile().bvh_aabb[0].copy()


def _open_water(scenario: Scenario) -> bool:
    return not scenario.obstacles


def reuse_open_water(
    previous: World | None, scenario: Scenario, waypoints: np.ndarray, config: VehicleConfig
) -> World | None:
    """A ``World`` for ``scenario`` on ``previous``'s simulator, its model retargeted to the
    new workspace; None when that would not equal a fresh ``World`` (obstacles on either
    side, another vehicle configuration or control period: then compile)."""
    if previous is None or not (_open_water(previous.scenario) and _open_water(scenario)):
        return None
    sim = previous.sim
    if sim.config != config or sim.control_dt != scenario.timing.control_dt:
        return None
    if sim.dof != 5:  # 6-DOF models get mj_setConst after compiling: not checked here, compile
        return None
    model = sim.model
    seabed, surface = model.geom(SEABED), model.geom(WATER_SURFACE)
    if model.body_bvhnum[0] != 1 or not np.array_equal(seabed.quat, (1.0, 0.0, 0.0, 0.0)):
        return None  # the bounding-volume root below assumes the bundled scene's layout
    # compose_spec's arithmetic, value for value.
    ws = scenario.workspace
    lo, hi = ws.bounds_min, ws.bounds_max
    centre_ned = (lo + hi) / 2
    seabed.pos = frames.ned_to_mj(np.array([centre_ned[0], centre_ned[1], hi[2]]))
    half = (hi[:2] - lo[:2]) / 2 + 10.0
    surface.size = [half[0], half[1], 1.0]
    surface.pos = frames.ned_to_mj(np.array([centre_ned[0], centre_ned[1], 0.0]))
    model.stat.center = frames.ned_to_mj(centre_ned)
    model.stat.extent = float(np.linalg.norm(hi - lo) / 2)
    model.bvh_aabb[int(model.body_bvhadr[0])] = _world_root(seabed)
    # Where Simulator.__init__ leaves a new simulator: still water, then reset().
    sim.set_current((0.0, 0.0, 0.0))
    sim.set_external_force((0.0, 0.0, 0.0))
    sim.substep_contacts.clear()
    sim.reset()
    return World(scenario, waypoints, config, sim=sim)
