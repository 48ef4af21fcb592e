"""Property tests: the plan is least-cost (against scipy.sparse.csgraph and path enumeration),
and the swept collision check agrees with dense sampling of the edge interval."""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track

coordinate = st.floats(-2000.0, 2000.0, allow_nan=False)
speed = st.floats(-60.0, 60.0, allow_nan=False)
track = st.builds(
    lambda p, v, z, vz: Track((p[0], p[1], -200.0 + z), (v[0], v[1], vz)),
    st.tuples(coordinate, coordinate),
    st.tuples(speed, speed),
    st.floats(-80.0, 80.0),
    st.floats(-5.0, 5.0),
)
configs = st.builds(
    PlannerConfig,
    r=st.sampled_from([150.0, 300.0, 500.0]),
    m=st.integers(1, 4),
    k=st.sampled_from([1, 3, 5]),
    psi_d=st.floats(0.1, math.pi / 2),
    h_d=st.sampled_from([20.0, 50.0]),
    k1=st.sampled_from([0.0, 5e4]),
    c_L=st.floats(0.0, 2.0),
    c_R=st.floats(0.0, 2.0),
    intruder_velocity=st.sampled_from(["absolute", "relative"]),
    collision_check=st.sampled_from(["samples", "swept"]),
    search=st.sampled_from(["dijkstra", "scipy", "levels"]),
)
situation = st.tuples(
    configs,
    st.floats(-math.pi, math.pi),
    st.floats(12.0, 40.0),
    st.lists(track, max_size=6),
    st.tuples(coordinate, coordinate),
)

PLANNERS: dict[PlannerConfig, LocalLevelPlanner] = {}


def planner_for(cfg: PlannerConfig) -> LocalLevelPlanner:
    if cfg not in PLANNERS:
        PLANNERS[cfg] = LocalLevelPlanner(cfg)
    return PLANNERS[cfg]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(situation)
def test_plan_is_least_cost_against_scipy(case) -> None:  # type: ignore[no-untyped-def]
    cfg, heading, own_speed, tracks, goal = case
    own = OwnshipState((0.0, 0.0, -200.0), heading, own_speed)
    w_s, w_f = (0.0, 0.0, -200.0), (goal[0], goal[1], -200.0)
    planner = planner_for(cfg)
    edges, costs = planner.edge_costs(own, tracks, w_s, w_f)
    assert np.all(costs >= 0) and np.all(np.isfinite(costs))
    n = planner.graph.num_nodes
    # Zero-cost edges would vanish from a sparse matrix: shift every edge by the same amount
    # per level crossed (all paths cross m + 1 levels, so the argmin is unchanged).
    shift = 1.0
    matrix = scipy.sparse.csr_matrix((costs + shift, (edges[:, 0], edges[:, 1])), shape=(n, n))
    dist = scipy.sparse.csgraph.dijkstra(matrix, indices=0)
    best = dist[n - 1] - shift * (cfg.m + 1)
    plan = planner.plan(own, tracks, w_s, w_f)
    assert math.isclose(plan.cost, best, rel_tol=1e-9, abs_tol=1e-6)
    # The path is a real path of the graph and its edges sum to the cost.
    lookup = {(int(a), int(b)): i for i, (a, b) in enumerate(edges)}
    path_edges = [lookup[(a, b)] for a, b in itertools.pairwise(plan.node_path)]
    assert list(plan.edge_path) == path_edges
    assert math.isclose(float(costs[path_edges].sum()), plan.cost, rel_tol=1e-12)
    assert math.isclose(sum(plan.cost_terms.values()), plan.cost, rel_tol=1e-9, abs_tol=1e-6)
    assert len(plan.waypoints_ned) == cfg.m and plan.node_path[0] == 0
    assert plan.collision_free == (plan.cost_terms["collision"] == 0.0)


def all_paths(edges: np.ndarray, start: int, goal: int) -> list[list[int]]:
    out: dict[int, list[int]] = {}
    for i, (a, _) in enumerate(edges.tolist()):
        out.setdefault(a, []).append(i)
    paths: list[list[int]] = []
    stack = [(start, [])]
    while stack:
        node, path = stack.pop()
        if node == goal:
            paths.append(path)
            continue
        for e in out.get(node, []):
            stack.append((int(edges[e, 1]), [*path, e]))
    return paths


@settings(max_examples=60, deadline=None)
@given(st.lists(track, max_size=4), st.floats(-math.pi, math.pi), st.sampled_from([1, 2]))
def test_plan_is_least_cost_by_enumeration(tracks, heading, m) -> None:  # type: ignore[no-untyped-def]
    planner = planner_for(PlannerConfig(r=400.0, m=m))
    own = OwnshipState((0.0, 0.0, -200.0), heading, 22.0)
    w_s, w_f = (0.0, 0.0, -200.0), (2000.0, 500.0, -200.0)
    edges, costs = planner.edge_costs(own, tracks, w_s, w_f)
    totals = [float(costs[p].sum()) for p in all_paths(edges, 0, planner.graph.destination)]
    assert len(totals) == (5 if m == 1 else 3 + 3 + 5 + 3 + 3)  # out-degrees of level 1
    assert math.isclose(planner.plan(own, tracks, w_s, w_f).cost, min(totals), rel_tol=1e-12)


@settings(max_examples=150, deadline=None)
@given(track, st.floats(-math.pi, math.pi), st.floats(15.0, 35.0))
def test_swept_check_matches_dense_sampling(intruder, heading, own_speed) -> None:  # type: ignore[no-untyped-def]
    cfg = PlannerConfig(r=300.0, m=2, collision_check="swept")
    planner = planner_for(cfg)
    own = OwnshipState((0.0, 0.0, -200.0), heading, own_speed)
    terms = planner.edge_cost_terms(own, [intruder], (0.0, 0.0, -200.0), (900.0, 0.0, -200.0))
    graph = planner.graph
    flight = graph.num_flight_edges
    level_time = cfg.r / own_speed
    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    p0 = rot @ (np.array(intruder.position_ned) - (0.0, 0.0, -200.0))
    v = rot @ np.array(intruder.velocity_ned)
    frac = np.linspace(0.0, 1.0, 4001)
    margin = 0.5  # metres: cases this close to the boundary are left undecided
    for e in range(flight):
        a, b = graph.edges[e]
        t = (graph.levels[b] - 1 + frac) * level_time
        own_path = graph.positions[a] + np.outer(frac, graph.positions[b] - graph.positions[a])
        rel = own_path - (p0 + np.outer(t, v))
        horizontal = np.hypot(rel[:, 0], rel[:, 1])
        vertical = np.abs(rel[:, 2])
        clearly_in = np.any((horizontal < cfg.d_s - margin) & (vertical < cfg.h_s / 2 - margin))
        near = np.any((horizontal < cfg.d_s + margin) & (vertical < cfg.h_s / 2 + margin))
        if clearly_in:
            assert terms.hit[e], e
        elif not near:
            assert not terms.hit[e], e
