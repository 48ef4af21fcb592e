"""The .daa dialects DAIDALUS's readers accept (StateReader, SeparatedInput, DaidalusFileWalker
in ../shared/data/daidalus/format/), each a file of tests/data/daa_nasa written for these tests
from that description: blanks, tabs or commas; units lines with or without brackets, `unitless`
or `[]` for the name; geodetic and polar columns in every unit; a clock column; extra columns
read past; the wind a comment carries; a two-state file flown on; an airliner's file imported
as data and refused by validate and run for the Aerosonde's envelope. What the readers refuse
(or would read wrongly without a word) is refused in one line naming the line and the column.
JSBSim flies the imported files that say they fly."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import encounters
from encounters.daa import encounter_from_daa, read_daa
from encounters.errors import InputError
from encounters.geodesy import north_east_m
from harness.cli.main import main

NASA = Path(__file__).parents[1] / "data" / "daa_nasa"
OURS = Path(__file__).parents[1] / "data" / "daa"  # the fixtures test_daa.py flies
# NASA's jar (the shared data folder; DAIDALUS_JAR names another copy)
JAR = Path(os.environ.get("DAIDALUS_JAR", "/work/shared/data/daidalus/DAIDALUSv2.0.4.jar"))
DUMP = Path(__file__).with_name("DaaStates.java")  # DAIDALUS's StateReader, state by state
KN = 1852.0 / 3600.0
# The head-on every file of the first family holds (NED m, m/s at t = 0; straight lines).
HEAD_ON_OWN = ((0.0, 0.0, -200.0), (22.0, 0.0, 0.0))
HEAD_ON_INTR = ((2000.0, 20.0, -210.0), (-30.0, 0.0, 0.0))
HEAD_ON = (
    "spaces-and-tabs.daa",
    "commas-unitless.daa",
    "empty-name-unit.daa",
    "extra-columns.daa",
    "name-not-first.daa",
)
# The crossing of the second family (the geodetic files, mapped about the ownship's start).
CROSSING_OWN = ((0.0, 0.0, -213.36), (22.0, 0.0, 0.0))
CROSSING_INTR = ((900.0, 1300.0, -231.0), (0.0, -25.0, 0.6))
CROSSING = ("geodetic-polar.daa", "geodetic-rad-clock.daa", "geodetic-default-units.daa")
# bad/: file -> (the line named, a phrase of the problem)
BAD = {
    "no-altitude.daa": ("line 2", "the header needs the columns sx sy sz or lat lon alt"),
    "not-a-number-in-vz.daa": ("line 7", "column vz: 'high' is not a number"),
    "unitless-altitude.daa": ("line 3", "column sz: [unitless] is no unit for a number"),
    "wind-changes.daa": ("line 3", "the wind changes (line 2 gave another)"),
    "wind-not-a-number.daa": ("line 2", "the wind's speed 'forty' is not a finite number"),
    "wind-unknown-unit.daa": ("line 2", "unknown unit [furlong] for the wind's speed"),
}


def straight(start: tuple[tuple[float, ...], tuple[float, ...]], t: np.ndarray) -> np.ndarray:
    p, v = (np.asarray(x) for x in start)
    return p + np.outer(t, v)


def test_the_corpus_is_the_tables() -> None:
    files = {p.name for p in NASA.glob("*.daa")}
    assert files == {
        *HEAD_ON,
        *CROSSING,
        "wind-to.daa",
        "wind-from.daa",
        "short.daa",
        "airliner-envelope.daa",
    }
    assert {p.name for p in (NASA / "bad").glob("*.daa")} == set(BAD)


@pytest.mark.parametrize("name", HEAD_ON + CROSSING)
def test_each_dialect_reads_as_the_encounter_it_holds(name: str) -> None:
    states = read_daa(NASA / name)
    assert states.names == ("own", "intr")
    own, intr = (HEAD_ON_OWN, HEAD_ON_INTR) if name in HEAD_ON else (CROSSING_OWN, CROSSING_INTR)
    for k, truth in enumerate((own, intr)):
        t, p, v = states.of(k)
        assert t[0] == 0.0 and t[-1] == pytest.approx(70.0 if name in HEAD_ON else 80.0, abs=1e-4)
        # the files round their numbers: nmi to 6 decimals is 1.9 m
        np.testing.assert_allclose(p, straight(truth, t), atol=1.0)
        np.testing.assert_allclose(v, np.tile(truth[1], (len(t), 1)), atol=0.01)
    if name in CROSSING:
        assert states.origin_lat_lon_deg == (pytest.approx(37.1), pytest.approx(-76.4))
    if name == "geodetic-rad-clock.daa":
        assert states.start_time_s == 14 * 3600 + 5 * 60  # the clock's 14:05:00


def test_extra_columns_are_read_past() -> None:
    states = read_daa(NASA / "extra-columns.daa")
    assert states.extra_columns == (
        "heading",
        "airspeed",
        "alerter",
        "s_EW_std",
        "s_NS_std",
        "s_EN_std",
        "sz_std",
        "v_EW_std",
        "v_NS_std",
        "v_EN_std",
        "vz_std",
    )
    plain = read_daa(NASA / "spaces-and-tabs.daa")
    np.testing.assert_array_equal(states.positions_ned, plain.positions_ned)
    np.testing.assert_array_equal(states.velocities_ned, plain.velocities_ned)


@pytest.mark.parametrize(
    ("name", "wind", "airspeed"),
    [
        (
            "wind-to.daa",
            (40 * KN * math.cos(math.radians(350)), 40 * KN * math.sin(math.radians(350)), 0.0),
            25.0,
        ),
        ("wind-from.daa", (5.0, 0.0, 0.0), 22.0),
    ],
)
def test_the_wind_comment_is_the_encounter_s_wind(
    name: str, wind: tuple[float, float, float], airspeed: float, tmp_path: Path
) -> None:
    encounter, states = encounter_from_daa(NASA / name)
    assert states.wind_ned == pytest.approx(wind)
    assert encounter.environment.wind_ned == pytest.approx(wind)
    # the ownship's airspeed and heading are its velocity through the air, not over the ground
    assert encounter.ownship.airspeed_mps == pytest.approx(airspeed, abs=1e-3)
    assert math.degrees(encounter.ownship.heading_rad) == pytest.approx(0.0, abs=1e-3)
    out = tmp_path / "e.toml"
    assert main(["import", str(NASA / name), "--out", str(out)]) == 0
    assert encounters.load(out).environment.wind_ned == pytest.approx(wind)


@pytest.mark.slow  # flies JSBSim
def test_a_two_state_file_imports_and_flies_on_along_its_last_velocities(tmp_path: Path) -> None:
    encounter, states = encounter_from_daa(NASA / "short.daa")
    assert float(states.times_s.max()) == 1.0
    # 1948 m apart at 1 s, closing at 52 m/s: the closest approach at 38.46 s, then 10 s more
    assert encounter.duration_s == pytest.approx(1.0 + 1948.0 / 52.0 + 10.0, abs=1e-6)
    (end,) = encounter.ownship.waypoints_ned
    assert end == pytest.approx((22.0 * encounter.duration_s, 0.0, -200.0), abs=1e-6)
    (intruder,) = encounter.intruders
    assert intruder.track is not None and intruder.track.times_s[-1] == encounter.duration_s
    assert intruder.track.positions_ned[-1] == pytest.approx(
        (2000.0 - 30.0 * encounter.duration_s, 20.0, -210.0), abs=1e-6
    )
    path = tmp_path / "short.toml"
    assert main(["import", str(NASA / "short.daa"), "--out", str(path)]) == 0
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--equipage", "none"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"  # JSBSim flew it to its end


def test_an_encounter_outside_the_envelope_imports_and_validate_and_run_refuse_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "airliner.toml"
    assert main(["import", str(NASA / "airliner-envelope.daa"), "--out", str(path)]) == 0
    text = path.read_text()
    assert "airspeed_mps = 102.88" in text  # 200 knots, as the file gives it
    capsys.readouterr()
    expected = (
        f"{path}: ownship.airspeed_mps: 102.8888888888889 m/s is outside the "
        "ownship's 14.0..28.0 m/s (Aerosonde)"
    )
    assert main(["validate", str(path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"wellclear: error: {expected}"
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"wellclear: error: {expected}"
    assert not out.exists()


@pytest.mark.parametrize("name", sorted(BAD))
def test_what_the_readers_refuse_is_one_line_naming_the_line(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    line, phrase = BAD[name]
    with pytest.raises(InputError) as info:
        encounter_from_daa(NASA / "bad" / name)
    assert (info.value.source, info.value.field) == (str(NASA / "bad" / name), line)
    assert phrase in info.value.problem
    out = tmp_path / "e.toml"
    assert main(["import", str(NASA / "bad" / name), "--out", str(out)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"wellclear: error: {NASA / 'bad' / name}: {line}: ")
    assert not out.exists()


# -- against DAIDALUS's own reader ------------------------------------------------------------


@pytest.fixture(scope="module")
def daidalus() -> dict[str, list[list[str]]]:
    """What DAIDALUS's StateReader (the jar) reads from every good file, by file: its lines
    (aircraft, time, kind, three position and three velocity numbers; its buffer keeps the
    last 10 states of an aircraft)."""
    if shutil.which("java") is None or not JAR.is_file():
        pytest.skip(f"needs java and DAIDALUS's jar ({JAR})")
    files = sorted([*NASA.glob("*.daa"), *OURS.glob("*.daa")])
    done = subprocess.run(
        ["java", "-cp", str(JAR), str(DUMP), *map(str, files)],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    out: dict[str, list[list[str]]] = {}
    for line in done.stdout.splitlines():
        file, *fields = line.split("\t")
        out.setdefault(file, []).append(fields)
    return out


@pytest.mark.slow  # starts Java (DAIDALUS's reader)
@pytest.mark.parametrize(
    "path", sorted([*NASA.glob("*.daa"), *OURS.glob("*.daa")]), ids=lambda p: p.name
)
def test_every_state_is_the_one_daidalus_reads(
    path: Path, daidalus: dict[str, list[list[str]]]
) -> None:
    states = read_daa(path)
    theirs = daidalus[str(path)]
    assert theirs and theirs[0][0] != "error", theirs[:1]
    assert sorted({row[0] for row in theirs}) == sorted(states.names)
    for name, time, kind, *numbers in theirs:
        t, p, v = states.of(states.names.index(name))
        (k,) = np.flatnonzero(np.isclose(t + states.start_time_s, float(time), atol=1e-6))
        a, b, c, ve, vn, vu = map(float, numbers)
        if kind == "latlon":
            assert states.origin_lat_lon_deg is not None
            lat0, lon0 = (math.radians(x) for x in states.origin_lat_lon_deg)
            north, east = north_east_m(np.array(a), np.array(b), lat0, lon0)
            where = (float(north), float(east), -c)
        else:
            where = (b, a, -c)  # x east, y north, z up
        np.testing.assert_allclose(p[k], where, atol=1e-6)
        np.testing.assert_allclose(v[k], (vn, ve, -vu), atol=1e-9)
