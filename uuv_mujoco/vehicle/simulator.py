"""The vehicle simulator: owns MjModel/MjData, applies the hydrodynamics, reads the state.

State is reported in the paper's frame (NED position, Euler angles, FRD body velocities)
through ``frames``. ``step`` holds the actuator commands for one control period and runs
the physics substeps; the hydrodynamic kernel runs at every integrator stage.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Self

import mujoco
import numpy as np

from .. import frames
from .backends import PluginHydro, PythonHydro
from .model import ACTUATORS, HULL_BODY, VehicleConfig, build_vehicle

# A generalized velocity beyond 1e4 (m/s or rad/s) is no physics this vehicle can do.
MAX_SPEED = 1e4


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


class SteppedVehicle:
    """What the mission vehicles share: the control period's substeps, the divergence checks
    and their message, contacts, the context manager. A subclass sets ``config``, ``model``,
    ``data``, ``_warning_numbers``, ``_warning_counts`` and ``_warning_total``."""

    label = ""  # the vehicle, in a divergence message ("" for the paper's UUV)

    def _set_control_dt(self, control_dt: float) -> None:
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

    def close(self) -> None:
        """Nothing to release by default."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_warnings(self) -> None:
        """A MuJoCo warning was counted during the last step: diverged if it is a watched one."""
        counts = [int(self._warning_numbers[int(w)]) for w in _WATCHED_WARNINGS]
        for w, now, before in zip(_WATCHED_WARNINGS, counts, self._warning_counts, strict=True):
            if now != before:
                self._diverged(f"MuJoCo warning {w.name}")
        self._warning_total = sum(self._warning_numbers)  # only unwatched ones changed

    def _diverged(self, why: str) -> None:
        raise SimulationDivergedError(self.divergence_message(why))

    def divergence_message(self, why: str) -> str:
        """What a divergence found now says (the batched paths report it in the same words)."""
        return (
            f"simulation diverged at t = {self.data.time:.3f} s: {why} "
            f"({self.label}physics dt {self.config.physics_dt}, integrator "
            f"{self.config.integrator})"
        )

    @property
    def time(self) -> float:
        return self.data.time

    def contacts(self) -> list[tuple[int, int]]:
        """Geom id pairs in contact now."""
        con = self.data.contact
        return [(int(con.geom1[i]), int(con.geom2[i])) for i in range(self.data.ncon)]


class Simulator(SteppedVehicle):
    """One vehicle in MuJoCo with the paper's hydrodynamics.

    ``control_dt`` must be a whole multiple of ``config.physics_dt``. ``spec`` may carry a
    composed scene (obstacles, seabed); by default the bundled ``scene.xml`` is used.
    """

    def __init__(
        self,
        config: VehicleConfig | None = None,
        control_dt: float = 0.01,
        current_ned: Sequence[float] | None = (0.0, 0.0, 0.0),
        spec: mujoco.MjSpec | None = None,
    ):
        self.config = config or VehicleConfig()
        self._set_control_dt(control_dt)
        self.current_ned = tuple(
            float(c) for c in (current_ned if current_ned is not None else (0.0, 0.0, 0.0))
        )
        self.model, self.params = build_vehicle(self.config, spec)
        self.data = mujoco.MjData(self.model)
        self.dof = self.config.dof
        self.hull_id = self.model.body(HULL_BODY).id
        self.actuator_ids = [self.model.actuator(n).id for n in ACTUATORS]
        self.ctrl_range = self.model.actuator_ctrlrange[self.actuator_ids].copy()
        self.substep_contacts: list[tuple[float, int, int]] = []
        self._qpos = memoryview(self.data.qpos)
        self._qvel = memoryview(self.data.qvel)
        self._ctrl = memoryview(self.data.ctrl)
        if self.config.hydro_backend == "plugin":
            self.hydro: PluginHydro | PythonHydro = PluginHydro(self.model, self.data, self.hull_id)
        else:
            ranges = [tuple(map(float, self.ctrl_range[i])) for i in range(3)]
            self.hydro = PythonHydro(
                self.model,
                self.data,
                self.params,
                self.config.dynamics,
                self.dof,
                self.actuator_ids,
                ranges,  # type: ignore[arg-type]
            )
        self.hydro.set_current(self.current_ned)
        self._warning_numbers = memoryview(self.data.warning.number)
        self._ids = tuple(self.actuator_ids)
        self.reset()

    # -- lifecycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Stop applying forces for this simulator (also done when it is collected)."""
        self.hydro.close()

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
        self.hydro.after_reset()
        self.hydro.set_external((0.0, 0.0, 0.0))
        self.hydro.forward()
        self._warning_counts = [int(self._warning_numbers[int(w)]) for w in _WATCHED_WARNINGS]
        self._warning_total = sum(self._warning_numbers)

    # -- stepping ----------------------------------------------------------------------
    def set_external_force(self, force_body: Sequence[float]) -> None:
        """A constant extra force [X, Y, Z] in the body frame FRD (for tests and studies)."""
        self.hydro.set_external(force_body)

    def set_current(self, current_ned: Sequence[float]) -> None:
        """The water velocity (NED, m/s) the hull moves through from now on."""
        self.current_ned = (float(current_ned[0]), float(current_ned[1]), float(current_ned[2]))
        self.hydro.set_current(self.current_ned)

    def forward(self) -> None:
        """``mj_forward`` with the hydrodynamics: fills qacc, sensors, contacts for now."""
        self.hydro.forward()

    def step(self, tau1: float, tau5: float, tau6: float) -> None:
        """Hold (surge force, pitch torque, yaw torque) for one control period.

        Contacts are looked at after every physics substep: ``substep_contacts`` lists
        (time, geom1, geom2) of each contact seen during this call.
        """
        ctrl, (i1, i5, i6) = self._ctrl, self._ids
        ctrl[i1] = tau1
        ctrl[i5] = tau5
        ctrl[i6] = tau6
        data, seen, advance = self.data, self.substep_contacts, self.hydro.step
        if seen:
            seen.clear()
        for _ in range(self.n_substeps):
            t = data.time
            advance(1)
            if data.ncon:  # the contacts of the state this substep started from
                con = data.contact
                seen.extend((t, int(con.geom1[i]), int(con.geom2[i])) for i in range(data.ncon))
        qpos, qvel = self._qpos, self._qvel
        # Builtins over memoryviews: a NaN or inf makes the sum non-finite.
        if not math.isfinite(qpos[0] + qpos[1] + qpos[2] + sum(qvel)):
            self._diverged("non-finite state")
        if not (min(qvel) > -MAX_SPEED and max(qvel) < MAX_SPEED):
            self._diverged(f"a velocity beyond {MAX_SPEED:g}")
        if sum(self._warning_numbers) != self._warning_total:
            self._check_warnings()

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
