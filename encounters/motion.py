"""Closed-form motion: intruders along their maneuvers or their tabulated tracks, the ownship
along its nominal mission, and the nominal closest approach of the two.

An intruder's path is cut once into segments (a table, memoised per spec) inside which the
turn rate, the acceleration and the vertical rate are constant. Horizontal position in a
segment, with z = north + i east, heading psi(t) = psi0 + w t and speed v(t) = v0 + a t:

    z(t) = z0 + e^{i psi0} [F(t) - F(0)],   F(s) = (v0 + a s) e^{i w s} / (i w) + a e^{i w s} / w^2

(w != 0; the integral of v e^{i psi}), or z0 + e^{i psi0} (v0 t + a t^2 / 2) when w = 0. So a
turn at constant speed is a circular arc of radius v / |w|.

A tabulated intruder (a track: times t_k, positions p_k, velocities v_k) is interpolated by
cubic Hermite between rows: with h = t_{k+1} - t_k and s = (t - t_k) / h,

    p(t) = p_k + (p_{k+1} - p_k) H01(s) + h [v_k H10(s) + v_{k+1} H11(s)],
    H01 = 3s^2 - 2s^3, H10 = s^3 - 2s^2 + s, H11 = s^3 - s^2,

and the velocity is its exact derivative, so positions and velocities agree and the path is C1
(the row values come back bit for bit). Outside the rows it goes straight on along the end
velocity (see `tabulated_states`).

The specs are read through protocols, not imported: `encounters.types`' methods
(`IntruderSpec.states_at`, `OwnshipSpec.nominal_states_at`, `Encounter.geometry_columns`) are
this module's functions, so it stays below the types (no import circle).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

_Vec3 = tuple[float, float, float]  # encounters.types.Vec3


class ManeuverFields(Protocol):
    """What the motion reads of an `encounters.types.Maneuver`."""

    @property
    def start_s(self) -> float: ...
    @property
    def turn_rate_rad_s(self) -> float | None: ...
    @property
    def target_heading_rad(self) -> float | None: ...
    @property
    def vertical_speed_mps(self) -> float | None: ...
    @property
    def target_altitude_m(self) -> float | None: ...
    @property
    def acceleration_mps2(self) -> float | None: ...
    @property
    def target_speed_mps(self) -> float | None: ...


class IntruderFields(Protocol):
    """What the motion reads of an `encounters.types.IntruderSpec` (hashable: memoised)."""

    @property
    def position_ned(self) -> _Vec3: ...
    @property
    def heading_rad(self) -> float: ...
    @property
    def speed_mps(self) -> float: ...
    @property
    def vertical_rate_mps(self) -> float: ...
    @property
    def maneuvers(self) -> Sequence[ManeuverFields]: ...
    @property
    def track(self) -> TrackFields | None: ...
    def __hash__(self) -> int: ...


class TrackArrays(NamedTuple):
    """A track as arrays: times (n,), strictly increasing; positions and velocities NED (n, 3)."""

    times_s: NDArray[np.float64]
    positions_ned: NDArray[np.float64]
    velocities_ned: NDArray[np.float64]


class TrackFields(Protocol):
    """What the motion reads of an `encounters.types.StateTable` (its arrays, built once)."""

    @property
    def arrays(self) -> TrackArrays: ...


class OwnshipFields(Protocol):
    """What the motion reads of an `encounters.types.OwnshipSpec`."""

    @property
    def position_ned(self) -> _Vec3: ...
    @property
    def airspeed_mps(self) -> float: ...
    @property
    def waypoints_ned(self) -> Sequence[_Vec3]: ...


TWO_PI = 2.0 * math.pi


class SegmentTable(NamedTuple):
    """Per segment k (arrays of equal length): start time and the state and rates there."""

    t0_s: NDArray[np.float64]
    z0: NDArray[np.complex128]  # north + i east, m
    down0_m: NDArray[np.float64]
    heading0_rad: NDArray[np.float64]
    speed0_mps: NDArray[np.float64]
    accel_mps2: NDArray[np.float64]
    turn_rate_rad_s: NDArray[np.float64]
    climb_rate_mps: NDArray[np.float64]


def _advance(
    z: complex, v: float, psi: float, a: float, w: float, dt: float
) -> tuple[complex, float, float]:
    """Horizontal state after dt in one segment (the module docstring's formula)."""
    rot = complex(math.cos(psi), math.sin(psi))
    if w == 0.0:
        return z + rot * (v * dt + 0.5 * a * dt * dt), v + a * dt, psi
    e = complex(math.cos(w * dt), math.sin(w * dt))
    f1 = (v + a * dt) * e / (1j * w) + a * e / (w * w)
    f0 = v / (1j * w) + a / (w * w)
    return z + rot * (f1 - f0), v + a * dt, psi + w * dt


@lru_cache(maxsize=4096)
def segment_table(spec: IntruderFields) -> SegmentTable:
    """Cut the spec's motion into constant-rate segments (maneuvers in start order; a tracked
    intruder's motion is its track, not these segments of its start state)."""
    maneuvers = sorted(spec.maneuvers, key=lambda m: m.start_s)
    t = 0.0
    z = complex(spec.position_ned[0], spec.position_ned[1])
    down = float(spec.position_ned[2])
    psi, v, climb = float(spec.heading_rad), float(spec.speed_mps), float(spec.vertical_rate_mps)
    w = a = 0.0
    inf = math.inf
    turn_end = speed_end = climb_end = inf
    psi_target = v_target = down_target = 0.0
    rows: list[tuple[float, complex, float, float, float, float, float, float]] = []
    i = 0
    while True:
        while i < len(maneuvers) and maneuvers[i].start_s <= t:
            m = maneuvers[i]
            i += 1
            if m.turn_rate_rad_s is not None and m.target_heading_rad is not None:
                rate = m.turn_rate_rad_s
                if rate > 0:
                    sweep = (m.target_heading_rad - psi) % TWO_PI
                else:
                    sweep = (psi - m.target_heading_rad) % TWO_PI
                w, psi_target = (rate, m.target_heading_rad) if sweep > 0 else (0.0, psi)
                turn_end = t + sweep / abs(rate) if sweep > 0 else inf
            if m.vertical_speed_mps is not None and m.target_altitude_m is not None:
                down_target = -m.target_altitude_m
                gap = down - down_target  # > 0: target above, climb
                climb = math.copysign(m.vertical_speed_mps, gap) if gap != 0 else 0.0
                climb_end = t + abs(gap) / m.vertical_speed_mps if gap != 0 else inf
            if m.acceleration_mps2 is not None and m.target_speed_mps is not None:
                v_target = m.target_speed_mps
                gap = v_target - v
                a = math.copysign(m.acceleration_mps2, gap) if gap != 0 else 0.0
                speed_end = t + abs(gap) / m.acceleration_mps2 if gap != 0 else inf
        rows.append((t, z, down, psi, v, a, w, climb))
        next_start = maneuvers[i].start_s if i < len(maneuvers) else inf
        t_next = min(next_start, turn_end, speed_end, climb_end)
        if t_next == inf:
            break
        dt = t_next - t
        z, v, psi = _advance(z, v, psi, a, w, dt)
        down -= climb * dt
        t = t_next
        if turn_end == t:
            psi, w, turn_end = psi_target, 0.0, inf
        if speed_end == t:
            v, a, speed_end = v_target, 0.0, inf
        if climb_end == t:
            down, climb, climb_end = down_target, 0.0, inf
    cols = list(zip(*rows, strict=True))
    return SegmentTable(
        np.array(cols[0]),
        np.array(cols[1], dtype=np.complex128),
        *(np.array(c, dtype=np.float64) for c in cols[2:]),
    )


def intruder_states(
    spec: IntruderFields, times_s: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions and velocities NED (n, 3) of the intruder at times_s: along its track if it
    has one (`tabulated_states`), else along its maneuvers (before t = 0 the first segment is
    extrapolated)."""
    t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
    if spec.track is not None:
        return tabulated_states(spec.track.arrays, t)
    tab = segment_table(spec)
    k = np.clip(np.searchsorted(tab.t0_s, t, side="right") - 1, 0, None)
    tau = t - tab.t0_s[k]
    v0, a, w = tab.speed0_mps[k], tab.accel_mps2[k], tab.turn_rate_rad_s[k]
    psi0 = tab.heading0_rad[k]
    rot = np.exp(1j * psi0)
    turning = w != 0.0
    ws = np.where(turning, w, 1.0)
    e = np.exp(1j * ws * tau)
    arc = ((v0 + a * tau) * e - v0) / (1j * ws) + a * (e - 1.0) / (ws * ws)
    line = v0 * tau + 0.5 * a * tau * tau
    z = tab.z0[k] + rot * np.where(turning, arc, line)
    vel_h = (v0 + a * tau) * np.exp(1j * (psi0 + np.where(turning, w, 0.0) * tau))
    climb = tab.climb_rate_mps[k]
    pos = np.column_stack([z.real, z.imag, tab.down0_m[k] - climb * tau])
    vel = np.column_stack([vel_h.real, vel_h.imag, 0.0 - climb])
    return pos, vel


def track_arrays(
    times_s: ArrayLike, positions_ned: ArrayLike, velocities_ned: ArrayLike
) -> TrackArrays:
    """Read-only float arrays of a track's columns (lengths are checked by validation)."""
    cols = (
        np.array(times_s, dtype=np.float64).reshape(-1),
        np.array(positions_ned, dtype=np.float64).reshape(-1, 3),
        np.array(velocities_ned, dtype=np.float64).reshape(-1, 3),
    )
    for c in cols:
        c.setflags(write=False)
    return TrackArrays(*cols)


def integrate_rates(
    position_ned: _Vec3,
    heading_rad: float,
    speed_mps: float,
    turn_rate_rad_s: ArrayLike,
    acceleration_mps2: ArrayLike,
    vertical_rate_mps: ArrayLike,
    dt_s: float = 1.0,
) -> TrackArrays:
    """The rows of a track flown from a start state by steps of dt_s (vectorised).

    Step k (n of them) turns at turn_rate_rad_s[k] (> 0 right) and accelerates at
    acceleration_mps2[k]; vertical_rate_mps holds the n + 1 vertical rates (> 0 climbing) at
    the rows. That is the track update of the MIT LL encounter models (psi += psidot,
    v += vdot, h += hdot, position += v (cos psi, sin psi), psi clockwise from north so north
    and east are the two components), integrated exactly over each step instead of by Euler:
    each step's horizontal path is the segment formula of the module docstring, and the
    vertical rate varies linearly between rows (the altitude gains dt (hdot_k + hdot_k+1) / 2).
    Heading, speed and vertical rate are then continuous, the velocity at each row is the
    true one, and the Hermite interpolation between rows is C1 and near exact. (Lengths are
    the caller's to check: `encounters.types.StateTable.from_rates`.)
    """
    w = np.atleast_1d(np.asarray(turn_rate_rad_s, dtype=np.float64))
    a = np.atleast_1d(np.asarray(acceleration_mps2, dtype=np.float64))
    climb = np.atleast_1d(np.asarray(vertical_rate_mps, dtype=np.float64))
    n = len(w)
    dt = float(dt_s)
    psi = float(heading_rad) + np.concatenate([[0.0], np.cumsum(w * dt)])
    v = float(speed_mps) + np.concatenate([[0.0], np.cumsum(a * dt)])
    v0, psi0 = v[:-1], psi[:-1]
    turning = w != 0.0
    ws = np.where(turning, w, 1.0)
    e = np.exp(1j * ws * dt)
    arc = ((v0 + a * dt) * e - v0) / (1j * ws) + a * (e - 1.0) / (ws * ws)
    line = v0 * dt + 0.5 * a * dt * dt
    step = np.exp(1j * psi0) * np.where(turning, arc, line)
    z = complex(position_ned[0], position_ned[1]) + np.concatenate([[0.0], np.cumsum(step)])
    down = float(position_ned[2]) - np.concatenate(
        [[0.0], np.cumsum(0.5 * dt * (climb[:-1] + climb[1:]))]
    )
    times = dt * np.arange(n + 1, dtype=np.float64)
    vel_h = v * np.exp(1j * psi)
    return track_arrays(
        times,
        np.column_stack([z.real, z.imag, down]),
        np.column_stack([vel_h.real, vel_h.imag, 0.0 - climb]),
    )


def integrate_samples(
    position_ned: _Vec3,
    speed_mps: ArrayLike,
    heading_rad: ArrayLike,
    vertical_rate_mps: ArrayLike,
    dt_s: float = 1.0,
) -> TrackArrays:
    """The rows of a track from samples every dt_s of ground speed, heading and vertical rate
    (n + 1 each): between samples the speed changes linearly and the heading at a constant
    rate the short way round (`integrate_rates` with those rates)."""
    v = np.atleast_1d(np.asarray(speed_mps, dtype=np.float64))
    psi = np.atleast_1d(np.asarray(heading_rad, dtype=np.float64))
    climb = np.atleast_1d(np.asarray(vertical_rate_mps, dtype=np.float64))
    dpsi = (np.diff(psi) + math.pi) % TWO_PI - math.pi
    return integrate_rates(
        position_ned, float(psi[0]), float(v[0]), dpsi / dt_s, np.diff(v) / dt_s, climb, dt_s
    )


def tabulated_states(
    track: TrackArrays, times_s: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions and velocities NED (n, 3) along a track at times_s (vectorised).

    Between rows: cubic Hermite (the module docstring). At a row's time: that row exactly.
    After the last row: straight on along the last velocity, and before the first one straight
    back along the first velocity. Holding the end position instead would stop the aircraft in
    the air (a velocity that is not the position's derivative, or a jump to zero); dead
    reckoning keeps the path C1 and is what the closed-form intruders do before t = 0. The
    encounter's validation allows at most `encounters.validation.TRACK_END_TOLERANCE_S` of
    it at the end.
    """
    t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
    tt, pp, vv = track
    n = len(tt)
    k = np.searchsorted(tt, t, side="right") - 1
    outside = (k < 0) | (k >= n - 1)
    if n >= 2:  # Hermite in each time's interval (an end one outside the rows: replaced below)
        ki = np.clip(k, 0, n - 2)
        t0 = tt[ki]
        h = (tt[ki + 1] - t0)[:, None]
        s = ((t - t0)[:, None]) / h
        s2 = s * s
        s3 = s2 * s
        p0, v0, v1 = pp[ki], vv[ki], vv[ki + 1]
        chord = pp[ki + 1] - p0
        pos = p0 + chord * (3.0 * s2 - 2.0 * s3) + h * (v0 * (s3 - 2.0 * s2 + s) + v1 * (s3 - s2))
        vel = (
            v0 * (3.0 * s2 - 4.0 * s + 1.0)
            + v1 * (3.0 * s2 - 2.0 * s)
            + chord * (6.0 * (s - s2) / h)
        )
    else:
        pos, vel = np.empty((len(t), 3)), np.empty((len(t), 3))
    if np.any(outside):
        end = np.where(k[outside] < 0, 0, n - 1)
        pos[outside] = pp[end] + vv[end] * (t[outside] - tt[end])[:, None]
        vel[outside] = vv[end]
    return pos, vel


def ground_speed_mps(airspeed_mps: float, course_rad: float, wind_ned: _Vec3) -> float:
    """Ground speed along a course in a steady horizontal wind (the wind triangle)."""
    un, ue = math.cos(course_rad), math.sin(course_rad)
    along = wind_ned[0] * un + wind_ned[1] * ue
    across = wind_ned[1] * un - wind_ned[0] * ue
    return along + math.sqrt(airspeed_mps * airspeed_mps - across * across)


def crab_heading_rad(airspeed_mps: float, course_rad: float, wind_ned: _Vec3) -> float:
    """The heading that holds the course in the wind."""
    vg = ground_speed_mps(airspeed_mps, course_rad, wind_ned)
    an = vg * math.cos(course_rad) - wind_ned[0]
    ae = vg * math.sin(course_rad) - wind_ned[1]
    return math.atan2(ae, an)


class Legs(NamedTuple):
    """The nominal mission as legs: start points (m), unit directions (3-D), ground speed
    along the leg (m/s of 3-D path), start times (s)."""

    start_ned: NDArray[np.float64]
    direction: NDArray[np.float64]
    speed_mps: NDArray[np.float64]
    t0_s: NDArray[np.float64]


def mission_legs(ownship: OwnshipFields, wind_ned: _Vec3 = (0.0, 0.0, 0.0)) -> Legs:
    """Straight legs start -> waypoints; each flown at the horizontal ground speed the
    airspeed gives on its course (altitude changes linearly with distance along the leg)."""
    pts = np.array((ownship.position_ned, *ownship.waypoints_ned), dtype=np.float64)
    delta = np.diff(pts, axis=0)
    horiz = np.hypot(delta[:, 0], delta[:, 1])
    length = np.linalg.norm(delta, axis=1)
    courses = np.arctan2(delta[:, 1], delta[:, 0])
    vg = np.array([ground_speed_mps(ownship.airspeed_mps, c, wind_ned) for c in courses])
    speed = vg * length / horiz  # 3-D path speed for the horizontal ground speed vg
    durations = length / speed
    t0 = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    return Legs(pts[:-1], delta / length[:, None], speed, t0)


def ownship_states(
    ownship: OwnshipFields, times_s: ArrayLike, wind_ned: _Vec3 = (0.0, 0.0, 0.0)
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nominal positions and ground velocities NED (n, 3): along the legs, then straight on
    along the last one."""
    t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
    legs = mission_legs(ownship, wind_ned)
    k = np.clip(np.searchsorted(legs.t0_s, t, side="right") - 1, 0, None)
    vel = legs.direction[k] * legs.speed_mps[k][:, None]
    pos = legs.start_ned[k] + vel * (t - legs.t0_s[k])[:, None]
    return pos, vel


def wrap_deg(angle_deg: float) -> float:
    """Wrap to [-180, 180)."""
    return (angle_deg + 180.0) % 360.0 - 180.0


def wrap_rad(angle_rad: float) -> float:
    """Wrap to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class Pass(NamedTuple):
    """An intruder's nominal closest approach (by horizontal range) within a duration."""

    t_cpa_s: float
    hmd_m: float
    vmd_m: float  # intruder altitude minus ownship altitude at t_cpa_s
    approach_angle_deg: float
    climb_rate_mps: float  # the intruder's, at t_cpa_s
    nmac: bool  # inside the NMAC volume at any time of the duration
    min_range_m: float  # smallest horizontal range at any time


def closest_pass(
    ownship: OwnshipFields,
    intruder: IntruderFields,
    wind_ned: _Vec3,
    duration_s: float,
    nmac_m: tuple[float, float],
    step_s: float = 0.05,
) -> Pass:
    """Closest approach of the intruder to the nominal ownship on a step_s grid over
    [0, duration_s], refined to 1e-3 s around the horizontal minimum; nmac_m is the NMAC
    volume (horizontal, vertical)."""
    t = np.arange(0.0, duration_s + step_s / 2, step_s)
    po, _ = ownship_states(ownship, t, wind_ned)
    pi, _ = intruder_states(intruder, t)
    rel = pi - po
    horiz = np.hypot(rel[:, 0], rel[:, 1])
    vert = np.abs(rel[:, 2])
    nmac = bool(np.any((horiz < nmac_m[0]) & (vert < nmac_m[1])))
    j = int(np.argmin(horiz))
    lo, hi = max(0.0, t[j] - step_s), min(duration_s, t[j] + step_s)
    tf = np.linspace(lo, hi, 201)
    po_f, vo_f = ownship_states(ownship, tf, wind_ned)
    pi_f, vi_f = intruder_states(intruder, tf)
    rel_f = pi_f - po_f
    hf = np.hypot(rel_f[:, 0], rel_f[:, 1])
    m = int(np.argmin(hf))
    angle = math.degrees(math.atan2(vi_f[m, 1], vi_f[m, 0]) - math.atan2(vo_f[m, 1], vo_f[m, 0]))
    return Pass(
        t_cpa_s=float(tf[m]),
        hmd_m=float(hf[m]),
        vmd_m=float(-rel_f[m, 2]),
        approach_angle_deg=wrap_deg(angle),
        climb_rate_mps=float(-vi_f[m, 2]),
        nmac=nmac,
        min_range_m=float(min(horiz.min(), hf.min())),
    )
