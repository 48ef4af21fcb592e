"""The path manager's settings and the values it reads and hands out.

`GuidanceConfig` (the vector field's gains, the fillets' bank, radius and limits), the mode
literal, the autopilot guidance channel's property names (aircraft/*/Systems/*_autopilot.xml,
"AP guidance"), and the small records `harness.flight.guidance.PathManager` takes and gives:
the ownship state it reads, commands, legs, fillets and passed waypoints.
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


__all__ = [
    "DONE",
    "EAST_PER_RAD_PROPERTY",
    "ENGAGE_PROPERTY",
    "FILLET_BANK_MARGIN_RAD",
    "FT_M",
    "GAIN_PROPERTIES",
    "GRAVITY_MPS2",
    "LINE",
    "MODES",
    "MODE_PROPERTY",
    "ORBIT",
    "PASSED_TIME_PROPERTY",
    "SEGMENT_PROPERTIES",
    "Command",
    "Fillet",
    "GuidanceConfig",
    "GuidanceState",
    "Leg",
    "Mode",
    "PassedWaypoint",
]
