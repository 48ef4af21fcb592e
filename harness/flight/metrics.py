"""Metrics of one flown encounter, vectorised over the ~10 Hz recorded states.

Separations are found on the interpolated segments between samples (both aircraft move
linearly between two records), so a pass between two samples is not missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from harness.flight.results import IntruderMetrics

FloatArray = NDArray[np.float64]

_EPS = 1e-12


@dataclass(frozen=True)
class ClosestApproach:
    """Minimum horizontal separation and the vertical separation at that moment."""

    min_horizontal_m: float
    vertical_at_min_m: float
    t_min_s: float


@dataclass(frozen=True)
class PathMetrics:
    """Path flown from the start to the mission's last waypoint (or the run's end)."""

    path_length_m: float
    nominal_path_length_m: float
    max_deviation_m: float
    time_lost_s: float
    t_end_s: float
    reached: bool


def _relative(own_ned: ArrayLike, intruder_ned: ArrayLike) -> FloatArray:
    own = np.asarray(own_ned, dtype=float)
    intr = np.asarray(intruder_ned, dtype=float)
    if own.shape != intr.shape or own.ndim != 2 or own.shape[1] != 3:
        raise ValueError(f"positions must both be (n, 3); got {own.shape} and {intr.shape}")
    rel: FloatArray = own - intr
    return rel


def closest_approach(
    t_s: ArrayLike, own_ned: ArrayLike, intruder_ned: ArrayLike
) -> ClosestApproach:
    """Horizontal closest approach on the piecewise-linear relative track."""
    t = np.asarray(t_s, dtype=float)
    d = _relative(own_ned, intruder_ned)
    if len(t) != len(d) or len(t) == 0:
        raise ValueError("times and positions must have the same non-zero length")
    if len(t) == 1:
        return ClosestApproach(float(np.hypot(*d[0, :2])), float(abs(d[0, 2])), float(t[0]))
    d0 = d[:-1]
    delta = d[1:] - d0
    a = np.einsum("ij,ij->i", delta[:, :2], delta[:, :2])
    b = np.einsum("ij,ij->i", d0[:, :2], delta[:, :2])
    s = np.where(a > _EPS, np.clip(-b / np.maximum(a, _EPS), 0.0, 1.0), 0.0)
    at = d0 + s[:, None] * delta
    horizontal = np.hypot(at[:, 0], at[:, 1])
    i = int(np.argmin(horizontal))
    t_min = t[i] + s[i] * (t[i + 1] - t[i])
    return ClosestApproach(float(horizontal[i]), float(abs(at[i, 2])), float(t_min))


def volume_entered(
    t_s: ArrayLike,
    own_ned: ArrayLike,
    intruder_ned: ArrayLike,
    horizontal_m: float,
    vertical_m: float,
) -> bool:
    """Whether |horizontal| < horizontal_m and |vertical| < vertical_m at one instant.

    On each segment the horizontal-inside set is an interval of the quadratic
    |d_h + s delta_h|^2 < R^2 and the vertical-inside set an interval of the linear
    |d_z + s delta_z| < V; the volume is entered if the two intersect inside [0, 1].
    """
    d = _relative(own_ned, intruder_ned)
    if len(np.asarray(t_s)) != len(d):
        raise ValueError("times and positions must have the same length")
    if len(d) == 1:
        return bool(np.hypot(*d[0, :2]) < horizontal_m and abs(d[0, 2]) < vertical_m)
    d0 = d[:-1]
    delta = d[1:] - d0
    a = np.einsum("ij,ij->i", delta[:, :2], delta[:, :2])
    b = 2.0 * np.einsum("ij,ij->i", d0[:, :2], delta[:, :2])
    c = np.einsum("ij,ij->i", d0[:, :2], d0[:, :2]) - horizontal_m**2
    moving = a > _EPS
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    safe_a = np.where(moving, a, 1.0)
    h_lo = np.where(moving, (-b - root) / (2.0 * safe_a), np.where(c < 0, 0.0, np.inf))
    h_hi = np.where(moving, (-b + root) / (2.0 * safe_a), np.where(c < 0, 1.0, -np.inf))
    h_hi = np.where(moving & (disc <= 0), -np.inf, h_hi)

    z0 = d0[:, 2]
    dz = delta[:, 2]
    climbing = np.abs(dz) > _EPS
    safe_dz = np.where(climbing, dz, 1.0)
    r1 = (-vertical_m - z0) / safe_dz
    r2 = (vertical_m - z0) / safe_dz
    flat_inside = np.abs(z0) < vertical_m
    v_lo = np.where(climbing, np.minimum(r1, r2), np.where(flat_inside, 0.0, np.inf))
    v_hi = np.where(climbing, np.maximum(r1, r2), np.where(flat_inside, 1.0, -np.inf))

    lo = np.maximum(np.maximum(h_lo, v_lo), 0.0)
    hi = np.minimum(np.minimum(h_hi, v_hi), 1.0)
    return bool(np.any(lo < hi))


def polyline_length(points_ned: ArrayLike) -> float:
    p = np.asarray(points_ned, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def _distance_to_polyline(points: FloatArray, line: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distance of each point to a polyline, and the arc length of its closest point."""
    if len(line) == 1:
        return np.linalg.norm(points - line[0], axis=1), np.zeros(len(points))
    a = line[:-1]
    seg = line[1:] - a
    seg_len2 = np.maximum(np.einsum("ij,ij->i", seg, seg), _EPS)
    rel = points[:, None, :] - a[None, :, :]
    rho = np.clip(np.einsum("nij,ij->ni", rel, seg) / seg_len2, 0.0, 1.0)
    foot = a[None, :, :] + rho[:, :, None] * seg[None, :, :]
    dist = np.linalg.norm(points[:, None, :] - foot, axis=2)
    j = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    cum = np.concatenate([[0.0], np.cumsum(np.sqrt(seg_len2))])
    arc = cum[j] + rho[rows, j] * np.sqrt(seg_len2[j])
    return dist[rows, j], arc


