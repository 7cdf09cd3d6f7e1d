"""Builds the ``uuv.hydrodynamics`` MuJoCo plugin; everything else is in pyproject.toml.

The plugin is a plain shared library (no Python module init) compiled against the headers
and libmujoco of the mujoco wheel that pip puts in the build environment, found without
importing mujoco. -ffp-contract=off keeps its doubles identical to the Python kernels'.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py
from setuptools.command.editable_wheel import editable_wheel

MUJOCO = Path(importlib.util.find_spec("mujoco").submodule_search_locations[0])
LIBMUJOCO = next(MUJOCO.glob("libmujoco.so.*")).name  # e.g. libmujoco.so.4.0.1


class BuildPlugin(build_ext):
    """Name the library lib<name>.so (no CPython suffix) and export no PyInit symbol."""

    def get_ext_filename(self, fullname: str) -> str:
        *package, name = fullname.split(".")
        return str(Path(*package, name + ".so"))

    def get_export_symbols(self, ext: Extension) -> list[str]:
        return []


# Registers the Gymnasium ids at `import gymnasium` (Gymnasium 1.x reads no entry points).
GYM_PTH = "uuv_mujoco_gym.pth"


class BuildPy(build_py):
    """Also install uuv_mujoco_gym.pth at the top of site-packages."""

    def run(self) -> None:
        super().run()
        self.copy_file(GYM_PTH, str(Path(self.build_lib) / GYM_PTH))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), str(Path(self.build_lib) / GYM_PTH)]


class EditableWheel(editable_wheel):
    """Put uuv_mujoco_gym.pth into an editable install's wheel too."""

    def _select_strategy(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        strategy = super()._select_strategy(*args, **kwargs)

        class WithGymHook:
            def __enter__(self):  # type: ignore[no-untyped-def]
                strategy.__enter__()
                return self

            def __exit__(self, *exc):  # type: ignore[no-untyped-def]
                return strategy.__exit__(*exc)

            def __call__(self, wheel, files, mapping):  # type: ignore[no-untyped-def]
                strategy(wheel, files, mapping)
                wheel.writestr(GYM_PTH, Path(GYM_PTH).read_text())

        return WithGymHook()


setup(
    ext_modules=[
        Extension(
            "uuv_mujoco.vehicle.plugin.libuuv_hydrodynamics",
            sources=["uuv_mujoco/vehicle/plugin/hydrodynamics.c"],
            include_dirs=[str(MUJOCO / "include")],
            library_dirs=[str(MUJOCO)],
            # Installed: site-packages/uuv_mujoco/vehicle/plugin/ beside site-packages/mujoco/.
            runtime_library_dirs=["$ORIGIN/../../../mujoco"],
            extra_compile_args=["-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra"],
            extra_link_args=[f"-l:{LIBMUJOCO}", "-lm"],
        )
    ],
    cmdclass={"build_ext": BuildPlugin, "build_py": BuildPy, "editable_wheel": EditableWheel},
)
