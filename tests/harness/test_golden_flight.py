"""Golden flight data: the ownship on a fixed mission, compared with stored trajectories.

The Aerosonde (JSBSim at its recorded rate, aircraft.toml [flight]), its autopilot
(aircraft/aerosonde/Systems/aerosonde_autopilot.xml) and the path manager (its channel at
20 Hz) fly MISSION for DURATION_S in calm air and in moderate turbulence with a fixed seed;
the state, the control surfaces and the guidance are sampled at SAMPLE_RATE_HZ.
tests/data/golden_flight/{case}.csv hold the flights as stored; every column is compared with
its tolerance in TOLERANCES, and a failure names the first time and column that differ.
Regenerate the data only on a deliberate change of the flight (aircraft, autopilot, trim,
guidance), and say why in the commit:

    python tests/data/golden_flight/regenerate.py

Flight is deterministic on one machine. The tolerances absorb the CSV's 10 significant
digits and another platform's floating-point round-off (a 1e-9 m shift of the start moves
no column by more than the CSV's rounding, 2 % of its tolerance) and catch a change of the
flight code: ap/gain/pitch-kp 1.0 -> 1.01 fails at t = 16 s in pitch_rad, the path
manager's k_path_per_m 0.04 -> 0.041 at t = 1.25 s in roll_rad. A trim moved within its own
tolerance passes; tests/test_expected_rows.py sees that. The turbulence comes from JSBSim's
generator (std::normal_distribution): another build of JSBSim may draw other numbers, and
then only the calm case holds.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.flight.guidance import PathManager
from harness.flight.mission import GuidedOwnship
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

DATA = Path(__file__).parents[1] / "data" / "golden_flight"

START_NED = (0.0, 0.0, -200.0)
HEADING_RAD = 0.0
AIRSPEED_MPS = 22.0
# 500 m north; turn right, climb 30 m over 500 m east; turn left, 500 m north level; turn
# right, descend 30 m over 500 m east: turns both ways, a climb and a descent in the 90 s.
MISSION = [
    (500.0, 0.0, -200.0),
    (500.0, 500.0, -230.0),
    (1000.0, 500.0, -230.0),
    (1000.0, 1000.0, -200.0),
]
DURATION_S = 90.0
GUIDANCE_RATE_HZ = 20.0
SAMPLE_RATE_HZ = 4.0
CASES: dict[str, dict[str, object]] = {
    "calm": {"seed": 0, "turbulence": None},
    "moderate-seed-7": {"seed": 7, "turbulence": "moderate"},
}
CONTROLS = {
    "elevator_rad": "fcs/elevator-pos-rad",
    "aileron_rad": "fcs/aileron-pos-rad",
    "rudder_rad": "fcs/rudder-pos-rad",
    "throttle_norm": "fcs/throttle-pos-norm",
}
# Absolute tolerance of each column (its unit); None: exactly equal.
TOLERANCES: dict[str, float | None] = {
    "t_s": 1e-9,
    "north_m": 1e-4,
    "east_m": 1e-4,
    "down_m": 1e-4,
    "airspeed_mps": 1e-5,
    "course_rad": 1e-6,
    "heading_rad": 1e-6,
    "roll_rad": 1e-6,
    "pitch_rad": 1e-6,
    "elevator_rad": 1e-6,
    "aileron_rad": 1e-6,
    "rudder_rad": 1e-6,
    "throttle_norm": 1e-6,
    "cross_track_m": 1e-4,
    "leg": None,
    "mode": None,
}
ANGLES = ("course_rad", "heading_rad")  # compared modulo 2 pi


def fly(seed: int, turbulence: str | None) -> pd.DataFrame:
    """MISSION flown for DURATION_S; one row every 1 / SAMPLE_RATE_HZ s, from t = 0."""
    ship = Ownship(START_NED, HEADING_RAD, AIRSPEED_MPS, seed=seed, turbulence=turbulence)
    pm = PathManager(MISSION, START_NED, AIRSPEED_MPS)
    guided = GuidedOwnship(ship, pm, GUIDANCE_RATE_HZ)
    every = round(GUIDANCE_RATE_HZ / SAMPLE_RATE_HZ)
    rows = []
    state = guided.state
    for k in range(round(DURATION_S * GUIDANCE_RATE_HZ) + 1):
        if k > 0:
            guided.step()
        if k % every:
            continue
        state = guided.state
        guided.figures()  # the path manager's cross-track, leg and mode from the autopilot
        rows.append(
            {
                "t_s": state.time_s,
                "north_m": state.position_ned[0],
                "east_m": state.position_ned[1],
                "down_m": state.position_ned[2],
                "airspeed_mps": state.airspeed_mps,
                "course_rad": state.course_rad,
                "heading_rad": state.heading_rad,
                "roll_rad": state.roll_rad,
                "pitch_rad": state.pitch_rad,
                **{column: ship.get(prop) for column, prop in CONTROLS.items()},
                "cross_track_m": pm.cross_track_m,
                "leg": pm.leg_number,
                "mode": pm.mode,
            }
        )
    ship.close()
    return pd.DataFrame(rows, columns=list(TOLERANCES))


def write(frame: pd.DataFrame, path: Path) -> None:
    frame.to_csv(path, index=False, float_format="%.10g", lineterminator="\n")


def read(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, dtype={"leg": np.int64, "mode": str}, keep_default_na=False)


def first_difference(got: pd.DataFrame, want: pd.DataFrame) -> str | None:
    """The earliest (time, column) where `got` leaves `want` by more than the tolerance."""
    if list(got.columns) != list(want.columns):
        return f"columns {list(got.columns)}, stored {list(want.columns)}"
    if len(got) != len(want):
        return f"{len(got)} rows, stored {len(want)}"
    bad = np.zeros((len(want), len(want.columns)), dtype=bool)
    for j, column in enumerate(want.columns):
        tol = TOLERANCES[column]
        g, w = got[column].to_numpy(), want[column].to_numpy()
        if tol is None:
            bad[:, j] = g != w
            continue
        delta = g.astype(np.float64) - w.astype(np.float64)
        if column in ANGLES:
            delta = (delta + math.pi) % (2.0 * math.pi) - math.pi
        bad[:, j] = ~(np.abs(delta) <= tol)  # NaN differs
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]  # row-major: the earliest time, then the first column
    column = want.columns[j]
    g, w = (frame[column].iloc[i] for frame in (got, want))
    return (
        f"first difference at t = {want['t_s'].iloc[i]:.2f} s, column {column!r}: "
        f"got {_plain(g)!r}, stored {_plain(w)!r} (tolerance {TOLERANCES[column]})"
    )


def _plain(value: object) -> object:
    return value.item() if isinstance(value, np.generic) else value


@pytest.mark.parametrize("case", sorted(CASES))
def test_flight_matches_the_golden_data(case: str) -> None:
    want = read(DATA / f"{case}.csv")
    got = fly(**CASES[case])  # type: ignore[arg-type]
    diff = first_difference(got, want)
    regenerate = "python tests/data/golden_flight/regenerate.py"
    assert diff is None, f"{case}: {diff} (a deliberate change of the flight? {regenerate})"


def test_the_golden_flights_fly_the_mission() -> None:
    """The stored flights are worth keeping: every corner flown, climb and descent followed."""
    for case in CASES:
        want = read(DATA / f"{case}.csv")
        assert want["t_s"].iloc[-1] == pytest.approx(DURATION_S)
        assert np.allclose(np.diff(want["t_s"]), 1.0 / SAMPLE_RATE_HZ)
        assert set(want["leg"]) == {0, 1, 2, 3} and set(want["mode"]) == {"line", "orbit", "done"}
        assert (-want["down_m"]).max() > 225.0  # the climb to 230 m
        assert -want["down_m"].iloc[-1] == pytest.approx(200.0, abs=5.0)  # and back down
        assert want["roll_rad"].max() > 0.3 and want["roll_rad"].min() < -0.3  # both ways
        gusts = 5.0 if CASES[case]["turbulence"] else 0.5
        assert (want["airspeed_mps"] - AIRSPEED_MPS).abs().max() < gusts
    calm, rough = (read(DATA / f"{case}.csv")["pitch_rad"].diff().abs() for case in sorted(CASES))
    assert rough.median() > 3.0 * calm.median()  # the turbulent case is turbulent


def test_first_difference_names_the_earliest_time_and_column() -> None:
    want = read(DATA / "calm.csv")
    assert first_difference(want.copy(), want) is None
    got = want.copy()
    got.loc[got.index[40], "roll_rad"] += 2e-6  # just over its tolerance
    got.loc[got.index[41], "north_m"] += 1.0  # later: not the first
    got.loc[got.index[10], "east_m"] += 0.5e-4  # within tolerance: no difference
    message = first_difference(got, want)
    assert message is not None
    assert message.startswith(f"first difference at t = {want['t_s'].iloc[40]:.2f} s, column")
    assert "'roll_rad'" in message
    got = want.copy()
    got.loc[got.index[5], "mode"] = "done"
    assert "column 'mode'" in (first_difference(got, want) or "")
    got = want.copy()
    got.loc[got.index[7], "course_rad"] += 2.0 * math.pi  # the same course
    assert first_difference(got, want) is None
    assert "rows" in (first_difference(want.iloc[:-1], want) or "")
