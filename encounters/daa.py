"""DAIDALUS state files (.daa) in: read one, and turn it into an encounter.

`encounters.daa_columns` holds the units and columns tables and reads the header and the units
line; `encounters.daa_read` reads the file into its states (`read_daa`, `DaaStates`: SI NED),
refusing in one line naming the line (and the column) what DAIDALUS would read as a wrong
number without a word. Here `encounter_from_daa` builds the encounter: the ownship's first
state, a mission along its flown track, each intruder a tabulated track
(`encounters.types.StateTable`, times shifted to start at 0), flown on along the last
velocities where the file ends too soon (`_extended`); a lat/lon file's encounter keeps the
point it is mapped about as its `reference` (so an export maps it back). numpy only.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from encounters.daa_read import DaaStates, read_daa
from encounters.errors import InputError
from encounters.types import (
    Encounter,
    Environment,
    IntruderSpec,
    OwnshipSpec,
    Reference,
    StateTable,
    Vec3,
)
from encounters.validation import (
    MAX_DURATION_S,
    MIN_SPACING_TURN_RADII,
    default_aircraft,
    mission_time_s,
    turn_radius_m,
)

__all__ = [
    "AFTER_CPA_S",
    "MISSION_TOLERANCE_M",
    "DaaStates",
    "Track",
    "encounter_from_daa",
    "intruder_class",
    "mission",
    "read_daa",
]

MISSION_TOLERANCE_M = 25.0  # the mission's waypoints stay this close to the flown track
AFTER_CPA_S = 10.0  # an encounter extended past the file runs on this long after the last CPA


def intruder_class(speed_mps: float) -> str:
    """small-uas up to 45 m/s (the random model's small-UAS range), else general-aviation."""
    return "small-uas" if speed_mps <= 45.0 else "general-aviation"


def mission(
    positions_ned: NDArray[np.float64],
    airspeed_mps: float,
    tolerance_m: float = MISSION_TOLERANCE_M,
    gap: float | None = None,
) -> tuple[Vec3, ...]:
    """Waypoints along a flown track: its Douglas-Peucker simplification (within tolerance_m,
    horizontally), waypoints closer than `gap` (default: two turn radii at airspeed_mps in
    still air) to the previous one dropped; the last one is the track's end."""
    xy = positions_ned[:, :2]
    keep = _simplify(xy, tolerance_m)
    if gap is None:
        gap = MIN_SPACING_TURN_RADII * turn_radius_m(airspeed_mps) * 1.001
    points: list[int] = []
    prev = xy[0]
    for i in keep[1:]:
        if math.hypot(*(xy[i] - prev)) >= gap:
            points.append(i)
            prev = xy[i]
    last = len(xy) - 1
    if points and points[-1] != last:
        if math.hypot(*(xy[last] - xy[points[-1]])) < gap:
            points[-1] = last
        else:
            points.append(last)
    if not points:
        points = [last]
    return tuple((float(p[0]), float(p[1]), float(p[2])) for p in positions_ned[points])


def _simplify(xy: NDArray[np.float64], tolerance_m: float) -> list[int]:
    """Douglas-Peucker: the indices kept (first and last always)."""
    keep = {0, len(xy) - 1}
    stack = [(0, len(xy) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        chord = xy[b] - xy[a]
        length = math.hypot(*chord)
        rel = xy[a + 1 : b] - xy[a]
        if length > 0:
            dist = np.abs(chord[0] * rel[:, 1] - chord[1] * rel[:, 0]) / length
        else:
            dist = np.hypot(rel[:, 0], rel[:, 1])
        i = int(np.argmax(dist))
        if dist[i] > tolerance_m:
            keep.add(a + 1 + i)
            stack += [(a, a + 1 + i), (a + 1 + i, b)]
    return sorted(keep)


def encounter_from_daa(
    path: str | os.PathLike[str], encounter_id: str | None = None
) -> tuple[Encounter, DaaStates]:
    """The encounter of a .daa file (and its states): the ownship starts at its first state
    (heading and airspeed from its first velocity relative to the air: the file's wind, else
    still air) and flies a mission along its flown track (`mission`); each intruder flies its
    rows as a track. The duration is the file's span, extended (`_extended`) where the file
    ends too soon: before the mission is two turn radii long, before an intruder's closest
    approach (straight on, +AFTER_CPA_S), or before the mission at the first airspeed is
    flown; past the file every aircraft flies on along its last velocity. The encounter is
    not validated here (`encounters.validate` is: a file is data, the envelope is the
    flight's)."""
    source = str(path)
    states = read_daa(path)
    t_own, p_own, v_own = states.of(0)
    span = float(states.times_s.max())
    if span <= 0.0:
        raise InputError(source, "time", "the file spans no time: one time step only")
    wind = states.wind_ned if states.wind_ned is not None else (0.0, 0.0, 0.0)
    an, ae = v_own[0][0] - wind[0], v_own[0][1] - wind[1]  # the air-relative velocity
    airspeed = math.hypot(an, ae)
    lo, hi = default_aircraft().envelope.airspeed_mps
    mission_speed = min(max(airspeed, lo), hi)  # the turn radius the mission is spaced for
    tracks = []
    for k, name in enumerate(states.names[1:], start=1):
        t, p, v = states.of(k)
        if t[0] != 0.0:
            line = int(states.lines[states.aircraft == k][0])
            raise InputError(
                source,
                f"line {line}",
                f"{name!r} first appears at "
                f"{t[0] + states.start_time_s:g} s, after the ownship's first "
                "state: a track starts at the encounter's start",
            )
        tracks.append((name, t, p, v))
    gap = MIN_SPACING_TURN_RADII * turn_radius_m(mission_speed + math.hypot(*wind[:2])) * 1.001
    own_end = float(t_own[-1])
    duration = _extended(own_end, span, p_own, v_own, tracks, gap)
    p_flown = p_own
    if duration > own_end:  # the ownship flies on along its last velocity
        p_flown = np.vstack([p_own, p_own[-1] + v_own[-1] * (duration - own_end)])
    ownship = OwnshipSpec(
        position_ned=_vec(p_own[0]),
        heading_rad=math.atan2(ae, an),
        airspeed_mps=airspeed,
        waypoints_ned=mission(p_flown, mission_speed, gap=gap),
    )
    if airspeed > math.hypot(*wind[:2]):  # the run covers the mission at its first airspeed
        flown = mission_time_s(ownship, wind)
        if flown > duration:
            duration = flown
    intruders = []
    for name, t, p, v in tracks:
        if duration > t[-1]:  # on along the last velocity to the end of the run
            p = np.vstack([p, p[-1] + v[-1] * (duration - t[-1])])
            v = np.vstack([v, v[-1]])
            t = np.append(t, duration)
        track = StateTable(tuple(float(x) for x in t), tuple(map(_vec, p)), tuple(map(_vec, v)))
        speed = float(np.hypot(v[:, 0], v[:, 1]).max())
        intruders.append(IntruderSpec.tabulated(name, intruder_class(speed), track))
    stem = Path(path).stem
    described = f"imported from the DAIDALUS state file {Path(path).name}"
    if duration > span:
        described += f" ({span:g} s), flown on along the last velocities to {duration:g} s"
    return (
        Encounter(
            id=encounter_id or stem,
            duration_s=duration,
            ownship=ownship,
            intruders=tuple(intruders),
            description=described,
            environment=Environment(wind_ned=wind),
            # a lat/lon file's NED origin is its ownship's first position, altitude 0 = sea level
            reference=(
                Reference(*states.origin_lat_lon_deg, 0.0)
                if states.origin_lat_lon_deg is not None
                else None
            ),
        ),
        states,
    )


Track = tuple[str, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _extended(
    own_end: float,
    span: float,
    p_own: NDArray[np.float64],
    v_own: NDArray[np.float64],
    tracks: list[Track],
    gap_m: float,
) -> float:
    """The run's length: the file's span, or longer where the file ends before the ownship's
    track is two turn radii (`gap_m`) long or before an intruder's closest approach (both
    flying straight on from their last states, then AFTER_CPA_S more); at most
    MAX_DURATION_S (validation names what is still too short)."""
    end = span
    length = float(np.hypot(*(p_own[-1][:2] - p_own[0][:2])))
    speed = float(np.hypot(*v_own[-1][:2]))
    if length < gap_m and speed > 0.0:
        end = max(end, own_end + (gap_m - length) / speed)
    for _, t, p, v in tracks:
        # relative motion from the later of the two ends, both straight on
        t0 = max(float(t[-1]), own_end)
        rel = (p[-1] + v[-1] * (t0 - t[-1])) - (p_own[-1] + v_own[-1] * (t0 - own_end))
        vel = v[-1] - v_own[-1]
        closing = float(vel[0] ** 2 + vel[1] ** 2)
        if closing > 0.0:
            t_cpa = t0 - float(rel[0] * vel[0] + rel[1] * vel[1]) / closing
            if t_cpa > span - AFTER_CPA_S:
                end = max(end, t_cpa + AFTER_CPA_S)
    return min(end, MAX_DURATION_S)


def _vec(row: NDArray[np.float64]) -> Vec3:
    return (float(row[0]), float(row[1]), float(row[2]))
