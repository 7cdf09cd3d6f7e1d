"""Batched physics throughput: ``BatchSimulator`` (closed loop, one Python call per control
period) against open-loop ``mujoco.rollout`` on the same model and thread count, side by side
in one run (runners alternate round by round; the median rate is kept).

Also measured, for the choice of stepping: ``mujoco.rollout`` called once per control period
(closed loop, but it returns no contacts and steps its own MjData, not the simulators'), and
a Python ``ThreadPoolExecutor`` whose threads loop ``Simulator.step`` over their share.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np
from mujoco import rollout

from ..vehicle.batch import BatchSimulator
from ..vehicle.simulator import Simulator
from .bench_physics import TAU, side_by_side

START = (0.0, 0.0, 5.0)  # 5 m deep, far from the seabed: no contacts, as in bench_physics
StepCounter = Callable[[], float]  # runs once, returns the physics steps it took


def batch_physics_steps_per_s(
    n_vehicles: int = 64,
    steps: int = 300,
    rounds: int = 5,
    nthread: int = 2,
    compare: bool = False,
) -> dict[str, float | int]:
    """Physics steps/s of ``n_vehicles`` paper-scene vehicles (``Simulator()``) through
    ``BatchSimulator.step`` with constant controls, and of ``mujoco.rollout`` open loop on
    the same model, initial states and controls; ``fraction`` = batch / rollout.

    ``compare`` adds the alternatives: rollout once per step, a Python thread pool, the
    batch with ``states()`` read every step, and a plain loop of ``Simulator.step``.
    """
    if n_vehicles < 1 or steps < 1 or rounds < 1 or nthread < 1:
        raise ValueError("n_vehicles, steps, rounds and nthread must be >= 1")
    sims = [Simulator() for _ in range(n_vehicles)]
    n_sub = sims[0].n_substeps
    physics_steps = float(n_vehicles * steps * n_sub)
    ctrl = np.tile(np.array(TAU), (n_vehicles, 1))
    batch = BatchSimulator(sims, nthread=nthread)

    def reset_all() -> None:
        for sim in sims:
            sim.reset(START)

    def run_batch(read_states: bool) -> StepCounter:
        def run() -> float:
            reset_all()
            for _ in range(steps):
                batch.step(ctrl)
                if read_states:
                    batch.states()
            return physics_steps

        return run

    # rollout: the same compiled model, the simulators' reset states, the same controls.
    model = sims[0].model
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    reset_all()
    init = np.stack([_state(model, s.data, spec) for s in sims])
    control = np.zeros((n_vehicles, steps * n_sub, model.nu))
    control[..., sims[0].actuator_ids] = TAU
    pool = rollout.Rollout(nthread=nthread)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    models = [model] * n_vehicles

    def run_rollout() -> float:
        pool.rollout(models, datas, init, control)
        return physics_steps

    executor = ThreadPoolExecutor(nthread)
    runners: dict[str, StepCounter] = {
        "batch": run_batch(False),
        "rollout": run_rollout,
        "closed_loop": _closed_loop(sims, batch, steps, physics_steps),
        # The same flight through the numpy batch: the A/B of the compiled autopilot.
        "closed_loop_numpy": _closed_loop(sims, batch, steps, physics_steps, compiled=False),
    }
    if compare:
        runners |= {
            "rollout_per_step": _rollout_per_step(pool, models, datas, init, control, n_sub),
            "python_threads": _python_threads(
                sims, executor, nthread, steps, reset_all, physics_steps
            ),
            "batch_with_states": run_batch(True),
            "sequential": _sequential(sims, steps, reset_all, physics_steps),
        }
    try:
        rates = side_by_side(runners, rounds)
    finally:
        batch.close()
        pool.close()
        executor.shutdown()
        for sim in sims:
            sim.close()
    result: dict[str, float | int] = {
        "n_vehicles": n_vehicles,
        "nthread": nthread,
        "batch_steps_per_s": rates["batch"],
        "rollout_steps_per_s": rates["rollout"],
        "fraction": rates["batch"] / rates["rollout"],
        "closed_loop_steps_per_s": rates["closed_loop"],
        "closed_loop_fraction": rates["closed_loop"] / rates["rollout"],
        "closed_loop_numpy_fraction": rates["closed_loop_numpy"] / rates["rollout"],
    }
    for name in runners.keys() - {"batch", "rollout", "closed_loop"}:
        result[f"{name}_steps_per_s"] = rates[name]
    return result


def _closed_loop(
    sims: list[Simulator],
    batch: BatchSimulator,
    steps: int,
    physics_steps: float,
    compiled: bool = True,
) -> StepCounter:
    """The autopilot over arrays: every control period the states, LOS guidance, the pitch
    and yaw FLCs and the surge loop for all vehicles, then the batch step. Each vehicle flies
    its own 3D route of the paper's guidance and calibrated FLCs. ``compiled``: the autopilot
    in one call (control.autopilot_compiled, bit-identical), else the numpy batch's calls
    (control.batched; also what runs when the extension is not built)."""
    from control.autopilot_compiled import BatchAutopilot
    from control.batched import AttitudeBatch, LOSBatch, SurgeBatch
    from control.fuzzy import FuzzyController
    from control.los import LOSGuidance
    from control.surge import SurgeController

    n, dt = len(sims), sims[0].control_dt
    rng = np.random.default_rng(0)
    turns = rng.uniform(-0.8, 0.8, (n, 6)).cumsum(axis=1)
    legs = np.stack([20.0 * np.cos(turns), 20.0 * np.sin(turns), rng.uniform(-2, 2, (n, 6))], 2)
    routes = np.asarray(START) + legs.cumsum(axis=1)

    def run() -> float:
        for sim in sims:
            sim.reset(START, body_velocity=(0.5, 0, 0, 0, 0, 0))
        guidance = LOSBatch.from_guidances(
            [LOSGuidance(routes[k], mode="lookahead", start=START) for k in range(n)]
        )
        pitch = AttitudeBatch.from_controllers([FuzzyController.calibrated_pitch()] * n)
        yaw = AttitudeBatch.from_controllers([FuzzyController.calibrated_yaw()] * n)
        surge = SurgeBatch.from_controllers([SurgeController() for _ in range(n)])
        ctrl = np.zeros((n, 3))
        if compiled:
            autopilot = BatchAutopilot(guidance, pitch, yaw, surge)
            for _ in range(steps):
                batch.step(autopilot.step(batch.states(), dt), raise_on_divergence=False)
            return physics_steps
        for _ in range(steps):
            s = batch.states()
            cmd = guidance.update(s[:, 1:4])
            ctrl[:, 2] = yaw(cmd.psi_d - s[:, 6], -s[:, 12] / np.cos(s[:, 5]))
            ctrl[:, 1] = pitch(cmd.theta_d - s[:, 5], -s[:, 11])
            ctrl[:, 0] = surge.update(s[:, 7], dt)
            batch.step(ctrl, raise_on_divergence=False)
        return physics_steps

    return run


def _state(model: mujoco.MjModel, data: mujoco.MjData, spec: int) -> np.ndarray:
    out = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out


def _rollout_per_step(
    pool: rollout.Rollout,
    models: list[mujoco.MjModel],
    datas: list[mujoco.MjData],
    init: np.ndarray,
    control: np.ndarray,
    n_sub: int,
) -> StepCounter:
    """Closed loop through rollout: one call per control period, its state fed back."""

    def run() -> float:
        state = init
        for k in range(control.shape[1] // n_sub):
            out, _ = pool.rollout(models, datas, state, control[:, k * n_sub : (k + 1) * n_sub])
            state = out[:, -1]
        return float(control.shape[0] * control.shape[1])

    return run


def _python_threads(
    sims: list[Simulator],
    executor: ThreadPoolExecutor,
    nthread: int,
    steps: int,
    reset_all: Callable[[], None],
    physics_steps: float,
) -> StepCounter:
    """Option (c): nthread Python threads, each looping Simulator.step over its share."""
    shares = [sims[k::nthread] for k in range(nthread)]

    def fly(share: list[Simulator]) -> None:
        for sim in share:
            sim.step(*TAU)

    def run() -> float:
        reset_all()
        for _ in range(steps):
            list(executor.map(fly, shares))
        return physics_steps

    return run


def _sequential(
    sims: list[Simulator], steps: int, reset_all: Callable[[], None], physics_steps: float
) -> StepCounter:
    def run() -> float:
        reset_all()
        for _ in range(steps):
            for sim in sims:
                sim.step(*TAU)
        return physics_steps

    return run


if __name__ == "__main__":
    import json

    print(json.dumps(batch_physics_steps_per_s(compare=True), indent=2))
