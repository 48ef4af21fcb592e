"""The JSBSim ownship and its autopilot: every test flies the Aerosonde in JSBSim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aircraft.data import AircraftFileError
from encounters.errors import InputError
from harness.flight.errors import Diverged, FlightParameterError, TrimFailed
from harness.flight.ownship import Ownship, geodetic_to_ned, ned_to_geodetic

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


def fly(ship: Ownship, seconds: float, dt_s: float = 0.1) -> np.ndarray:
    """Rows of (t, north, east, alt, airspeed, course, roll) every dt_s."""
    rows = []
    for _ in range(round(seconds / dt_s)):
        ship.run(dt_s)
        s = ship.state
        rows.append(
            (
                s.time_s,
                s.position_ned[0],
                s.position_ned[1],
                -s.position_ned[2],
                s.airspeed_mps,
                s.course_rad,
                s.roll_rad,
            )
        )
    return np.array(rows)


def wrap(angle: np.ndarray | float) -> np.ndarray:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def test_level_flight_holds_altitude_and_airspeed() -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.3, 22.0)
    rows = fly(ship, 60.0)
    assert rows[-1, 0] == pytest.approx(60.0, abs=1e-6)
    assert np.all(np.abs(rows[:, 3] - 200.0) <= 3.0)
    assert np.all(np.abs(rows[:, 4] - 22.0) <= 0.5)
    # it flies: 60 s at 22 m/s on its initial course
    assert math.hypot(rows[-1, 1], rows[-1, 2]) == pytest.approx(1320.0, rel=0.01)
    assert np.all(np.abs(wrap(rows[:, 5] - 0.3)) < math.radians(1.0))


@pytest.mark.parametrize("step_deg", [90.0, -90.0])
def test_course_step(step_deg: float) -> None:
    ship = Ownship((0.0, 0.0, -200.0), math.radians(170.0), 22.0)
    target = math.radians(170.0 + step_deg)  # crosses +-180 deg one way: wrap-around
    ship.command(course_rad=target)
    bank_limit = ship.get("ap/bank-limit-rad")
    rows = fly(ship, 40.0)
    error_deg = np.degrees(wrap(rows[:, 5] - target)) * math.copysign(1.0, step_deg)
    assert error_deg.max() < 5.0  # overshoot (error past the target has the other sign)
    assert -error_deg.min() <= abs(step_deg) + 0.5  # no turn the wrong way
    after = rows[:, 0] >= 20.0
    assert np.all(np.abs(error_deg[after]) <= 2.0)
    assert np.all(np.abs(rows[:, 6]) <= bank_limit)
    assert np.all(np.abs(rows[:, 3] - 200.0) <= 10.0)


@pytest.mark.parametrize("step_m", [50.0, -50.0])
def test_altitude_step(step_m: float) -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    ship.command(altitude_m=200.0 + step_m)
    rows = fly(ship, 40.0)
    after = rows[:, 0] >= 30.0
    assert np.all(np.abs(rows[after, 3] - (200.0 + step_m)) <= 2.0)
    assert rows[:, 4].min() >= 16.0


def test_airspeed_step() -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    ship.command(airspeed_mps=28.0)
    rows = fly(ship, 30.0)
    assert rows[:, 4].max() < 29.0  # overshoot under 1 m/s
    after = rows[:, 0] >= 15.0
    assert np.all(np.abs(rows[after, 4] - 28.0) <= 0.5)
    assert np.all(np.abs(rows[:, 3] - 200.0) <= 5.0)


def test_turbulence_is_deterministic_per_seed() -> None:
    def track(seed: int) -> np.ndarray:
        ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, seed=seed, turbulence="moderate")
        return fly(ship, 20.0, dt_s=0.5)

    a, b, c = track(7), track(7), track(8)
    assert np.array_equal(a, b)
    assert np.abs(a[:, 1:4] - c[:, 1:4]).max() > 0.5
    assert np.abs(track(0)[:, 1:4] - track(1)[:, 1:4]).max() > 0.5  # JSBSim maps 0 to 1
    # each executive has its own generator: flying another ownship alongside changes nothing
    first = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, seed=7, turbulence="moderate")
    other = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, seed=8, turbulence="moderate")
    rows = []
    for _ in range(40):
        other.run(0.5)
        first.run(0.5)
        rows.append(first.state.position_ned)
    assert np.array_equal(np.array(rows), a[:, 1:4] * (1, 1, -1))
    calm = fly(Ownship((0.0, 0.0, -200.0), 0.0, 22.0), 20.0, dt_s=0.5)
    assert np.abs(a[:, 6]).max() > 2.0 * np.abs(calm[:, 6]).max() + 1e-3  # it is turbulent


def test_turbulence_in_calm_air_does_not_hinge_on_round_off() -> None:
    """JSBSim turns the turbulence by the wind's azimuth; with no wind it would take the
    azimuth from the trim's round-off (any angle), so a 1e-9 m shift of the start would fly
    other gusts. The ownship sets it to north."""
    for start, heading in [((0.0, 0.0, -200.0), 0.0), ((1234.5, -987.6, -321.0), 2.2)]:
        ship = Ownship(start, heading, 22.0, seed=5, turbulence="moderate", wind_ned=(0, 0, 1))
        assert ship.get("atmosphere/psiw-rad") == 0.0
        assert ship.get("atmosphere/wind-down-fps") == pytest.approx(1.0 / 0.3048)
    a = fly(Ownship((0.0, 0.0, -200.0), 0.7, 22.0, seed=5, turbulence="moderate"), 20.0, 0.5)
    b = fly(Ownship((1e-9, 0.0, -200.0), 0.7, 22.0, seed=5, turbulence="moderate"), 20.0, 0.5)
    assert np.abs(a[:, 1:] - b[:, 1:]).max() < 1e-6
    assert np.abs(a[:, 6]).max() > 0.02  # and it is turbulent


def test_crosswind_start_and_course_hold() -> None:
    wind = (0.0, -5.0, 0.0)  # air moving west
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, wind_ned=wind)
    s = ship.state
    assert s.airspeed_mps == pytest.approx(22.0, abs=0.05)
    # ground velocity = air velocity (north at 22) + wind
    assert s.velocity_ned[0] == pytest.approx(22.0, abs=0.05)
    assert s.velocity_ned[1] == pytest.approx(-5.0, abs=0.05)
    ship.command(course_rad=0.0)
    rows = fly(ship, 30.0)
    assert np.all(np.abs(np.degrees(wrap(rows[rows[:, 0] >= 20.0, 5]))) <= 2.0)
    assert np.all(np.abs(rows[:, 4] - 22.0) <= 0.5)


def test_ned_position_round_trip_and_consistent_with_velocity() -> None:
    for north, east in [(0.0, 0.0), (10_000.0, -7_000.0), (-9_000.0, 9_500.0)]:
        lat, lon = ned_to_geodetic(north, east)
        assert geodetic_to_ned(lat, lon) == pytest.approx((north, east), abs=1e-6)
    # fly 10 km diagonally through the reference point; integrate the ground velocity
    # step by step and compare with the position read from JSBSim's latitude/longitude
    ship = Ownship((-3_500.0, -3_500.0, -300.0), math.radians(45.0), 28.0)
    s0 = ship.state
    assert s0.position_ned == pytest.approx((-3_500.0, -3_500.0, -300.0), abs=0.01)
    pos = np.array(s0.position_ned)
    v_prev = np.array(s0.velocity_ned)
    for _ in range(round(360.0 / ship.dt_s)):
        ship.run(ship.dt_s)
        v = np.array(ship.state.velocity_ned)
        pos += 0.5 * (v + v_prev) * ship.dt_s
        v_prev = v
    s1 = ship.state
    assert np.linalg.norm(np.array(s1.position_ned) - np.array(s0.position_ned)) > 10_000.0
    assert np.abs(np.array(s1.position_ned) - pos).max() < 0.5


def test_ground_contact_raises() -> None:
    ship = Ownship((0.0, 0.0, -30.0), 0.0, 22.0)
    ship.set("ap/climb-rate-limit-mps", 4.0)
    ship.command(altitude_m=-100.0)
    with pytest.raises(Diverged) as info:
        ship.run(60.0)
    assert info.value.reason == "ground"
    assert ship.state.time_s < 30.0


def test_stall_raises() -> None:
    # The elevator cannot hold the wing past ~13 deg in 1 g flight; a full-up zoom at idle
    # power with the autopilot off bleeds the airspeed below the stall floor.
    ship = Ownship((0.0, 0.0, -300.0), 0.0, 22.0)
    ship.set("ap/engage", 0.0)
    ship.set("fcs/elevator-cmd-norm", -1.0)
    ship.set("fcs/throttle-cmd-norm", 0.0)
    with pytest.raises(Diverged) as info:
        ship.run(30.0)
    assert info.value.reason == "stall"
    assert ship.state.airspeed_mps < 12.5


def test_bad_input_and_trim_failure() -> None:
    # each error names its parameter (FlightParameterError is an InputError: the CLI's exit 2)
    with pytest.raises(FlightParameterError, match=r"^Ownship: position_ned: expected 3 finite"):
        Ownship((0.0, float("nan"), -200.0), 0.0, 22.0)
    with pytest.raises(FlightParameterError, match=r"^Ownship: turbulence: 'extreme' is not"):
        Ownship((0.0, 0.0, -200.0), 0.0, 22.0, turbulence="extreme")
    with pytest.raises(AircraftFileError, match=r"^no-such-aircraft: aircraft: no such aircra"):
        Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft="no-such-aircraft")
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    with pytest.raises(InputError, match=r"^Ownship.command: course_rad: nan is not finite"):
        ship.command(course_rad=float("nan"))
    with pytest.raises(TrimFailed, match=r"^no trim at 22.0 m/s: "):
        Ownship((0.0, 0.0, -25_000.0), 0.0, 22.0)  # thin air: no level flight at 22 m/s


@pytest.mark.parametrize("level", ["light", "moderate", "severe"])
def test_turbulence_is_flown_without_divergence(level: str) -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, seed=3, turbulence=level, wind_ned=(0, 5, 0))
    ship.command(course_rad=math.pi / 2)
    rows = fly(ship, 60.0)
    bound = {"light": 5.0, "moderate": 10.0, "severe": 15.0}[level]
    assert np.all(np.abs(rows[:, 3] - 200.0) <= bound)
    assert rows[:, 4].min() > 16.0
    late = rows[:, 0] >= 30.0
    assert np.abs(np.degrees(wrap(rows[late, 5] - math.pi / 2))).mean() < 3.0
