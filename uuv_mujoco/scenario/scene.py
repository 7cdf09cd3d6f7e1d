"""MjSpec composition: the bundled vehicle scene + a scenario's seabed, surface and obstacles.

Obstacles become static geoms in the worldbody named ``obstacle/<index>/<name>`` (mesh parts
``.../part<k>``, the visual copy ``.../visual``), so a MuJoCo contact maps back to the
scenario's obstacle list by name (``obstacle_index``) or by geom id (``geom_obstacle_ids``).
Concave meshes collide through their coacd convex parts (group 3); the original mesh is drawn
as a visual-only geom (group 2). NED -> MuJoCo conversions go through ``frames`` only.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import mujoco
import numpy as np
import trimesh
from numpy.typing import NDArray

from .. import frames
from ..vehicle.model import VehicleConfig, configure_spec, load_spec
from ..vehicle.remus_simulator import INTEGRATORS, load_remus_spec
from . import convex
from .obstacles import Obstacle
from .settings import Scenario

OBSTACLE_PREFIX = "obstacle/"
WATER_SURFACE = "water_surface"
SEABED = "seabed"
OBSTACLE_RGBA = (0.45, 0.42, 0.38, 1.0)
PART_RGBA = (0.8, 0.3, 0.3, 0.4)
_NAME_RE = re.compile(r"^obstacle/(\d+)/")
_G = mujoco.mjtGeom


def obstacle_geom_name(ob: Obstacle, suffix: str | None = None) -> str:
    base = f"{OBSTACLE_PREFIX}{ob.index}/{ob.name}"
    return f"{base}/{suffix}" if suffix else base


def obstacle_index(geom_name: str | None) -> int | None:
    """The scenario obstacle index of a composed geom's name, or None for other geoms."""
    m = _NAME_RE.match(geom_name or "")
    return int(m.group(1)) if m else None


def geom_obstacle_ids(model: mujoco.MjModel) -> NDArray[np.int64]:
    """geom id -> obstacle index (-1 for the vehicle, seabed, surface): for contact lookup."""
    out = np.full(model.ngeom, -1, dtype=np.int64)
    for g in range(model.ngeom):
        i = obstacle_index(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g))
        if i is not None:
            out[g] = i
    return out


def obstacle_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, ids: NDArray[np.int64]
) -> list[int]:
    """Obstacle indices touched by any active contact in ``data`` (sorted, unique)."""
    hit = {
        int(ids[g]) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2) if ids[g] >= 0
    }
    return sorted(hit)


def compose_spec(
    scenario: Scenario, mesh_dir: Path | None = None, spec: mujoco.MjSpec | None = None
) -> mujoco.MjSpec:
    """The vehicle scene with the scenario's world. The vehicle itself is left unconfigured
    (``Simulator``/``build_vehicle`` apply ``configure_spec``).

    mesh_dir: write obstacle meshes there as STL files and reference them by file name (for
    export); by default they are given inline as vertices and faces.
    """
    spec = spec if spec is not None else load_spec()
    ws = scenario.workspace
    lo, hi = ws.bounds_min, ws.bounds_max
    centre_ned = (lo + hi) / 2
    spec.geom(SEABED).pos = frames.ned_to_mj(np.array([centre_ned[0], centre_ned[1], hi[2]]))
    half = (hi[:2] - lo[:2]) / 2 + 10.0
    spec.worldbody.add_geom(
        name=WATER_SURFACE,
        type=_G.mjGEOM_PLANE,
        size=[half[0], half[1], 1.0],
        pos=frames.ned_to_mj(np.array([centre_ned[0], centre_ned[1], 0.0])),
        rgba=[0.3, 0.6, 0.9, 0.15],
        contype=0,
        conaffinity=0,
        group=1,
    )
    # The free camera frames the whole workspace.
    spec.stat.center = frames.ned_to_mj(centre_ned)
    spec.stat.extent = float(np.linalg.norm(hi - lo) / 2)
    for ob in scenario.obstacles:
        _add_obstacle(spec, ob, mesh_dir)
    return spec


