"""Conflict detection: which tracks will pass inside the threat cylinder around the ownship.

One detector, two tests on the same straight-line relative motion: the CPA test of the spec's
section 7 (the closest horizontal approach, its misses against the cylinder), and whether the
motion enters the cylinder at any instant within the look-ahead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.config import PlannerConfig
from planner.errors import PlannerInputError
from planner.state import OwnshipState, Track
from planner.validation import vector3

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ThreatReport:
    """Per track, in the order given: horizontal time of closest approach (s, negative when the
    tracks diverge), horizontal and vertical miss at that time (m), the CPA threat flag
    (``is_threat``), and whether the straight-line motion enters the threat cylinder within
    the look-ahead (``enters_volume``; the CPA test, timed on the horizontal approach alone,
    misses an ownship climbing or descending into an intruder already close horizontally)."""

    track_ids: tuple[str | int, ...]
    t_cpa_s: FloatArray
    horizontal_miss_m: FloatArray
    vertical_miss_m: FloatArray
    is_threat: NDArray[np.bool_]
    enters_volume: NDArray[np.bool_]
    look_ahead_s: float

    @property
    def any(self) -> bool:
        """True when at least one track is a CPA threat."""
        return bool(self.is_threat.any())

    @property
    def threat_ids(self) -> tuple[str | int, ...]:
        """The CPA threats."""
        return tuple(i for i, flag in zip(self.track_ids, self.is_threat, strict=True) if flag)

    @property
    def conflicts(self) -> NDArray[np.bool_]:
        """Tracks that either test flags."""
        return self.is_threat | self.enters_volume

    def __len__(self) -> int:
        return len(self.track_ids)


def detect_threats(ownship: OwnshipState, tracks: Sequence[Track],
                   config: PlannerConfig | None = None, *, look_ahead_s: float | None = None,
                   ownship_velocity_ned: ArrayLike | None = None) -> ThreatReport:
    """Both tests of each track against the ownship, both at constant velocity.

    The threat cylinder has radius d_s + threat_buffer_horizontal_m and half-height
    h_s / 2 + threat_buffer_vertical_m, centred on the ownship. CPA test: t_cpa =
    -(p_h . v_h) / |v_h|^2 for the relative position p and velocity v (intruder minus
    ownship); misses |p_h + v_h t_cpa| and |p_z + v_z t_cpa|. With no relative horizontal
    motion t_cpa is 0 (the misses are the current ones). A threat has 0 <= t_cpa <=
    look-ahead (default m T, from `config`) and both misses inside the cylinder. Entry test:
    p + v t inside the cylinder for some t in [0, look-ahead]. The ownship velocity defaults
    to level flight along its heading.
    """
    cfg = config if config is not None else PlannerConfig()
    horizon = cfg.look_ahead_s(ownship.speed_mps) if look_ahead_s is None else look_ahead_s
    if not math.isfinite(horizon) or horizon < 0.0:
        raise PlannerInputError("look_ahead_s", f"must be finite and >= 0, got {horizon!r}")
    if ownship_velocity_ned is None:
        own_vel = np.array([ownship.speed_mps * math.cos(ownship.heading_rad),
                            ownship.speed_mps * math.sin(ownship.heading_rad), 0.0])
    else:
        own_vel = np.array(vector3("ownship_velocity_ned", ownship_velocity_ned))
    n = len(tracks)
    pos = np.array([t.position_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    vel = np.array([t.velocity_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    p = pos - np.asarray(ownship.position_ned)
    v = vel - own_vel
    speed2 = v[:, 0] ** 2 + v[:, 1] ** 2
    closing = -(p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1])
    safe = np.where(speed2 > 0.0, speed2, 1.0)
    t_cpa = np.where(speed2 > 0.0, closing / safe, 0.0)
    miss = p + v * t_cpa[:, None]
    horizontal = np.hypot(miss[:, 0], miss[:, 1])
    vertical = np.abs(miss[:, 2])
    radius = cfg.d_s + cfg.threat_buffer_horizontal_m
    half_height = 0.5 * cfg.h_s + cfg.threat_buffer_vertical_m
    threat = ((t_cpa >= 0.0) & (t_cpa <= horizon)
              & (horizontal < radius) & (vertical < half_height))
    entering = linear_conflicts(p, v, horizon, radius, half_height)
    for array in (t_cpa, horizontal, vertical, threat, entering):
        array.flags.writeable = False
    return ThreatReport(tuple(t.id for t in tracks), t_cpa, horizontal, vertical, threat,
                        entering, float(horizon))


def linear_conflicts(p: FloatArray, v: FloatArray, horizon_s: float, radius_m: float,
                     half_height_m: float) -> NDArray[np.bool_]:
    """For relative positions p (n, 3) moving at v (n, 3): is |p_h + v_h t| < radius_m and
    |p_z + v_z t| < half_height_m at some t in [0, horizon_s]? (The horizontal and the
    vertical interval of t, intersected.)"""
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
