"""The planner's one error type for a setting or an input outside its domain."""

from __future__ import annotations


class PlannerInputError(ValueError):
    """A planner setting (PlannerConfig, the avoidance's hold and coasting times) or a cycle's
    input (ownship state, track, waypoint) outside its domain. ``field`` names it, ``problem``
    says what is wrong; the message is "field: problem"."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")
