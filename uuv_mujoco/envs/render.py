"""``render_mode="rgb_array"``: MuJoCo's offscreen renderer, a camera that follows the hull.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported (``egl`` or
``osmesa`` headless; ``glfw``, the default, needs a display). Without a working one the first
``render()`` raises ``RenderUnavailableError`` with a one-line message saying what to set.
"""

from __future__ import annotations

import math
import os
import warnings

import mujoco
import numpy as np

from .. import frames


class RenderUnavailableError(RuntimeError):
    """No OpenGL context could be made for MuJoCo's offscreen renderer."""


def _explain(exc: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "") or "glfw (default)"
    reason = " ".join(str(exc).split())[:160] or type(exc).__name__
    return (
        f"rgb_array rendering needs OpenGL and MUJOCO_GL={backend} gave none ({reason}); "
        "start Python with MUJOCO_GL=egl (libegl1) or MUJOCO_GL=osmesa (libosmesa6)"
    )


_failure: str | None = None  # the first failure of this process, never retried (see below)


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, or ``RenderUnavailableError`` (one line) when GL is missing.

    A failed attempt is remembered and not made again: MuJoCo 4.0.1 aborts the whole process
    (a C++ static initialised recursively) on a second context after a failed one.
    """
    global _failure
    if _failure is not None:
        raise RenderUnavailableError(_failure)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # glfw warns before it fails; the error says it all
            return mujoco.Renderer(model, height=height, width=width)
    except ValueError:
        raise  # a size beyond the model's offscreen buffer: the caller's mistake
    except Exception as exc:  # FatalError, ImportError, GLFWError, PyOpenGL errors, ...
        _failure = _explain(exc)
        raise RenderUnavailableError(_failure) from None


def gl_unavailable_reason() -> str | None:
    """None when offscreen rendering works in this process, else the one-line reason."""
    global _probed
    if _probed is None:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        try:
            make_renderer(model, 8, 8).close()
            _probed = True
        except RenderUnavailableError:
            _probed = False
    return None if _probed else _failure


_probed: bool | None = None


class HullCamera:
    """Renders ``data`` from behind and above the hull, turning with its heading."""

    def __init__(self, model: mujoco.MjModel, hull_id: int, height: int, width: int):
        self.model = model
        self.renderer = make_renderer(model, height, width)
        # The composed scene's translucent water surface would shade the whole workspace.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = hull_id
        self.camera.distance = 7.0
        self.camera.elevation = -20.0

    def render(self, data: mujoco.MjData, psi: float) -> np.ndarray:
        # The heading's direction in MuJoCo's world frame gives the azimuth to look along.
        ahead = frames.ned_to_mj(np.array([math.cos(psi), math.sin(psi), 0.0]))
        self.camera.azimuth = math.degrees(math.atan2(ahead[1], ahead[0]))
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()
