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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Final, Literal, NamedTuple, Protocol, get_args

from harness.flight.errors import FlightParameterError

GRAVITY_MPS2 = 9.80665
_HALF_PI = 0.5 * math.pi
# Fillets bank at least this much less than the autopilot's bank limit (transients, wind).
FILLET_BANK_MARGIN_RAD = math.radians(10.0)

# The path manager's mode: on a line, in a fillet's orbit, or past the last waypoint.
Mode = Literal["line", "orbit", "done"]
MODES: tuple[Mode, ...] = get_args(Mode)
LINE: Final[Mode] = "line"
ORBIT: Final[Mode] = "orbit"
DONE: Final[Mode] = "done"


# The autopilot's guidance channel (aircraft/*/Systems/*_autopilot.xml, "AP guidance"): the
# segment flown, written by `PathManager.segment_values()` (the line, its fillet, the line
# after it), and the field's settings (`gain_values()`). "next-*" is the line after the
# segment (its length and end altitude are also what the fillet's altitude profile reads).
SEGMENT_PROPERTIES = tuple(
    f"ap/guidance/{name}"
    for name in (
        "qn",
        "qe",
        "chi-q-rad",
        "r-cross-m",
        "r-dot-m",
        "length-m",
        "h0-m",
        "h1-m",
        "z-dot-m",
        "tangent-m",
        "fillet",
        "cn-m",
        "ce-m",
        "radius-m",
        "lam",
        "ff-per-fps",
        "xqn",
        "xqe",
        "x-dot-m",
        "sn-m",
        "se-m",
        "s-dot-m",
        "arc-start-rad",
        "arc-rad",
        "next-qn",
        "next-qe",
        "next-chi-q-rad",
        "next-r-cross-m",
        "next-r-dot-m",
        "next-length-m",
        "next-h0-m",
        "next-h1-m",
    )
)
GAIN_PROPERTIES = tuple(
    f"ap/guidance/{name}"
    for name in (
        "field-gain",
        "k-path-per-m",
        "k-orbit",
        "transition-lead-s-per-fps",
        "altitude-lead-s-per-fps",
        "inv-course-kp",
    )
)
# The channel's state: 0 line, 1 fillet, 2 the segment ended (flying the line after it).
MODE_PROPERTY = "ap/guidance/mode"
PASSED_TIME_PROPERTY = "ap/guidance/passed-time-s"  # when the segment ended; -1 before
ENGAGE_PROPERTY = "ap/guidance/engage"
EAST_PER_RAD_PROPERTY = "ap/guidance/east-per-rad"  # east (m) per rad of longitude, N cos(lat)
FT_M = 0.3048  # JSBSim's ground speed is in ft/s: the per-speed settings are per ft/s there


