"""The path manager's geometry: vector fields, half-plane switching, fillets, replanning.

No aircraft here: these check the path manager's own laws. The "flow" helpers integrate the
integral curves of the commanded course field (a point moving at constant speed along the
commanded course, optionally turn-rate limited), which is what the vector-field proofs of
Beard & McLain ch. 10 are about. The JSBSim flights are in test_mission.py.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from harness.flight.errors import FlightParameterError
from harness.flight.guidance import GRAVITY_MPS2, GuidanceConfig
from tests.harness.guidance_reference import ReferencePathManager as PathManager


class FieldPoint(NamedTuple):
    """A point of the flow: the GuidanceState fields the path manager reads."""

    time_s: float
    position_ned: tuple[float, float, float]
    course_rad: float
    speed_mps: float = 22.0

    @property
    def velocity_ned(self) -> tuple[float, float, float]:
        chi, v = self.course_rad, self.speed_mps
        return (v * math.cos(chi), v * math.sin(chi), 0.0)


def flow(
    pm: PathManager,
    start_ned: tuple[float, float, float],
    course_rad: float,
    speed_mps: float = 22.0,
    duration_s: float = 200.0,
    dt_s: float = 0.05,
    max_turn_rate_rps: float | None = None,
    stop_when_done: bool = True,
) -> tuple[np.ndarray, list[float], list[str]]:
    """Follow the commanded course from `start_ned`; positions (n, 3), cross-tracks, modes."""
    n, e, d = start_ned
    chi = course_rad
    positions, cross, modes = [], [], []
    t = 0.0
    while t < duration_s:
        cmd = pm.update(FieldPoint(t, (n, e, d), chi, speed_mps))
        positions.append((n, e, d))
        cross.append(pm.cross_track_m)
        modes.append(pm.mode)
        if stop_when_done and pm.done:
            break
        turn = cmd.course_rad - chi
        if max_turn_rate_rps is not None:
            turn = max(-max_turn_rate_rps * dt_s, min(max_turn_rate_rps * dt_s, turn))
        chi += turn
        n += speed_mps * math.cos(chi) * dt_s
        e += speed_mps * math.sin(chi) * dt_s
        d = -cmd.altitude_m
        t += dt_s
    return np.array(positions), cross, modes


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


SQUARE = [(800.0, 0.0, -200.0), (800.0, 800.0, -200.0), (0.0, 800.0, -200.0), (0.0, 0.0, -200.0)]


def test_fillet_radius_from_airspeed_and_bank() -> None:
    cfg = GuidanceConfig(fillet_bank_rad=math.radians(30.0))
    assert cfg.fillet_radius(22.0) == pytest.approx(
        22.0**2 / (GRAVITY_MPS2 * math.tan(math.pi / 6))
    )
    assert GuidanceConfig(fillet_radius_m=150.0).fillet_radius(22.0) == 150.0
    windy = GuidanceConfig(fillet_bank_rad=math.radians(20.0), design_wind_mps=5.0)
    expected = 27.0**2 / (GRAVITY_MPS2 * math.tan(math.radians(20.0)))  # sized for 22 + 5 m/s
    assert windy.fillet_radius(22.0) == pytest.approx(expected)
    pm = PathManager([(1000.0, 0.0, -200.0)], (0.0, 0.0, -200.0), 25.0, cfg)
    assert pm.fillet_radius_m == pytest.approx(cfg.fillet_radius(25.0))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_far_from_the_line_the_course_approaches_chi_inf(side: float) -> None:
    cfg = GuidanceConfig(chi_inf_rad=math.radians(60.0), k_path_per_m=0.02)
    pm = PathManager([(1000.0, 0.0, -200.0)], (0.0, 0.0, -200.0), 22.0, cfg)
    cmd = pm.update(FieldPoint(0.0, (100.0, side * 5000.0, -200.0), 0.0))
    assert pm.cross_track_m == pytest.approx(side * 5000.0)
    # right of a northbound line (east > 0): steer left, towards it, at nearly chi_inf
    assert cmd.course_rad == pytest.approx(-side * math.radians(60.0), abs=math.radians(0.5))
    on_line = pm.update(FieldPoint(0.1, (100.0, 0.0, -200.0), 0.3))
    assert on_line.course_rad == pytest.approx(0.0, abs=1e-12)
    assert on_line.airspeed_mps == 22.0


def test_course_law_matches_the_book_formula() -> None:
    cfg = GuidanceConfig(chi_inf_rad=math.radians(50.0), k_path_per_m=0.03)
    chi_q = math.atan2(300.0, 400.0)
    pm = PathManager([(400.0, 300.0, -200.0)], (0.0, 0.0, -200.0), 22.0, cfg)
    p = (100.0, 20.0, -200.0)
    e_py = -math.sin(chi_q) * p[0] + math.cos(chi_q) * p[1]
    cmd = pm.update(FieldPoint(0.0, p, chi_q))
    expected = chi_q - cfg.chi_inf_rad * 2.0 / math.pi * math.atan(cfg.k_path_per_m * e_py)
    assert pm.cross_track_m == pytest.approx(e_py)
    assert cmd.course_rad == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("offset_m", "course_deg"), [(300.0, 0.0), (-300.0, 0.0), (50.0, 90.0), (-20.0, -120.0)]
)
def test_the_field_flow_converges_on_the_line(offset_m: float, course_deg: float) -> None:
    pm = PathManager([(1.0e5, 0.0, -200.0)], (0.0, 0.0, -200.0), 22.0)
    _, cross, _ = flow(pm, (0.0, offset_m, -200.0), math.radians(course_deg), duration_s=150.0)
    errors = np.abs(np.array(cross))
    assert errors[-1] < 0.01
    # once headed in along the field, the error only shrinks
    settled = errors[40:]
    assert np.all(np.diff(settled) <= 1e-9)


def test_half_plane_switching_of_the_last_waypoint() -> None:
    pm = PathManager([(500.0, 500.0, -200.0)], (0.0, 0.0, -200.0), 22.0)
    chi = math.pi / 4
    # 30 m off the line, just before the half-plane through the waypoint normal to the leg
    before = (500.0 - 15.0 * math.sqrt(2) - 0.1, 500.0 + 15.0 * math.sqrt(2) - 0.1, -200.0)
    pm.update(FieldPoint(10.0, before, chi))
    assert not pm.done and pm.passed == ()
    assert pm.remaining_waypoints == ((500.0, 500.0, -200.0),)
    after = (before[0] + 0.2, before[1] + 0.2, -200.0)
    pm.update(FieldPoint(10.05, after, chi))
    assert pm.done and pm.mode == "done"
    assert pm.remaining_waypoints == ()
    (passed,) = pm.passed
    assert passed.waypoint_ned == (500.0, 500.0, -200.0)
    assert passed.time_s == 10.05 and passed.leg == 0


@settings(max_examples=60, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi),
    turn=st.floats(math.radians(5.0), math.radians(150.0)),
    side=st.sampled_from([-1.0, 1.0]),
)
def test_fillet_geometry_is_tangent_to_both_legs(heading: float, turn: float, side: float) -> None:
    corner = np.array([3000.0 * math.cos(heading), 3000.0 * math.sin(heading)])
    out = heading + side * turn
    after = corner + 3000.0 * np.array([math.cos(out), math.sin(out)])
    waypoints = [(*corner, -200.0), (*after, -200.0)]
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0)
    (fillet,) = pm.fillets
    assert fillet is not None
    r = pm.fillet_radius_m
    assert fillet.radius_m == pytest.approx(r)
    assert fillet.direction == side  # +1: a right turn (clockwise seen from above)
    centre, entry, exit_ = (
        np.array(v) for v in (fillet.centre_ne, fillet.entry_ne, fillet.exit_ne)
    )
    q_in = np.array([math.cos(heading), math.sin(heading)])
    q_out = np.array([math.cos(out), math.sin(out)])
    # tangent points on their legs, at R tan(turn/2) from the corner
    assert np.linalg.norm(corner - entry) == pytest.approx(r * math.tan(turn / 2), rel=1e-9)
    assert cross2(q_in, corner - entry) == pytest.approx(0.0, abs=1e-6)
    assert np.dot(corner - entry, q_in) > 0
    assert np.linalg.norm(exit_ - corner) == pytest.approx(r * math.tan(turn / 2), rel=1e-9)
    assert cross2(q_out, exit_ - corner) == pytest.approx(0.0, abs=1e-6)
    # the circle touches both legs there: radius R, radius vector normal to the leg
    for point, q in ((entry, q_in), (exit_, q_out)):
        assert np.linalg.norm(point - centre) == pytest.approx(r, rel=1e-9)
        assert np.dot(point - centre, q) == pytest.approx(0.0, abs=1e-6)
    assert np.sign(cross2(q_in, centre - entry)) == side


def test_orbit_command_is_tangent_at_the_fillet_ends() -> None:
    pure = GuidanceConfig(course_kp=None, transition_lead_s=0.0)  # the book's field, as is
    pm = PathManager(SQUARE[:2], (0.0, 0.0, -200.0), 22.0, pure)
    (fillet,) = pm.fillets
    assert fillet is not None
    r = pm.fillet_radius_m
    assert fillet.entry_ne == pytest.approx((800.0 - r, 0.0))
    assert fillet.exit_ne == pytest.approx((800.0, r))
    assert fillet.centre_ne == pytest.approx((800.0 - r, r))
    cmd = pm.update(FieldPoint(0.0, (800.0 - r - 0.01, 0.0, -200.0), 0.0))
    assert pm.mode == "line" and cmd.course_rad == pytest.approx(0.0)
    cmd = pm.update(FieldPoint(0.1, (800.0 - r + 0.01, 0.0, -200.0), 0.0))
    assert pm.mode == "orbit" and cmd.course_rad == pytest.approx(0.0, abs=1e-3)
    # halfway round, on the circle, the command is the tangent (45 degrees)
    mid = (800.0 - r + r * math.sin(math.pi / 4), r - r * math.cos(math.pi / 4), -200.0)
    cmd = pm.update(FieldPoint(0.2, mid, math.pi / 4))
    assert cmd.course_rad == pytest.approx(math.pi / 4, abs=1e-9)
    # outside the circle: steer in (a right turn, so more to the right)
    out = (mid[0] + 10.0, mid[1] - 10.0, -200.0)
    assert pm.update(FieldPoint(0.3, out, math.pi / 4)).course_rad > math.pi / 4 + 0.1
    cmd = pm.update(FieldPoint(0.4, (800.0 - 0.01, r - 0.01, -200.0), math.pi / 2))
    assert pm.mode == "orbit" and cmd.course_rad == pytest.approx(math.pi / 2, abs=1e-3)
    pm.update(FieldPoint(0.5, (800.0, r + 0.01, -200.0), math.pi / 2))
    assert pm.mode == "line" and pm.active_leg.number == 1
    assert [p.waypoint_ned for p in pm.passed] == [SQUARE[0]]


def test_a_turn_rate_limited_flow_flies_the_square_through_its_fillets() -> None:
    speed = 22.0
    cfg = GuidanceConfig(fillet_bank_rad=math.radians(25.0), course_kp=None, transition_lead_s=0)
    pm = PathManager(SQUARE, (0.0, 0.0, -200.0), speed, cfg)
    rate = GRAVITY_MPS2 * math.tan(math.radians(30.0)) / speed  # a 30 degree bank limit
    positions, cross, modes = flow(pm, (0.0, 0.0, -200.0), 0.0, speed, 400.0, 0.05, rate)
    assert pm.done
    assert [p.waypoint_ned for p in pm.passed] == SQUARE
    times = [p.time_s for p in pm.passed]
    assert times == sorted(times)
    assert times[-1] == pytest.approx(
        (4 * 800.0 - 3 * (4 - math.pi) / 2 * pm.fillet_radius_m) / speed, abs=1.0
    )
    # the fillets are flyable at that bank: the flow stays on the lines and the circles
    line = np.array([m == "line" for m in modes])
    assert np.max(np.abs(np.array(cross)[line])) < 0.5
    r = pm.fillet_radius_m
    centres = [(800.0 - r, r), (800.0 - r, 800.0 - r), (r, 800.0 - r)]
    orbit = positions[np.array([m == "orbit" for m in modes])]
    assert len(orbit) > 3 * 0.5 * math.pi * r / speed / 0.05 * 0.95
    dist = np.min([np.hypot(orbit[:, 0] - c[0], orbit[:, 1] - c[1]) for c in centres], axis=0)
    assert np.max(np.abs(dist - r)) < 0.5


@pytest.mark.parametrize("speed_mps", [17.0, 27.0])
def test_the_fillet_is_entered_and_left_early_by_the_transition_lead(speed_mps: float) -> None:
    cfg = GuidanceConfig(transition_lead_s=1.5)
    pm = PathManager(SQUARE[:2], (0.0, 0.0, -200.0), 22.0, cfg)
    r = pm.fillet_radius_m
    early = 1.5 * speed_mps  # metres of flight at the ground speed
    pm.update(FieldPoint(0.0, (800.0 - r - early - 0.1, 0.0, -200.0), 0.0, speed_mps))
    assert pm.mode == "line"
    pm.update(FieldPoint(0.1, (800.0 - r - early + 0.1, 0.0, -200.0), 0.0, speed_mps))
    assert pm.mode == "orbit"
    pm.update(FieldPoint(0.2, (800.0 - 1.0, r - early - 0.1, -200.0), 1.5, speed_mps))
    assert pm.mode == "orbit"
    pm.update(FieldPoint(0.3, (800.0 - 1.0, r - early + 0.1, -200.0), 1.5, speed_mps))
    assert pm.mode == "line" and len(pm.passed) == 1


@pytest.mark.parametrize("course_kp", [1.0, 2.0])
def test_the_orbit_command_leads_by_the_turn_feed_forward(course_kp: float) -> None:
    cfg = GuidanceConfig(course_kp=course_kp, fillet_bank_rad=math.radians(25.0))
    pm = PathManager(SQUARE[:2], (0.0, 0.0, -200.0), 22.0, cfg)
    r = pm.fillet_radius_m
    mid = (800.0 - r + r * math.sin(math.pi / 4), r - r * math.cos(math.pi / 4), -200.0)
    pm.update(FieldPoint(0.0, (800.0 - r + 0.01, 0.0, -200.0), 0.0))
    cmd = pm.update(FieldPoint(0.1, mid, math.pi / 4))
    assert pm.mode == "orbit"
    # a steady right turn at the design bank needs bank / course_kp of course error
    assert cmd.course_rad == pytest.approx(math.pi / 4 + math.radians(25.0) / course_kp)


def test_a_sharp_corner_s_fillet_is_not_left_where_it_is_entered() -> None:
    # a 143 degree left turn between 300 m legs: the fillet shrinks to 50 m; with the
    # transition lead its early entry lies ahead of the exit line shifted early (the next
    # leg points back), but on the far side of the centre, so the arc is still to fly
    waypoints = [
        (300.0, 0.0, -200.0),
        (300.0 + 300.0 * math.cos(2.5), -300.0 * math.sin(2.5), -200.0),
        (0.0, -600.0, -200.0),
    ]
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0)
    fillet = pm.fillets[0]
    assert fillet is not None and fillet.direction == -1.0
    entry_n = fillet.entry_ne[0]
    pm.update(FieldPoint(0.0, (entry_n - 22.0 - 0.1, 0.0, -200.0), 0.0))
    assert pm.mode == "line"
    pm.update(FieldPoint(0.1, (entry_n - 22.0 + 0.1, 0.0, -200.0), 0.0))
    assert pm.mode == "orbit" and pm.passed == () and pm.active_leg.end_ned == waypoints[0]
    # a transition lead (22 m at 22 m/s) before the exit line, it leaves
    (cn, ce), r = fillet.centre_ne, fillet.radius_m
    exit_bearing = math.atan2(fillet.exit_ne[1] - ce, fillet.exit_ne[0] - cn)
    lead = math.asin(22.0 / r)  # the exit line, shifted 22 m back, cuts the circle there
    for t, beta, mode in ((0.2, lead + 0.01, "orbit"), (0.3, lead - 0.01, "line")):
        bearing = exit_bearing + beta  # a left turn: the bearing decreases along the arc
        pm.update(
            FieldPoint(
                t,
                (cn + r * math.cos(bearing), ce + r * math.sin(bearing), -200.0),
                bearing - math.pi / 2,
            )
        )
        assert pm.mode == mode
    assert [p.waypoint_ned for p in pm.passed] == waypoints[:1]


@pytest.mark.parametrize("off_deg", [-170.0, -60.0, 0.0, 60.0, 170.0])
def test_far_outside_a_fillet_the_command_heads_for_its_centre(off_deg: float) -> None:
    pm = PathManager(SQUARE[:2], (0.0, 0.0, -200.0), 22.0)  # a right turn at (800, 0)
    r = pm.fillet_radius_m
    pm.update(FieldPoint(0.0, (800.0 - r + 0.01, 0.0, -200.0), 0.0))
    assert pm.mode == "orbit"
    # 10 R west of the centre: the book's field alone would point 87 degrees off the
    # tangent, and the turn feed-forward must not carry it past the centre
    chi = -math.pi / 2 + math.radians(off_deg)  # 0: flying straight away from the centre
    cmd = pm.update(FieldPoint(0.1, (800.0 - r, r - 10.0 * r, -200.0), chi))
    assert pm.mode == "orbit"
    assert abs(cmd.course_rad - chi) <= math.pi  # on the current course branch
    to_centre = math.pi / 2
    assert math.remainder(cmd.course_rad - to_centre, 2.0 * math.pi) == pytest.approx(0.0)


@settings(max_examples=25, deadline=None)
@given(
    legs=st.lists(
        st.tuples(st.floats(300.0, 1500.0), st.floats(-2.6, 2.6)),  # length, turn (rad)
        min_size=1,
        max_size=6,
    ),
    pure=st.booleans(),
)
# 300 m legs, a 143 degree left then a 115 degree right turn: both fillets shrunk to meet
# mid-leg, the first (50 m) tighter than the aircraft can turn
@example(legs=[(300.0, 0.0), (300.0, -2.5), (300.0, 2.0)], pure=False)
def test_any_path_is_flown_through_every_waypoint_in_order(
    legs: list[tuple[float, float]], pure: bool
) -> None:
    waypoints, heading, n, e = [], 0.0, 0.0, 0.0
    for length, turn in legs:
        heading += turn
        n, e = n + length * math.cos(heading), e + length * math.sin(heading)
        waypoints.append((n, e, -200.0))
    cfg = GuidanceConfig(course_kp=None, transition_lead_s=0.0) if pure else GuidanceConfig()
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0, cfg)
    rate = GRAVITY_MPS2 * math.tan(math.radians(30.0)) / 22.0
    total = sum(length for length, _ in legs)
    flow(pm, (0.0, 0.0, -200.0), legs[0][1], 22.0, 3.0 * total / 22.0 + 120.0, 0.1, rate)
    assert pm.done
    assert [p.waypoint_ned for p in pm.passed] == waypoints


def test_a_reversal_gets_no_fillet_and_is_passed_at_the_waypoint() -> None:
    waypoints = [(500.0, 0.0, -200.0), (0.0, 10.0, -200.0)]
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0)
    assert pm.fillets == (None,)
    pm.update(FieldPoint(0.0, (499.9, 3.0, -200.0), 0.0))
    assert pm.passed == ()
    pm.update(FieldPoint(0.1, (500.1, 3.0, -200.0), 0.0))
    assert [p.waypoint_ned for p in pm.passed] == [waypoints[0]]
    assert pm.remaining_waypoints == (waypoints[1],)


def test_a_short_leg_shrinks_the_fillet_to_fit() -> None:
    cfg = GuidanceConfig(fillet_radius_m=100.0, max_fillet_fraction=0.5)
    waypoints = [(1000.0, 0.0, -200.0), (1000.0, 120.0, -200.0), (0.0, 120.0, -200.0)]
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0, cfg)
    for fillet in pm.fillets:
        assert fillet is not None
        assert fillet.radius_m == pytest.approx(60.0)  # half of the 120 m leg, at 90 degrees


@pytest.mark.parametrize("lead_s", [0.0, 4.0])
def test_altitude_climbs_along_the_leg(lead_s: float) -> None:
    waypoints = [(1000.0, 0.0, -300.0), (1000.0, 1000.0, -300.0)]
    cfg = GuidanceConfig(altitude_lead_s=lead_s)
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0, cfg)
    ahead_m = lead_s * 20.0  # the profile is read lead_s of flight ahead, at the ground speed

    def altitude_at(along_m: float) -> float:
        return pm.update(FieldPoint(0.0, (along_m, 5.0, -210.0), 0.0, 20.0)).altitude_m

    assert altitude_at(-50.0 - ahead_m) == 200.0
    assert altitude_at(250.0 - ahead_m) == pytest.approx(225.0)
    assert altitude_at(500.0 - ahead_m) == pytest.approx(250.0)
    # in the corner's fillet the profile goes on to the corner's altitude (no step where the
    # orbit takes over: test_the_altitude_command_has_no_step_through_a_fillet)
    assert 299.0 < altitude_at(990.0 - ahead_m) <= 300.0
    assert altitude_at(1000.0) == 300.0


def test_the_altitude_command_has_no_step_through_a_fillet() -> None:
    """A climb into a corner and a descent out of it, flown through the fillet (the course
    command followed exactly, 0.5 m apart: ~20 m inside the arc). The orbit used to hold the
    corner's altitude: a 7 m step where it took over. Now the command goes on along the
    profile; where the next line takes over early (transition_lead_s) it moves by < 1.5 m."""
    waypoints = [(500.0, 0.0, -230.0), (500.0, 500.0, -200.0), (1000.0, 500.0, -200.0)]
    pm = PathManager(waypoints, (0.0, 0.0, -200.0), 22.0)
    modes, altitudes = set(), []
    pos, course = np.array([0.0, 0.0]), 0.0
    for i in range(4000):  # 2000 m of path at 0.5 m per update
        cmd = pm.update(FieldPoint(i * 0.025, (pos[0], pos[1], -200.0), course, 20.0))
        modes.add(pm.mode)
        altitudes.append(cmd.altitude_m)
        course = cmd.course_rad
        pos = pos + 0.5 * np.array([math.cos(course), math.sin(course)])
    assert {"line", "orbit"} <= modes
    steps = np.abs(np.diff(altitudes))
    assert steps.max() < 1.5
    assert np.sort(steps)[-3] < 0.5 * 30.0 / 500.0 * 1.5  # else the profiles' slope, 0.5 m


def test_the_course_command_is_on_the_current_course_branch() -> None:
    # a southbound line (chi_q = pi) flown with course reported as -pi + 0.05
    pm = PathManager([(-1000.0, 0.0, -200.0)], (0.0, 0.0, -200.0), 22.0)
    cmd = pm.update(FieldPoint(0.0, (-10.0, 0.0, -200.0), -math.pi + 0.05))
    assert cmd.course_rad == pytest.approx(-math.pi)
    cmd = pm.update(FieldPoint(0.1, (-10.0, 0.0, -200.0), math.pi - 0.05))
    assert cmd.course_rad == pytest.approx(math.pi)


def test_after_the_last_waypoint_it_keeps_the_last_line() -> None:
    pm = PathManager(SQUARE[:2], (0.0, 0.0, -200.0), 22.0)
    flow(pm, (0.0, 0.0, -200.0), 0.0, stop_when_done=True)
    assert pm.done
    cmd = pm.update(FieldPoint(99.0, (770.0, 900.0, -200.0), math.pi / 2))
    assert pm.done and pm.cross_track_m == pytest.approx(30.0)
    assert cmd.course_rad < math.pi / 2 and cmd.altitude_m == 200.0


def test_replace_ahead_starts_the_leg_at_the_current_position() -> None:
    pm = PathManager(SQUARE, (0.0, 0.0, -200.0), 22.0)
    flow(pm, (0.0, 0.0, -200.0), 0.0, duration_s=45.0, stop_when_done=False)
    assert [p.waypoint_ned for p in pm.passed] == [SQUARE[0]]
    here = pm.update(FieldPoint(45.0, (800.0, 200.0, -201.0), math.pi / 2))
    leg_before = pm.active_leg.number
    new = [(820.0, 600.0, -230.0), (800.0, 1200.0, -200.0)]
    pm.replace_ahead(new)
    assert pm.path_ned[0] == (800.0, 200.0, -here.altitude_m)  # at the altitude commanded
    assert pm.remaining_waypoints == tuple(new)
    assert pm.active_leg.number == leg_before + 1
    assert pm.active_leg.start_ned == pm.path_ned[0] and pm.active_leg.end_ned == new[0]
    assert [p.waypoint_ned for p in pm.passed] == [SQUARE[0]]  # the record is kept
    cmd = pm.update(FieldPoint(45.1, (800.0, 200.0, -201.0), math.pi / 2))
    assert pm.cross_track_m == pytest.approx(0.0)
    assert cmd.course_rad == pytest.approx(math.atan2(400.0, 20.0))


def test_replace_ahead_drops_leading_waypoints_behind_or_at_the_aircraft() -> None:
    pm = PathManager(SQUARE, (0.0, 0.0, -200.0), 22.0)
    pm.update(FieldPoint(1.0, (100.0, 0.0, -200.0), 0.0))
    behind = (90.0, 30.0, -200.0)  # abeam-behind: on the far side of the normal to the course
    at = (101.0, 1.0, -200.0)  # within min_leg_m
    ahead = [(400.0, 100.0, -200.0), (800.0, 0.0, -200.0)]
    pm.replace_ahead([behind, at, *ahead])
    assert pm.remaining_waypoints == tuple(ahead)
    far_behind = (100.0 - 2.0 * pm.fillet_radius_m, 0.0, -200.0)  # kept: it can be flown to
    pm.replace_ahead([far_behind, *ahead])
    assert pm.remaining_waypoints == (far_behind, *ahead)
    abeam = (100.0, 30.0, -200.0)  # kept: not behind
    pm.replace_ahead([abeam, *ahead])
    assert pm.remaining_waypoints == (abeam, *ahead)
    # a path flown to its end becomes active again
    flow(pm, (100.0, 0.0, -200.0), 0.0)
    assert pm.done
    pm.replace_ahead([(1500.0, 0.0, -200.0)])
    assert not pm.done and pm.remaining_waypoints == ((1500.0, 0.0, -200.0),)
    with pytest.raises(FlightParameterError, match="waypoints_ned"):
        pm.replace_ahead([])


@pytest.mark.parametrize(
    ("waypoints", "field"),
    [
        ([(100.0, float("nan"), -200.0)], r"waypoints_ned\[0\]"),
        ([(100.0, 0.0)], r"waypoints_ned\[0\]"),
        ([(500.0, 0.0, -200.0), (500.0, 1.0, -250.0)], r"waypoints_ned\[1\]"),
        ([(1.0, 1.0, -200.0)], "waypoints_ned"),
        ([], "waypoints_ned"),
    ],
)
def test_bad_waypoints_are_refused(waypoints: list[tuple[float, ...]], field: str) -> None:
    with pytest.raises(FlightParameterError, match=field):
        PathManager(waypoints, (0.0, 0.0, -200.0), 22.0)


def test_bad_settings_raise_parameter_errors() -> None:
    with pytest.raises(FlightParameterError, match="chi_inf_rad"):
        GuidanceConfig(chi_inf_rad=2.0)
    with pytest.raises(FlightParameterError, match="k_path_per_m"):
        GuidanceConfig(k_path_per_m=0.0)
    with pytest.raises(FlightParameterError, match="fillet_bank_rad"):
        GuidanceConfig(fillet_bank_rad=math.radians(95.0))
    with pytest.raises(FlightParameterError, match="airspeed_mps"):
        PathManager([(100.0, 0.0, -200.0)], (0.0, 0.0, -200.0), float("nan"))
