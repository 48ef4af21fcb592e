"""The avoidance planners the loop can fly, behind one protocol, picked by name.

A planner sees, at each surveillance update, the ownship's state, the tracks and the mission
leg it is on (w_s -> w_f), and answers with a `Decision`: the threats it found and, while one
exists, the avoidance waypoints that replace the mission's ahead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from harness.flight.surveillance import Observation
from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track, detect_threats

Vec3 = tuple[float, float, float]
EQUIPAGES = ("none", "local-level")
COAST_S = 3.0  # how long a track that drops out is predicted on (at least threat_hold_s)


class OwnshipView(Protocol):
    """What a planner reads of the ownship (harness.ownship.OwnshipSnapshot has it)."""

    @property
    def position_ned(self) -> ArrayLike: ...

    @property
    def velocity_ned(self) -> ArrayLike: ...

    @property
    def course_rad(self) -> float: ...


@dataclass(frozen=True)
class Decision:
    """A planner's answer at one update.

    threat_ids: the tracks found on a collision course. waypoints_ned: avoidance waypoints
    (NED metres) to fly ahead of the mission's, or None for no avoidance. latency_s: wall time
    of the planning cycle (None when the planner did not plan). collision_free: whether the
    planned path clears every predicted collision volume.
    """

    threat_ids: tuple[str, ...] = ()
    waypoints_ned: tuple[Vec3, ...] | None = None
    latency_s: float | None = None
    collision_free: bool = True


class Planner(Protocol):
    """An avoidance planner: settings in __init__, one `update` per surveillance update."""

    name: str

    def update(
        self,
        time_s: float,
        ownship: OwnshipView,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision: ...


class NoAvoidance:
    """Unequipped: never avoids, the ownship flies its mission."""

    name = "none"

    def update(
        self,
        time_s: float,
        ownship: OwnshipView,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        return Decision()


class LocalLevelAvoidance:
    """CPA threat detection, then, while a threat exists, the local-level planner (issue 2).

    The ownship enters the planner along its course over the ground at its horizontal ground
    speed (the graph's nodes are where it will be, so the ground track is what counts);
    detection uses its full velocity. Every track in range goes to the planner, threat or not.

    When no path clears the configured collision volume (d_s, h_s), the cycle plans again
    with each of `fallback_volumes_m` ((d_s, h_s) pairs, shrinking) until one does: a padded
    planning volume is a margin, and when every path breaks the margin the least-cost one
    among them ignores how deep it goes; a smaller volume keeps what clearance is left.

    A threat is a track that the CPA test flags (planner.detect_threats) or whose
    straight-line motion enters the threat cylinder within the look-ahead (`_conflicts`).
    While avoiding, a track is also a threat when it would be one to the ownship flying
    straight back to the mission waypoint w_f (at its ground speed, climbing or descending to
    the waypoint's altitude): the CPA test at the current, avoiding velocity clears as soon
    as the avoidance works, and rejoining then would turn back into a slow overtaker or an
    intruder climbing or descending with the ownship.

    Avoidance also holds for `threat_hold_s` after the last update that found a threat (it keeps
    planning, against every track, until then): noisy tracks of a slow overtake make the CPA
    test flicker, and each flicker would otherwise send the ownship back toward its mission
    and into the intruder. One instance flies one encounter (it remembers that time, and
    the tracks).

    Tracks are predicted to the update's time: position + velocity * (time_s - o.time_s), so
    a sensor's latency does not place a fast intruder behind where it is. A track missing
    from an update (a dropout, or a gap in range) is coasted, predicted the same way from its
    last observation, while that is younger than max(coast_s, threat_hold_s): a single
    dropout would otherwise end the avoidance mid-turn (or plan through the lost intruder),
    and no dropout can end the hold early.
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
        self.threat_hold_s = float(threat_hold_s)
        if not coast_s >= 0:
            raise ValueError(f"coast_s: must be >= 0, got {coast_s}")
        self.coast_s = max(float(coast_s), self.threat_hold_s)
        self._last_seen: dict[str, Observation] = {}
        self._last_threat_s = -math.inf
        self._avoiding = False
        self.planner = LocalLevelPlanner(self.config)
        self.fallbacks = tuple(
            LocalLevelPlanner(self.config.replace(d_s=float(d), h_s=float(h)))
            for d, h in fallback_volumes_m
        )

    def update(
        self,
        time_s: float,
        ownship: OwnshipView,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        tracks = self._predicted(time_s, tracks)
        if not tracks:
            self._avoiding = False
            return Decision()
        start = time.perf_counter()
        vel = np.asarray(ownship.velocity_ned, dtype=float)
        speed = max(math.hypot(vel[0], vel[1]), 1.0)
        own = OwnshipState(
            tuple(float(x) for x in np.asarray(ownship.position_ned)),  # type: ignore[arg-type]
            float(ownship.course_rad),
            speed,
        )
        planner_tracks = [Track(o.position_ned, o.velocity_ned, id=o.id) for o in tracks]
        report = detect_threats(own, planner_tracks, self.config, ownship_velocity_ned=vel)
        threats = set(report.threat_ids) | self._conflicts(own, vel, tracks, report.look_ahead_s)
        if self._avoiding:
            # Would flying straight back to the mission waypoint meet a threat?
            back = np.asarray(w_f, dtype=float) - np.asarray(own.position_ned)
            horizontal = max(math.hypot(back[0], back[1]), 1.0)
            rejoin = back * (speed / horizontal)
            threats |= self._conflicts(own, rejoin, tracks, report.look_ahead_s)
        if threats:
            self._last_threat_s = time_s
        elif time_s - self._last_threat_s > self.threat_hold_s:
            self._avoiding = False
            return Decision()
        plan = self.planner.plan(own, planner_tracks, w_s, w_f)
        for smaller in self.fallbacks:
            if plan.collision_free:
                break
            plan = smaller.plan(own, planner_tracks, w_s, w_f)
        latency = time.perf_counter() - start
        waypoints = tuple((float(w[0]), float(w[1]), float(w[2])) for w in plan.waypoints_ned)
        self._avoiding = True
        return Decision(
            threat_ids=tuple(str(i) for i in report.track_ids if i in threats),
            waypoints_ned=waypoints,
            latency_s=latency,
            collision_free=bool(plan.collision_free),
        )

    def _predicted(self, time_s: float, tracks: Sequence[Observation]) -> list[Observation]:
        """This update's tracks and the coasted ones, each predicted to time_s."""
        seen = {i: o for i, o in self._last_seen.items() if time_s - o.time_s < self.coast_s}
        seen.update((o.id, o) for o in tracks)
        self._last_seen = seen
        return [_predict(o, time_s) for o in self._last_seen.values()]

    def _conflicts(
        self,
        own: OwnshipState,
        velocity_ned: NDArray[np.float64],
        tracks: Sequence[Observation],
        horizon_s: float,
    ) -> set[str]:
        """Tracks whose straight-line motion enters the threat cylinder (d_s + buffer,
        h_s / 2 + buffer) around the ownship at `velocity_ned` within horizon_s. The CPA test
        times the closest approach horizontally only, and so misses the ownship climbing or
        descending into an intruder that is already close horizontally."""
        cfg = self.config
        p = np.array([o.position_ned for o in tracks], dtype=float) - np.asarray(own.position_ned)
        v = np.array([o.velocity_ned for o in tracks], dtype=float) - velocity_ned
        hit = linear_conflicts(
            p,
            v,
            horizon_s,
            cfg.d_s + cfg.threat_buffer_horizontal_m,
            0.5 * cfg.h_s + cfg.threat_buffer_vertical_m,
        )
        return {o.id for o, h in zip(tracks, hit, strict=True) if h}


def _predict(o: Observation, time_s: float) -> Observation:
    """The observation moved along its velocity from o.time_s to time_s."""
    age = time_s - o.time_s
    if age == 0.0:
        return o
    p, v = o.position_ned, o.velocity_ned
    moved = (p[0] + v[0] * age, p[1] + v[1] * age, p[2] + v[2] * age)
    return Observation(o.id, time_s, moved, v)


def linear_conflicts(
    p: NDArray[np.float64],
    v: NDArray[np.float64],
    horizon_s: float,
    radius_m: float,
    half_height_m: float,
) -> NDArray[np.bool_]:
    """For relative positions p (n, 3) moving at v (n, 3): is |p_h + v_h t| < radius_m and
    |p_z + v_z t| < half_height_m at some t in [0, horizon_s]? (Intervals intersected.)"""
    a = v[:, 0] ** 2 + v[:, 1] ** 2
    b = 2.0 * (p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1])
    c = p[:, 0] ** 2 + p[:, 1] ** 2 - radius_m**2
    moving = a > 1e-12
    root = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
    safe_a = np.where(moving, a, 1.0)
    inside_now = c < 0.0
    h_lo = np.where(moving, (-b - root) / (2.0 * safe_a), np.where(inside_now, 0.0, np.inf))
    h_hi = np.where(moving, (-b + root) / (2.0 * safe_a), np.where(inside_now, np.inf, -np.inf))
    h_hi = np.where(moving & (b * b - 4.0 * a * c <= 0.0), -np.inf, h_hi)
    climbing = np.abs(v[:, 2]) > 1e-12
    safe_vz = np.where(climbing, v[:, 2], 1.0)
    r1 = (-half_height_m - p[:, 2]) / safe_vz
    r2 = (half_height_m - p[:, 2]) / safe_vz
    level_inside = np.abs(p[:, 2]) < half_height_m
    v_lo = np.where(climbing, np.minimum(r1, r2), np.where(level_inside, 0.0, np.inf))
    v_hi = np.where(climbing, np.maximum(r1, r2), np.where(level_inside, np.inf, -np.inf))
    lo = np.maximum(np.maximum(h_lo, v_lo), 0.0)
    hi = np.minimum(np.minimum(h_hi, v_hi), horizon_s)
    return np.asarray(lo < hi)


def make_planner(
    equipage: str | Planner,
    config: PlannerConfig | None = None,
    fallback_volumes_m: Sequence[tuple[float, float]] = (),
    threat_hold_s: float = 0.0,
    coast_s: float = COAST_S,
) -> Planner:
    """The planner for an equipage name ("none" or "local-level"), or a Planner as it is."""
    if not isinstance(equipage, str):
        return equipage
    if equipage == "none":
        return NoAvoidance()
    if equipage == "local-level":
        return LocalLevelAvoidance(config, fallback_volumes_m, threat_hold_s, coast_s)
    raise ValueError(f"equipage: must be one of {EQUIPAGES}, got {equipage!r}")


def sensor_range_m(config: PlannerConfig) -> float:
    """The graph's outer ring m * r: the default surveillance range."""
    return float(config.m * config.r)
