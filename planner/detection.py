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
from planner.volumes import planning_cylinder

FloatArray = NDArray[np.float64]
SCALAR_ROWS = 16  # up to this many rows, linear_conflicts loops over plain floats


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


def detect_threats(
    ownship: OwnshipState,
    tracks: Sequence[Track],
    config: PlannerConfig | None = None,
    *,
    look_ahead_s: float | None = None,
    ownship_velocity_ned: ArrayLike | None = None,
) -> ThreatReport:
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
    t_cpa, miss_x, miss_y, vertical, entering = _cpa_rows(
        ownship, tracks, cfg, horizon, ownship_velocity_ned
    )
    radius = planning_cylinder(cfg).radius_m + cfg.threat_buffer_horizontal_m
    half_height = planning_cylinder(cfg).half_height_m + cfg.threat_buffer_vertical_m
    t_arr = np.array(t_cpa, dtype=np.float64)
    # np.hypot, not math.hypot: the two can round differently
    horizontal = np.hypot(np.array(miss_x, dtype=np.float64), np.array(miss_y, dtype=np.float64))
    vertical_arr = np.array(vertical, dtype=np.float64)
    threat = (
        (t_arr >= 0.0) & (t_arr <= horizon) & (horizontal < radius) & (vertical_arr < half_height)
    )
    entering_arr = np.array(entering, dtype=np.bool_)
    for array in (t_arr, horizontal, vertical_arr, threat, entering_arr):
        array.flags.writeable = False
    return ThreatReport(
        tuple(t.id for t in tracks),
        t_arr,
        horizontal,
        vertical_arr,
        threat,
        entering_arr,
        float(horizon),
    )


def conflict_flags(
    ownship: OwnshipState,
    tracks: Sequence[Track],
    config: PlannerConfig,
    look_ahead_s: float,
    ownship_velocity_ned: ArrayLike,
) -> list[bool]:
    """detect_threats(...).conflicts as plain bools (the same tests on the same floats,
    without the report's arrays): for avoidance at each update."""
    t_cpa, miss_x, miss_y, vertical, entering = _cpa_rows(
        ownship, tracks, config, look_ahead_s, ownship_velocity_ned
    )
    radius = planning_cylinder(config).radius_m + config.threat_buffer_horizontal_m
    half_height = planning_cylinder(config).half_height_m + config.threat_buffer_vertical_m
    return [
        entered or (0.0 <= t <= look_ahead_s and v < half_height and _inside_radius(mx, my, radius))
        for t, mx, my, v, entered in zip(t_cpa, miss_x, miss_y, vertical, entering, strict=True)
    ]


def _inside_radius(x: float, y: float, radius: float) -> bool:
    """np.hypot(x, y) < radius. math.hypot decides unless it lies within 1e-9 radius of the
    radius: both are within an ulp or so of the exact value, so they can disagree only
    there, and there np.hypot decides."""
    h = math.hypot(x, y)
    if abs(h - radius) > 1e-9 * radius:
        return h < radius
    return bool(np.hypot(x, y) < radius)


def _cpa_rows(
    ownship: OwnshipState,
    tracks: Sequence[Track],
    cfg: PlannerConfig,
    horizon: float,
    ownship_velocity_ned: ArrayLike | None,
) -> tuple[list[float], list[float], list[float], list[float], list[bool]]:
    """Per track: t_cpa, the horizontal miss's x and y, the vertical miss, and the entry
    test (detect_threats' tests before their arrays)."""
    if not math.isfinite(horizon) or horizon < 0.0:
        raise PlannerInputError("look_ahead_s", f"must be finite and >= 0, got {horizon!r}")
    if ownship_velocity_ned is None:
        ovx = ownship.speed_mps * math.cos(ownship.heading_rad)
        ovy = ownship.speed_mps * math.sin(ownship.heading_rad)
        ovz = 0.0
    else:
        ovx, ovy, ovz = vector3("ownship_velocity_ned", ownship_velocity_ned)
    ox, oy, oz = ownship.position_ned
    radius = planning_cylinder(cfg).radius_m + cfg.threat_buffer_horizontal_m
    half_height = planning_cylinder(cfg).half_height_m + cfg.threat_buffer_vertical_m
    # Plain floats per track (a handful of tracks: numpy's per-call cost would dominate);
    # the same IEEE operations in the same order as the array form, so the same bits.
    t_cpa: list[float] = []
    miss_x: list[float] = []
    miss_y: list[float] = []
    vertical: list[float] = []
    entering: list[bool] = []
    for track in tracks:
        tp, tv = track.position_ned, track.velocity_ned
        px, py, pz = tp[0] - ox, tp[1] - oy, tp[2] - oz
        vx, vy, vz = tv[0] - ovx, tv[1] - ovy, tv[2] - ovz
        speed2 = vx * vx + vy * vy
        t = -(px * vx + py * vy) / speed2 if speed2 > 0.0 else 0.0
        t_cpa.append(t)
        miss_x.append(px + vx * t)
        miss_y.append(py + vy * t)
        vertical.append(abs(pz + vz * t))
        entering.append(_enters(px, py, pz, vx, vy, vz, horizon, radius, half_height))
    return t_cpa, miss_x, miss_y, vertical, entering


