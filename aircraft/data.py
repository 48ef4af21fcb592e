"""An aircraft as data: the folder that holds its JSBSim model, its autopilot and aircraft.toml.

    aircraft/<name>/<name>.xml                  the JSBSim model
    aircraft/<name>/Systems/<name>_autopilot.xml  its autopilot (JSBSim reads the model's own
                                                Systems/ folder first)
    aircraft/<name>/aircraft.toml               what the harness needs that JSBSim does not hold

`load_aircraft("aerosonde")` finds a shipped folder by name; a path (anything with a "/", or
"." and ".." first) names any folder, relative to `base` (default: the working directory).
Every key of aircraft.toml is checked; a bad one raises `AircraftFileError(file, key, problem)`
("file: key: problem", the project's one line). aircraft/README.md describes the keys.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aircraft import AIRCRAFT_DIR

DEFAULT_AIRCRAFT = "aerosonde"
DATA_FILE = "aircraft.toml"
SYSTEMS = "Systems"

_TOP = ("name", "reference", "envelope", "limits", "flight")
_ENVELOPE = (
    "airspeed_mps",
    "cruise_airspeed_mps",
    "min_altitude_m",
    "stall_airspeed_mps",
    "stall_alpha_rad",
)
_LIMITS = ("bank_rad", "climb_rate_mps", "descent_rate_mps", "pitch_rad")
# The autopilot property each [limits] key is written into when the ownship starts.
LIMIT_PROPERTIES = {
    "bank_rad": "ap/bank-limit-rad",
    "climb_rate_mps": "ap/climb-rate-limit-mps",
    "descent_rate_mps": "ap/descent-rate-limit-mps",
    "pitch_rad": "ap/pitch-limit-rad",
}
_HALF_PI = 0.5 * math.pi

_FLIGHT = ("rate_hz", "integrators", "measured")
# [flight.integrators]: JSBSim's simulation/integrator/<key with "/"> (FGPropagate's
# eIntegrateType: 1 rectangular Euler, 2 trapezoidal, 3-5 Adams-Bashforth 2-4, 6 Buss 1,
# 7 Buss 2, 8 local linearization, 9 Adams-Bashforth 5; 0 freezes the state).
INTEGRATOR_KEYS = (
    "rate_rotational",
    "rate_translational",
    "position_rotational",
    "position_translational",
)
INTEGRATOR_NAMES = {
    1: "Euler",
    2: "trapezoidal",
    3: "AB2",
    4: "AB3",
    5: "AB4",
    6: "Buss1",
    7: "Buss2",
    8: "local-linearization",
    9: "AB5",
}
_QUATERNION_ONLY = (6, 7, 8)  # JSBSim integrates only the attitude quaternion with these
_MEASURED = (
    "date",
    "commit",
    "reference",
    "encounters",
    "position_at_cpa_m",
    "position_m",
    "min_separation_m",
    "verdicts_differing",
    "equipped_position_at_cpa_m",
    "equipped_position_m",
    "equipped_min_separation_m",
)
# The flight rate's bounds: the Ownship steps at most 0.05 s (20 Hz), at least 0.1 ms.
MIN_RATE_HZ, MAX_RATE_HZ = 20.0, 10000.0


class AircraftFileError(ValueError):
    """An aircraft folder or its aircraft.toml is not what the harness can fly: ``source`` is
    the file (or the name as given), ``field`` the key. The message is "source: field: problem",
    the line the command line prints (exit 2)."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}")


@dataclass(frozen=True)
class Envelope:
    """What the harness accepts and where the ownship counts as stalled (m/s, m, rad)."""

    airspeed_mps: tuple[float, float]
    cruise_airspeed_mps: float
    min_altitude_m: float
    stall_airspeed_mps: float
    stall_alpha_rad: float


