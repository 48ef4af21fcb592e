"""The equipages wellclear can fly: one immutable registry, open to plugins.

This module imports neither JSBSim nor the planners (importing harness.flight loads JSBSim;
`wellclear --help` and the argument checks need only names): an `EquipageSpec` names its
functions as "module:attribute" strings, imported when the equipage is flown.

An equipage is
- built in (`BUILT_IN`);
- a plugin: an entry point of the group "wellclear.equipages" in an installed distribution,
  its name the equipage's name;
- a module reference `package.module:Factory`, named so (`--equipage package.module:Factory`);
- a table of a --config file that defines one (`[equipage.NAME] command = [...]`: the
  external-process bridge, harness.flight.external).

A plugin's entry point (and a module reference) names one of:
- an `EquipageSpec`, or a function called with no arguments that returns one (its settings
  then read from `[equipage.NAME]` tables like the built-ins');
- a Planner class (a class with `update`, harness.flight.planners.Planner): each flight
  flies a new `Factory()`; it takes no settings.
Either way the equipage is named as registered (the entry point's name, or the reference),
and its rows carry that name. docs/equipages.md has an example.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import importlib.metadata as metadata
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ENTRY_POINT_GROUP = "wellclear.equipages"
# What a batch flies unless told otherwise: unequipped against the paper's planner.
DEFAULT_EQUIPAGES = ("none", "local-level")
SHIPPED_CONFIGS = ("truth", "noisy-adsb", "radar-short-range")

# A function, or where to import it from ("module:attribute").
Ref = str | Callable[..., Any]


class EquipageError(Exception):
    """An equipage that cannot be found or loaded: ``name`` names it, ``problem`` says why."""

    def __init__(self, name: str, problem: str) -> None:
        self.name = name
        self.problem = problem
        super().__init__(f"{name}: {problem}")


@dataclass(frozen=True)
class EquipageSource:
    """Where an equipage comes from.

    kind: "built-in", "plugin" (an entry point), "module" (a module reference) or "config"
        (a --config table); distribution, version: the installed distribution holding it;
    where: the entry point's value, the reference, or the config file.
    """

    kind: str
    distribution: str | None = None
    version: str | None = None
    where: str = ""

    def describe(self) -> str:
        if self.kind == "built-in":
            return "built-in (wellclear)"
        dist = f"{self.distribution} {self.version}" if self.distribution else "no distribution"
        return f"{self.kind}: {dist} ({self.where})" if self.where else f"{self.kind}: {dist}"


BUILT_IN_SOURCE = EquipageSource("built-in")


@dataclass(frozen=True)
class EquipageSpec:
    """One equipage: how to build its planner and what it needs.

    name: as --equipage and the rows name it. label: what the report calls it.
    build: (settings, loop: LoopConfig) -> Planner, one planner a flight.
    settings: its settings dataclass (None: it takes none); defaults: a function of no
        arguments giving its default settings (None: `settings()`).
    sensor_range: settings -> how far, m, the logic needs to see (the loop's surveillance
        reaches that far); None: the planner's `sensor_range_m` attribute if it has one,
        else the loop's default (the local-level planner's m * r).
    configure: (defaults, table, source, prefix) -> settings, reading an [equipage.NAME]
        table (errors: encounters.errors.InputError naming source and prefix.key); None: each
        key of the table is a field of the settings dataclass.
    fit: (settings, aircraft limits) -> the settings within the flown aircraft's limits.
    record: settings -> their JSON for the manifest (None: dataclasses.asdict).
    provenance: (settings, loop: LoopConfig) -> more the manifest records (versions, file
        digests, the parameters the flown aircraft gave it).
    source: where it comes from.
    """

    name: str
    build: Ref
    label: str = ""
    settings: Ref | None = None
    defaults: Ref | None = None
    sensor_range: Ref | None = None
    configure: Ref | None = None
    fit: Ref | None = None
    record: Ref | None = None
    provenance: Ref | None = None
    source: EquipageSource = field(default=BUILT_IN_SOURCE)

    @property
    def title(self) -> str:
        return self.label or self.name

    @property
    def built_in(self) -> bool:
        return self.source.kind == "built-in"

    def default_settings(self) -> Any:
        """Its default settings (None when it takes none)."""
        if self.defaults is not None:
            return resolve(self.defaults, self.name)()
        if self.settings is not None:
            return resolve(self.settings, self.name)()
        return None

    def function(self, attribute: str) -> Callable[..., Any] | None:
        """One of its functions (build, configure, ...), imported; None when it has none."""
        ref = getattr(self, attribute)
        return None if ref is None else resolve(ref, self.name)


_FLIGHT = "harness.flight.config"
_PLANNERS = "harness.flight.planners"
_CONFIGFILE = "harness.flight.configfile"
_DAIDALUS = "harness.flight.daidalus"

BUILT_IN: tuple[EquipageSpec, ...] = (
    EquipageSpec("none", f"{_PLANNERS}:build_none", label="unequipped"),
    EquipageSpec(
        "local-level",
        f"{_PLANNERS}:build_local_level",
        label="the local-level path planner of Sahawneh & Beard (2017)",
        settings=f"{_FLIGHT}:LocalLevelSettings",
        defaults=f"{_FLIGHT}:local_level_defaults",
        sensor_range=f"{_PLANNERS}:local_level_range",
        configure=f"{_CONFIGFILE}:local_level",
    ),
    EquipageSpec(
        "local-level-wc",
        f"{_PLANNERS}:build_local_level_wc",
        label="the local-level planner sized from the well-clear volume",
        settings=f"{_FLIGHT}:LocalLevelSettings",
        defaults=f"{_FLIGHT}:local_level_wc_defaults",
        sensor_range=f"{_PLANNERS}:local_level_range",
        configure=f"{_CONFIGFILE}:local_level",
    ),
    EquipageSpec(
        "mvp",
        f"{_PLANNERS}:build_mvp",
        label="Modified Voltage Potential (Eby 1994)",
        settings=f"{_FLIGHT}:MvpSettings",
        defaults=f"{_FLIGHT}:mvp_defaults",
        sensor_range=f"{_PLANNERS}:mvp_range",
        configure=f"{_CONFIGFILE}:mvp",
        fit=f"{_FLIGHT}:fit_mvp",
        record=f"{_FLIGHT}:record_mvp",
    ),
    EquipageSpec(
        "bands",
        f"{_PLANNERS}:build_bands",
        label="DAIDALUS/DO-365-style heading and vertical-rate bands",
        settings="planner.resolution:ResolutionConfig",
        defaults=f"{_FLIGHT}:default_resolution_config",
        sensor_range=f"{_PLANNERS}:bands_range",
        configure=f"{_CONFIGFILE}:resolver",
        fit=f"{_FLIGHT}:resolver_limits",
        record=f"{_FLIGHT}:record_resolution",
    ),
    EquipageSpec(
        "daidalus",
        f"{_DAIDALUS}:build_daidalus",
        label="NASA DAIDALUS v2.0.4 (its preferred resolution, flown as waypoints)",
        settings=f"{_DAIDALUS}:DaidalusSettings",
        sensor_range=f"{_DAIDALUS}:sensor_range",
        provenance=f"{_DAIDALUS}:provenance",
    ),
)
EQUIPAGES = tuple(s.name for s in BUILT_IN)
# The built-ins whose settings the loop config's own keys hold (LoopConfig.to_dict: "planner",
# "mvp", ...); any other's settings are recorded under its name.
OWN_KEYS = ("none", "local-level", "local-level-wc", "mvp", "bands")

# The external-process bridge: an [equipage.NAME] table with a `command` (NAME not
# registered) defines an equipage flown by harness.flight.external.build_external(NAME, ...).
EXTERNAL_KEY = "command"
EXTERNAL_MODULE = "harness.flight.external"


@dataclass(frozen=True)
class NamedBuild:
    """build(settings, loop) of an equipage whose builder also takes its name (picklable, so
    a config-defined equipage travels to the workers with the loop config)."""

    ref: str
    name: str

    def __call__(self, settings: Any, loop: Any) -> Any:
        return resolve(self.ref, self.name)(self.name, settings, loop)


def external_spec(name: str, config_file: str) -> EquipageSpec:
    """The equipage an [equipage.NAME] table with a `command` defines."""
    return EquipageSpec(
        name,
        NamedBuild(f"{EXTERNAL_MODULE}:build_external", name),
        label=f"{name} (an external process)",
        settings=f"{EXTERNAL_MODULE}:ExternalSettings",
        configure=f"{EXTERNAL_MODULE}:configure",
        source=EquipageSource("config", where=config_file),
    )


def resolve(ref: Ref, name: str = "") -> Any:
    """The object a "module:attribute" string names (a callable is returned as it is)."""
    if not isinstance(ref, str):
        return ref
    module_name, sep, attribute = ref.partition(":")
    if not sep or not module_name or not attribute:
        raise EquipageError(name or ref, f"{ref!r} is not a module:attribute reference")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the plugin's problem
        raise EquipageError(
            name or ref, f"cannot import {module_name}: {type(exc).__name__}: {exc}"
        ) from None
    obj: Any = module
    for part in attribute.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise EquipageError(name or ref, f"{module_name} has no {attribute}") from None
    return obj


def is_reference(name: str) -> bool:
    """Whether --equipage names a module reference (package.module:Factory)."""
    return ":" in name


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def plugin_names() -> tuple[str, ...]:
    """The names of the installed plugins' entry points (none loaded)."""
    return tuple(sorted(_entry_points()))


