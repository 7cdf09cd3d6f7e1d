"""``LOSBatch.set_vehicle``: one vehicle's guidance replaced mid-flight (a vector env's reset).

The reference is the scalar ``LOSGuidance`` objects themselves, flown by the closed loop of
test_control_batched (``_fly_los`` compares every field bit for bit at every step): after
swapping some vehicles for fresh random guidances, in the middle of their flight or already
part-flown, with longer and shorter waypoint lists and other laws, the batch must go on
equalling the scalars, the untouched vehicles included.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_control_batched import N, _fly_los, _random_guidance, assert_bits

from control import LOSGuidance
from control.batched import LOSBatch


def test_swapped_vehicles_fly_as_their_new_guidances() -> None:
    rng = np.random.default_rng(21)
    guidances = [_random_guidance(rng) for _ in range(N)]
    batch = LOSBatch.from_guidances(guidances)
    positions = np.array([g.waypoints[0] for g in guidances]) + rng.normal(0, 15, (N, 3))
    _fly_los(guidances, batch, positions, rng, 50)
    widths = set()
    for round_ in range(6):
        for k in rng.choice(N, size=4, replace=False).tolist():
            fresh = _random_guidance(rng)
            if round_ % 2:  # some arrive part-flown, with law states and switches behind them
                p = np.array(fresh.waypoints[0]) + rng.normal(0, 10, 3)
                for _ in range(int(rng.integers(1, 30))):
                    fresh.update(p)
                    p += rng.normal(0, 2, 3)
            widths.add(len(fresh.waypoints))
            guidances[k] = fresh
            batch.set_vehicle(k, fresh)
            positions[k] = np.array(fresh.waypoints[0]) + rng.normal(0, 15, 3)
        assert_bits(batch.law_state, np.array([g.law_state for g in guidances]), "swapped")
        _fly_los(guidances, batch, positions, rng, 40)
    # Longer lists than the batch was built with (the table re-laid) and shorter ones.
    assert max(widths) > 1 and min(widths) < max(widths)


def test_a_wider_route_re_lays_the_table_and_keeps_the_others() -> None:
    rng = np.random.default_rng(22)
    short = [LOSGuidance([(10.0, 0.0, 5.0)], mode="lookahead", start=(0.0, 0.0, 5.0))
             for _ in range(4)]  # fmt: skip
    batch = LOSBatch.from_guidances(short)
    positions = rng.normal(0, 3, (4, 3))  # _fly_los reads vehicle 3
    _fly_los(short, batch, positions, rng, 10)
    wide = LOSGuidance(rng.uniform(-30, 30, (7, 3)), mode="lookahead", law="ilos")
    short[1] = wide
    batch.set_vehicle(1, wide)
    assert batch._stride == 7 and len(batch) == 4
    _fly_los(short, batch, positions, rng, 60)


def test_bad_index_is_refused_by_name() -> None:
    batch = LOSBatch.from_guidances([LOSGuidance([(10.0, 0.0, 0.0)])] * 2)
    for k in (-1, 2, 1.0):
        with pytest.raises(ValueError, match="k: "):
            batch.set_vehicle(k, LOSGuidance([(1.0, 0.0, 0.0)]))  # type: ignore[arg-type]
