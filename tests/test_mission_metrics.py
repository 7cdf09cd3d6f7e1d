"""Mission metric helpers on hand-made geometry."""

from __future__ import annotations

import numpy as np

from uuv_mujoco.mission.metrics import distance_to_polyline


def test_cross_track_is_the_distance_to_the_nearest_segment() -> None:
    path = np.array([[0.0, 0, 0], [10, 0, 0], [10, 10, 0]])
    pts = np.array([[5.0, 2, 0], [12, 5, 0], [10, 0, 3], [-3, 4, 0], [10, 14, 0]])
    d = distance_to_polyline(pts, path)
    assert np.allclose(d, [2, 2, 3, 5, 4])
    assert np.allclose(distance_to_polyline(path, path), 0)
