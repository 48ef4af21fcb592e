"""The planner's terrain floor (PlannerConfig.min_height_m): descents below it cost C_max."""

from __future__ import annotations

import numpy as np
import pytest

from planner import PlannerConfig
from planner.core import LocalLevelPlanner
from planner.state import OwnshipState, Track

SPEED = 22.0


def _planner(min_height_m: float) -> LocalLevelPlanner:
    return LocalLevelPlanner(
        PlannerConfig(d_s=250.0, h_s=100.0, c_z=20.0, min_height_m=min_height_m)
    )


def _ownship(altitude_m: float) -> OwnshipState:
    return OwnshipState((0.0, 0.0, -altitude_m), 0.0, SPEED)


def _wall(altitude_m: float) -> list[Track]:
    """Three head-on intruders 20 m above the ownship: level and climbing ahead collide."""
    return [
        Track((n, e, -altitude_m - 20.0), (-SPEED, 0.0, 0.0), id=str(i))
        for i, (n, e) in enumerate(((1200.0, 0.0), (900.0, 300.0), (900.0, -300.0)))
    ]


def _plan_altitudes(min_height_m: float, altitude_m: float) -> np.ndarray:
    plan = _planner(min_height_m).plan(
        _ownship(altitude_m), _wall(altitude_m), (0.0, 0.0, -altitude_m), (4000.0, 0.0, -altitude_m)
    )
    return -plan.waypoints_ned[:, 2]


def test_descending_edges_below_the_floor_cost_c_max() -> None:
    planner = _planner(60.0)
    graph = planner.graph
    terms = planner.edge_cost_terms(
        _ownship(120.0), _wall(120.0), (0.0, 0.0, -120.0), (4000.0, 0.0, -120.0)
    )
    flight = graph.num_flight_edges
    end_altitude = 120.0 - graph.positions[graph.edges[:flight, 1], 2]
    descending = graph.positions[graph.edges[:flight, 1], 2] > 0.0
    blocked = descending & (end_altitude < 60.0)
    assert blocked.any() and (descending & ~blocked).any()
    # Blocked edges cost more than any path's collisions (3 levels, 3 intruders); the others
    # only their intruders' C_max each.
    floor = (
        terms.collision[:flight]
        - _planner(0.0)
        .edge_cost_terms(_ownship(120.0), _wall(120.0), (0.0, 0.0, -120.0), (4000.0, 0.0, -120.0))
        .collision[:flight]
    )
    assert np.array_equal(floor, np.where(blocked, planner.config.C_max * 3 * 4, 0.0))
    assert terms.hit[:flight][blocked].all()


def test_no_floor_by_default() -> None:
    planner = LocalLevelPlanner(PlannerConfig())
    terms = planner.edge_cost_terms(_ownship(10.0), [], (0.0, 0.0, -10.0), (4000.0, 0.0, -10.0))
    assert not terms.hit.any() and not terms.collision.any()


def test_the_floor_turns_a_descent_into_the_ground_away() -> None:
    assert _plan_altitudes(0.0, 90.0).min() == pytest.approx(40.0)  # it would descend to 40 m
    assert _plan_altitudes(60.0, 90.0).min() >= 60.0
    # Above the floor's reach the plan is unchanged.
    assert np.array_equal(_plan_altitudes(60.0, 120.0), _plan_altitudes(0.0, 120.0))
    assert _plan_altitudes(60.0, 120.0).min() == pytest.approx(70.0)


def test_below_the_floor_the_ownship_may_still_fly_level() -> None:
    plan = _planner(60.0).plan(_ownship(40.0), [], (0.0, 0.0, -40.0), (4000.0, 0.0, -40.0))
    assert plan.collision_free
    assert np.allclose(-plan.waypoints_ned[:, 2], 40.0)
