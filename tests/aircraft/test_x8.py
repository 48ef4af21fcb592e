"""The Skywalker X8 (aircraft/x8/) flown in JSBSim: against its reference, and through the library.

oracles/x8_reference.py rebuilds Gryte et al.'s (2018) model in numpy from the published
coefficients; here the JSBSim model's level trims (alpha, elevator, throttle within 3 %), a
30 deg bank turn (turn rate within 2 %, its rudderless sideslip within 0.3 deg) and the 1 g
stall speed (within 1 %) are checked against it. The autopilot's +50 m altitude step and 90 deg
course change are held to the bounds stated below, and every encounter in encounters/library
is flown with the X8, unequipped and equipped with the local-level planner: each flight ends
"ok", the unequipped ones have the NMAC their file expects, the equipped ones none.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import encounters
from aircraft import AIRCRAFT_DIR
from aircraft.data import load_aircraft
from harness.flight import maneuvers
from harness.flight.config import LoopConfig
from harness.flight.loop import run_encounter
from harness.flight.ownship import Ownship
from harness.flight.results import EncounterResult
from tests.aircraft.oracles import x8_reference as ref
from tests.crossing import first_time

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

ALTITUDE_M = 200.0


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def x8(airspeed_mps: float) -> Ownship:
    return Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, airspeed_mps, aircraft="x8")


@pytest.mark.parametrize("airspeed_mps", [18.0, 22.0])
def test_the_level_trim_is_the_reference_s(airspeed_mps: float) -> None:
    trim = x8(airspeed_mps).trim
    want = ref.trim(airspeed_mps, altitude_m=ALTITUDE_M)
    assert rel(trim.alpha_rad, want.alpha_rad) < 0.03
    assert rel(trim.elevator_rad, want.elevator_rad) < 0.03
    assert rel(trim.throttle_norm, want.throttle_norm) < 0.03


def test_the_trim_leaves_the_missing_rudder_alone() -> None:
    """The rudder command moves nothing on the X8: the trim keeps it at 0 (the solver would
    otherwise step on its round-off column without bound) and the trim is still level."""
    ship = x8(22.0)
    assert ship.get("fcs/rudder-cmd-norm") == 0.0
    assert ship.trim.rudder_rad == 0.0
    before = [ship.get(p) for p in ("accelerations/pdot-rad_sec2", "accelerations/rdot-rad_sec2")]
    assert np.abs(before).max() < 1e-4


def test_a_rudderless_trim_does_not_step_on_round_off(tmp_path: Path) -> None:
    """The X8 with another (physical) inertia: the rudder's Jacobian column is JSBSim's
    round-off (~1e-6 of the tolerance per unit), on which the solver, unless the trim zeroes
    such a column, steps the rudder to ~1e9 and fails; zeroed, the rudder stays at 0."""
    shutil.copytree(AIRCRAFT_DIR / "x8", tmp_path / "x8")
    xml = tmp_path / "x8" / "x8.xml"
    text = xml.read_text()
    for old, new in (
        ("1.2290 </ixx>", "0.340 </ixx>"),
        ("0.1702 </iyy>", "0.165 </iyy>"),
        ("0.8808 </izz>", "0.400 </izz>"),
        ("-0.9343 </ixz>", "0.031 </ixz>"),
    ):
        assert old in text
        text = text.replace(old, new)
    xml.write_text(text)
    ship = Ownship((0.0, 0.0, -ALTITUDE_M), 0.0, 22.0, aircraft=tmp_path / "x8")
    assert ship.trim.rudder_rad == 0.0 and ship.get("fcs/rudder-cmd-norm") == 0.0
    assert rel(ship.trim.alpha_rad, ref.trim(22.0, altitude_m=ALTITUDE_M).alpha_rad) < 0.03


def fly_turn(airspeed_mps: float, bank_rad: float) -> dict[str, float]:
    """The autopilot turning at its bank limit, set so that it holds bank_rad; the means over
    the steady part (10 s to 25 s of the turn)."""
    r = maneuvers.steady_turn("x8", airspeed_mps, bank_rad)
    steady = r[:, 0] >= 10.0
    return {
        "turn_rate": maneuvers.turn_rate(r),
        "roll": float(r[steady, 2].mean()),
        "beta": float(r[steady, 3].mean()),
    }


def test_a_30_degree_turn_is_the_reference_s() -> None:
    """Without a rudder the turn slips (the reference trims its sideslip free, 1.7 deg at
    22 m/s), and the side force of that slip makes it 7 % slower than a coordinated turn."""
    bank = math.radians(30.0)
    flown = fly_turn(22.0, bank)
    want = ref.trim(22.0, roll_rad=bank, altitude_m=ALTITUDE_M)
    assert flown["roll"] == pytest.approx(bank, abs=math.radians(0.2))
    assert rel(flown["turn_rate"], want.turn_rate_rps) < 0.02
    assert flown["beta"] == pytest.approx(want.beta_rad, abs=math.radians(0.3))
    coordinated = ref.G * math.tan(bank) / 22.0
    assert want.turn_rate_rps < 0.95 * coordinated


def test_the_stall_speed_is_the_reference_s() -> None:
    cl_max, alpha_max, residual = maneuvers.trimmed_lift_maximum("x8")
    assert residual < 1e-9  # the elevator found zeroes the pitching moment
    want_cl, want_alpha = ref.trimmed_lift_coefficient_max()
    assert rel(cl_max, want_cl) < 0.01
    assert alpha_max == pytest.approx(want_alpha, abs=0.002)
    rho = ref.density(ALTITUDE_M)
    assert rel(ref.stall_speed(cl_max, rho), ref.stall_speed(want_cl, rho)) < 0.01
    assert ref.stall_speed(want_cl, rho) == pytest.approx(9.57, abs=0.05)


def test_the_altitude_step() -> None:
    """+50 m at 22 m/s: 90 % within 10 s (the 5 m/s climb limit allows 8 s for the last 40 m),
    overshoot under 2 %, the airspeed within 1 m/s, the climb rate within 1 m/s of the limit."""
    r = maneuvers.step_response("x8", 22.0, altitude_m=ALTITUDE_M + 50.0, seconds=30.0)
    rise = r[:, 4] - ALTITUDE_M
    t90 = first_time(r[:, 0], rise >= 45.0, "90 % of the step")
    assert t90 <= 10.0
    assert rise.max() < 51.0
    assert np.abs(r[:, 5] - 22.0).max() < 1.0
    assert r[:, 6].max() < 6.0
    assert abs(rise[-1] - 50.0) < 0.5


def test_the_course_change() -> None:
    """90 deg at 22 m/s: within 5 deg of the new course in 10 s, overshoot under 5 deg, the bank
    within 31 deg, the sideslip (no rudder) within 4 deg, the altitude within 1 m."""
    r = maneuvers.step_response("x8", 22.0, course_rad=math.pi / 2)
    course = np.degrees(r[:, 1])
    assert first_time(r[:, 0], course >= 85.0, "85 deg of the 90") <= 10.0
    assert course.max() < 95.0
    assert abs(course[-1] - 90.0) < 0.5
    assert np.degrees(np.abs(r[:, 2])).max() < 31.0
    assert np.degrees(np.abs(r[:, 3])).max() < 4.0
    assert np.abs(r[:, 4] - ALTITUDE_M).max() < 1.0


Flights = dict[str, tuple[encounters.Encounter, dict[str, EncounterResult]]]


@pytest.fixture(scope="module")
def library_flights() -> Flights:
    cfg = LoopConfig(aircraft=load_aircraft("x8"))
    out: Flights = {}
    for path in encounters.library_files():
        enc = encounters.load(path)
        out[enc.id] = (enc, {eq: run_encounter(enc, eq, cfg) for eq in ("none", "local-level")})
    return out


def test_the_library_flown_with_the_x8(library_flights: Flights) -> None:
    """Every flight "ok"; unequipped, the NMAC each file expects; equipped, none, and where
    the unequipped flight had one, the planner ran and the path deviated."""
    assert len(library_flights) >= 10
    failed = {
        (eid, eq): (r.status, r.error)
        for eid, (_, rs) in library_flights.items()
        for eq, r in rs.items()
        if r.status != "ok"
    }
    assert not failed
    wrong = {
        eid: (enc.expect_nmac, rs["none"].nmac)
        for eid, (enc, rs) in library_flights.items()
        if enc.expect_nmac is not None and rs["none"].nmac != enc.expect_nmac
    }
    assert not wrong
    assert not [eid for eid, (_, rs) in library_flights.items() if rs["local-level"].nmac]
    for eid, (_, rs) in library_flights.items():
        if rs["none"].nmac:
            assert rs["local-level"].planner_cycles > 0, eid
            assert rs["local-level"].max_deviation_m > 20.0, eid


def test_the_library_flights_are_the_x8_s(library_flights: Flights) -> None:
    """The flights are the X8's, not the Aerosonde's: the unequipped paper encounter's
    ownship flies level at the X8's trim pitch (0.6 deg at 22 m/s; the Aerosonde's is 4.8)."""
    enc, rs = library_flights["paper-three-intruders"]
    own = rs["none"].trajectory[rs["none"].trajectory.object == "ownship"]
    x8_pitch = x8(22.0).trim.pitch_rad
    assert own.pitch_rad.median() == pytest.approx(x8_pitch, abs=math.radians(0.2))
    aerosonde = run_encounter(enc, "none")
    theirs = aerosonde.trajectory[aerosonde.trajectory.object == "ownship"]
    assert theirs.pitch_rad.median() > x8_pitch + math.radians(3.0)
