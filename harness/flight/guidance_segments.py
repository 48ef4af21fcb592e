"""The path's segments: each leg with its fillet and switching geometry (Beard & McLain
(2012), alg. 6), precomputed as plain floats for the autopilot's guidance channel.

A segment is a leg's line, the line mode's end half-plane H(z, q), and, at a corner, the
fillet's orbit (centre, radius, direction, turn feed-forward) with its exit half-plane
H(x, q_next) and the exit's side of the centre. `harness.flight.guidance.PathManager` builds
them as it reaches them and writes one at a time into ap/guidance/*.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from harness.flight.errors import FlightParameterError
from harness.flight.guidance_config import GRAVITY_MPS2, GuidanceConfig


class Segment(NamedTuple):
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


def as_point(value: object, field: str, source: str) -> tuple[float, float, float]:
    try:
        n, e, d = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        problem = f"must be 3 numbers (north, east, down), got {value!r}"
        raise FlightParameterError(source, field, problem) from None
    if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(d)):
        raise FlightParameterError(source, field, f"must be finite, got {value!r}")
    return (n, e, d)


def leg_directions(path: Sequence[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """Per leg path[k] -> path[k+1]: the unit horizontal direction and the horizontal length."""
    dirs = []
    for k in range(1, len(path)):
        dn = path[k][0] - path[k - 1][0]
        de = path[k][1] - path[k - 1][1]
        length = math.hypot(dn, de)
        dirs.append((dn / length, de / length, length))
    return dirs


def build_segment(
    k: int,
    path: Sequence[tuple[float, float, float]],
    dirs: Sequence[tuple[float, float, float]],
    radius_m: float,
    airspeed_mps: float,
    config: GuidanceConfig,
) -> Segment:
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
        return Segment(*line)
    on, oe, out_length = dirs[k + 1]
    turn = math.acos(max(-1.0, min(1.0, qn * on + qe * oe)))  # heading change, pi - rho
    radius, tangent = radius_m, radius_m * math.tan(0.5 * turn)  # R / tan(rho/2)
    limit = config.max_fillet_fraction * min(length, out_length)
    if turn >= config.min_corner_rad and tangent > limit:
        radius, tangent = limit / math.tan(0.5 * turn), limit
    if turn < config.min_corner_rad or radius < config.min_fillet_radius_fraction * radius_m:
        return Segment(*line)
    bn, be = qn - on, qe - oe  # towards the centre, from the corner: -(q_in - q_out)
    norm = math.hypot(bn, be)
    centre = radius / math.cos(0.5 * turn)  # R / sin(rho/2)
    kp = config.course_kp
    cn, ce = end[0] - centre * bn / norm, end[1] - centre * be / norm
    xn, xe = end[0] + tangent * on, end[1] + tangent * oe
    zn, ze = end[0] - tangent * qn, end[1] - tangent * qe
    return Segment(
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


def build_segments(
    path: list[tuple[float, float, float]],
    radius_m: float,
    airspeed_mps: float,
    config: GuidanceConfig,
) -> tuple[Segment, ...]:
    """Every leg of path with its fillet (`build_segment`)."""
    dirs = leg_directions(path)
    return tuple(
        build_segment(k, path, dirs, radius_m, airspeed_mps, config) for k in range(len(path) - 1)
    )


__all__ = ["Segment", "as_point", "build_segment", "build_segments", "leg_directions"]
