"""Each cost term (E4, E8, E12-E21) against values worked out by hand on a small graph.

The graph: r = 100 m, m = 1, k = 3, psi_d = pi/2, h_d = 10 m. Nodes: 0 start, 1 (0, -100, 0),
2 (100, 0, 0), 3 (0, 100, 0), 4 climb (100, 0, -10), 5 descend (100, 0, 10), 6 destination.
Edges 0..4: 0 -> 1..5; edges 5..9: 1..5 -> 6. Ownship at the NED origin heading north
(local = NED) at 10 m/s, so T = 10 s and the samples are at 10/3, 20/3, 10 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track

SMALL = dict(
    r=100.0,
    m=1,
    k=3,
    psi_d=math.pi / 2,
    h_d=10.0,
    d_s=20.0,
    h_s=10.0,
    k1=1000.0,
    k2=0.5,
    k3=10.0,
    c_L=2.0,
    c_R=1.0,
    c_z=4.0,
    C_max=1.0e6,
    collision_check="samples",
)
OWN = OwnshipState((0.0, 0.0, 0.0), 0.0, 10.0)
W_S, W_F = (0.0, 0.0, 0.0), (200.0, 0.0, 0.0)
LEFT, STRAIGHT, RIGHT, CLIMB, DESCEND = range(5)
# Crosses ahead: at (50, 20), (50, 10), (50, 0) at the three sample instants.
CROSSER = Track((50.0, 30.0, 0.0), (0.0, -3.0, 0.0), id="x")


def terms(tracks: list[Track], **changes: object):  # type: ignore[no-untyped-def]
    planner = LocalLevelPlanner(PlannerConfig(**{**SMALL, **changes}))
    edges = planner.graph.edges.tolist()
    assert edges[:5] == [[0, 1], [0, 2], [0, 3], [0, 4], [0, 5]]
    assert edges[5:] == [[1, 6], [2, 6], [3, 6], [4, 6], [5, 6]]
    return planner.edge_cost_terms(OWN, tracks, W_S, W_F)


def test_length_e4() -> None:
    t = terms([])
    np.testing.assert_allclose(
        t.length, [100, 100, 100, 100.498756, 100.498756, 0, 0, 0, 0, 0], rtol=1e-7
    )


def test_maneuver_e19_e20() -> None:
    t = terms([])
    # Left: u = (0, -1, 0): c_L = 2; right: c_R = 1; climb/descend: c_z u_z^2 = 4 * 100/10100.
    np.testing.assert_allclose(t.maneuver[:5], [2.0, 0.0, 1.0, 0.0396040, 0.0396040], rtol=1e-6)
    raw = terms([], maneuver_direction="raw")
    np.testing.assert_allclose(raw.maneuver[:5], [2e4, 0.0, 1e4, 400.0, 400.0])


def test_deviation_e17_e18() -> None:
    t = terms([])
    # End nodes vs the leg (0,0,0)-(200,0,0): 100, 0, 100, 10, 10 m.
    np.testing.assert_allclose(t.deviation[:5], [100.0, 0.0, 100.0, 10.0, 10.0])
    assert np.all(terms([], deviation_node="start").deviation == 0.0)
    # Beyond the leg's end the distance is to w_f: node 2 vs leg (0,0,0)-(50,0,0) is 50 m.
    planner = LocalLevelPlanner(PlannerConfig(**SMALL))
    short = planner.edge_cost_terms(OWN, [], W_S, (50.0, 0.0, 0.0))
    assert short.deviation[STRAIGHT] == pytest.approx(50.0)
    # Behind w_s the distance is to w_s: leg (150,0,0)-(200,0,0), node 1 (0,-100,0).
    behind = planner.edge_cost_terms(OWN, [], (150.0, 0.0, 0.0), W_F)
    assert behind.deviation[LEFT] == pytest.approx(math.hypot(150.0, 100.0))


def test_deviation_with_a_degenerate_leg() -> None:
    planner = LocalLevelPlanner(PlannerConfig(**SMALL))
    for w_f in ((30.0, 40.0, 0.0), (30.0, 40.0 + 1e-300, 0.0)):
        t = planner.edge_cost_terms(OWN, [], (30.0, 40.0, 0.0), w_f)
        # End node 2 (100, 0, 0): |(70, -40, 0)|; node 3 (0, 100, 0): |(-30, 60, 0)|.
        assert t.deviation[STRAIGHT] == pytest.approx(math.hypot(70.0, 40.0))
        assert t.deviation[RIGHT] == pytest.approx(math.hypot(30.0, 60.0))
        assert np.all(np.isfinite(t.total))


def test_destination() -> None:
    t = terms([])
    np.testing.assert_allclose(
        t.destination[5:], [223.606798, 100.0, 223.606798, 100.498756, 100.498756], rtol=1e-7
    )
    assert np.all(t.destination[:5] == 0.0)
    assert np.all(terms([], destination_cost="zero").destination == 0.0)


def test_threat_e14_e15() -> None:
    t = terms([CROSSER])
    # Straight samples (33.3, 0), (66.7, 0), (100, 0) vs (50, 20), (50, 10), (50, 0):
    # 1/26.0342 + 1/19.4365 + 1/50.
    assert t.threat[STRAIGHT] == pytest.approx(0.0384111 + 0.0514496 + 0.02, rel=1e-5)
    # Right samples (0, 33.3), (0, 66.7), (0, 100): 1/51.7470 + 1/75.5719 + 1/111.803.
    assert t.threat[RIGHT] == pytest.approx(0.0193248 + 0.0132324 + 0.0089443, rel=1e-5)
    assert np.all(t.threat[5:] == 0.0)
    # Two copies of the intruder: the sum over intruders doubles it.
    assert terms([CROSSER, CROSSER]).threat[RIGHT] == pytest.approx(2 * t.threat[RIGHT])


def test_threat_with_relative_velocity() -> None:
    t = terms([CROSSER], intruder_velocity="relative")
    # v - v_own = (-10, -3, 0): intruder at (16.7, 20), (-16.7, 10), (-50, 0):
    # 1/26.0342 + 1/83.9311 + 1/150.
    assert t.threat[STRAIGHT] == pytest.approx(0.0384111 + 0.0119145 + 0.0066667, rel=1e-5)


def test_collision_e12_e13() -> None:
    t = terms([CROSSER])
    # The straight edge's second sample is 19.44 m < d_s = 20 m from the intruder, level.
    np.testing.assert_array_equal(t.collision[:5], [0.0, 1e6, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(t.hit[:5], [False, True, False, False, False])
    # Climbing: the second sample is 6.67 m up, inside h_s / 2 = 5? No: 6.67 > 5, no hit.
    assert t.collision[CLIMB] == 0.0
    # Two intruders on the same edge: C_max each.
    assert terms([CROSSER, CROSSER]).collision[STRAIGHT] == 2e6
    # Total (E21): straight = 100 + 1e6 + k1 * 0.1098607 + 0 + 0.
    assert t.total[STRAIGHT] == pytest.approx(100 + 1e6 + 1000 * 0.1098607, rel=1e-7)
    # Right: 100 + k1 * C_th + k2 * 100 + k3 * c_R.
    assert t.total[RIGHT] == pytest.approx(100 + 1000 * 0.0415015 + 50 + 10, rel=1e-6)
    assert t.total[5 + STRAIGHT] == pytest.approx(100.0)


def test_swept_check_catches_what_the_samples_step_over() -> None:
    # 1 m up, crosses x = 50 at t = 5 s, between the samples: 37.3 m away at each of them.
    fast = Track((50.0, 100.0, -1.0), (0.0, -20.0, 0.0), id="fast")
    assert terms([fast]).collision[STRAIGHT] == 0.0
    swept = terms([fast], collision_check="swept")
    # At t = 5 s the straight edge is 1 m, the climb edge (z = -5) 4 m, the descend edge
    # (z = +5) 6 m from it vertically (h_s / 2 = 5): straight and climb hit; the turns are
    # 50 m off horizontally at best.
    np.testing.assert_array_equal(swept.hit[:5], [False, True, False, True, False])
    assert swept.collision[STRAIGHT] == 1e6
    # 16 m up, it passes over the volume: no hit.
    high = Track((50.0, 100.0, -16.0), (0.0, -20.0, 0.0), id="high")
    assert not terms([high], collision_check="swept").hit.any()
    # Crossing at t = 2 s (x = 50 then behind the ownship at 20 m): no hit on any edge;
    # crossing x = 50 just as the ownship gets there, 17 m ahead of it, is a hit.
    early = Track((50.0, 60.0, 0.0), (0.0, -30.0, 0.0), id="early")
    assert not terms([early], collision_check="swept").hit[STRAIGHT]
    ahead = Track((67.0, 100.0, 0.0), (0.0, -20.0, 0.0), id="ahead")
    assert terms([ahead], collision_check="swept").hit[STRAIGHT]


def test_fixed_spacing_samples_step_r_over_3() -> None:
    # Fixed spacing: samples r/3 apart along the unit direction (E9 literal). The climb edge
    # is 100.5 m long, so the third sample falls short of its end node.
    far = Track((1000.0, 0.0, 0.0), (0.0, 0.0, 0.0), id="far")
    frac = terms([far])
    fixed = terms([far], sample_spacing="fixed")
    assert fixed.threat[STRAIGHT] == pytest.approx(frac.threat[STRAIGHT])
    u = np.array([100.0, 0.0, -10.0]) / math.hypot(100.0, 10.0)
    points = [q * 100.0 / 3 * u for q in (1, 2, 3)]
    expected = sum(1.0 / np.linalg.norm(np.array([1000.0, 0, 0]) - p) for p in points)
    assert fixed.threat[CLIMB] == pytest.approx(expected, rel=1e-12)
    assert fixed.threat[CLIMB] != pytest.approx(frac.threat[CLIMB], rel=1e-9)
