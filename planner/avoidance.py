"""Avoidance at each surveillance update: the logic the closed loop flies, to lift as it is.

    avoid = Avoidance(config, fallback_volumes_m=((200.0, 80.0),), threat_hold_s=3.0)
    decision = avoid.update(time_s, ownship, tracks, w_s, w_f)   # at every update

`update` takes the ownship's motion, the tracks (planner.Track, with the time each was
measured) and the mission leg being flown (w_s -> w_f), and answers with a `Decision`: the
threats found and, while avoiding, the waypoints of a planning cycle to fly ahead of the
mission's. One instance serves one flight: it remembers the tracks and when it last saw a
threat.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.config import PlannerConfig
from planner.core import LocalLevelPlanner
from planner.detection import conflict_flags, entry_flags
from planner.errors import PlannerInputError
from planner.state import OwnshipState, Track, trusted_track
from planner.validation import is_clean3
from planner.volumes import fallback_configs

Vec3 = tuple[float, float, float]
COAST_S = 3.0  # how long a track that drops out is predicted on (at least threat_hold_s)


class OwnshipMotion(Protocol):
    """What avoidance reads of the ownship: NED position (m), NED velocity (m/s) and course
    over the ground (rad from north)."""

    @property
    def position_ned(self) -> ArrayLike: ...

    @property
    def velocity_ned(self) -> ArrayLike: ...

    @property
    def course_rad(self) -> float: ...


@dataclass(frozen=True)
class Decision:
    """The answer at one update.

    threat_ids: the tracks found in conflict. waypoints_ned: avoidance waypoints (NED metres)
    to fly ahead of the mission's, or None for no avoidance. latency_s: wall time of the
    cycle (None when it did not plan). collision_free: whether the planned path clears every
    predicted collision volume.
    """

    threat_ids: tuple[str, ...] = ()
    waypoints_ned: tuple[Vec3, ...] | None = None
    latency_s: float | None = None
    collision_free: bool = True


class Avoidance:
    """Conflict detection, then, while avoiding, a local-level planning cycle.

    Tracks are predicted to the update's time, position + velocity * (time_s - measured),
    so a sensor's latency does not place a fast intruder behind where it is. A track missing
    from an update (a dropout, a gap in range) is coasted, predicted from its last
    measurement, while that is younger than max(coast_s, threat_hold_s): one dropout would
    otherwise end an avoidance mid-turn (or plan through the lost intruder), and no dropout
    can end the hold early.

    A threat is a track that planner.detect_threats flags by either of its tests (the CPA
    test, or straight-line motion entering the threat cylinder within the look-ahead) at the
    ownship's velocity; while avoiding, also a track whose motion enters the cylinder around
    the ownship flying straight back to w_f (at its ground speed, climbing or descending to
    w_f's altitude): the CPA test at the avoiding velocity clears as soon as the avoidance
    works, and rejoining then could turn back into a slow overtaker or into an intruder
    climbing or descending with the ownship.

    Avoidance goes on for `threat_hold_s` after the last update that found a threat,
    planning against every track until then. The ownship enters the planner along its
    course at its horizontal ground speed (the graph's nodes are where it will be, so the
    ground track is what counts); every track goes to the planner, threat or not. When the
    plan does not clear the configured volume (d_s, h_s), the cycle plans again with each of
    `fallback_volumes_m` ((d_s, h_s) pairs, shrinking) until one does: among paths that all
    break the padded volume, the least-cost one ignores how deep it goes; a smaller volume
    keeps what clearance is left.
    """

    name = "local-level"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        fallback_volumes_m: Sequence[tuple[float, float]] = (),
        threat_hold_s: float = 0.0,
        coast_s: float = COAST_S,
    ) -> None:
        self.config = config if config is not None else PlannerConfig()
        for field, value in (("threat_hold_s", threat_hold_s), ("coast_s", coast_s)):
            if not value >= 0:
                raise PlannerInputError(field, f"must be >= 0, got {value}")
        self.threat_hold_s = float(threat_hold_s)
        self.coast_s = max(float(coast_s), self.threat_hold_s)
        self.planner = LocalLevelPlanner(self.config)
        self.fallbacks = tuple(
            LocalLevelPlanner(c) for c in fallback_configs(self.config, fallback_volumes_m)
        )
        self._last_seen: dict[str | int, tuple[float, Track]] = {}  # id: (measured, track)
        self._last_threat_s = -math.inf
        self._avoiding = False

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Track],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        """The decision at `time_s` (s, the clock of the tracks' time_s)."""
        current = self.predicted(time_s, tracks)
        if not current:
            self._avoiding = False
            return Decision()
        start = time.perf_counter()
        vel = _velocity(ownship.velocity_ned)
        speed = max(math.hypot(vel[0], vel[1]), 1.0)
        own = OwnshipState(_position(ownship.position_ned), float(ownship.course_rad), speed)
        look_ahead = self.config.look_ahead_s(speed)
        threats = self._threats(own, current, look_ahead, vel, w_f)
        if any(threats):
            self._last_threat_s = time_s
        elif time_s - self._last_threat_s > self.threat_hold_s:
            self._avoiding = False
            return Decision()
        plan = self.planner.plan(own, current, w_s, w_f)
        for smaller in self.fallbacks:
            if plan.collision_free:
                break
            plan = smaller.plan(own, current, w_s, w_f)
        latency = time.perf_counter() - start
        self._avoiding = True
        waypoints: list[Vec3] = plan.waypoints_ned.tolist()
        return Decision(
            threat_ids=tuple(str(t.id) for t, flag in zip(current, threats, strict=True) if flag),
            waypoints_ned=tuple((w[0], w[1], w[2]) for w in waypoints),
            latency_s=latency,
            collision_free=bool(plan.collision_free),
        )

    def _threats(
        self,
        own: OwnshipState,
        tracks: Sequence[Track],
        look_ahead_s: float,
        velocity_ned: ArrayLike,
        w_f: Vec3,
    ) -> list[bool]:
        """Which tracks are threats: either test of detect_threats at the ownship's velocity,
        and while avoiding the entry test on the way straight back to w_f."""
        threats = conflict_flags(own, tracks, self.config, look_ahead_s, velocity_ned)
        if self._avoiding:
            p = own.position_ned
            back = (float(w_f[0]) - p[0], float(w_f[1]) - p[1], float(w_f[2]) - p[2])
            scale = own.speed_mps / max(math.hypot(back[0], back[1]), 1.0)
            rejoin = (back[0] * scale, back[1] * scale, back[2] * scale)
            entering = entry_flags(own, tracks, self.config, look_ahead_s, rejoin)
            threats = [a or b for a, b in zip(threats, entering, strict=True)]
        return threats

    def predicted(self, time_s: float, tracks: Sequence[Track]) -> list[Track]:
        """This update's tracks and the coasted ones, each predicted to time_s (a track
        without a time is taken as measured now). Remembers them for the next update."""
        seen = {i: m for i, m in self._last_seen.items() if time_s - m[0] < self.coast_s}
        seen.update((t.id, (time_s if t.time_s is None else t.time_s, t)) for t in tracks)
        self._last_seen = seen
        return [_predict(track, measured, time_s) for measured, track in seen.values()]


def _velocity(value: ArrayLike) -> Vec3 | NDArray[np.float64]:
    """The ownship's velocity as update reads it: a clean tuple as it is, else an array."""
    if is_clean3(value):
        return value  # type: ignore[return-value]
    return np.asarray(value, dtype=float)


def _position(value: ArrayLike) -> Vec3:
    """The ownship's position as three floats (OwnshipState checks them)."""
    if is_clean3(value):
        return value  # type: ignore[return-value]
    return tuple(float(x) for x in np.asarray(value))  # type: ignore[return-value]


def _predict(track: Track, measured_s: float, time_s: float) -> Track:
    """The track moved along its velocity from measured_s to time_s."""
    age = time_s - measured_s
    if age == 0.0:
        return track
    p, v = track.position_ned, track.velocity_ned
    moved = (p[0] + v[0] * age, p[1] + v[1] * age, p[2] + v[2] * age)
    if type(time_s) is float and math.isfinite(moved[0] + moved[1] + moved[2] + time_s):
        return trusted_track(moved, v, track.id, time_s)  # a checked track, moved finitely
    return Track(moved, v, id=track.id, time_s=time_s)
