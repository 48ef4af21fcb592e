"""A planner plug-in that breaks: for tests of planner failures as results."""

from __future__ import annotations

from harness.flight.planners import Decision


class Failing:
    """A planner (anything with update()) that breaks at its third update."""

    name = "failing"

    def __init__(self) -> None:
        self.calls = 0

    def update(
        self, time_s: float, ownship: object, tracks: object, w_s: object, w_f: object
    ) -> Decision:
        self.calls += 1
        if self.calls == 3:
            raise RuntimeError("planner broke")
        return Decision()
