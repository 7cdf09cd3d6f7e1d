"""The uuv.hydrodynamics engine plugin against the Python kernels it replaces (the oracle)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mujoco import rollout

from uuv_mujoco import frames, plugin_library
from uuv_mujoco.paths import uuv_xml
from uuv_mujoco.vehicle import callbacks
from uuv_mujoco.vehicle.kernels import make_kernel_6dof
from uuv_mujoco.vehicle.model import VehicleConfig, read_params_from_spec
from uuv_mujoco.vehicle.simulator import Simulator

ROOT = Path(__file__).resolve().parents[1]
CASES = [(5, "literal"), (5, "stable"), (6, "stable"), (6, "literal")]
_PAIRS: dict[tuple[int, str], tuple[Simulator, Simulator]] = {}


def pair(dof: int, restoring: str) -> tuple[Simulator, Simulator]:
    if (dof, restoring) not in _PAIRS:
        make = {"dof": dof, "restoring": restoring}
        _PAIRS[dof, restoring] = (
            Simulator(VehicleConfig(**make, backend="plugin")),  # type: ignore[arg-type]
            Simulator(VehicleConfig(**make, backend="python")),  # type: ignore[arg-type]
        )
    return _PAIRS[dof, restoring]


def put_state(sim: Simulator, pos, euler, nu, current, external, surge: float) -> None:
    phi, theta, psi = euler
    sim.reset(pos, theta=theta, psi=psi, phi=phi if sim.dof == 6 else 0.0, body_velocity=nu)
    sim.set_current(current)
    sim.set_external_force(external)
    sim.data.ctrl[sim.actuator_ids[0]] = surge
    sim.forward()


f = st.floats
state = st.tuples(
    st.tuples(f(-50, 50), f(-50, 50), f(0, 30)),
    st.tuples(f(-0.6, 0.6), f(-1.4, 1.4), f(-7, 7)),
    st.tuples(*[f(-4, 4)] * 3, *[f(-2, 2)] * 3),
    st.tuples(*[f(-2, 2)] * 3),
    st.tuples(*[f(-300, 300)] * 3),
    f(-1200, 1200),
)


@pytest.mark.parametrize(("dof", "restoring"), CASES)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(s=state)
def test_plugin_forces_equal_the_python_kernels(dof: int, restoring: str, s) -> None:
    plug, py = pair(dof, restoring)
    for sim in (plug, py):
        put_state(sim, *s)
    a, b = plug.data.qfrc_passive, py.data.qfrc_passive
    scale = max(1.0, float(np.max(np.abs(b))))
    assert np.max(np.abs(a - b)) <= 1e-12 * scale, (a, b)
    assert np.any(b != 0.0)  # buoyancy at the very least


def test_plain_mjcf_without_armature_matches_the_kernel_given_its_armature() -> None:
    # Plain uuv.xml (free joint, no armature): all added mass, surge too, is closed form.
    model = mujoco.MjModel.from_xml_path(str(uuv_xml()))
    data = mujoco.MjData(model)
    params = read_params_from_spec(mujoco.MjSpec.from_file(str(uuv_xml())), VehicleConfig(dof=6))
    oracle = mujoco.MjData(model)
    out = np.zeros(model.nv)
    current, external = [0.3, -0.2, 0.1], [0.0, 0.0, 0.0]
    surge = model.actuator("surge_force").id
    g = float(np.linalg.norm(model.opt.gravity))  # uuv.xml sets none: MuJoCo's 9.81
    kernel = make_kernel_6dof(
        params, g, memoryview(oracle.qpos), memoryview(oracle.qvel), memoryview(out),
        lambda: min(max(float(oracle.ctrl[surge]), -800.0), 800.0), current, external,
        armature=0.0,
    )  # fmt: skip
    rng = np.random.default_rng(3)
    adr = model.plugin_stateadr[0]
    for _ in range(200):
        data.qpos[:3] = rng.uniform(-9, 9, 3)
        data.qpos[3:7] = frames.quat_mj_from_euler(*rng.uniform(-1.2, 1.2, 3))
        data.qvel[:] = rng.uniform(-2, 2, 6)
        data.ctrl[surge] = rng.uniform(-900, 900)
        oracle.qpos[:], oracle.qvel[:], oracle.ctrl[:] = data.qpos, data.qvel, data.ctrl
        data.plugin_state[adr : adr + 3] = current
        mujoco.mj_forward(model, data)
        out[:] = 0.0
        kernel()
        assert np.max(np.abs(data.qfrc_passive - out)) <= 1e-12 * max(1, np.abs(out).max())


@pytest.mark.parametrize("dof", [5, 6])
def test_60_s_open_loop_is_bit_identical_across_backends(dof: int) -> None:
    t = np.arange(6000) * 0.01
    taus = np.stack([60 + 40 * np.sin(0.1 * t), 5 * np.sin(0.8 * t), 20 * np.sin(0.3 * t)], 1)
    runs = []
    for backend in ("plugin", "python"):
        with Simulator(VehicleConfig(dof=dof, backend=backend), current_ned=(0.2, -0.1, 0.0)) as s:  # type: ignore[arg-type]
            s.reset((0, 0, 5))
            for tau in taus:
                s.step(*tau)
            runs.append(np.array(s.data.qpos))
    assert np.array_equal(runs[0], runs[1]), runs[0] - runs[1]


def test_the_default_path_never_installs_a_global_callback(monkeypatch) -> None:
    def refuse(_fn) -> None:
        raise AssertionError("a process-global mjcb_passive was installed")

    monkeypatch.setattr(mujoco, "set_mjcb_passive", refuse)
    registered = callbacks.active_count()
    with Simulator(VehicleConfig(dof=6)) as sim:
        assert sim.hydro.name == "plugin"
        sim.reset((0, 0, 5))
        for _ in range(100):
            sim.step(100.0, 1.0, 2.0)
        assert callbacks.active_count() == registered
    assert mujoco.get_mjcb_passive() is None


def test_the_current_is_per_mjdata_state() -> None:
    model = mujoco.MjModel.from_xml_path(str(uuv_xml()))
    still, drifting = mujoco.MjData(model), mujoco.MjData(model)
    adr = model.plugin_stateadr[0]
    for d in (still, drifting):
        d.qpos[2] = -5.0
    drifting.plugin_state[adr : adr + 3] = (0.0, 0.5, 0.0)  # 0.5 m/s to the east (NED)
    for _ in range(1000):
        mujoco.mj_step(model, still)
        mujoco.mj_step(model, drifting)
    assert np.allclose(still.qpos[:3], (0, 0, -5), atol=1e-9)
    # East is MuJoCo's -y: the hull drifts with the water, approaching its speed.
    assert drifting.qpos[1] < -2.0 and -0.5 < drifting.qvel[1] < -0.3
    mujoco.mj_resetData(model, drifting)
    assert np.all(drifting.plugin_state[adr : adr + 3] == 0.0)  # reset restores the config


def test_rollout_threads_are_bit_identical_to_sequential_stepping() -> None:
    model = mujoco.MjModel.from_xml_path(str(uuv_xml()))
    n, steps = 6, 300
    rng = np.random.default_rng(0)
    datas = [mujoco.MjData(model) for _ in range(n)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(model, spec)
    init = np.zeros((n, size))
    adr = model.plugin_stateadr[0]
    for i, d in enumerate(datas):
        d.qpos[2] = -5.0
        d.plugin_state[adr : adr + 3] = rng.uniform(-0.5, 0.5, 3)
        mujoco.mj_getState(model, d, init[i], spec)
    ctrl = rng.uniform(-100, 100, (n, steps, model.nu))
    outs = []
    for nthread in (1, 2):
        with rollout.Rollout(nthread=nthread) as r:
            state, _ = r.rollout([model] * n, datas[:nthread], init, ctrl)
        outs.append(state)
    seq = np.zeros_like(outs[0])
    d = mujoco.MjData(model)
    for i in range(n):
        mujoco.mj_setState(model, d, init[i], spec)
        for k in range(steps):
            d.ctrl[:] = ctrl[i, k]
            mujoco.mj_step(model, d)
            mujoco.mj_getState(model, d, seq[i, k], spec)
    assert np.array_equal(outs[0], seq) and np.array_equal(outs[1], seq)


def test_init_errors_name_the_plugin_and_the_problem() -> None:
    spec = mujoco.MjSpec.from_file(str(uuv_xml()))
    spec.delete(spec.numeric("hydro_volume"))
    with pytest.raises(ValueError, match=r"uuv\.hydrodynamics: the model has no numeric 'hydro_v"):
        spec.compile()
    spec = mujoco.MjSpec.from_file(str(uuv_xml()))
    spec.body("hull").inertia = [3.2, 40.0, 40.0]  # the rotational added inertia left out
    with pytest.raises(ValueError, match=r"must already include the rotational added inertia"):
        spec.compile()


def test_plugin_library_path_is_loadable_by_mujoco() -> None:
    path = plugin_library()
    assert path.is_file() and path.name == "libuuv_hydrodynamics.so"
    code = (
        "import mujoco\n"
        f"m = mujoco.MjModel.from_xml_path({str(uuv_xml())!r})\n"
        "assert m.nplugin == 1\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_the_reuse_example_floats_and_reaches_the_drag_limited_speed(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "reuse_in_your_scene.py")],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rest, surge = proc.stdout.splitlines()[:2]
    assert rest.endswith("ok") and surge.endswith("ok")
    u = float(surge.split("u = ")[1].split()[0])
    assert u == pytest.approx((-70 + math.sqrt(70**2 + 4e4)) / 200, rel=5e-3)


@pytest.mark.parametrize("text", ["nan", "inf", "-inf"])
def test_non_finite_coefficients_and_current_are_refused_at_load(text: str) -> None:
    # strtod takes "nan" and "inf", and NaN < 0 is false: both checks must be explicit.
    xml = uuv_xml().read_text()
    bad = xml.replace(
        'name="hydro_damping_linear" data="70 ', f'name="hydro_damping_linear" data="{text} '
    )
    assert bad != xml
    with pytest.raises(ValueError, match=r"numeric 'hydro_damping_linear'\[0\] = .* not a finite"):
        mujoco.MjModel.from_xml_string(bad, _assets())
    spec = mujoco.MjSpec.from_file(str(uuv_xml()))
    spec.plugins[0].config = {"current": f"0 {text} 0"}
    with pytest.raises(ValueError, match=r"current='0 .*', expected three finite numbers"):
        spec.compile()
    spec = mujoco.MjSpec.from_file(str(uuv_xml()))
    spec.numeric("hydro_volume").data = [float(text)]
    with pytest.raises(ValueError, match=r"numeric 'hydro_volume'\[0\]"):
        spec.compile()


def _assets() -> dict[str, bytes]:
    d = uuv_xml().parent / "assets"
    return {p.name: p.read_bytes() for p in d.iterdir()}
