"""Perception: a forward-looking sonar, an occupancy map built while flying, and the
replanning that the map drives.

``config`` is plain Python (the scenario loader imports it); ``sonar`` casts with MuJoCo;
``occupancy`` and ``replanning`` are numpy and the planner only.
"""

from .config import PerceptionConfig, SonarConfig

__all__ = ["PerceptionConfig", "SonarConfig"]
