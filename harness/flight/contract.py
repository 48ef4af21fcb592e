"""The planner contract, checked (as Gymnasium's check_env checks an environment).

Every planner the loop flies (harness.flight.planners.Planner) must, at each update of a
seeded open-loop scenario of head-on, crossing and random intruders seen through noisy,
late, dropping tracks:

- return a `planner.Decision`: threat_ids a tuple of str, each the id of a track it was
  given; waypoints_ned None or a non-empty tuple of (north, east, down) tuples of finite
  floats; latency_s None or a finite float >= 0; collision_free a bool;
- record its latency when it plans: latency_s is set whenever waypoints_ned is (the loop
  counts planning cycles and their latency from it);
- be deterministic: a fresh instance fed the same updates gives the same decisions (the
  latency values aside, which are wall time).

`check_planner(factory)` checks one; `check_equipages()` every registered equipage.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from harness.flight.config import LoopConfig
from harness.flight.planners import EQUIPAGES, Planner, planner_for
from harness.flight.surveillance import Observation
from planner import Decision

Vec3 = tuple[float, float, float]

SPEED_MPS = 22.0
ALTITUDE_DOWN_M = -200.0
W_S: Vec3 = (0.0, 0.0, ALTITUDE_DOWN_M)
W_F: Vec3 = (3000.0, 0.0, ALTITUDE_DOWN_M)


class PlannerContractError(AssertionError):
    """A planner broke the contract: ``planner`` names it, ``problem`` says how."""

    def __init__(self, planner: str, problem: str) -> None:
        self.planner = planner
        self.problem = problem
        super().__init__(f"{planner}: {problem}")


@dataclass(frozen=True)
class ContractReport:
    """What the check saw: updates fed, decisions that planned, that named a threat."""

    name: str
    updates: int
    plans: int
    threats: int


@dataclass(frozen=True)
class _Ownship:
    position_ned: Vec3
    velocity_ned: Vec3
    course_rad: float


@dataclass(frozen=True)
class _Update:
    time_s: float
    ownship: _Ownship
    tracks: tuple[Observation, ...]


def scenario(seed: int, updates: int = 60) -> list[_Update]:
    """The updates the check feeds: the ownship flying north along W_S -> W_F at 22 m/s, one
    intruder head-on, one crossing from the right, one to three anywhere within 1.5 km;
    tracks at 1 Hz with 5 m / 0.5 m/s noise, up to 0.5 s late, 20 % dropout; every 15th
    update empty. The same seed gives the same updates."""
    rng = np.random.default_rng(seed)
    starts = [
        (rng.uniform(1000.0, 1400.0), rng.normal(0.0, 30.0), ALTITUDE_DOWN_M + rng.normal(0, 10)),
        (rng.uniform(500.0, 900.0), rng.uniform(700.0, 1000.0), ALTITUDE_DOWN_M),
    ]
    velocities = [(-rng.uniform(25.0, 45.0), 0.0, 0.0), (0.0, -rng.uniform(20.0, 40.0), 0.0)]
    for _ in range(int(rng.integers(1, 4))):
        bearing, heading = rng.uniform(-math.pi, math.pi, 2)
        distance, speed = rng.uniform(300.0, 1500.0), rng.uniform(15.0, 50.0)
        starts.append((distance * math.cos(bearing), distance * math.sin(bearing),
                       ALTITUDE_DOWN_M + rng.uniform(-60.0, 60.0)))
        velocities.append((speed * math.cos(heading), speed * math.sin(heading),
                           rng.uniform(-2.0, 2.0)))
    p0, v = np.array(starts), np.array(velocities)
    out = []
    for k in range(updates):
        t = float(k)
        own = _Ownship((SPEED_MPS * t, 0.0, ALTITUDE_DOWN_M), (SPEED_MPS, 0.0, 0.0), 0.0)
        late = rng.uniform(0.0, 0.5, len(p0))
        kept = (rng.random(len(p0)) >= 0.2) & (k % 15 != 14)
        pos = p0 + v * (t - late)[:, None] + rng.normal(0.0, 5.0, p0.shape)
        vel = v + rng.normal(0.0, 0.5, v.shape)
        tracks = tuple(
            Observation(str(i + 1), t - float(late[i]), _vec(pos[i]), _vec(vel[i]))
            for i in range(len(p0))
            if kept[i]
        )
        out.append(_Update(t, own, tracks))
    return out


def check_planner(
    factory: Callable[[], Planner], *, seed: int = 0, updates: int = 60
) -> ContractReport:
    """Check the planners `factory` makes (one a flight); PlannerContractError on a breach."""
    feed = scenario(seed, updates)
    first = factory()
    name = getattr(first, "name", None)
    if not isinstance(name, str) or not name:
        raise PlannerContractError(repr(first), f"name must be a non-empty str, got {name!r}")
    decisions = _fly(first, name, feed)
    again = _fly(factory(), name, feed)
    for update, a, b in zip(feed, decisions, again, strict=True):
        if _timeless(a) != _timeless(b):
            raise PlannerContractError(
                name, f"not deterministic: at t = {update.time_s:g} s a fresh instance fed the "
                f"same updates decided {_timeless(b)} after {_timeless(a)}"
            )
    return ContractReport(
        name,
        len(feed),
        sum(d.waypoints_ned is not None for d in decisions),
        sum(bool(d.threat_ids) for d in decisions),
    )


def check_equipages(
    config: LoopConfig | None = None, *, seed: int = 0
) -> dict[str, ContractReport]:
    """check_planner for every registered equipage, as the loop builds it from `config`."""
    cfg = config if config is not None else LoopConfig()
    reports = {}
    for equipage in EQUIPAGES:
        report = check_planner(partial(planner_for, equipage, cfg), seed=seed)
        if report.name != equipage:
            raise PlannerContractError(equipage, f"registered as {equipage!r}, named "
                                                 f"{report.name!r}")
        reports[equipage] = report
    return reports


def _fly(planner: Planner, name: str, feed: Sequence[_Update]) -> list[Decision]:
    seen: set[str] = set()
    out = []
    for update in feed:
        seen |= {o.id for o in update.tracks}
        decision = planner.update(update.time_s, update.ownship, update.tracks, W_S, W_F)
        problem = _problem(decision, seen)
        if problem:
            raise PlannerContractError(name, f"at t = {update.time_s:g} s: {problem}")
        out.append(decision)
    return out


def _problem(d: object, seen: set[str]) -> str:
    """What is wrong with a decision ("" when nothing is)."""
    if not isinstance(d, Decision):
        return f"returned a {type(d).__name__}, not a planner.Decision"
    ids = d.threat_ids
    if not isinstance(ids, tuple) or not all(isinstance(i, str) for i in ids):
        return f"threat_ids must be a tuple of str, got {ids!r}"
    if not set(ids) <= seen:
        return f"threat_ids {sorted(set(ids) - seen)} name no track it was given"
    w = d.waypoints_ned
    if w is not None and not (isinstance(w, tuple) and w and all(_is_point(p) for p in w)):
        return f"waypoints_ned must be None or a non-empty tuple of 3 finite floats, got {w!r}"
    lat = d.latency_s
    if lat is not None and not (isinstance(lat, float) and math.isfinite(lat) and lat >= 0):
        return f"latency_s must be None or a finite float >= 0, got {lat!r}"
    if w is not None and lat is None:
        return "planned (waypoints_ned set) without recording its latency (latency_s None)"
    if not isinstance(d.collision_free, bool):
        return f"collision_free must be a bool, got {d.collision_free!r}"
    return ""


def _is_point(p: object) -> bool:
    return (
        isinstance(p, tuple)
        and len(p) == 3
        and all(isinstance(x, float) and math.isfinite(x) for x in p)
    )


def _timeless(d: Decision) -> Decision:
    """The decision without its wall time (only whether it has one)."""
    return replace(d, latency_s=None if d.latency_s is None else 0.0)


def _vec(v: Sequence[float]) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))
