"""3D line-of-sight guidance (paper Eq. 17-18) with waypoint switching, in NED (z down).

Point mode (``mode="point"``, the paper): aim at the active waypoint,

    psi_d   = atan2(y_d - y, x_d - x)
    theta_d = atan2(-(z_d - z), sqrt((x_d - x)^2 + (y_d - y)^2))

so a deeper waypoint (z_d > z) gives theta_d < 0, nose down; straight below gives -pi/2.

Lookahead mode (``mode="lookahead"``, beyond the paper): Fossen's along-segment LOS in 3D.
For the segment p_prev -> p_k with azimuth pi_h = atan2(dy, dx) and elevation
pi_v = atan2(-dz, sqrt(dx^2 + dy^2)) (positive = climbing), the position's horizontal
cross-track error y_e (positive to starboard of the path) and vertical cross-track error z_e
(positive below the path, measured perpendicular to the path in its vertical plane) give

    psi_d   = pi_h - atan(y_e / lookahead)
    theta_d = pi_v + atan(z_e / lookahead_vertical)      (lookahead_vertical defaults to lookahead)

which steers onto the path line and then along it (it converges to the path rather than only to
the point). For a (near-)vertical segment the azimuth is undefined and psi_d falls back to the
point-mode bearing.

Switching (both modes): the active waypoint k advances when the vehicle is within
``acceptance_radius`` of it (default 3 m, about 2 hull lengths of the paper's 185 kg vehicle and
small against its ~20-60 m waypoint spacing) or, with ``switch_on_pass=True`` (default), when it
has passed the plane through p_k perpendicular to the segment (so a waypoint missed by more than
the radius is not circled forever). The plane rule applies to intermediate waypoints only: the
goal (the last waypoint) counts as reached within the acceptance radius alone, and a vehicle
that overshoots it is steered back at it with the point-mode bearing (``goal_on_pass=True``
restores the plane rule for the goal too). The first segment starts at ``start``
(constructor) or, if not given, at the position of the first :meth:`LOSGuidance.update`.
After the last waypoint is reached, ``done`` is True and the command holds the last segment's
azimuth with theta_d = 0.

``cross_track_error`` is the distance from the position to the active segment (clamped to its
end points). :meth:`LOSGuidance.update` uses plain floats and ``math`` only (it runs every
control step).

Laws (``law``, lookahead mode only): ``"los"`` (default) is the lookahead law above;
``"ilos"`` (Borhaug et al. 2008, integral) and ``"alos"`` (Fossen and Aguiar 2024, adaptive)
add a state per plane that removes the steady cross-track offset a constant current leaves
under plain LOS (y_e = Delta tan(asin(V_perp/u_r)) downstream of the path). The states advance
by forward Euler with the guidance period ``dt`` (constructor, or per call of ``update``) and see
only positions, never the current. Equations, gains, the projection bounds and the waypoint
switch rule are in :mod:`control.los_laws`. On a (near-)vertical segment the horizontal state
is frozen (psi_d is the point bearing there).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from control.los_laws import make_law

__all__ = ["DEFAULT_ACCEPTANCE_RADIUS", "DEFAULT_LOOKAHEAD", "LOSCommand", "LOSGuidance"]

DEFAULT_ACCEPTANCE_RADIUS: float = 3.0
#: Lookahead distance (m) for ``mode="lookahead"``; Fossen suggests 2-5 vehicle lengths.
DEFAULT_LOOKAHEAD: float = 6.0

_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class LOSCommand:
    """One guidance output. Angles in rad (NED: theta > 0 nose up, psi from north to east)."""

    psi_d: float
    theta_d: float
    waypoint_index: int
    done: bool
    cross_track_error: float
    #: Signed horizontal cross-track error y_e (m, + = starboard of the segment).
    cross_track_horizontal: float = 0.0
    #: Signed vertical cross-track error z_e (m, + = below the segment).
    cross_track_vertical: float = 0.0
    #: ILOS/ALOS horizontal state as an angle (rad): the crab angle it steers against.
    beta_hat: float = 0.0
    #: ILOS/ALOS vertical state as an angle (rad, + = noses up against a downward current).
    alpha_hat: float = 0.0


class _Segment:
    __slots__ = (
        "ax",
        "ay",
        "az",
        "bx",
        "by",
        "bz",
        "ch",
        "cv",
        "dx",
        "dy",
        "dz",
        "length2",
        "pi_h",
        "pi_v",
        "sh",
        "sv",
        "tx",
        "ty",
        "tz",
    )

    def __init__(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> None:
        self.ax, self.ay, self.az = a
        self.bx, self.by, self.bz = b
        self.dx = b[0] - a[0]
        self.dy = b[1] - a[1]
        self.dz = b[2] - a[2]
        self.length2 = self.dx * self.dx + self.dy * self.dy + self.dz * self.dz
        horiz = math.hypot(self.dx, self.dy)
        self.pi_h = math.atan2(self.dy, self.dx) if horiz > _EPS else math.nan
        self.pi_v = math.atan2(-self.dz, horiz) if self.length2 > _EPS * _EPS else 0.0
        self.ch = math.cos(self.pi_h) if horiz > _EPS else 1.0
        self.sh = math.sin(self.pi_h) if horiz > _EPS else 0.0
        self.cv = math.cos(self.pi_v)
        self.sv = math.sin(self.pi_v)
        length = math.sqrt(self.length2)
        if length > _EPS:
            self.tx, self.ty, self.tz = self.dx / length, self.dy / length, self.dz / length
        else:
            self.tx = self.ty = self.tz = 0.0


class LOSGuidance:
    """Waypoint-following LOS guidance.

    Args:
        waypoints: (N, 3) NED positions (m), followed in order.
        acceptance_radius: switching radius (m), default :data:`DEFAULT_ACCEPTANCE_RADIUS`.
        mode: ``"point"`` (paper Eq. 17-18) or ``"lookahead"`` (Fossen along-segment LOS).
        lookahead: lookahead distance (m) for ``"lookahead"``.
        switch_on_pass: also switch when passing the plane perpendicular to the segment at the
            waypoint.
        start: start of the first segment; default the first position given to ``update``.
        goal_on_pass: let passing the goal's plane count as reaching it (default False).
        law: ``"los"``, ``"ilos"`` or ``"alos"`` (the last two need ``mode="lookahead"``).
        dt: guidance update period (s) for the ILOS/ALOS states; ``update(..., dt=)``
            overrides it for one call.
        lookahead_vertical: Delta_v (m) for theta_d; default ``lookahead``.
        law_options: keywords of :func:`control.los_laws.make_law` (an unknown one raises
            TypeError): ``sigma``, ``sigma_vertical`` (ILOS, m/s, default design_speed / 4);
            ``gamma``, ``gamma_vertical`` (ALOS, rad/(m s), default design_speed / (4 Delta^2));
            ``beta_max`` (30 deg), ``alpha_max`` (20 deg): projection bounds of the estimates;
            ``on_switch`` (``"project"``, ``"keep"``, ``"reset"``): the states at a waypoint
            switch; ``design_speed`` (0.7 m/s): the speed the default gains are tuned for.
    """

    def __init__(
        self,
        waypoints: Sequence[Sequence[float]] | np.ndarray,
        acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS,
        mode: str = "point",
        lookahead: float = DEFAULT_LOOKAHEAD,
        switch_on_pass: bool = True,
        start: Sequence[float] | np.ndarray | None = None,
        *,
        law: str = "los",
        dt: float = 0.01,
        lookahead_vertical: float | None = None,
        goal_on_pass: bool = False,
        **law_options: float | str | None,
    ) -> None:
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 1:
            raise ValueError(f"waypoints must have shape (N, 3) with N >= 1, got {wp.shape}")
        if not np.all(np.isfinite(wp)):
            raise ValueError("waypoints must be finite")
        if mode not in ("point", "lookahead"):
            raise ValueError(f"mode must be 'point' or 'lookahead', got {mode!r}")
        if not acceptance_radius > 0:
            raise ValueError("acceptance_radius must be positive")
        if not lookahead > 0:
            raise ValueError("lookahead must be positive")
        delta_v = lookahead if lookahead_vertical is None else lookahead_vertical
        if not delta_v > 0:
            raise ValueError("lookahead_vertical must be positive")
        if law != "los" and mode != "lookahead":
            raise ValueError(f"law {law!r} needs mode='lookahead', got mode={mode!r}")
        if not dt > 0:
            raise ValueError("dt must be positive")
        self.waypoints: tuple[tuple[float, float, float], ...] = tuple(
            (float(p[0]), float(p[1]), float(p[2])) for p in wp
        )
        self.acceptance_radius = float(acceptance_radius)
        self.mode = mode
        self.lookahead = float(lookahead)
        self.lookahead_vertical = float(delta_v)
        self.law = law
        self.dt = float(dt)
        self._law = make_law(law, self.lookahead, self.lookahead_vertical, **law_options)
        self.switch_on_pass = bool(switch_on_pass)
        self.goal_on_pass = bool(goal_on_pass)
        self._start = None if start is None else tuple(float(v) for v in start)
        self.reset()

    def reset(self) -> None:
        """Back to the first waypoint (keeps ``start`` if it was given at construction).

        Also zeroes the ILOS/ALOS states: a new run must not inherit the last run's current.
        """
        self.index = 0
        self.done = False
        if self._law is not None:
            self._law.reset()
        self._segments: list[_Segment] | None = None
        if self._start is not None:
            self._build(self._start)

    def _build(self, start: tuple[float, ...]) -> None:
        pts = (start[:3], *self.waypoints)
        self._segments = [_Segment(pts[i], pts[i + 1]) for i in range(len(self.waypoints))]

    def hold(self, yaw: int, pitch: int) -> None:
        """Anti-windup for ILOS/ALOS: the directions (+1, -1, 0) in which the yaw and pitch
        moments could not be given (``control.allocation.Allocation.saturated``). The law's
        states then do not move the way that would ask for more of that moment: a larger
        horizontal state lowers psi_d (asks for a negative yaw moment), a larger vertical one
        raises theta_d (a positive pitch moment)."""
        if self._law is not None:
            self._law.hold_h = -yaw
            self._law.hold_v = pitch

    @property
    def active_waypoint(self) -> tuple[float, float, float]:
        return self.waypoints[self.index]

    @property
    def law_state(self) -> tuple[float, float]:
        """Raw ILOS (y_int, z_int) or ALOS (beta_hat, alpha_hat) states; (0, 0) for LOS."""
        return (0.0, 0.0) if self._law is None else (self._law.h, self._law.v)

    def update(self, position: Sequence[float] | np.ndarray, dt: float | None = None) -> LOSCommand:
        """Guidance command for the NED ``position`` (3,) (m); ``dt`` overrides ``self.dt``."""
        x = float(position[0])
        y = float(position[1])
        z = float(position[2])
        if self._segments is None:
            self._build((x, y, z))
        segs = self._segments
        assert segs is not None
        r2 = self.acceptance_radius * self.acceptance_radius
        last = len(segs) - 1
        while not self.done:
            s = segs[self.index]
            ex = x - s.bx
            ey = y - s.by
            ez = z - s.bz
            reached = ex * ex + ey * ey + ez * ez <= r2
            # Passing the plane switches intermediate waypoints only: the goal counts as
            # reached within the acceptance radius alone (unless goal_on_pass).
            passing = self.switch_on_pass and (self.index != last or self.goal_on_pass)
            if not reached and passing and s.length2 > 0.0:
                reached = ex * s.dx + ey * s.dy + ez * s.dz > 0.0
            if not reached:
                break
            if self.index == last:
                self.done = True
            else:
                self.index += 1
                if self._law is not None:
                    self._law.switch(s, segs[self.index])
        s = segs[self.index]
        # Distance to the active segment (clamped projection).
        px = x - s.ax
        py = y - s.ay
        pz = z - s.az
        if s.length2 > 0.0:
            u = (px * s.dx + py * s.dy + pz * s.dz) / s.length2
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
        else:
            u = 0.0
        qx = px - u * s.dx
        qy = py - u * s.dy
        qz = pz - u * s.dz
        cte = math.sqrt(qx * qx + qy * qy + qz * qz)
        # Signed cross-track errors in the path frame (horizontal normal, vertical normal).
        ye = -px * s.sh + py * s.ch
        ze = (px * s.ch + py * s.sh) * s.sv + pz * s.cv
        law = self._law
        beta = alpha = 0.0
        if self.done:
            psi_d = s.pi_h if not math.isnan(s.pi_h) else 0.0
            if law is not None:
                beta, alpha = law.beta_hat, law.alpha_hat
            return LOSCommand(psi_d, 0.0, self.index, True, cte, ye, ze, beta, alpha)
        dx = s.bx - x
        dy = s.by - y
        dz = s.bz - z
        # Past the end of the final segment without reaching the goal: head back for it.
        overshot = self.index == last and dx * s.dx + dy * s.dy + dz * s.dz < 0.0
        if self.mode == "point" or overshot:
            psi_d = math.atan2(dy, dx)
            theta_d = math.atan2(-dz, math.hypot(dx, dy))
        else:
            vertical = math.isnan(s.pi_h)
            if law is None:
                a_h = math.atan(ye / self.lookahead)
                a_v = math.atan(ze / self.lookahead_vertical)
            else:
                # The diagnostics are the states this command uses (before they advance).
                beta, alpha = law.beta_hat, law.alpha_hat
                a_h, a_v = law.step(ye, ze, self.dt if dt is None else dt, not vertical)
            psi_d = math.atan2(dy, dx) if vertical else s.pi_h - a_h
            theta_d = s.pi_v + a_v
            if theta_d > 0.5 * math.pi:
                theta_d = 0.5 * math.pi
            elif theta_d < -0.5 * math.pi:
                theta_d = -0.5 * math.pi
        if psi_d >= math.pi:
            psi_d -= 2.0 * math.pi
        elif psi_d < -math.pi:
            psi_d += 2.0 * math.pi
        return LOSCommand(psi_d, theta_d, self.index, False, cte, ye, ze, beta, alpha)
