"""Convex decomposition of mesh obstacles for MuJoCo's collisions (coacd), cached on disk.

MuJoCo collides a mesh geom by its convex hull, so a concave mesh (an arch, a tunnel) would
block its own opening. coacd cuts the mesh with planes until every piece is convex within
``threshold`` (relative to the mesh size); each part is a piece's hull, so the parts cover
the mesh (underfill ~0 on a closed mesh) and overfill its concavities (conservative).

Speed (``Settings``, measured in models/obstacles/README.md): each cut is searched greedily
(coacd's MCTS defaults took 6-13x the time on rocks for 0.1-2 points less overfill), and
coacd only cuts (``merge=False``): its pairwise merge took longer than the cutting on rings
and jagged rocks, so ``merge_hulls`` merges here instead, least overfill first, down to
``max_parts``. The threshold is reached in halving steps from ``ladder_start``; a step whose
piece count, at the growth seen so far, would pass ``max_leaves`` is not taken: the time
grows with the pieces (a jagged rock: 170 at 0.05, 961 at 0.025, 2.5x the time for 0.4
points less overfill once merged to 64). No clocks, a fixed seed: the same mesh and settings
give the same parts. An open mesh of at most ``max_parts`` triangles becomes one thin slab
per triangle instead (exact, instant).

Cache: ``<cache>/coacd/<key>.npz``, <cache> = ``$UUV_MUJOCO_CACHE``, else
``$XDG_CACHE_HOME/uuv-mujoco``, else ``~/.cache/uuv-mujoco``; the key hashes the mesh bytes,
every setting, ``_CACHE_VERSION`` and coacd's version. The bundled meshes' parts ship in
models/obstacles/convex_parts (same names) and are read first. Writes are atomic.

Progress: a decomposition running over ``PROGRESS_AFTER_S`` prints one line every
``PROGRESS_EVERY_S`` and a final one with the part count, to stderr; ``set_progress(fn)``
redirects the lines, ``set_progress(None)`` or ``quiet=True`` silences them.
"""

from __future__ import annotations

import contextlib
import hashlib
import heapq
import json
import math
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from .obstacles import Obstacle

FloatArray = NDArray[np.float64]
Part = tuple[FloatArray, NDArray[np.int64]]
Progress = Callable[[str], None]
THRESHOLD = 0.05
SEED = 0
MAX_PARTS = 64
_CACHE_VERSION = 2
CONVEX_VOLUME_RATIO = 0.995  # volume / hull volume above this: treat the mesh as convex
PROGRESS_AFTER_S = 2.0
PROGRESS_EVERY_S = 5.0


@dataclass(frozen=True)
class Settings:
    """Everything that shapes the parts; all of it goes into the cache key."""

    threshold: float = THRESHOLD  # coacd concavity target (the obstacle's convex_threshold)
    max_parts: int = MAX_PARTS  # <= 0: no cap (as coacd's max_convex_hull)
    preprocess_resolution: int = 30  # voxel remeshing of a non-manifold input
    resolution: int = 1000  # surface samples per concavity evaluation
    # Greedy cuts (depth 1) among 20 candidate planes: within 0.1-2 points of the overfill of
    # coacd's (150, 20, 3) on rocks at 1/6-1/13 of the time, as close on the tunnel's bore;
    # depth 2, 10 candidates or 20 iterations left 0.45-2.3 m of the bore filled.
    mcts_iterations: int = 40
    mcts_nodes: int = 20
    mcts_max_depth: int = 1
    coacd_merge: bool = False  # coacd's own merge instead of merge_hulls (slow; for comparison)
    decimate: bool = False  # shrinks hulls to max_ch_vertex points: cuts into the mesh
    max_ch_vertex: int = 256
    pca: bool = False
    seed: int = SEED
    ladder_start: float = 0.2  # the coarsest step (<= threshold: cut at the threshold directly)
    max_leaves: int = 256  # a step predicted to give more pieces than this is not taken
    # Below max_parts, also merge while a part's overfill stays under this x the mesh volume.
    # Off: with coacd's default cuts, 0.001 of the tunnel wall (8 m3) filled 0.4 m of the bore.
    free_merge: float = 0.0
    slab_thickness: float = 0.005  # open meshes: slab thickness / the mesh's largest extent

    def coacd_kwargs(self, threshold: float) -> dict[str, object]:
        return dict(
            threshold=threshold,
            max_convex_hull=self.max_parts if self.coacd_merge else -1,
            preprocess_resolution=self.preprocess_resolution,
            resolution=self.resolution,
            mcts_iterations=self.mcts_iterations,
            mcts_nodes=self.mcts_nodes,
            mcts_max_depth=self.mcts_max_depth,
            merge=self.coacd_merge,
            decimate=self.decimate,
            max_ch_vertex=self.max_ch_vertex,
            pca=self.pca,
            seed=self.seed,
        )

    def ladder(self) -> list[float]:
        """The thresholds tried, coarse to fine, ending at ``threshold``."""
        t = self.threshold
        k = math.floor(math.log2(self.ladder_start / t) + 1e-9) if self.ladder_start > t else 0
        return [min(t * 2.0**i, 1.0) for i in range(k, -1, -1)]


