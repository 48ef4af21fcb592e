"""DAIDALUS state files (.daa): read one into its states (`read_daa`, `DaaStates`).

'#' starts a comment (a `## Wind (TO direction): (...)` comment carries the wind); `key = value`
lines before the header are parameters; the header and the optional units line
(`encounters.daa_columns`) come next; then one row per aircraft and time, rows grouped by time,
the ownship first in every group.

Stricter than DAIDALUS where it would read a wrong number without a word: a malformed value
(DAIDALUS reads 0), a row short of a state column, an intruder that appears late, time going
back (and the units line's refusals, `encounters.daa_columns`): each refused in one line naming
the line (and the column). The states are SI NED; numpy only.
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

from encounters.daa_columns import (
    ANGLE,
    KINDS,
    POSITIONS,
    SPEED,
    VELOCITIES,
    default_unit_factors,
    fields,
    header_columns,
    is_units_line,
    unit_factors,
)
from encounters.errors import InputError
from encounters.geodesy import north_east_m
from encounters.types import Vec3

# A comment that carries the wind, as DAIDALUS's tools write it: the direction it blows TO
# (or comes FROM), its speed and its vertical speed, each with its unit.
_WIND = re.compile(
    r"^#+\s*wind\s*\(\s*(to|from)(?:\s+direction)?\s*\)\s*:\s*\(\s*(\S+)\s*\[([^\]]*)\]\s*,"
    r"\s*(\S+)\s*\[([^\]]*)\]\s*,\s*(\S+)\s*\[([^\]]*)\]\s*\)\s*$",
    re.IGNORECASE,
)
_IS_WIND = re.compile(r"^#+\s*wind\b", re.IGNORECASE)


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
            names = header_columns(source, number, line)
            header_line = number
            factors = default_unit_factors(names)
            used = [i for i, n in enumerate(names) if n in KINDS]
            name_at = names.index("name")
            continue
        if line.startswith("[") or (not rows and is_units_line(line)):
            if rows or number != _next_line(text, header_line):
                raise InputError(source, f"line {number}", "a units line must follow the header")
            factors = unit_factors(source, number, line, names)
            continue
        tokens = fields(line)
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
