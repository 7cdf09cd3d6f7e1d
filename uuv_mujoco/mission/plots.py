"""Mission figures like the paper's: the 3D route (Fig. 9), angles (Fig. 10-11), rates and
torques (Fig. 7-8). matplotlib is imported only in plot modules."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import trimesh
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..frames import ned_to_figure
from .log import INDEX


def _obstacle_mesh(ob) -> trimesh.Trimesh:
    if ob.kind == "mesh":
        return trimesh.Trimesh(ob.vertices, ob.faces, process=False)
    if ob.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=ob.radius)
    elif ob.kind == "box":
        m = trimesh.creation.box(extents=ob.size)
    elif ob.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=ob.radius, height=ob.length, sections=20)
    else:
        m = trimesh.creation.capsule(radius=ob.radius, height=ob.length, count=[12, 12])
    T = np.eye(4)
    T[:3, :3] = ob.rotation
    T[:3, 3] = ob.position
    m.apply_transform(T)
    return m


def plot_route_3d(path: Path, scenario, waypoints: np.ndarray, log: np.ndarray | None) -> None:
    """Figure 9: the flown path, the waypoints and the obstacles; depth plotted as -z."""
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    for ob in scenario.obstacles:
        m = _obstacle_mesh(ob)
        tri = ned_to_figure(m.vertices[m.faces])
        ax.add_collection3d(
            Poly3DCollection(tri, facecolor=(0.55, 0.6, 0.65, 0.35), edgecolor="none")
        )
    wp = ned_to_figure(waypoints)
    if log is not None and len(log):
        flown = ned_to_figure(log[:, [INDEX["x"], INDEX["y"], INDEX["z"]]])
        ax.plot(*flown.T, "b-", lw=2, label="flown")
    ax.plot(*wp.T, "r--o", ms=5, lw=1, label="planned waypoints")
    ax.scatter(*wp[0], c="g", s=60, label="start")
    ax.scatter(*wp[-1], c="k", marker="*", s=120, label="goal")
    lo, hi = scenario.workspace.bounds_min, scenario.workspace.bounds_max
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(-hi[2], -lo[2])
    ax.set_xlabel("X north (m)")
    ax.set_ylabel("Y east (m)")
    ax.set_zlabel("Z = -depth (m)")
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], 3 * (hi[2] - lo[2])))
    ax.set_title(f"{scenario.name}: 3D waypoint mission")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _timeseries(path: Path, t: np.ndarray, panels: Sequence[tuple[str, Sequence[tuple]]]) -> None:
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.6 * len(panels)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (ylabel, series) in zip(axes, panels, strict=True):
        for y, style, label in series:
            ax.plot(t, y, style, label=label, lw=1.3)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_mission(out_dir: Path, scenario, waypoints: np.ndarray, log: np.ndarray) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    c = {k: log[:, i] for k, i in INDEX.items()}
    t = c["t"]
    files = [out_dir / n for n in ("route_3d.png", "angles.png", "rates_torques.png")]
    plot_route_3d(files[0], scenario, waypoints, log)
    _timeseries(
        files[1],
        t,
        [
            ("psi (rad)", [(c["psi_d"], "r--", "psi_d"), (c["psi"], "b-", "psi")]),
            ("theta (rad)", [(c["theta_d"], "r--", "theta_d"), (c["theta"], "b-", "theta")]),
        ],
    )
    _timeseries(
        files[2],
        t,
        [
            ("q (rad/s)", [(c["q"], "b-", "q")]),
            ("tau_q (N m)", [(c["tau5"], "m-", "tau_q")]),
            ("r (rad/s)", [(c["r"], "b-", "r")]),
            ("tau_r (N m)", [(c["tau6"], "m-", "tau_r")]),
        ],
    )
    return files
