"""A LoopConfig from a TOML file: surveillance, rates, each equipage's planner settings,
budgets. Every key is checked; an unknown one is refused. Errors are
`encounters.errors.InputError(file, key, problem)` (the one line "file: key: problem").

    truth = load_loop_config("truth")            # a shipped example, by name
    mine = load_loop_config("my-settings.toml")  # or a file

The file (every key optional; what is left out keeps LoopConfig's default):

    guidance_rate_hz = 10.0      # and record_rate_hz, dt_s, threat_hold_s,
    wall_time_budget_s = 300.0
    [surveillance]               # SurveillanceConfig's fields
    position_sigma_m = 15.0
    [equipage.local-level]       # PlannerConfig's fields, and fallback_volumes_m
    d_s = 250.0
    [equipage.local-level-wc]    # the same, for local-level-wc
    [equipage.mvp]               # ResolutionConfig's fields, and mode
    [equipage.bands]             # ResolutionConfig's fields
    [equipage.NAME]              # a plugin's settings (its EquipageSpec's `configure`, else
                                 # the fields of its settings dataclass)
    [equipage.NAME]              # NAME not registered: an external process (harness.flight.
    command = ["./my-daa"]       # external), the other keys its ExternalSettings

The shipped examples (harness/flight/configs/): truth, noisy-adsb, radar-short-range.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from encounters.errors import InputError
from harness.equipages import (
    EXTERNAL_KEY,
    EquipageError,
    EquipageSpec,
    equipage_spec,
    external_spec,
    is_reference,
    known_names,
)
from harness.flight.config import LocalLevelSettings, LoopConfig, MvpSettings, SurveillanceConfig
from harness.flight.errors import FlightConfigError
from planner import PlannerConfig, PlannerInputError
from planner.config import OPTIONS
from planner.resolution import ResolutionConfig

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
LOOP_KEYS = ("guidance_rate_hz", "record_rate_hz", "dt_s", "threat_hold_s", "wall_time_budget_s")
AIRCRAFT_LIMITED = ("climb_rate_mps", "bank_limit_rad")  # the resolvers' (resolver_limits)


def shipped_configs() -> tuple[str, ...]:
    """The names of the shipped example configs."""
    return tuple(sorted(p.stem for p in CONFIG_DIR.glob("*.toml")))


def config_path(name_or_path: str | Path) -> Path:
    """A shipped config's file by name, or the file given."""
    text = str(name_or_path)
    shipped = CONFIG_DIR / f"{text}.toml"
    if not text.endswith(".toml") and shipped.is_file():
        return shipped
    return Path(text)