@dataclass(frozen=True)
class Limits:
    """The autopilot's limits (rad, m/s), written into its ap/ properties (LIMIT_PROPERTIES)."""

    bank_rad: float
    climb_rate_mps: float
    descent_rate_mps: float
    pitch_rad: float

    def properties(self) -> dict[str, float]:
        return {prop: getattr(self, key) for key, prop in LIMIT_PROPERTIES.items()}


@dataclass(frozen=True)
class Measured:
    """The error measured of a flight setting against the reference flight
    (benchmarks/error_budget.py, docs/error-budget.md): the largest over the unequipped
    flights of the ownship's position error at each intruder's closest approach and over the
    whole flight and of the minimum separation's error (m); the same over the equipped
    flights (equipped_*: their equipage's decisions amplify it); how many NMAC or
    loss-of-well-clear verdicts differ over all; when, at which commit, against which
    reference, on which encounters."""

    date: str
    commit: str
    reference: str
    encounters: str
    position_at_cpa_m: float
    position_m: float
    min_separation_m: float
    verdicts_differing: int
    equipped_position_at_cpa_m: float
    equipped_position_m: float
    equipped_min_separation_m: float


@dataclass(frozen=True)
class FlightSettings:
    """How JSBSim integrates the aircraft: the rate (Hz, the step 1 / rate_hz) and the four
    integrators (INTEGRATOR_KEYS order), with the error measured of them (None: not
    measured)."""

    rate_hz: float
    integrators: tuple[int, int, int, int]
    measured: Measured | None = None

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    def properties(self) -> dict[str, int]:
        """The JSBSim properties the integrators are set in."""
        return {
            "simulation/integrator/" + key.replace("_", "/"): value
            for key, value in zip(INTEGRATOR_KEYS, self.integrators, strict=True)
        }

    def record(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "rate_hz": self.rate_hz,
            "integrators": dict(zip(INTEGRATOR_KEYS, self.integrators, strict=True)),
        }
        if self.measured is not None:
            out["measured"] = dataclasses.asdict(self.measured)
        return out


@dataclass(frozen=True)
class AircraftData:
    """One aircraft folder, read and checked.

    name and reference: as aircraft.toml states them (shown in the report); folder: the
    folder, absolute; source: how it was named (a shipped name, else the folder's path);
    sha256: a digest of every file in the folder (a changed model is a different one).
    """

    name: str
    reference: str
    folder: Path
    source: str
    sha256: str
    envelope: Envelope
    limits: Limits
    flight: FlightSettings

    @property
    def model(self) -> str:
        """The JSBSim model's name (the folder's: JSBSim loads <folder>/<model>.xml)."""
        return self.folder.name

    @property
    def xml(self) -> Path:
        return self.folder / f"{self.model}.xml"

    def record(self) -> dict[str, Any]:
        """What a manifest records of the aircraft that flew."""
        return {
            "source": self.source,
            "name": self.name,
            "reference": self.reference,
            "sha256": self.sha256,
            "flight": self.flight.record(),
        }


def is_name(text: str) -> bool:
    """A shipped aircraft's name (no path separator, not "." or "..")."""
    return bool(text) and "/" not in text and os.sep not in text and text not in (".", "..")


def shipped_aircraft() -> tuple[str, ...]:
    """The names of the folders of aircraft/ that hold an aircraft.toml."""
    return tuple(sorted(p.parent.name for p in AIRCRAFT_DIR.glob(f"*/{DATA_FILE}")))


def aircraft_folder(name_or_path: str | os.PathLike[str], base: Path | None = None) -> Path:
    """The folder a name or a path names (not checked)."""
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, str) and is_name(text):
        return AIRCRAFT_DIR / text
    path = Path(text).expanduser()
    if not path.is_absolute():
        path = (base if base is not None else Path.cwd()) / path
    return path.resolve()


