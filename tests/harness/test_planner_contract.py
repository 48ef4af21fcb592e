"""The planner contract check over every registered equipage, and planners it must refuse."""

from __future__ import annotations

import dataclasses
import random
import re
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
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

    def update(self, time_s: float, ownship: Any, tracks: Sequence[Any], w_s: Any, w_f: Any) -> Any:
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
        (
            lambda d: dataclasses.replace(d, threat_ids=tuple(int(i) for i in d.threat_ids)),
            "threat_ids must",
        ),
        (_with(waypoints_ned=()), "waypoints_ned must"),
        (
            lambda d: (
                dataclasses.replace(d, waypoints_ned=[*d.waypoints_ned]) if d.waypoints_ned else d
            ),
            "waypoints_ned must",
        ),
        (
            lambda d: (
                dataclasses.replace(d, waypoints_ned=tuple(w[:2] for w in d.waypoints_ned))
                if d.waypoints_ned
                else d
            ),
            "waypoints_ned must",
        ),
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


class _Quiet:
    """Never avoids: keeps the contract (the cases below each break one part of it)."""

    name = "quiet"

    def update(
        self, time_s: float, ownship: Any, tracks: Sequence[Any], w_s: Any, w_f: Any
    ) -> Decision:
        return Decision()


def test_a_planner_touching_the_global_random_state_is_refused_and_it_is_put_back() -> None:
    class SeedsRandom(_Quiet):
        def update(self, *args: Any) -> Decision:
            random.seed(7)  # deterministic, but it moves everyone else's draws
            random.random()
            return Decision()

    class DrawsLegacyNumpy(_Quiet):
        def update(self, *args: Any) -> Decision:
            np.random.seed(7)  # noqa: NPY002 - what the check refuses
            np.random.random()  # noqa: NPY002
            return Decision()

    random.seed(3)
    before = random.random()
    random.seed(3)
    for planner, what in (
        (SeedsRandom, "Python's random"),
        (DrawsLegacyNumpy, "numpy.random's legacy global state"),
    ):
        with pytest.raises(
            PlannerContractError, match=re.escape(f"touched the global random state ({what})")
        ):
            check_planner(planner)
    assert random.random() == before  # the check left the state as it found it
    assert check_planner(_Quiet).plans == 0


def test_a_planner_slower_than_the_budget_is_refused() -> None:
    class Slow(_Quiet):
        def update(self, *args: Any) -> Decision:
            time.sleep(0.004)
            return Decision()

    with pytest.raises(
        PlannerContractError,
        match=r"too slow: an update takes [\d.]+ ms "
        r"\(median\), over the budget of 2 ms",
    ):
        check_planner(Slow, updates=5, budget_s=0.002)
    assert check_planner(Slow, updates=5, budget_s=0.5).latency_p50_ms >= 4.0


def test_a_planner_avoiding_nothing_is_refused() -> None:
    class AlwaysTurns(_Quiet):
        def update(self, time_s: float, ownship: Any, *args: Any) -> Decision:
            n, e, d = ownship.position_ned
            return Decision(waypoints_ned=((n + 500.0, e + 500.0, d),), latency_s=0.0)

    with pytest.raises(
        PlannerContractError, match="no tracks: at t = 0 s it planned an avoidance with no traffic"
    ):
        check_planner(AlwaysTurns)


@pytest.mark.parametrize(
    ("breaks_on", "case"),
    [
        (lambda tracks, own: len(tracks) > 20, "30 tracks"),
        (
            lambda tracks, own: any(t.position_ned == own.position_ned for t in tracks),
            "a track at zero range",
        ),
    ],
)
def test_a_planner_raising_on_crowds_or_zero_range_is_refused(
    breaks_on: Callable[[Sequence[Any], Any], bool], case: str
) -> None:
    class Fragile(_Quiet):
        def update(
            self, time_s: float, ownship: Any, tracks: Sequence[Any], *args: Any
        ) -> Decision:
            if breaks_on(tracks, ownship):
                raise ZeroDivisionError("float division by zero")
            return Decision()

    with pytest.raises(PlannerContractError) as info:
        check_planner(Fragile)
    assert info.value.problem == (
        f"{case}: at t = 0 s: raised ZeroDivisionError: float division by zero"
    )


def test_the_summary_says_what_was_checked_and_seen() -> None:
    report = check_equipages()["local-level"]
    line = report.summary()
    assert line.startswith(
        "local-level: contract kept (types, determinism, global random "
        "state, latency, no tracks, 30 tracks, a track at zero range): 60 "
        f"updates, {report.plans} planned, {report.threats} named a threat"
    )
    assert f"budget {report.budget_ms:.4g} ms" in line and report.budget_ms == 1000.0
    assert 0 < report.latency_p50_ms <= report.latency_max_ms