def known_names() -> tuple[str, ...]:
    """Every equipage name registered: built-in, then plugins."""
    return (*EQUIPAGES, *(n for n in plugin_names() if n not in EQUIPAGES))


@functools.cache
def _plugin(name: str) -> EquipageSpec:
    ep = _entry_points().get(name)
    if ep is None:
        raise EquipageError(name, f"unknown (known: {', '.join(known_names())})")
    dist = ep.dist
    source = EquipageSource(
        "plugin", dist.metadata["Name"] if dist else None, dist.version if dist else None, ep.value
    )
    if name in EQUIPAGES:
        raise EquipageError(name, f"{source.describe()} registers the name of a built-in equipage")
    return spec_of(resolve(ep.value, name), name, source)


@functools.cache
def _reference(ref: str) -> EquipageSpec:
    module_name = ref.partition(":")[0]
    obj = resolve(ref)
    dist, version = _distribution_of(module_name)
    return spec_of(obj, ref, EquipageSource("module", dist, version, ref))


def spec_of(obj: Any, name: str, source: EquipageSource) -> EquipageSpec:
    """The EquipageSpec a plugin's object gives (see the module docstring), named `name`."""
    if isinstance(obj, type) and callable(getattr(obj, "update", None)):
        return EquipageSpec(name, PlannerClass(obj), label=name, source=source)
    if callable(obj) and not isinstance(obj, EquipageSpec):
        try:
            obj = obj()
        except Exception as exc:  # noqa: BLE001 - the plugin's factory failed
            raise EquipageError(name, f"its factory raised {type(exc).__name__}: {exc}") from None
    if not isinstance(obj, EquipageSpec):
        raise EquipageError(
            name, f"its factory gave a {type(obj).__name__}, not an EquipageSpec or a Planner class"
        )
    return dataclasses.replace(obj, name=name, label=obj.label or name, source=source)