def load_aircraft(
    name_or_path: str | os.PathLike[str] = DEFAULT_AIRCRAFT, base: Path | None = None
) -> AircraftData:
    """The aircraft a shipped name or a folder path names (a path relative to `base`).

    Raises AircraftFileError naming the folder's missing part or aircraft.toml's bad key."""
    text = os.fspath(name_or_path)
    shipped = isinstance(name_or_path, str) and is_name(text)
    folder = aircraft_folder(name_or_path, base)
    if not folder.is_dir():
        if shipped:
            known = ", ".join(shipped_aircraft())
            raise AircraftFileError(
                text, "aircraft", f"no such aircraft (shipped: {known}; or give a folder's path)"
            )
        raise AircraftFileError(str(folder), "aircraft", "no such folder")
    for part, problem in (
        (folder / f"{folder.name}.xml", "missing: the JSBSim model is named after its folder"),
        (folder / DATA_FILE, "missing: the harness's data of the aircraft"),
    ):
        if not part.is_file():
            raise AircraftFileError(str(folder), part.name, problem)
    if not (folder / SYSTEMS).is_dir():
        raise AircraftFileError(str(folder), SYSTEMS, "missing: the folder of its autopilot")
    files = _files(folder)
    key = (folder, tuple((str(p), s.st_size, s.st_mtime_ns) for p, s in files))
    cached = _CACHE.get(folder)
    if cached is not None and cached[0] == key:
        return cached[1]
    data = _read(folder, text if shipped else str(folder), files)
    _CACHE[folder] = (key, data)
    return data


_CACHE: dict[Path, tuple[Any, AircraftData]] = {}


def _files(folder: Path) -> list[tuple[Path, os.stat_result]]:
    out = []
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder)
        if "__pycache__" in rel.parts or path.suffix == ".pyc" or not path.is_file():
            continue
        out.append((path, path.stat()))
    return out


def _digest(folder: Path, files: list[tuple[Path, os.stat_result]]) -> str:
    """sha256 over each file's relative path and its bytes, in path order."""
    h = hashlib.sha256()
    for path, _ in files:
        data = path.read_bytes()
        h.update(path.relative_to(folder).as_posix().encode() + b"\0")
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def _read(folder: Path, source: str, files: list[tuple[Path, os.stat_result]]) -> AircraftData:
    path = folder / DATA_FILE
    src = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise AircraftFileError(src, "<toml>", f"not TOML: {exc}") from None
    except OSError as exc:
        raise AircraftFileError(src, "<file>", f"cannot read: {exc.strerror or exc}") from None
    t = _Table(src, "", doc, _TOP)
    env = t.table("envelope", _ENVELOPE)
    lim = t.table("limits", _LIMITS)
    lo, hi = env.pair("airspeed_mps")
    envelope = Envelope(
        airspeed_mps=(lo, hi),
        cruise_airspeed_mps=env.number("cruise_airspeed_mps", lo, hi, low_open=False),
        min_altitude_m=env.number("min_altitude_m", 0.0, math.inf, low_open=False),
        stall_airspeed_mps=env.number("stall_airspeed_mps", 0.0, lo),
        stall_alpha_rad=env.number("stall_alpha_rad", 0.0, _HALF_PI),
    )
    limits = Limits(
        bank_rad=lim.number("bank_rad", 0.0, _HALF_PI),
        climb_rate_mps=lim.number("climb_rate_mps", 0.0, math.inf),
        descent_rate_mps=lim.number("descent_rate_mps", 0.0, math.inf),
        pitch_rad=lim.number("pitch_rad", 0.0, _HALF_PI),
    )
    return AircraftData(
        name=t.string("name"),
        reference=t.string("reference"),
        folder=folder,
        source=source,
        sha256=_digest(folder, files),
        envelope=envelope,
        limits=limits,
        flight=_flight(t),
    )