def path_metrics(
    t_s: ArrayLike,
    own_ned: ArrayLike,
    start_ned: ArrayLike,
    waypoints_ned: ArrayLike,
    airspeed_mps: float,
    t_reached_s: float | None = None,
) -> PathMetrics:
    """Path length flown until the mission's last waypoint was reached (t_reached_s) or the end.

    The nominal path is start -> waypoints. Deviation is the largest 3-D distance of a record
    from it; time lost is the time taken beyond covering the same nominal progress at the
    nominal airspeed (progress = the nominal length if reached, else the arc length of the
    nominal point closest to the last position).
    """
    t = np.asarray(t_s, dtype=float)
    own = np.asarray(own_ned, dtype=float)
    line = np.vstack([np.asarray(start_ned, dtype=float)[None, :], np.asarray(waypoints_ned)])
    nominal = polyline_length(line)
    # JSBSim's clock runs a few 1e-11 s off the records': a pass at the last record counts
    reached = t_reached_s is not None and t_reached_s <= t[-1] + 1e-6
    t_end = (
        min(float(t_reached_s), float(t[-1]))
        if reached and t_reached_s is not None
        else float(t[-1])
    )
    keep = t <= t_end
    pts = own[keep]
    if t_end > t[keep][-1] and keep.sum() < len(t):
        k = int(keep.sum())
        s = (t_end - t[k - 1]) / (t[k] - t[k - 1])
        pts = np.vstack([pts, own[k - 1] + s * (own[k] - own[k - 1])])
    length = polyline_length(pts)
    dist, arc = _distance_to_polyline(pts, line)
    progress = nominal if reached else float(arc[-1])
    time_lost = t_end - float(t[0]) - progress / airspeed_mps
    return PathMetrics(length, nominal, float(dist.max()), time_lost, t_end, bool(reached))


def latency_ms(latencies_s: ArrayLike) -> tuple[float, float, float]:
    """(p50, p99, max) in milliseconds; NaN when the planner never ran."""
    lat = np.asarray(latencies_s, dtype=float) * 1e3
    if lat.size == 0:
        return (math.nan, math.nan, math.nan)
    p50, p99 = np.percentile(lat, [50.0, 99.0])
    return float(p50), float(p99), float(lat.max())


def intruder_metrics(
    intruder_id: str,
    t_s: ArrayLike,
    own_ned: ArrayLike,
    intruder_ned: ArrayLike,
    nmac_volume_m: tuple[float, float],
    well_clear_volume_m: tuple[float, float],
) -> IntruderMetrics:
    """Closest approach and NMAC / loss-of-well-clear flags for one intruder.

    Volumes are (horizontal_m, vertical_m): inside means |horizontal| < h and |vertical| < v
    at the same instant.
    """
    ca = closest_approach(t_s, own_ned, intruder_ned)
    return IntruderMetrics(
        id=str(intruder_id),
        min_horizontal_m=ca.min_horizontal_m,
        vertical_at_min_m=ca.vertical_at_min_m,
        t_min_s=ca.t_min_s,
        nmac=volume_entered(t_s, own_ned, intruder_ned, *nmac_volume_m),
        lowc=volume_entered(t_s, own_ned, intruder_ned, *well_clear_volume_m),
    )
