"""Reading DAIDALUS state files (encounters.daa): units, column variants, the bad-input corpus,
the mission along the ownship's track; the fixtures (our own, in DAIDALUS's shape) flown."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import encounters
from encounters.daa import encounter_from_daa, mission, read_daa
from encounters.errors import InputError

DATA = Path(__file__).parents[1] / "data"
DAA = DATA / "daa"
BAD = DATA / "bad_daa"
NMI, FT, KNOT, FPM = 1852.0, 0.3048, 1852.0 / 3600.0, 0.3048 / 60.0

# file -> (the line named, a phrase of the problem)
BAD_FILES = {
    "late-intruder.daa": ("line 6", "first appears at 1 s"),
    "no-header.daa": ("line 2", "without a header line"),
    "no-ownship.daa": ("line 3", "no ownship"),
    "no-velocity.daa": ("line 2", "vx vy vz or trk gs vs"),
    "not-a-number.daa": ("line 5", "'high' is not a number"),
    "not-finite.daa": ("line 5", "not finite"),
    "ownship-missing-in-step.daa": ("line 6", "not the ownship 'own'"),
    "short-row.daa": ("line 5", "7 fields, the header names 8"),
    "time-backwards.daa": ("line 8", "before the previous row's 1 s"),
    "twice-in-step.daa": ("line 6", "'intr' twice at 0 s"),
    "units-count.daa": ("line 3", "7 units for 8 columns"),
    "units-late.daa": ("line 4", "a units line must follow the header"),
    "unknown-unit.daa": ("line 3", "unknown unit [furlong] for sz"),
    "wrong-kind-unit.daa": ("line 3", "unknown unit [knot] for sx"),
}


def test_the_corpus_is_the_table() -> None:
    assert sorted(p.name for p in BAD.glob("*.daa")) == sorted(BAD_FILES)


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_a_bad_file_is_refused_naming_its_line(name: str) -> None:
    line, phrase = BAD_FILES[name]
    with pytest.raises(InputError) as info:
        encounter_from_daa(BAD / name)
    assert info.value.source == str(BAD / name)
    assert info.value.field == line
    assert phrase in info.value.problem


def test_units_are_converted_and_axes_mapped_to_ned() -> None:
    states = read_daa(DAA / "head-on.daa")
    assert states.names == ("own", "intr")
    t, p, v = states.of(1)
    assert t[0] == 0.0 and t[-1] == 90.0
    # intr: x = 80 ft east (given in nmi), y = 1.4 nmi north, z = 690 ft up, 58 knots south
    np.testing.assert_allclose(p[0], [1.4 * NMI, 80.0 * FT, -690.0 * FT], atol=0.01)
    np.testing.assert_allclose(v[0], [-58.0 * KNOT, 0.0, 0.0], atol=1e-9)
    _, p_own, v_own = states.of(0)
    np.testing.assert_allclose(v_own[:, 0], 43.0 * KNOT)
    np.testing.assert_allclose(p_own[10], [430.0 / 3600.0 * NMI, 0.0, -650.0 * FT], atol=0.01)


def test_without_a_units_line_the_daidalus_defaults_hold() -> None:
    given = read_daa(DAA / "head-on.daa")
    default = read_daa(DAA / "head-on-default-units.daa")
    np.testing.assert_array_equal(default.positions_ned, given.positions_ned)
    np.testing.assert_array_equal(default.velocities_ned, given.velocities_ned)


def test_geodetic_and_polar_columns() -> None:
    states = read_daa(DAA / "crossing-90.daa")
    assert states.origin_lat_lon_deg == (pytest.approx(37.1), pytest.approx(-76.4))
    t, p, v = states.of(1)
    # traffic: 0.5 nmi north, 0.62 nmi east, 760 ft, track 270 at 50 knots, -120 fpm
    np.testing.assert_allclose(p[0], [0.5 * NMI, 0.62 * NMI, -760.0 * FT], atol=0.05)
    np.testing.assert_allclose(v[0], [0.0, -50.0 * KNOT, 120.0 * FPM], atol=1e-9)
    # positions and velocities agree: 40 s of the stated velocity is the stated displacement
    np.testing.assert_allclose(p[40] - p[0], 40.0 * v[0], atol=0.1)


def test_time_starts_at_zero() -> None:
    text = (DAA / "head-on.daa").read_text()
    shifted = "\n".join(
        " ".join([*line.split()[:-1], str(float(line.split()[-1]) + 1000.0)])
        if line.startswith(("own ", "intr "))
        else line
        for line in text.splitlines()
    )
    path = Path(__file__).parent / "_shifted.daa"
    try:
        path.write_text(shifted)
        states = read_daa(path)
    finally:
        path.unlink()
    assert states.start_time_s == 1000.0 and states.times_s[0] == 0.0


def test_the_mission_follows_the_track_corner() -> None:
    # north 1500 m then east 1500 m at 22 m/s: the corner and the end are the waypoints
    leg = np.arange(0.0, 1500.0 + 1e-9, 22.0)
    north = np.concatenate([leg, np.full(len(leg), leg[-1])])
    east = np.concatenate([np.zeros(len(leg)), leg])
    track = np.column_stack([north, east, np.full(len(north), -200.0)])
    waypoints = mission(track, 22.0)
    assert len(waypoints) == 2
    np.testing.assert_allclose(waypoints[0][:2], [leg[-1], 0.0])
    np.testing.assert_allclose(waypoints[1][:2], [leg[-1], leg[-1]])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["head-on.daa", "crossing-90.daa"])
def test_a_fixture_imports_and_jsbsim_flies_it(name: str) -> None:
    from harness.flight.loop import run_encounter

    encounter, states = encounter_from_daa(DAA / name)
    encounters.validate(encounter, name)
    own0 = states.positions_ned[0]
    assert encounter.ownship.position_ned == pytest.approx(tuple(own0))
    assert math.degrees(encounter.ownship.heading_rad) == pytest.approx(0.0, abs=1e-9)
    result = run_encounter(encounter, "none")
    assert result.ok
    t_file, p_file, _ = states.of(1)
    flown = result.trajectory[result.trajectory["object"] == states.names[1]]
    on_rows = flown[np.isin(np.round(flown["t_s"].to_numpy(), 6), t_file)]
    assert len(on_rows) >= 0.9 * len(t_file)
    idx = np.searchsorted(t_file, np.round(on_rows["t_s"].to_numpy(), 6))
    got = on_rows[["north_m", "east_m", "down_m"]].to_numpy()
    assert np.abs(got - p_file[idx]).max() < 1e-6  # the track passes through the file's states
    # the ownship flew its mission: it ends near the file's last ownship state
    own = result.trajectory[result.trajectory["object"] == "ownship"]
    _, p_own, _ = states.of(0)
    end = own[["north_m", "east_m", "down_m"]].to_numpy()[-1]
    assert np.hypot(*(end[:2] - p_own[-1][:2])) < 30.0