def _flight(t: _Table) -> FlightSettings:
    flight = t.table("flight", _FLIGHT, optional=("measured",))
    rate_hz = flight.number("rate_hz", MIN_RATE_HZ, MAX_RATE_HZ, low_open=False)
    ints = flight.table("integrators", INTEGRATOR_KEYS)
    integrators = tuple(ints.integer(key, 1, 9) for key in INTEGRATOR_KEYS)
    for key, value in zip(INTEGRATOR_KEYS, integrators, strict=True):
        if value in _QUATERNION_ONLY and key != "position_rotational":
            raise ints.fail(
                key,
                f"{value} ({INTEGRATOR_NAMES[value]}) integrates only the "
                "attitude (position_rotational)",
            )
    measured = None
    if "measured" in flight.data:
        m = flight.table("measured", _MEASURED)
        date = m.string("date")
        if not re.fullmatch(r"\d{4}-\d{2}-\d{2}", date):
            raise m.fail("date", f"expected YYYY-MM-DD, got {date!r}")
        commit = m.string("commit")
        if not re.fullmatch(r"[0-9a-f]{7,40}", commit):
            raise m.fail("commit", f"expected a git commit (7-40 hex digits), got {commit!r}")
        measured = Measured(
            date=date,
            commit=commit,
            reference=m.string("reference"),
            encounters=m.string("encounters"),
            position_at_cpa_m=m.number("position_at_cpa_m", 0.0, math.inf, low_open=False),
            position_m=m.number("position_m", 0.0, math.inf, low_open=False),
            min_separation_m=m.number("min_separation_m", 0.0, math.inf, low_open=False),
            verdicts_differing=m.integer("verdicts_differing", 0, 1 << 31),
            **{
                key: m.number(key, 0.0, math.inf, low_open=False)
                for key in (
                    "equipped_position_at_cpa_m",
                    "equipped_position_m",
                    "equipped_min_separation_m",
                )
            },
        )
    a, b, c, d = integrators
    return FlightSettings(rate_hz, (a, b, c, d), measured)


class _Table:
    """A table of aircraft.toml: its keys exactly those given, each named in errors."""

    def __init__(
        self,
        source: str,
        path: str,
        data: object,
        keys: tuple[str, ...],
        optional: tuple[str, ...] = (),
    ) -> None:
        self.source, self.path = source, path
        if not isinstance(data, dict):
            raise AircraftFileError(source, path, f"expected a table, got {_kind(data)}")
        for key in data:
            if key not in keys:
                raise self.fail(key, f"unknown key (allowed: {', '.join(keys)})")
        for key in keys:
            if key not in data and key not in optional:
                raise self.fail(key, "missing key")
        self.data: dict[str, object] = data

    def fail(self, key: str, problem: str) -> AircraftFileError:
        return AircraftFileError(self.source, f"{self.path}.{key}" if self.path else key, problem)

    def table(self, key: str, keys: tuple[str, ...], optional: tuple[str, ...] = ()) -> _Table:
        path = f"{self.path}.{key}" if self.path else key
        return _Table(self.source, path, self.data[key], keys, optional)

    def integer(self, key: str, low: int, high: int) -> int:
        """An integer in [low, high]."""
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"expected an integer, got {_kind(value)}")
        if not low <= value <= high:
            raise self.fail(key, f"{value} is outside [{low}, {high}]")
        return value

    def string(self, key: str) -> str:
        value = self.data[key]
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, f"expected a non-empty string, got {_kind(value)}")
        return value

    def _float(self, key: str, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"expected a number, got {_kind(value)}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value}")
        return float(value)

    def number(self, key: str, low: float, high: float, low_open: bool = True) -> float:
        """A number in (low, high] ([low, high] when not low_open)."""
        value = self._float(key, self.data[key])
        if value < low or (low_open and value == low) or value > high:
            bracket = "(" if low_open else "["
            raise self.fail(key, f"{value} is outside {bracket}{low:g}, {high:g}]")
        return value

    def pair(self, key: str) -> tuple[float, float]:
        value = self.data[key]
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(key, f"expected [low, high], got {_kind(value)}")
        lo, hi = (self._float(key, v) for v in value)
        if not 0.0 < lo < hi:
            raise self.fail(key, f"expected 0 < low < high, got [{lo:g}, {hi:g}]")
        return lo, hi


def _kind(value: object) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return f"{type(value).__name__} {value!r}"
