"""The batched controllers and guidance (control/*_batch.py) against their scalar objects.

Every test builds N = 16 random scalar objects, flies them through a closed loop driven by the
*scalar* outputs (the independent reference), and asks the batch for the same step: each
vehicle's value must be the scalar value to the last bit (the float64 bit patterns compared,
so -0.0 vs 0.0 counts; NaN equals NaN).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import FilteredDifference, FuzzyController, LOSGuidance, PDController, wrap_angle
from control.batch_math import hypot_like_math, square_like_pow, wrap_angle_like_math
from control.batched import (
    AttitudeBatch,
    FilteredDifferenceBatch,
    FuzzyBatch,
    LOSBatch,
    PDBatch,
    SurgeBatch,
    benchmark_batch_us,
)
from control.fuzzy import OUTPUT_LABELS
from control.surge import SurgeController

N = 16
STEPS = 300
BELOW_MINUS_PI = float(np.nextafter(-math.pi, -math.inf))  # wraps to -pi, not +pi
LOS_FIELDS = (
    "psi_d",
    "theta_d",
    "waypoint_index",
    "done",
    "cross_track_error",
    "cross_track_horizontal",
    "cross_track_vertical",
    "beta_hat",
    "alpha_hat",
)


def assert_bits(batched: np.ndarray, reference: np.ndarray, what: str) -> None:
    b = np.asarray(batched)
    r = np.asarray(reference)
    assert b.shape == r.shape, what
    if r.dtype.kind != "f":
        np.testing.assert_array_equal(b, r, err_msg=what)
        return
    assert b.dtype == np.float64, what
    both_nan = np.isnan(b) & np.isnan(r)
    np.testing.assert_array_equal(
        np.where(both_nan, 0, b.view(np.int64)),
        np.where(both_nan, 0, r.view(np.int64)),
        err_msg=what,
    )


def _random_flc(rng: np.random.Generator, shape: str | None = None) -> FuzzyController:
    e_c = np.cumsum(rng.uniform(0.2, 2.0, 5))
    de_c = np.cumsum(rng.uniform(0.2, 2.0, 5))
    return FuzzyController(
        singletons=rng.uniform(-300.0, 300.0, 7),
        gain_e=1.0 if rng.random() < 0.25 else rng.uniform(0.5, 20.0),
        gain_de=rng.uniform(0.5, 8.0),
        e_centers=e_c - (0.0 if rng.random() < 0.2 else e_c[2]),  # some with c0 = 0.2.., c2 = 0
        de_centers=de_c - de_c[2],
        shape=shape or str(rng.choice(["triangle", "gaussian"])),
        tnorm=str(rng.choice(["product", "min"])),
        output_limit=rng.uniform(50.0, 250.0),
        wrap_error=bool(rng.random() < 0.5),
        rules=[[OUTPUT_LABELS[i] for i in rng.integers(0, 7, 5)] for _ in range(5)],
    )


def _random_pd(rng: np.random.Generator) -> PDController:
    return PDController(rng.uniform(0, 2e4), rng.uniform(0, 3e3), rng.uniform(50, 250),
                        wrap_error=bool(rng.random() < 0.5))  # fmt: skip


def _fly_attitude(controllers: list, batch, rng: np.random.Generator) -> int:
    """1-DOF closed loop J w' = tau - D w driven by the scalar torques; returns #saturated."""
    n = len(controllers)
    angle = rng.uniform(-3.0, 3.0, n)
    rate = rng.normal(0.0, 0.5, n)
    saturated = 0
    for t in range(STEPS):
        if t % 60 == 0:  # set-point steps, some beyond +-pi (the wrap branch)
            target = rng.uniform(-4.0, 4.0, n)
        error = target - angle
        error_rate = -rate
        ref = np.array(
            [
                c(float(e), float(de))
                for c, e, de in zip(controllers, error, error_rate, strict=True)
            ]
        )
        assert_bits(batch(error, error_rate), ref, f"step {t}")
        limit = np.array(
            [c._lim if isinstance(c, FuzzyController) else c.limit for c in controllers]
        )
        saturated += int(np.count_nonzero(np.abs(ref) == limit))
        rate = rate + 0.05 * (ref - 50.0 * rate) / 80.0
        angle = angle + 0.05 * rate
    return saturated


def test_fuzzy_batch_matches_each_scalar_flc_in_a_closed_loop() -> None:
    rng = np.random.default_rng(1)
    flcs = [_random_flc(rng) for _ in range(N)]
    kinds = {(c.params.shape, c.params.tnorm) for c in flcs}
    assert len(kinds) == 4 and any(c.params.wrap_error for c in flcs)  # the mix is exercised
    assert _fly_attitude(flcs, FuzzyBatch.from_controllers(flcs), rng) > 0


