"""The ``uuv.hydrodynamics`` MuJoCo engine plugin: where its library is, and loading it.

The library (built from ``hydrodynamics.c`` by ``pip install``) registers the plugin with
libmujoco when it is loaded; with it the REMUS 100's ``uuv.fossen`` (``fossen.c``) and
``uuv.servo`` (``servo.c``). That happens at ``import mujoco`` through the ``mujoco.plugins``
entry point, and at ``import uuv_mujoco``; C/C++ programs and ``simulate`` load the path
that ``plugin_library()`` returns.

No top-level ``import mujoco`` here: the entry point imports this module while
``import mujoco`` is still running.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

PLUGIN_NAME = "uuv.hydrodynamics"
LIBRARY = "libuuv_hydrodynamics.so"
_handle: ctypes.CDLL | None = None


class PluginUnavailableError(ImportError):
    """The plugin library is missing, or was built for another MuJoCo than the one running."""


def plugin_library() -> Path:
    """Path of the plugin's shared library (next to this file, also in editable installs)."""
    path = Path(__file__).resolve().parent / LIBRARY
    if not path.is_file():
        raise PluginUnavailableError(
            f"{path} is missing: build it with `pip install .` (or `pip install -e .`)"
        )
    return path


def load() -> ctypes.CDLL:
    """Load the library once, so that MJCF declaring ``uuv.hydrodynamics`` compiles."""
    global _handle
    if _handle is None:
        import mujoco  # libmujoco first: an editable build has no rpath to it

        try:
            lib = ctypes.CDLL(str(plugin_library()))
        except OSError as exc:
            raise PluginUnavailableError(
                f"cannot load the {PLUGIN_NAME} plugin into MuJoCo {mujoco.__version__}: "
                f"{exc} (reinstall uuv-mujoco to rebuild it)"
            ) from None
        built = int(lib.uuv_hydrodynamics_built_version())
        if built != mujoco.mj_version():
            raise PluginUnavailableError(
                f"the {PLUGIN_NAME} plugin was built for MuJoCo {built} but {mujoco.mj_version()}"
                " is running, so it did not register (reinstall uuv-mujoco to rebuild it)"
            )
        _handle = lib
    return _handle
