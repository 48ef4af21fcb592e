"""Encounter files: TOML with units in the key names; load(dump(e)) == e exactly.

Angles are written in degrees (`heading_deg`, `turn_rate_deg_s`, `target_heading_deg`) when
some decimal degree value converts back to the same radians bit for bit, else in radians
(`heading_rad`, ...); either key is read. A short example:

    id = "head-on"
    duration_s = 120.0
    expect_nmac = true

    [ownship]
    position_ned_m = [0.0, 0.0, -200.0]
    heading_deg = 0.0
    airspeed_mps = 22.0
    waypoints_ned_m = [[2640.0, 0.0, -200.0]]

    [[intruders]]
    id = "intruder-1"
    class = "small-uas"
    position_ned_m = [2080.0, 10.0, -205.0]
    heading_deg = 180.0
    speed_mps = 30.0

    [[intruders.maneuvers]]
    start_s = 20.0
    turn_rate_deg_s = -3.0       # > 0 right, < 0 left
    target_heading_deg = 135.0

Optional: aircraft (the ownship's: a shipped name, "aerosonde" when absent, or an aircraft
folder's path, relative to the file), description, weight (1.0), expect_nmac, [environment]
wind_ned_mps and turbulence ("none", "light", "moderate", "severe"), [nmac] and [well_clear]
horizontal_m / vertical_m, [geometry] t_cpa_s / hmd_m / vmd_m / approach_angle_deg (also per
intruder), [reference] latitude_deg / longitude_deg (WGS84) and altitude_m (the ground's above
mean sea level, 0.0): where the NED origin is on the earth, which `wellclear export` maps
positions about (the flight itself does not use it; latitude within 89 deg of the equator), an
intruder's vertical_rate_mps (0.0) and maneuvers (vertical_speed_mps + target_altitude_m,
acceleration_mps2 + target_speed_mps).

A tabulated intruder gives a track instead of a start state and maneuvers: one row per time,
the columns named (with their units) in `columns`, exactly these; the first row is the start
state at t = 0, and the track covers the encounter (encounters/library/tabulated-weave.toml):

    [[intruders]]
    id = "intruder-1"
    class = "small-uas"

    [intruders.track]
    columns = ["t_s", "north_m", "east_m", "down_m", "v_north_mps", "v_east_mps", "v_down_mps"]
    rows = [
        [0.0, 2000.0, 0.0, -200.0, -30.0, 0.0, 0.0],
        [1.0, 1970.0, 0.0, -200.0, -30.0, 0.0, 0.0],
    ]
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import tomli_w

from aircraft.data import AircraftData, aircraft_folder, is_name
from encounters.errors import InputError
from encounters.types import (
    NMAC_VOLUME,
    WELL_CLEAR_VOLUME,
    Encounter,
    Environment,
    Geometry,
    IntruderSpec,
    Maneuver,
    OwnshipSpec,
    Reference,
    StateTable,
    Vec3,
    Volume,
)
from encounters.validation import MIN_TRACK_ROWS, TRACK_COLUMNS, validate
from reports.rundir.files import write_atomic

_MISSING: Any = object()


class _Table:
    """A TOML table being read: typed getters naming the dotted field on error."""

    def __init__(self, source: str, path: str, data: object, allowed: set[str]) -> None:
        self.source, self.path = source, path
        if not isinstance(data, dict):
            raise InputError(source, path or "<file>", f"expected a table, got {_kind(data)}")
        self.data: dict[str, object] = data
        for key in data:
            if key not in allowed:
                raise InputError(
                    source, self.field(key), f"unknown key (allowed: {', '.join(sorted(allowed))})"
                )

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, problem: str) -> InputError:
        return InputError(self.source, self.field(key), problem)

    def get(self, key: str, default: object) -> object:
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise self.fail(key, "missing key")
        return default

    def number(self, key: str, default: object = _MISSING) -> Any:
        value = self.get(key, default)
        if value is None or value is default:
            return value
        return self._num(key, value)

    def _num(self, field: str, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(field, f"expected a number, got {_kind(value)}")
        if not math.isfinite(value):
            raise self.fail(field, f"must be finite, got {value}")
        return float(value)

    def string(self, key: str, default: object = _MISSING) -> Any:
        value = self.get(key, default)
        if value is not default and not isinstance(value, str):
            raise self.fail(key, f"expected a string, got {_kind(value)}")
        return value

    def boolean(self, key: str, default: object = _MISSING) -> Any:
        value = self.get(key, default)
        if value is not default and not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {_kind(value)}")
        return value

    def vec3(self, key: str, default: object = _MISSING) -> Any:
        value = self.get(key, default)
        if value is default:
            return value
        return self._vec3(key, value)

    def _vec3(self, field: str, value: object) -> Vec3:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(field, f"expected an array of 3 numbers, got {_kind(value)}")
        n, e, d = (self._num(f"{field}[{i}]", v) for i, v in enumerate(value))
        return (n, e, d)

    def vec3_list(self, key: str) -> tuple[Vec3, ...]:
        value = self.get(key, _MISSING)
        if not isinstance(value, list):
            raise self.fail(key, f"expected an array of [north, east, down], got {_kind(value)}")
        return tuple(self._vec3(f"{key}[{i}]", v) for i, v in enumerate(value))

    def angle(self, stem: str, suffix: str = "", default: object = _MISSING) -> Any:
        """Radians from stem_deg{suffix} or stem_rad{suffix} (exactly one)."""
        deg_key, rad_key = f"{stem}_deg{suffix}", f"{stem}_rad{suffix}"
        if deg_key in self.data and rad_key in self.data:
            raise self.fail(rad_key, f"give {deg_key} or {rad_key}, not both")
        if rad_key in self.data:
            return self.number(rad_key)
        deg = self.number(deg_key, default)
        return deg if deg is default or deg is None else math.radians(deg)

    def table(self, key: str, allowed: set[str]) -> _Table | None:
        if key not in self.data:
            return None
        return _Table(self.source, self.field(key), self.data[key], allowed)

    def tables(self, key: str, allowed: set[str]) -> list[_Table]:
        value = self.get(key, [])
        if not isinstance(value, list):
            raise self.fail(key, f"expected an array of tables ([[{key}]]), got {_kind(value)}")
        return [
            _Table(self.source, f"{self.field(key)}[{i}]", v, allowed) for i, v in enumerate(value)
        ]


def _kind(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    return f"{type(value).__name__} {value!r}"


def _angles(*stems: str, suffix: str = "") -> set[str]:
    return {f"{s}_{u}{suffix}" for s in stems for u in ("deg", "rad")}


_TOP = {
    "id",
    "description",
    "duration_s",
    "weight",
    "expect_nmac",
    "ownship",
    "intruders",
    "environment",
    "nmac",
    "well_clear",
    "geometry",
    "reference",
    "aircraft",
}
_OWNSHIP = {"position_ned_m", "airspeed_mps", "waypoints_ned_m"} | _angles("heading")
_INTRUDER = {
    "id",
    "class",
    "position_ned_m",
    "speed_mps",
    "vertical_rate_mps",
    "maneuvers",
    "geometry",
    "track",
} | _angles("heading")
_START_STATE = {"position_ned_m", "speed_mps", "vertical_rate_mps"} | _angles("heading")
_TRACK = {"columns", "rows"}
_MANEUVER = (
    {"start_s", "vertical_speed_mps", "target_altitude_m", "acceleration_mps2", "target_speed_mps"}
    | _angles("target_heading")
    | _angles("turn_rate", suffix="_s")
)
_VOLUME = {"horizontal_m", "vertical_m"}
_GEOMETRY = {"t_cpa_s", "hmd_m", "vmd_m", "approach_angle_deg"}
_ENVIRONMENT = {"wind_ned_mps", "turbulence"}
_REFERENCE = {"latitude_deg", "longitude_deg", "altitude_m"}


def encounter_from_dict(
    data: object,
    source: str = "<encounter>",
    base: Path | None = None,
    aircraft: AircraftData | None = None,
) -> Encounter:
    """Build and validate an Encounter from parsed TOML (raises InputError). An `aircraft`
    folder path is relative to `base` (the file's folder; default the working directory);
    `aircraft` validates it for that aircraft (None: the one it names)."""
    top = _Table(source, "", data, _TOP)
    named = top.string("aircraft", None)
    if named is not None and not is_name(named):
        named = str(aircraft_folder(named, base))
    ident = top.string("id")
    duration = top.number("duration_s")
    weight = top.number("weight", 1.0)
    description = top.string("description", "")
    expect_nmac = top.boolean("expect_nmac", None)
    own_t = top.table("ownship", _OWNSHIP)
    if own_t is None:
        raise top.fail("ownship", "missing key")
    ownship = OwnshipSpec(
        position_ned=own_t.vec3("position_ned_m"),
        heading_rad=own_t.angle("heading"),
        airspeed_mps=own_t.number("airspeed_mps"),
        waypoints_ned=own_t.vec3_list("waypoints_ned_m"),
    )
    if "intruders" not in top.data:
        raise top.fail("intruders", "missing key (an encounter needs [[intruders]])")
    intruders = tuple(_intruder(t) for t in top.tables("intruders", _INTRUDER))
    env_t = top.table("environment", _ENVIRONMENT)
    environment = Environment()
    if env_t is not None:
        turb = env_t.string("turbulence", "none")
        environment = Environment(
            wind_ned=env_t.vec3("wind_ned_mps", (0.0, 0.0, 0.0)),
            turbulence=None if turb == "none" else turb,
        )
    encounter = Encounter(
        id=ident,
        duration_s=duration,
        ownship=ownship,
        intruders=intruders,
        environment=environment,
        nmac=_volume(top.table("nmac", _VOLUME), NMAC_VOLUME),
        well_clear=_volume(top.table("well_clear", _VOLUME), WELL_CLEAR_VOLUME),
        geometry=_geometry(top.table("geometry", _GEOMETRY)),
        weight=weight,
        description=description,
        expect_nmac=expect_nmac,
        reference=_reference(top.table("reference", _REFERENCE)),
        aircraft=named,
    )
    validate(encounter, source, aircraft)
    return encounter


def _intruder(t: _Table) -> IntruderSpec:
    track_t = t.table("track", _TRACK)
    if track_t is not None:
        for key in sorted(_START_STATE & t.data.keys()):
            raise t.fail(key, "not with a track (its first row is the start state)")
        spec = IntruderSpec.tabulated(
            t.string("id"),
            t.string("class"),
            _track(track_t),
            _geometry(t.table("geometry", _GEOMETRY)),
        )
        maneuvers = tuple(_maneuver(m) for m in t.tables("maneuvers", _MANEUVER))
        return replace(spec, maneuvers=maneuvers) if maneuvers else spec  # validation refuses
    return IntruderSpec(
        id=t.string("id"),
        intruder_class=t.string("class"),
        position_ned=t.vec3("position_ned_m"),
        heading_rad=t.angle("heading"),
        speed_mps=t.number("speed_mps"),
        vertical_rate_mps=t.number("vertical_rate_mps", 0.0),
        maneuvers=tuple(_maneuver(m) for m in t.tables("maneuvers", _MANEUVER)),
        geometry=_geometry(t.table("geometry", _GEOMETRY)),
    )


def _track(t: _Table) -> StateTable:
    columns = t.get("columns", _MISSING)
    if columns != list(TRACK_COLUMNS):
        want = ", ".join(f'"{c}"' for c in TRACK_COLUMNS)
        raise t.fail("columns", f"expected [{want}] (in this order), got {_kind(columns)}")
    rows = t.get("rows", _MISSING)
    if not isinstance(rows, list):
        raise t.fail("rows", f"expected an array of rows [t_s, north_m, ...], got {_kind(rows)}")
    if len(rows) < MIN_TRACK_ROWS:
        raise t.fail("rows", f"a track needs at least {MIN_TRACK_ROWS} rows, got {len(rows)}")
    width = len(TRACK_COLUMNS)
    parsed: list[tuple[float, ...]] = []
    for k, row in enumerate(rows):
        field = f"rows[{k}]"
        if not isinstance(row, list) or len(row) != width:
            raise t.fail(field, f"expected {width} numbers (the columns), got {_kind(row)}")
        parsed.append(tuple(t._num(f"{field}[{j}]", x) for j, x in enumerate(row)))
    return StateTable(
        tuple(r[0] for r in parsed),
        tuple((r[1], r[2], r[3]) for r in parsed),
        tuple((r[4], r[5], r[6]) for r in parsed),
    )


def _maneuver(t: _Table) -> Maneuver:
    return Maneuver(
        start_s=t.number("start_s"),
        turn_rate_rad_s=t.angle("turn_rate", "_s", None),
        target_heading_rad=t.angle("target_heading", "", None),
        vertical_speed_mps=t.number("vertical_speed_mps", None),
        target_altitude_m=t.number("target_altitude_m", None),
        acceleration_mps2=t.number("acceleration_mps2", None),
        target_speed_mps=t.number("target_speed_mps", None),
    )


def _volume(t: _Table | None, default: Volume) -> Volume:
    if t is None:
        return default
    return Volume(t.number("horizontal_m"), t.number("vertical_m"))


def _reference(t: _Table | None) -> Reference | None:
    if t is None:
        return None
    return Reference(
        t.number("latitude_deg"), t.number("longitude_deg"), t.number("altitude_m", 0.0)
    )


def _geometry(t: _Table | None) -> Geometry | None:
    if t is None:
        return None
    return Geometry(
        t.number("t_cpa_s"), t.number("hmd_m"), t.number("vmd_m"), t.number("approach_angle_deg")
    )


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A TOML file's table; an unreadable or malformed file is an InputError naming it."""
    source = str(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise InputError(source, "<file>", f"cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, "<toml>", str(exc)) from None
    except UnicodeDecodeError as exc:
        raise InputError(source, "<toml>", f"not UTF-8 text: {exc.reason}") from None


def load(path: str | os.PathLike[str], aircraft: AircraftData | None = None) -> Encounter:
    """Read and validate an encounter file (InputError naming file and field if bad), for
    `aircraft` when given (the one the caller flies it with), else for the one it names."""
    source = str(path)
    data = read_toml(path)
    return encounter_from_dict(data, source, Path(path).resolve().parent, aircraft)


# --- writing -------------------------------------------------------------------------------


def degrees_exact(angle_rad: float) -> float | None:
    """A short decimal degree value d with math.radians(d) == angle_rad, or None."""
    deg = math.degrees(angle_rad)
    for digits in range(0, 16):
        d = round(deg, digits)
        if math.radians(d) == angle_rad:
            return d + 0.0  # no negative zero
    d = deg
    for _ in range(8):  # neighbours above and below
        d = math.nextafter(d, math.inf)
    for _ in range(17):
        if math.radians(d) == angle_rad:
            return d
        d = math.nextafter(d, -math.inf)
    return None


def _put_angle(out: dict[str, Any], stem: str, angle_rad: float, suffix: str = "") -> None:
    deg = degrees_exact(angle_rad)
    if deg is None:
        out[f"{stem}_rad{suffix}"] = angle_rad
    else:
        out[f"{stem}_deg{suffix}"] = deg


def _volume_dict(v: Volume) -> dict[str, Any]:
    return {"horizontal_m": float(v.horizontal_m), "vertical_m": float(v.vertical_m)}


def _geometry_dict(g: Geometry) -> dict[str, Any]:
    return {
        "t_cpa_s": float(g.t_cpa_s),
        "hmd_m": float(g.hmd_m),
        "vmd_m": float(g.vmd_m),
        "approach_angle_deg": float(g.approach_angle_deg),
    }


def encounter_to_dict(encounter: Encounter) -> dict[str, Any]:
    """The TOML structure of an encounter (plain dicts, lists, floats, strings)."""
    e = encounter
    out: dict[str, Any] = {"id": e.id}
    if e.aircraft is not None:
        out["aircraft"] = e.aircraft
    if e.description:
        out["description"] = e.description
    out["duration_s"] = float(e.duration_s)
    if e.weight != 1.0:
        out["weight"] = float(e.weight)
    if e.expect_nmac is not None:
        out["expect_nmac"] = e.expect_nmac
    own: dict[str, Any] = {"position_ned_m": [float(x) for x in e.ownship.position_ned]}
    _put_angle(own, "heading", e.ownship.heading_rad)
    own["airspeed_mps"] = float(e.ownship.airspeed_mps)
    own["waypoints_ned_m"] = [[float(x) for x in wp] for wp in e.ownship.waypoints_ned]
    out["ownship"] = own
    if e.environment != Environment():
        out["environment"] = {
            "wind_ned_mps": [float(x) for x in e.environment.wind_ned],
            "turbulence": e.environment.turbulence or "none",
        }
    if e.nmac != NMAC_VOLUME:
        out["nmac"] = _volume_dict(e.nmac)
    if e.well_clear != WELL_CLEAR_VOLUME:
        out["well_clear"] = _volume_dict(e.well_clear)
    if e.geometry is not None:
        out["geometry"] = _geometry_dict(e.geometry)
    if e.reference is not None:
        out["reference"] = {
            "latitude_deg": float(e.reference.latitude_deg),
            "longitude_deg": float(e.reference.longitude_deg),
            "altitude_m": float(e.reference.altitude_m),
        }
    out["intruders"] = [_intruder_dict(i) for i in e.intruders]
    return out


def _intruder_dict(i: IntruderSpec) -> dict[str, Any]:
    out: dict[str, Any] = {"id": i.id, "class": i.intruder_class}
    if i.track is not None:  # the track's first row is the start state
        if i.geometry is not None:
            out["geometry"] = _geometry_dict(i.geometry)
        if i.maneuvers:
            out["maneuvers"] = [_maneuver_dict(m) for m in i.maneuvers]
        out["track"] = _track_dict(i.track)
        return out
    out["position_ned_m"] = [float(x) for x in i.position_ned]
    _put_angle(out, "heading", i.heading_rad)
    out["speed_mps"] = float(i.speed_mps)
    out["vertical_rate_mps"] = float(i.vertical_rate_mps)
    if i.geometry is not None:
        out["geometry"] = _geometry_dict(i.geometry)
    if i.maneuvers:
        out["maneuvers"] = [_maneuver_dict(m) for m in i.maneuvers]
    return out


def _track_dict(track: StateTable) -> dict[str, Any]:
    rows = zip(track.times_s, track.positions_ned, track.velocities_ned, strict=True)
    return {
        "columns": list(TRACK_COLUMNS),
        "rows": [[float(t), *map(float, p), *map(float, v)] for t, p, v in rows],
    }


def _maneuver_dict(m: Maneuver) -> dict[str, Any]:
    out: dict[str, Any] = {"start_s": float(m.start_s)}
    if m.turn_rate_rad_s is not None and m.target_heading_rad is not None:
        _put_angle(out, "turn_rate", m.turn_rate_rad_s, "_s")
        _put_angle(out, "target_heading", m.target_heading_rad)
    for key in ("vertical_speed_mps", "target_altitude_m", "acceleration_mps2", "target_speed_mps"):
        value = getattr(m, key)
        if value is not None:
            out[key] = float(value)
    return out


def dumps(encounter: Encounter, header: str | None = None) -> str:
    """The file text: a comment header, then the TOML."""
    if header is None:
        first = encounter.description.strip().splitlines()[0] if encounter.description else ""
        header = f"wellclear encounter {encounter.id}" + (f": {first}" if first else "")
        header += "\nNED metres (down = -altitude), headings clockwise from north, turn > 0 right."
    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return (
        comment + "\n" + _NUMBER_ARRAY.sub(_one_line, tomli_w.dumps(encounter_to_dict(encounter)))
    )


# tomli_w writes every array one item a line; put arrays of plain numbers on one line.
_NUMBER_ARRAY = re.compile(r"\[\n((?:[ ]*[-+0-9.eE]+,\n)+)[ ]*\]")


def _one_line(match: re.Match[str]) -> str:
    items = [item.strip().rstrip(",") for item in match.group(1).splitlines()]
    return "[" + ", ".join(items) + "]"


def dump(encounter: Encounter, path: str | os.PathLike[str], header: str | None = None) -> Path:
    """Validate, then write atomically (`write_text`)."""
    target = Path(path)
    validate(encounter, str(target))
    text = dumps(encounter, header)
    target.parent.mkdir(parents=True, exist_ok=True)
    return write_text(target, text)


def write_text(path: Path, text: str) -> Path:
    """Write text to path atomically: the run directory's one writer (fsync of the file and
    of its folder), which imports nothing of the project but its errors."""
    return write_atomic(path, text)
