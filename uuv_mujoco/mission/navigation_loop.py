"""The vehicle flying on its sensors: the sensor suite, the navigation filter, and their log.

With ``[navigation] source = "ekf"`` (or ``"dead_reckoning"``) the flight hands guidance and
control the estimate this module makes from the sensors; contacts, clearance and the verdict
stay on the true state. ``source = "truth"`` with a ``[sensors]`` table still samples and
records the sensors, but the flight reads the truth (the trajectory is the paper's).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from navigation import DeadReckoning, ErrorStateEKF, initial_covariance, so3_exp

from .. import frames
from ..sensors import SensorSuite
from ..vehicle.simulator import VehicleState
from .imu_step import ROW as _ROW
from .imu_step import ROW_WIDTH, fused_step

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..vehicle.simulator import Simulator

# The filter propagates its covariance every this many IMU samples (0.1 s at 100 Hz); the
# log reads position_cov at the same rate.
COVARIANCE_EVERY = 10

_ZERO3 = (0.0, 0.0, 0.0)

# Builds a NamedTuple from a tuple of its fields without the Python-level __new__ call.
_new = tuple.__new__

# The stream of the filter's initial error: a spawn key of the sensors' seed that no sensor uses.
INITIAL_ERROR_KEY = 100


class NavigationLoop:
    """Sensors -> filter at every control step; ``estimate`` is what the autopilot reads."""

    def __init__(self, scenario: Scenario, sim: Simulator, capacity: int):
        sc, nav = scenario, scenario.navigation
        assert sc.sensors is not None
        self.source = nav.source
        self.config = sc.sensors
        self.gravity = float(np.linalg.norm(sim.model.opt.gravity))
        self._imu_dt = 0.0
        self.suite = SensorSuite(
            sim.model, sim.data, sim.hull_id, sc.sensors, sc.sensors_seed, sim.control_dt,
            self.gravity,
        )  # fmt: skip
        if self.suite.imu is not None:
            self._imu_dt = self.suite.imu.dt
        self._nav_settings = nav
        self._cruise = float(sc.surge.cruise_speed)
        self.control_dt = sim.control_dt
        self._init_rng = np.random.default_rng(
            np.random.SeedSequence(sc.sensors_seed, spawn_key=(INITIAL_ERROR_KEY,))
        )
        self._psi = 0.0  # dead reckoning: the last heading measured
        self._rate = (0.0, 0.0, 0.0)  # the IMU's last angular rate
        self.capacity = capacity
        # One row of ROW_WIDTH packed doubles per control step: no per-step object outlives
        # the step (the garbage collector's full passes stay cheap); log() makes the arrays.
        self._rows = bytearray(_ROW.size * capacity)
        self._log_cache: tuple[int, dict[str, np.ndarray]] | None = None
        self._cov = [0.0] * 9
        self._tail: tuple[float, ...] = (0.0,) * (ROW_WIDTH - 10)  # cov, biases, lock
        self.n = 0
        self.filter: ErrorStateEKF | DeadReckoning | None = None
        self._is_ekf = False
        # The IMU-only step in one compiled call, with the EKF (mission/imu_step.py).
        self._imu_step: Callable[..., VehicleState | None] | None = None
        self._lock = False
        self._locks = [0, 0]  # DVL samples with lock, DVL samples
        self.fixes_used = 0
        self._dvl_cov: dict[int, np.ndarray] = {}
        dvl = self.suite.dvl
        self._dvl_lever = None if dvl is None else np.asarray(dvl.r_site, dtype=float)

    # -- the first state -------------------------------------------------------------------
    def _start(self, s: VehicleState) -> None:
        """The filter starts from the truth plus an error drawn from its initial uncertainty."""
        nav = self._nav_settings
        rng = self._init_rng
        R_true = frames.rotation_ned_from_euler(s.phi, s.theta, s.psi)
        dp = nav.position_sd * rng.standard_normal(3)
        dv = nav.velocity_sd * rng.standard_normal(3)
        dth = np.array([nav.attitude_sd, nav.attitude_sd, nav.heading_sd]) * rng.standard_normal(3)
        p0 = np.array([s.x, s.y, s.z]) + dp
        v_ned = R_true @ np.array([s.u, s.v, s.w])
        R0 = R_true @ so3_exp(dth)
        if self.source == "dead_reckoning":
            self._psi = frames.euler_from_rotation_ned(R0)[2]
            self.filter = DeadReckoning(p0, euler=(s.phi, s.theta, self._psi))
            return
        assert self.config.imu is not None
        imu = self.config.imu.error_model()
        P0 = initial_covariance(nav.position_sd, nav.velocity_sd, nav.attitude_sd, nav.heading_sd,
                                imu)  # fmt: skip
        # The lever arm's term omega x l, with the gyro's rate noise (ARW^2 / dt per axis).
        self._lever_cov = np.zeros((3, 3))
        if self._dvl_lever is not None and self.suite.imu is not None:
            lx, ly, lz = self._dvl_lever.tolist()
            L = np.array(((0.0, -lz, ly), (lz, 0.0, -lx), (-ly, lx, 0.0)))
            self._lever_cov = (imu.gyro_arw**2 / self.suite.imu.dt) * (L @ L.T)
        self.filter = ErrorStateEKF(p0, v_ned + dv, R0, P0, imu, self.gravity,
                                    covariance_every=COVARIANCE_EVERY,
                                    dvl_bias_sd=self._dvl_bias_sd())  # fmt: skip
        self._is_ekf = True
        if self.suite.imu is not None:
            self._imu_step = fused_step(self, self.filter, COVARIANCE_EVERY)

    # -- every control step ----------------------------------------------------------------
    def estimate(self, s: VehicleState) -> VehicleState:
        """Sample the sensors at the true state ``s``, update the filter, log, and return the
        estimated state (the truth itself when the source is "truth")."""
        fast = self._imu_step
        if fast is not None:
            if (est := fast(s)) is not None:
                return est
            if self.suite.aiding_due(s.t):  # the IMU here (sample below then skips it)
                fast(s, True)
        f = self.filter
        if self._is_ekf and not self.suite.aiding_due(s.t):  # the usual step: the IMU alone
            inc = self.suite.sample_imu(s)
            if inc is not None:
                dth, dv, dr, self._rate = inc
                f.predict(dth, dv, self._imu_dt, dr)  # type: ignore[union-attr]
            return self._log_ekf(s, f, False)  # type: ignore[arg-type]
        m = self.suite.sample(s)
        _, imu, dvl, depth, heading, fix = m
        if f is None and self.source != "truth":
            self._start(s)
            f = self.filter
        if dvl is not None:
            self._locks[1] += 1
            self._lock = bool(dvl.lock)
            self._locks[0] += self._lock
        if self._is_ekf:
            if imu is not None:
                f.predict(imu.delta_theta, imu.delta_v, imu.dt, imu.delta_r)  # type: ignore[union-attr]
                self._rate = imu.rate  # the gyro's rate now (the increments are over the interval)
            changed = dvl is not None or depth is not None or heading is not None or fix is not None
            if changed:
                self._aid_ekf(f, m)  # type: ignore[arg-type]
            return self._log_ekf(s, f, changed)  # type: ignore[arg-type]
        if f is not None:
            self._update_dead_reckoning(f, m, s)  # type: ignore[arg-type]
        est = s if f is None else self._dead_reckoning_state(s, f)  # type: ignore[arg-type]
        if dvl is not None:
            self._tail = (*self._cov, *_ZERO3, *_ZERO3, self._lock)
        self._log_row(est)
        return est

    def _log_ekf(self, s: VehicleState, f: ErrorStateEKF, changed: bool) -> VehicleState:
        """The filter's estimate at the true state's time, logged."""
        (x, y, z), (u, v, w), (phi, theta, psi), bg, ba = f.navigation_state()
        wx, wy, wz = self._rate
        est = _new(VehicleState, (s.t, x, y, z, phi, theta, psi, u, v, w, wx - bg[0],
                                  wy - bg[1], wz - bg[2]))  # fmt: skip
        if self.n % COVARIANCE_EVERY == 0:
            # Reading P propagates it: read it at the filter's covariance rate, hold between.
            self._cov = f.position_cov.ravel().tolist()
            changed = True
        if changed:  # the biases move only at an update, the lock only at a DVL ping
            self._tail = (*self._cov, *bg, *ba, self._lock)
        i = self.n
        if i < self.capacity:  # _log_row, inline on this path
            _ROW.pack_into(self._rows, i * _ROW.size, *est[:10], *self._tail)
            self.n = i + 1
        return est

    def _log_row(self, est: VehicleState) -> None:
        i = self.n
        if i < self.capacity:
            _ROW.pack_into(self._rows, i * _ROW.size, *est[:10], *self._tail)
            self.n = i + 1

    def _aid_ekf(self, f: ErrorStateEKF, m: Any) -> None:
        """The aiding sensors that fired at this step, in a fixed order."""
        c = self.config
        if m.dvl is not None and m.dvl.lock:
            assert c.dvl is not None and self._dvl_lever is not None
            bx, by, bz = f.navigation_state()[3]  # the rate now, less the gyro bias
            wx, wy, wz = self._rate
            f.update_dvl(m.dvl.velocity_body, self._dvl_covariance(m.dvl), self._dvl_lever,
                         omega_body=(wx - bx, wy - by, wz - bz))  # fmt: skip
        if m.depth is not None:
            assert c.depth is not None
            f.update_depth(m.depth, c.depth.sd**2 + c.depth.bias_sd**2)
        if m.heading is not None:
            assert c.heading is not None
            f.update_heading(m.heading, math.radians(c.heading.sd_deg) ** 2)
        if m.fix is not None and f.update_position(m.fix.position, np.square(m.fix.sd)):
            self.fixes_used += 1

    def _update_dead_reckoning(self, f: DeadReckoning, m: Any, s: VehicleState) -> None:
        # The classical baseline: the DVL's body velocity turned by the AHRS attitude (roll,
        # pitch and rates taken as exact, the heading from its sensor) and integrated; depth
        # from the pressure sensor. Only position and velocity are estimated here.
        if self.n:
            f.propagate(self.control_dt)
        if m.heading is not None:
            self._psi = float(m.heading)
        if m.dvl is not None and m.dvl.lock:
            # The DVL sees its site's velocity: take the lever arm's omega x l off with the
            # AHRS's rates (exact, like its roll and pitch).
            assert self._dvl_lever is not None
            vx, vy, vz = m.dvl.velocity_body.tolist()
            lx, ly, lz = self._dvl_lever.tolist()
            p, q, r = s.p, s.q, s.r
            body = (vx - (q * lz - r * ly), vy - (r * lx - p * lz), vz - (p * ly - q * lx))
            f.update_velocity(body, s.phi, s.theta, self._psi)
        if m.depth is not None:
            f.update_depth(float(m.depth))

    def _dvl_bias_sd(self) -> tuple[float, float, float]:
        """The DVL's run-constant errors as a body-frame velocity bias the filter estimates:
        the per-beam biases through the 4-beam least squares, and the scale factor at the
        cruise speed (along x)."""
        c, dvl = self.config.dvl, self.suite.dvl
        if c is None or dvl is None:
            return (0.0, 0.0, 0.0)
        A = dvl.beams_assumed
        var = np.diag(np.linalg.inv(A.T @ A)) * c.bias_sd**2
        var[0] += (c.scale_factor * self._cruise) ** 2
        return tuple(float(v) for v in np.sqrt(var))  # type: ignore[return-value]

    def _dvl_covariance(self, sample: Any) -> np.ndarray:
        """Velocity covariance of the beams' least squares: (A^T A)^-1 times the per-beam
        white variance, for the beams that hit (the run-constant bias and scale factor are
        the filter's DVL-bias state)."""
        ranges = sample.ranges.tolist()
        mask = sum(1 << i for i, d in enumerate(ranges) if d == d)  # the beams that hit
        scaled = self._dvl_cov.get(mask)
        c = self.config.dvl
        assert c is not None
        if scaled is None:
            assert self.suite.dvl is not None
            A = self.suite.dvl.beams_assumed[[d == d for d in ranges]]
            scaled = self._dvl_cov[mask] = np.linalg.inv(A.T @ A) * c.velocity_sd**2
        vx, vy, vz = sample.velocity_body.tolist()
        # The scale factor's part beyond the cruise speed the bias state was sized for.
        extra = c.scale_factor**2 * max(0.0, vx * vx + vy * vy + vz * vz - self._cruise**2)
        if extra > 0.0:
            scaled = scaled + extra * np.eye(3)
        return scaled + self._lever_cov

    def _dead_reckoning_state(self, s: VehicleState, f: DeadReckoning) -> VehicleState:
        x, y, z = f.position.tolist()
        u, v, w = f.velocity_body.tolist()
        return VehicleState(s.t, x, y, z, s.phi, s.theta, self._psi, u, v, w, s.p, s.q, s.r)

    # -- results ---------------------------------------------------------------------------
    @property
    def log(self) -> dict[str, np.ndarray]:
        """navigation.npz: every key at the control rate, aligned with trajectory.npz
        (position_cov read every COVARIANCE_EVERY steps and held between)."""
        n = self.n
        cached = self._log_cache
        if cached is not None and cached[0] == n:
            return cached[1]
        # Rows below n are whole (a row is written before n counts it): copy them, since the
        # flight's thread goes on writing while a viewer thread reads.
        flat = np.frombuffer(self._rows, dtype=float, count=n * ROW_WIDTH).copy()
        table = flat.reshape(n, ROW_WIDTH)
        out = {
            "t": table[:, 0],
            "position_ned": table[:, 1:4],
            "euler": table[:, 4:7],
            "velocity_body": table[:, 7:10],
            "position_cov": table[:, 10:19].reshape(n, 3, 3),
            "gyro_bias": table[:, 19:22],
            "accel_bias": table[:, 22:25],
            "dvl_lock": table[:, 25].astype(bool),
        }
        self._log_cache = (n, out)
        return out

    def metrics(self, truth_xyz: np.ndarray) -> dict[str, Any]:
        """The metrics.json ``navigation`` block, against the true positions of the log."""
        est = self.log["position_ned"]
        n = min(len(est), len(truth_xyz))
        err = np.linalg.norm(est[:n] - truth_xyz[:n], axis=1) if n else np.zeros(0)
        dist = float(np.sum(np.linalg.norm(np.diff(truth_xyz[:n], axis=0), axis=1))) if n else 0.0
        final = float(err[-1]) if n else math.nan
        # Drift: how far the error moved from the start (what INS/DVL trials quote per
        # distance travelled, from a known start); the final error includes the start's.
        drift = float(np.linalg.norm((est[n - 1] - truth_xyz[n - 1]) - (est[0] - truth_xyz[0])))
        locks, samples = self._locks
        return {
            "source": self.source,
            "distance_travelled_m": dist,
            "final_error_m": final,
            "final_error_pct_distance": 100.0 * final / dist if dist > 0 else math.nan,
            "initial_error_m": float(err[0]) if n else math.nan,
            "drift_m": drift if n else math.nan,
            "drift_pct_distance": 100.0 * drift / dist if n and dist > 0 else math.nan,
            "rms_error_m": float(np.sqrt(np.mean(err**2))) if n else math.nan,
            "max_error_m": float(np.max(err)) if n else math.nan,
            "dvl_lock_fraction": locks / samples if samples else math.nan,
            "fixes_used": self.fixes_used,
        }
