"""Whole planning cycles: straight path when alone, avoidance of a head-on intruder, right of
way, the paper's scenario, the frame round trip, and bad input."""

from __future__ import annotations

import math
import re
from typing import get_args

import numpy as np
import pytest

from planner import (
    LocalFrame,
    LocalLevelPlanner,
    OwnshipState,
    PlannerConfig,
    PlannerInputError,
    Track,
)
from planner.config import OPTIONS
from tests.planner.planner_scenarios import paper_situation

OWN = OwnshipState((0.0, 0.0, -200.0), 0.0, 22.0)
W_S, W_F = (0.0, 0.0, -200.0), (3000.0, 0.0, -200.0)


def fly(
    start: np.ndarray,
    waypoints: np.ndarray,
    times_s: np.ndarray | None,
    speed_mps: float,
    t_s: np.ndarray,
) -> np.ndarray:
    """Positions at t_s along start -> waypoints: at constant speed, or (times_s given)
    reaching waypoint i at times_s[i]; then holding the last leg's velocity."""
    points = np.vstack([start, waypoints])
    legs = np.diff(points, axis=0)
    if times_s is None:
        times_s = np.cumsum(np.linalg.norm(legs, axis=1)) / speed_mps
    knots = np.concatenate([[0.0], times_s])
    out = np.empty((t_s.size, 3))
    for axis in range(3):
        out[:, axis] = np.interp(t_s, knots, points[:, axis])
    after = t_s > knots[-1]
    velocity = legs[-1] / (knots[-1] - knots[-2])
    out[after] = points[-1] + np.outer(t_s[after] - knots[-1], velocity)
    return out


def enters_volume(own: np.ndarray, intruder: np.ndarray, cfg: PlannerConfig) -> bool:
    rel = own - intruder
    horizontal = np.hypot(rel[:, 0], rel[:, 1])
    return bool(np.any((horizontal <= cfg.d_s) & (np.abs(rel[:, 2]) <= cfg.h_s / 2)))


def test_no_intruder_flies_straight_to_the_waypoint() -> None:
    planner = LocalLevelPlanner()
    for heading in (0.0, 1.0, -2.5):
        own = OwnshipState((100.0, -50.0, -300.0), heading, 25.0)
        direction = np.array([math.cos(heading), math.sin(heading), 0.0])
        w_f = np.array(own.position_ned) + 4000.0 * direction
        plan = planner.plan(own, [], own.position_ned, w_f)
        expected = np.array(own.position_ned) + np.outer([500.0, 1000.0, 1500.0], direction)
        np.testing.assert_allclose(plan.waypoints_ned, expected, atol=1e-9)
        np.testing.assert_allclose(plan.times_s, [20.0, 40.0, 60.0])
        assert plan.collision_free
        g = planner.graph
        assert plan.node_path == (
            0,
            g.horizontal_node(1, 0),
            g.horizontal_node(2, 0),
            g.horizontal_node(3, 0),
            g.destination,
        )
        assert plan.cost == pytest.approx(1500.0 + 2500.0)
        assert plan.cost_terms["length"] == pytest.approx(1500.0)
        assert plan.cost_terms["destination"] == pytest.approx(2500.0)


@pytest.mark.parametrize(
    ("check", "r"),
    [("swept", 500.0), ("swept", 300.0), ("swept", 250.0), ("swept", 200.0), ("samples", 250.0)],
)
@pytest.mark.parametrize("range_m", [900.0, 1200.0, 1700.0])
def test_head_on_forces_a_maneuver_that_stays_clear(check: str, r: float, range_m: float) -> None:
    cfg = PlannerConfig(r=r, collision_check=check)
    planner = LocalLevelPlanner(cfg)
    intruder = Track((range_m, 0.0, -200.0), (-41.0, 0.0, 0.0), id="head-on")
    straight = planner.plan(OWN, [], W_S, W_F)
    plan = planner.plan(OWN, [intruder], W_S, W_F)
    assert plan.collision_free
    assert plan.node_path != straight.node_path
    t_s = np.arange(0.0, 120.0, 0.02)
    intruder_path = np.array(intruder.position_ned) + np.outer(t_s, intruder.velocity_ned)
    start = np.array(OWN.position_ned)
    # The unavoided straight flight does enter the volume.
    assert enters_volume(fly(start, straight.waypoints_ned, None, 22.0, t_s), intruder_path, cfg)
    # The plan, flown at constant speed, and on the planner's own clock (level l at l T).
    own_path = fly(start, plan.waypoints_ned, None, 22.0, t_s)
    assert not enters_volume(own_path, intruder_path, cfg)
    timed = fly(start, plan.waypoints_ned, plan.times_s, 22.0, t_s)
    assert not enters_volume(timed, intruder_path, cfg)


