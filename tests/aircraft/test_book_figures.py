"""The JSBSim Aerosonde, flown in JSBSim, against Beard & McLain's model (oracles/book.py).

Where the physics is the same (oracles.book.Book.wellclear(): the book's equations with the
model's three choices, C_D_p 0.043, C_n_p -0.069, elevator drag C_D_de |de|) the level and
turning trims agree within 3 %, the turn rate within 2 %, the stall speed within 1 % and an
aileron step yaws the airframe the book's way. The expected differences from the book's own
values (C_D_p 0 in its table) are pinned as such: the throttle and the full-throttle climb.
"""

from __future__ import annotations

import math

import jsbsim
import numpy as np
import pytest

from harness.flight import maneuvers
from harness.flight.ownship import Ownship
from tests.aircraft.oracles import book

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

ALTITUDE_M = 200.0
SAME = book.Book.wellclear()
FT = 0.3048


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("airspeed_mps", [22.0, 25.0])
def test_the_level_trim_is_the_book_s(airspeed_mps: float) -> None:
    trim = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, airspeed_mps).trim
    ref = SAME.trim(airspeed_mps, altitude_m=ALTITUDE_M)
    assert rel(trim.alpha_rad, ref.alpha_rad) < 0.03
    assert rel(trim.elevator_rad, ref.elevator_rad) < 0.03
    assert rel(trim.throttle_norm, ref.throttle_norm) < 0.03


def fly_turn(airspeed_mps: float, bank_rad: float) -> dict[str, float]:
    """The autopilot turning at its bank limit, set so that it holds bank_rad; the means over
    the steady part (10 s to 25 s of the turn)."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, airspeed_mps)
    ship.set("ap/bank-limit-rad", bank_rad / 0.97)  # the command stays 3 % inside the limit
    rows = []
    for _ in range(250):
        s = ship.state
        ship.command(course_rad=s.course_rad + math.pi / 2)  # always a quarter turn to go
        ship.run(0.1)
        rows.append(
            (
                ship.state.time_s,
                ship.state.course_rad,
                ship.state.roll_rad,
                ship.get("aero/alpha-rad"),
                ship.get("fcs/elevator-pos-rad"),
                ship.get("fcs/throttle-pos-norm"),
                ship.get("aero/beta-rad"),
            )
        )
    r = np.array(rows)
    steady = r[:, 0] >= 10.0
    course = np.unwrap(r[:, 1])
    rate = np.polyfit(r[steady, 0], course[steady], 1)[0]
    return {
        "turn_rate": float(rate),
        "roll": float(r[steady, 2].mean()),
        "alpha": float(r[steady, 3].mean()),
        "elevator": float(r[steady, 4].mean()),
        "throttle": float(r[steady, 5].mean()),
        "beta": float(r[steady, 6].mean()),
    }


def test_a_30_degree_turn_is_the_book_s() -> None:
    """The autopilot's rudder (washed-out yaw damper + sideslip P) leaves ~0.5 deg of
    sideslip in the turn; its side force slows the turn by ~3 % against a coordinated one,
    so the book's turn is trimmed at the sideslip flown."""
    bank = math.radians(30.0)
    flown = fly_turn(25.0, bank)
    ref = SAME.trim(25.0, roll_rad=bank, altitude_m=ALTITUDE_M, sideslip_rad=flown["beta"])
    assert flown["roll"] == pytest.approx(bank, abs=math.radians(0.2))
    assert abs(flown["beta"]) < math.radians(1.0)
    assert rel(flown["turn_rate"], ref.turn_rate_rps) < 0.02
    assert rel(flown["alpha"], ref.alpha_rad) < 0.03
    assert rel(flown["elevator"], ref.elevator_rad) < 0.03
    assert rel(flown["throttle"], ref.throttle_norm) < 0.03


