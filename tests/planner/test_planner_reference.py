"""The planner's edge costs and plans against the plain per-edge reference (planner_reference).

Random situations (ownship heading and speed, 0-5 intruders anywhere within 2.5 km with any
velocity, random mission leg) and random options and graph sizes; the vectorised planner
must give every edge the reference's cost (rtol 1e-9) and the same least-cost path.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track
from tests.planner.planner_reference import reference_edge_costs, reference_search

RTOL = 1e-9

coord = st.floats(-2500.0, 2500.0, allow_nan=False)
alt = st.floats(-400.0, 0.0, allow_nan=False)
speed = st.floats(-70.0, 70.0, allow_nan=False)
vspeed = st.floats(-10.0, 10.0, allow_nan=False)
point = st.tuples(coord, coord, alt)
track = st.tuples(point, st.tuples(speed, speed, vspeed))

options = st.fixed_dictionaries({
    "intruder_velocity": st.sampled_from(("absolute", "relative")),
    "sample_spacing": st.sampled_from(("fraction", "fixed")),
    "deviation_node": st.sampled_from(("end", "start")),
    "destination_cost": st.sampled_from(("distance", "zero")),
    "maneuver_direction": st.sampled_from(("unit", "raw")),
    "collision_check": st.sampled_from(("samples", "swept")),
    "r": st.sampled_from((250.0, 500.0, 800.0)),
    "m": st.integers(1, 4),
    "k": st.sampled_from((1, 3, 5)),
    "psi_d": st.sampled_from((math.pi / 8, math.pi / 4, math.pi / 2)),
    "samples_per_edge": st.integers(1, 4),
    "search": st.sampled_from(("dijkstra", "scipy", "levels")),
})


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    own_pos=point,
    heading=st.floats(-math.pi, math.pi, allow_nan=False),
    own_speed=st.floats(12.0, 40.0, allow_nan=False),
    tracks=st.lists(track, min_size=0, max_size=5),
    w_s=point,
    w_f=point,
    opts=options,
)
def test_edge_costs_and_plan_match_reference(
    own_pos: tuple[float, float, float], heading: float, own_speed: float,
    tracks: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
    w_s: tuple[float, float, float], w_f: tuple[float, float, float], opts: dict[str, object],
) -> None:
    cfg = PlannerConfig().replace(**opts)
    planner = LocalLevelPlanner(cfg)
    own = OwnshipState(own_pos, heading, own_speed)
    intruders = [Track(p, v, id=i) for i, (p, v) in enumerate(tracks)]

    edges, costs = planner.edge_costs(own, intruders, w_s, w_f)
    np.testing.assert_array_equal(edges, planner.graph.edges)
    expected = reference_edge_costs(planner.graph, cfg, own, intruders, w_s, w_f)
    np.testing.assert_allclose(costs, expected, rtol=RTOL, atol=0.0)

    plan = planner.plan(own, intruders, w_s, w_f)
    path, cost = reference_search(planner.graph, expected)
    assert math.isclose(plan.cost, cost, rel_tol=RTOL)
    if list(plan.node_path) != path:
        # Only a tie may pick another path: it must cost the same by the reference's costs.
        index = {(a, b): i for i, (a, b) in enumerate(edges.tolist())}
        steps = zip(plan.node_path[:-1], plan.node_path[1:], strict=True)
        other = sum(expected[index[step]] for step in steps)
        assert math.isclose(other, cost, rel_tol=RTOL), (plan.node_path, path)


def test_reference_sees_the_paper_collision() -> None:
    """The reference is not vacuous: at the paper's start the straight path through the
    head-on intruder costs C_max more than the planned one, and the planner agrees."""
    cfg = PlannerConfig()
    planner = LocalLevelPlanner(cfg)
    own = OwnshipState((0.0, 0.0, -200.0), 0.0, 22.0)
    tracks = [Track((1000.0, 25.0, -225.0), (-41.0, 0.0, 0.0), id=1)]
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    expected = reference_edge_costs(planner.graph, cfg, own, tracks, w_s, w_f)
    assert max(expected) >= cfg.C_max
    path, cost = reference_search(planner.graph, expected)
    assert cost < cfg.C_max
    assert list(planner.plan(own, tracks, w_s, w_f).node_path) == path
