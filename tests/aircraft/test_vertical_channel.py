"""The vertical channel flies like the airframe: JSBSim flies the Aerosonde and its autopilot.

A +50 m altitude step at 22 m/s reaches 90 % within 8 s with under 5 % overshoot and the
airspeed within 2 m/s of its command, in calm air and in moderate turbulence; descents do not
overspeed. In turbulence the airspeed is judged on its 1 s mean: moderate turbulence alone
moves the airspeed by +-1.3 m/s in level flight (seeds 0-3, 40 s), and descents against level
flight in the same turbulence.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.flight.ownship import Ownship
from tests.crossing import first_time

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

START_M = 200.0
SAMPLE_S = 0.05


def fly_step(
    step_m: float,
    turbulence: str | None,
    seed: int = 0,
    airspeed_mps: float = 22.0,
    seconds: float = 40.0,
) -> np.ndarray:
    """Rows (t, altitude, climb rate, airspeed) every SAMPLE_S after an altitude command step."""
    ship = Ownship((0.0, 0.0, -START_M), 0.0, airspeed_mps, seed=seed, turbulence=turbulence)
    ship.command(altitude_m=START_M + step_m)
    rows = []
    for _ in range(round(seconds / SAMPLE_S)):
        ship.run(SAMPLE_S)
        s = ship.state
        rows.append((s.time_s, -s.position_ned[2], -s.velocity_ned[2], s.airspeed_mps))
    return np.array(rows)


def one_second_mean(x: np.ndarray) -> np.ndarray:
    n = round(1.0 / SAMPLE_S)
    return np.convolve(x, np.ones(n) / n, mode="valid")


@pytest.mark.parametrize(("turbulence", "seed"), [(None, 0), ("moderate", 0), ("moderate", 3)])
def test_a_50_m_climb_reaches_90_percent_in_8_s(turbulence: str | None, seed: int) -> None:
    rows = fly_step(50.0, turbulence, seed)
    t, h, v = rows[:, 0], (rows[:, 1] - START_M) / 50.0, rows[:, 3]
    assert first_time(t, h >= 0.9, "90 % of the climb") <= 8.0
    assert h.max() < 1.05
    speed = v if turbulence is None else one_second_mean(v)
    assert np.abs(speed - 22.0).max() <= 2.0
    assert abs(h[t >= 30.0].mean() - 1.0) < 0.02  # and it stays there


def test_descents_do_not_overspeed_in_calm_air() -> None:
    rows = fly_step(-150.0, None, seconds=60.0)
    h, v = rows[:, 1] - START_M, rows[:, 3]
    assert v.max() <= 22.0 + 2.0
    assert v.min() >= 22.0 - 2.0
    assert abs(h[-100:].mean() + 150.0) < 0.5  # reached, in ~40 s at the 4 m/s limit
    assert rows[:, 2].min() > -5.5  # the descent rate overshoots its limit by < 1.5 m/s


@pytest.mark.parametrize("seed", [0, 3])
def test_descents_do_not_overspeed_in_turbulence(seed: int) -> None:
    """The gusts of moderate turbulence move even the 1 s mean airspeed by up to ~2 m/s
    over a minute; the descent adds less than 1 m/s to what level flight in the same
    turbulence (same seed: the same gusts in time) sees."""
    rows = fly_step(-150.0, "moderate", seed, seconds=60.0)
    level = fly_step(0.0, "moderate", seed, seconds=60.0)
    speed, level_speed = one_second_mean(rows[:, 3]), one_second_mean(level[:, 3])
    assert speed.max() <= level_speed.max() + 1.0
    assert speed.min() >= level_speed.min() - 1.0
    assert abs(rows[-100:, 1].mean() - START_M + 150.0) < 1.5


def test_the_climb_is_the_airframe_s_not_the_limiter_s() -> None:
    """The peak climb rate of the +50 m step is above the old 3 m/s limit and near the
    sustained full-throttle climb (~7 m/s at 22 m/s, tests/aircraft/oracles/book.py)."""
    rows = fly_step(50.0, None)
    assert 6.5 <= rows[:, 2].max() <= 10.0
