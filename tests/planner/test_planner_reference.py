"""The planner's edge costs and plans against the plain per-edge reference (planner_reference).

Random situations (ownship heading and speed, 0-5 intruders within 2 km of it horizontally
and 80 m vertically, so that many edges meet a collision volume, with any velocity, random
mission leg) and random options and graph sizes; the vectorised planner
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
offset = st.tuples(st.floats(-2000.0, 2000.0), st.floats(-2000.0, 2000.0), st.floats(-80.0, 80.0))
track = st.tuples(offset, st.tuples(speed, speed, vspeed))

options = st.fixed_dictionaries(
    {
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
    }
)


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
    own_pos: tuple[float, float, float],
    heading: float,
    own_speed: float,
    tracks: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
    w_s: tuple[float, float, float],
    w_f: tuple[float, float, float],
    opts: dict[str, object],
) -> None:
    cfg = PlannerConfig().replace(**opts)
    planner = LocalLevelPlanner(cfg)
    own = OwnshipState(own_pos, heading, own_speed)
    intruders = [Track(np.add(own_pos, p), v, id=i) for i, (p, v) in enumerate(tracks)]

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


@settings(max_examples=60, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi, allow_nan=False),
    edge_pick=st.floats(0.0, 1.0, exclude_max=True),
    bearing=st.floats(-math.pi, math.pi, allow_nan=False),
    horizontal=st.sampled_from((0.99, 1.01, 0.5)),
    vertical=st.sampled_from((0.98, 1.02, 0.0, -0.98, -1.02)),
    opts=options,
)
def test_collision_volume_boundary(
    heading: float,
    edge_pick: float,
    bearing: float,
    horizontal: float,
    vertical: float,
    opts: dict[str, object],
) -> None:
    """An intruder moving with the ownship along one edge keeps a constant offset from it over
    that edge: 1 % inside or outside the cylinder's radius, 2 % inside or outside its half
    height. The reference must charge C_max exactly when inside, and the planner agree."""
    cfg = PlannerConfig().replace(**opts)
    planner = LocalLevelPlanner(cfg)
    graph = planner.graph
    own_pos, speed_mps = (100.0, -50.0, -200.0), 22.0
    own = OwnshipState(own_pos, heading, speed_mps)
    edge = int(edge_pick * graph.num_flight_edges)
    a, b = graph.edges[edge]
    start = graph.positions[a]
    delta = graph.positions[b] - start
    step = delta if cfg.sample_spacing == "fraction" else delta / np.linalg.norm(delta) * cfg.r
    level_time = cfg.r / speed_mps
    t0 = (graph.levels[b] - 1) * level_time
    vel_local = step / level_time
    gap = np.array(
        [
            horizontal * cfg.d_s * math.cos(bearing),
            horizontal * cfg.d_s * math.sin(bearing),
            vertical * cfg.h_s / 2,
        ]
    )
    pos_local = start - vel_local * t0 - gap  # sample - intruder = gap all along the edge
    c, s = math.cos(heading), math.sin(heading)

    def to_ned(v: np.ndarray) -> tuple[float, float, float]:
        return (c * v[0] - s * v[1], s * v[0] + c * v[1], float(v[2]))

    vel_track = vel_local.copy()
    if cfg.intruder_velocity == "relative":
        vel_track[0] += speed_mps  # the planner subtracts the ownship's velocity
    intruder = Track(np.add(own_pos, to_ned(pos_local)), to_ned(vel_track), id="x")
    # A mission leg off the graph's nodes (see test_deviation_on_the_leg for why).
    w_s, w_f = (0.0, 300.0, -200.0), (1500.0, 300.0, -200.0)
    expected = reference_edge_costs(graph, cfg, own, [intruder], w_s, w_f)
    alone = reference_edge_costs(graph, cfg, own, [], w_s, w_f)
    inside = horizontal < 1.0 and abs(vertical) < 1.0
    # The intruder adds C_max (when inside) and a threat term under 1 % of it.
    assert (expected[edge] - alone[edge] >= cfg.C_max) == inside
    _, costs = planner.edge_costs(own, [intruder], w_s, w_f)
    np.testing.assert_allclose(costs, expected, rtol=RTOL, atol=0.0)


def test_deviation_on_the_leg() -> None:
    """Flying along the mission leg (the usual case), the straight-ahead nodes lie on it up to
    rounding (~1e-13 m after the frame change); their deviation should be that small too."""
    planner = LocalLevelPlanner(PlannerConfig())
    heading = 0.25
    own = OwnshipState((100.0, -50.0, -200.0), heading, 22.0)
    w_s = own.position_ned
    w_f = (100.0 + 1500.0 * math.cos(heading), -50.0 + 1500.0 * math.sin(heading), -200.0)
    _, costs = planner.edge_costs(own, [], w_s, w_f)
    expected = reference_edge_costs(planner.graph, planner.config, own, [], w_s, w_f)
    # atol one nanometre: costs that are rounding noise (~1e-13 m, e.g. a level-m node on
    # w_f) differ between any two implementations; the expanded form was off by ~1e-5 m.
    np.testing.assert_allclose(costs, expected, rtol=RTOL, atol=1e-9)
