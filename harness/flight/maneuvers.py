"""Flight-test manoeuvres flown by the Ownship and its autopilot: the figures an aircraft's
documentation quotes and its tests hold to bounds (docs/x8.py, tests/aircraft/test_x8.py).

Each manoeuvre starts from the level trim at `altitude_m`, heading north, and returns its
samples as a numpy array, one row a sample, so that a document and a test summarise the
same flight."""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import jsbsim
import numpy as np

from aircraft import AIRCRAFT_DIR
from harness.flight.ownship import Ownship
from harness.flight.trim import FT

ALTITUDE_M = 200.0
SETTLE_S = 2.0  # level flight before a step is commanded


def level(aircraft: str | Path, airspeed_mps: float, altitude_m: float = ALTITUDE_M) -> Ownship:
    """The aircraft trimmed level at airspeed_mps, heading north, autopilot engaged."""
    return Ownship((0.0, 0.0, -altitude_m), 0.0, airspeed_mps, aircraft=aircraft)


STEP_COLUMNS = (
    "t_s",
    "course_rad",
    "roll_rad",
    "beta_rad",
    "altitude_m",
    "airspeed_mps",
    "climb_mps",
)


def step_response(
    aircraft: str | Path,
    airspeed_mps: float,
    *,
    course_rad: float | None = None,
    altitude_m: float | None = None,
    seconds: float = 20.0,
    every_s: float = 0.05,
) -> np.ndarray:
    """A course or altitude step commanded after SETTLE_S of level flight: STEP_COLUMNS every
    `every_s` for `seconds` (t_s from the command)."""
    ship = level(aircraft, airspeed_mps)
    ship.run(SETTLE_S)
    ship.command(course_rad=course_rad, altitude_m=altitude_m)
    rows = []
    for _ in range(round(seconds / every_s)):
        ship.run(every_s)
        s = ship.state
        rows.append(
            (
                s.time_s - SETTLE_S,
                s.course_rad,
                s.roll_rad,
                ship.get("aero/beta-rad"),
                -s.position_ned[2],
                s.airspeed_mps,
                -s.velocity_ned[2],
            )
        )
    ship.close()
    return np.array(rows)


TURN_COLUMNS = ("t_s", "course_rad", "roll_rad", "beta_rad")


def steady_turn(
    aircraft: str | Path, airspeed_mps: float, bank_rad: float, seconds: float = 25.0
) -> np.ndarray:
    """The autopilot turning at its bank limit, set so that it holds bank_rad (the command
    stays 3 % inside the limit), a quarter turn always to go: TURN_COLUMNS every 0.1 s."""
    ship = level(aircraft, airspeed_mps)
    ship.set("ap/bank-limit-rad", bank_rad / 0.97)
    rows = []
    for _ in range(round(seconds / 0.1)):
        ship.command(course_rad=ship.state.course_rad + math.pi / 2)
        ship.run(0.1)
        s = ship.state
        rows.append((s.time_s, s.course_rad, s.roll_rad, ship.get("aero/beta-rad")))
    ship.close()
    return np.array(rows)


def turn_rate(turn: np.ndarray, from_s: float = 10.0) -> float:
    """The steady part's turn rate (rad/s): a line through the unwrapped course from from_s."""
    steady = turn[:, 0] >= from_s
    return float(np.polyfit(turn[steady, 0], np.unwrap(turn[:, 1])[steady], 1)[0])


def bare_model(aircraft: str) -> jsbsim.FGFDMExec:
    """A quiet JSBSim executive with a shipped aircraft's model loaded, its systems from its
    folder's Systems/; no trim, no autopilot engaged (for evaluations at set conditions)."""
    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(AIRCRAFT_DIR))
    fdm.set_systems_path(str(AIRCRAFT_DIR / aircraft / "Systems"))
    if not fdm.load_model(aircraft):
        raise RuntimeError(f"JSBSim could not load {aircraft}")
    return fdm


class LiftPeak(NamedTuple):
    cl: float
    alpha_rad: float
    residual_moment_lbsft: float  # the largest pitching moment the elevator left


def trimmed_lift_maximum(
    aircraft: str,
    airspeed_mps: float = 15.0,
    altitude_m: float = ALTITUDE_M,
    alphas: np.ndarray | None = None,
) -> LiftPeak:
    """The peak of JSBSim's lift coefficient over `alphas` (default 0.15..0.30 rad), each with
    the elevator that zeroes its pitching moment at no pitch rate: the moment is linear in the
    elevator, so two evaluations give that elevator."""
    fdm = bare_model(aircraft)
    best = (-math.inf, 0.0)
    residual = 0.0
    for alpha in np.arange(0.15, 0.30, 0.0005) if alphas is None else alphas:
        fdm["ic/h-sl-ft"] = altitude_m / FT
        fdm["ic/vt-fps"] = airspeed_mps / FT
        fdm["ic/alpha-rad"] = float(alpha)
        fdm["ic/q-rad_sec"] = 0.0
        moments = []
        for cmd in (0.0, -0.5):
            fdm["fcs/elevator-cmd-norm"] = cmd
            fdm.run_ic()
            moments.append(fdm["moments/m-aero-lbsft"])
        fdm["fcs/elevator-cmd-norm"] = 0.5 * moments[0] / (moments[1] - moments[0])
        fdm.run_ic()
        residual = max(residual, abs(fdm["moments/m-aero-lbsft"]))
        cl = fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"])
        best = max(best, (cl, float(alpha)))
    return LiftPeak(best[0], best[1], residual)