DEFAULT = Settings()


# ---- progress -------------------------------------------------------------------------------
def _stderr_line(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


_progress: Progress | None = _stderr_line


def set_progress(callback: Progress | None) -> Progress | None:
    """Where slow decompositions report (one line per call); None silences. Returns the
    previous callback so a caller can restore it."""
    global _progress
    previous, _progress = _progress, callback
    return previous


class _Reporter:
    """A background timer: says nothing unless the work outlasts PROGRESS_AFTER_S."""

    def __init__(self, label: str, callback: Progress | None) -> None:
        self.label, self.callback = label, callback
        self.start = time.monotonic()
        self.spoke = False
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        if callback is not None:
            # coacd runs in C through ctypes, which releases the GIL: this thread keeps time.
            self._thread = threading.Thread(target=self._tick, name="convex-progress", daemon=True)
            self._thread.start()

    def _say(self, message: str) -> None:
        # A broken stderr or callback must not fail the decomposition.
        with contextlib.suppress(Exception):
            self.callback(message)  # type: ignore[misc]

    def _tick(self) -> None:
        wait = PROGRESS_AFTER_S
        while not self._done.wait(wait):
            self.spoke = True
            elapsed = time.monotonic() - self.start
            self._say(f"decomposing {self.label} for MuJoCo's collision: {elapsed:.0f} s...")
            wait = PROGRESS_EVERY_S

    def finish(self, n_parts: int | None) -> None:
        self._done.set()
        if self._thread is not None:
            self._thread.join()
        if self.spoke:
            elapsed = time.monotonic() - self.start
            plural = "" if n_parts == 1 else "s"
            what = "failed" if n_parts is None else f"{n_parts} convex part{plural}"
            self._say(f"decomposed {self.label}: {what} in {elapsed:.1f} s")


# ---- cache ----------------------------------------------------------------------------------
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


def cache_key(vertices: FloatArray, faces: NDArray[np.int64], settings: Settings) -> str:
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    params = {**asdict(settings), "v": _CACHE_VERSION, "coacd": _coacd_version()}
    blob = json.dumps(params, sort_keys=True).encode()
    return hashlib.sha256(V.tobytes() + F.tobytes() + blob).hexdigest()


def _coacd_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("coacd")
    except PackageNotFoundError:
        return "unknown"


def _load(path: Path) -> list[Part] | None:
    try:
        with np.load(path) as z:
            n = int(z["n"])
            return [(z[f"v{i}"].astype(float), z[f"f{i}"].astype(np.int64)) for i in range(n)]
    except (OSError, ValueError, KeyError):
        return None  # missing or corrupt: recomputed and overwritten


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
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide a shared cache's (or shipped) entries
        os.replace(tmp, path)
    except OSError:
        pass  # no writable cache: decompose again next time


# ---- decomposition --------------------------------------------------------------------------
def is_convex(vertices: FloatArray, faces: NDArray[np.int64]) -> bool:
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if not mesh.is_watertight:
        return False
    hull = mesh.convex_hull.volume
    return hull > 0 and abs(mesh.volume) >= CONVEX_VOLUME_RATIO * hull


def face_slabs(vertices: FloatArray, faces: NDArray[np.int64], thickness: float) -> list[Part]:
    """One prism per triangle, ``thickness`` thick and centred on it: covers an open surface
    exactly (the planner's fcl check sees the surface) and sticks out by thickness / 2."""
    A, B, C = (vertices[faces[:, i]] for i in range(3))
    n = np.cross(B - A, C - A)
    n *= (thickness / 2) / np.linalg.norm(n, axis=1, keepdims=True)
    # Bottom 0-2, top 3-5; with the triangle counter-clockwise about +n these face outward.
    prism = np.array([[3, 4, 5], [0, 2, 1], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4],
                      [2, 0, 3], [2, 3, 5]], dtype=np.int64)  # fmt: skip
    out = []
    for a, b, c, d in zip(A, B, C, n, strict=True):
        out.append((np.array([a - d, b - d, c - d, a + d, b + d, c + d]), prism.copy()))
    return out


