"""The Gymnasium environment shared by both tasks: a route flown by the paper's vehicle.

A subclass says what an episode is (``_episode``: a scenario and its route); this class flies
it through the same ``Simulator`` as a mission, with LOS guidance giving the commanded heading
and pitch that the observation carries as errors, and the agent's torques instead of the FLC.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode

from ..currents import ConstantCurrent, CurrentModel, GaussMarkovCurrent
from ..mission.navigation_loop import NavigationLoop
from ..scenario import Scenario
from ..vehicle.simulator import SimulationDivergedError, VehicleState
from . import observation as ob
from .navigation import navigation_scenario
from .render import HullCamera
from .scene_reuse import reuse_open_water
from .world import World, action_ranges, check_episode, check_vehicle, scaled_overrides, surge_loop

FAILURES = ("contact", "left_workspace", "diverged")
# reset(options=...) keys every environment takes: they override the constructor's ranges for
# one episode, or fix a draw (current_ned, coefficient_scale).
RANDOM_OPTIONS = ("current_speed", "current_ned", "coefficient_range", "coefficient_scale",
                  "start_position_noise", "start_heading_noise_deg")  # fmt: skip
OBSERVE = ("truth", "estimate")


def _range(value: float | Sequence[float], what: str) -> tuple[float, float]:
    lo, hi = (0.0, float(value)) if np.isscalar(value) else map(float, value)  # type: ignore[arg-type]
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
        raise ValueError(f"{what}: needs 0 <= min <= max, got {value!r}")
    return lo, hi


class UUVEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base of the uuv_mujoco environments (see the tables appended below).

    Args:
        frame_skip: control steps per env step; the action is held for them (control_dt is
            the scenario's, 0.01 s by default, so an env step is 0.1 s at the default 10).
        control_surge: put the surge force into the action (first entry) instead of the
            project's surge PI holding the cruise speed.
        current_speed: m/s, a number (0..value) or a (min, max) range: each episode draws a
            constant horizontal current of that speed in a uniform direction. 0 keeps the
            scenario's own current (none for generated routes).
        coefficient_range: r: each episode scales the damping (linear and quadratic) and the
            translational added mass by factors drawn from [1 - r, 1 + r] (via VehicleConfig
            overrides).
        start_position_noise: m, uniform offset of the start on each axis (+-).
        start_heading_noise_deg: uniform offset of the start heading from the first course.
        observe: ``"truth"`` (the simulator's state) or ``"estimate"``: the observation, and
            the LOS command in it, are made from a navigation filter's estimate, updated at
            every control step from simulated sensors (the scenario's ``[sensors]`` and
            ``[navigation]`` when it flies on a filter, else a tactical IMU, DVL, depth and
            AHRS heading on the EKF), seeded by the episode. Reward, termination and the
            info's truth keys stay on the true state; info adds ``estimate_position_ned`` and
            ``navigation_error`` [m].
        guidance: a scenario ``[guidance]`` table for generated routes (default lookahead LOS).
        reward_weights: ``RewardWeights`` (or a dict of its fields).
        render_mode: None or ``"rgb_array"`` (MuJoCo's offscreen renderer; see render.py).
        width, height: the rgb_array frame size.

    ``reset(options=...)`` takes the same randomisation keys for one episode, and
    ``current_ned`` (a fixed NED current, m/s) or ``coefficient_scale`` (a number, or a dict
    with ``damping`` and ``added_mass``) to fix a draw; subclasses add their own keys.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        *,
        frame_skip: int = 10,
        control_surge: bool = False,
        current_speed: float | Sequence[float] = 0.0,
        coefficient_range: float = 0.0,
        start_position_noise: float = 1.0,
        start_heading_noise_deg: float = 30.0,
        observe: str = "truth",
        guidance: Mapping[str, Any] | None = None,
        reward_weights: ob.RewardWeights | Mapping[str, float] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        vehicle: str = "uuv",
    ):
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, int) or frame_skip < 1:
            raise ValueError(f"frame_skip: needs an integer >= 1, got {frame_skip!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: one of None, 'rgb_array', got {render_mode!r}")
        if not isinstance(observe, str) or observe not in OBSERVE:
            raise ValueError(f"observe: one of 'truth', 'estimate', got {observe!r}")
        self.observe = observe
        self.vehicle = check_vehicle(vehicle)
        self.frame_skip = frame_skip
        self.control_surge = bool(control_surge)
        self.randomisation = {
            "current_speed": current_speed,
            "coefficient_range": coefficient_range,
            "start_position_noise": start_position_noise,
            "start_heading_noise_deg": start_heading_noise_deg,
        }
        self._check_randomisation(self.randomisation)
        self.guidance = dict(guidance) if guidance is not None else {"mode": "lookahead"}
        w = reward_weights or ob.RewardWeights()
        self.weights = w if isinstance(w, ob.RewardWeights) else ob.RewardWeights(**w)
        self.render_mode = render_mode
        self._size = (int(height), int(width))
        ranges = action_ranges(self.vehicle)
        rows = ranges if self.control_surge else ranges[1:]
        # Action entry i maps [-1, 1] linearly onto [action_limits[0][i], action_limits[1][i]].
        self.action_limits = (tuple(r[0] for r in rows), tuple(r[1] for r in rows))
        n = len(rows)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(ob.SIZE,), dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": 1.0 / (frame_skip * 0.01)}
        self.world: World | None = None
        self._ended = False
        self._world_key: Hashable | None = None
        self._camera: HullCamera | None = None
        self._nav: NavigationLoop | None = None
        self._estimate: VehicleState | None = None

    # -- what an episode is (subclasses) -----------------------------------------------
    def _episode(
        self, rng: np.random.Generator, options: dict[str, Any]
    ) -> tuple[Scenario, np.ndarray, Hashable | None]:
        """(scenario, route (N, 3) NED start first, cache key of the scene or None).

        Pops the options it takes; any left over are refused.
        """
        raise NotImplementedError

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        opts = dict(options or {})
        rand = {**self.randomisation, **{k: opts.pop(k) for k in RANDOM_OPTIONS if k in opts}}
        self._check_randomisation(rand)
        rng = self.np_random
        scenario, route, key = self._episode(rng, opts)
        if opts:
            raise ValueError(f"reset options: unknown key(s) {', '.join(map(repr, opts))}")
        # The draws come in a fixed order whatever is fixed, so a seed means one episode.
        c = float(rand["coefficient_range"])
        factors = rng.uniform(1.0 - c, 1.0 + c, size=2)
        speed = rng.uniform(*_range(rand["current_speed"], "current_speed"))
        direction = rng.uniform(-math.pi, math.pi)
        dpos = rng.uniform(-1.0, 1.0, size=3) * float(rand["start_position_noise"])
        dpsi = math.radians(rng.uniform(-1.0, 1.0) * float(rand["start_heading_noise_deg"]))
        current_seed = int(rng.integers(2**63 - 1))  # drawn last: the draws above stay as they were
        sensors_seed = None  # observe="estimate" draws after that, so the rest stays the same
        if self.observe == "estimate":
            sensors_seed = int(rng.integers(2**63 - 1))
        damping, added = self._coefficient_scale(rand.get("coefficient_scale"), factors)
        check_episode(scenario, self.vehicle, damping, added)
        base = scenario.vehicle_config()
        config = dataclasses.replace(base, overrides=scaled_overrides(base, damping, added))
        self._build_world(scenario, route, config, key)
        assert self.world is not None
        self._start(scenario, dpos, dpsi, base)
        self._set_current(scenario, rand, speed, direction, current_seed)
        self._nav = None
        if sensors_seed is not None:  # the filter starts at t = 0 from the state flown
            nav_scenario = navigation_scenario(scenario, sensors_seed)
            # No log is kept: one row (the loop counts its steps by it).
            self._nav = NavigationLoop(nav_scenario, self.world.sim, 1)
            self._estimate = self._nav.estimate(self._state)
        self._coefficients = (damping, added)
        self._elapsed, self._ended = 0, False
        obs, _, info = self._observe()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        world = self.world
        if world is None or self._ended:
            # Past a termination the goal bonus would be paid again at every step.
            raise RuntimeError("the episode has ended (or not begun): call reset() first")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
            raise ValueError(
                f"action: needs {self.action_space.shape[0]} finite values, got {action!r}"
            )
        a = np.clip(a, -1.0, 1.0)
        lo, hi = self.action_limits
        taus = [lo[i] + (a[i] + 1.0) * 0.5 * (hi[i] - lo[i]) for i in range(len(a))]
        tau1, tau5, tau6 = taus if self.control_surge else (0.0, *taus)
        sim, dt, surge, s = world.sim, world.sim.control_dt, self._surge, self._state
        nav, limits = self._nav, getattr(sim, "surge_limits", None)
        ending = detail = ""
        try:
            for _ in range(self.frame_skip):
                if self._current is not None:  # the water the hull meets now
                    sim.set_current(self._current.velocity(s.t, (s.x, s.y, s.z)))
                if surge is not None:  # the autopilot's speed loop reads what it knows
                    u = s.u if nav is None else self._estimate.u  # type: ignore[union-attr]
                    if limits is not None:  # on fins: the rpm limit at this speed
                        surge.tau_min, surge.tau_max = limits(u)
                    tau1 = surge.update(u, dt)
                sim.step(tau1, tau5, tau6)
                s = sim.state()
                if nav is not None:  # every control step, as a mission's navigation loop
                    self._estimate = nav.estimate(s)
                hit = world.obstacle_hit(sim.substep_contacts) if sim.substep_contacts else None
                if hit is not None:
                    ending, detail = "contact", hit
                    break
                if world.outside(s.x, s.y, s.z):
                    ending, detail = "left_workspace", f"at ({s.x:.1f}, {s.y:.1f}, {s.z:.1f})"
                    break
        except SimulationDivergedError as exc:
            ending, detail = "diverged", str(exc)
        self._state = s
        self._elapsed += 1
        effort = -self.weights.effort * float(np.mean(a * a)) * self.dt
        obs, reward, info = self._observe(effort, ending, detail)
        # Truncation is the TimeLimit wrapper's (max_episode_steps of the registration): it
        # alone knows the count, so a truncated step's info["ending"] stays "".
        self._ended = bool(info["ending"])
        return obs, float(reward), self._ended, False, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        sim = self.world.sim
        if self._camera is None or self._camera.model is not sim.model:
            self._close_camera()
            self._camera = HullCamera(sim.model, sim.hull_id, *self._size)
        return self._camera.render(sim.data, self._state.psi)

    def close(self) -> None:
        self._close_camera()
        if self.world is not None:
            self.world.close()
            self.world = None
        super().close()

    # -- episode set-up ------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Simulated seconds per env step."""
        control_dt = self.world.sim.control_dt if self.world is not None else 0.01
        return self.frame_skip * control_dt

    @staticmethod
    def _check_randomisation(r: Mapping[str, Any]) -> None:
        _range(r["current_speed"], "current_speed")
        for key in ("coefficient_range", "start_position_noise", "start_heading_noise_deg"):
            v = float(r[key])
            if not (math.isfinite(v) and v >= 0.0) or (key == "coefficient_range" and v >= 1.0):
                raise ValueError(f"{key}: needs a number >= 0 (< 1 for a range), got {r[key]!r}")

    @staticmethod
    def _coefficient_scale(fixed: Any, drawn: np.ndarray) -> tuple[float, float]:
        if fixed is None:
            return float(drawn[0]), float(drawn[1])
        if isinstance(fixed, Mapping):
            pair = (float(fixed.get("damping", 1.0)), float(fixed.get("added_mass", 1.0)))
        else:
            pair = (float(fixed), float(fixed))
        if not all(math.isfinite(f) and f > 0.0 for f in pair):
            raise ValueError(f"coefficient_scale: needs factors > 0, got {fixed!r}")
        return pair

    def _build_world(
        self, scenario: Scenario, route: np.ndarray, config: Any, key: Hashable | None
    ) -> None:
        full_key = None if key is None else (key, config)
        if self.world is not None and full_key is not None and full_key == self._world_key:
            return  # the key names the scene and its route: nothing to rebuild
        # Open water on the last episode's model: the same bits as a compile (scene_reuse.py).
        world = reuse_open_water(self.world, scenario, route, config)
        if world is None:
            if self.world is not None:
                self.world.close()
            world = World(scenario, route, config)
        self.world = world
        self._world_key = full_key

    def _start(self, sc: Scenario, dpos: np.ndarray, dpsi: float, base: Any) -> None:
        world = self.world
        assert world is not None
        init = sc.vehicle.initial
        start = np.asarray(sc.initial_position(), dtype=float)
        d = world.points[1] - start
        psi0 = init.psi if init.psi is not None else math.atan2(d[1], d[0])
        ws = sc.workspace
        pos = np.clip(start + dpos, ws.bounds_min, ws.bounds_max)
        world.sim.reset(
            pos, theta=init.theta, psi=psi0 + dpsi, body_velocity=(init.u, 0, 0, 0, 0, 0)
        )
        self._state = world.sim.state()
        dt = self.dt
        self._guidance = sc.guidance.build(world.points[1:], world.points[0], dt)
        # observe="estimate": a second LOS guidance, fed the estimate, makes the observation's
        # command; the first, on the truth, keeps the reward, the goal and the info.
        self._nav_guidance = None
        if self.observe == "estimate":
            self._nav_guidance = sc.guidance.build(world.points[1:], world.points[0], dt)
        self._surge = None if self.control_surge else surge_loop(sc, world.sim, base)
        self._remaining = world.length

    def _set_current(
        self, sc: Scenario, rand: Mapping[str, Any], speed: float, direction: float, seed: int
    ) -> None:
        sim, s = self.world.sim, self._state  # type: ignore[union-attr]
        model: CurrentModel
        if rand.get("current_ned") is not None:
            water = np.asarray(rand["current_ned"], dtype=float).reshape(3)
            if not np.all(np.isfinite(water)):
                raise ValueError(
                    f"current_ned: needs 3 finite numbers, got {rand['current_ned']!r}"
                )
            model = ConstantCurrent(water)
        elif _range(rand["current_speed"], "current_speed")[1] > 0.0:
            model = ConstantCurrent((speed * math.cos(direction), speed * math.sin(direction), 0.0))
        else:
            model = sc.current_model()
            # A Gauss-Markov current follows the episode's seed, as it follows the scenario
            # seed in a mission, unless the [current] table pins a seed of its own.
            table = (sc.document or {}).get("current")
            pinned = isinstance(table, Mapping) and "seed" in table
            if isinstance(model, GaussMarkovCurrent) and not pinned:
                model = model.reseeded(seed)
        self._current = None if isinstance(model, ConstantCurrent) else model
        self._water = tuple(float(v) for v in model.velocity(0.0, (s.x, s.y, s.z)))
        sim.set_current(self._water)

    # -- observation, reward, info -------------------------------------------------------
    def _observe(
        self, effort: float = 0.0, ending: str = "", detail: str = ""
    ) -> tuple[np.ndarray, float, dict[str, Any]]:
        """Observation, reward and info of the state now (the reward terms are 0 at reset)."""
        world, s, w = self.world, self._state, self.weights
        assert world is not None
        pos = (s.x, s.y, s.z)
        # At the reset no time has passed: the ILOS/ALOS integrators must not advance.
        cmd = self._guidance.update(pos, dt=self.dt if self._elapsed else 0.0)
        n_seg = len(world.lengths)
        seg = min(cmd.waypoint_index, n_seg - 1)
        if cmd.done and not ending:
            ending = "goal"
        remaining = 0.0 if cmd.done else world.remaining(pos, seg)
        xte = world.cross_track(pos)
        progress = xte_term = terminal = 0.0
        if self._elapsed:
            progress = w.progress * (self._remaining - remaining)
            xte_term = -w.cross_track * min(xte, w.cross_track_cap) * self.dt
            terminal = w.goal if ending == "goal" else (-w.failure if ending in FAILURES else 0.0)
        self._remaining = remaining
        e, e_cmd, e_seg, e_pos = s, cmd, seg, pos  # what the observation is made of
        if self._nav is not None:
            assert self._nav_guidance is not None and self._estimate is not None
            e = self._estimate
            e_pos = (e.x, e.y, e.z)
            e_cmd = self._nav_guidance.update(e_pos, dt=self.dt if self._elapsed else 0.0)
            e_seg = min(e_cmd.waypoint_index, n_seg - 1)
        dist = math.dist(e_pos, world.points[e_seg + 1])
        obs = ob.observe(e, e_cmd.psi_d, e_cmd.theta_d, e_cmd.cross_track_horizontal,
                         e_cmd.cross_track_vertical, dist, float(world.courses[e_seg]),
                         world.depth_range)  # fmt: skip
        info: dict[str, Any] = {
            "t": float(s.t),
            "position_ned": np.array(pos),
            "cross_track": xte,
            "cross_track_horizontal": float(cmd.cross_track_horizontal),
            "cross_track_vertical": float(cmd.cross_track_vertical),
            "waypoint_index": int(min(cmd.waypoint_index + cmd.done, n_seg)),
            "waypoints_total": n_seg,
            "success": ending == "goal",
            "ending": ending,
            "reward_progress": progress,
            "reward_cross_track": xte_term,
            "reward_effort": effort,
            "reward_terminal": terminal,
        }
        if self._nav is not None:
            info["estimate_position_ned"] = np.array(e_pos)
            info["navigation_error"] = math.dist(e_pos, pos)
        # Per-episode facts at the reset, the ending's detail at the end: fewer keys per
        # step keep a vector env's info merging cheap.
        if not self._elapsed:
            info["current_ned"] = np.array(self._water)
            info["coefficient_scale"] = np.array(self._coefficients)
            info["route_length"] = world.length
        if detail:
            info["ending_detail"] = detail
        return obs, progress + xte_term + effort + terminal, info

    def _close_camera(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None


def _append_tables(cls: type) -> type:
    """Append the observation, action and reward tables to an environment's docstring."""
    cls.__doc__ = (cls.__doc__ or "") + (
        "\n    Observation (float32, Box(-1, 1)): each entry clip(value / scale, -1, 1).\n\n"
        + ob.observation_table()
        + "\n\n    Action (Box(-1, 1)): [tau5 pitch, tau6 yaw] mapped linearly onto the actuator"
        " ranges (+-200 N m); with control_surge, [tau1 surge (+-800 N), tau5, tau6]. With"
        " vehicle='remus100' the moments its fins give at 1.5 m/s, through the allocation.\n\n"
        "    Reward per env step (the terms are in info as reward_<term>):\n\n"
        + ob.reward_table()
        + "\n\n    terminated: contact with an obstacle or the seabed, leaving the workspace"
        " (hull's bounding sphere wholly outside), divergence, or the goal (info['success']);"
        " truncated: the TimeLimit of the registration (max_episode_steps).\n\n"
        "    info: t [s], position_ned, cross_track (to the route polyline, m),"
        " cross_track_horizontal / _vertical (signed, active segment), waypoint_index (the"
        " active waypoint = waypoints reached so far), waypoints_total, success, ending ('' |"
        " 'goal' | 'contact' | 'left_workspace' | 'diverged'; '' when truncated) and"
        " reward_<term>; at reset also current_ned, coefficient_scale, route_length; with a"
        " failure, ending_detail (the geom hit, the position, the divergence); with"
        " observe='estimate', estimate_position_ned and navigation_error (m) at every step.\n"
    )
    return cls


_append_tables(UUVEnv)