def test_the_stall_speed_is_the_book_s() -> None:
    """C_L,max of the JSBSim model's lift (alpha swept in JSBSim, elevator 0) and the 1 g stall
    speed at sea level, against eq. 4.9's."""
    cl_max, alpha_max = measured_lift_maximum()
    ref_cl, ref_alpha = book.lift_coefficient_max()
    assert rel(cl_max, ref_cl) < 0.01
    assert alpha_max == pytest.approx(ref_alpha, abs=0.02)  # the table's 0.02 rad spacing
    assert rel(book.stall_speed(cl_max), book.stall_speed(ref_cl)) < 0.01
    assert book.stall_speed(ref_cl) == pytest.approx(11.5, abs=0.05)


def measured_lift_maximum() -> tuple[float, float]:
    """(C_L,max, alpha) from JSBSim's lift at alphas 0.30..0.50 rad, elevator 0, no pitch rate."""
    fdm = load_model()
    best = (-math.inf, 0.0)
    for alpha in np.arange(0.30, 0.50, 0.0025):
        fdm["ic/h-sl-ft"] = ALTITUDE_M / FT
        fdm["ic/vt-fps"] = 22.0 / FT
        fdm["ic/alpha-rad"] = float(alpha)
        fdm["ic/q-rad_sec"] = 0.0
        fdm["fcs/elevator-cmd-norm"] = 0.0
        fdm.run_ic()
        assert fdm["aero/alpha-rad"] == pytest.approx(alpha, abs=1e-6)
        assert fdm["fcs/elevator-pos-rad"] == 0.0
        lift = fdm["forces/fwz-aero-lbs"]  # the lift, JSBSim's wind-axis z force, up
        cl = lift / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"])
        best = max(best, (cl, float(alpha)))
    return best


def load_model() -> jsbsim.FGFDMExec:
    return maneuvers.bare_model("aerosonde")


def test_an_aileron_step_yaws_the_airframe_the_book_s_way() -> None:
    """+5 deg aileron from the level trim: the roll-yaw cross inertia (the book's Jxz > 0) turns
    the rolling moment into a positive yaw acceleration (the book's r' = G4 l + G8 n)."""
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0)
    ship.set("ap/engage", 0.0)
    step = math.radians(5.0)
    ship.set(
        "fcs/aileron-cmd-norm",
        ship.get("fcs/aileron-cmd-norm") + step / ship.get("fcs/aileron-max-rad"),
    )
    ship.run(ship.dt_s)  # one step: accelerations of the new aileron at the trimmed rates
    r_dot = ship.get("accelerations/rdot-rad_sec2")
    ref = SAME.aileron_yaw_acceleration(22.0, step, altitude_m=ALTITUDE_M)
    assert ref > 0.0
    assert r_dot > 0.0
    assert rel(r_dot, ref) < 0.05
    assert ship.get("accelerations/pdot-rad_sec2") > 0.0  # and it rolls right


def test_the_expected_differences_from_the_book_s_own_values() -> None:
    """C_D_p 0.043 where App. E's table has 0 (an L/D of ~65): more throttle in trim, and
    the full-throttle climb at 22 m/s falls from the book's 8.57 m/s to ~7."""
    own = book.Book()
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0)
    assert ship.trim.throttle_norm > 1.1 * own.trim(22.0, altitude_m=ALTITUDE_M).throttle_norm
    # the book's published trim at 25 m/s (ch. 5, its motor, C_D_p 0): throttle 0.6768
    assert own.trim(25.0).throttle_norm == pytest.approx(0.6768, abs=0.002)
    assert own.climb_rate(22.0, ALTITUDE_M) == pytest.approx(8.57, abs=0.02)
    assert SAME.climb_rate(22.0, ALTITUDE_M) == pytest.approx(7.0, abs=0.1)
    # JSBSim's excess power at full throttle, level at 22 m/s, against the same model's
    drag_n = ship.get("fcs/motor-thrust-n")
    ship.set("ap/engage", 0.0)
    ship.set("fcs/throttle-cmd-norm", 1.0)
    ship.run(ship.dt_s)
    excess = (ship.get("fcs/motor-thrust-n") - drag_n) * 22.0 / (book.MASS_KG * book.G)
    trim = SAME.trim(22.0, altitude_m=ALTITUDE_M)
    full = book.propeller(1.0, 22.0, book.density(ALTITUDE_M))[0]
    assert rel(excess, (full - trim.thrust_n) * 22.0 / (book.MASS_KG * book.G)) < 0.02
