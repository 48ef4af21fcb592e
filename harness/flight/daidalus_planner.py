"""The planner of the `daidalus` equipage: DAIDALUS's guidance at each surveillance update,
turned into the decision the loop flies.

At each surveillance update the planner sets the ownship's state and every track's (NED to
DAIDALUS's East-North-Up, each track at its own measurement time, which DAIDALUS projects to
the ownship's; a track missing from an update is coasted from its last measurement for
`coast_s`), then reads DAIDALUS's guidance in one dimension (`maneuver`): the horizontal
direction (track), the vertical speed or the altitude. Per update:

- the current value in a conflict band: fly DAIDALUS's preferred resolution (from recovery
  bands when no conflict-free value is left: counted "recovery"); when there is none (NaN,
  or infinite: no resolution that way within the aircraft's limits), hold what is flown (the
  resolution held, else the current course and altitude): counted "no_resolution";
- the current value clear but the mission's (straight back to w_f) in a band: fly on what is
  flown (the resolution held, else the current course and altitude);
- both clear: the resolution is flown on for `threat_hold_s`, then released.

What is flown becomes waypoints by the resolvers' own geometry
(planner.resolution.resolution_waypoints), so the same path manager flies every equipage. The
kinematic parameters come from the flown aircraft's limits (`kinematics_for`), as the
resolvers' do (harness.flight.config.resolver_limits).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from encounters.errors import InputError
from harness.flight.daidalus_java import CONFIGURATIONS, jvm
from harness.flight.errors import FlightConfigError
from harness.flight.surveillance import Observation
from planner import Decision
from planner.avoidance import OwnshipMotion, Vec3
from planner.resolution import (
    GRAVITY_MPS2,
    FloatArray,
    ResolutionConfig,
    rejoin_velocity,
    resolution_waypoints,
)

if TYPE_CHECKING:
    from aircraft.data import Limits

MANEUVERS = ("horizontal", "vertical_speed", "altitude")
COUNTS = ("resolution", "recovery", "no_resolution")
OWNSHIP_ID = "__ownship__"


@dataclass(frozen=True)
class DaidalusSettings:
    """Settings of the `daidalus` equipage.

    configuration: "sUAS" (the project's), "DO_365B_no_SUM" (NASA's) or a path to a DAIDALUS
        configuration file.
    maneuver: the dimension of DAIDALUS's guidance flown: "horizontal" (direction),
        "vertical_speed" or "altitude".
    threat_hold_s: a resolution is flown on this long after the last update that found a
        conflict (as the resolvers' threat_hold_s).
    coast_s: a track missing from an update is handed to DAIDALUS from its last measurement
        while younger than this (DAIDALUS projects it to the update's time).
    sensor_range_m: the surveillance range the equipage needs (the resolvers').
    """

    configuration: str = "sUAS"
    maneuver: str = "horizontal"
    threat_hold_s: float = 3.0
    coast_s: float = 3.0
    sensor_range_m: float = 4000.0

    def __post_init__(self) -> None:
        if not isinstance(self.configuration, str) or not self.configuration:
            raise FlightConfigError(
                "daidalus.configuration",
                f"must be one of {CONFIGURATIONS} or a path, got {self.configuration!r}",
            )
        if self.maneuver not in MANEUVERS:
            raise FlightConfigError(
                "daidalus.maneuver", f"must be one of {MANEUVERS}, got {self.maneuver!r}"
            )
        for name in ("threat_hold_s", "coast_s", "sensor_range_m"):
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and math.isfinite(value) and value >= 0
            if not ok or (name == "sensor_range_m" and value == 0):
                raise FlightConfigError(
                    f"daidalus.{name}",
                    f"must be a number "
                    f"{'> 0' if name == 'sensor_range_m' else '>= 0'}, "
                    f"got {value!r}",
                )
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class Kinematics:
    """DAIDALUS's kinematic parameters and vertical speed range, SI units (rad, m/s, m/s^2).

    DAIDALUS takes one of a turn rate and a bank angle; the bank angle is the autopilot's
    limit, so the turn rate is 0."""

    bank_angle_rad: float
    turn_rate_rps: float
    vertical_rate_mps: float
    min_vertical_speed_mps: float
    max_vertical_speed_mps: float
    horizontal_accel_mps2: float
    vertical_accel_mps2: float

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def kinematics_for(limits: Limits) -> Kinematics:
    """DAIDALUS's kinematic parameters from the flown aircraft's autopilot limits:

    - turns at the bank limit (DAIDALUS's turn rate g tan(bank) / V, as `bands` projects);
    - the vertical rate of altitude manoeuvres: the smaller of the climb and descent limits
      (the resolvers' one rate, harness.flight.config.resolver_limits);
    - vertical speeds from minus the descent limit to the climb limit;
    - vertical acceleration g (1 / cos(bank) - 1): the load-factor increment of the steepest
      turn the autopilot may fly, as what it may pull to change its vertical speed;
    - horizontal acceleration 0: the autopilot holds its airspeed and no resolution flown
      changes it, so the speed bands (unused) are computed as instantaneous.
    """
    bank = float(limits.bank_rad)
    return Kinematics(
        bank_angle_rad=bank,
        turn_rate_rps=0.0,
        vertical_rate_mps=float(min(limits.climb_rate_mps, limits.descent_rate_mps)),
        min_vertical_speed_mps=-float(limits.descent_rate_mps),
        max_vertical_speed_mps=float(limits.climb_rate_mps),
        horizontal_accel_mps2=0.0,
        vertical_accel_mps2=GRAVITY_MPS2 * (1.0 / math.cos(bank) - 1.0),
    )


class _Dimension:
    """One dimension of DAIDALUS's guidance: the calls that read it, and the value the ownship
    flies (now, straight back to the mission) in DAIDALUS's internal units."""

    def __init__(self, maneuver: str, daa: Any) -> None:
        if maneuver == "horizontal":
            self.region = daa.regionOfHorizontalDirection
            self.preferred = daa.preferredHorizontalDirectionRightOrLeft
            self.resolution = daa.horizontalDirectionResolution
            self.recovery = daa.horizontalDirectionRecoveryInformation
            self.peripheral = daa.peripheralHorizontalDirectionBandsAircraft
        elif maneuver == "vertical_speed":
            self.region = daa.regionOfVerticalSpeed
            self.preferred = daa.preferredVerticalSpeedUpOrDown
            self.resolution = daa.verticalSpeedResolution
            self.recovery = daa.verticalSpeedRecoveryInformation
            self.peripheral = daa.peripheralVerticalSpeedBandsAircraft
        else:
            self.region = daa.regionOfAltitude
            self.preferred = daa.preferredAltitudeUpOrDown
            self.resolution = daa.altitudeResolution
            self.recovery = daa.altitudeRecoveryInformation
            self.peripheral = daa.peripheralAltitudeBandsAircraft
        self.maneuver = maneuver

    def values(
        self, position: FloatArray, velocity: FloatArray, back: FloatArray, w_f: Vec3
    ) -> tuple[float, float]:
        """(the ownship's value now, the mission's): track (rad from north), vertical speed
        (m/s up) or altitude (m)."""
        if self.maneuver == "horizontal":
            return (
                math.atan2(velocity[1], velocity[0]) % (2 * math.pi),
                math.atan2(back[1], back[0]) % (2 * math.pi),
            )
        if self.maneuver == "vertical_speed":
            return -float(velocity[2]), -float(back[2])
        return -float(position[2]), -float(w_f[2])

    def flown(
        self, value: float, position: FloatArray, velocity: FloatArray, look_ahead_s: float
    ) -> tuple[float, float]:
        """(course, target down) that fly `value`: a direction at the current altitude, or
        a vertical speed (over the look-ahead) or an altitude on the current course."""
        course = math.atan2(velocity[1], velocity[0])
        if self.maneuver == "horizontal":
            return value, float(position[2])
        if self.maneuver == "vertical_speed":
            return course, float(position[2]) - value * look_ahead_s
        return course, -value


class DaidalusPlanner:
    """DAIDALUS's preferred resolution at each surveillance update, flown as waypoints (the
    module's docstring has the cycle). One instance serves one flight.

    counts: updates by what was flown while in conflict: "resolution" (a conflict-free
    resolution), "recovery" (a resolution from recovery bands), "no_resolution" (none given:
    the course and altitude flown were held). Decisions of the last two have collision_free
    False.
    """

    name = "daidalus"

    def __init__(
        self,
        settings: DaidalusSettings,
        configuration: Path,
        kinematics: Kinematics,
        resolution: ResolutionConfig,
    ) -> None:
        self.settings = settings
        self.configuration = configuration
        self.kinematics = kinematics
        self.config = resolution  # the waypoints' geometry (climb limit, leg, floor)
        self.sensor_range_m = settings.sensor_range_m
        self.counts: dict[str, int] = dict.fromkeys(COUNTS, 0)
        self._daa: Any = None
        self._dim: _Dimension | None = None
        self._position: Callable[..., Any] | None = None
        self._velocity: Callable[..., Any] | None = None
        self._list: Callable[[], Any] | None = None
        self._seen: dict[str, Observation] = {}
        self._held: tuple[float, float] | None = None  # (course, target down) being flown
        self._last_conflict_s = -math.inf

    def _daidalus(self) -> Any:
        """The Daidalus object, configured (made on the first update: the JVM starts then)."""
        if self._daa is None:
            jpype = jvm()
            daa = jpype.JClass("gov.nasa.larcfm.ACCoRD.Daidalus")()
            if not daa.loadFromFile(str(self.configuration)) or daa.numberOfAlerters() < 1:
                raise InputError(
                    str(self.configuration), "configuration", "DAIDALUS read no alerter from it"
                )
            k = self.kinematics
            daa.setHorizontalAcceleration(k.horizontal_accel_mps2)
            daa.setVerticalAcceleration(k.vertical_accel_mps2)
            daa.setVerticalRate(k.vertical_rate_mps)
            daa.setMinVerticalSpeed(k.min_vertical_speed_mps)
            daa.setMaxVerticalSpeed(k.max_vertical_speed_mps)
            daa.setTurnRate(k.turn_rate_rps)
            daa.setBankAngle(k.bank_angle_rad)  # after the turn rate: setting one zeroes the other
            util = "gov.nasa.larcfm.Util."
            self._position = jpype.JClass(util + "Position").makeXYZ
            self._velocity = jpype.JClass(util + "Velocity").makeVxyz
            self._list = jpype.JClass("java.util.ArrayList")
            self._dim = _Dimension(self.settings.maneuver, daa)
            self._daa = daa
        return self._daa

    def _tracks(self, time_s: float, tracks: Sequence[Observation]) -> list[Observation]:
        """This update's tracks and the coasted ones (each at its own measurement time)."""
        seen = {i: o for i, o in self._seen.items() if time_s - o.time_s < self.settings.coast_s}
        seen.update((str(o.id), o) for o in tracks)
        self._seen = seen
        return list(seen.values())

    def _set_states(
        self,
        daa: Any,
        time_s: float,
        position: FloatArray,
        velocity: FloatArray,
        tracks: Sequence[Observation],
    ) -> None:
        """NED (north, east, down) to DAIDALUS's ENU (x east, y north, z up), metres."""
        assert self._position is not None and self._velocity is not None
        pos, vel = self._position, self._velocity
        daa.setOwnshipState(
            OWNSHIP_ID,
            pos(float(position[1]), "m", float(position[0]), "m", -float(position[2]), "m"),
            vel(float(velocity[1]), float(velocity[0]), "m/s", -float(velocity[2]), "m/s"),
            float(time_s),
        )
        for o in tracks:
            p, v = o.position_ned, o.velocity_ned
            daa.addTrafficState(
                str(o.id),
                pos(float(p[1]), "m", float(p[0]), "m", -float(p[2]), "m"),
                vel(float(v[1]), float(v[0]), "m/s", -float(v[2]), "m/s"),
                float(o.time_s),
            )

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        current = self._tracks(time_s, tracks)
        if not current:
            self._held = None
            return Decision()
        daa = self._daidalus()
        dim = self._dim
        assert dim is not None and self._list is not None
        start = time.perf_counter()
        cfg = self.config
        position = np.asarray(ownship.position_ned, dtype=float)
        velocity = np.asarray(ownship.velocity_ned, dtype=float)
        speed = max(math.hypot(velocity[0], velocity[1]), 1.0)
        self._set_states(daa, time_s, position, velocity, current)
        back = rejoin_velocity(position, speed, w_f, cfg.climb_rate_mps)
        now, mission = dim.values(position, velocity, back, w_f)
        # In a band: FAR, MID or NEAR; NONE, RECOVERY and UNKNOWN (outside the configured
        # range: no conflict DAIDALUS can resolve) are not.
        now_free = not dim.region(now).isConflictBand()
        mission_free = not dim.region(mission).isConflictBand()
        if not (now_free and mission_free):
            self._last_conflict_s = time_s
        elif time_s - self._last_conflict_s > self.settings.threat_hold_s or self._held is None:
            self._held = None
            return Decision()
        look_ahead = float(daa.getLookaheadTime())
        hold = (
            self._held
            if self._held is not None
            else (math.atan2(velocity[1], velocity[0]), float(position[2]))
        )
        free = True
        if now_free:
            flown = hold
        else:
            value = float(dim.resolution(bool(dim.preferred())))
            if math.isfinite(value):
                recovery = bool(dim.recovery().recoveryBandsComputed())
                self.counts["recovery" if recovery else "resolution"] += 1
                flown, free = dim.flown(value, position, velocity, look_ahead), not recovery
            else:
                self.counts["no_resolution"] += 1
                flown, free = hold, False
        self._held = flown
        waypoints = resolution_waypoints(position, flown[0], flown[1], speed, cfg)
        return Decision(
            threat_ids=self._threats(daa, dim, current),
            waypoints_ned=waypoints,
            latency_s=time.perf_counter() - start,
            collision_free=free,
        )

    def _threats(self, daa: Any, dim: _Dimension, tracks: Sequence[Observation]) -> tuple[str, ...]:
        """The tracks DAIDALUS alerts on, or whose bands cover some value of the dimension."""
        assert self._list is not None
        peripheral = self._list()
        dim.peripheral(peripheral, daa.getCorrectiveRegion())
        flagged = {str(s) for s in peripheral}
        flagged |= {str(o.id) for i, o in enumerate(tracks, start=1) if daa.alertLevel(i) > 0}
        return tuple(str(o.id) for o in tracks if str(o.id) in flagged)
