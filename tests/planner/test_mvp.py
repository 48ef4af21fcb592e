"""planner.mvp: the Modified Voltage Potential resolution (Eby 1994)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from planner import PlannerInputError, Track
from planner.mvp import ModifiedVoltagePotential, mvp_velocity_change
from planner.resolution import ResolutionConfig

R, H = 700.0, 90.0


@dataclass(frozen=True)
class Own:
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    course_rad: float


def test_miss_pushed_to_the_volume_edge() -> None:
    # Intruder 2000 m north, 100 m east, head-on at 30 m/s; ownship north at 20 m/s: CPA at
    # 40 s, miss 100 m east. The change moves the ownship (R - 100) m west over those 40 s.
    rel = np.array([[2000.0, 100.0, 0.0]])
    dv_h, dv_z, t = mvp_velocity_change(
        rel, np.array([[-30.0, 0.0, 0.0]]), np.array([20.0, 0.0, 0.0]), 0.0, R, H, 60.0
    )
    assert t[0] == pytest.approx(40.0)
    np.testing.assert_allclose(dv_h[0], [0.0, -(R - 100.0) / 40.0], atol=1e-12)
    # co-altitude: climb by H over the 40 s (NED, negative)
    assert dv_z[0] == pytest.approx(-H / 40.0)


def test_exact_head_on_moves_right_and_a_clear_miss_needs_nothing() -> None:
    own = np.array([0.0, 20.0, 0.0])  # flying east: right is south
    dv_h, _, _ = mvp_velocity_change(
        np.array([[0.0, 2000.0, 0.0]]), np.array([[0.0, -30.0, 0.0]]), own, math.pi / 2, R, H, 60.0
    )
    assert dv_h[0, 0] > 0.0 or dv_h[0, 0] < 0.0  # a horizontal move exists
    assert dv_h[0, 0] == pytest.approx(-R / 40.0)  # to the south: the ownship's right
    dv_h, dv_z, _ = mvp_velocity_change(
        np.array([[2000.0, 0.0, -200.0]]),
        np.array([[-30.0, 0.0, 0.0]]),
        np.array([20.0, 0.0, 0.0]),
        0.0,
        R,
        H,
        60.0,
    )
    assert dv_z[0] == 0.0  # 200 m above: vertically clear


def test_update_resolves_holds_and_releases() -> None:
    cfg = ResolutionConfig(protected_horizontal_m=R, protected_vertical_m=H, threat_hold_s=3.0)
    mvp = ModifiedVoltagePotential(cfg, mode="horizontal")
    own = Own((0.0, 0.0, -200.0), (20.0, 0.0, 0.0), 0.0)
    w_s, w_f = (0.0, 0.0, -200.0), (5000.0, 0.0, -200.0)
    intruder = Track((2000.0, 100.0, -200.0), (-30.0, 0.0, 0.0), id="a", time_s=0.0)
    d = mvp.update(0.0, own, [intruder], w_s, w_f)
    assert d.threat_ids == ("a",) and d.waypoints_ned is not None and d.latency_s is not None
    first = d.waypoints_ned[0]
    assert first[1] < -50.0  # turned west, away from the intruder's side
    assert first[2] == pytest.approx(-200.0)  # horizontal mode: level
    # Far behind and diverging: released once the hold has run out.
    gone = Track((-5000.0, 0.0, -200.0), (-30.0, 0.0, 0.0), id="a", time_s=10.0)
    assert mvp.update(10.0, own, [gone], w_s, w_f).waypoints_ned is None


def test_vertical_mode_climbs_and_bad_mode_refused() -> None:
    cfg = ResolutionConfig(protected_horizontal_m=R, protected_vertical_m=H)
    mvp = ModifiedVoltagePotential(cfg, mode="vertical")
    own = Own((0.0, 0.0, -200.0), (20.0, 0.0, 0.0), 0.0)
    d = mvp.update(
        0.0,
        own,
        [Track((2000.0, 0.0, -190.0), (-30.0, 0.0, 0.0), id="a")],
        (0.0, 0.0, -200.0),
        (5000.0, 0.0, -200.0),
    )
    assert d.waypoints_ned is not None
    assert d.waypoints_ned[0][1] == pytest.approx(0.0, abs=1e-9)  # straight on
    assert d.waypoints_ned[0][2] < -200.0 - 50.0  # climbs (intruder slightly below)
    with pytest.raises(PlannerInputError, match="mode"):
        ModifiedVoltagePotential(cfg, mode="sideways")