def entry_conflicts(
    ownship: OwnshipState,
    tracks: Sequence[Track],
    config: PlannerConfig,
    look_ahead_s: float,
    ownship_velocity_ned: ArrayLike,
) -> NDArray[np.bool_]:
    """detect_threats(...).enters_volume alone (the same computation, without the CPA
    test), for a look-ahead already checked."""
    return np.array(
        entry_flags(ownship, tracks, config, look_ahead_s, ownship_velocity_ned), dtype=np.bool_
    ).reshape(len(tracks))


def entry_flags(
    ownship: OwnshipState,
    tracks: Sequence[Track],
    config: PlannerConfig,
    look_ahead_s: float,
    ownship_velocity_ned: ArrayLike,
) -> list[bool]:
    """entry_conflicts as plain bools."""
    ovx, ovy, ovz = vector3("ownship_velocity_ned", ownship_velocity_ned)
    ox, oy, oz = ownship.position_ned
    radius = planning_cylinder(config).radius_m + config.threat_buffer_horizontal_m
    half_height = planning_cylinder(config).half_height_m + config.threat_buffer_vertical_m
    return [
        _enters(
            tp[0] - ox,
            tp[1] - oy,
            tp[2] - oz,
            tv[0] - ovx,
            tv[1] - ovy,
            tv[2] - ovz,
            look_ahead_s,
            radius,
            half_height,
        )
        for tp, tv in ((t.position_ned, t.velocity_ned) for t in tracks)
    ]


def linear_conflicts(
    p: FloatArray, v: FloatArray, horizon_s: float, radius_m: float, half_height_m: float
) -> NDArray[np.bool_]:
    """For relative positions p (n, 3) moving at v (n, 3): is |p_h + v_h t| < radius_m and
    |p_z + v_z t| < half_height_m at some t in [0, horizon_s]? (The horizontal and the
    vertical interval of t, intersected.) A few rows go through plain floats, many through
    numpy; both give the same answer."""
    if p.shape[0] <= SCALAR_ROWS:
        rows_p = np.asarray(p, dtype=np.float64).tolist()
        rows_v = np.asarray(v, dtype=np.float64).tolist()
        # NaN or inf (a diverged ownship): numpy's NaN rules, not max()'s, decide
        if math.isfinite(sum(map(sum, rows_p)) + sum(map(sum, rows_v))):
            return np.array(
                [
                    _enters(
                        pr[0], pr[1], pr[2], vr[0], vr[1], vr[2], horizon_s, radius_m, half_height_m
                    )
                    for pr, vr in zip(rows_p, rows_v, strict=True)
                ],
                dtype=np.bool_,
            ).reshape(p.shape[0])
    return linear_conflicts_array(p, v, horizon_s, radius_m, half_height_m)


def _enters(
    px: float,
    py: float,
    pz: float,
    vx: float,
    vy: float,
    vz: float,
    horizon_s: float,
    radius_m: float,
    half_height_m: float,
) -> bool:
    """linear_conflicts for one row, in plain floats (the array form's operations, in its
    order)."""
    a = vx * vx + vy * vy
    b = 2.0 * (px * vx + py * vy)
    c = px * px + py * py - radius_m**2
    if a > 1e-12:
        disc = b * b - 4.0 * a * c
        if disc <= 0.0:
            return False  # the array form's h_hi = -inf
        root = math.sqrt(disc)
        h_lo = (-b - root) / (2.0 * a)
        h_hi = (-b + root) / (2.0 * a)
    elif c < 0.0:
        h_lo, h_hi = 0.0, math.inf
    else:
        return False
    if abs(vz) > 1e-12:
        r1 = (-half_height_m - pz) / vz
        r2 = (half_height_m - pz) / vz
        v_lo, v_hi = (r1, r2) if r1 < r2 else (r2, r1)
    elif abs(pz) < half_height_m:
        v_lo, v_hi = 0.0, math.inf
    else:
        return False
    lo = max(h_lo, v_lo, 0.0)
    hi = min(h_hi, v_hi, horizon_s)
    return lo < hi


def linear_conflicts_array(
    p: FloatArray, v: FloatArray, horizon_s: float, radius_m: float, half_height_m: float
) -> NDArray[np.bool_]:
    """linear_conflicts over numpy arrays (any number of rows)."""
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