def test_three_samples_step_over_a_fast_head_on() -> None:
    """Why collision_check defaults to "swept": on the paper's graph the samples are 7.6 s
    apart and this pair closes 480 m between two of them, so E12 as printed sees no hit.
    The threat term is switched off to look at the collision check alone."""
    intruder = Track((1200.0, 0.0, -200.0), (-41.0, 0.0, 0.0), id="head-on")
    t_s = np.arange(0.0, 70.0, 0.02)
    intruder_path = np.array(intruder.position_ned) + np.outer(t_s, intruder.velocity_ned)
    for check, collides in (("samples", True), ("swept", False)):
        cfg = PlannerConfig(collision_check=check, k1=0.0)
        plan = LocalLevelPlanner(cfg).plan(OWN, [intruder], W_S, W_F)
        assert plan.collision_free  # as far as the check can tell
        own_path = fly(np.array(OWN.position_ned), plan.waypoints_ned, None, 22.0, t_s)
        assert enters_volume(own_path, intruder_path, cfg) == collides


def test_right_of_way_turns_right_in_a_symmetric_head_on() -> None:
    intruder = Track((1200.0, 0.0, -200.0), (-41.0, 0.0, 0.0), id="head-on")
    right = LocalLevelPlanner(PlannerConfig(c_L=1.0, c_R=0.5)).plan(OWN, [intruder], W_S, W_F)
    first = right.waypoints_local[0]
    assert first[1] > 0.0 and first[2] == 0.0  # east of the nose, level
    assert right.waypoints_ned[0][1] > 0.0
    # The mirror preference turns left: the test can fail.
    left = LocalLevelPlanner(PlannerConfig(c_L=0.5, c_R=1.0)).plan(OWN, [intruder], W_S, W_F)
    assert left.waypoints_local[0][1] < 0.0
    np.testing.assert_allclose(left.waypoints_local[:, 1], -right.waypoints_local[:, 1], atol=1e-9)


def test_paper_scenario_plan() -> None:
    own, tracks = paper_situation(0.1)
    planner = LocalLevelPlanner()
    plan = planner.plan(own, tracks, (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0))
    assert plan.collision_free
    assert plan.waypoints_ned.shape == (3, 3)
    assert plan.node_path[0] == 0 and plan.node_path[-1] == planner.graph.destination
    edges, costs = planner.edge_costs(own, tracks, (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0))
    assert plan.cost == pytest.approx(costs[list(plan.edge_path)].sum())
    assert sum(plan.cost_terms.values()) == pytest.approx(plan.cost)
    for a, b, e in zip(plan.node_path[:-1], plan.node_path[1:], plan.edge_path, strict=True):
        assert tuple(edges[e]) == (a, b)
    t_s = np.arange(0.0, 70.0, 0.02)
    own_path = fly(np.array(own.position_ned), plan.waypoints_ned, None, 22.0, t_s)
    for track in tracks:
        path = np.array(track.position_ned) + np.outer(t_s, track.velocity_ned)
        assert not enters_volume(own_path, path, planner.config)


def test_collision_unavoidable_is_reported_not_hidden() -> None:
    # Intruders parked on every level-1 node: every path hits; the plan says so.
    cfg = PlannerConfig()
    planner = LocalLevelPlanner(cfg)
    graph = planner.graph
    level1 = graph.positions[graph.levels == 1]
    tracks = [Track(p + (0.0, 0.0, -200.0), (0.0, 0.0, 0.0), id=i) for i, p in enumerate(level1)]
    plan = planner.plan(OWN, tracks, W_S, W_F)
    assert not plan.collision_free
    assert plan.cost_terms["collision"] >= cfg.C_max