def _hull(points: FloatArray) -> ConvexHull:
    try:
        return ConvexHull(points)
    except QhullError:  # a flat sliver: joggled, it still gets a (thin) hull
        return ConvexHull(points, qhull_options="QJ")


def hull_part(points: FloatArray) -> Part:
    """The convex hull of points as (vertices, outward-wound faces)."""
    h = _hull(points)
    V = h.points[h.vertices]
    index = np.full(len(h.points), -1, dtype=np.int64)
    index[h.vertices] = np.arange(len(h.vertices))
    F = index[h.simplices]
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = np.einsum("ij,ij->i", n, h.equations[:, :3]) < 0
    F[flip] = F[flip][:, ::-1]
    return V, F


def merge_hulls(pieces: list[FloatArray], max_parts: int, free_volume: float) -> list[FloatArray]:
    """Greedily merge disjoint convex pieces (point sets) two at a time, least overfill first
    (merged hull volume - its pieces' volume): while there are more than ``max_parts``, then
    while the merged part's overfill stays below ``free_volume``."""
    pts = [np.asarray(p, dtype=float) for p in pieces]
    # The pieces' own volume in each part: hulls of merged parts overlap, their volumes don't
    # add up (coacd measures its merges against the original pieces too).
    vol = [_hull(p).volume for p in pts]
    lo, hi = np.array([p.min(axis=0) for p in pts]), np.array([p.max(axis=0) for p in pts])
    gap = 1e-3 * float(np.ptp(np.vstack([lo, hi]), axis=0).max())
    alive = set(range(len(pts)))
    heap: list[tuple[float, int, int]] = []

    def push(i: int, j: int) -> None:
        added = _hull(np.vstack([pts[i], pts[j]])).volume - vol[i] - vol[j]
        heapq.heappush(heap, (added, i, j))

    def touching(i: int, js: list[int]) -> list[int]:
        near = np.all((lo[js] <= hi[i] + gap) & (lo[i] <= hi[js] + gap), axis=1)
        return [j for j, ok in zip(js, near, strict=True) if ok]

    # Only pieces whose boxes touch are paired: cut pieces meet at their cutting planes.
    for i in range(len(pts)):
        for j in touching(i, list(range(i + 1, len(pts)))):
            push(i, j)
    while len(alive) > 1:
        if not heap:
            if len(alive) <= max_parts:
                break
            # Disjoint clusters still over the cap: pair everything left.
            ids = sorted(alive)
            for k, i in enumerate(ids):
                for j in ids[k + 1 :]:
                    push(i, j)
        cost, i, j = heapq.heappop(heap)
        if i not in alive or j not in alive:
            continue  # a stale pair: one side was merged already
        if len(alive) <= max_parts and cost >= free_volume:
            break
        h = _hull(np.vstack([pts[i], pts[j]]))
        k = len(pts)
        pts.append(h.points[h.vertices])
        vol.append(vol[i] + vol[j])
        lo, hi = np.vstack([lo, pts[k].min(axis=0)]), np.vstack([hi, pts[k].max(axis=0)])
        alive -= {i, j}
        for m in touching(k, sorted(alive)):
            push(m, k)
        alive.add(k)
    return [pts[i] for i in sorted(alive)]


