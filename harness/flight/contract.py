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
  latency values aside, which are wall time);
- leave the global random state alone (Python's `random` and numpy's legacy
  `numpy.random`): drawing from it would couple the planner to everything else in the
  process, and seeding it would change what others draw;
- answer within the surveillance period (median wall time of an update, 1 s at the loop's
  default 1 Hz);
- on updates with no tracks, from a fresh instance: name no threat and plan nothing;
- on an update with many tracks (30 about the ownship) and on a track at zero range
  (co-located with the ownship, at its velocity and closing head-on): answer as above,
  raising nothing.

A planner that raises breaks the contract here (the loop stores a "planner_error" row).
`check_planner(factory)` checks one; `check_equipage(name)` a registered one as the loop
builds it; `check_equipages()` every built-in.
"""

from __future__ import annotations

import math
import random
import statistics
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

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


MANY_TRACKS = 30
CHECKS = (
    "types",
    "determinism",
    "global random state",
    "latency",
    "no tracks",
    f"{MANY_TRACKS} tracks",
    "a track at zero range",
)


@dataclass(frozen=True)
class ContractReport:
    """What the check saw: updates fed, decisions that planned, that named a threat, the
    median and largest wall time of an update (ms) against the budget (ms)."""

    name: str
    updates: int
    plans: int
    threats: int
    latency_p50_ms: float = math.nan
    latency_max_ms: float = math.nan
    budget_ms: float = math.nan

    def summary(self) -> str:
        """One line: what was checked and what was seen."""
        return (
            f"{self.name}: contract kept ({', '.join(CHECKS)}): {self.updates} updates, "
            f"{self.plans} planned, {self.threats} named a threat; update wall time median "
            f"{self.latency_p50_ms:.3g} ms, max {self.latency_max_ms:.3g} ms (budget "
            f"{self.budget_ms:.4g} ms)"
        )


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
        starts.append(
            (
                distance * math.cos(bearing),
                distance * math.sin(bearing),
                ALTITUDE_DOWN_M + rng.uniform(-60.0, 60.0),
            )
        )
        velocities.append(
            (speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-2.0, 2.0))
        )
    p0, v = np.array(starts), np.array(velocities)
    out = []
    for k in range(updates):
        t = float(k)
        own = _own(t)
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
    factory: Callable[[], Planner],
    *,
    seed: int = 0,
    updates: int = 60,
    budget_s: float = 1.0,
) -> ContractReport:
    """Check the planners `factory` makes (one a flight); PlannerContractError naming the
    first problem. budget_s: the median wall time an update may take."""
    feed = scenario(seed, updates)
    first = factory()
    name = getattr(first, "name", None)
    if not isinstance(name, str) or not name:
        raise PlannerContractError(repr(first), f"name must be a non-empty str, got {name!r}")
    if not callable(getattr(first, "update", None)):
        raise PlannerContractError(name, "has no update method")
    with _global_random_state_kept(name):
        walls: list[float] = []
        decisions = _fly(first, name, feed, walls)
        again = _fly(factory(), name, feed)
        for update, a, b in zip(feed, decisions, again, strict=True):
            if _timeless(a) != _timeless(b):
                raise PlannerContractError(
                    name,
                    f"not deterministic: at t = {update.time_s:g} s a fresh instance fed "
                    f"the same updates decided {_timeless(b)} after {_timeless(a)}",
                )
        p50 = statistics.median(walls)
        if p50 > budget_s:
            raise PlannerContractError(
                name,
                f"too slow: an update takes {p50 * 1e3:.4g} ms "
                f"(median), over the budget of {budget_s * 1e3:.4g} ms "
                "(the surveillance period)",
            )
        for decision, update in zip(
            _fly(factory(), name, empty_scenario(), case="no tracks"), empty_scenario(), strict=True
        ):
            if decision.waypoints_ned is not None:
                raise PlannerContractError(
                    name,
                    f"no tracks: at t = {update.time_s:g} s it "
                    "planned an avoidance with no traffic",
                )
        _fly(factory(), name, crowded_scenario(seed), case=f"{MANY_TRACKS} tracks")
        _fly(factory(), name, zero_range_scenario(), case="a track at zero range")
    return ContractReport(
        name,
        len(feed),
        sum(d.waypoints_ned is not None for d in decisions),
        sum(bool(d.threat_ids) for d in decisions),
        p50 * 1e3,
        max(walls) * 1e3,
        budget_s * 1e3,
    )


def check_equipage(
    equipage: str, config: LoopConfig | None = None, *, seed: int = 0
) -> ContractReport:
    """check_planner for a registered equipage as the loop builds it from `config`, its
    latency budget the surveillance period."""
    cfg = config if config is not None else LoopConfig()
    budget = 1.0 / cfg.surveillance.rate_hz
    report = check_planner(partial(planner_for, equipage, cfg), seed=seed, budget_s=budget)
    if report.name != equipage:
        raise PlannerContractError(equipage, f"registered as {equipage!r}, named {report.name!r}")
    return report


def check_equipages(
    config: LoopConfig | None = None, *, seed: int = 0
) -> dict[str, ContractReport]:
    """check_equipage for every built-in equipage."""
    return {equipage: check_equipage(equipage, config, seed=seed) for equipage in EQUIPAGES}


@contextmanager
def _global_random_state_kept(name: str) -> Iterator[None]:
    """Refuse a planner that draws from or seeds the global random state (and put it back)."""
    py, legacy = random.getstate(), np.random.get_state()  # noqa: NPY002 - what it guards
    try:
        yield
        touched = [
            what
            for what, same in (
                ("Python's random", random.getstate() == py),
                ("numpy.random's legacy global state", _same_legacy(np.random.get_state(), legacy)),  # noqa: NPY002
            )
            if not same
        ]
        if touched:
            raise PlannerContractError(
                name,
                f"touched the global random state ({touched[0]}): "
                "draw from a generator of its own, seeded "
                "(numpy.random.default_rng(seed))",
            )
    finally:
        random.setstate(py)
        np.random.set_state(legacy)  # noqa: NPY002


def _same_legacy(a: Any, b: Any) -> bool:
    return bool(a[0] == b[0] and np.array_equal(a[1], b[1]) and tuple(a[2:]) == tuple(b[2:]))


def empty_scenario(updates: int = 10) -> list[_Update]:
    """Updates with no tracks: the ownship flying its leg alone."""
    return [_Update(float(k), _own(float(k)), ()) for k in range(updates)]


def crowded_scenario(seed: int, updates: int = 5) -> list[_Update]:
    """MANY_TRACKS intruders from 200 m to 3 km about the ownship, at random altitudes within
    100 m of its own, flying towards it."""
    rng = np.random.default_rng((seed, MANY_TRACKS))
    bearing = rng.uniform(-math.pi, math.pi, MANY_TRACKS)
    distance = rng.uniform(200.0, 3000.0, MANY_TRACKS)
    speed = rng.uniform(15.0, 45.0, MANY_TRACKS)
    up = rng.uniform(-100.0, 100.0, MANY_TRACKS)
    out = []
    for k in range(updates):
        t = float(k)
        own = _own(t)
        tracks = []
        for i in range(MANY_TRACKS):
            inward = bearing[i] + math.pi
            v = (speed[i] * math.cos(inward), speed[i] * math.sin(inward), 0.0)
            p = (
                distance[i] * math.cos(bearing[i]) + v[0] * t,
                distance[i] * math.sin(bearing[i]) + v[1] * t,
                ALTITUDE_DOWN_M + up[i],
            )
            tracks.append(Observation(str(i + 1), t, _vec(p), v))
        out.append(_Update(t, own, tuple(tracks)))
    return out


def zero_range_scenario(updates: int = 3) -> list[_Update]:
    """A track co-located with the ownship at its velocity, and one at its position closing
    head-on (range 0, and range rate 0 or -2 V)."""
    out = []
    for k in range(updates):
        t = float(k)
        own = _own(t)
        tracks = (
            Observation("1", t, own.position_ned, own.velocity_ned),
            Observation("2", t, own.position_ned, (-SPEED_MPS, 0.0, 0.0)),
        )
        out.append(_Update(t, own, tracks))
    return out


def _own(t: float) -> _Ownship:
    return _Ownship((SPEED_MPS * t, 0.0, ALTITUDE_DOWN_M), (SPEED_MPS, 0.0, 0.0), 0.0)


def _fly(
    planner: Planner,
    name: str,
    feed: Sequence[_Update],
    walls: list[float] | None = None,
    case: str = "",
) -> list[Decision]:
    seen: set[str] = set()
    out = []
    where = f"{case}: " if case else ""
    clock = time.perf_counter
    for update in feed:
        seen |= {o.id for o in update.tracks}
        start = clock()
        try:
            decision = planner.update(update.time_s, update.ownship, update.tracks, W_S, W_F)
        except Exception as exc:  # noqa: BLE001 - a planner that raises breaks the contract
            raise PlannerContractError(
                name, f"{where}at t = {update.time_s:g} s: raised {type(exc).__name__}: {exc}"
            ) from exc
        if walls is not None:
            walls.append(clock() - start)
        problem = _problem(decision, seen)
        if problem:
            raise PlannerContractError(name, f"{where}at t = {update.time_s:g} s: {problem}")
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
