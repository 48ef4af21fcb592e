"""turn-right: while any track is within range_m horizontally and vertical_m vertically, fly
a course turned turn_deg to the right of the mission leg's (one waypoint leg_m ahead)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from harness.equipages import EquipageSpec
from planner import Decision


@dataclass(frozen=True)
class TurnRightSettings:
    range_m: float = 1200.0
    vertical_m: float = 150.0
    turn_deg: float = 60.0
    leg_m: float = 1500.0

    def __post_init__(self) -> None:
        for name in ("range_m", "vertical_m", "leg_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")


class TurnRight:
    name = "turn-right"

    def __init__(self, settings: TurnRightSettings | None = None) -> None:
        self.settings = settings or TurnRightSettings()

    def update(
        self,
        time_s: float,
        ownship: Any,
        tracks: Sequence[Any],
        w_s: tuple[float, float, float],
        w_f: tuple[float, float, float],
    ) -> Decision:
        start = time.perf_counter()
        s = self.settings
        n, e, d = ownship.position_ned
        threats = tuple(
            sorted(
                o.id
                for o in tracks
                if math.hypot(o.position_ned[0] - n, o.position_ned[1] - e) < s.range_m
                and abs(o.position_ned[2] - d) < s.vertical_m
            )
        )
        if not threats:
            return Decision()
        course = math.atan2(w_f[1] - w_s[1], w_f[0] - w_s[0]) + math.radians(s.turn_deg)
        point = (
            float(n + s.leg_m * math.cos(course)),
            float(e + s.leg_m * math.sin(course)),
            float(d),
        )
        return Decision(
            threat_ids=threats, waypoints_ned=(point,), latency_s=time.perf_counter() - start
        )


def build(settings: TurnRightSettings, loop: Any) -> TurnRight:
    return TurnRight(settings)


def sees(settings: TurnRightSettings) -> float:
    return settings.range_m + 500.0


def turn_right() -> EquipageSpec:
    return EquipageSpec(
        "turn-right",
        build,
        label="turn right from traffic within range_m",
        settings=TurnRightSettings,
        sensor_range=sees,
    )
