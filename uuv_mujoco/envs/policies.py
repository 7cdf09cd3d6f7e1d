"""Baseline policies that act through the environment's action space, as an agent does.

``FLCPolicy`` and ``PDPolicy`` read the normalised observation, multiply the heading and pitch
errors and their rates back into radians, run the project's controllers on them (the same
``ctrl(error, error_rate)`` calls a mission makes) and return the torques normalised onto the
action space. With ``control_surge`` they also run the project's surge PI on the observed u.
They take one observation (shape (17,)) or a batch (shape (n, 17)); ``predict`` has
stable-baselines3's signature, so SB3's ``evaluate_policy`` can run them too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from control import FuzzyController, PDController, SurgeController

from ..vehicle.model import VehicleConfig
from .observation import INDEX, SCALES
from .world import actuator_ranges, nominal_params

Controller = Callable[[float, float], float]
_E_PSI, _DE_PSI = INDEX["heading_error"], INDEX["heading_error_rate"]
_E_THETA, _DE_THETA = INDEX["pitch_error"], INDEX["pitch_error_rate"]
_U = INDEX["u"]


class ControllerPolicy:
    """A (pitch, yaw) controller pair as a policy of ``env`` (any wrapper of a ``UUVEnv``)."""

    name = "controller"

    def __init__(self, env: gym.Env, pitch: Controller, yaw: Controller):
        base = env.unwrapped
        self.pitch, self.yaw = pitch, yaw
        self.control_surge = bool(getattr(base, "control_surge", False))
        self.lo, self.hi = (np.array(v, dtype=np.float64) for v in base.action_limits)
        self.env = base  # its dt (frame_skip x the scenario's control_dt) feeds the surge PI
        p = nominal_params(VehicleConfig())
        (tau_min, tau_max), *_ = actuator_ranges()
        self._surge_args = {"tau_min": tau_min, "tau_max": tau_max, "xu": p.damping_linear[0],
                            "xuu": p.damping_quadratic[0]}  # fmt: skip
        self._surges: list[SurgeController] = []

    def reset(self) -> None:
        """Forget the surge integrators (call at each episode start)."""
        self._surges = []

    def _torques(self, o: np.ndarray, k: int) -> list[float]:
        e_theta, de_theta = o[_E_THETA] * SCALES[_E_THETA], o[_DE_THETA] * SCALES[_DE_THETA]
        e_psi, de_psi = o[_E_PSI] * SCALES[_E_PSI], o[_DE_PSI] * SCALES[_DE_PSI]
        taus = [self.pitch(float(e_theta), float(de_theta)), self.yaw(float(e_psi), float(de_psi))]
        if self.control_surge:
            while len(self._surges) <= k:
                self._surges.append(SurgeController(**self._surge_args))
            taus.insert(0, self._surges[k].update(float(o[_U] * SCALES[_U]), self.env.dt))
        return taus

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        batch = o.reshape(-1, o.shape[-1])
        taus = np.array([self._torques(row, k) for k, row in enumerate(batch)])
        a = np.clip(2.0 * (taus - self.lo) / (self.hi - self.lo) - 1.0, -1.0, 1.0)
        a = a.astype(np.float32)
        return a if o.ndim > 1 else a[0]

    def predict(
        self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:  # fmt: skip
        if episode_start is not None and np.all(episode_start):
            self.reset()
        return self(obs), None


class FLCPolicy(ControllerPolicy):
    """The project's Takagi-Sugeno FLC (calibrated presets unless given): the strong baseline."""

    name = "flc"

    def __init__(
        self,
        env: gym.Env,
        pitch: FuzzyController | None = None,
        yaw: FuzzyController | None = None,
    ):
        super().__init__(
            env,
            pitch or FuzzyController.calibrated_pitch(),
            yaw or FuzzyController.calibrated_yaw(),
        )


class PDPolicy(ControllerPolicy):
    """The paper's PD (Kp 7000, Kd 346 / 155.25, saturated at 200 N m) unless given."""

    name = "pd"

    def __init__(
        self, env: gym.Env, pitch: PDController | None = None, yaw: PDController | None = None
    ):
        super().__init__(env, pitch or PDController.paper_pitch(), yaw or PDController.paper_yaw())


class RandomPolicy:
    """Uniform random actions from the action space, seeded."""

    name = "random"

    def __init__(self, env: gym.Env, seed: int | None = 0):
        self.space = env.action_space
        self.space.seed(seed)

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs)
        if o.ndim > 1:
            return np.stack([self.space.sample() for _ in range(len(o))])
        return self.space.sample()

    def predict(self, obs: np.ndarray, *args: Any, **kwargs: Any) -> tuple[np.ndarray, None]:
        return self(obs), None


POLICIES: dict[str, type] = {"flc": FLCPolicy, "pd": PDPolicy, "random": RandomPolicy}
