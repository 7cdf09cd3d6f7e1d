"""The vehicle simulator: owns MjModel/MjData, applies the hydrodynamics, reads the state.

State is reported in the paper's frame (NED position, Euler angles, FRD body velocities)
through ``frames``. ``step`` holds the actuator commands for one control period and runs
the physics substeps; the hydrodynamic kernel runs at every integrator stage.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from .. import frames
from . import callbacks
from .kernels import make_kernel_5dof, make_kernel_5dof_paper_exact, make_kernel_6dof
from .model import ACTUATORS, HULL_BODY, VehicleConfig, build_vehicle


class SimulationDivergedError(RuntimeError):
    """The physics produced NaN/inf or MuJoCo raised a warning: the run cannot go on."""


class VehicleState(NamedTuple):
    """Vehicle state in the paper's frames: NED [m], radians, FRD body velocities."""

    t: float
    x: float
    y: float
    z: float
    phi: float
    theta: float
    psi: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float


_WATCHED_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)


class Simulator:
    """One vehicle in MuJoCo with the paper's hydrodynamics.

    ``control_dt`` must be a whole multiple of ``config.physics_dt``. ``spec`` may carry a
    composed scene (obstacles, seabed); by default the bundled ``scene.xml`` is used.
    """

    def __init__(
        self,
        config: VehicleConfig | None = None,
        control_dt: float = 0.01,
        current_ned: Sequence[float] = (0.0, 0.0, 0.0),
        spec: mujoco.MjSpec | None = None,
    ):
        self.config = config or VehicleConfig()
        if not (control_dt > 0 and self.config.physics_dt > 0):
            raise ValueError("control_dt and physics_dt must be > 0")
        ratio = control_dt / self.config.physics_dt
        self.n_substeps = round(ratio)
        if self.n_substeps < 1 or abs(ratio - self.n_substeps) > 1e-9 * ratio:
            raise ValueError(
                f"control_dt {control_dt} must be a whole multiple of physics_dt "
                f"{self.config.physics_dt}"
            )
        self.control_dt = control_dt
        self.current_ned = tuple(float(c) for c in current_ned)
        self.model, self.params = build_vehicle(self.config, spec)
        self.data = mujoco.MjData(self.model)
        self.dof = self.config.dof
        self.hull_id = self.model.body(HULL_BODY).id
        self.actuator_ids = [self.model.actuator(n).id for n in ACTUATORS]
        self.ctrl_range = self.model.actuator_ctrlrange[self.actuator_ids].copy()
        self._external = [0.0, 0.0, 0.0]
        self._qpos = memoryview(self.data.qpos)
        self._qvel = memoryview(self.data.qvel)
        self._ctrl = memoryview(self.data.ctrl)
        surge = self.actuator_ids[0]
        lo, hi = self.ctrl_range[0]
        ctrl = self._ctrl
        ranges = [tuple(map(float, self.ctrl_range[i])) for i in range(3)]
        (l1, h1), (l5, h5), (l6, h6) = ranges
        i1, i5, i6 = self.actuator_ids

        def ctrl_surge() -> float:
            return min(max(ctrl[surge], lo), hi)

        def ctrl_all() -> tuple[float, float, float]:
            return (
                min(max(ctrl[i1], l1), h1),
                min(max(ctrl[i5], l5), h5),
                min(max(ctrl[i6], l6), h6),
            )

        if self.config.dynamics == "paper-exact":
            if self.dof != 5:
                raise ValueError("the paper-exact dynamics exist for the 5-DOF set-up only")
            make, ctrl_surge = make_kernel_5dof_paper_exact, ctrl_all  # type: ignore[assignment]
        else:
            make = make_kernel_5dof if self.dof == 5 else make_kernel_6dof

        gravity = float(np.linalg.norm(self.model.opt.gravity))
        kernel = make(
            self.params,
            gravity,
            self._qpos,
            self._qvel,
            memoryview(self.data.qfrc_passive),
            ctrl_surge,
            self.current_ned,
            self._external,
        )
        key = callbacks.register(self.data, kernel)
        self._finalizer = weakref.finalize(self, callbacks.unregister, key)
        self._warnings = [self.data.warning[int(w)] for w in _WATCHED_WARNINGS]
        self._ids = tuple(self.actuator_ids)
        self.reset()

    # -- lifecycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Stop applying forces for this simulator (also done when it is collected)."""
        self._finalizer()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset(
        self,
        position_ned: Sequence[float] = (0.0, 0.0, 0.0),
        theta: float = 0.0,
        psi: float = 0.0,
        phi: float = 0.0,
        body_velocity: Sequence[float] | None = None,
    ) -> None:
        """Put the vehicle at a pose, at rest unless ``body_velocity`` (FRD, 6) is given."""
        mujoco.mj_resetData(self.model, self.data)
        x, y, z = (float(c) for c in position_ned)
        nu = np.zeros(6) if body_velocity is None else np.asarray(body_velocity, dtype=float)
        R = frames.rotation_ned_from_euler(phi, theta, psi)
        v_ned = R @ nu[:3]
        if self.dof == 5:
            if phi != 0.0:
                raise ValueError("the 5-DOF set-up has roll locked: phi must be 0")
            self.data.qpos[:] = (x, y, z, psi, theta)
            # Only q and r are free rotations here; p follows from r and theta.
            psid = nu[5] / math.cos(theta)
            self.data.qvel[:] = (*v_ned, psid, nu[4])
        else:
            self.data.qpos[:3] = frames.ned_to_mj(np.array([x, y, z]))
            self.data.qpos[3:7] = frames.quat_mj_from_rotation_ned(R)
            self.data.qvel[:3] = frames.ned_to_mj(v_ned)
            self.data.qvel[3:6] = frames.ned_to_mj(nu[3:])
        self.data.ctrl[:] = 0.0
        self._external[:] = (0.0, 0.0, 0.0)
        callbacks.forward(self.model, self.data)
        self._warning_counts = [w.number for w in self._warnings]

    # -- stepping ----------------------------------------------------------------------
    def set_external_force(self, force_body: Sequence[float]) -> None:
        """A constant extra force [X, Y, Z] in the body frame FRD (for tests and studies)."""
        self._external[:] = (float(f) for f in force_body)

    def step(self, tau1: float, tau5: float, tau6: float) -> None:
        """Hold (surge force, pitch torque, yaw torque) for one control period."""
        ctrl, (i1, i5, i6) = self._ctrl, self._ids
        ctrl[i1] = tau1
        ctrl[i5] = tau5
        ctrl[i6] = tau6
        callbacks.step(self.model, self.data, self.n_substeps)
        if not math.isfinite(self._qpos[0] + self._qpos[1] + self._qpos[2] + self._qvel[0]):
            self._diverged("non-finite state")
        for i, w in enumerate(self._warnings):
            if w.number != self._warning_counts[i]:
                self._diverged(f"MuJoCo warning {_WATCHED_WARNINGS[i].name}")

    def _diverged(self, why: str) -> None:
        raise SimulationDivergedError(
            f"simulation diverged at t = {self.data.time:.3f} s: {why} "
            f"(physics dt {self.config.physics_dt}, integrator {self.config.integrator})"
        )

    @property
    def time(self) -> float:
        return self.data.time

    # -- state -------------------------------------------------------------------------
    def state(self) -> VehicleState:
        """The current state in the paper's frames."""
        if self.dof == 5:
            x, y, z, psi, theta = self._qpos
            u, v, w, p, q, r = frames.body_velocity_5dof(tuple(self._qvel), theta, psi)
            return VehicleState(self.data.time, x, y, z, 0.0, theta, psi, u, v, w, p, q, r)
        qpos, qvel = self.data.qpos, self.data.qvel
        R = frames.rotation_ned_from_quat_mj(qpos[3:7])
        phi, theta, psi = frames.euler_from_rotation_ned(R)
        pos = frames.mj_to_ned(qpos[:3])
        nu1 = R.T @ frames.mj_to_ned(qvel[:3])
        w_b = frames.mj_to_ned(qvel[3:6])
        return VehicleState(self.data.time, *pos, phi, theta, psi, *nu1, *w_b)

    def contacts(self) -> list[tuple[int, int]]:
        """Geom id pairs in contact now."""
        con = self.data.contact
        return [(int(con.geom1[i]), int(con.geom2[i])) for i in range(self.data.ncon)]
