"""``nworld`` vehicles in one MJWarp model: controls and currents in, states out, as arrays.

MJWarp cannot load a C engine plugin, so the batch compiles the vehicle twice from the same
MJCF: with the plugin (the C twin, ``plugin_model``, which ``read_layout`` reads the
coefficients from) and without it (the model MJWarp steps). The hydrodynamics then run as
the Warp kernel of ``warp_hydrodynamics`` through MJWarp's passive callback, at every
integrator stage, as the plugin runs in ``mj_passive``. MJWarp computes in float32.

Needs the ``gpu`` extra (``warp-lang``, ``mujoco-warp``); runs on ``device="cpu"`` too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import mujoco
import numpy as np

from ..errors import UserInputError
from .model import ACTUATORS, VehicleConfig, build_vehicle

EXTRA_HINT = "pip install 'uuv-mujoco[gpu]'"
STATE_FIELDS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


class WarpUnavailableError(UserInputError):
    """The gpu extra is not installed, or the device asked for does not exist."""


def require_warp(quiet: bool = False) -> tuple[ModuleType, ModuleType]:
    """``(warp, mujoco_warp)``, or a one-line error naming the extra."""
    try:
        import mujoco_warp
        import warp
    except ModuleNotFoundError as exc:
        raise WarpUnavailableError(
            f"the GPU path needs the gpu extra ({exc.name} is not installed): {EXTRA_HINT}"
        ) from None
    if quiet:  # Warp logs every module it compiles or loads at its INFO level
        warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)
    return warp, mujoco_warp


def cuda_available() -> bool:
    """Whether Warp sees a CUDA device (False without the extra too)."""
    try:
        wp, _ = require_warp(quiet=True)
    except WarpUnavailableError:
        return False
    return wp.get_cuda_device_count() > 0


def _rows(values: Any, n: int, width: int, what: str) -> np.ndarray:
    """A (width,) value for every world, or one row per world."""
    a = np.asarray(values, dtype=np.float64)
    if a.shape == (width,):
        return np.broadcast_to(a, (n, width)).copy()
    if a.shape != (n, width):
        raise ValueError(f"{what}: expected shape ({width},) or ({n}, {width}), got {a.shape}")
    return a.copy()


def _per_world(values: Any, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(values, dtype=np.float64), (n,)).copy()


def quat_mj_from_euler(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """frames.quat_mj_from_euler over arrays: ZYX (NED) quaternion, then T q T, w >= 0."""
    cf, sf = np.cos(phi / 2), np.sin(phi / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    cp, sp = np.cos(psi / 2), np.sin(psi / 2)
    w = cf * ct * cp + sf * st * sp
    x = sf * ct * cp - cf * st * sp
    y = cf * st * cp + sf * ct * sp
    z = cf * ct * sp - sf * st * cp
    q = np.stack([w, x, -y, -z], axis=-1)  # conjugation by T = a half turn about x
    return np.where(q[..., :1] < 0, -q, q)


def rotation_ned_from_quat_mj(quat: np.ndarray) -> np.ndarray:
    """frames.rotation_ned_from_quat_mj over (n, 4) quaternions: (n, 3, 3)."""
    w, x, y, z = (quat[:, k] for k in range(4))
    s = 2.0 / (w * w + x * x + y * y + z * z)
    R = np.empty((len(quat), 3, 3))
    R[:, 0] = np.stack([1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)], 1)
    R[:, 1] = np.stack([s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)], 1)
    R[:, 2] = np.stack([s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)], 1)
    return R * np.array([1.0, -1.0, -1.0])[:, None] * np.array([1.0, -1.0, -1.0])  # T R T


class WarpBatch:
    """``nworld`` copies of the vehicle stepped together by MJWarp on ``device``.

    ``contacts=False`` switches MuJoCo's constraint pipeline off (the vehicle's only
    constraints are contacts), which saves most of the per-step kernels when no world can
    touch anything. Sensors are always off: the states come from qpos and qvel.
    """

    def __init__(
        self,
        config: VehicleConfig | None = None,
        nworld: int = 64,
        device: str = "cpu",
        control_dt: float = 0.01,
        spec: mujoco.MjSpec | None = None,
        contacts: bool = True,
        nconmax: int | None = None,
        njmax: int | None = None,
    ) -> None:
        wp, mjw = require_warp()
        from . import warp_hydrodynamics as wh

        self._wp, self._mjw, self._wh = wp, mjw, wh
        self.config = config or VehicleConfig()
        if self.config.hydro_backend != "plugin":
            raise ValueError("the Warp batch computes the plugin's forces (not paper-exact)")
        if nworld < 1:
            raise ValueError("nworld must be >= 1")
        if device.startswith("cuda") and wp.get_cuda_device_count() == 0:
            raise WarpUnavailableError(f"device {device!r}: Warp sees no CUDA device here")
        self.nworld, self.device = nworld, device
        self.n_substeps = round(control_dt / self.config.physics_dt)
        if self.n_substeps < 1 or abs(self.n_substeps * self.config.physics_dt - control_dt) > 1e-9:
            raise ValueError("control_dt must be a whole multiple of physics_dt")
        self.control_dt = control_dt

        twin = spec.copy() if spec is not None else None
        self.plugin_model, self.params = build_vehicle(self.config, twin)
        self.layout = wh.read_layout(self.plugin_model)
        bare = dataclasses.replace(self.config, backend="python")
        self.model = build_vehicle(bare, spec)[0]
        flags = mujoco.mjtDisableBit.mjDSBL_SENSOR
        if not contacts:
            flags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        for m in (self.model, self.plugin_model):  # the C twin runs with the same flags
            m.opt.disableflags |= int(flags)
        self._check_twins()
        self.actuator_ids = [self.model.actuator(n).id for n in ACTUATORS]

        with wp.ScopedDevice(device):
            self.m = mjw.put_model(self.model)
            self.d = mjw.make_data(self.model, nworld=nworld, nconmax=nconmax, njmax=njmax)
            self._coef = wp.array(self.layout.coef, dtype=wp.float32)
            self._current = wp.array(_rows(self.layout.current, nworld, 3, "current"),
                                     dtype=wp.float32)  # fmt: skip
            self._external = wp.zeros((nworld, 3), dtype=wp.float32)
        self.m.callback = mjw.Callback(passive=self._passive)
        self._graph: Any = None
        self._ctrl = np.zeros((nworld, self.model.nu))
        self.reset()

    def _check_twins(self) -> None:
        a, b = self.model, self.plugin_model
        same = (a.nq, a.nv, a.nu, a.opt.timestep, a.opt.integrator) == (
            b.nq, b.nv, b.nu, b.opt.timestep, b.opt.integrator)  # fmt: skip
        for f in ("body_mass", "body_inertia", "dof_armature", "actuator_gear", "qpos0"):
            same = same and np.array_equal(getattr(a, f), getattr(b, f))
        if not same:
            raise RuntimeError("the MJWarp model and its C twin differ beyond the plugin")

    def _passive(self, m: Any, d: Any) -> None:
        # MJWarp has just summed its own passive forces into qfrc_passive: add ours.
        self._wh.launch(self.layout, self._coef, d.qpos, d.qvel, d.ctrl, self._current,
                        self._external, d.qfrc_passive)  # fmt: skip

    # -- inputs ---------------------------------------------------------------------------
    def reset(
        self,
        position_ned: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        theta: float | np.ndarray = 0.0,
        psi: float | np.ndarray = 0.0,
        phi: float | np.ndarray = 0.0,
        body_velocity: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Simulator.reset for every world (scalars, (3,)/(6,) rows or per-world arrays)."""
        qpos, qvel = self.coordinates(position_ned, theta, psi, phi, body_velocity)
        self._ctrl[:] = 0.0
        self.set_state(qpos, qvel)
        self.set_external_force((0.0, 0.0, 0.0))

    def coordinates(
        self,
        position_ned: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        theta: float | np.ndarray = 0.0,
        psi: float | np.ndarray = 0.0,
        phi: float | np.ndarray = 0.0,
        body_velocity: Sequence[float] | np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) in float64 of a pose and FRD body velocity per world, as reset sets."""
        n, m = self.nworld, self.model
        pos = _rows(position_ned, n, 3, "position_ned")
        th, ps, ph = (_per_world(a, n) for a in (theta, psi, phi))
        nu = _rows(np.zeros(6) if body_velocity is None else body_velocity, n, 6, "body_velocity")
        qpos, qvel = np.tile(m.qpos0, (n, 1)), np.zeros((n, m.nv))
        qa, va = self.layout.qadr, self.layout.vadr
        if self.layout.dof == 5:
            if np.any(ph != 0.0):
                raise ValueError("the 5-DOF set-up has roll locked: phi must be 0")
            ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
            u, v, w = nu[:, 0], nu[:, 1], nu[:, 2]
            qpos[:, qa : qa + 5] = np.column_stack([pos, ps, th])
            qvel[:, va : va + 5] = np.column_stack([
                cp * ct * u - sp * v + cp * st * w,
                sp * ct * u + cp * v + sp * st * w,
                -st * u + ct * w,
                nu[:, 5] / ct,  # only q and r are free rotations: p follows from r and theta
                nu[:, 4],
            ])  # fmt: skip
            return qpos, qvel
        quat = quat_mj_from_euler(ph, th, ps)
        R = rotation_ned_from_quat_mj(quat)
        flip = np.array([1.0, -1.0, -1.0])
        qpos[:, qa : qa + 7] = np.column_stack([pos * flip, quat])
        v_ned = np.einsum("nij,nj->ni", R, nu[:, :3])
        qvel[:, va : va + 6] = np.column_stack([v_ned * flip, nu[:, 3:] * flip])
        return qpos, qvel

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, time: float = 0.0) -> None:
        """Raw generalized coordinates, (nworld, nq) and (nworld, nv); controls to zero."""
        d = self.d
        d.qpos.assign(np.asarray(qpos, dtype=np.float32).reshape(self.nworld, self.model.nq))
        d.qvel.assign(np.asarray(qvel, dtype=np.float32).reshape(self.nworld, self.model.nv))
        d.time.assign(np.full(self.nworld, time, dtype=np.float32))
        d.ctrl.assign(self._ctrl.astype(np.float32))
        d.qacc_warmstart.zero_()

    def set_current(self, current_ned: Sequence[float] | np.ndarray) -> None:
        """The water velocity (NED, m/s): one for all worlds, or (nworld, 3)."""
        rows = _rows(current_ned, self.nworld, 3, "current_ned")
        self._current.assign(rows.astype(np.float32))

    def set_external_force(self, force_body: Sequence[float] | np.ndarray) -> None:
        """A constant extra body force [X, Y, Z] (FRD, N): one for all, or (nworld, 3)."""
        rows = _rows(force_body, self.nworld, 3, "force_body")
        self._external.assign(rows.astype(np.float32))

    # -- stepping -------------------------------------------------------------------------
    def step(self, controls: Sequence[float] | np.ndarray) -> None:
        """Hold (surge force, pitch torque, yaw torque) per world for one control period."""
        self._ctrl[:, self.actuator_ids] = _rows(controls, self.nworld, 3, "controls")
        self.d.ctrl.assign(self._ctrl.astype(np.float32))
        wp = self._wp
        with wp.ScopedDevice(self.device):  # MJWarp launches on the current device
            if not self.device.startswith("cuda"):
                for _ in range(self.n_substeps):
                    self._mjw.step(self.m, self.d)
                return
            if self._graph is None:  # one CUDA graph replays the substeps without Python
                with wp.ScopedCapture() as capture:
                    for _ in range(self.n_substeps):
                        self._mjw.step(self.m, self.d)
                self._graph = capture.graph
            wp.capture_launch(self._graph)

    def forward(self) -> None:
        """MJWarp's forward dynamics for every world (qacc, qfrc_passive; no stepping)."""
        with self._wp.ScopedDevice(self.device):
            self._mjw.forward(self.m, self.d)

    def synchronize(self) -> None:
        self._wp.synchronize_device(self.device)

    # -- outputs --------------------------------------------------------------------------
    @property
    def qpos(self) -> np.ndarray:
        return self.d.qpos.numpy().astype(np.float64)

    @property
    def qvel(self) -> np.ndarray:
        return self.d.qvel.numpy().astype(np.float64)

    @property
    def time(self) -> np.ndarray:
        return self.d.time.numpy().astype(np.float64)

    def states(self) -> np.ndarray:
        """(nworld, 13): the columns of VehicleState (``STATE_FIELDS``), paper frames."""
        qpos, qvel = self.qpos, self.qvel
        qa, va = self.layout.qadr, self.layout.vadr
        out = np.empty((self.nworld, len(STATE_FIELDS)))
        out[:, 0] = self.time
        if self.layout.dof == 5:
            x, y, z, psi, th = (qpos[:, qa + k] for k in range(5))
            xd, yd, zd, psid, thd = (qvel[:, va + k] for k in range(5))
            ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
            out[:, 1:7] = np.column_stack([x, y, z, np.zeros_like(x), th, psi])
            out[:, 7:] = np.column_stack([
                cp * ct * xd + sp * ct * yd - st * zd,
                -sp * xd + cp * yd,
                cp * st * xd + sp * st * yd + ct * zd,
                -st * psid, thd, ct * psid,
            ])  # fmt: skip
            return out
        flip = np.array([1.0, -1.0, -1.0])
        R = rotation_ned_from_quat_mj(qpos[:, qa + 3 : qa + 7])
        out[:, 1:4] = qpos[:, qa : qa + 3] * flip
        out[:, 4] = np.arctan2(R[:, 2, 1], R[:, 2, 2])
        out[:, 5] = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
        out[:, 6] = np.arctan2(R[:, 1, 0], R[:, 0, 0])
        out[:, 7:10] = np.einsum("nji,nj->ni", R, qvel[:, va : va + 3] * flip)
        out[:, 10:13] = qvel[:, va + 3 : va + 6] * flip
        return out
