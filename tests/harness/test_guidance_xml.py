"""The autopilot's guidance channel (aircraft/*/Systems/*_autopilot.xml, "AP guidance") flies
the path manager's field: JSBSim flies a mission with climbs, descents, fillets both ways and
a replan, and at every step the course and altitude the XML commanded are the ones the
Python reference (tests/harness/guidance_reference.py) gives for the same state, and the XML
switches where the reference does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.flight.guidance import GuidanceConfig, PathManager
from harness.flight.mission import GuidedOwnship
from harness.flight.ownship import Ownship
from tests.harness.guidance_reference import ReferencePathManager

pytestmark = pytest.mark.slow  # flies JSBSim

START = (0.0, 0.0, -200.0)
MISSION = [
    (700.0, 0.0, -230.0),  # climb on the first leg
    (700.0, 600.0, -230.0),  # right turn
    (1300.0, 700.0, -200.0),  # left turn, descent
    (1300.0, 100.0, -200.0),  # sharp right turn (> 90 deg)
    (2000.0, 0.0, -220.0),
]
REPLAN_AT_S = 110.0
REPLAN = [(1600.0, 900.0, -210.0), (2400.0, 900.0, -210.0)]
COURSE_TOL_RAD = 1e-4  # the channel reads the previous step's ground speed
ALTITUDE_TOL_M = 5e-3  # and east per rad of longitude at the segment's start


class _State:
    """What the reference reads, from the ownship's state after a step."""

    def __init__(self, ship: Ownship) -> None:
        s = ship.state
        self.time_s = s.time_s
        self.position_ned = s.position_ned
        self.velocity_ned = s.velocity_ned
        self.course_rad = s.course_rad


def _fly(aircraft: str) -> dict[str, list[float]]:
    config = GuidanceConfig.for_bank_limit(math.radians(30.0))
    ship = Ownship(START, 0.0, 22.0, aircraft=aircraft)
    dt = ship.dt_s
    pm = PathManager(MISSION, START, 22.0, config)
    ref = ReferencePathManager(MISSION, START, 22.0, config)
    guided = GuidedOwnship(ship, pm, 1.0 / dt)  # one JSBSim step a period: books at once
    out: dict[str, list[float]] = {"course": [], "altitude": [], "skipped": []}
    replanned = False
    while ship.state.time_s < 200.0:
        if not replanned and ship.state.time_s >= REPLAN_AT_S:
            guided.replace_ahead(REPLAN)
            ref.observe(ship.state, ship.get("ap/altitude-cmd-m"))
            ref.replace_ahead(REPLAN)
            replanned = True
        guided.step()
        state = _State(ship)
        if ship.get("ap/guidance/pn-m") != state.position_ned[0]:
            continue  # the channel did not run at this step (it runs every execrate steps)
        xml_mode = round(ship.get("ap/guidance/mode"))
        cmd = ref.update(state)  # the reference runs where the channel does
        # the reference switches one step after the XML (it sees the state the XML saw
        # one step on): compare where both fly the same leg in the same mode
        same = ref.leg_number == pm.leg_number and ref.mode == {0: "line", 1: "orbit"}.get(
            xml_mode, "done" if pm.done else "line"
        )
        if not same:
            out["skipped"].append(state.time_s)
            continue
        course_err = math.remainder(ship.get("ap/course-cmd-rad") - cmd.course_rad, 2 * math.pi)
        out["course"].append(abs(course_err))
        out["altitude"].append(abs(ship.get("ap/altitude-cmd-m") - cmd.altitude_m))
    out["passed"] = [p.time_s for p in pm.passed]
    out["ref_passed"] = [p.time_s for p in ref.passed]
    out["passed_points"] = [p.waypoint_ned for p in pm.passed]  # type: ignore[misc]
    out["ref_points"] = [p.waypoint_ned for p in ref.passed]  # type: ignore[misc]
    out["dt"] = [dt]
    ship.close()
    return out


@pytest.mark.parametrize("aircraft", ["aerosonde", "x8"])
def test_the_xml_commands_what_the_reference_field_does(aircraft: str) -> None:
    out = _fly(aircraft)
    dt = out["dt"][0]
    assert out["passed_points"] == out["ref_points"] == [*MISSION[:4], *REPLAN]
    # the same switches, each within a step of the reference's
    assert np.allclose(out["passed"], out["ref_passed"], atol=1.5 * dt)
    n = len(out["course"])
    assert n > 0.98 * (n + len(out["skipped"])) and n > 3900  # 200 s at >= 20 Hz
    assert max(out["course"]) < COURSE_TOL_RAD
    assert max(out["altitude"]) < ALTITUDE_TOL_M
