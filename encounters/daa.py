"""DAIDALUS state files (.daa) in: read one, and turn it into an encounter.

The format (as DAIDALUS's StateReader reads it): lines starting with '#' are comments; a header
line names the columns (commas and/or blanks between them): the aircraft's name, a position
(`sx sy sz`, local Euclidean: x east, y north, z up; or `lat lon alt`), a velocity
(`vx vy vz`: east, north, up; or `trk gs vs`: track clockwise from north, ground speed,
vertical speed) and the time; an optional units line in brackets follows it (`[none] [m] ...`);
then one row per aircraft and time, rows grouped by time, the ownship first in every group.
Without a units line the DAIDALUS defaults hold: nmi (sx, sy), ft (sz, alt), knot (vx, vy, gs),
fpm (vz, vs), deg (lat, lon, trk), s (time).

`read_daa` returns the states in SI NED; `encounter_from_daa` builds the encounter: the
ownship's first state, a mission along its flown track, each intruder a tabulated track
(`encounters.types.StateTable`, times shifted to start at 0); a lat/lon file's encounter
keeps the point it is mapped about as its `reference` (so an export maps it back). numpy
only.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from encounters.errors import InputError
from encounters.types import Encounter, IntruderSpec, OwnshipSpec, Reference, StateTable, Vec3
from encounters.validation import MIN_SPACING_TURN_RADII, default_aircraft, turn_radius_m

# Unit name -> factor to SI (m, m/s, rad, s); the names DAIDALUS's unit strings use.
LENGTH = {"m": 1.0, "ft": 0.3048, "nmi": 1852.0, "nm": 1852.0, "km": 1000.0, "mi": 1609.344}
SPEED = {"m/s": 1.0, "mps": 1.0, "knot": 1852.0 / 3600.0, "kts": 1852.0 / 3600.0,
         "kn": 1852.0 / 3600.0, "fpm": 0.3048 / 60.0, "ft/min": 0.3048 / 60.0,
         "ft/s": 0.3048, "fps": 0.3048, "kph": 1000.0 / 3600.0, "km/h": 1000.0 / 3600.0,
         "mph": 1609.344 / 3600.0}  # fmt: skip
ANGLE = {"deg": math.pi / 180.0, "rad": 1.0}
TIME = {"s": 1.0, "sec": 1.0, "min": 60.0, "h": 3600.0, "hr": 3600.0}
NONE = ("none", "unitless", "unspecified")

# Column aliases (lower case) -> the canonical name.
ALIASES = {
    "name": "name", "aircraft": "name", "id": "name",
    "sx": "sx", "x": "sx", "sy": "sy", "y": "sy", "sz": "sz", "z": "sz",
    "lat": "lat", "latitude": "lat", "lon": "lon", "long": "lon", "longitude": "lon",
    "alt": "alt", "altitude": "alt",
    "vx": "vx", "vy": "vy", "vz": "vz",
    "trk": "trk", "track": "trk", "gs": "gs", "groundspeed": "gs", "vs": "vs",
    "verticalspeed": "vs",
    "time": "time", "tm": "time", "clock": "time", "st": "time",
}  # fmt: skip
# canonical column -> (its unit table, DAIDALUS's default unit)
KINDS: dict[str, tuple[dict[str, float], str]] = {
    "sx": (LENGTH, "nmi"), "sy": (LENGTH, "nmi"), "sz": (LENGTH, "ft"), "alt": (LENGTH, "ft"),
    "lat": (ANGLE, "deg"), "lon": (ANGLE, "deg"), "trk": (ANGLE, "deg"),
    "vx": (SPEED, "knot"), "vy": (SPEED, "knot"), "vz": (SPEED, "fpm"), "gs": (SPEED, "knot"),
    "vs": (SPEED, "fpm"), "time": (TIME, "s"),
}  # fmt: skip
POSITIONS = (("sx", "sy", "sz"), ("lat", "lon", "alt"))
VELOCITIES = (("vx", "vy", "vz"), ("trk", "gs", "vs"))
_SPLIT = re.compile(r"[,\s]+")
# WGS84, for lat/lon files mapped flat-earth about the ownship's first position.
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
MISSION_TOLERANCE_M = 25.0  # the mission's waypoints stay this close to the flown track


@dataclass(frozen=True)
class DaaStates:
    """A .daa file's states: names[k] flies rows where aircraft == k; times_s from the file's
    first time; NED metres and m/s; lines: each row's line number in the file. names[0] is the
    ownship. origin_lat_lon_deg: the point
    lat/lon files are mapped about (None for Euclidean files)."""

    names: tuple[str, ...]
    aircraft: NDArray[np.int64]
    times_s: NDArray[np.float64]
    positions_ned: NDArray[np.float64]
    velocities_ned: NDArray[np.float64]
    lines: NDArray[np.int64]
    start_time_s: float
    origin_lat_lon_deg: tuple[float, float] | None

    def of(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Times, positions and velocities of aircraft k."""
        sel = self.aircraft == k
        return self.times_s[sel], self.positions_ned[sel], self.velocities_ned[sel]