@pytest.mark.parametrize("shape", ["triangle", "gaussian"])
def test_fuzzy_batch_on_centres_shoulders_zeros_and_nan(shape: str) -> None:
    rng = np.random.default_rng(2)
    flcs = [_random_flc(rng, shape) for _ in range(N)]
    batch = FuzzyBatch.from_controllers(flcs)
    cases = []
    for c in flcs:  # inputs that land exactly on the centres (gain_e = 1 vehicles hit them)
        cases.append(
            [v / c.params.gain_e for v in c.params.e_centers]
            + [0.0, -0.0, math.nan, 50.0, -50.0, BELOW_MINUS_PI]
        )
    e_cases = np.array(cases)
    de_cases = rng.permutation(e_cases.T).T
    for m in range(e_cases.shape[1]):
        for de in (de_cases[:, m], np.full(N, -0.0), np.full(N, 1e3), np.full(N, math.nan)):
            e = e_cases[:, m]
            ref = [c(float(x), float(y)) for c, x, y in zip(flcs, e, de, strict=True)]
            assert_bits(batch(e, de), np.array(ref), f"case {m}")


def test_pd_and_mixed_attitude_batches_match_in_a_closed_loop() -> None:
    rng = np.random.default_rng(3)
    pds = [_random_pd(rng) for _ in range(N)]
    assert _fly_attitude(pds, PDBatch.from_controllers(pds), rng) > 0
    mixed = [_random_flc(rng) if k % 3 else _random_pd(rng) for k in range(N)]
    batch = AttitudeBatch.from_controllers(mixed)
    assert batch.flc_index.size and batch.pd_index.size
    assert _fly_attitude(mixed, batch, rng) > 0


def random_surges(rng: np.random.Generator, n: int) -> list[SurgeController]:
    """n surge loops with random gains, limits and set points (some saturate)."""
    return [
        SurgeController(u_d=rng.uniform(-0.5, 2.0), kp=rng.uniform(0, 800), ki=rng.uniform(0, 400),
                        tau_min=-rng.uniform(30, 800), tau_max=rng.uniform(30, 800),
                        xu=rng.uniform(0, 100), xuu=rng.uniform(0, 150))
        for _ in range(n)
    ]  # fmt: skip


def test_surge_batch_matches_with_saturation_and_set_point_changes() -> None:
    rng = np.random.default_rng(4)
    surges = random_surges(rng, N)
    batch = SurgeBatch.from_controllers(surges)
    u = rng.uniform(-0.5, 2.0, N)
    at_max = at_min = 0
    for t in range(STEPS):
        if t == 150:  # the mission's hover: some vehicles' set point changes mid-run
            for k in range(0, N, 3):
                surges[k].u_d = batch.u_d[k] = 0.0
        dt = 0.05 if t % 2 else rng.uniform(0.01, 0.2, N)
        dts = np.broadcast_to(dt, (N,))
        ref = np.array(
            [s.update(float(x), float(h)) for s, x, h in zip(surges, u, dts, strict=True)]
        )
        assert_bits(batch.update(u, dt), ref, f"tau1, step {t}")
        assert_bits(batch.integral, np.array([s.integral for s in surges]), f"integral, step {t}")
        at_max += int(np.count_nonzero(ref == [s.tau_max for s in surges]))
        at_min += int(np.count_nonzero(ref == [s.tau_min for s in surges]))
        u = u + 0.05 * (ref - 70.0 * u - 100.0 * np.abs(u) * u) / 215.0 + rng.normal(0, 0.05, N)
    assert at_max > 0 and at_min > 0  # both anti-windup branches were taken


def test_filtered_difference_batch_matches() -> None:
    rng = np.random.default_rng(5)
    filters = [FilteredDifference(rng.uniform(0, 0.5), wrap=bool(k % 2)) for k in range(N)]
    batch = FilteredDifferenceBatch.from_filters(filters)
    x = rng.uniform(-3, 3, N)
    for t in range(STEPS):
        dt = 0.02 if t % 2 else rng.uniform(0.005, 0.1, N)
        dts = np.broadcast_to(dt, (N,))
        ref = np.array(
            [f.update(float(v), float(h)) for f, v, h in zip(filters, x, dts, strict=True)]
        )
        assert_bits(batch.update(x, dt), ref, f"step {t}")
        x = x + rng.normal(0, 1.0, N)  # jumps across +-pi for the wrapping filters


