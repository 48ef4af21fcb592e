"""CPA threat detection (spec section 7): which tracks will pass inside the collision volume."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.config import PlannerConfig
from planner.state import OwnshipState, Track
from planner.validation import vector3

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ThreatReport:
    """Per track, in the order given: horizontal time of closest approach (s, negative when the
    tracks diverge), horizontal and vertical miss at that time (m), and the threat flag."""

    track_ids: tuple[str | int, ...]
    t_cpa_s: FloatArray
    horizontal_miss_m: FloatArray
    vertical_miss_m: FloatArray
    is_threat: NDArray[np.bool_]
    look_ahead_s: float

    @property
    def any(self) -> bool:
        """True when at least one track is a threat."""
        return bool(self.is_threat.any())

    @property
    def threat_ids(self) -> tuple[str | int, ...]:
        return tuple(i for i, flag in zip(self.track_ids, self.is_threat, strict=True) if flag)

    def __len__(self) -> int:
        return len(self.track_ids)


def detect_threats(ownship: OwnshipState, tracks: Sequence[Track],
                   config: PlannerConfig | None = None, *, look_ahead_s: float | None = None,
                   ownship_velocity_ned: ArrayLike | None = None) -> ThreatReport:
    """CPA test of each track against the ownship, both at constant velocity.

    t_cpa = -(p_h . v_h) / |v_h|^2 for the relative position p and velocity v (intruder minus
    ownship); misses |p_h + v_h t_cpa| and |p_z + v_z t_cpa|. With no relative horizontal
    motion t_cpa is 0 (the misses are the current ones). A threat has
    0 <= t_cpa <= look-ahead (default m T, from `config`), horizontal miss
    < d_s + buffer and vertical miss < h_s / 2 + buffer. The ownship velocity defaults to
    level flight along its heading.
    """
    cfg = config if config is not None else PlannerConfig()
    horizon = cfg.look_ahead_s(ownship.speed_mps) if look_ahead_s is None else look_ahead_s
    if not math.isfinite(horizon) or horizon < 0.0:
        raise ValueError(f"look_ahead_s: must be finite and >= 0, got {horizon!r}")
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
    threat = ((t_cpa >= 0.0) & (t_cpa <= horizon)
              & (horizontal < cfg.d_s + cfg.threat_buffer_horizontal_m)
              & (vertical < 0.5 * cfg.h_s + cfg.threat_buffer_vertical_m))
    for array in (t_cpa, horizontal, vertical, threat):
        array.flags.writeable = False
    return ThreatReport(tuple(t.id for t in tracks), t_cpa, horizontal, vertical, threat,
                        float(horizon))
