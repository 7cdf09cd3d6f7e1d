"""The mission log: one preallocated float array, one row per control step."""

from __future__ import annotations

import numpy as np

# cross_track_h/_v: signed cross-track errors of the active segment (+ starboard, + below);
# current_*: the water velocity (NED) the vehicle met at this step.
COLUMNS = (
    "t", "x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r",
    "tau1", "tau5", "tau6", "phi", "p", "psi_d", "theta_d", "waypoint", "cross_track",
    "cross_track_h", "cross_track_v", "current_n", "current_e", "current_d",
)  # fmt: skip
INDEX = {name: i for i, name in enumerate(COLUMNS)}
# On fins (the REMUS), after COLUMNS: the allocation's commands for the row's tau1, tau5,
# tau6 (rudder and stern planes [rad], shaft [rpm]; on the last row what they would command)
# and the actuators' actual states at the row's time (their activations, after the servo lag).
FIN_COLUMNS = ("rudder_cmd", "stern_cmd", "rpm_cmd", "rudder", "stern", "rpm")


class MissionLog:
    """Rows are written in place; ``data`` is a view of the rows written so far."""

    def __init__(self, capacity: int, columns: tuple[str, ...] = COLUMNS):
        self.columns = tuple(columns)
        self.index = INDEX if self.columns == COLUMNS else {c: i for i, c in enumerate(columns)}
        self._buf = np.zeros((capacity, len(self.columns)))
        self.n = 0

    def append(self, row: tuple[float, ...]) -> None:
        self._buf[self.n] = row
        self.n += 1

    @property
    def data(self) -> np.ndarray:
        return self._buf[: self.n]

    def column(self, name: str) -> np.ndarray:
        return self._buf[: self.n, self.index[name]]

    def set_last(self, start: int, values: tuple[float, ...]) -> None:
        """Write ``values`` into the last row written, from column ``start`` on."""
        self._buf[self.n - 1, start : start + len(values)] = values

    @property
    def capacity(self) -> int:
        return self._buf.shape[0]