def _random_guidance(rng: np.random.Generator) -> LOSGuidance:
    """1-8 waypoints, some legs vertical or of zero length; every option drawn at random."""
    start = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(0, 30)])
    points = [start]
    for _ in range(int(rng.integers(1, 9))):
        kind = rng.random()
        if kind < 0.1 and len(points) > 1:
            leg = np.array([0.0, 0.0, rng.choice([-1.0, 1.0]) * rng.uniform(5, 15)])
        elif kind < 0.15 and len(points) > 1:
            leg = np.zeros(3)
        else:
            a, length = rng.uniform(-math.pi, math.pi), rng.uniform(8, 40)
            leg = np.array([length * math.cos(a), length * math.sin(a), rng.uniform(-8, 8)])
        points.append(points[-1] + leg)
    mode = "point" if rng.random() < 0.3 else "lookahead"
    law = "los" if mode == "point" else str(rng.choice(["los", "ilos", "alos"]))
    options: dict = {}
    if law != "los":
        options = {"beta_max": rng.uniform(0.1, 1.2), "alpha_max": rng.uniform(0.1, 1.2),
                   "on_switch": str(rng.choice(["project", "keep", "reset"])),
                   "design_speed": rng.uniform(0.3, 2.0)}  # fmt: skip
        if rng.random() < 0.5:
            options |= {
                "sigma": rng.uniform(0.05, 1),
                "sigma_vertical": rng.uniform(0.05, 1),
                "gamma": rng.uniform(1e-3, 0.1),
                "gamma_vertical": rng.uniform(1e-3, 0.1),
            }
    return LOSGuidance(
        np.array(points[1:]), acceptance_radius=rng.uniform(1, 5), mode=mode,
        lookahead=rng.uniform(2, 15), switch_on_pass=bool(rng.random() < 0.7),
        start=tuple(start) if rng.random() < 0.5 else None, law=law, dt=rng.uniform(0.05, 0.5),
        lookahead_vertical=None if rng.random() < 0.5 else rng.uniform(2, 15),
        goal_on_pass=bool(rng.random() < 0.3), **options,
    )  # fmt: skip


def _fly_los(guidances: list[LOSGuidance], batch: LOSBatch, positions: np.ndarray,
             rng: np.random.Generator, steps: int) -> dict[str, int]:  # fmt: skip
    """Vehicles steered by the scalar commands at 0.5-3 m/s in a current, with noise."""
    n = len(guidances)
    speed = rng.uniform(0.5, 3.0, n)
    current = rng.normal(0.0, 0.3, (n, 3))
    seen = dict.fromkeys(("some_done", "switches", "law_switches", "point_aim", "vertical"), 0)
    for t in range(steps):
        dt = (None, 0.2, rng.uniform(0.05, 0.5, n))[t % 3]  # own dt, one for all, one each
        before = [g.index for g in guidances]
        ref = [g.update(positions[k], None if dt is None else float(np.broadcast_to(dt, (n,))[k]))
               for k, g in enumerate(guidances)]  # fmt: skip
        cmd = batch.update(positions, dt)
        for name in LOS_FIELDS:
            assert_bits(
                getattr(cmd, name), np.array([getattr(c, name) for c in ref]), f"{name} {t}"
            )
        assert_bits(batch.law_state, np.array([g.law_state for g in guidances]), f"state {t}")
        assert cmd.vehicle(3) == ref[3]
        done = np.array([c.done for c in ref])
        seen["some_done"] += bool(done.any() and not done.all())
        for k, g in enumerate(guidances):
            moved = g.index - before[k]
            seen["switches"] += moved
            seen["law_switches"] += moved * (g.law != "los" and any(g.law_state))
            w = g.waypoints
            if not ref[k].done and g.index > 0:
                seen["vertical"] += w[g.index][:2] == w[g.index - 1][:2]
            seen["point_aim"] += g.mode == "point" and not ref[k].done
            c = ref[k]
            ct = math.cos(c.theta_d)
            heading = np.array(
                [ct * math.cos(c.psi_d), ct * math.sin(c.psi_d), -math.sin(c.theta_d)]
            )
            positions[k] += speed[k] * heading + current[k] + rng.normal(0.0, 0.3, 3)
    return seen


def test_los_batch_matches_each_guidance_along_random_walks() -> None:
    rng = np.random.default_rng(6)
    guidances = [_random_guidance(rng) for _ in range(N)]
    assert {g.law for g in guidances} == {"los", "ilos", "alos"}
    assert {g.mode for g in guidances} == {"point", "lookahead"}
    batch = LOSBatch.from_guidances(guidances)
    positions = np.array([g.waypoints[0] for g in guidances]) + rng.normal(0, 15, (N, 3))
    seen = _fly_los(guidances, batch, positions, rng, STEPS + 100)
    # The walk exercised what it claims: switches (with carried law states), vehicles done
    # while others fly on, point aims and vertical legs.
    assert seen["switches"] >= N and seen["law_switches"] > 0, seen
    assert seen["some_done"] > 50 and seen["point_aim"] > 0 and seen["vertical"] > 0, seen
    assert any(g.done for g in guidances) and not all(g.done for g in guidances)
    assert np.count_nonzero(batch.law_state) >= 4


