"""What the tactical resolvers (planner.mvp, planner.bands) share: their settings, the tracks
they remember, the conflict test against the protected volume and the waypoints that fly a
resolution.

A resolver keeps well clear rather than out of the planning volume of the local-level
planner: its protected volume is the well-clear volume (2000 ft = 609.6 m horizontally,
250 ft = 76.2 m vertically) plus a margin for the flown path's lag. It answers with a
course and a vertical rate; `resolution_waypoints` turns them into the waypoints the path
manager flies, so every equipage is flown by the same autopilot.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.avoidance import Decision, OwnshipMotion, Vec3
from planner.detection import linear_conflicts
from planner.errors import PlannerInputError
from planner.state import Track
from planner.volumes import protected_cylinder

FloatArray = NDArray[np.float64]
GRAVITY_MPS2 = 9.80665
WELL_CLEAR_HORIZONTAL_M = 609.6
WELL_CLEAR_VERTICAL_M = 76.2


@dataclass(frozen=True)
class ResolutionConfig:
    """Settings of a tactical resolver. Metres, seconds, radians.

    protected_horizontal_m, protected_vertical_m: the protected volume, a cylinder of this
        radius and half-height about each intruder (well clear plus a margin).
    look_ahead_s: conflicts are predicted this far ahead (straight-line motion).
    sensor_range_m: the surveillance range the resolver needs (the loop detects this far).
    climb_rate_mps: the ownship's climb and descent limit, one rate both ways (the default
        3 m/s stands for no aircraft; the harness passes the flown aircraft's: the smaller
        of its climb and descent limits, harness.flight.config.resolver_limits).
    bank_limit_rad: the ownship's bank limit (default 30 degrees; the harness passes the
        flown aircraft's): turn rate g tan(bank) / V.
    threat_hold_s: a resolution is flown on this long after the last update that found a
        conflict (on the way ahead or on the way straight back to the mission).
    coast_s: a track missing from an update is predicted on from its last measurement
        while younger than this (at least threat_hold_s).
    leg_m: the resolution's waypoints reach this far ahead (the resolver replans at every
        update, so this is a course to hold, not a place to reach).
    heading_step_rad: (bands) spacing of the candidate headings, all round the compass.
    vertical_cost_rad: (bands) a climb or descent costs as much as turning this far from the
        mission's course.
    time_step_s: (bands) the projected trajectories are tested at this spacing.
    min_height_m: no resolution descends below this height above the NED origin (the
        encounters' ground).
    """

    protected_horizontal_m: float = WELL_CLEAR_HORIZONTAL_M + 50.0
    protected_vertical_m: float = WELL_CLEAR_VERTICAL_M + 15.0
    look_ahead_s: float = 60.0
    sensor_range_m: float = 4000.0
    climb_rate_mps: float = 3.0
    bank_limit_rad: float = math.radians(30.0)
    threat_hold_s: float = 3.0
    coast_s: float = 3.0
    leg_m: float = 1500.0
    heading_step_rad: float = math.radians(5.0)
    vertical_cost_rad: float = math.radians(10.0)
    time_step_s: float = 1.0
    min_height_m: float = 60.0

    def __post_init__(self) -> None:
        for name in (
            "protected_horizontal_m",
            "protected_vertical_m",
            "look_ahead_s",
            "sensor_range_m",
            "climb_rate_mps",
            "leg_m",
            "heading_step_rad",
            "time_step_s",
            "min_height_m",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise PlannerInputError(name, f"must be a positive number, got {value!r}")
        for name in ("threat_hold_s", "coast_s", "vertical_cost_rad"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise PlannerInputError(name, f"must be a number >= 0, got {value!r}")
        if not 0.0 < self.bank_limit_rad < 0.5 * math.pi:
            raise PlannerInputError(
                "bank_limit_rad", f"must be in (0, pi/2), got {self.bank_limit_rad!r}"
            )
        for name in (
            "protected_horizontal_m",
            "protected_vertical_m",
            "look_ahead_s",
            "sensor_range_m",
            "climb_rate_mps",
            "leg_m",
            "heading_step_rad",
            "time_step_s",
            "threat_hold_s",
            "coast_s",
            "vertical_cost_rad",
            "bank_limit_rad",
            "min_height_m",
        ):
            object.__setattr__(self, name, float(getattr(self, name)))

    def to_dict(self) -> dict[str, object]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


class TrackMemory:
    """The tracks of this update and the coasted ones, each predicted to the update's time
    along its velocity (as planner.Avoidance predicts them)."""

    def __init__(self, coast_s: float) -> None:
        self.coast_s = coast_s
        self._seen: dict[str | int, tuple[float, Track]] = {}

    def predicted(self, time_s: float, tracks: Sequence[Track]) -> list[Track]:
        seen = {i: m for i, m in self._seen.items() if time_s - m[0] < self.coast_s}
        seen.update((t.id, (time_s if t.time_s is None else t.time_s, t)) for t in tracks)
        self._seen = seen
        out = []
        for measured, t in seen.values():
            age = time_s - measured
            p, v = t.position_ned, t.velocity_ned
            moved = (p[0] + v[0] * age, p[1] + v[1] * age, p[2] + v[2] * age)
            out.append(Track(moved, v, id=t.id, time_s=time_s))
        return out


def relative_states(
    own_position: FloatArray, tracks: Sequence[Track]
) -> tuple[FloatArray, FloatArray]:
    """(positions relative to the ownship, intruder velocities), (n, 3) each."""
    n = len(tracks)
    pos = np.array([t.position_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    vel = np.array([t.velocity_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    return pos - own_position, vel


def conflicts(
    rel_pos: FloatArray, intr_vel: FloatArray, own_vel: FloatArray, cfg: ResolutionConfig
) -> NDArray[np.bool_]:
    """Which intruders enter the protected volume within the look-ahead, both flying
    straight (planner.detection's entry test)."""
    volume = protected_cylinder(cfg)
    return linear_conflicts(
        rel_pos, intr_vel - own_vel, cfg.look_ahead_s, volume.radius_m, volume.half_height_m
    )


def rejoin_velocity(
    position: FloatArray, speed_mps: float, w_f: Vec3, climb_rate_mps: float
) -> FloatArray:
    """Straight back to w_f at the ground speed, climbing or descending toward its altitude
    (at most the climb limit)."""
    back = np.asarray(w_f, dtype=float) - position
    horizontal = max(math.hypot(back[0], back[1]), 1.0)
    v: FloatArray = back * (speed_mps / horizontal)
    v[2] = float(np.clip(v[2], -climb_rate_mps, climb_rate_mps))
    return v


def resolution_waypoints(
    position: FloatArray,
    course_rad: float,
    target_down_m: float,
    speed_mps: float,
    cfg: ResolutionConfig,
) -> tuple[Vec3, ...]:
    """Waypoints that fly `course_rad` to the altitude `target_down_m` (NED; never below
    min_height_m above the origin): one where the climb or descent ends at the climb
    limit (at least 10 s on), one a leg beyond at that altitude."""
    target = min(target_down_m, -cfg.min_height_m)
    u = np.array([math.cos(course_rad), math.sin(course_rad), 0.0])
    first_s = max(abs(target - position[2]) / cfg.climb_rate_mps, 10.0)
    first = position + u * (speed_mps * first_s)
    first[2] = target
    second = first + u * cfg.leg_m
    return (_vec(first), _vec(second))


def _vec(v: FloatArray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


class Resolver:
    """The update cycle both resolvers fly: predict the tracks, find conflicts on the way
    ahead and on the way straight back to the mission, resolve, hold, release.

    Subclasses give `resolve(...) -> (course_rad, target_down_m, resolved)`. With `holds`,
    an update with no conflict on the way ahead (only on the way back, or within the hold)
    flies on the resolution held; without, `resolve` decides every update.
    """

    name = "resolver"
    holds = True

    def __init__(self, config: ResolutionConfig | None = None) -> None:
        self.config = config if config is not None else ResolutionConfig()
        self.sensor_range_m = self.config.sensor_range_m
        self.memory = TrackMemory(max(self.config.coast_s, self.config.threat_hold_s))
        self._last_conflict_s = -math.inf
        self._held: tuple[float, float] | None = None  # (course, target down) being flown

    def update(
        self, time_s: float, ownship: OwnshipMotion, tracks: Sequence[Track], w_s: Vec3, w_f: Vec3
    ) -> Decision:
        cfg = self.config
        current = self.memory.predicted(time_s, tracks)
        if not current:
            self._held = None
            return Decision()
        start = time.perf_counter()
        position = np.asarray(ownship.position_ned, dtype=float)
        own_vel = np.asarray(ownship.velocity_ned, dtype=float)
        speed = max(math.hypot(own_vel[0], own_vel[1]), 1.0)
        rel, intr_vel = relative_states(position, current)
        ahead = conflicts(rel, intr_vel, own_vel, cfg)
        back = rejoin_velocity(position, speed, w_f, cfg.climb_rate_mps)
        home = conflicts(rel, intr_vel, back, cfg)
        flagged = ahead | home
        if flagged.any():
            self._last_conflict_s = time_s
        elif time_s - self._last_conflict_s > cfg.threat_hold_s or self._held is None:
            self._held = None
            return Decision()
        if self.holds and self._held is not None and not ahead.any():
            (course, target), resolved = self._held, True
        else:
            course, target, resolved = self.resolve(
                position, own_vel, float(ownship.course_rad), rel, intr_vel, ahead, back
            )
        self._held = (course, target)
        waypoints = resolution_waypoints(position, course, target, speed, cfg)
        return Decision(
            threat_ids=tuple(str(t.id) for t, f in zip(current, flagged, strict=True) if f),
            waypoints_ned=waypoints,
            latency_s=time.perf_counter() - start,
            collision_free=bool(resolved),
        )

    def resolve(
        self,
        position: FloatArray,
        own_vel: FloatArray,
        course_rad: float,
        rel: FloatArray,
        intr_vel: FloatArray,
        ahead: NDArray[np.bool_],
        back: FloatArray,
    ) -> tuple[float, float, bool]:
        raise NotImplementedError
