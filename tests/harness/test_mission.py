"""Missions flown by JSBSim: the Aerosonde, its autopilot and the path manager."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from harness.flight.errors import FlightParameterError
from harness.flight.guidance import PathManager
from harness.flight.mission import TRAJECTORY_COLUMNS, GuidedOwnship, MissionResult, fly_mission
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

START = (0.0, 0.0, -200.0)
SQUARE = [(800.0, 0.0, -200.0), (800.0, 800.0, -200.0), (0.0, 800.0, -200.0), (0.0, 0.0, -200.0)]
SETTLE_M = 150.0  # cross-track is judged on the legs from this far past each corner
CROSS_TRACK_BOUND_M = 5.0


def leg_cross_track_m(result: MissionResult) -> np.ndarray:
    """|cross-track| on the straight legs (line mode), SETTLE_M past each corner or more."""
    tr = result.trajectory
    on_legs = (tr["mode"] == "line") & (tr["along_track_m"] >= SETTLE_M)
    return np.abs(tr.loc[on_legs, "cross_track_m"].to_numpy())


def assert_square_flown(result: MissionResult) -> None:
    assert result.completed
    # every waypoint, in order, passed by half-plane switching (the path manager's record)
    assert [p.waypoint_ned for p in result.passed] == SQUARE
    times = [p.time_s for p in result.passed]
    # booked at the JSBSim step the autopilot switched; the flight stops at the end of
    # that guidance period (20 Hz)
    assert times == sorted(times) and 0.0 <= result.sim_time_s - times[-1] < 0.05 + 1e-9
    tr = result.trajectory
    for p in result.passed:  # the aircraft was near the corner when it switched
        row = tr.iloc[int(np.argmin(np.abs(tr["t_s"].to_numpy() - p.time_s)))]
        dist = math.hypot(row.north_m - p.waypoint_ned[0], row.east_m - p.waypoint_ned[1])
        assert dist < 1.5 * result.fillet_radius_m
    # each of the four legs has samples in the judged window
    judged = tr[(tr["mode"] == "line") & (tr["along_track_m"] >= SETTLE_M)]
    assert sorted(set(judged["leg"])) == [0, 1, 2, 3]
    assert (judged.groupby("leg").size() > 100).all()  # > 10 s of flight on each


def test_square_mission_in_calm_air() -> None:
    result = fly_mission(START, 0.0, 22.0, SQUARE)
    assert_square_flown(result)
    tr = result.trajectory
    assert list(tr.columns) == list(TRAJECTORY_COLUMNS)
    assert np.allclose(np.diff(tr["t_s"].to_numpy()[:-1]), 0.1)
    cross = leg_cross_track_m(result)
    assert cross.max() < CROSS_TRACK_BOUND_M, f"max cross-track {cross.max():.2f} m"
    assert (tr["down_m"] + 200.0).abs().max() < 5.0  # level mission: altitude held
    assert tr["airspeed_mps"].between(20.0, 24.0).all()
    assert tr["roll_rad"].abs().max() < math.radians(32.0)  # bank limit 30 deg, + overshoot
    # fillet corners: the path is 4 x 800 m less 3 x (2 - pi/2) R, flown at 22 m/s
    length = 3200.0 - 3 * (2.0 - math.pi / 2.0) * result.fillet_radius_m
    assert result.sim_time_s == pytest.approx(length / 22.0, rel=0.03)


def test_square_mission_in_moderate_turbulence() -> None:
    result = fly_mission(START, 0.0, 22.0, SQUARE, seed=1, turbulence="moderate")
    assert_square_flown(result)
    cross = leg_cross_track_m(result)
    assert cross.max() < CROSS_TRACK_BOUND_M, f"max cross-track {cross.max():.2f} m"
    assert result.trajectory["roll_rad"].std() > 0.0


@pytest.mark.parametrize("wind_ned", [(0.0, 5.0, 0.0), (5.0, 0.0, 0.0)])
def test_square_mission_in_a_5_mps_wind(wind_ned: tuple[float, float, float]) -> None:
    # a crosswind on two legs, a head- and a tailwind on the other two and in the turns
    result = fly_mission(START, 0.0, 22.0, SQUARE, wind_ned=wind_ned)
    assert_square_flown(result)
    cross = leg_cross_track_m(result)
    assert cross.max() < CROSS_TRACK_BOUND_M, f"max cross-track {cross.max():.2f} m"
    tr = result.trajectory
    # course over ground is what the guidance flies: along the legs it holds the leg's course
    judged = tr[(tr["mode"] == "line") & (tr["along_track_m"] >= 300.0) & (tr["leg"] == 1)]
    assert np.abs(judged["course_rad"] - math.pi / 2).max() < math.radians(3.0)


def test_the_altitude_command_climbs_along_the_leg() -> None:
    waypoints = [(1000.0, 0.0, -240.0), (1000.0, 600.0, -240.0)]
    result = fly_mission(START, 0.0, 22.0, waypoints)
    assert result.completed
    tr = result.trajectory
    first = tr[(tr["leg"] == 0) & (tr["mode"] == "line")]
    mid = first.iloc[int(np.argmin(np.abs(first["along_track_m"].to_numpy() - 500.0)))]
    assert -mid.down_m == pytest.approx(220.0, abs=3.0)  # halfway up the 40 m climb
    # the climb is spread along the leg: the climb rate stays near 40 m / (1000 m / 22 m/s)
    climb = -np.gradient(first["down_m"].to_numpy(), first["t_s"].to_numpy())
    assert np.max(climb) < 2.0
    assert -tr["down_m"].iloc[-1] == pytest.approx(240.0, abs=2.0)


def test_guided_ownship_replaces_the_waypoints_ahead_in_flight() -> None:
    ownship = Ownship(START, 0.0, 22.0)
    pm = PathManager([(3000.0, 0.0, -200.0)], START, 22.0)
    guided = GuidedOwnship(ownship, pm, 20.0)
    for _ in range(20 * 20):  # 20 s north
        guided.step()
    assert pm.passed == () and guided.state.time_s == pytest.approx(20.0)
    here = guided.state.position_ned
    new = [(here[0] + 500.0, 250.0, -200.0), (here[0] + 1300.0, 250.0, -200.0)]
    guided.replace_ahead(new)
    assert pm.remaining_waypoints == tuple(new)
    assert pm.active_leg.start_ned[:2] == pytest.approx(here[:2])
    cross = []
    while not pm.done and guided.state.time_s < 150.0:
        guided.step()
        guided.figures()  # the path manager's mode and track figures, from the autopilot
        if pm.mode == "line" and pm.active_leg.end_ned == new[1] and pm.along_track_m > SETTLE_M:
            cross.append(abs(pm.cross_track_m))
    assert [p.waypoint_ned for p in pm.passed] == new
    assert len(cross) > 100 and max(cross) < CROSS_TRACK_BOUND_M


def test_same_seed_same_trajectory_other_seed_another() -> None:
    waypoints = SQUARE[:2]
    runs = [
        fly_mission(START, 0.0, 22.0, waypoints, seed=s, turbulence="moderate") for s in (7, 7, 8)
    ]
    pd.testing.assert_frame_equal(runs[0].trajectory, runs[1].trajectory)
    assert runs[0].passed == runs[1].passed
    a, c = runs[0].trajectory, runs[2].trajectory
    n = min(len(a), len(c))
    assert not np.allclose(a["east_m"].to_numpy()[:n], c["east_m"].to_numpy()[:n])


def test_a_short_duration_leaves_the_mission_incomplete() -> None:
    result = fly_mission(START, 0.0, 22.0, SQUARE, duration_s=30.0)
    assert not result.completed and result.passed == ()
    assert result.sim_time_s == pytest.approx(30.0)
    assert result.trajectory["t_s"].iloc[-1] == pytest.approx(30.0)


def test_bad_rates_raise_parameter_errors() -> None:
    with pytest.raises(FlightParameterError, match="record_rate_hz"):
        fly_mission(START, 0.0, 22.0, SQUARE, record_rate_hz=7.0)
    with pytest.raises(FlightParameterError, match="duration_s"):
        fly_mission(START, 0.0, 22.0, SQUARE, duration_s=-1.0)
