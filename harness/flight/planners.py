"""The equipages the loop can fly, behind one protocol, picked by name.

A planner sees, at each surveillance update, the ownship's state, the tracks and the mission
leg it is on (w_s -> w_f), and answers with a `planner.Decision`. The avoidance logic itself
is `planner.Avoidance`; `LocalLevelAvoidance` only hands it the surveillance observations
as planner tracks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from harness.flight.errors import FlightConfigError
from harness.flight.surveillance import Observation
from planner import Avoidance, Decision, PlannerConfig, Track
from planner.avoidance import COAST_S, OwnshipMotion, Vec3

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig

EQUIPAGES = ("none", "local-level")  # the names make_planner knows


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
    ) -> None:
        self.avoidance = Avoidance(config, fallback_volumes_m, threat_hold_s, coast_s)

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        planner_tracks = [
            Track(o.position_ned, o.velocity_ned, id=o.id, time_s=o.time_s) for o in tracks
        ]
        return self.avoidance.update(time_s, ownship, planner_tracks, w_s, w_f)


def make_planner(
    equipage: str | Planner,
    config: PlannerConfig | None = None,
    fallback_volumes_m: Sequence[tuple[float, float]] = (),
    threat_hold_s: float = 0.0,
    coast_s: float = COAST_S,
) -> Planner:
    """The planner of an equipage named in EQUIPAGES, or a Planner as it is."""
    if not isinstance(equipage, str):
        return equipage
    if equipage == "none":
        return NoAvoidance()
    if equipage == "local-level":
        return LocalLevelAvoidance(config, fallback_volumes_m, threat_hold_s, coast_s)
    raise FlightConfigError("equipage", f"must be one of {EQUIPAGES}, got {equipage!r}")


def planner_for(equipage: str | Planner, config: LoopConfig) -> Planner:
    """The planner the loop flies for `equipage` with `config`'s planner settings."""
    return make_planner(equipage, config.planner, config.fallback_volumes_m, config.threat_hold_s)
