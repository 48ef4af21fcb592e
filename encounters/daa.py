"""DAIDALUS state files (.daa) in: read one, and turn it into an encounter.

The format, as DAIDALUS's StateReader and SeparatedInput read it (../shared/data/daidalus/
format/): '#' starts a comment (a `## Wind (TO direction): (...)` comment carries the wind);
`key = value` lines before the header are parameters; the header names the columns (commas,
blanks or tabs between them), each slot found by the first of its headings the header holds
(`SLOTS`): the aircraft's name, a position (`sx sy sz`, local Euclidean: x east, y north, z
up; or `lat lon alt` when any of lat, lon, long, latitude is there), a velocity (`vx vy vz`:
east, north, up; or `trk gs vs` when trk or track is: track clockwise from north, ground
speed, vertical speed) and the time (`time`, or `clock`: H:M:S); every other column is read
past. An optional units line follows the header (brackets or none: SeparatedInput's test,
`_is_units_line`); then one row per aircraft and time, rows grouped by time, the ownship first
in every group. Without a units line the DAIDALUS defaults hold: nmi (sx, sy), ft (sz, alt),
knot (vx, vy, gs), fpm (vz, vs), deg (lat, lon, trk), s (time).

Stricter than DAIDALUS where it would read a wrong number without a word: a malformed value
(DAIDALUS reads 0), an unknown unit or a number column given none (DAIDALUS falls back on its
default or internal unit), a unit of another kind, a row short of a state column, an intruder
that appears late, time going back: each refused in one line naming the line (and the
column).

`read_daa` returns the states in SI NED; `encounter_from_daa` builds the encounter: the
ownship's first state, a mission along its flown track, each intruder a tabulated track
(`encounters.types.StateTable`, times shifted to start at 0), flown on along the last
velocities where the file ends too soon (`_extended`); a lat/lon file's encounter keeps the
point it is mapped about as its `reference` (so an export maps it back). numpy only.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from encounters.errors import InputError
from encounters.geodesy import north_east_m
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

# Unit name -> factor to SI (m, m/s, rad, s): the names DAIDALUS's unit strings use
# (its user guide's table), and a few common spellings.
LENGTH = {"m": 1.0, "ft": 0.3048, "nmi": 1852.0, "nm": 1852.0, "km": 1000.0, "mi": 1609.344}
SPEED = {
    "m/s": 1.0,
    "mps": 1.0,
    "knot": 1852.0 / 3600.0,
    "knots": 1852.0 / 3600.0,
    "kts": 1852.0 / 3600.0,
    "kn": 1852.0 / 3600.0,
    "fpm": 0.3048 / 60.0,
    "ft/min": 0.3048 / 60.0,
    "ft/s": 0.3048,
    "fps": 0.3048,
    "kph": 1000.0 / 3600.0,
    "km/h": 1000.0 / 3600.0,
    "mph": 1609.344 / 3600.0,
}
ANGLE = {"deg": math.pi / 180.0, "rad": 1.0}
TIME = {"s": 1.0, "sec": 1.0, "ms": 0.001, "min": 60.0, "h": 3600.0, "hr": 3600.0}
# What a units line may give a column without units (the name, and the extra columns): "-"
# is DAIDALUS's short form of unitless, "[]" an empty one.
NONE = ("none", "unitless", "unspecified", "-", "")
UNIT_NAMES = {*LENGTH, *SPEED, *ANGLE, *TIME, *NONE, "deg/s", "rad/s", "m/s^2", "g"}

# StateReader's columns: each slot is the first of its headings the header holds, in this
# order (findHeading; x, y, z our own additions, last); lat/lon (any of lat, lon, long,
# latitude in the header) makes the positions geodetic, trk or track the velocities polar.
SLOTS = (
    ("name", ("name", "aircraft", "id")),
    ("x", ("sx", "lat", "latitude", "x")),
    ("y", ("sy", "lon", "long", "longitude", "y")),
    ("z", ("sz", "alt", "altitude", "z")),
    ("v1", ("trk", "vx", "track")),
    ("v2", ("gs", "vy", "groundspeed", "groundspd")),
    ("v3", ("vs", "vz", "verticalspeed", "hdot")),
    ("time", ("clock", "time", "tm", "st")),
)
GEODETIC = ("lat", "lon", "long", "latitude")
POLAR = ("trk", "track")
# canonical column -> (its unit table, DAIDALUS's default unit)
KINDS: dict[str, tuple[dict[str, float], str]] = {
    "sx": (LENGTH, "nmi"),
    "sy": (LENGTH, "nmi"),
    "sz": (LENGTH, "ft"),
    "alt": (LENGTH, "ft"),
    "lat": (ANGLE, "deg"),
    "lon": (ANGLE, "deg"),
    "trk": (ANGLE, "deg"),
    "vx": (SPEED, "knot"),
    "vy": (SPEED, "knot"),
    "vz": (SPEED, "fpm"),
    "gs": (SPEED, "knot"),
    "vs": (SPEED, "fpm"),
    "time": (TIME, "s"),
    "clock": (TIME, "s"),
}
POSITIONS = (("sx", "sy", "sz"), ("lat", "lon", "alt"))
VELOCITIES = (("vx", "vy", "vz"), ("trk", "gs", "vs"))
REQUIRED = ("name", "time")  # and one position and one velocity group
_SPLIT = re.compile(r"[,\s]+")
# A comment that carries the wind, as DAIDALUS's tools write it: the direction it blows TO
# (or comes FROM), its speed and its vertical speed, each with its unit.
_WIND = re.compile(
    r"^#+\s*wind\s*\(\s*(to|from)(?:\s+direction)?\s*\)\s*:\s*\(\s*(\S+)\s*\[([^\]]*)\]\s*,"
    r"\s*(\S+)\s*\[([^\]]*)\]\s*,\s*(\S+)\s*\[([^\]]*)\]\s*\)\s*$",
    re.IGNORECASE,
)
_IS_WIND = re.compile(r"^#+\s*wind\b", re.IGNORECASE)
MISSION_TOLERANCE_M = 25.0  # the mission's waypoints stay this close to the flown track
AFTER_CPA_S = 10.0  # an encounter extended past the file runs on this long after the last CPA


@dataclass(frozen=True)
class DaaStates:
    """A .daa file's states: names[k] flies rows where aircraft == k; times_s from the file's
    first time; NED metres and m/s; lines: each row's line number in the file. names[0] is the
    ownship. origin_lat_lon_deg: the point lat/lon files are mapped about (None for Euclidean
    files). wind_ned: the wind a `## Wind` comment gives (NED m/s, the air's velocity), None
    without one. extra_columns: the columns read past (heading, airspeed, alerter, ...)."""

    names: tuple[str, ...]
    aircraft: NDArray[np.int64]
    times_s: NDArray[np.float64]
    positions_ned: NDArray[np.float64]
    velocities_ned: NDArray[np.float64]
    lines: NDArray[np.int64]
    start_time_s: float
    origin_lat_lon_deg: tuple[float, float] | None
    wind_ned: Vec3 | None = None
    extra_columns: tuple[str, ...] = ()

    def of(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Times, positions and velocities of aircraft k."""
        sel = self.aircraft == k
        return self.times_s[sel], self.positions_ned[sel], self.velocities_ned[sel]


def _tokens(line: str) -> list[str]:
    return [t for t in _SPLIT.split(line.strip()) if t]


def _columns(source: str, number: int, line: str) -> list[str]:
    """The canonical name of each column as StateReader reads it (`SLOTS`: name, sx sy sz or
    lat lon alt, vx vy vz or trk gs vs, time or clock); a column it reads as no state (heading,
    airspeed, alerter, the uncertainties s_EW_std ...) keeps its own name, prefixed "+"."""
    tokens = _tokens(line)
    lower = [t.lower() for t in tokens]
    geodetic = any(h in lower for h in GEODETIC)
    polar = any(h in lower for h in POLAR)
    canonical = {
        "name": "name",
        "time": "time",
        "x": "lat" if geodetic else "sx",
        "y": "lon" if geodetic else "sy",
        "z": "alt" if geodetic else "sz",
        "v1": "trk" if polar else "vx",
        "v2": "gs" if polar else "vy",
        "v3": "vs" if polar else "vz",
    }
    names = ["+" + t for t in tokens]
    missing = []
    for slot, headings in SLOTS:
        index = next((lower.index(h) for h in headings if h in lower), None)
        if index is None:
            missing.append(slot)
        elif slot == "time" and lower[index] == "clock":
            names[index] = "clock"
        else:
            names[index] = canonical[slot]
    if "name" in missing:
        raise InputError(
            source, f"line {number}", "the header needs a NAME column (name, aircraft or id)"
        )
    for group, slots in (
        ((("sx", "sy", "sz"), ("lat", "lon", "alt")), ("x", "y", "z")),
        ((("vx", "vy", "vz"), ("trk", "gs", "vs")), ("v1", "v2", "v3")),
    ):
        if any(slot in missing for slot in slots):
            want = " or ".join(" ".join(g) for g in group)
            raise InputError(source, f"line {number}", f"the header needs the columns {want}")
    if "time" in missing:
        raise InputError(source, f"line {number}", "the header needs a time column")
    return names


def _is_units_line(line: str) -> bool:
    """StateReader's test (SeparatedInput.process_units): the line after the header gives units
    when at most half its fields are not units and not all of them are "none"; one opening
    with a bracket is meant as one whatever it holds."""
    if line.startswith("["):
        return True
    tokens = [t.strip("[]").lower() for t in _tokens(line)]
    unknown = sum(t not in UNIT_NAMES for t in tokens)
    empty = sum(t in NONE for t in tokens)
    return unknown <= len(tokens) // 2 and unknown + empty < len(tokens)


def _units(source: str, number: int, line: str, names: list[str]) -> list[float]:
    tokens = [t.strip("[]").lower() for t in _tokens(line)]
    if len(tokens) != len(names):
        raise InputError(source, f"line {number}", f"{len(tokens)} units for {len(names)} columns")
    factors = []
    for name, unit in zip(names, tokens, strict=True):
        if name not in KINDS:  # the name column, or an extra column: not read as a number
            factors.append(1.0)
            continue
        table, default = KINDS[name]
        if unit == "unspecified" or (name == "clock" and unit in NONE):  # the default unit
            unit = default
        elif unit in NONE:  # DAIDALUS would read internal units (SI): say which instead
            raise InputError(
                source,
                f"line {number}",
                f"column {name}: [{unit}] is no unit for a number; give one, e.g. [{default}]",
            )
        if unit not in table:
            raise InputError(source, f"line {number}", f"unknown unit [{unit}] for {name}")
        factors.append(table[unit])
    return factors


def _default_units(names: list[str]) -> list[float]:
    return [KINDS[n][0][KINDS[n][1]] if n in KINDS else 1.0 for n in names]


def _wind(source: str, number: int, line: str) -> Vec3:
    """The wind of a `## Wind (TO direction): (DIR [deg], SPEED [kn], VS [fpm])` comment, NED
    m/s (where the air goes); FROM: the direction it comes from."""
    match = _WIND.match(line)
    if match is None:
        raise InputError(
            source,
            f"line {number}",
            "a wind comment, but not `## Wind (TO direction): (DIR [deg], SPEED [kn], VS [fpm])`",
        )
    sense, *pairs = match.groups()
    values = []
    for (text, unit), (table, what) in zip(
        zip(pairs[::2], pairs[1::2], strict=True),
        ((ANGLE, "direction"), (SPEED, "speed"), (SPEED, "vertical speed")),
        strict=True,
    ):
        unit = unit.strip().lower()
        if unit not in table:
            raise InputError(
                source, f"line {number}", f"unknown unit [{unit}] for the wind's {what}"
            )
        if not _is_number(text) or not math.isfinite(float(text)):
            raise InputError(
                source, f"line {number}", f"the wind's {what} {text!r} is not a finite number"
            )
        values.append(float(text) * table[unit])
    direction, speed, up = values
    if sense.lower() == "from":
        direction += math.pi
    return (speed * math.cos(direction), speed * math.sin(direction), -up)


def _clock(text: str) -> float:
    """A clock column's time: seconds, or H:M:S (ValueError otherwise)."""
    parts = text.split(":")
    if len(parts) == 1:
        return float(text)
    if len(parts) > 3:
        raise ValueError(text)
    seconds = 0.0
    for part in parts:
        seconds = seconds * 60.0 + float(part)
    return seconds


def read_daa(path: str | os.PathLike[str]) -> DaaStates:
    """The states of a .daa file; InputError naming the line (and the column) for a file
    that is not one."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "file", f"unreadable: {exc}") from None
    names: list[str] | None = None
    factors: list[float] = []
    rows: list[tuple[int, str, list[float]]] = []
    header_line = 0
    wind: Vec3 | None = None
    wind_line = 0
    used: list[int] = []  # the columns read as numbers (not the name, not the extras)
    name_at = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if _IS_WIND.match(line):
            given = _wind(source, number, line)
            if wind is not None and given != wind:
                raise InputError(
                    source,
                    f"line {number}",
                    f"the wind changes (line {wind_line} "
                    "gave another): an encounter has one steady wind",
                )
            wind, wind_line = given, number
            continue
        line = line.split("#", 1)[0].strip()  # a comment ends the line (SeparatedInput)
        if not line:
            continue
        if names is None:
            if "=" in line:  # a parameter line before the header (DAIDALUS configuration)
                continue
            names = _columns(source, number, line)
            header_line = number
            factors = _default_units(names)
            used = [i for i, n in enumerate(names) if n in KINDS]
            name_at = names.index("name")
            continue
        if line.startswith("[") or (not rows and _is_units_line(line)):
            if rows or number != _next_line(text, header_line):
                raise InputError(source, f"line {number}", "a units line must follow the header")
            factors = _units(source, number, line, names)
            continue
        tokens = _tokens(line)
        if len(tokens) > len(names) or len(tokens) <= max(*used, name_at):
            lacking = [names[i] for i in sorted([*used, name_at]) if i >= len(tokens)]
            missing = f" (no column {lacking[0]})" if lacking else ""
            raise InputError(
                source,
                f"line {number}",
                f"{len(tokens)} fields, the header names {len(names)}{missing}",
            )
        name = tokens[name_at]
        values = [0.0] * len(names)
        for i in used:
            token = tokens[i]
            try:
                value = _clock(token) if names[i] == "clock" else float(token)
            except ValueError:
                raise InputError(
                    source, f"line {number}", f"column {names[i]}: {token!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise InputError(
                    source, f"line {number}", f"column {names[i]}: a value is not finite ({token})"
                )
            values[i] = value * factors[i]
        rows.append((number, name, values))
    end = f"line {len(text.splitlines())}"
    if names is None:
        raise InputError(
            source, end, "the file ends without a header line (NAME, position, velocity, time)"
        )
    if not rows:
        raise InputError(source, end, "the file ends without a state: it has no ownship")
    states = _states(source, ["time" if n == "clock" else n for n in names], rows)
    extras = tuple(n[1:] for n in names if n.startswith("+"))
    return dataclasses.replace(states, wind_ned=wind, extra_columns=extras)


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
            raise InputError(
                source, f"line {number}", f"time {t:g} s is before the previous row's {prev_t:g} s"
            )
        if t > prev_t:
            if name != ownship:
                raise InputError(
                    source,
                    f"line {number}",
                    f"the time step at {t:g} s starts with {name!r}, not the ownship {ownship!r}",
                )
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
        north, east = north_east_m(lat, lon, lat0, lon0)  # about the first ownship position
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