@dataclass(frozen=True)
class GuidanceConfig:
    """Settings of the path manager (angles in radians, distances in metres).

    The fillet radius is `fillet_radius_m` when given, else V^2 / (g tan(fillet_bank_rad)) with
    V = airspeed + design_wind_mps: the turn a coordinated bank of `fillet_bank_rad` flies at
    the fastest ground speed expected. Keep that bank below the autopilot's bank limit (the
    aircraft's [limits] bank_rad, aircraft.toml), so that transients leave some authority:
    `for_bank_limit` gives the loop's config for an aircraft's limit.

    The autopilot's course loop is proportional (roll = course_kp * course error), so a steady
    turn needs a course error of bank / course_kp. In a fillet the command leads the orbit's
    tangent by atan(Va Vg / (g R)) / course_kp (turn feed-forward, Vg the ground speed); None
    leaves the lead out. The aircraft takes time to roll in and out, so the fillet's entry and
    exit half-planes are crossed `transition_lead_s` of flight (at the ground speed) early.
    Likewise the altitude loop is proportional (climb rate = k_h * error, k_h 0.7 /s), so a
    climb along a leg would lag by rate / k_h: the altitude command is read from the leg's
    profile `altitude_lead_s` (1 / k_h) of flight ahead.

    The defaults were tuned in flight against the Aerosonde autopilot
    (aircraft/aerosonde/Systems/aerosonde_autopilot.xml: ap/gain/course-kp 1.2,
    ap/gain/altitude-kp 0.7; its aircraft.toml's bank limit 0.5236 rad, 30 degrees): on the
    legs of an 800 m square, 150 m past each corner, the cross-track error stays near 1 m in
    still air and under 5 m in moderate turbulence or a 5 m/s wind
    (tests/harness/test_mission.py). `course_kp` 1.0, below the autopilot's 1.2,
    is the tuned value: the extra lead makes up for the roll-in lag. Retune these when the
    autopilot's gains change.
    """

    chi_inf_rad: float = math.radians(60.0)  # course offset far from the line (0, pi/2]
    k_path_per_m: float = 0.04  # line field gain: how sharply the course turns onto the line
    k_orbit: float = 2.0  # orbit field gain (dimensionless, per fillet radius)
    fillet_bank_rad: float = math.radians(20.0)  # 10 deg below the Aerosonde's limit: wind
    fillet_radius_m: float | None = None
    design_wind_mps: float = 0.0  # fillets are sized for a ground speed of airspeed + this
    course_kp: float | None = 1.0  # roll per rad of course error assumed by the feed-forward
    transition_lead_s: float = 1.0  # fillet half-planes are crossed this much time early
    altitude_lead_s: float = 1.43  # the altitude profile is read this much flight time ahead
    max_fillet_fraction: float = 0.5  # a fillet uses at most this share of each adjacent leg
    min_fillet_radius_fraction: float = 0.25  # below this share of R a corner gets no fillet
    min_corner_rad: float = math.radians(1.0)  # turns smaller than this get no fillet
    min_leg_m: float = 5.0  # shortest horizontal leg; nearer leading waypoints are dropped

    def __post_init__(self) -> None:
        src = "GuidanceConfig"
        if not 0.0 < self.chi_inf_rad <= _HALF_PI:
            raise FlightParameterError(
                src, "chi_inf_rad", f"must be in (0, pi/2], got {self.chi_inf_rad}"
            )
        for name in ("transition_lead_s", "altitude_lead_s", "design_wind_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise FlightParameterError(src, name, f"must be a number >= 0, got {value}")
        for name in ("k_path_per_m", "k_orbit", "min_leg_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise FlightParameterError(src, name, f"must be a positive number, got {value}")
        if not 0.0 < self.fillet_bank_rad < _HALF_PI:
            raise FlightParameterError(
                src, "fillet_bank_rad", f"must be in (0, pi/2), got {self.fillet_bank_rad}"
            )
        if self.fillet_radius_m is not None and not (
            math.isfinite(self.fillet_radius_m) and self.fillet_radius_m > 0.0
        ):
            raise FlightParameterError(
                src, "fillet_radius_m", f"must be positive, got {self.fillet_radius_m}"
            )
        if self.course_kp is not None and not (
            math.isfinite(self.course_kp) and self.course_kp > 0.0
        ):
            raise FlightParameterError(
                src, "course_kp", f"must be positive or None, got {self.course_kp}"
            )
        if not 0.0 < self.max_fillet_fraction <= 1.0:
            raise FlightParameterError(src, "max_fillet_fraction", "must be in (0, 1]")
        if not 0.0 <= self.min_fillet_radius_fraction <= 1.0:
            raise FlightParameterError(src, "min_fillet_radius_fraction", "must be in [0, 1]")
        if not 0.0 <= self.min_corner_rad < math.pi:
            raise FlightParameterError(src, "min_corner_rad", "must be in [0, pi)")

    @classmethod
    def for_bank_limit(cls, bank_limit_rad: float) -> GuidanceConfig:
        """The defaults, their fillets banked at least FILLET_BANK_MARGIN_RAD below an
        aircraft's bank limit (at most half of it below: a small limit keeps some fillet)."""
        default = cls()
        if default.fillet_bank_rad <= bank_limit_rad - FILLET_BANK_MARGIN_RAD:
            return default
        bank = max(bank_limit_rad - FILLET_BANK_MARGIN_RAD, 0.5 * bank_limit_rad)
        return replace(default, fillet_bank_rad=bank)

    def fillet_radius(self, airspeed_mps: float) -> float:
        """The fillet radius in metres for this airspeed."""
        if self.fillet_radius_m is not None:
            return self.fillet_radius_m
        speed = airspeed_mps + self.design_wind_mps
        return speed * speed / (GRAVITY_MPS2 * math.tan(self.fillet_bank_rad))


class GuidanceState(Protocol):
    """What the path manager reads from the ownship (an `OwnshipSnapshot` has it)."""

    @property
    def time_s(self) -> float: ...

    @property
    def position_ned(self) -> Sequence[float]: ...

    @property
    def velocity_ned(self) -> Sequence[float]: ...

    @property
    def course_rad(self) -> float: ...


class Command(NamedTuple):
    """Autopilot targets: course over ground, altitude (= -down) and airspeed.

    A NamedTuple, as it is made at every guidance update (cheaper than a frozen dataclass).
    """

    course_rad: float
    altitude_m: float
    airspeed_mps: float


@dataclass(frozen=True, slots=True)
class PassedWaypoint:
    """A waypoint passed by half-plane switching: where, when, and the leg that ended there."""

    waypoint_ned: tuple[float, float, float]
    time_s: float
    leg: int


@dataclass(frozen=True, slots=True)
class Leg:
    """A leg of the path: `number` counts legs since the start (monotonic across replans)."""

    number: int
    start_ned: tuple[float, float, float]
    end_ned: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Fillet:
    """The orbit that rounds a corner: tangent to the leg in at `entry_ne`, to the leg out at
    `exit_ne`; `direction` +1 turns clockwise seen from above (right), -1 left."""

    centre_ne: tuple[float, float]
    radius_m: float
    direction: float
    entry_ne: tuple[float, float]
    exit_ne: tuple[float, float]


class _Segment(NamedTuple):
    """One leg with its precomputed switching geometry (plain floats for update()). A tuple:
    a replan builds a path's worth of them, and a tuple is built in a tenth of the time."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    rn: float  # start, horizontal
    re: float
    qn: float  # unit horizontal direction
    qe: float
    chi_q: float
    length_m: float
    h0: float  # altitudes at the ends
    h1: float
    zn: float  # the line mode ends in the half-plane H(z, q) (alg. 6, state 1)
    ze: float
    r_dot: float  # start . q and start x q: along- and cross-track offsets of the start
    r_cross: float
    z_dot: float  # z . q: the half-plane's offset
    fillet: bool = False
    cn: float = 0.0  # fillet orbit: centre, radius, direction (+1 clockwise seen from above)
    ce: float = 0.0
    radius_m: float = 0.0
    lam: float = 0.0
    ff_per_mps: float = 0.0  # turn feed-forward: tan(bank) per m/s of ground speed
    tangent_m: float = 0.0  # corner to the fillet's tangent points
    xn: float = 0.0  # the orbit ends in the half-plane H(x, q_next) (alg. 6, state 2)
    xe: float = 0.0
    xqn: float = 0.0
    xqe: float = 0.0
    x_dot: float = 0.0  # x . q_next
    sn: float = 0.0  # x - c: the exit's side of the centre (exit needs (p - c) . (x - c) >= 0)
    se: float = 0.0
    s_dot: float = 0.0  # c . (x - c)
    next_h1: float = 0.0  # the next leg's end altitude and length: the orbit already reads
    next_length_m: float = 1.0  # the next leg's altitude profile, so that it goes on smoothly
    arc_start_rad: float = 0.0  # the bearing of the fillet's entry from its centre
    arc_rad: float = 1.0  # the fillet's turn


def _point(value: object, field: str, source: str) -> tuple[float, float, float]:
    try:
        n, e, d = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        problem = f"must be 3 numbers (north, east, down), got {value!r}"
        raise FlightParameterError(source, field, problem) from None
    if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(d)):
        raise FlightParameterError(source, field, f"must be finite, got {value!r}")
    return (n, e, d)


def _directions(path: Sequence[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """Per leg path[k] -> path[k+1]: the unit horizontal direction and the horizontal length."""
    dirs = []
    for k in range(1, len(path)):
        dn = path[k][0] - path[k - 1][0]
        de = path[k][1] - path[k - 1][1]
        length = math.hypot(dn, de)
        dirs.append((dn / length, de / length, length))
    return dirs


def _segment(
    k: int,
    path: Sequence[tuple[float, float, float]],
    dirs: Sequence[tuple[float, float, float]],
    radius_m: float,
    airspeed_mps: float,
    config: GuidanceConfig,
) -> _Segment:
    """Leg k, path[k] -> path[k+1], with the fillet of its corner into leg k + 1 (alg. 6).
    Built when the path manager reaches it: a replan's later legs are often never flown."""
    n_legs = len(path) - 1
    qn, qe, length = dirs[k]
    start, end = path[k], path[k + 1]
    # the last waypoint, or a corner without fillet: switch on passing the waypoint
    line = (
        start,
        end,
        start[0],
        start[1],
        qn,
        qe,
        math.atan2(qe, qn),
        length,
        -start[2],
        -end[2],
        end[0],
        end[1],
        start[0] * qn + start[1] * qe,  # r_dot
        qn * start[1] - qe * start[0],  # r_cross
        end[0] * qn + end[1] * qe,  # z_dot
    )
    if k == n_legs - 1:
        return _Segment(*line)
    on, oe, out_length = dirs[k + 1]
    turn = math.acos(max(-1.0, min(1.0, qn * on + qe * oe)))  # heading change, pi - rho
    radius, tangent = radius_m, radius_m * math.tan(0.5 * turn)  # R / tan(rho/2)
    limit = config.max_fillet_fraction * min(length, out_length)
    if turn >= config.min_corner_rad and tangent > limit:
        radius, tangent = limit / math.tan(0.5 * turn), limit
    if turn < config.min_corner_rad or radius < config.min_fillet_radius_fraction * radius_m:
        return _Segment(*line)
    bn, be = qn - on, qe - oe  # towards the centre, from the corner: -(q_in - q_out)
    norm = math.hypot(bn, be)
    centre = radius / math.cos(0.5 * turn)  # R / sin(rho/2)
    kp = config.course_kp
    cn, ce = end[0] - centre * bn / norm, end[1] - centre * be / norm
    xn, xe = end[0] + tangent * on, end[1] + tangent * oe
    zn, ze = end[0] - tangent * qn, end[1] - tangent * qe
    return _Segment(
        *line[:10],
        zn,
        ze,
        line[12],
        line[13],
        zn * qn + ze * qe,  # z_dot
        True,
        cn,
        ce,
        radius,
        1.0 if qn * oe - qe * on > 0.0 else -1.0,  # lam
        0.0 if kp is None else airspeed_mps / (GRAVITY_MPS2 * radius),  # ff_per_mps
        tangent,
        xn,
        xe,
        on,
        oe,
        xn * on + xe * oe,  # x_dot
        xn - cn,  # sn, se
        xe - ce,
        cn * (xn - cn) + ce * (xe - ce),  # s_dot
        -path[k + 2][2],  # next_h1
        out_length,
        math.atan2(ze - ce, zn - cn),  # arc_start_rad
        turn,
    )


def _segments(
    path: list[tuple[float, float, float]],
    radius_m: float,
    airspeed_mps: float,
    config: GuidanceConfig,
) -> tuple[_Segment, ...]:
    """Every leg of path with its fillet (`_segment`)."""
    dirs = _directions(path)
    return tuple(
        _segment(k, path, dirs, radius_m, airspeed_mps, config) for k in range(len(path) - 1)
    )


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
        self._start = _point(start_ned, "start_ned", "PathManager")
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
        points = [_point(w, f"waypoints_ned[{i}]", source) for i, w in enumerate(waypoints_ned)]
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
        self._dirs = _directions(path)
        self._ends = tuple(points)
        self._index = 0
        self._seg = self._segment(0)
        self.mode = LINE

    def _segment(self, k: int) -> _Segment:
        return _segment(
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
        segs = _segments(self._path, self.fillet_radius_m, self.airspeed_mps, self.config)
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
    "FT_M",
    "GAIN_PROPERTIES",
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
