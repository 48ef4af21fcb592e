"""DAIDALUS state files (.daa): the units and columns tables, the header and the units line.

As DAIDALUS's StateReader and SeparatedInput read them (../shared/data/daidalus/format/): the
header names the columns (commas, blanks or tabs between them), each slot found by the first of
its headings the header holds (`SLOTS`): the aircraft's name, a position (`sx sy sz`, local
Euclidean: x east, y north, z up; or `lat lon alt` when any of lat, lon, long, latitude is
there), a velocity (`vx vy vz`: east, north, up; or `trk gs vs` when trk or track is: track
clockwise from north, ground speed, vertical speed) and the time (`time`, or `clock`: H:M:S);
every other column is read past. An optional units line follows the header (brackets or none:
SeparatedInput's test, `is_units_line`). Without a units line the DAIDALUS defaults hold: nmi
(sx, sy), ft (sz, alt), knot (vx, vy, gs), fpm (vz, vs), deg (lat, lon, trk), s (time). An
unknown unit, a number column given none, a unit of another kind: each refused in one line
naming the line and the column. `encounters.daa_read` reads the rows.
"""

from __future__ import annotations

import math
import re

from encounters.errors import InputError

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


def fields(line: str) -> list[str]:
    return [t for t in _SPLIT.split(line.strip()) if t]


def header_columns(source: str, number: int, line: str) -> list[str]:
    """The canonical name of each column as StateReader reads it (`SLOTS`: name, sx sy sz or
    lat lon alt, vx vy vz or trk gs vs, time or clock); a column it reads as no state (heading,
    airspeed, alerter, the uncertainties s_EW_std ...) keeps its own name, prefixed "+"."""
    tokens = fields(line)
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


def is_units_line(line: str) -> bool:
    """StateReader's test (SeparatedInput.process_units): the line after the header gives units
    when at most half its fields are not units and not all of them are "none"; one opening
    with a bracket is meant as one whatever it holds."""
    if line.startswith("["):
        return True
    tokens = [t.strip("[]").lower() for t in fields(line)]
    unknown = sum(t not in UNIT_NAMES for t in tokens)
    empty = sum(t in NONE for t in tokens)
    return unknown <= len(tokens) // 2 and unknown + empty < len(tokens)


def unit_factors(source: str, number: int, line: str, names: list[str]) -> list[float]:
    tokens = [t.strip("[]").lower() for t in fields(line)]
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


def default_unit_factors(names: list[str]) -> list[float]:
    return [KINDS[n][0][KINDS[n][1]] if n in KINDS else 1.0 for n in names]
