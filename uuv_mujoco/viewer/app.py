"""The browser viewer: a viser server showing a live mission (or a replay of a run directory).

Three threads, one direction of data: GUI callbacks (viser's pool) write requests into the
runner; the runner's thread steps the physics; the render thread reads the runner's latest
``Snapshot`` and pushes scene/GUI updates batched in ``server.atomic()``. Nothing the
browser does can block the physics, and clients come and go freely.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np
import viser

from .. import frames
from ..currents import ConstantCurrent, GaussMarkovCurrent
from ..mission.log import INDEX
from ..scenario import Scenario
from . import geometry
from .charts import Charts
from .errors import ViewerError
from .navigation_nodes import NavigationNodes, navigation_source
from .perception_nodes import PerceptionNodes, has_perception
from .runner import SPEED_MAX, SPEED_MIN, RunnerStats, SimRunner, Snapshot
from .scene_nodes import MissionScene

# (t, NED points, current at the vehicle) -> NED water velocity at the points
Sampler = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
RENDER_HZ = 40.0  # scene flush rate; the bar is >= 30 Hz at the browser
GUI_EVERY = 4  # telemetry/charts every 4th frame (10 Hz): text and plots need no more
SPEEDS = ("0.1", "0.25", "0.5", "1", "2", "5", "10", "20", "50")


class _Source(Protocol):
    snapshot: Snapshot
    stats: RunnerStats

    def start(self) -> None: ...
    def stop(self) -> None: ...
    def toggle_playing(self) -> bool: ...
    def set_playing(self, playing: bool) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    @property
    def speed(self) -> float: ...
    def request_step(self, n: int = 1) -> None: ...
    def request_reset(self) -> None: ...
    @property
    def playing(self) -> bool: ...


def check_port_free(host: str, port: int) -> None:
    """Raise ``ViewerError`` if ``host:port`` cannot be bound (viser would silently move on
    to the next port, and the printed URL would be wrong)."""
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ViewerError(f"cannot resolve host {host!r}: {exc.strerror}") from None
    fam, _, _, _, addr = infos[0]
    with socket.socket(fam, socket.SOCK_STREAM) as s:
        # Same option as the server's listener, so a TIME_WAIT leftover is not "busy".
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            raise ViewerError(
                f"port {port} on {host} is busy ({exc.strerror}); choose another with --port"
            ) from None


class ViewerApp:
    """A viser server for ``scenario`` (live) or, with ``run_dir``, a replay of a saved run."""

    def __init__(
        self,
        scenario: Scenario | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        run_dir: str | Path | None = None,
        speed: float = 10.0,
        playing: bool = False,
        verbose: bool = False,
    ):
        self.replay = None
        if run_dir is not None:
            from .replay import ReplaySource, load_run

            run = load_run(Path(run_dir))
            scenario = run.scenario if scenario is None else scenario
            self.replay = ReplaySource(run, speed=speed, playing=playing)
            self.source: _Source = self.replay
        elif scenario is None:
            raise ValueError("ViewerApp needs a scenario or a run_dir")
        else:
            self.runner = SimRunner(scenario, speed=speed, playing=playing)
            self.source = self.runner
        self.scenario = scenario
        self._water = current_sampler(scenario)
        self._speed = float(np.clip(speed, SPEED_MIN, SPEED_MAX))  # last shown in the GUI
        self._slider_t = 0.0  # last time the render loop put on the replay slider
        check_port_free(host, port)
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        bound = self.server.get_port()
        if port and bound != port:  # lost a race for the port after our check
            self.server.stop()
            raise ViewerError(f"port {port} on {host} is busy; choose another with --port")
        self.host, self.port = host, bound
        self.flushes = 0  # render frames pushed (server-side rate measurement)
        self._stop = threading.Event()
        self._follow = False
        self._last_gen = -1
        self._last_plan: object = None
        self._frame = 0
        self._build_scene()
        self._build_gui()
        self.server.on_client_connect(self._on_connect)
        self._render_thread = threading.Thread(
            target=self._render_loop, name="uuv-render", daemon=True
        )
        self.source.start()
        self._render_thread.start()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def stop(self) -> None:
        self._stop.set()
        self._render_thread.join(timeout=2.0)
        self.source.stop()
        self.server.stop()

    def __enter__(self) -> ViewerApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- scene ----------------------------------------------------------------------------
    def _build_scene(self) -> None:
        sc = self.scenario
        model = None
        if self.replay is None and self.runner.flight is not None:
            model = self.runner.flight.sim.model
        hull = geometry.hull_mesh(model) if model is not None else geometry.vehicle_hull(sc)
        self.nodes = MissionScene(self.server.scene, sc, hull)
        # The navigation overlay, only for a run/mission flown on an estimate.
        run = self.replay.run if self.replay is not None else None
        self._nav_source = navigation_source(sc, run)
        self.nav_nodes = NavigationNodes(self.server.scene, hull) if self._nav_source else None
        # The sonar fan, returns, map cells and replans, only with [perception] active.
        self.perception_nodes = (
            PerceptionNodes(self.server.scene) if has_perception(sc, run) else None
        )
        centre, ext = geometry.workspace_box(sc)
        span = float(max(ext[0], ext[1]))
        cam = self.server.initial_camera
        cam.position = centre + np.array([-0.35 * span, -0.55 * span, 0.45 * span])
        cam.look_at = centre
        goal = frames.ned_to_mj(sc.route.goal)
        self.goal_gizmo = self.server.scene.add_transform_controls(
            "/goal_gizmo", scale=4.0, disable_rotations=True, position=goal,
            visible=self.replay is None,
        )  # fmt: skip
        self.goal_gizmo.on_update(self._on_goal_drag)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        client.camera.up_direction = (0.0, 0.0, 1.0)

    # ---- GUI ------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large")
        self.banner = gui.add_markdown("")
        self.telemetry = gui.add_markdown("")
        with gui.add_folder("Simulation"):
            self.play_btn = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.step_btn = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset_btn = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            speed = self._speed_label(self._speed)
            self.speed_dd = gui.add_dropdown("Speed ×", SPEEDS, initial_value=speed)
            if self.replay is not None:
                self.time_slider = gui.add_slider(
                    "Time [s]", 0.0, max(self.replay.duration, 0.01), 0.01, 0.0
                )
                self.time_slider.on_update(lambda e: self._on_seek(e))
        self.play_btn.on_click(lambda _: self._on_play())
        self.step_btn.on_click(lambda _: self.source.request_step(1))
        self.reset_btn.on_click(lambda _: self.source.request_reset())
        self.speed_dd.on_update(lambda _: self._on_speed())
        if self.replay is None:
            sc = self.scenario
            with gui.add_folder("Plan"):
                self.ctrl_dd = gui.add_dropdown(
                    "Controller", ("FLC", "PD"), initial_value=sc.controller.type.upper()
                )
                planners = planner_choices(sc.planner.algorithm)
                label = next(k for k, v in planners.items() if v == sc.planner.algorithm)
                self._planners = planners
                self.planner_dd = gui.add_dropdown("Planner", tuple(planners), initial_value=label)
                self.seed_in = gui.add_number("Seed", int(sc.seed), min=0, step=1)
                self.replan_btn = gui.add_button("Replan", icon=viser.Icon.ROUTE)
                self.plan_md = gui.add_markdown("")
            self.replan_btn.on_click(lambda _: self._request_replan())
            self.ctrl_dd.on_update(lambda _: self._request_replan())
            self.planner_dd.on_update(lambda _: self._request_replan())
        with gui.add_folder("Display"):
            self.tree_cb = gui.add_checkbox("RRT tree", False)
            self.follow_cb = gui.add_checkbox("Follow camera", False)
            if self.nav_nodes is not None:
                self.nav_cb = self.nav_nodes.add_checkbox(gui)
            if self.perception_nodes is not None:
                self.perception_cb = self.perception_nodes.add_checkbox(gui)
        self.tree_cb.on_update(lambda _: self.nodes.set_tree_visible(self.tree_cb.value))
        self.follow_cb.on_update(lambda _: setattr(self, "_follow", self.follow_cb.value))
        with gui.add_folder("Charts"):
            self.charts = Charts(gui, navigation=self._nav_source)

    @staticmethod
    def _speed_label(speed: float) -> str:
        return min(SPEEDS, key=lambda s: abs(math.log(float(s)) - math.log(speed)))

    # ---- callbacks: they only write requests ------------------------------------------------
    def _on_play(self) -> None:
        self.source.toggle_playing()

    def _on_speed(self) -> None:
        # The render loop showing a speed set from Python (e.g. 3 shown as "2") is not a
        # request: only a choice that differs from what the current speed shows is.
        if self.speed_dd.value != self._speed_label(self.source.speed):
            self.source.set_speed(float(self.speed_dd.value))

    def _on_seek(self, _event: object) -> None:
        assert self.replay is not None
        if threading.current_thread() is not self._render_thread:  # the render loop's not a seek
            self.replay.seek(float(self.time_slider.value))

    def _request_replan(self, goal: np.ndarray | None = None) -> None:
        self.runner.request_replan(
            seed=int(self.seed_in.value),
            controller=self.ctrl_dd.value.lower(),
            planner=self._planners[self.planner_dd.value],
            goal=goal,
        )

    def _on_goal_drag(self, event: viser.TransformControlsEvent) -> None:
        if getattr(event, "phase", "end") != "end" or self.replay is not None:
            return
        goal_ned = frames.mj_to_ned(np.asarray(self.goal_gizmo.position, dtype=float))
        self._request_replan(goal=goal_ned)

    # ---- render loop ------------------------------------------------------------------------
    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        nxt = time.perf_counter()
        last_snap: Snapshot | None = None
        while not self._stop.is_set():
            snap = self.source.snapshot
            gui_frame = self._frame % GUI_EVERY == 0
            try:
                if snap is not last_snap or gui_frame:
                    with self.server.atomic():
                        self._render(snap, snap is not last_snap, gui_frame)
                    self.server.flush()
                    self.flushes += 1
            except Exception:  # a render error must not take the viewer down
                import traceback

                traceback.print_exc()
            last_snap = snap
            self._frame += 1
            nxt += period
            delay = nxt - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                nxt = time.perf_counter()

    def _render(self, snap: Snapshot, changed: bool, gui_frame: bool) -> None:
        nodes = self.nodes
        new_gen = snap.generation != self._last_gen
        if new_gen:
            self._last_gen = snap.generation
            nodes.clear_trail()
            if snap.plan is not self._last_plan:
                self._last_plan = snap.plan
                sc = self.runner.scenario if self.replay is None else self.scenario
                nodes.set_plan(sc, snap.plan)
                self.goal_gizmo.position = frames.ned_to_mj(sc.route.goal)
        if changed or new_gen:
            pos = nodes.set_hull(snap.pose)
            log = snap.log
            if log is not None and snap.rows:
                nodes.update_trail(log[: snap.rows, INDEX["x"] : INDEX["z"] + 1])
            wps = snap.plan.waypoints[1:] if snap.plan is not None else np.zeros((0, 3))
            done = snap.status in ("done", "time_limit", "diverged")
            target = wps[min(snap.waypoint, len(wps) - 1)] if len(wps) and not done else None
            nodes.set_los(pos, target)
            if self._follow:
                self._follow_camera(pos, snap.pose[5])
        if self.nav_nodes is not None:
            self.nav_nodes.update(snap)
        if self.perception_nodes is not None:
            self.perception_nodes.update(snap)
        if gui_frame:
            self._update_gui(snap)
            if self._water is not None and snap.log is not None and snap.rows:
                grid = geometry.current_grid(np.asarray(snap.pose[:3]))
                here = snap.log[snap.rows - 1, INDEX["current_n"] : INDEX["current_d"] + 1]
                nodes.set_current(grid, self._water(snap.t, grid, here))

    def _follow_camera(self, pos: np.ndarray, psi: float) -> None:
        # Behind and above the hull, along its heading (viewer yaw is -psi: y points west).
        back = np.array([-math.cos(psi), math.sin(psi), 0.0])
        eye = pos + 12.0 * back + np.array([0.0, 0.0, 4.0])
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = eye
                client.camera.look_at = pos

    def _update_gui(self, snap: Snapshot) -> None:
        n_wp = len(snap.plan.waypoints) - 1 if snap.plan is not None else 0
        depth = snap.pose[2]
        label = "Pause" if self.source.playing and snap.status == "running" else "Play"
        if self.play_btn.label != label:
            self.play_btn.label = label
        text = (
            f"**t** {snap.t:7.2f} s &nbsp; **u** {snap.u:5.2f} m/s &nbsp; "
            f"**depth** {depth:6.2f} m  \n"
            f"**waypoint** {min(snap.waypoint + 1, n_wp)}/{n_wp} &nbsp; "
            f"**cross-track** {snap.cross_track:6.2f} m  \n"
            f"**status** {snap.status}" + (f" — {snap.message}" if snap.message else "")
        )
        if self.telemetry.content != text:
            self.telemetry.content = text
        banner = _banner(snap)
        if self.banner.content != banner:
            self.banner.content = banner
        if self.replay is None and snap.plan is not None:
            p = snap.plan
            md = (
                f"{p.algorithm} seed {p.seed}: **{p.status.name}**, {len(p.waypoints)} waypoints, "
                f"cost {p.cost:.1f} m, {len(p.tree_nodes)} tree nodes"
            )
            if self.plan_md.content != md:
                self.plan_md.content = md
        speed = self.source.speed
        if speed != self._speed:  # changed from Python (a GUI choice already shows)
            self._speed = speed
            self.speed_dd.value = self._speed_label(speed)
        if self.replay is not None and round(snap.t, 2) != self._slider_t:
            # Only when the time moved, so a seek the client just made is not overwritten.
            self._slider_t = round(snap.t, 2)
            self.time_slider.value = self._slider_t
        if snap.log is not None and snap.rows:
            self.charts.update(snap.log[: snap.rows], snap.nav)


def planner_choices(current: str) -> dict[str, str]:
    """The planner menu: label -> algorithm. OMPL's appear when the ompl extra is there."""
    choices = {"RRT": "rrt", "RRT*": "rrt_star"}
    try:
        import ompl.geometric  # noqa: F401
    except ImportError:
        pass
    else:
        choices |= {"OMPL RRT*": "ompl:RRTstar", "OMPL Informed RRT*": "ompl:InformedRRTstar",
                    "OMPL BIT*": "ompl:BITstar"}  # fmt: skip
    if current not in choices.values():
        choices[current] = current  # a scenario's own OMPL planner
    return choices


def current_sampler(scenario: Scenario) -> Sampler | None:
    """(t, points, current at the vehicle) -> NED water velocity at the points; None in still
    water. A spatially uniform current is the logged value everywhere; others are sampled."""
    model = scenario.current_model()
    if isinstance(model, ConstantCurrent) and not np.any(model.velocity(0.0, (0, 0, 0))):
        return None
    if isinstance(model, ConstantCurrent | GaussMarkovCurrent):
        return lambda t, pts, here: np.tile(here, (len(pts), 1))
    return lambda t, pts, here: np.array([model.velocity(t, p) for p in pts])


def _banner(snap: Snapshot) -> str:
    if snap.status == "no plan":
        return f"### ✖ No plan\n{snap.message}"
    if snap.status == "planning":
        return "### … planning"
    if snap.contacts:
        return f"### ⚠ Contact\nwith {', '.join(sorted(set(snap.contacts)))}"
    if snap.status == "done":
        return f"### ✔ Success\ngoal reached at t = {snap.t:.1f} s"
    if snap.status == "time_limit":
        return f"### ⏱ Time-out\nat t = {snap.t:.1f} s"
    if snap.status == "diverged":
        return "### ✖ Diverged"
    return ""
