"""planner.bands: kinematic heading and vertical-rate bands."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from planner import Track
from planner.bands import KinematicBands, project_turns
from planner.resolution import GRAVITY_MPS2, ResolutionConfig


@dataclass(frozen=True)
class Own:
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    course_rad: float


def test_projection_turns_at_the_bank_limit_then_flies_straight() -> None:
    v = 22.0
    rate = GRAVITY_MPS2 * math.tan(math.radians(30.0)) / v
    radius = v / rate
    turn_s = (math.pi / 2) / rate
    t = np.array([0.0, turn_s, turn_s + 10.0])
    out = project_turns(0.0, v, np.array([0.0, math.pi / 2, -math.pi / 2]), rate, t)
    np.testing.assert_allclose(out[0, :, 0], v * t)  # straight on
    np.testing.assert_allclose(out[0, :, 1], 0.0, atol=1e-12)
    # a quarter circle to the right (east): radius north, radius east, then 10 s east
    np.testing.assert_allclose(out[1, 1], [radius, radius], rtol=1e-9)
    np.testing.assert_allclose(out[1, 2], [radius, radius + 10 * v], rtol=1e-9)
    np.testing.assert_allclose(out[2, 2], [radius, -radius - 10 * v], rtol=1e-9)


def _bands(**kw: float) -> KinematicBands:
    return KinematicBands(
        ResolutionConfig(protected_horizontal_m=700.0, protected_vertical_m=90.0, **kw)
    )


def test_no_conflict_no_resolution() -> None:
    own = Own((0.0, 0.0, -200.0), (22.0, 0.0, 0.0), 0.0)
    far = Track((0.0, 3000.0, -200.0), (0.0, 30.0, 0.0), id="x")
    d = _bands().update(0.0, own, [far], (0.0, 0.0, -200.0), (5000.0, 0.0, -200.0))
    assert d.waypoints_ned is None and d.threat_ids == ()


def test_head_on_gets_the_nearest_conflict_free_candidate() -> None:
    own = Own((0.0, 0.0, -200.0), (22.0, 0.0, 0.0), 0.0)
    intruder = Track((2000.0, 0.0, -200.0), (-30.0, 0.0, 0.0), id="x")
    bands = _bands(vertical_cost_rad=math.pi)  # turning preferred over climbing
    d = bands.update(0.0, own, [intruder], (0.0, 0.0, -200.0), (5000.0, 0.0, -200.0))
    assert d.threat_ids == ("x",) and d.collision_free and d.waypoints_ned is not None
    n, e, down = d.waypoints_ned[0]
    course = math.atan2(e, n)
    assert 0.0 < abs(course) < math.radians(90.0)
    assert down == pytest.approx(-200.0)
    # the chosen course, projected, stays out of the protected volume; 5 deg nearer does not
    rate = GRAVITY_MPS2 * math.tan(math.radians(30.0)) / 22.0
    t = bands.times
    for c, clear in ((course, True), (course - math.copysign(math.radians(5), course), False)):
        own_h = project_turns(0.0, 22.0, np.array([c]), rate, t)[0]
        intr = np.array([2000.0, 0.0]) + np.array([-30.0, 0.0]) * t[:, None]
        assert bool(np.hypot(*(intr - own_h).T).min() >= 700.0) is clear
    # farther out and with climbing cheap, it climbs straight on instead
    farther = Track((2500.0, 0.0, -200.0), (-30.0, 0.0, 0.0), id="x")
    d = _bands(vertical_cost_rad=0.0).update(
        0.0, own, [farther], (0.0, 0.0, -200.0), (5000.0, 0.0, -200.0)
    )
    assert d.waypoints_ned is not None
    assert d.waypoints_ned[0][1] == pytest.approx(0.0, abs=1e-6)
    assert d.waypoints_ned[0][2] < -300.0
