"""Plugins broken on purpose, for the tests."""

from __future__ import annotations

import random
from typing import Any

from planner import Decision


class LateCrash:
    """Keeps the contract over the check's minute of updates, then raises (a bug that shows
    late in a flight): each such flight is a planner_error row."""

    name = "late-crash"

    def update(self, time_s: float, *args: Any) -> Decision:
        if time_s >= 70.0:
            raise RuntimeError("late-crash gave up at t >= 70 s")
        return Decision()


class Garbage:
    """Answers a dict, not a planner.Decision."""

    name = "garbage"

    def update(self, time_s: float, *args: Any) -> Any:
        return {"waypoints": [[0, 0, 0]]}


class CoinFlip:
    """Avoids or not as a coin (the operating system's entropy) says: not deterministic."""

    name = "coin-flip"

    def __init__(self) -> None:
        self.coin = random.SystemRandom()

    def update(self, time_s: float, ownship: Any, tracks: Any, *args: Any) -> Decision:
        if tracks and self.coin.random() < 0.5:
            n, e, d = ownship.position_ned
            return Decision(
                threat_ids=(tracks[0].id,),
                waypoints_ned=((n + 500.0, e + 500.0, d),),
                latency_s=0.0,
            )
        return Decision()