def test_los_batch_takes_over_mid_flight_and_resets_like_the_scalars() -> None:
    rng = np.random.default_rng(7)
    guidances = [_random_guidance(rng) for _ in range(N)]
    positions = np.array([g.waypoints[0] for g in guidances]) + rng.normal(0, 15, (N, 3))
    _fly_los(guidances, LOSBatch.from_guidances(guidances), positions, rng, 60)
    batch = LOSBatch.from_guidances(guidances)  # the current indices, states and segments
    assert_bits(batch.law_state, np.array([g.law_state for g in guidances]), "copied state")
    _fly_los(guidances, batch, positions, rng, 60)
    batch.reset()
    for g in guidances:
        g.reset()
    positions = np.array([g.waypoints[0] for g in guidances]) + rng.normal(0, 15, (N, 3))
    _fly_los(guidances, batch, positions, rng, 60)


def test_hypot_wrap_and_square_helpers_match_math() -> None:
    rng = np.random.default_rng(8)
    m = 100_000
    x = rng.standard_normal(m) * 10.0 ** rng.integers(-8, 8, m)
    y = rng.standard_normal(m) * 10.0 ** rng.integers(-8, 8, m)
    special = np.array([0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, 1e-310, 1e308, 3.0])
    x = np.concatenate([x, np.repeat(special, special.size)])
    y = np.concatenate([y, np.tile(special, special.size)])
    ref = np.array([math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)])
    assert_bits(hypot_like_math(x, y), ref, "hypot")
    # nextafter(-pi, -inf): fmod twice gives -pi, np.mod (the array wrap_angle) gives +pi.
    below = np.nextafter(-math.pi, -math.inf)
    w = np.concatenate([rng.uniform(-40, 40, m), [math.pi, -math.pi, 3 * math.pi, -0.0, below]])
    assert_bits(wrap_angle_like_math(w), np.array([wrap_angle(v) for v in w.tolist()]), "wrap")
    assert_bits(square_like_pow(x[:m]), np.array([v**2 for v in x[:m].tolist()]), "** 2")


def test_bad_input_names_the_argument() -> None:
    flc = FuzzyController.calibrated_yaw()
    cases = [
        (lambda: FuzzyBatch.from_controllers([]), r"controllers .*N = 0"),
        (lambda: PDBatch.from_controllers([]), r"controllers .*N = 0"),
        (lambda: AttitudeBatch.from_controllers([]), r"controllers .*N = 0"),
        (lambda: SurgeBatch.from_controllers([]), r"controllers .*N = 0"),
        (lambda: LOSBatch.from_guidances([]), r"guidances .*N = 0"),
        (lambda: FilteredDifferenceBatch.from_filters([]), r"filters .*N = 0"),
        (lambda: FuzzyBatch.from_controllers([flc, PDController.paper_yaw()]), r"controllers\[1\]"),
        (lambda: FuzzyBatch.from_controllers([flc] * 3)(np.zeros(2), np.zeros(3)), r"^error must"),
        (lambda: FuzzyBatch.from_controllers([flc] * 3)(np.zeros(3), np.zeros(4)), r"^error_rate"),
        (
            lambda: PDBatch.from_controllers([PDController.paper_yaw()])(np.zeros(2), [0.0]),
            r"^error",
        ),
        (lambda: AttitudeBatch.from_controllers([flc] * 2)([0.0], [0.0, 0.0]), r"^error must"),
        (
            lambda: SurgeBatch.from_controllers([SurgeController()] * 2).update([1.0], 0.1),
            r"^u must",
        ),
        (
            lambda: SurgeBatch.from_controllers([SurgeController()] * 2).update([1.0, 1], [0.1]),
            r"^dt",
        ),
        (lambda: SurgeBatch.from_controllers([SurgeController()]).update([1.0], 0.0), r"^dt must"),
        (
            lambda: FilteredDifferenceBatch.from_filters([FilteredDifference()]).update(
                [1, 2], 0.1
            ),
            r"^x",
        ),
    ]
    batch = LOSBatch.from_guidances([LOSGuidance([(10.0, 0.0, 0.0)])] * 2)
    cases += [
        (lambda: batch.update(np.zeros((2, 2))), r"^positions must have shape \(2, 3\)"),
        (lambda: batch.update(np.zeros((3, 3))), r"^positions"),
        (lambda: batch.update(np.zeros((2, 3)), dt=[0.1, 0.1, 0.1]), r"^dt must have shape \(2,\)"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message):
            make()


def test_benchmark_reports_batched_and_scalar_times() -> None:
    result = benchmark_batch_us(n_vehicles=8, calls=5)
    for name in ("flc", "los", "step"):
        assert result[f"{name}_batch_us"] > 0 and result[f"{name}_scalar_us"] > 0
    with pytest.raises(ValueError, match="n_vehicles"):
        benchmark_batch_us(n_vehicles=0)
