"""Build the vehicle's MuJoCo model from the one MJCF source, and read its coefficients.

``models/uuv/uuv.xml`` declares a free-floating hull (6-DOF) carrying the ``uuv.hydrodynamics``
engine plugin. The paper's 5-DOF set-up is derived from it with ``mujoco.MjSpec``: the free
joint is replaced by slides along north, east and down, then a yaw hinge about down and a
pitch hinge about starboard (roll locked).

Two hydrodynamics backends compute the same forces: ``"plugin"`` (the default; the MJCF's own
plugin, in C, per MjData, no global state) and ``"python"`` (the plain-float kernels of
``kernels.py`` run from a process-wide ``mjcb_passive``: the oracle the plugin is tested
against, and the home of the 5-DOF ``paper-exact`` option). The python backend removes the
plugin from the model so the forces are never applied twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from .. import frames, paths
from . import plugin
from .hydrodynamics import HydroParams

Dof = Literal[5, 6]
HULL_BODY = "hull"
HULL_VISUAL = "hull_visual"
ACTUATORS = ("surge_force", "pitch_torque", "yaw_torque")
NUMERICS = {
    "mass_total": "hydro_mass_total",
    "damping_linear": "hydro_damping_linear",
    "damping_quadratic": "hydro_damping_quadratic",
    "density": "hydro_density",
    "volume": "hydro_volume",
    "z_gravity": "hydro_z_gravity",
    "z_buoyancy": "hydro_z_buoyancy",
}
STABLE_BG = "hydro_stable_bg"
# uuv.xml sets no gravity (its buoyancy rho V |g| follows the scene's); the paper's runs are
# at the paper's g, which configure_spec sets.
PAPER_GRAVITY = 9.8
JOINTS_5DOF = ("north", "east", "down", "yaw", "pitch")


@dataclass(frozen=True)
class VehicleConfig:
    """How to build the vehicle model."""

    dof: Dof = 5
    physics_dt: float = 0.01
    integrator: Literal["RK4", "Euler", "implicitfast"] = "RK4"
    restoring: Literal["literal", "stable"] | None = None  # None: literal for 5-DOF, stable for 6
    overrides: tuple[tuple[str, tuple[float, ...]], ...] = ()  # numeric name -> data
    # "rigid-body": MuJoCo's roll-locked rigid body plus the Fossen terms (default);
    # "paper-exact": 5-DOF only, cancels the couplings Eq. 13 drops (see the model card).
    dynamics: Literal["rigid-body", "paper-exact"] = "rigid-body"
    # None: the plugin, except for paper-exact (python only).
    backend: Literal["plugin", "python"] | None = None

    def __post_init__(self) -> None:
        if self.backend == "plugin" and self.dynamics == "paper-exact":
            raise ValueError("the paper-exact dynamics run on the python backend only")

    @property
    def hydro_backend(self) -> str:
        if self.backend is not None:
            return self.backend
        return "python" if self.dynamics == "paper-exact" else "plugin"

    @property
    def restoring_mode(self) -> str:
        if self.restoring is not None:
            return self.restoring
        return "literal" if self.dof == 5 else "stable"


def load_spec(scene: bool = True, xml: Path | None = None) -> mujoco.MjSpec:
    plugin.load()  # the MJCF declares uuv.hydrodynamics
    path = xml or (paths.scene_xml() if scene else paths.uuv_xml())
    return mujoco.MjSpec.from_file(str(path))


def _plugin_instance(spec: mujoco.MjSpec) -> mujoco.MjsPlugin:
    for inst in spec.plugins:
        if inst.plugin_name == plugin.PLUGIN_NAME:
            return inst
    raise ValueError(f"the model does not declare the {plugin.PLUGIN_NAME} plugin")


def _configure_plugin(spec: mujoco.MjSpec, config: VehicleConfig) -> None:
    inst = _plugin_instance(spec)
    if config.hydro_backend == "plugin":
        inst.config = {**inst.config, "restoring": config.restoring_mode}
    else:
        spec.body(HULL_BODY).plugin.active = False
        spec.delete(inst)


def configure_spec(spec: mujoco.MjSpec, config: VehicleConfig) -> HydroParams:
    """Turn the MJCF's free hull into ``config``'s set-up, in place; return its coefficients."""
    integrators = {
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }
    spec.option.timestep = config.physics_dt
    spec.option.integrator = integrators[config.integrator]
    spec.option.gravity = [0.0, 0.0, -PAPER_GRAVITY]
    for name, data in config.overrides:
        numeric = spec.numeric(name)
        if numeric is None:
            raise KeyError(f"the model has no coefficient {name!r}")
        numeric.data = list(data)
    params = read_params_from_spec(spec, config)
    _configure_plugin(spec, config)
    hull = spec.body(HULL_BODY)
    added = params.added_mass
    iso = min(added[:3])
    if config.dof == 5:
        for joint in list(hull.joints):
            spec.delete(joint)
        for key in list(spec.keys):
            spec.delete(key)
        for name in ("north", "east", "down"):
            hull.add_joint(
                name=name,
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=frames.SLIDE_AXES_MJ[name],
                armature=iso,
            )
        hull.add_joint(name="yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=frames.YAW_AXIS_MJ)
        hull.add_joint(name="pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=frames.PITCH_AXIS_MJ)
    # Rotational added inertia behaves exactly as extra rigid inertia (same kinetic energy).
    hull.inertia = [i + a for i, a in zip(params.inertia, added[3:], strict=True)]
    return params


def read_params_from_spec(spec: mujoco.MjSpec, config: VehicleConfig) -> HydroParams:
    hull = spec.body(HULL_BODY)
    values = {key: list(spec.numeric(name).data) for key, name in NUMERICS.items()}
    params = HydroParams(
        mass=float(hull.mass),
        inertia=tuple(float(i) for i in hull.inertia),  # type: ignore[arg-type]
        mass_total=tuple(values["mass_total"]),  # type: ignore[arg-type]
        damping_linear=tuple(values["damping_linear"]),  # type: ignore[arg-type]
        damping_quadratic=tuple(values["damping_quadratic"]),  # type: ignore[arg-type]
        density=values["density"][0],
        volume=values["volume"][0],
        z_gravity=values["z_gravity"][0],
        z_buoyancy=values["z_buoyancy"][0],
        gravity=PAPER_GRAVITY,
    )
    if config.restoring_mode == "stable":
        params = params.with_stable_restoring(float(spec.numeric(STABLE_BG).data[0]))
    _check_params(params)
    return params


def _check_params(params: HydroParams) -> None:
    added = np.asarray(params.added_mass)
    if np.any(added < 0):
        raise ValueError(
            f"added mass must be >= 0 (total mass {params.mass_total} vs rigid {params.rigid})"
        )
    if min(params.damping_linear) < 0 or min(params.damping_quadratic) < 0:
        raise ValueError("damping coefficients must be >= 0")
    if params.density < 0:
        raise ValueError(f"hydro_density = {params.density} must be >= 0 (water, kg/m^3)")
    if params.volume < 0:
        raise ValueError(f"hydro_volume = {params.volume} must be >= 0 (displaced, m^3)")


def build_vehicle(config: VehicleConfig, spec: mujoco.MjSpec | None = None):
    """Compile the vehicle (optionally into a spec that already holds a scene).

    Returns (MjModel, HydroParams). For the free joint, the anisotropic armature is set per
    dof after compiling, since MJCF armature is one number per joint.
    """
    spec = spec if spec is not None else load_spec()
    params = configure_spec(spec, config)
    model = spec.compile()
    if config.dof == 6:
        # MJCF armature is one number per joint; the free joint's translation needs iso only.
        dof0 = model.jnt_dofadr[model.joint("root").id]
        model.dof_armature[dof0 : dof0 + 3] = min(params.added_mass[:3])
        model.dof_armature[dof0 + 3 : dof0 + 6] = 0.0
        # MuJoCo 4 caches inertia-derived constants at compile time: recompute them.
        mujoco.mj_setConst(model, mujoco.MjData(model))
    return model, params


def hull_bounding_radius(model: mujoco.MjModel) -> float:
    """Radius about the hull body's origin of the sphere that holds the drawn hull.

    It encloses the hull at any attitude, so it is the radius of the guaranteed clearance.
    MuJoCo stores mesh vertices re-centred on the mesh, so the geom's pose puts them back.
    """
    g = model.geom(HULL_VISUAL)
    mesh = int(model.geom_dataid[g.id])
    adr, n = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, g.quat)
    body = model.mesh_vert[adr : adr + n] @ R.reshape(3, 3).T + g.pos
    return float(np.linalg.norm(body, axis=1).max())
