"""The REMUS 100 as a mission's vehicle: ``Simulator``'s interface on fins and a propeller.

``step(tau1, tau5, tau6)`` takes what the surge loop and the attitude controllers produce (a
surge force, pitch and yaw moments, body FRD) and hands it to ``control.allocation``: at the
hull's surge speed through the water the moments become rudder and stern-plane commands and
the force a shaft speed, clipped at the fin and rpm limits. Those are the MuJoCo actuators'
``ctrl``; MuJoCo's filter (the servo lag), the ``uuv.servo`` rate limit and the ``uuv.fossen``
plugin's fin and propeller forces do the rest. The allocation's coefficients are the model's
own numerics (``fossen_fin_<name>``, ``fossen_propeller``, ``fossen_rho``) and actuator ranges.

The REMUS is free in 6 DOF (a free joint); the state is the body origin CO in NED with ZYX
Euler angles and FRD body velocities, as ``Simulator.state`` gives it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from control.allocation import Allocation, FinAllocator, FinSpec, PropellerSpec

from .. import frames
from .model import HULL_BODY, VehicleConfig, hull_bounding_radius
from .remus100 import ACTUATORS, load_remus100, remus100_xml
from .simulator import _WATCHED_WARNINGS, MAX_SPEED, SteppedVehicle, VehicleState

__all__ = ["RemusSimulator", "allocator_from_model", "hull_radius", "load_remus_spec"]

PREFIX = "fossen_"
#: The REMUS's surge-loop gains (N s/m, N/m): m11 = 31.9 kg, drag ~ 6.1 u^2 N, shaft lag
#: 1 s; the loop (31.9 s + 12)(s + 1) + kp + ki / s is well damped (zeta ~ 0.5) with these.
SURGE_GAINS = {"kp": 40.0, "ki": 10.0}
INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


def load_remus_spec() -> mujoco.MjSpec:
    """The REMUS scene as an MjSpec (a scenario's world is composed into it)."""
    load_remus100(scene=False)  # registers the plugins
    return mujoco.MjSpec.from_file(str(remus100_xml(scene=True)))


@functools.cache
def hull_radius() -> float:
    """The REMUS hull's bounding radius about its body origin [m] (``hull_bounding_radius``)."""
    return hull_bounding_radius(load_remus100(scene=False))


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    return np.asarray(model.numeric(PREFIX + name).data, dtype=float)


def allocator_from_model(model: mujoco.MjModel) -> FinAllocator:
    """The fin and propeller allocation from the compiled model's coefficients and ranges."""
    rho = float(_numeric(model, "rho")[0])
    fins = []
    for name in ACTUATORS[:2]:
        d = _numeric(model, f"fin_{name}")
        lo, hi = model.actuator_actrange[model.actuator(name).id]
        stall = float(d[12]) if d[12] > 0 else math.inf
        position = (float(d[3]), float(d[4]), float(d[5]))
        lift_axis = (float(d[6]), float(d[7]), float(d[8]))
        fins.append(
            FinSpec(name, float(d[0]), float(d[1]), position, lift_axis, min(-lo, hi), stall)
        )
    p = _numeric(model, "propeller")
    lo, hi = model.actuator_actrange[model.actuator(ACTUATORS[2]).id]
    prop = PropellerSpec(
        diameter=float(p[0]), kt_0=float(p[1]), kt_at_j_max=float(p[2]), j_max=float(p[5]),
        wake_fraction=float(p[6]), thrust_deduction=float(p[7]), max_rpm=float(min(-lo, hi)),
    )  # fmt: skip
    return FinAllocator(rho, tuple(fins), prop)


class RemusSimulator(SteppedVehicle):
    """The REMUS 100 in a composed scene, stepped with (tau1, tau5, tau6) through the fins."""

    dof = 6
    label = "REMUS 100, "

    def __init__(
        self,
        config: VehicleConfig | None = None,
        control_dt: float = 0.01,
        current_ned: Sequence[float] | None = (0.0, 0.0, 0.0),
        spec: mujoco.MjSpec | None = None,
    ):
        self.config = config or VehicleConfig(dof=6)
        self._set_control_dt(control_dt)
        spec = spec if spec is not None else load_remus_spec()
        spec.option.timestep = self.config.physics_dt
        spec.option.integrator = INTEGRATORS[self.config.integrator]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.hull_id = self.model.body(HULL_BODY).id
        self.actuator_ids = [self.model.actuator(n).id for n in ACTUATORS]
        self.allocator = allocator_from_model(self.model)
        self.rho = self.allocator.rho
        # The controllers' ranges, as Flight reads them (row 0 the surge force at rest).
        lo, hi = self.allocator.surge_limits(0.0)
        self.ctrl_range = np.array([[lo, hi], [-200.0, 200.0], [-200.0, 200.0]])
        d = _numeric(self.model, "hull")  # length, diameter, area, C_d0, Oswald
        self.surge_drag = 0.5 * self.rho * float(d[2]) * float(d[3])  # X_uu of the hull [kg/m]
        self.substep_contacts: list[tuple[float, int, int]] = []
        self.last_allocation: Allocation | None = None
        self.current_ned = (0.0, 0.0, 0.0)
        self._warning_numbers = memoryview(self.data.warning.number)
        self._qpos = memoryview(self.data.qpos)
        self._qvel = memoryview(self.data.qvel)
        # The uuv.fossen plugin's state holds the current (NED) where the plugin has one.
        inst = int(self.model.body_plugin[self.hull_id])
        adr = int(self.model.plugin_stateadr[inst]) if inst >= 0 else 0
        has = inst >= 0 and int(self.model.plugin_statenum[inst]) >= 3
        self._current_state = memoryview(self.data.plugin_state)[adr : adr + 3] if has else None
        self.set_current(current_ned if current_ned is not None else (0.0, 0.0, 0.0))
        self.reset()

    def surge_plant(self) -> dict[str, float]:
        """What the surge loop needs of this vehicle: its force range at rest, drag, gains."""
        lo, hi = self.allocator.surge_limits(0.0)
        return {"tau_min": lo, "tau_max": hi, "xu": 0.0, "xuu": self.surge_drag, **SURGE_GAINS}

    def surge_limits(self, u: float) -> tuple[float, float]:
        """The surge force range at surge speed ``u`` (the rpm limit): for anti-windup."""
        return self.allocator.surge_limits(self._flow_u(u))

    def reset(
        self,
        position_ned: Sequence[float] = (0.0, 0.0, 0.0),
        theta: float = 0.0,
        psi: float = 0.0,
        phi: float = 0.0,
        body_velocity: Sequence[float] | None = None,
    ) -> None:
        """Put the hull at a pose, at rest unless ``body_velocity`` (FRD, 6) is given; with a
        forward speed the shaft starts at the rpm that holds it."""
        mujoco.mj_resetData(self.model, self.data)
        self.set_current(self.current_ned)  # mj_resetData put the plugin's default back
        nu = np.zeros(6) if body_velocity is None else np.asarray(body_velocity, dtype=float)
        R = frames.rotation_ned_from_euler(phi, theta, psi)
        self.data.qpos[:3] = frames.ned_to_mj(np.asarray(position_ned, dtype=float))
        self.data.qpos[3:7] = frames.quat_mj_from_rotation_ned(R)
        self.data.qvel[:3] = frames.ned_to_mj(R @ nu[:3])
        self.data.qvel[3:6] = frames.ned_to_mj(nu[3:])
        self.data.ctrl[:] = 0.0
        if nu[0] > 0.0:
            prop = self.allocator.propeller
            rpm = prop.rpm_for(self.surge_drag * nu[0] ** 2, nu[0], self.rho)
            rpm = min(rpm, prop.max_rpm)
            self.data.ctrl[self.actuator_ids[2]] = rpm
            self.data.act[self.model.actuator_actadr[self.actuator_ids[2]]] = rpm
        self.last_allocation = None
        mujoco.mj_forward(self.model, self.data)
        self._warning_counts = [int(self._warning_numbers[int(w)]) for w in _WATCHED_WARNINGS]
        self._warning_total = sum(self._warning_numbers)

    # -- stepping ----------------------------------------------------------------------
    def set_current(self, current_ned: Sequence[float]) -> None:
        """The water velocity (NED, m/s): the plugin's forces see the hull's velocity through
        it (the plugin's state), and the allocation plans for the speed through the water."""
        c = (float(current_ned[0]), float(current_ned[1]), float(current_ned[2]))
        self.current_ned = c
        if self._current_state is not None:
            self._current_state[0], self._current_state[1], self._current_state[2] = c
        elif any(c):
            raise ValueError("this uuv.fossen plugin has no current (rebuild the plugin)")

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    def _flow_u(self, u: float) -> float:
        """The surge speed through the water (u less the current along the body x axis)."""
        c = self.current_ned
        if c == (0.0, 0.0, 0.0):
            return u
        R = frames.rotation_ned_from_quat_mj(self.data.qpos[3:7])
        return u - float(R[:, 0] @ np.asarray(c))

    def surge_speed(self) -> float:
        """u: the hull's surge speed over ground."""
        return float(frames.surge_from_free_joint(self.data.qpos[3:7], self.data.qvel))

    def allocate(self, tau1: float, tau5: float, tau6: float) -> Allocation:
        """The actuator commands for the demand at the present speed (not applied)."""
        return self.allocator.allocate(tau1, tau5, tau6, self._flow_u(self.surge_speed()))

    def step(self, tau1: float, tau5: float, tau6: float) -> None:
        """Allocate (surge force, pitch moment, yaw moment) and hold the commands one period."""
        a = self.allocate(tau1, tau5, tau6)
        self.last_allocation = a
        ctrl, ids = self.data.ctrl, self.actuator_ids
        ctrl[ids[0]], ctrl[ids[1]], ctrl[ids[2]] = a.fins[0], a.fins[1], a.rpm
        model, data, seen = self.model, self.data, self.substep_contacts
        seen.clear()
        for _ in range(self.n_substeps):
            t = data.time
            mujoco.mj_step(model, data)
            if data.ncon:
                con = data.contact
                seen.extend((t, int(con.geom1[i]), int(con.geom2[i])) for i in range(data.ncon))
        qvel = self._qvel
        # Builtins over memoryviews: a NaN or inf makes the sum non-finite.
        if not math.isfinite(sum(self._qpos) + sum(qvel)):
            self._diverged("non-finite state")
        if not (min(qvel) > -MAX_SPEED and max(qvel) < MAX_SPEED):
            self._diverged(f"a velocity beyond {MAX_SPEED:g}")
        if sum(self._warning_numbers) != self._warning_total:
            self._check_warnings()

    # -- state -------------------------------------------------------------------------
    def state(self) -> VehicleState:
        """The current state in the paper's frames (NED, ZYX Euler, FRD)."""
        state = frames.state_6dof_from_free_joint(self._qpos, self._qvel)
        return VehicleState(self.data.time, *state)

    def state_reference(self) -> VehicleState:
        """``state`` through ``frames`` (numpy): the check of the plain-float version."""
        qpos, qvel = self.data.qpos, self.data.qvel
        R = frames.rotation_ned_from_quat_mj(qpos[3:7])
        phi, theta, psi = frames.euler_from_rotation_ned(R)
        pos = frames.mj_to_ned(qpos[:3])
        nu1 = R.T @ frames.mj_to_ned(qvel[:3])
        w_b = frames.mj_to_ned(qvel[3:6])
        return VehicleState(self.data.time, *pos, phi, theta, psi, *nu1, *w_b)

    def actuators(self) -> tuple[float, float, float]:
        """The actual rudder and stern deflections [rad] and shaft speed [rpm] (activations)."""
        act, adr = self.data.act, self.model.actuator_actadr
        return tuple(float(act[adr[i]]) for i in self.actuator_ids)  # type: ignore[return-value]
