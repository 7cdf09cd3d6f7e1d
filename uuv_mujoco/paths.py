"""Where the bundled MJCF models, obstacle meshes and scenarios live.

In a source checkout they are the repository's ``models/``; an installed wheel carries
the same tree as the package data ``uuv_mujoco/data``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def models_dir() -> Path:
    for candidate in (_PACKAGE / "data", _PACKAGE.parent / "models"):
        if (candidate / "uuv" / "uuv.xml").is_file():
            return candidate
    raise FileNotFoundError("the bundled models/ folder is missing from this installation")


def uuv_xml() -> Path:
    return models_dir() / "uuv" / "uuv.xml"


def scene_xml() -> Path:
    return models_dir() / "uuv" / "scene.xml"


def scenarios_dir() -> Path:
    return models_dir() / "scenarios"


def default_scenario(name: str = "paper_mission") -> Path:
    """A bundled scenario file (by default the paper mission, the main job)."""
    return scenarios_dir() / f"{name}.toml"
