"""The equipages the loop can fly, behind one protocol, picked by name.

A planner sees, at each surveillance update, the ownship's state, the tracks and the mission
leg it is on (w_s -> w_f), and answers with a `planner.Decision`. The avoidance logic lives
in planner/; the classes here only hand it the surveillance observations as planner tracks:

- "none": never avoids;
- "local-level": planner.Avoidance, the local-level planner of Sahawneh and Beard (2017),
  with LoopConfig.planner (a planning volume about the NMAC volume);
- "local-level-wc": the same planner with LoopConfig.planner_wc, sized to keep well clear;
- "mvp": planner.ModifiedVoltagePotential (Eby 1994; BlueSky's default resolution);
- "bands": planner.KinematicBands (DAIDALUS / DO-365-style heading and vertical-rate bands).

A planner may say how far it needs to see (`sensor_range_m`); the loop's surveillance then
reaches that far (`sensor_range_for`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from harness.equipages import EQUIPAGES
from harness.flight.errors import FlightConfigError
from harness.flight.surveillance import Observation
from planner import Avoidance, Decision, PlannerConfig, Track
from planner.avoidance import COAST_S, OwnshipMotion, Vec3
from planner.bands import KinematicBands
from planner.mvp import ModifiedVoltagePotential
from planner.resolution import Resolver
from planner.state import track_of

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig

__all__ = ["EQUIPAGES", "Decision", "Planner", "make_planner", "planner_for", "sensor_range_for"]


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
    """The planner of an equipage named in EQUIPAGES, or a Planner as it is (the settings
    given are local-level's; the other equipages take LoopConfig's defaults)."""
    if not isinstance(equipage, str):
        return equipage
    if equipage == "none":
        return NoAvoidance()
    if equipage == "local-level":
        return LocalLevelAvoidance(config, fallback_volumes_m, threat_hold_s, coast_s)
    if equipage in EQUIPAGES:  # the others with their LoopConfig defaults
        from harness.flight.config import LoopConfig

        return planner_for(equipage, LoopConfig())
    raise FlightConfigError("equipage", f"must be one of {EQUIPAGES}, got {equipage!r}")


def planner_for(equipage: str | Planner, config: LoopConfig) -> Planner:
    """The planner the loop flies for `equipage` with `config`'s settings for it."""
    if equipage == "local-level-wc":
        return LocalLevelAvoidance(config.planner_wc, config.fallback_volumes_wc_m,
                                   config.threat_hold_s, name="local-level-wc")
    if equipage == "mvp":
        return ResolverAvoidance(ModifiedVoltagePotential(config.mvp, config.mvp_mode))
    if equipage == "bands":
        return ResolverAvoidance(KinematicBands(config.bands))
    return make_planner(equipage, config.planner, config.fallback_volumes_m, config.threat_hold_s)


def sensor_range_for(planner: Planner, config: LoopConfig) -> float:
    """How far the loop's surveillance reaches for `planner` (unless the surveillance sets its
    own range): the planner's `sensor_range_m`, else the local-level planner's m * r."""
    own = getattr(planner, "sensor_range_m", None)
    return float(own) if isinstance(own, (int, float)) else config.planner.sensor_range_m

