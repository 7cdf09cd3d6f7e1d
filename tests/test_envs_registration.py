"""`gymnasium.make("uuv_mujoco/...")` right after pip install, with no import of ours."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("gymnasium")


def test_make_and_check_env_work_in_a_fresh_interpreter_without_warnings(tmp_path) -> None:
    code = (
        "import gymnasium as g\n"
        "e = g.make('uuv_mujoco/WaypointTracking-v0')\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "check_env(e.unwrapped)\n"
        "print(e.spec.id, e.spec.max_episode_steps)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["uuv_mujoco/WaypointTracking-v0", "2000"]


def test_the_startup_hook_imports_nothing_heavy() -> None:
    code = (
        "import sys, uuv_mujoco_gym\n"
        "assert 'uuv_mujoco' not in sys.modules and 'mujoco' not in sys.modules\n"
        "assert 'gymnasium' not in sys.modules\n"
        "import gymnasium\n"
        "assert 'uuv_mujoco/ObstacleMission-v0' in gymnasium.registry\n"
        "assert 'uuv_mujoco' not in sys.modules  # string entry points: imported by make\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