def _run_coacd(V: FloatArray, F: NDArray[np.int64], s: Settings) -> list[Part]:
    import coacd  # heavy import, only for concave meshes

    coacd.set_log_level("error")
    mesh = coacd.Mesh(V, F)
    pieces: list[FloatArray] = []
    previous = 0
    for t in s.ladder():
        pieces = [np.asarray(v, float) for v, _ in coacd.run_coacd(mesh, **s.coacd_kwargs(t))]
        n = len(pieces)
        # Halving the threshold multiplies the pieces (and coacd's time) by about the growth
        # seen so far: 4-6 on jagged rocks, 1-2 on rings. The first step assumes none, so a
        # finer threshold never ends coarser than the first step allows.
        growth = n / previous if previous else 1.0
        if n * max(growth, 1.0) > s.max_leaves:
            break
        previous = n
    if not s.coacd_merge:
        volume = sum(_hull(p).volume for p in pieces)
        cap = s.max_parts if s.max_parts > 0 else len(pieces)
        pieces = merge_hulls(pieces, cap, s.free_merge * volume)
    # Parts in a fixed order whatever order coacd's threads finished in.
    parts = [hull_part(p) for p in pieces]
    return sorted(parts, key=lambda p: tuple(p[0].mean(axis=0)))


def decompose_local(
    vertices: FloatArray,
    faces: NDArray[np.int64],
    threshold: float = THRESHOLD,
    seed: int = SEED,
    use_cache: bool = True,
    settings: Settings | None = None,
    label: str = "a mesh",
    quiet: bool = False,
) -> list[Part]:
    """Convex parts of a mesh, in the mesh's own coordinates (``settings`` overrides
    ``threshold`` and ``seed``; ``label`` names the mesh in progress lines)."""
    s = settings if settings is not None else replace(DEFAULT, threshold=threshold, seed=seed)
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    mesh = trimesh.Trimesh(V, F, process=False)
    if is_convex(V, F):
        hull = mesh.convex_hull
        return [(np.asarray(hull.vertices, float), np.asarray(hull.faces, np.int64))]
    if not mesh.is_watertight and len(F) <= s.max_parts:
        return face_slabs(V, F, s.slab_thickness * float(np.ptp(V, axis=0).max()))
    key = cache_key(V, F, s)
    path = cache_dir() / "coacd" / f"{key}.npz"
    if use_cache:
        # The bundled meshes ship their parts, so a fresh install does not pay for coacd.
        for candidate in (bundled_cache_dir() / f"{key}.npz", path):
            if candidate.is_file() and (parts := _load(candidate)) is not None:
                return parts
    reporter = _Reporter(f"{label} ({len(F)} triangles)", None if quiet else _progress)
    try:
        parts = _run_coacd(V, F, s)
    except BaseException:
        reporter.finish(None)
        raise
    reporter.finish(len(parts))
    if use_cache:
        _store(path, parts)
    return parts


def convex_parts(
    ob: Obstacle, threshold: float | None = None, seed: int = SEED, quiet: bool = False
) -> list[Part]:
    """A mesh obstacle's convex parts in NED world coordinates (threshold: the obstacle's)."""
    assert ob.kind == "mesh" and ob.local_vertices is not None and ob.faces is not None
    th = ob.convex_threshold if threshold is None else threshold
    label = f"{ob.source} {ob.name!r}"
    parts = decompose_local(ob.local_vertices, ob.faces, th, seed, label=label, quiet=quiet)
    return [(ob.position + v @ ob.rotation.T, f) for v, f in parts]
