"""The equipages the loop can fly, behind one protocol, picked by name.

A planner sees, at each surveillance update, the ownship's state, the tracks and the mission
leg it is on (w_s -> w_f), and answers with a `planner.Decision`. The avoidance logic lives
in planner/; the classes here only hand it the surveillance observations as planner tracks:

- "none": never avoids;
- "local-level": planner.Avoidance, the local-level planner of Sahawneh and Beard (2017),
  with its LocalLevelSettings (a planning volume about the NMAC volume);
- "local-level-wc": the same planner with its own, sized to keep well clear;
- "mvp": planner.ModifiedVoltagePotential (Eby 1994; the resolution method BlueSky uses);
- "bands": planner.KinematicBands (DAIDALUS / DO-365-style heading and vertical-rate bands).

harness.equipages registers them (and plugins), naming the builders below. An equipage says
how far it needs to see (its sensor_range, else its planner's `sensor_range_m`); the loop's
surveillance then reaches that far (`sensor_range_of`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from harness.equipages import EQUIPAGES, EquipageError, EquipageSpec, is_reference, known_names
from harness.flight.errors import FlightConfigError
from harness.flight.surveillance import Observation
from planner import Avoidance, Decision, PlannerConfig, Track
from planner.avoidance import COAST_S, OwnshipMotion, Vec3
from planner.bands import KinematicBands
from planner.mvp import ModifiedVoltagePotential
from planner.resolution import ResolutionConfig, Resolver
from planner.state import track_of

if TYPE_CHECKING:
    from harness.flight.config import LocalLevelSettings, LoopConfig, MvpSettings

__all__ = [
    "EQUIPAGES",
    "Decision",
    "Planner",
    "make_planner",
    "planner_for",
    "sensor_range_for",
    "sensor_range_of",
]


def planner_tracks(observations: Sequence[Observation]) -> list[Track]:
    """Surveillance observations as planner tracks (each keeps its measurement time)."""
    return [track_of(o.position_ned, o.velocity_ned, o.id, o.time_s) for o in observations]


class Planner(Protocol):
    """An avoidance planner: settings in __init__, one `update` per surveillance update."""

    name: str

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision: ...


class NoAvoidance:
    """Unequipped: never avoids, the ownship flies its mission."""

    name = "none"

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        return Decision()


class LocalLevelAvoidance:
    """`planner.Avoidance` (settings as there) fed by surveillance: each observation becomes
    a planner Track with the time it was measured."""

    name = "local-level"

    def __init__(
        self,
        config: PlannerConfig | None = None,
        fallback_volumes_m: Sequence[tuple[float, float]] = (),
        threat_hold_s: float = 0.0,
        coast_s: float = COAST_S,
        name: str = "local-level",
    ) -> None:
        self.avoidance = Avoidance(config, fallback_volumes_m, threat_hold_s, coast_s)
        self.name = name
        self.sensor_range_m = self.avoidance.config.sensor_range_m

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        return self.avoidance.update(time_s, ownship, planner_tracks(tracks), w_s, w_f)


class ResolverAvoidance:
    """A planner.resolution.Resolver (mvp, bands) fed by surveillance."""

    def __init__(self, resolver: Resolver) -> None:
        self.resolver = resolver
        self.name = resolver.name
        self.sensor_range_m = resolver.sensor_range_m

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        return self.resolver.update(time_s, ownship, planner_tracks(tracks), w_s, w_f)


def make_planner(
    equipage: str | Planner,
    config: PlannerConfig | None = None,
    fallback_volumes_m: Sequence[tuple[float, float]] = (),
    threat_hold_s: float = 0.0,
    coast_s: float = COAST_S,
) -> Planner:
    """The planner of a registered equipage, or a Planner as it is (the settings given are
    local-level's; the other equipages take LoopConfig's defaults)."""
    if not isinstance(equipage, str):
        return equipage
    if equipage == "local-level":
        return LocalLevelAvoidance(config, fallback_volumes_m, threat_hold_s, coast_s)
    from harness.flight.config import LoopConfig

    return planner_for(equipage, LoopConfig())


def planner_for(equipage: str | Planner, config: LoopConfig) -> Planner:
    """The planner the loop flies for `equipage` with `config`'s settings for it: the
    registry's build(settings, config) (harness.equipages), named as the equipage is."""
    if not isinstance(equipage, str):
        return equipage
    spec = _spec(equipage, config)
    build = spec.function("build")
    assert build is not None
    planner: Planner = build(config.settings(equipage), config)
    if not spec.built_in and getattr(planner, "name", None) != equipage:
        planner = Named(planner, equipage)
    return planner


def _spec(equipage: str, config: LoopConfig) -> EquipageSpec:
    try:
        return config.spec(equipage)
    except EquipageError as exc:
        if equipage in EQUIPAGES or is_reference(equipage) or equipage in known_names():
            raise FlightConfigError("equipage", f"{equipage}: {exc.problem}") from None
        raise FlightConfigError(
            "equipage",
            f"must be one of {', '.join(known_names())} or "
            f"package.module:Factory, got {equipage!r}",
        ) from None


class Named:
    """A plugin's planner under the name it was registered by (the rows' equipage)."""

    def __init__(self, planner: Planner, name: str) -> None:
        self.planner = planner
        self.name = name
        own = getattr(planner, "sensor_range_m", None)
        if isinstance(own, (int, float)):
            self.sensor_range_m = float(own)

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        return self.planner.update(time_s, ownship, tracks, w_s, w_f)


def sensor_range_for(planner: Planner, config: LoopConfig) -> float:
    """How far the loop's surveillance reaches for `planner` (unless the surveillance sets its
    own range): the planner's `sensor_range_m`, else the local-level planner's m * r."""
    own = getattr(planner, "sensor_range_m", None)
    return float(own) if isinstance(own, (int, float)) else config.planner.sensor_range_m


def sensor_range_of(equipage: str | Planner, planner: Planner, config: LoopConfig) -> float:
    """How far `equipage` needs to see: its registry entry's sensor_range(settings), else as
    `sensor_range_for` its planner."""
    if isinstance(equipage, str):
        sees = _spec(equipage, config).function("sensor_range")
        if sees is not None:
            return float(sees(config.settings(equipage)))
    return sensor_range_for(planner, config)


# The built-ins' builders and ranges (harness.equipages.BUILT_IN names them).
def build_none(settings: None, loop: LoopConfig) -> Planner:
    return NoAvoidance()


def build_local_level(settings: LocalLevelSettings, loop: LoopConfig) -> Planner:
    return LocalLevelAvoidance(settings.planner, settings.fallback_volumes_m, loop.threat_hold_s)


def build_local_level_wc(settings: LocalLevelSettings, loop: LoopConfig) -> Planner:
    return LocalLevelAvoidance(
        settings.planner, settings.fallback_volumes_m, loop.threat_hold_s, name="local-level-wc"
    )


def build_mvp(settings: MvpSettings, loop: LoopConfig) -> Planner:
    return ResolverAvoidance(ModifiedVoltagePotential(settings.resolution, settings.mode))


def build_bands(settings: ResolutionConfig, loop: LoopConfig) -> Planner:
    return ResolverAvoidance(KinematicBands(settings))


def local_level_range(settings: LocalLevelSettings) -> float:
    return settings.planner.sensor_range_m


def mvp_range(settings: MvpSettings) -> float:
    return settings.resolution.sensor_range_m


def bands_range(settings: ResolutionConfig) -> float:
    return settings.sensor_range_m