def test_frame_round_trip_and_axes() -> None:
    frame = LocalFrame((10.0, 20.0, -30.0), math.pi / 2)  # heading east
    np.testing.assert_allclose(frame.to_local([10.0, 120.0, -30.0]), [100.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        frame.to_local([-90.0, 20.0, -40.0]), [0.0, 100.0, -10.0], atol=1e-12
    )
    rng = np.random.default_rng(3)
    points = rng.normal(size=(20, 3)) * 1000
    np.testing.assert_allclose(frame.to_ned(frame.to_local(points)), points, atol=1e-9)
    np.testing.assert_allclose(frame.vectors_to_local([0.0, 5.0, 1.0]), [5.0, 0.0, 1.0], atol=1e-12)


def test_all_searches_and_a_fresh_planner_agree() -> None:
    own, tracks = paper_situation(5.0)
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    plans = [
        LocalLevelPlanner(PlannerConfig(search=s)).plan(own, tracks, w_s, w_f)
        for s in ("dijkstra", "scipy", "levels")
    ]
    for plan in plans[1:]:
        assert plan.node_path == plans[0].node_path
        assert plan.cost == pytest.approx(plans[0].cost, rel=1e-12)
    planner = LocalLevelPlanner()
    graph = planner.graph
    first = planner.plan(own, tracks, w_s, w_f)
    again = planner.plan(own, tracks, w_s, w_f)
    assert first.node_path == again.node_path and first.cost == again.cost
    assert planner.graph is graph  # built once, reused every cycle


def test_config_helpers() -> None:
    cfg = PlannerConfig(r=250.0, m=4)
    assert cfg.sensor_range_m == 1000.0
    assert cfg.look_ahead_s(20.0) == pytest.approx(50.0)
    assert cfg.level_time_s(25.0) == pytest.approx(10.0)
    data = cfg.to_dict()
    assert data["r"] == 250.0 and data["intruder_velocity"] == "absolute"
    assert PlannerConfig(**data) == cfg
    assert LocalLevelPlanner.name == "local-level"
    with pytest.raises(Exception):  # noqa: B017 - frozen
        cfg.r = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: OwnshipState((math.nan, 0.0, 0.0), 0.0, 22.0), "ownship.position_ned[0]"),
        (lambda: OwnshipState((0.0, 0.0, 0.0), math.inf, 22.0), "ownship.heading_rad"),
        (lambda: OwnshipState((0.0, 0.0, 0.0), 0.0, 0.0), "ownship.speed_mps"),
        (lambda: OwnshipState((0.0, 0.0, 0.0), 0.0, -3.0), "ownship.speed_mps"),
        (lambda: OwnshipState((0.0, 0.0), 0.0, 22.0), "ownship.position_ned"),
        (
            lambda: Track((0.0, 0.0, 0.0), (1.0, math.nan, 0.0), id="b"),
            "track['b'].velocity_ned[1]",
        ),
        (lambda: Track((0.0, math.nan, 0.0), (1.0, 0.0, 0.0), id=7), "track[7].position_ned[1]"),
        (lambda: PlannerConfig(k=2), "k"),
        (lambda: PlannerConfig(m=0), "m"),
        (lambda: PlannerConfig(psi_d=0.0), "psi_d"),
        (lambda: PlannerConfig(psi_d=2.0), "psi_d"),
        (lambda: PlannerConfig(d_s=math.nan), "d_s"),
        (lambda: PlannerConfig(k1=-1.0), "k1"),
        (lambda: PlannerConfig(intruder_velocity="sideways"), "intruder_velocity"),  # type: ignore[arg-type]
        (lambda: LocalLevelPlanner().plan(OWN, [], W_S, (math.nan, 0.0, 0.0)), "w_f[0]"),
        (lambda: LocalLevelPlanner().plan(OWN, [], (0.0, 0.0), W_F), "w_s"),
    ],
)
def test_bad_input_names_the_field(build: object, field: str) -> None:
    with pytest.raises(PlannerInputError, match=r"^" + re.escape(field) + ": ") as info:
        build()  # type: ignore[operator]
    assert info.value.field == field


def test_an_option_refuses_what_its_type_does_not_list() -> None:
    # The allowed values come from the Literal types; every one of them is accepted.
    with pytest.raises(PlannerInputError) as info:
        PlannerConfig(intruder_velocity="sideways")  # type: ignore[arg-type]
    assert str(info.value) == "intruder_velocity: must be one of absolute, relative; got 'sideways'"
    with pytest.raises(PlannerInputError, match="must be one of dijkstra, scipy, levels; got"):
        PlannerConfig(search="astar")  # type: ignore[arg-type]
    assert set(OPTIONS) == {
        "intruder_velocity",
        "sample_spacing",
        "deviation_node",
        "destination_cost",
        "maneuver_direction",
        "collision_check",
        "search",
    }
    for name, kind in OPTIONS.items():
        for value in get_args(kind):
            assert getattr(PlannerConfig(**{name: value}), name) == value
