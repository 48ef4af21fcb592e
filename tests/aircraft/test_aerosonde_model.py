"""Static checks of the Aerosonde JSBSim model: trim, stall speed, climb performance."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from aircraft import AIRCRAFT_DIR
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

MASS_KG = 11.0
G = 9.80665
RHO_SL = 1.225
WING_M2 = 0.55


def lift_table() -> np.ndarray:
    root = ET.parse(AIRCRAFT_DIR / "aerosonde" / "aerosonde.xml").getroot()
    fn = root.find(".//axis[@name='LIFT']/function[@name='aero/force/lift-alpha']")
    assert fn is not None
    data = fn.find(".//tableData")
    assert data is not None and data.text is not None
    return np.array([float(v) for v in data.text.split()]).reshape(-1, 2)


def test_lift_curve_has_the_stall_blend() -> None:
    table = lift_table()
    alpha, cl = table[:, 0], table[:, 1]
    # linear below stall: CL0 + CLa alpha
    lin = np.abs(alpha) <= 0.3
    assert cl[lin] == pytest.approx(0.23 + 5.61 * alpha[lin], abs=0.02)
    # flat plate well past stall: 2 sign(a) sin^2 a cos a
    post = np.abs(alpha) >= 0.6
    flat = 2 * np.sign(alpha[post]) * np.sin(alpha[post]) ** 2 * np.cos(alpha[post])
    assert cl[post] == pytest.approx(flat, abs=0.02)
    assert 0.40 <= alpha[np.argmax(cl)] <= 0.47  # the peak is at the blend


@pytest.mark.parametrize("airspeed_mps", [22.0, 25.0])
def test_trim_is_plausible(airspeed_mps: float) -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, airspeed_mps)
    trim = ship.trim
    assert trim.airspeed_mps == pytest.approx(airspeed_mps, abs=0.01)
    assert 0.02 <= trim.alpha_rad <= 0.12  # 1..7 deg
    assert trim.pitch_rad == pytest.approx(trim.alpha_rad, abs=1e-6)  # level flight
    # the throttle is the motor's voltage share (V_in / 44.4 V): the book trims at 0.68 at 25 m/s
    # with no parasitic drag, our C_D_p 0.043 needs a few more volts
    assert 0.6 <= trim.throttle_norm <= 0.85
    assert abs(trim.elevator_rad) < 0.35
    assert abs(trim.aileron_rad) < 0.02 and abs(trim.rudder_rad) < 0.02


def test_trim_speed_trend() -> None:
    slow, fast = Ownship((0, 0, -200), 0.0, 22.0).trim, Ownship((0, 0, -200), 0.0, 25.0).trim
    assert fast.alpha_rad < slow.alpha_rad
    assert fast.throttle_norm > slow.throttle_norm  # past minimum-drag speed? no: more drag
    assert fast.elevator_rad > slow.elevator_rad  # less nose-up elevator when faster


def test_stall_speed_well_below_cruise() -> None:
    cl_max = lift_table()[:, 1].max()
    v_stall = np.sqrt(2 * MASS_KG * G / (RHO_SL * WING_M2 * cl_max))
    assert v_stall < 0.7 * 22.0
    # and JSBSim trims the model at 14 m/s, slower than the autopilot's floors
    assert Ownship((0.0, 0.0, -200.0), 0.0, 14.0).trim.alpha_rad < 0.3


def test_full_throttle_climb_rate_is_that_of_the_book_s_motor() -> None:
    """Excess power at full throttle: climb rate = (T_full - D) V / W at 22 m/s, with the
    book's motor (tests/aircraft/test_book_figures.py has the book's own figure)."""
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    drag_n = ship.get("fcs/motor-thrust-n")  # thrust = drag in trim
    ship.set("ap/engage", 0.0)
    ship.set("fcs/throttle-cmd-norm", 1.0)
    ship.run(ship.dt_s)  # the propeller is at its steady speed: one step
    thrust_n = ship.get("fcs/motor-thrust-n")
    weight_n = ship.get("inertia/weight-lbs") * 4.4482216
    climb_mps = (thrust_n - drag_n) * ship.state.airspeed_mps / weight_n
    assert 6.0 <= climb_mps <= 8.0
