"""The TOML format: exact round trips, and one clear line for every bad file."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import encounters as E
from encounters.tomlfile import degrees_exact

BAD_DIR = Path(__file__).resolve().parents[1] / "data" / "bad_encounters"
BAD_FILES = sorted(BAD_DIR.glob("*.toml"))
REQUIRED = {
    "paper-three-intruders",
    "head-on",
    "crossing-left-45",
    "crossing-left-90",
    "crossing-left-135",
    "crossing-right-45",
    "crossing-right-90",
    "crossing-right-135",
    "overtaking",
    "overtaken",
    "climbing-through",
    "descending-through",
    "late-turn",
    "parallel-safe",
    "multi-intruder",
}


def test_library_has_the_required_files() -> None:
    names = {p.stem for p in E.library_files()}
    assert REQUIRED <= names
    assert len(names) >= 10


@pytest.mark.parametrize("path", E.library_files(), ids=lambda p: p.stem)
def test_library_file_round_trips_exactly(path: Path, tmp_path: Path) -> None:
    enc = E.load(path)
    assert enc.id == path.stem
    out = E.dump(enc, tmp_path / path.name)
    again = E.load(out)
    assert again == enc
    assert hash(again) == hash(enc)
    assert E.dumps(again) == E.dumps(enc)
    text = path.read_text()
    assert text.startswith("# ")  # a comment header says what it is
    assert enc.description


def test_sampled_encounters_round_trip_with_wind_and_turbulence(tmp_path: Path) -> None:
    cfg = E.RandomModelConfig(
        wind_speed_mps=(2.0, 8.0),
        turbulence_p=(("none", 0.4), ("light", 0.3), ("severe", 0.3)),
        importance_core_fraction=0.5,
        p_maneuver=1.0,
    )
    model = E.RandomEncounterModel(cfg)
    rng = np.random.default_rng(11)
    for k in range(40):
        enc = model.sample(rng)
        path = E.dump(enc, tmp_path / f"{k}.toml")
        assert E.load(path) == enc
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


def test_degrees_written_only_when_exact() -> None:
    rng = np.random.default_rng(5)
    found = 0
    for x in rng.uniform(-math.pi, math.pi, 2000):
        d = degrees_exact(float(x))
        if d is not None:
            assert math.radians(d) == x
            found += 1
    assert found > 1500  # most radians have an exact degree value
    for deg in (0.0, 45.0, -90.0, 135.0, 39.0, 3.0, -6.0, 271.5):
        assert degrees_exact(math.radians(deg)) == deg


def test_angles_in_radians_round_trip(tmp_path: Path) -> None:
    enc = E.load(E.library_file("head-on"))
    for x in np.random.default_rng(2).uniform(-3.0, 3.0, 200):
        if degrees_exact(float(x)) is None:
            break
    else:
        pytest.skip("no radian value without an exact degree value found")
    intr = replace(enc.intruders[0], heading_rad=float(x))
    enc = replace(enc, intruders=(intr,))
    text = E.dumps(enc)
    assert "heading_rad" in text
    assert E.load(E.dump(enc, tmp_path / "r.toml")) == enc


def test_dump_refuses_an_invalid_encounter(tmp_path: Path) -> None:
    enc = E.load(E.library_file("head-on"))
    bad = replace(enc, duration_s=-1.0)
    with pytest.raises(E.InputError, match="duration_s"):
        E.dump(bad, tmp_path / "bad.toml")
    assert not list(tmp_path.iterdir())


def _expected(path: Path) -> tuple[str, str]:
    lines = path.read_text().splitlines()
    field = lines[0].removeprefix("# expect-field: ")
    problem = lines[1].removeprefix("# expect-problem: ")
    return field, problem


def test_bad_corpus_is_large_and_its_base_is_good(tmp_path: Path) -> None:
    assert len(BAD_FILES) >= 30
    base = tmp_path / "base.toml"
    base.write_text((BAD_DIR / "base.toml.txt").read_text())
    E.load(base)


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_file_is_refused_with_one_line(path: Path) -> None:
    field, problem = _expected(path)
    with pytest.raises(E.InputError) as info:
        E.load(path)
    err = info.value
    assert err.source == str(path)
    assert err.field == field
    assert problem in err.problem
    assert "\n" not in str(err)
    assert str(err).startswith(f"{path}: {field}: ")


@pytest.mark.slow
def test_validate_cli_exit_codes() -> None:
    cmd = [sys.executable, "-m", "harness.cli", "validate"]
    good = subprocess.run(cmd + [str(p) for p in E.library_files()], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    assert good.stdout.count("ok ") == len(E.library_files())
    files = [str(E.library_files()[0])] + [str(p) for p in BAD_FILES]
    bad = subprocess.run(cmd + files, capture_output=True, text=True)
    assert bad.returncode == 2
    assert "Traceback" not in bad.stderr
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == len(BAD_FILES)
    for path, line in zip(BAD_FILES, lines, strict=True):
        field, problem = _expected(path)
        assert line.startswith(f"wellclear: error: {path}: {field}: ")
        assert problem in line
    missing = subprocess.run(cmd + ["/nonexistent/x.toml"], capture_output=True, text=True)
    assert missing.returncode == 2
    assert "Traceback" not in missing.stderr
    assert "/nonexistent/x.toml: <file>: cannot read" in missing.stderr


@pytest.mark.slow
def test_envelope_edges_validate_and_match_the_ownship() -> None:
    from encounters.validation import MAX_DURATION_S, MAX_HORIZONTAL_M, default_aircraft
    from harness.flight.ownship import Ownship

    envelope = default_aircraft().envelope

    enc = E.load(E.library_file("head-on"))
    own = enc.ownship
    low = -envelope.min_altitude_m
    for airspeed in envelope.airspeed_mps:  # a run long enough for the mission at either
        E.validate(replace(enc, duration_s=200.0, ownship=replace(own, airspeed_mps=airspeed)))
    start = (own.position_ned[0], own.position_ned[1], low)
    waypoints = tuple((n, e, low) for n, e, _ in own.waypoints_ned)
    E.validate(replace(enc, ownship=replace(own, position_ned=start, waypoints_ned=waypoints)))
    E.validate(replace(enc, duration_s=MAX_DURATION_S))
    far = (-MAX_HORIZONTAL_M, MAX_HORIZONTAL_M, enc.intruders[0].position_ned[2])
    E.validate(replace(enc, intruders=(replace(enc.intruders[0], position_ned=far),)))
    # harness.flight.ownship shares the limits: at both airspeed ends, 5 m up, it trims and flies;
    # just outside them it refuses.
    lo, hi = envelope.airspeed_mps
    for airspeed in (lo, hi):
        with Ownship((0.0, 0.0, low), 0.0, airspeed) as edge:
            edge.run(2.0)
            assert edge.state.airspeed_mps == pytest.approx(airspeed, abs=0.5)
    for airspeed, down in ((lo - 0.01, -200.0), (hi + 0.01, -200.0), (22.0, low + 0.01)):
        with pytest.raises(E.InputError):
            Ownship((0.0, 0.0, down), 0.0, airspeed)
        bad_own = replace(own, airspeed_mps=airspeed, position_ned=(0.0, 0.0, down))
        with pytest.raises(E.InputError, match="ownship"):
            E.validate(replace(enc, ownship=bad_own))
