"""The forward-looking sonar as an observation: ``ObstacleMission-v0(observe="sonar")``.

The same fan as a mission's (``perception.sonar``: ``mj_multiRay`` from the ``sonar`` site,
cast from the true pose, with range noise and dropouts), read as beams_h x beams_v ranges
divided by the maximum range, azimuth-major (``perception.sonar.fan_directions``); a beam
without a return within range is 1.0 ("nothing within range"). A ping is taken at the reset
and then at the env step at which ``1 / rate_hz`` has passed since the last one (counted in
control steps, so no float drift); between pings the last ranges are held. The noise draws
come from a generator seeded from the env's ``np_random`` at each reset, so the same seed and
actions give the same observations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from .. import frames
from ..perception.config import SonarConfig
from ..perception.sonar import Sonar

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..vehicle.simulator import VehicleState
    from .world import World

# Coarser than a mission's 64 x 8 fan: 64 inputs, and a cast of 64 rays costs ~0.05 ms.
RL_BEAMS = {"beams_h": 16, "beams_v": 4}
SONAR_SITE = "sonar"


def sonar_config(value: SonarConfig | Mapping[str, Any] | None) -> SonarConfig:
    """The env's ``sonar`` argument: None (perception/config.py's defaults at 16 x 4 beams),
    a dict of ``SonarConfig`` fields over those, or a ``SonarConfig``."""
    if isinstance(value, SonarConfig):
        return value
    if value is not None and not isinstance(value, Mapping):
        raise ValueError(f"sonar: needs a dict of SonarConfig fields, got {value!r}")
    fields = {f.name for f in dataclasses.fields(SonarConfig)}
    given = dict(value or {})
    unknown = sorted(set(given) - fields)
    if unknown:
        raise ValueError(f"sonar: unknown key(s) {', '.join(map(repr, unknown))}")
    if "range" in given and not isinstance(given["range"], tuple):
        given["range"] = tuple(given["range"])
    try:
        return SonarConfig(**{**RL_BEAMS, **given})
    except (TypeError, ValueError) as exc:
        raise ValueError(f"sonar: {exc}") from None


def scenario_sonar(scenario: Scenario) -> SonarConfig | None:
    """The scenario file's own ``[perception] sonar``, if it has one."""
    table = (scenario.document or {}).get("perception")
    if isinstance(table, Mapping) and "sonar" in table:
        return scenario.perception.sonar
    return None


class SonarObserver:
    """The sonar of one env: ``begin`` at each reset, ``observe`` at each step."""

    def __init__(self, config: SonarConfig, explicit: bool):
        self.default, self.explicit = config, explicit
        self.size = config.n_beams
        self.config = config
        self._sonar: Sonar | None = None
        self._held = np.ones(self.size, dtype=np.float32)
        self._last_ping = 0
        self._every = 1

    def begin(self, world: World, seed: int) -> None:
        """A new episode in ``world``: the sonar on its simulator, seeded by ``seed``."""
        cfg = self.default
        own = None if self.explicit else scenario_sonar(world.scenario)
        if own is not None:
            if own.n_beams != self.size:
                d = self.default
                raise ValueError(
                    f"sonar: the scenario's [perception] sonar has {own.beams_h} x "
                    f"{own.beams_v} beams, the observation {d.beams_h} x {d.beams_v}; make the "
                    f"env with sonar={{'beams_h': {own.beams_h}, 'beams_v': {own.beams_v}}}"
                )
            cfg = own
        self.config = cfg
        sim = world.sim
        site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, SONAR_SITE)
        if site < 0:
            raise ValueError("sonar: the vehicle's MJCF has no 'sonar' site")
        rng = np.random.default_rng(seed)
        self._sonar = Sonar(sim.model, sim.data, sim.hull_id, site, cfg, rng)
        self._every = max(1, round(1.0 / (cfg.rate_hz * sim.control_dt)))
        self._last_ping = -self._every  # the reset pings

    def observe(self, s: VehicleState, control_step: int) -> np.ndarray:
        """The ranges (a new float32 array) at ``control_step`` of the episode, state ``s``."""
        assert self._sonar is not None, "begin() first"
        if control_step - self._last_ping >= self._every:
            self._last_ping = control_step
            R = frames.rotation_ned_from_euler(s.phi, s.theta, s.psi)
            scan = self._sonar.scan(R, np.array([s.x, s.y, s.z]))
            r = np.nan_to_num(scan.ranges / self.config.range[1], nan=1.0)
            self._held = np.clip(r, 0.0, 1.0).astype(np.float32)
        return self._held.copy()
