"""The path manager: waypoints in, course, altitude and airspeed commands out.

Straight legs are followed with the vector field of Beard & McLain (2012), ch. 10
(chi_c = chi_q - chi_inf * 2/pi * atan(k_path * e_py)); corners are flown as fillets, their
alg. 6 (the line up to the fillet's half-plane, an orbit of radius R, then the next line);
waypoints switch by half-planes. The horizontal geometry is in (north, east); the altitude
command climbs or descends along each leg in proportion to the leg's progress.

Two guards make any waypoint list flyable to its end, every waypoint passed in order. A fillet
is left in H(x, q_next) only on the exit's side of its centre: past a 90 degree turn the next
leg points back, so the exit half-plane, shifted early by the transition lead, can hold the
fillet's own entry (the corner would be passed unflown and the next fillet entered from
afar). And the orbit command never points past the centre (the turn feed-forward is capped
there: far out it would leave the field without a steady heading), and it is, like the
line's, within pi of the current course: the turn meant is the one any course loop makes
(the autopilot wraps its course error).

The field and the switching run inside JSBSim, at the flight rate, in the autopilot's "AP
guidance" channel (aircraft/*/Systems/*_autopilot.xml; docs/guidance.md): `PathManager` builds
the path's segments (a leg, its fillet, the line after it) and hands one at a time to the
autopilot (`segment_values()`, written by harness.flight.mission.GuidedOwnship); the autopilot
flies it through its switches and reports when it ends, and `advance()` then moves on to the
next. tests/harness/guidance_reference.py keeps the same field in Python, to check the XML
against.

The settings and records are in harness.flight.guidance_config, the segments' geometry in
harness.flight.guidance_segments; every public name is importable from here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from harness.flight.errors import FlightParameterError
from harness.flight.guidance_config import (
    DONE,
    EAST_PER_RAD_PROPERTY,
    ENGAGE_PROPERTY,
    FILLET_BANK_MARGIN_RAD,
    FT_M,
    GAIN_PROPERTIES,
    GRAVITY_MPS2,
    LINE,
    MODE_PROPERTY,
    MODES,
    ORBIT,
    PASSED_TIME_PROPERTY,
    SEGMENT_PROPERTIES,
    Command,
    Fillet,
    GuidanceConfig,
    GuidanceState,
    Leg,
    Mode,
    PassedWaypoint,
)
from harness.flight.guidance_segments import (
    Segment,
    as_point,
    build_segment,
    build_segments,
    leg_directions,
)

_HALF_PI = 0.5 * math.pi


class PathManager:
    """Flies a waypoint path: vector-field lines, fillet corners, half-plane switching.

    The path is `start_ned` followed by `waypoints_ned` (NED metres; leading waypoints within
    `config.min_leg_m` of the start are dropped). Waypoints are passed by half-plane switching:
    a corner when the orbit leaves its fillet, the last waypoint when the aircraft crosses the
    line through it normal to the last leg; then `done` is true and the aircraft keeps
    following the last leg's line, beyond its end, at the last altitude.
    """

    def __init__(
        self,
        waypoints_ned: Sequence[Sequence[float]],
        start_ned: Sequence[float],
        airspeed_mps: float,
        config: GuidanceConfig | None = None,
    ) -> None:
        self.config = config if config is not None else GuidanceConfig()
        airspeed = float(airspeed_mps)
        if not (math.isfinite(airspeed) and airspeed > 0.0):
            raise FlightParameterError(
                "PathManager", "airspeed_mps", f"must be positive, got {airspeed_mps}"
            )
        self.airspeed_mps = airspeed
        self.fillet_radius_m = self.config.fillet_radius(airspeed)
        self._field_gain = self.config.chi_inf_rad / _HALF_PI  # chi_inf * 2 / pi
        self._k_path = self.config.k_path_per_m
        self._k_orbit = self.config.k_orbit
        self._transition_lead_s = self.config.transition_lead_s
        self._altitude_lead_s = self.config.altitude_lead_s
        kp = self.config.course_kp
        self._inv_course_kp = 0.0 if kp is None else 1.0 / kp
        self._passed: list[PassedWaypoint] = []
        # Read-only figures, plain attributes (refreshed from the autopilot by
        # GuidedOwnship.figures(), which the recorder calls at 10 Hz): the mode ("line",
        # "orbit" in a fillet, "done"), the active leg's number (0 for the first, +1 at each
        # switch and each replan), and the position relative to the line flown (m;
        # cross-track positive right of the line).
        self.mode = LINE
        self.leg_number = 0
        self.cross_track_m = 0.0
        self.along_track_m = 0.0
        self._start = as_point(start_ned, "start_ned", "PathManager")
        self._state: GuidanceState | None = None
        self._altitude_cmd_m: float | None = None
        self._set_path(self._start, waypoints_ned, drop_behind=False)

    # -- the path -----------------------------------------------------------------------
    def _set_path(
        self,
        anchor: tuple[float, float, float],
        waypoints_ned: Sequence[Sequence[float]],
        drop_behind: bool,
    ) -> None:
        source = "PathManager"
        points = [as_point(w, f"waypoints_ned[{i}]", source) for i, w in enumerate(waypoints_ned)]
        if not points:
            raise FlightParameterError(source, "waypoints_ned", "needs at least one waypoint")
        min_leg = self.config.min_leg_m
        if drop_behind and self._state is not None:
            chi = float(self._state.course_rad)
            un, ue = math.cos(chi), math.sin(chi)
        else:
            un = ue = 0.0
        near_behind = self.fillet_radius_m  # behind and nearer than this: unflyable without a loop
        while len(points) > 1:
            dn, de = points[0][0] - anchor[0], points[0][1] - anchor[1]
            dist = math.hypot(dn, de)
            if dist >= min_leg and (dist >= near_behind or dn * un + de * ue >= 0.0):
                break
            points.pop(0)
        if math.hypot(points[0][0] - anchor[0], points[0][1] - anchor[1]) < min_leg:
            raise FlightParameterError(
                source, "waypoints_ned", f"the only waypoint is within {min_leg} m of the start"
            )
        for i in range(1, len(points)):
            if math.hypot(points[i][0] - points[i - 1][0], points[i][1] - points[i - 1][1]) < (
                min_leg
            ):
                raise FlightParameterError(
                    source,
                    f"waypoints_ned[{i}]",
                    f"is horizontally within {min_leg} m of the waypoint before it",
                )
        self._path = path = [anchor, *points]
        self._dirs = leg_directions(path)
        self._ends = tuple(points)
        self._index = 0
        self._seg = self._segment(0)
        self.mode = LINE

    def _segment(self, k: int) -> Segment:
        return build_segment(
            k, self._path, self._dirs, self.fillet_radius_m, self.airspeed_mps, self.config
        )

    def replace_ahead(self, waypoints_ned: Sequence[Sequence[float]]) -> None:
        """Replace every waypoint ahead with `waypoints_ned`.

        The new path starts at the anchor: the position of the latest `update()` (the start
        before any), at the altitude last commanded. So the current leg runs from there to the
        first new waypoint. Leading waypoints within `config.min_leg_m` of the anchor, or
        behind it (on the far side of the line through the anchor normal to the current
        course) and nearer than one fillet radius, are dropped (a planner's start node, say):
        the last waypoint is always kept, and raises `FlightParameterError` if it is within
        `min_leg_m`. Waypoints passed so far stay in `passed`; `done` becomes false again;
        the leg number advances.
        """
        if self._state is None:
            n, e, d = self._start
        else:
            n, e, d = (float(v) for v in self._state.position_ned)
        if self._altitude_cmd_m is not None:
            d = -self._altitude_cmd_m
        self._set_path((n, e, d), waypoints_ned, drop_behind=True)
        self.leg_number += 1

    # -- reading it ---------------------------------------------------------------------
    @property
    def done(self) -> bool:
        """True once the last waypoint has been passed."""
        return self.mode == DONE

    @property
    def active_leg(self) -> Leg:
        """The leg being flown (the last one once done); a fillet belongs to the leg before it."""
        seg = self._seg
        return Leg(self.leg_number, seg.start, seg.end)

    @property
    def remaining_waypoints(self) -> tuple[tuple[float, float, float], ...]:
        """The waypoints not yet passed, the active target first; empty once done."""
        return () if self.mode == DONE else self._ends[self._index :]

    @property
    def path_ned(self) -> tuple[tuple[float, float, float], ...]:
        """The current path: its start (the anchor) and every waypoint."""
        return (self._path[0], *self._ends)

    @property
    def fillets(self) -> tuple[Fillet | None, ...]:
        """The fillet of each corner of the current path (None: a sharp or straight corner)."""
        segs = build_segments(self._path, self.fillet_radius_m, self.airspeed_mps, self.config)
        return tuple(
            Fillet(
                (s.cn, s.ce),
                s.radius_m,
                s.lam,
                (s.end[0] - s.tangent_m * s.qn, s.end[1] - s.tangent_m * s.qe),
                (s.end[0] + s.tangent_m * s.xqn, s.end[1] + s.tangent_m * s.xqe),
            )
            if s.fillet
            else None
            for s in segs[:-1]
        )

    @property
    def passed(self) -> tuple[PassedWaypoint, ...]:
        """Every waypoint passed by half-plane switching, in order."""
        return tuple(self._passed)

    # -- flying it ----------------------------------------------------------------------
    def _advance(self, time_s: float) -> None:
        seg = self._seg
        self._passed.append(PassedWaypoint(seg.end, float(time_s), self.leg_number))
        if self._index + 1 < len(self._dirs):
            self._index += 1
            self._seg = self._segment(self._index)
            self.mode = LINE
            self.leg_number += 1
        else:
            self.mode = DONE

    def observe(self, state: GuidanceState, altitude_cmd_m: float | None) -> None:
        """The ownship's latest state and commanded altitude: `replace_ahead` anchors there."""
        self._state = state
        self._altitude_cmd_m = altitude_cmd_m

    def refresh(self, mode: Mode, cross_track_m: float, along_track_m: float) -> None:
        """The read-only figures as the autopilot flies them now (a fillet's "orbit", the
        position relative to the line); the booked "done" stays."""
        if self.mode != DONE:
            self.mode = mode
        self.cross_track_m = cross_track_m
        self.along_track_m = along_track_m

    def advance(self, time_s: float) -> None:
        """The active segment has ended at `time_s` (the autopilot switched past its
        waypoint): the waypoint is passed, the next leg becomes active (or the path is done)."""
        if self.mode != DONE:
            self._advance(time_s)

    def segment_values(self) -> tuple[float, ...]:
        """The active segment and the line after it, in SEGMENT_PROPERTIES' order: what the
        autopilot's guidance channel flies until the segment ends. After the last leg the
        line after it is the last leg again, at its end's altitude (flown on once done)."""
        seg = self._seg
        if self._index + 1 < len(self._dirs):
            nxt = self._segment(self._index + 1)
            h0 = nxt.h0
        else:
            nxt, h0 = seg, seg.h1
        return (
            seg.qn,
            seg.qe,
            seg.chi_q,
            seg.r_cross,
            seg.r_dot,
            seg.length_m,
            seg.h0,
            seg.h1,
            seg.z_dot,
            seg.tangent_m,
            1.0 if seg.fillet else 0.0,
            seg.cn,
            seg.ce,
            seg.radius_m if seg.fillet else 1.0,
            seg.lam,
            seg.ff_per_mps * FT_M,
            seg.xqn,
            seg.xqe,
            seg.x_dot,
            seg.sn,
            seg.se,
            seg.s_dot,
            seg.arc_start_rad,
            seg.arc_rad,
            nxt.qn,
            nxt.qe,
            nxt.chi_q,
            nxt.r_cross,
            nxt.r_dot,
            nxt.length_m,
            h0,
            nxt.h1,
        )

    def gain_values(self) -> tuple[float, ...]:
        """The field's settings, in GAIN_PROPERTIES' order (written once per flight)."""
        return (
            self._field_gain,
            self._k_path,
            self._k_orbit,
            self._transition_lead_s * FT_M,
            self._altitude_lead_s * FT_M,
            self._inv_course_kp,
        )


__all__ = [
    "DONE",
    "EAST_PER_RAD_PROPERTY",
    "ENGAGE_PROPERTY",
    "FILLET_BANK_MARGIN_RAD",
    "FT_M",
    "GAIN_PROPERTIES",
    "GRAVITY_MPS2",
    "MODE_PROPERTY",
    "PASSED_TIME_PROPERTY",
    "SEGMENT_PROPERTIES",
    "LINE",
    "MODES",
    "ORBIT",
    "Command",
    "Fillet",
    "GuidanceConfig",
    "GuidanceState",
    "Leg",
    "Mode",
    "PassedWaypoint",
    "PathManager",
]
