"""The viser scene nodes of one mission view; owns its handles (like viser's ``_urdf.py``).

Static nodes (seabed, surface, obstacles) are added once; plan nodes are replaced on a new
plan; the hull, trail and line of sight are updated through their handles each frame.
Callers wrap updates in ``server.atomic()`` so a frame reaches clients as one batch.
"""

from __future__ import annotations

import numpy as np
import viser

from .. import frames
from ..mission.routing import RoutePlan
from ..scenario import Scenario
from . import geometry

TRAIL_STRIDE = 10  # log rows per trail point (0.1 s at the default control rate)
TRAIL_CHUNK = 200  # trail points per line-segments node; only the newest chunk is resent
OBSTACLE_RGB = (150, 140, 125)
HULL_RGB = (245, 179, 26)
TRAIL_RGB = (255, 120, 20)
PATH_RGB = (40, 200, 80)
RAW_RGB = (120, 160, 120)
TREE_RGB = (110, 140, 200)
LOS_RGB = (255, 60, 200)
CURRENT_RGB = (60, 170, 255)
ARROW_SCALE = 10.0  # s of flow per arrow length: 0.3 m/s draws 3 m
_UP = np.array([0.0, 0.0, 1.0])


class MissionScene:
    def __init__(self, scene: viser.SceneApi, scenario: Scenario, hull: geometry.MeshPose):
        self.scene = scene
        self.scenario = scenario
        self._plan_nodes: list[viser.SceneNodeHandle] = []
        self._trail_nodes: list[viser.LineSegmentsHandle] = []
        self._trail_points = 0
        self._add_static()
        self.hull = scene.add_mesh_simple(
            "/hull", hull.vertices, hull.faces, color=HULL_RGB, flat_shading=False
        )
        # The hull is 1.6 m in a 100 m scene: a label (a child, so it moves along) finds it.
        label = "REMUS 100" if scenario.vehicle.model == "remus100" else "UUV"
        scene.add_label("/hull/label", label, position=(0.0, 0.0, 0.8))
        self.los = scene.add_line_segments(
            "/los",
            np.zeros((1, 2, 3), np.float32),
            LOS_RGB,
            thickness=2.0,
            thickness_units="screen",
        )
        self.tree: viser.LineSegmentsHandle | None = None
        self.show_tree = False
        self.current = scene.add_line_segments(
            "/current", np.zeros((1, 2, 3), np.float32), CURRENT_RGB, thickness=1.5,
            thickness_units="screen", visible=False,
        )  # fmt: skip

    def _add_static(self) -> None:
        s, sc = self.scene, self.scenario
        centre, ext = geometry.workspace_box(sc)
        margin = 20.0
        seabed_z = -sc.workspace.seabed_depth
        s.add_box(
            "/world/seabed",
            color=(120, 100, 70),
            dimensions=(ext[0] + 2 * margin, ext[1] + 2 * margin, 0.2),
            position=(centre[0], centre[1], seabed_z - 0.1),
        )
        s.add_grid(
            "/world/grid",
            width=ext[0] + 2 * margin,
            height=ext[1] + 2 * margin,
            cell_size=5.0,
            section_size=25.0,
            position=(centre[0], centre[1], seabed_z + 0.01),
            cell_color=(150, 130, 100),
            section_color=(100, 80, 60),
        )
        s.add_box(
            "/world/surface",
            color=(60, 140, 230),
            dimensions=(ext[0] + 2 * margin, ext[1] + 2 * margin, 0.05),
            opacity=0.18,
            position=(centre[0], centre[1], 0.0),
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        for ob in sc.obstacles:
            m = geometry.obstacle_mesh(ob)
            s.add_mesh_simple(
                f"/world/obstacles/{ob.index}",
                m.vertices,
                m.faces,
                color=OBSTACLE_RGB,
                position=m.position,
                wxyz=m.wxyz,
                side="double",
            )

    # ---- the plan -------------------------------------------------------------------------
    def set_plan(self, scenario: Scenario, plan: RoutePlan | None) -> None:
        """Replace start/goal markers, waypoints, path and tree (a new plan or scenario)."""
        self.scenario = scenario
        for h in self._plan_nodes:
            h.remove()
        self._plan_nodes.clear()
        self.tree = None
        s = self.scene
        start = frames.ned_to_mj(scenario.route.start)
        goal = frames.ned_to_mj(scenario.route.goal)
        add = self._plan_nodes.append
        add(s.add_icosphere("/plan/start", radius=0.8, color=(40, 220, 60), position=start))
        add(s.add_label("/plan/start_label", "start", position=start + _UP * 1.5))
        add(s.add_icosphere("/plan/goal", radius=0.8, color=(230, 40, 40), position=goal))
        add(s.add_label("/plan/goal_label", "goal", position=goal + _UP * 1.5))
        if plan is None or len(plan.waypoints) == 0:
            return
        wps = frames.ned_positions_to_viewer(plan.waypoints)
        add(s.add_line_segments(
            "/plan/path", geometry.polyline_segments(plan.waypoints), PATH_RGB, thickness=3.0,
            thickness_units="screen",
        ))  # fmt: skip
        if len(plan.raw_path) > 1:
            add(s.add_line_segments(
                "/plan/raw_path", geometry.polyline_segments(plan.raw_path), RAW_RGB,
                thickness=1.0, thickness_units="screen",
            ))  # fmt: skip
        for i, p in enumerate(wps[1:], start=1):
            add(s.add_icosphere(f"/plan/wp/{i}", radius=0.45, color=(30, 170, 60), position=p))
            add(s.add_label(f"/plan/wp_label/{i}", f"WP{i}", position=p + _UP))
        seg = geometry.tree_segments(plan.tree_nodes, plan.tree_parents)
        if len(seg):
            self.tree = s.add_line_segments(
                "/plan/tree",
                seg,
                TREE_RGB,
                thickness=1.0,
                thickness_units="screen",
                visible=self.show_tree,
            )
            add(self.tree)

    def set_tree_visible(self, visible: bool) -> None:
        self.show_tree = visible
        if self.tree is not None:
            self.tree.visible = visible

    # ---- per-frame updates ----------------------------------------------------------------
    def set_hull(self, pose: tuple[float, float, float, float, float, float]) -> np.ndarray:
        pos, wxyz = geometry.hull_pose(*pose)
        self.hull.position = pos
        self.hull.wxyz = wxyz
        return pos

    def set_los(self, hull_pos: np.ndarray, target_ned: np.ndarray | None) -> None:
        if target_ned is None:
            self.los.visible = False
            return
        tgt = frames.ned_to_mj(np.asarray(target_ned, dtype=float))
        self.los.points = np.array([[hull_pos, tgt]], dtype=np.float32)
        self.los.visible = True

    def set_current(self, points_ned: np.ndarray, vectors_ned: np.ndarray) -> None:
        """Arrows of the water velocity on a grid about the vehicle (hidden in still water)."""
        if not np.any(vectors_ned):
            self.current.visible = False
            return
        self.current.points = geometry.arrow_segments(points_ned, vectors_ned, ARROW_SCALE)
        self.current.visible = True

    def clear_trail(self) -> None:
        for h in self._trail_nodes:
            h.remove()
        self._trail_nodes.clear()
        self._trail_points = 0

    def update_trail(self, xyz_ned: np.ndarray) -> None:
        """Extend the trail to the decimated log positions ``xyz_ned`` (all rows so far).

        Finished chunks are never resent; only the newest chunk's handle is updated.
        """
        pts = xyz_ned[::TRAIL_STRIDE]
        if len(xyz_ned) and (len(xyz_ned) - 1) % TRAIL_STRIDE:
            pts = np.vstack([pts, xyz_ned[-1:]])  # the newest position, to the hull's tail
        n = len(pts)
        if n < self._trail_points:  # went back in time (replay seek)
            self.clear_trail()
        if n < 2 or n == self._trail_points:
            return
        first_open = len(self._trail_nodes) - 1 if self._trail_nodes else 0
        k = first_open
        while k * TRAIL_CHUNK < n - 1:
            lo, hi = k * TRAIL_CHUNK, min((k + 1) * TRAIL_CHUNK, n - 1)
            seg = geometry.polyline_segments(pts[lo : hi + 1])
            if k < len(self._trail_nodes):
                self._trail_nodes[k].points = seg
            else:
                self._trail_nodes.append(
                    self.scene.add_line_segments(
                        f"/trail/{k}",
                        seg,
                        TRAIL_RGB,
                        thickness=3.5,
                        thickness_units="screen",
                    )
                )
            k += 1
        self._trail_points = n
