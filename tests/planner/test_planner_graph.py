"""The maneuver graph (E1-E3): node counts, the paper's level-1 nodes, edge structure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import ManeuverGraph, PlannerInputError

PAPER = dict(r=500.0, m=3, k=3, psi_d=math.pi / 4, h_d=50.0)


def test_node_count_k3_m3_is_39() -> None:
    graph = ManeuverGraph(**PAPER)
    assert graph.num_nodes == 39
    assert graph.level_sizes() == [5, 11, 21]


def test_node_count_k3_m4_is_78() -> None:
    graph = ManeuverGraph(**{**PAPER, "m": 4})
    assert graph.num_nodes == 78
    assert graph.level_sizes() == [5, 11, 21, 39]
    assert graph.positions.shape == (78, 3)


def test_paper_level_one_nodes() -> None:
    graph = ManeuverGraph(**PAPER)
    a = 500.0 * math.sqrt(0.5)
    expected = {
        graph.horizontal_node(1, -1): (a, -a, 0.0),
        graph.horizontal_node(1, 0): (500.0, 0.0, 0.0),
        graph.horizontal_node(1, 1): (a, a, 0.0),
        graph.vertical_node(1, 1): (500.0, 0.0, -50.0),
        graph.vertical_node(1, -1): (500.0, 0.0, 50.0),
    }
    for node, position in expected.items():
        np.testing.assert_allclose(graph.positions[node], position, atol=1e-9)
    assert abs(a - 353.55) < 0.01
    starts = graph.edges[graph.edges[:, 0] == 0, 1]
    assert sorted(starts.tolist()) == sorted(expected)
    np.testing.assert_array_equal(graph.positions[0], (0.0, 0.0, 0.0))
    assert graph.start == 0 and graph.destination == graph.num_nodes - 1


def test_edges_follow_the_rules_for_level_two() -> None:
    graph = ManeuverGraph(**PAPER)
    out = {int(a): set() for a in range(graph.num_nodes)}
    for a, b in graph.edges.tolist():
        out[a].add(b)
    h, v = graph.horizontal_node, graph.vertical_node
    assert out[h(1, 1)] == {h(2, 1), h(2, 2), h(2, 3)}
    assert out[h(1, 0)] == {h(2, -1), h(2, 0), h(2, 1), v(2, 1), v(2, -1)}
    assert out[v(1, 1)] == {h(2, 0), v(2, 1), v(2, 2)}
    assert out[v(2, -2)] == {v(3, -1), v(3, -2), v(3, -3)}
    # Level 2 headings are psi_d / 2 apart; node j = 3 at 3 pi / 8 on the 1000 m ring.
    np.testing.assert_allclose(
        graph.positions[h(2, 3)],
        (1000 * math.cos(3 * math.pi / 8), 1000 * math.sin(3 * math.pi / 8), 0.0),
        atol=1e-9,
    )
    np.testing.assert_allclose(graph.positions[v(3, 3)], (1500.0, 0.0, -150.0))


@pytest.mark.parametrize("k", [1, 3, 5, 7])
@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_structure_for_any_odd_k_and_m(k: int, m: int) -> None:
    graph = ManeuverGraph(r=200.0, m=m, k=k, psi_d=0.3, h_d=20.0)
    q = (k - 1) // 2
    sizes = [2 * q * (2**level - 1) + 1 + 2 * level for level in range(1, m + 1)]
    assert graph.level_sizes() == sizes
    assert graph.num_nodes == 2 + sum(sizes)
    src, dst = graph.edges[:, 0], graph.edges[:, 1]
    # Every edge goes one level forward; edges sorted by source; no duplicates.
    assert np.all(graph.levels[dst] == graph.levels[src] + 1)
    assert np.all(np.diff(src) >= 0)
    assert len({tuple(e) for e in graph.edges.tolist()}) == graph.num_edges
    # Every real node is reachable from the start and reaches the destination.
    assert set(dst.tolist()) == set(range(1, graph.num_nodes))
    assert set(src.tolist()) == set(range(graph.num_nodes - 1))
    # Out-degree: k (+2 for the centre) for horizontal nodes below level m, 3 for vertical.
    degree = np.bincount(src, minlength=graph.num_nodes)
    below = graph.levels < m
    horizontal = (graph.kinds == 0) & below & (graph.levels > 0)
    centre = horizontal & (graph.offsets == 0)
    assert np.all(degree[horizontal & ~centre] == k)
    assert np.all(degree[centre] == k + 2)
    assert np.all(degree[(graph.kinds != 0) & below] == 3)
    assert degree[0] == k + 2
    assert np.all(degree[graph.levels == m] == 1)
    ring = np.hypot(graph.positions[1:-1, 0], graph.positions[1:-1, 1])
    horizontal_all = graph.kinds[1:-1] == 0
    np.testing.assert_allclose(ring[horizontal_all], 200.0 * graph.levels[1:-1][horizontal_all])


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"k": 4}, "k"),
        ({"k": 0}, "k"),
        ({"m": 0}, "m"),
        ({"m": 2.0}, "m"),
        ({"psi_d": 0.0}, "psi_d"),
        ({"psi_d": math.pi / 2 + 1e-6}, "psi_d"),
        ({"psi_d": -0.1}, "psi_d"),
        ({"psi_d": math.nan}, "psi_d"),
        ({"r": 0.0}, "r"),
        ({"r": math.inf}, "r"),
        ({"h_d": -1.0}, "h_d"),
    ],
)
def test_bad_parameters_name_the_field(changes: dict[str, float], field: str) -> None:
    with pytest.raises(PlannerInputError, match=rf"^{field}:") as info:
        ManeuverGraph(**{**PAPER, **changes})
    assert info.value.field == field


def test_psi_d_of_exactly_pi_over_2_is_allowed() -> None:
    assert ManeuverGraph(**{**PAPER, "psi_d": math.pi / 2}).num_nodes == 39