def _add_obstacle(spec: mujoco.MjSpec, ob: Obstacle, mesh_dir: Path | None) -> None:
    if ob.kind == "mesh":
        _add_mesh_obstacle(spec, ob, mesh_dir)
        return
    kind = {"sphere": _G.mjGEOM_SPHERE, "box": _G.mjGEOM_BOX, "cylinder": _G.mjGEOM_CYLINDER,
            "capsule": _G.mjGEOM_CAPSULE}[ob.kind]  # fmt: skip
    if ob.kind == "sphere":
        size = [ob.radius, 0.0, 0.0]
    elif ob.kind == "box":
        size = list(np.asarray(ob.size) / 2)  # MuJoCo box size is half-extents
    else:
        size = [ob.radius, ob.length / 2, 0.0]  # type: ignore[operator]  # [radius, half-length]
    spec.worldbody.add_geom(
        name=obstacle_geom_name(ob),
        type=kind,
        size=size,
        pos=frames.ned_to_mj(ob.position),
        quat=frames.quat_mj_from_rotation_ned(ob.rotation),
        rgba=OBSTACLE_RGBA,
    )


def _add_mesh_obstacle(spec: mujoco.MjSpec, ob: Obstacle, mesh_dir: Path | None) -> None:
    assert ob.vertices is not None and ob.faces is not None
    parts = convex.convex_parts(ob)
    # Vertices are already in NED world coordinates; the geoms sit at the world origin.
    pieces = [(f"part{k}", v, f, True) for k, (v, f) in enumerate(parts)]
    pieces.append(("visual", np.asarray(ob.vertices), np.asarray(ob.faces), False))
    for suffix, V, F, collides in pieces:
        mesh_name = f"obstacle{ob.index}_{suffix}"
        V_mj = frames.ned_to_mj(V)  # a proper rotation: face winding is kept
        mesh = spec.add_mesh(name=mesh_name)
        if not collides:
            # The original may be open or thin; shell inertia never fails on volume.
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        if mesh_dir is None:
            mesh.uservert = V_mj.ravel().tolist()
            mesh.userface = np.asarray(F, dtype=np.int64).ravel().tolist()
        else:
            mesh_dir.mkdir(parents=True, exist_ok=True)
            fname = f"{mesh_name}.stl"
            trimesh.Trimesh(V_mj, F, process=False).export(str(mesh_dir / fname))
            mesh.file = fname
        geom = spec.worldbody.add_geom(
            name=obstacle_geom_name(ob, suffix), type=_G.mjGEOM_MESH, meshname=mesh_name
        )
        if collides:
            geom.group, geom.rgba = 3, PART_RGBA
        else:
            geom.group, geom.rgba = 2, OBSTACLE_RGBA
            geom.contype = geom.conaffinity = 0


def compile_scene(scenario: Scenario) -> tuple[mujoco.MjModel, mujoco.MjSpec]:
    """Compose, configure the vehicle as the scenario says, and compile (for tests/tools)."""
    spec = compose_spec(scenario)
    configure_spec(spec, scenario.vehicle_config())
    return spec.compile(), spec


def export_scene(scenario: Scenario, out_dir: str | Path, dof: int = 5) -> Path:
    """Write ``out_dir/scene.xml`` and its meshes (``out_dir/assets/``); returns the XML path.

    The file loads and steps in plain MuJoCo (no uuv_mujoco). It carries the vehicle's set-up
    (joints, timestep, integrator) but not the hydrodynamic forces, which this package applies.
    """
    out = Path(out_dir)
    assets = out / "assets"
    assets.mkdir(parents=True, exist_ok=True)
    remus = scenario.vehicle.model == "remus100"
    spec = load_remus_spec() if remus else load_spec()
    for m in spec.meshes:  # the bundled hull (and any other file mesh) travel along
        if m.file:
            src = Path(spec.modelfiledir) / spec.meshdir / m.file
            shutil.copyfile(src, assets / Path(m.file).name)
            m.file = Path(m.file).name
    spec = compose_spec(scenario, mesh_dir=assets, spec=spec)
    config = scenario.vehicle_config()
    if remus:  # its MJCF is the vehicle as flown (free, with the uuv.fossen plugin)
        spec.option.timestep = config.physics_dt
        spec.option.integrator = INTEGRATORS[config.integrator]
    else:
        config = VehicleConfig(
            dof, config.physics_dt, config.integrator, config.restoring, config.overrides
        )
        configure_spec(spec, config)
    # Resolve every mesh file from out_dir/assets, the layout the written XML will have.
    spec.modelfiledir = str(out.resolve()) + "/"
    spec.meshdir = "assets"
    spec.compile()  # to_xml needs a compiled spec; also proves it loads
    xml = out / "scene.xml"
    tmp = xml.with_suffix(".xml.tmp")
    tmp.write_text(spec.to_xml())
    tmp.replace(xml)
    return xml