def _tokens(line: str) -> list[str]:
    return [t for t in _SPLIT.split(line.strip()) if t]


def _columns(source: str, number: int, line: str) -> list[str]:
    names = []
    for token in _tokens(line):
        canonical = ALIASES.get(token.lower())
        if canonical is None:
            raise InputError(source, f"line {number}", f"unknown column {token!r}")
        names.append(canonical)
    if not names or names[0] != "name":
        raise InputError(source, f"line {number}", "the header's first column must be NAME")
    for group in (POSITIONS, VELOCITIES):
        if not any(all(c in names for c in g) for g in group):
            want = " or ".join(" ".join(g) for g in group)
            raise InputError(source, f"line {number}", f"the header needs the columns {want}")
    if "time" not in names:
        raise InputError(source, f"line {number}", "the header needs a time column")
    twice = sorted({c for c in names if names.count(c) > 1})
    if twice:
        raise InputError(source, f"line {number}", f"column {twice[0]} given twice")
    return names


def _units(source: str, number: int, line: str, names: list[str]) -> list[float]:
    tokens = [t.strip("[]").lower() for t in _tokens(line)]
    if len(tokens) != len(names):
        raise InputError(source, f"line {number}", f"{len(tokens)} units for {len(names)} columns")
    factors = []
    for name, unit in zip(names, tokens, strict=True):
        if name not in KINDS:  # the name column, or an extra column read as is
            factors.append(1.0)
            continue
        table, _ = KINDS[name]
        if unit not in table:
            raise InputError(source, f"line {number}", f"unknown unit [{unit}] for {name}")
        factors.append(table[unit])
    return factors


def _default_units(names: list[str]) -> list[float]:
    return [KINDS[n][0][KINDS[n][1]] if n in KINDS else 1.0 for n in names]


