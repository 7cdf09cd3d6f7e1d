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

MUJOCO = Path(importlib.util.find_spec("mujoco").submodule_search_locations[0])
LIBMUJOCO = next(MUJOCO.glob("libmujoco.so.*")).name  # e.g. libmujoco.so.4.0.1


PLUGIN = "uuv_mujoco.vehicle.plugin.libuuv_hydrodynamics"
# The per-sample navigation kernels: CPython extensions, each beside its Python oracle.
KERNEL_ARGS = ["-O2", "-ffp-contract=off", "-Wall", "-Wextra"]


class BuildPlugin(build_ext):
    """Name the plugin's library lib<name>.so (no CPython suffix) and export no PyInit symbol;
    the kernels are ordinary extension modules."""

    def get_ext_filename(self, fullname: str) -> str:
        # distutils passes the last component of the name only (get_ext_fullpath), others the
        # full name: compare the last component.
        *package, name = fullname.split(".")
        if name != PLUGIN.rsplit(".", 1)[1]:
            return super().get_ext_filename(fullname)
        return str(Path(*package, name + ".so"))

    def get_export_symbols(self, ext: Extension) -> list[str]:
        return [] if ext.name == PLUGIN else super().get_export_symbols(ext)


setup(
    ext_modules=[
        Extension(
            PLUGIN,
            sources=[
                "uuv_mujoco/vehicle/plugin/hydrodynamics.c",
                "uuv_mujoco/vehicle/plugin/fossen.c",
                "uuv_mujoco/vehicle/plugin/fossen_forces.c",
                "uuv_mujoco/vehicle/plugin/servo.c",
            ],
            depends=["uuv_mujoco/vehicle/plugin/fossen.h"],
            include_dirs=[str(MUJOCO / "include")],
            library_dirs=[str(MUJOCO)],
            # Installed: site-packages/uuv_mujoco/vehicle/plugin/ beside site-packages/mujoco/.
            runtime_library_dirs=["$ORIGIN/../../../mujoco"],
            extra_compile_args=["-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra"],
            extra_link_args=[f"-l:{LIBMUJOCO}", "-lm"],
        ),
        # Many vehicles' mj_step on a thread pool: a CPython extension linked like the plugin.
        Extension(
            "uuv_mujoco.vehicle._batch_step",
            sources=["uuv_mujoco/vehicle/_batch_step.c", "uuv_mujoco/vehicle/_batch_states.c"],
            depends=["uuv_mujoco/vehicle/_batch_step.h"],
            include_dirs=[str(MUJOCO / "include")],
            library_dirs=[str(MUJOCO)],
            # Installed: site-packages/uuv_mujoco/vehicle/ beside site-packages/mujoco/.
            runtime_library_dirs=["$ORIGIN/../../mujoco"],
            extra_compile_args=[*KERNEL_ARGS, "-pthread"],
            extra_link_args=[f"-l:{LIBMUJOCO}", "-pthread"],
        ),
        # One control period of N vehicles' autopilot, beside its numpy oracle (control.batched).
        Extension(
            "control._autopilot",
            sources=["control/_autopilot.c"],
            depends=["control/_py_math.h"],
            extra_compile_args=KERNEL_ARGS,
        ),
        Extension(
            "navigation._ins",
            sources=["navigation/_ins.c"],
            depends=["navigation/_floats.h", "navigation/_ins_predict.h"],
            extra_compile_args=KERNEL_ARGS,
        ),
        Extension(
            "uuv_mujoco.sensors._imu",
            sources=["uuv_mujoco/sensors/_imu.c"],
            include_dirs=["navigation"],  # _floats.h, shared with navigation._ins
            depends=["navigation/_floats.h", "uuv_mujoco/sensors/_imu_increment.h"],
            extra_compile_args=KERNEL_ARGS,
        ),
        # The navigation loop's IMU-only step: the two kernels above, through their headers.
        Extension(
            "uuv_mujoco.mission._imu_step",
            sources=["uuv_mujoco/mission/_imu_step.c"],
            include_dirs=["navigation", "uuv_mujoco/sensors"],
            depends=[
                "navigation/_floats.h",
                "navigation/_ins_predict.h",
                "uuv_mujoco/sensors/_imu_increment.h",
            ],
            extra_compile_args=KERNEL_ARGS,
        ),
    ],
    cmdclass={"build_ext": BuildPlugin},
)
