"""The autopilot keeps its own limits: a +50 m altitude step, flown by JSBSim, never climbs
faster than the aircraft's [limits] climb_rate_mps nor pitches above its pitch_rad
(aircraft/*/aircraft.toml), on both shipped aircraft. The climb-rate and pitch integrators
must not wind up while the climb-rate command sits at its limit (issue 26, item 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aircraft.data import load_aircraft
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim

START_M = 200.0
SAMPLE_S = 1.0 / 120.0  # every JSBSim step at the default rate: a peak is not sampled past


def fly_step(aircraft: str, step_m: float, seconds: float = 40.0) -> np.ndarray:
    """Rows (t, altitude, climb rate, pitch, airspeed) after an altitude command step."""
    ship = Ownship((0.0, 0.0, -START_M), 0.0, 22.0, aircraft=aircraft)
    ship.command(altitude_m=START_M + step_m)
    rows = []
    for _ in range(round(seconds / SAMPLE_S)):
        ship.run(SAMPLE_S)
        s = ship.state
        rows.append((s.time_s, -s.position_ned[2], -s.velocity_ned[2], s.pitch_rad, s.airspeed_mps))
    ship.close()
    return np.array(rows)


@pytest.mark.parametrize("aircraft", ["aerosonde", "x8"])
@pytest.mark.parametrize("step_m", [50.0, 150.0])
def test_an_altitude_step_stays_within_the_climb_and_pitch_limits(
    aircraft: str, step_m: float
) -> None:
    limits = load_aircraft(aircraft).limits
    rows = fly_step(aircraft, step_m)
    climb, pitch = rows[:, 2], rows[:, 3]
    assert climb.max() <= limits.climb_rate_mps, (
        f"{aircraft}: climbs at {climb.max():.2f} m/s, limit {limits.climb_rate_mps}"
    )
    assert pitch.max() <= limits.pitch_rad, (
        f"{aircraft}: pitches to {math.degrees(pitch.max()):.1f} deg, "
        f"limit {math.degrees(limits.pitch_rad):.1f}"
    )
    # and the step is still flown: the limit is used, the altitude reached and held
    assert climb.max() >= 0.9 * limits.climb_rate_mps
    assert abs(rows[rows[:, 0] >= rows[-1, 0] - 5.0, 1].mean() - START_M - step_m) < 0.5