def read_daa(path: str | os.PathLike[str]) -> DaaStates:
    """The states of a .daa file; InputError naming the line for a file that is not one."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "file", f"unreadable: {exc}") from None
    names: list[str] | None = None
    factors: list[float] = []
    rows: list[tuple[int, str, list[float]]] = []
    header_line = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if names is None:
            if "=" in line:  # a parameter line before the header (DAIDALUS configuration)
                continue
            names = _columns(source, number, line)
            header_line = number
            factors = _default_units(names)
            continue
        if line.startswith("["):
            if rows or number != _next_line(text, header_line):
                raise InputError(source, f"line {number}", "a units line must follow the header")
            factors = _units(source, number, line, names)
            continue
        tokens = _tokens(line)
        if len(tokens) != len(names):
            raise InputError(source, f"line {number}",
                             f"{len(tokens)} fields, the header names {len(names)}")  # fmt: skip
        try:
            values = [float(t) for t in tokens[1:]]
        except ValueError:
            bad = next(t for t in tokens[1:] if not _is_number(t))
            raise InputError(source, f"line {number}", f"{bad!r} is not a number") from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(source, f"line {number}", "a value is not finite")
        rows.append((number, tokens[0], [v * f for v, f in zip(values, factors[1:], strict=True)]))
    end = f"line {len(text.splitlines())}"
    if names is None:
        raise InputError(source, end, "the file ends without a header line (NAME, position, "
                         "velocity, time)")  # fmt: skip
    if not rows:
        raise InputError(source, end, "the file ends without a state: it has no ownship")
    return _states(source, names[1:], rows)


def _next_line(text: str, after: int) -> int:
    """The number of the first non-blank, non-comment line after line `after`."""
    for number, raw in enumerate(text.splitlines()[after:], start=after + 1):
        if raw.strip() and not raw.strip().startswith("#"):
            return number
    return -1


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _states(source: str, columns: list[str], rows: list[tuple[int, str, list[float]]]) -> DaaStates:
    col = {c: i for i, c in enumerate(columns)}
    ownship = rows[0][1]
    order: dict[str, int] = {}
    seen_now: set[str] = set()
    prev_t = -math.inf
    for number, name, values in rows:
        t = values[col["time"]]
        if t < prev_t:
            raise InputError(source, f"line {number}",
                             f"time {t:g} s is before the previous row's {prev_t:g} s")  # fmt: skip
        if t > prev_t:
            if name != ownship:
                raise InputError(source, f"line {number}", f"the time step at {t:g} s starts with "
                                 f"{name!r}, not the ownship {ownship!r}")  # fmt: skip
            seen_now = set()
        if name in seen_now:
            raise InputError(source, f"line {number}", f"{name!r} twice at {t:g} s")
        seen_now.add(name)
        prev_t = t
        order.setdefault(name, len(order))
    data = np.array([r[2] for r in rows], dtype=float)
    aircraft = np.array([order[r[1]] for r in rows], dtype=np.int64)
    times = data[:, col["time"]]
    start = float(times[0])
    origin: tuple[float, float] | None = None
    if all(c in col for c in POSITIONS[0]):
        east, north, up = (data[:, col[c]] for c in POSITIONS[0])
    else:
        lat, lon, up = (data[:, col[c]] for c in POSITIONS[1])
        lat0, lon0 = float(lat[0]), float(lon[0])
        origin = (math.degrees(lat0), math.degrees(lon0))
        north, east = _flat_earth(lat, lon, lat0, lon0)
    if all(c in col for c in VELOCITIES[0]):
        ve, vn, vu = (data[:, col[c]] for c in VELOCITIES[0])
    else:
        trk, gs, vu = (data[:, col[c]] for c in VELOCITIES[1])
        vn, ve = gs * np.cos(trk), gs * np.sin(trk)
    return DaaStates(
        names=tuple(order),
        aircraft=aircraft,
        times_s=times - start,
        positions_ned=np.column_stack([north, east, -up]),
        velocities_ned=np.column_stack([vn, ve, -vu]),
        lines=np.array([r[0] for r in rows], dtype=np.int64),
        start_time_s=start,
        origin_lat_lon_deg=origin,
    )


def _flat_earth(
    lat: NDArray[np.float64], lon: NDArray[np.float64], lat0: float, lon0: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """North and east (m) of lat/lon (rad) about (lat0, lon0): WGS84 meridian and prime
    vertical radii at lat0 (a flat earth: good to a few metres over tens of km)."""
    w = 1.0 - WGS84_E2 * math.sin(lat0) ** 2
    m = WGS84_A_M * (1.0 - WGS84_E2) / w**1.5
    n = WGS84_A_M / math.sqrt(w)
    return m * (lat - lat0), n * math.cos(lat0) * (lon - lon0)


def intruder_class(speed_mps: float) -> str:
    """small-uas up to 45 m/s (the random model's small-UAS range), else general-aviation."""
    return "small-uas" if speed_mps <= 45.0 else "general-aviation"


def mission(
    positions_ned: NDArray[np.float64],
    airspeed_mps: float,
    tolerance_m: float = MISSION_TOLERANCE_M,
) -> tuple[Vec3, ...]:
    """Waypoints along a flown track: its Douglas-Peucker simplification (within tolerance_m,
    horizontally), waypoints closer than two turn radii to the previous one dropped; the last
    one is the track's end."""
    xy = positions_ned[:, :2]
    keep = _simplify(xy, tolerance_m)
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
    (heading and airspeed from its first velocity, the air taken as still) and flies a mission
    along its flown track (`mission`); each intruder flies its rows as a track. The duration
    is the file's span. The encounter is not validated here (`encounters.validate` is)."""
    source = str(path)
    states = read_daa(path)
    _, p_own, v_own = states.of(0)
    duration = float(states.times_s.max())
    if duration <= 0.0:
        raise InputError(source, "time", "the file spans no time: one time step only")
    vn, ve, _ = v_own[0]
    airspeed = math.hypot(vn, ve)
    lo, hi = default_aircraft().envelope.airspeed_mps
    mission_speed = min(max(airspeed, lo), hi)  # the turn radius the mission is spaced for
    ownship = OwnshipSpec(
        position_ned=_vec(p_own[0]),
        heading_rad=math.atan2(ve, vn),
        airspeed_mps=airspeed,
        waypoints_ned=mission(p_own, mission_speed),
    )
    intruders = []
    for k, name in enumerate(states.names[1:], start=1):
        t, p, v = states.of(k)
        if t[0] != 0.0:
            line = int(states.lines[states.aircraft == k][0])
            raise InputError(source, f"line {line}", f"{name!r} first appears at "
                             f"{t[0] + states.start_time_s:g} s, after the ownship's first "
                             "state: a track starts at the encounter's start")  # fmt: skip
        track = StateTable(
            tuple(float(x) for x in t), tuple(map(_vec, p)), tuple(map(_vec, v))
        )
        speed = float(np.hypot(v[:, 0], v[:, 1]).max())
        intruders.append(IntruderSpec.tabulated(name, intruder_class(speed), track))
    stem = Path(path).stem
    described = f"imported from the DAIDALUS state file {Path(path).name}"
    return (
        Encounter(
            id=encounter_id or stem,
            duration_s=duration,
            ownship=ownship,
            intruders=tuple(intruders),
            description=described,
            # a lat/lon file's NED origin is its ownship's first position, altitude 0 = sea level
            reference=(Reference(*states.origin_lat_lon_deg, 0.0)
                       if states.origin_lat_lon_deg is not None else None),  # fmt: skip
        ),
        states,
    )


def _vec(row: NDArray[np.float64]) -> Vec3:
    return (float(row[0]), float(row[1]), float(row[2]))
