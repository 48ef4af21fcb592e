"""Closed-form intruder motion: arcs, rate limits, sequences; the nominal ownship mission."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from encounters import IntruderSpec, Maneuver, OwnshipSpec


def spec(*maneuvers: Maneuver, speed: float = 22.0, heading: float = 0.0, climb: float = 0.0):
    return IntruderSpec("i", "small-uas", (100.0, -50.0, -200.0), heading, speed, climb, maneuvers)


def test_straight_line_is_constant_velocity() -> None:
    s = spec(speed=30.0, heading=math.radians(60.0), climb=2.0)
    t = np.array([0.0, 1.0, 17.5, 100.0])
    pos, vel = s.states_at(t)
    v = np.array([30 * math.cos(math.radians(60)), 30 * math.sin(math.radians(60)), -2.0])
    np.testing.assert_allclose(pos, np.array([100.0, -50.0, -200.0]) + t[:, None] * v, atol=1e-9)
    np.testing.assert_allclose(vel, np.tile(v, (4, 1)), atol=1e-12)


def test_right_turn_is_an_arc_of_radius_v_over_omega() -> None:
    omega = math.radians(3.0)
    s = spec(Maneuver(10.0, turn_rate_rad_s=omega, target_heading_rad=math.radians(90.0)))
    radius = 22.0 / omega
    t = np.linspace(10.0, 40.0, 61)  # the 90 deg turn takes 30 s
    pos, vel = s.states_at(t)
    centre = np.array([100.0 + 220.0, -50.0 + radius])  # to the right of a northbound start
    np.testing.assert_allclose(np.hypot(*(pos[:, :2] - centre).T), radius, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(vel[:, 0], vel[:, 1]), 22.0, rtol=1e-12)
    heading = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    np.testing.assert_allclose(heading, omega * (t - 10.0), atol=1e-12)
    after, vel_after = s.states_at([40.0, 60.0])
    np.testing.assert_allclose(vel_after, [[0.0, 22.0, 0.0]] * 2, atol=1e-12)
    np.testing.assert_allclose(after[1] - after[0], [0.0, 440.0, 0.0], atol=1e-9)


def test_left_turn_goes_left_the_long_way_if_asked() -> None:
    # From north, a LEFT turn to heading 90 deg (east) sweeps 270 deg through west and south.
    omega = -math.radians(6.0)
    s = spec(Maneuver(0.0, turn_rate_rad_s=omega, target_heading_rad=math.radians(90.0)))
    _, vel = s.states_at([15.0, 44.999, 45.0, 50.0])
    np.testing.assert_allclose(vel[0], [0.0, -22.0, 0.0], atol=1e-9)  # after 90 deg: west
    np.testing.assert_allclose(vel[2:], [[0.0, 22.0, 0.0]] * 2, atol=1e-9)


def test_climb_is_rate_limited_and_levels_at_the_target() -> None:
    s = spec(Maneuver(5.0, vertical_speed_mps=2.5, target_altitude_m=250.0), climb=-1.0)
    t = np.linspace(0.0, 60.0, 601)
    pos, vel = s.states_at(t)
    alt, climb = -pos[:, 2], -vel[:, 2]
    assert np.all(np.abs(climb) <= 2.5 + 1e-12)
    # descending at 1 m/s for 5 s to 195 m, then 55 m up at 2.5 m/s: level from t = 27 s
    np.testing.assert_allclose(alt[t <= 5.0], 200.0 - t[t <= 5.0], atol=1e-9)
    mid = (t > 5.0) & (t < 27.0)
    np.testing.assert_allclose(alt[mid], 195.0 + 2.5 * (t[mid] - 5.0), atol=1e-9)
    np.testing.assert_allclose(alt[t >= 27.0], 250.0, atol=1e-9)
    assert np.all(climb[t >= 27.0] == 0.0)


def test_descent_to_a_lower_altitude_uses_the_rate_downwards() -> None:
    s = spec(Maneuver(0.0, vertical_speed_mps=4.0, target_altitude_m=100.0))
    pos, vel = s.states_at([10.0, 25.0, 30.0])
    np.testing.assert_allclose(-pos[:, 2], [160.0, 100.0, 100.0], atol=1e-9)
    np.testing.assert_allclose(-vel[:, 2], [-4.0, 0.0, 0.0])


def test_speed_change_at_an_acceleration() -> None:
    s = spec(Maneuver(10.0, acceleration_mps2=2.0, target_speed_mps=32.0))
    pos, vel = s.states_at([0.0, 10.0, 12.5, 15.0, 20.0])
    np.testing.assert_allclose(vel[:, 0], [22.0, 22.0, 27.0, 32.0, 32.0])
    # 220 m in 10 s, then 22*5 + 5^2 = 135 m accelerating, then 160 m at 32 m/s
    np.testing.assert_allclose(pos[:, 0] - 100.0, [0.0, 220.0, 220 + 61.25, 355.0, 515.0])


def test_a_later_maneuver_takes_over_its_channel_only() -> None:
    turn = Maneuver(0.0, turn_rate_rad_s=math.radians(2.0), target_heading_rad=math.radians(180))
    climb = Maneuver(0.0, vertical_speed_mps=1.0, target_altitude_m=300.0)
    stop = Maneuver(20.0, turn_rate_rad_s=math.radians(-5.0), target_heading_rad=0.0)
    s = spec(turn, climb, stop)
    _, vel = s.states_at([19.0, 21.0, 28.0, 30.0])
    heading = np.degrees(np.arctan2(vel[:, 1], vel[:, 0]))
    np.testing.assert_allclose(heading, [38.0, 35.0, 0.0, 0.0], atol=1e-9)  # 40 deg back at 5
    np.testing.assert_allclose(-vel[:, 2], 1.0)  # the climb carries on


def test_vectorised_equals_one_at_a_time() -> None:
    s = spec(
        Maneuver(
            3.0,
            turn_rate_rad_s=0.05,
            target_heading_rad=2.0,
            acceleration_mps2=1.0,
            target_speed_mps=30.0,
        ),
        Maneuver(20.0, vertical_speed_mps=3.0, target_altitude_m=150.0),
    )
    t = np.linspace(-5.0, 80.0, 173)
    pos, vel = s.states_at(t)
    for i in range(0, len(t), 17):
        p1, v1 = s.states_at(t[i])
        np.testing.assert_array_equal(p1[0], pos[i])
        np.testing.assert_array_equal(v1[0], vel[i])


maneuver_st = st.builds(
    Maneuver,
    start_s=st.floats(0.0, 60.0),
    turn_rate_rad_s=st.one_of(st.none(), st.floats(0.01, 0.2), st.floats(-0.2, -0.01)),
    target_heading_rad=st.floats(-math.pi, math.pi),
    vertical_speed_mps=st.one_of(st.none(), st.floats(0.5, 5.0)),
    target_altitude_m=st.floats(50.0, 500.0),
    acceleration_mps2=st.one_of(st.none(), st.floats(0.2, 3.0)),
    target_speed_mps=st.floats(10.0, 70.0),
).map(
    lambda m: Maneuver(
        m.start_s,
        m.turn_rate_rad_s,
        m.target_heading_rad if m.turn_rate_rad_s is not None else None,
        m.vertical_speed_mps,
        m.target_altitude_m if m.vertical_speed_mps is not None else None,
        m.acceleration_mps2,
        m.target_speed_mps if m.acceleration_mps2 is not None else None,
    )
)


@settings(max_examples=40, deadline=None)
@given(st.lists(maneuver_st, max_size=4), st.floats(10.0, 60.0), st.floats(-3.0, 3.0))
def test_positions_integrate_velocities(maneuvers: list[Maneuver], speed: float, climb: float):
    """Continuous positions whose trapezoid-integrated velocities match, for any maneuvers."""
    s = spec(*sorted(maneuvers, key=lambda m: m.start_s), speed=speed, climb=climb)
    t = np.linspace(0.0, 100.0, 100001)
    pos, vel = s.states_at(t)
    dt = t[1] - t[0]
    integrated = pos[0] + np.concatenate([[[0, 0, 0]], np.cumsum((vel[1:] + vel[:-1]) * dt / 2, 0)])
    np.testing.assert_allclose(pos, integrated, atol=0.05)
    assert np.all(np.hypot(vel[:, 0], vel[:, 1]) > 0)


def test_nominal_ownship_walks_the_legs() -> None:
    own = OwnshipSpec(
        (0.0, 0.0, -200.0), 0.0, 20.0, ((1000.0, 0.0, -200.0), (1000.0, 600.0, -300.0))
    )
    pos, vel = own.nominal_states_at([0.0, 25.0, 50.0, 60.0, 100.0])
    np.testing.assert_allclose(
        pos,
        [
            [0, 0, -200],
            [500, 0, -200],
            [1000, 0, -200],
            [1000, 200, -200 - 100 / 3],
            [1000, 1000, -200 - 500 / 3],
        ],
        atol=1e-9,
    )
    np.testing.assert_allclose(np.hypot(vel[3, 0], vel[3, 1]), 20.0)  # horizontal ground speed


def test_nominal_ownship_in_wind_flies_at_ground_speed() -> None:
    own = OwnshipSpec((0.0, 0.0, -200.0), 0.0, 22.0, ((2000.0, 0.0, -200.0),))
    _, vel = own.nominal_states_at([10.0], wind_ned=(-5.0, 3.0, 0.0))  # headwind, crosswind
    np.testing.assert_allclose(vel[0], [-5.0 + math.sqrt(22.0**2 - 9.0), 0.0, 0.0])


def test_the_types_and_their_motion_import_no_circle() -> None:
    # The types' methods run motion's functions; motion reads the specs through protocols.
    from tests.test_layout import _circles, _graph

    graph = _graph()
    assert "encounters.motion" in graph["encounters.types"]
    assert [c for c in _circles(graph) if any(m.startswith("encounters") for m in c)] == []
    assert not {m for m in graph["encounters.motion"] if m.startswith("encounters")}
