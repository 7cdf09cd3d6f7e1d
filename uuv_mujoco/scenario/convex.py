"""Convex decomposition of mesh obstacles (coacd), cached on disk.

MuJoCo collides a mesh geom by its convex hull, so a concave mesh (an arch, a tunnel) would
block its own opening. coacd splits it into convex parts whose union follows the surface
within ``threshold`` (a concavity measure, relative to the mesh size). Results are cached by
the mesh's content hash and the parameters, so only the first run pays for coacd.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from .obstacles import Obstacle

FloatArray = NDArray[np.float64]
Part = tuple[FloatArray, NDArray[np.int64]]
THRESHOLD = 0.05
SEED = 0
_CACHE_VERSION = 1
CONVEX_VOLUME_RATIO = 0.995  # volume / hull volume above this: treat the mesh as convex


def cache_dir() -> Path:
    """``$UUV_MUJOCO_CACHE``, else ``$XDG_CACHE_HOME/uuv-mujoco``, else ``~/.cache/uuv-mujoco``."""
    if os.environ.get("UUV_MUJOCO_CACHE"):
        return Path(os.environ["UUV_MUJOCO_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uuv-mujoco"


def bundled_cache_dir() -> Path:
    """Read-only parts for the bundled obstacle meshes (models/obstacles/convex_parts)."""
    from ..paths import models_dir

    return models_dir() / "obstacles" / "convex_parts"


def is_convex(vertices: FloatArray, faces: NDArray[np.int64]) -> bool:
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if not mesh.is_watertight:
        return False
    hull = mesh.convex_hull.volume
    return hull > 0 and abs(mesh.volume) >= CONVEX_VOLUME_RATIO * hull


def decompose_local(
    vertices: FloatArray,
    faces: NDArray[np.int64],
    threshold: float = THRESHOLD,
    seed: int = SEED,
    use_cache: bool = True,
) -> list[Part]:
    """Convex parts of a mesh, in the mesh's own coordinates."""
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    if is_convex(V, F):
        hull = trimesh.Trimesh(V, F, process=False).convex_hull
        return [(np.asarray(hull.vertices, float), np.asarray(hull.faces, np.int64))]
    import coacd  # heavy import, only for concave meshes

    params = {"threshold": threshold, "seed": seed, "v": _CACHE_VERSION, "coacd": _coacd_version()}
    key = hashlib.sha256(V.tobytes() + F.tobytes() + json.dumps(params).encode()).hexdigest()
    path = cache_dir() / "coacd" / f"{key}.npz"
    # The bundled meshes ship their parts, so a fresh install does not pay for coacd.
    for candidate in (bundled_cache_dir() / f"{key}.npz", path):
        if use_cache and candidate.is_file():
            try:
                with np.load(candidate) as z:
                    n = int(z["n"])
                    return [
                        (z[f"v{i}"].astype(float), z[f"f{i}"].astype(np.int64)) for i in range(n)
                    ]
            except (OSError, ValueError, KeyError):
                pass  # a corrupt cache entry is recomputed and overwritten
    coacd.set_log_level("error")
    raw = coacd.run_coacd(coacd.Mesh(V, F), threshold=threshold, seed=seed)
    parts = [(np.asarray(v, float), np.asarray(f, np.int64)) for v, f in raw]
    if use_cache:
        _store(path, parts)
    return parts


def _coacd_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("coacd")
    except PackageNotFoundError:
        return "unknown"


def _store(path: Path, parts: list[Part]) -> None:
    arrays: dict[str, np.ndarray] = {"n": np.array(len(parts))}
    for i, (v, f) in enumerate(parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # Written to a temporary file and renamed: concurrent runs never read a partial entry.
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except OSError:
        pass  # no writable cache: decompose again next time


def convex_parts(ob: Obstacle, threshold: float | None = None, seed: int = SEED) -> list[Part]:
    """A mesh obstacle's convex parts in NED world coordinates (threshold: the obstacle's)."""
    assert ob.kind == "mesh" and ob.local_vertices is not None and ob.faces is not None
    th = ob.convex_threshold if threshold is None else threshold
    parts = decompose_local(ob.local_vertices, ob.faces, th, seed)
    return [(ob.position + v @ ob.rotation.T, f) for v, f in parts]
