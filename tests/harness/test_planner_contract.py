"""The planner contract check over every registered equipage, and planners it must refuse."""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable, Sequence
from typing import Any

import pytest

from harness.flight.config import LoopConfig
from harness.flight.contract import (
    PlannerContractError,
    check_equipages,
    check_planner,
    scenario,
)
from harness.flight.planners import EQUIPAGES, LocalLevelAvoidance, Planner
from planner import Decision


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_registered_equipage_keeps_the_contract(seed: int) -> None:
    reports = check_equipages(seed=seed)
    assert tuple(reports) == EQUIPAGES
    assert reports["none"].plans == 0 and reports["none"].threats == 0
    # The scenario makes the planner plan and find threats: the checks above were exercised.
    flown = reports["local-level"]
    assert flown.updates == 60 and flown.plans >= 20 and flown.threats >= 20


def test_the_scenario_is_seeded() -> None:
    assert scenario(3) == scenario(3)
    assert scenario(3) != scenario(4)
    assert sum(not u.tracks for u in scenario(3)) >= 4  # the empty updates


class _Edited:
    """The loop's local-level planner with its decisions passed through `edit`."""

    name = "local-level"

    def __init__(self, edit: Callable[[Decision], Any]) -> None:
        self.inner = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=3.0)
        self.edit = edit

    def update(
        self, time_s: float, ownship: Any, tracks: Sequence[Any], w_s: Any, w_f: Any
    ) -> Any:
        return self.edit(self.inner.update(time_s, ownship, tracks, w_s, w_f))


def _with(**changes: Any) -> Callable[[Decision], Any]:
    return lambda d: dataclasses.replace(d, **changes) if d.waypoints_ned else d


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (_with(latency_s=None), "without recording its latency"),
        (_with(latency_s=-1.0), "latency_s must be"),
        (lambda d: d.waypoints_ned, "not a planner.Decision"),
        (lambda d: dataclasses.replace(d, threat_ids=list(d.threat_ids)), "threat_ids must"),
        (lambda d: dataclasses.replace(d, threat_ids=(*d.threat_ids, "ghost")), "name no track"),
        (lambda d: dataclasses.replace(d, threat_ids=tuple(int(i) for i in d.threat_ids)),
         "threat_ids must"),
        (_with(waypoints_ned=()), "waypoints_ned must"),
        (lambda d: dataclasses.replace(d, waypoints_ned=[*d.waypoints_ned])
         if d.waypoints_ned else d, "waypoints_ned must"),
        (lambda d: dataclasses.replace(d, waypoints_ned=tuple(w[:2] for w in d.waypoints_ned))
         if d.waypoints_ned else d, "waypoints_ned must"),
        (_with(waypoints_ned=((float("nan"), 0.0, -200.0),)), "waypoints_ned must"),
        (_with(collision_free=1), "collision_free must"),
    ],
)
def test_a_broken_decision_is_refused(edit: Callable[[Decision], Any], problem: str) -> None:
    with pytest.raises(PlannerContractError, match=problem) as info:
        check_planner(lambda: _Edited(edit))
    assert info.value.planner == "local-level"


def test_an_unseeded_planner_is_refused() -> None:
    # A planner that draws from the global random state plans differently each flight.
    def jitter(d: Decision) -> Decision:
        if d.waypoints_ned is None:
            return d
        (n, e, z), *rest = d.waypoints_ned
        return dataclasses.replace(d, waypoints_ned=((n + random.random(), e, z), *rest))

    with pytest.raises(PlannerContractError, match="not deterministic"):
        check_planner(lambda: _Edited(jitter))


def test_a_planner_that_keeps_state_across_instances_is_refused() -> None:
    flights: list[int] = []

    class Remembers:
        name = "remembers"

        def __init__(self) -> None:
            flights.append(1)
            self.flight = len(flights)

        def update(self, *args: Any) -> Decision:
            return Decision(threat_ids=()) if self.flight == 1 else Decision(collision_free=False)

    with pytest.raises(PlannerContractError, match="not deterministic"):
        check_planner(Remembers)


def test_a_nameless_planner_is_refused() -> None:
    class Nameless:
        def update(self, *args: Any) -> Decision:
            return Decision()

    with pytest.raises(PlannerContractError, match="name"):
        check_planner(Nameless)  # type: ignore[arg-type]


def test_a_plug_in_keeping_the_contract_passes() -> None:
    class Quiet:
        name = "quiet"

        def update(self, *args: Any) -> Decision:
            return Decision()

    factory: Callable[[], Planner] = Quiet
    assert check_planner(factory).plans == 0
