"""CPA threat detection (spec section 7) against the paper's Table 1."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import OwnshipState, PlannerConfig, Track, detect_threats
from tests.planner.planner_scenarios import paper_situation

NO_BUFFER = PlannerConfig(threat_buffer_horizontal_m=0.0, threat_buffer_vertical_m=0.0)


def test_table_1_intruder_1() -> None:
    own, tracks = paper_situation(0.1)
    report = detect_threats(own, tracks, NO_BUFFER)
    # Paper Table 1 at t = 0.1 s: t_cpa 15.77 s, horizontal 25 m, vertical 25 m.
    assert report.t_cpa_s[0] == pytest.approx(15.77, abs=0.005)
    assert report.horizontal_miss_m[0] == pytest.approx(25.0, abs=1e-6)
    assert report.vertical_miss_m[0] == pytest.approx(25.0, abs=1e-6)
    assert report.is_threat[0]
    assert report.track_ids == (1, 2, 3)
    assert 1 in report.threat_ids and report.any
    # The spec: 65 m/s gives 16.04 s and 153 m for intruder 2 (just outside d_s = 152.4).
    assert report.t_cpa_s[1] == pytest.approx(16.04, abs=0.005)
    assert report.horizontal_miss_m[1] == pytest.approx(153.0, abs=0.05)
    assert report.vertical_miss_m[1] == pytest.approx(20.0, abs=1e-6)
    assert not report.is_threat[1]
    # Intruder 3 flies parallel at our speed: no relative motion, t_cpa 0, miss now.
    assert report.t_cpa_s[2] == 0.0
    assert report.horizontal_miss_m[2] == pytest.approx(math.hypot(25.0, 500.0))
    assert not report.is_threat[2]
    assert report.look_ahead_s == pytest.approx(3 * 500.0 / 22.0)


def test_default_buffer_makes_intruder_2_a_threat() -> None:
    own, tracks = paper_situation(0.1)
    np.testing.assert_array_equal(detect_threats(own, tracks).is_threat, [True, True, False])
    small = PlannerConfig(threat_buffer_horizontal_m=0.5, threat_buffer_vertical_m=0.0)
    np.testing.assert_array_equal(
        detect_threats(own, tracks, small).is_threat, [True, False, False]
    )
    # The vertical buffer: intruder 1 passes 25 m below; h_s / 2 = 30.5 m.
    tight = PlannerConfig(h_s=40.0, threat_buffer_vertical_m=0.0)
    assert not detect_threats(own, tracks, tight).is_threat[0]
    assert detect_threats(own, tracks, tight.replace(threat_buffer_vertical_m=6.0)).is_threat[0]


def test_diverging_and_far_tracks_are_not_threats() -> None:
    own = OwnshipState((0.0, 0.0, -100.0), math.pi / 2, 20.0)  # heading east
    tracks = [
        Track((0.0, -300.0, -100.0), (0.0, -10.0, 0.0), id="behind"),  # t_cpa < 0
        Track((0.0, 3000.0, -100.0), (0.0, -20.0, 0.0), id="late"),  # t_cpa 75 s > 45 s
        Track((0.0, 800.0, -160.0), (0.0, -20.0, 0.0), id="above"),  # vertical miss 60 m
        Track((100.0, 800.0, -100.0), (0.0, -20.0, 0.0), id="near"),  # threat
    ]
    report = detect_threats(own, tracks, NO_BUFFER.replace(r=300.0))
    assert report.t_cpa_s[0] < 0
    assert report.t_cpa_s[1] == pytest.approx(75.0)
    assert report.t_cpa_s[3] == pytest.approx(20.0)
    assert report.threat_ids == ("near",)
    assert detect_threats(own, tracks, NO_BUFFER, look_ahead_s=100.0).threat_ids == ("late", "near")
    # The vertical buffer reaches the one passing 60 m above.
    wide = NO_BUFFER.replace(r=300.0, threat_buffer_vertical_m=30.0)
    assert detect_threats(own, tracks, wide).threat_ids == ("above", "near")


def test_no_tracks() -> None:
    own, _ = paper_situation(0.0)
    report = detect_threats(own, [])
    assert len(report) == 0 and not report.any