def load_loop_config(name_or_path: str | Path) -> LoopConfig:
    """The LoopConfig a TOML file (or a shipped example's name) sets."""
    path = config_path(name_or_path)
    source = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        known = ", ".join(shipped_configs())
        raise InputError(source, "file", f"no such file or shipped config ({known})") from None
    except OSError as exc:
        raise InputError(source, "file", f"cannot read it: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(source, "file", f"not TOML: {exc}") from None
    return loop_config_from_dict(data, source)


def loop_config_from_dict(data: dict[str, Any], source: str) -> LoopConfig:
    """The LoopConfig a parsed TOML document sets (`source` names it in errors)."""
    base = LoopConfig()
    changes: dict[str, Any] = {}
    settings: list[tuple[str, Any]] = []
    for key, value in data.items():
        if key in LOOP_KEYS:
            changes[key] = _value(source, key, value, float)
        elif key == "surveillance":
            changes["surveillance"] = _surveillance(source, value)
        elif key == "equipage":
            settings, defined = _equipages(source, value, base)
            changes["equipages"] = defined
        else:
            raise InputError(source, key, _unknown(key, (*LOOP_KEYS, "surveillance", "equipage")))
    try:
        config = dataclasses.replace(base, **changes)
    except FlightConfigError as exc:
        raise InputError(source, exc.field, exc.problem) from None
    for name, value in settings:
        config = config.with_settings(name, value)
    return config


def _surveillance(source: str, table: object) -> SurveillanceConfig:
    fields = {f.name: f for f in dataclasses.fields(SurveillanceConfig)}
    values = {}
    for key, value in _table(source, "surveillance", table).items():
        name = f"surveillance.{key}"
        if key not in fields:
            raise InputError(source, name, _unknown(key, tuple(fields)))
        values[key] = _value(source, name, value, float)
    try:
        return SurveillanceConfig(**values)
    except FlightConfigError as exc:
        raise InputError(source, f"surveillance.{exc.field}", exc.problem) from None


def _equipages(
    source: str, table: object, base: LoopConfig
) -> tuple[list[tuple[str, Any]], tuple[EquipageSpec, ...]]:
    """Each [equipage.NAME] table read by its registry entry's `configure`: the settings
    (name, value), and the equipages the tables define (a `command`: an external process)."""
    settings: list[tuple[str, Any]] = []
    defined: list[EquipageSpec] = []
    for equipage, body in _table(source, "equipage", table).items():
        prefix = f"equipage.{equipage}"
        body = _table(source, prefix, body)
        try:
            spec = equipage_spec(equipage)
        except EquipageError as exc:
            if (
                EXTERNAL_KEY in body
                and not is_reference(equipage)
                and (equipage not in known_names())
            ):
                spec = external_spec(equipage, source)
                defined.append(spec)
            elif equipage in known_names() or is_reference(equipage):
                raise InputError(source, prefix, exc.problem) from None
            else:
                raise InputError(source, prefix, _unknown(equipage, known_names())) from None
        settings.append((equipage, _configure(source, prefix, spec, body, base)))
    return settings, tuple(defined)


def _configure(
    source: str, prefix: str, spec: EquipageSpec, body: dict[str, Any], base: LoopConfig
) -> Any:
    try:
        configure = spec.function("configure")
        settings_type = spec.function("settings")
        defaults = base.stored_settings(spec.name)
        if defaults is None and spec.defaults is not None:
            defaults = spec.default_settings()
        elif defaults is None and settings_type is not None:
            try:  # a dataclass whose every field has a default
                defaults = settings_type()
            except TypeError:
                defaults = None
    except EquipageError as exc:
        raise InputError(source, prefix, exc.problem) from None
    if configure is not None:
        return configure(defaults, body, source, prefix)
    if settings_type is None:
        if body:
            raise InputError(
                source,
                f"{prefix}.{next(iter(body))}",
                f"unknown key: {spec.name} takes no settings",
            )
        return None
    return dataclass_settings(settings_type, defaults, body, source, prefix)


def dataclass_settings(
    settings_type: Any, defaults: Any, body: dict[str, Any], source: str, prefix: str
) -> Any:
    """Settings of a dataclass from a table: each key a field (a list becomes a tuple), the
    rest its defaults (`defaults`, or the dataclass's own when None); the dataclass checks
    the values (a ValueError or TypeError names the table)."""
    fields = {f.name: f for f in dataclasses.fields(settings_type)}
    values: dict[str, Any] = {}
    for key, value in body.items():
        name = f"{prefix}.{key}"
        if key not in fields:
            raise InputError(source, name, _unknown(key, tuple(fields)))
        current = getattr(defaults, key, None) if defaults is not None else None
        if isinstance(current, bool) or isinstance(value, bool):
            if not isinstance(value, bool) or (
                current is not None and not isinstance(current, bool)
            ):
                raise InputError(source, name, f"must be a {type(current).__name__}, got {value!r}")
            values[key] = value
        elif isinstance(current, float):
            values[key] = _value(source, name, value, float)
        elif isinstance(current, int):
            values[key] = _value(source, name, value, int)
        elif isinstance(current, str):
            values[key] = _value(source, name, value, str)
        else:
            values[key] = _frozen(value)
    try:
        if defaults is not None:
            return dataclasses.replace(defaults, **values)
        return settings_type(**values)
    except (FlightConfigError, PlannerInputError) as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None
    except (TypeError, ValueError) as exc:
        raise InputError(source, prefix, str(exc)) from None


def _frozen(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


# The built-ins' `configure` (harness.equipages.BUILT_IN names them).
def local_level(
    defaults: LocalLevelSettings, body: dict[str, Any], source: str, prefix: str
) -> LocalLevelSettings:
    """PlannerConfig's fields, and fallback_volumes_m."""
    fields = {f.name for f in dataclasses.fields(PlannerConfig)}
    values: dict[str, Any] = {}
    fallback = defaults.fallback_volumes_m
    for key, value in body.items():
        name = f"{prefix}.{key}"
        if key == "fallback_volumes_m":
            fallback = _volumes(source, name, value)
        elif key not in fields:
            raise InputError(source, name, _unknown(key, (*sorted(fields), "fallback_volumes_m")))
        elif key in OPTIONS:
            values[key] = _value(source, name, value, str)
        elif key in ("m", "k", "samples_per_edge"):
            values[key] = _value(source, name, value, int)
        else:
            values[key] = _value(source, name, value, float)
    try:
        return LocalLevelSettings(defaults.planner.replace(**values), fallback)
    except PlannerInputError as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None


def mvp(defaults: MvpSettings, body: dict[str, Any], source: str, prefix: str) -> MvpSettings:
    """ResolutionConfig's fields, and mode."""
    rest = {k: v for k, v in body.items() if k != "mode"}
    resolution = _resolution(defaults.resolution, rest, source, prefix, ("mode",))
    mode = (
        _value(source, f"{prefix}.mode", body["mode"], str) if "mode" in body else (defaults.mode)
    )
    try:
        return MvpSettings(resolution, mode)
    except FlightConfigError as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None


def resolver(
    defaults: ResolutionConfig, body: dict[str, Any], source: str, prefix: str
) -> ResolutionConfig:
    """ResolutionConfig's fields."""
    return _resolution(defaults, body, source, prefix, ())


def _resolution(
    base: ResolutionConfig, body: dict[str, Any], source: str, prefix: str, extra: tuple[str, ...]
) -> ResolutionConfig:
    fields = {f.name for f in dataclasses.fields(ResolutionConfig)}
    values: dict[str, Any] = {}
    for key, value in body.items():
        name = f"{prefix}.{key}"
        if key in AIRCRAFT_LIMITED:
            raise InputError(
                source, name, "set by the flown aircraft's [limits] (aircraft.toml), not here"
            )
        elif key not in fields:
            raise InputError(source, name, _unknown(key, (*sorted(fields), *extra)))
        else:
            values[key] = _value(source, name, value, float)
    try:
        return dataclasses.replace(base, **values)
    except PlannerInputError as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None


def _volumes(source: str, name: str, value: object) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or not all(isinstance(p, list) and len(p) == 2 for p in value):
        raise InputError(source, name, f"must be a list of [d_s, h_s] pairs, got {value!r}")
    pairs = tuple(
        (_value(source, name, d, float), _value(source, name, h, float)) for d, h in value
    )
    if not all(d > 0 and h > 0 for d, h in pairs):
        raise InputError(source, name, "every d_s and h_s must be positive")
    return pairs


def _table(source: str, name: str, value: object) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InputError(source, name, f"must be a table, got {value!r}")
    return value


def _value(source: str, name: str, value: object, kind: type) -> Any:
    if kind is str:
        if not isinstance(value, str):
            raise InputError(source, name, f"must be a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, name, f"must be a number, got {value!r}")
    if kind is int:
        if not isinstance(value, int):
            raise InputError(source, name, f"must be an integer, got {value!r}")
        return value
    if not math.isfinite(value):
        raise InputError(source, name, f"must be finite, got {value!r}")
    return float(value)


def _unknown(key: str, known: tuple[str, ...]) -> str:
    return f"unknown key {key!r} (known: {', '.join(known)})"