@dataclass(frozen=True)
class PlannerClass:
    """build(settings, loop) of a plugin that is a Planner class: a new instance a flight."""

    cls: type

    def __call__(self, settings: Any, loop: Any) -> Any:
        return self.cls()


def equipage_spec(name: str, extra: tuple[EquipageSpec, ...] = ()) -> EquipageSpec:
    """The equipage called `name`: built in, defined by the loop's config (`extra`), a plugin,
    or a module reference. EquipageError when there is none."""
    for spec in (*BUILT_IN, *extra):
        if spec.name == name:
            return spec
    if is_reference(name):
        return _reference(name)
    return _plugin(name)


def registry() -> tuple[tuple[EquipageSpec | None, str, str], ...]:
    """Every registered equipage as (spec, name, problem): the built-ins, then each plugin
    (spec None and the problem when it cannot be loaded)."""
    out: list[tuple[EquipageSpec | None, str, str]] = [(s, s.name, "") for s in BUILT_IN]
    for name in plugin_names():
        try:
            out.append((_plugin(name), name, ""))
        except EquipageError as exc:
            out.append((None, name, exc.problem))
    return tuple(out)


def _distribution_of(module_name: str) -> tuple[str | None, str | None]:
    top = module_name.split(".")[0]
    names = metadata.packages_distributions().get(top, [])
    if not names:
        return None, None
    try:
        return names[0], metadata.version(names[0])
    except metadata.PackageNotFoundError:
        return names[0], None


def module_files(spec: EquipageSpec) -> list[Path]:
    """The source files of a plugin (its distribution's Python files; a module reference
    outside any distribution: its module's file), sorted."""
    if spec.built_in or spec.source.kind == "config":
        return []
    module_name = spec.source.where.partition(":")[0]
    if spec.source.distribution:
        try:
            dist = metadata.distribution(spec.source.distribution)
        except metadata.PackageNotFoundError:
            dist = None
        listed = (dist.files or []) if dist is not None else []
        files = [Path(str(f.locate())) for f in listed if f.suffix == ".py"]
        found = sorted(p.resolve() for p in files if p.is_file())
        if found:
            return found
    try:
        found_spec = importlib.util.find_spec(module_name)
    except (ImportError, ValueError):
        found_spec = None
    origin = found_spec.origin if found_spec is not None else None
    return [Path(origin).resolve()] if origin and Path(origin).is_file() else []


def files_sha256(files: list[Path]) -> str:
    """One digest of files' names and contents."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def equipage_record(spec: EquipageSpec, settings: Any, loop: Any = None) -> dict[str, Any]:
    """What the manifest records of a flown equipage (compared on --resume): its label and
    source; a plugin's distribution, version and the sha256 of its files; the settings of
    one whose settings the loop config's built-in keys do not hold; its own provenance."""
    out: dict[str, Any] = {"label": spec.title, "source": spec.source.kind}
    if not spec.built_in:
        out.update(
            distribution=spec.source.distribution,
            version=spec.source.version,
            where=spec.source.where,
        )
        files = module_files(spec)
        if files:
            out["sha256"] = files_sha256(files)
    if settings is not None and spec.name not in OWN_KEYS:
        out["settings"] = record_settings(spec, settings)
    if spec.provenance is not None:
        out.update(resolve(spec.provenance, spec.name)(settings, loop))
    return out


def record_settings(spec: EquipageSpec, settings: Any) -> Any:
    """An equipage's settings as JSON-ready values."""
    if spec.record is not None:
        return resolve(spec.record, spec.name)(settings)
    if dataclasses.is_dataclass(settings) and not isinstance(settings, type):
        return dataclasses.asdict(settings)
    return settings
