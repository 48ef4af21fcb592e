"""The aircraft as data: aircraft.toml's every key checked, the folder's parts, the aircraft a
file or --aircraft names flown in JSBSim, its limits reaching the autopilot, the manifest and
the report naming it, a resume with another aircraft refused."""

from __future__ import annotations

import json
import re
import shutil
import tomllib
from pathlib import Path

import pytest
import tomli_w

import encounters
from aircraft.data import (
    AIRCRAFT_DIR,
    LIMIT_PROPERTIES,
    AircraftFileError,
    load_aircraft,
    shipped_aircraft,
)
from encounters.errors import InputError
from encounters.random_model import MODELS_DIR
from harness.cli.main import main
from harness.flight.config import LoopConfig
from harness.flight.configfile import loop_config_from_dict
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

AEROSONDE = AIRCRAFT_DIR / "aerosonde"
LIBRARY = Path(__file__).parents[2] / "encounters" / "library"
HEAD_ON = LIBRARY / "head-on.toml"
TOML = tomllib.loads((AEROSONDE / "aircraft.toml").read_text())
KEYS = [("name",), ("reference",)] + [
    (table, key) for table in ("envelope", "limits") for key in TOML[table]
]


def copy(tmp_path: Path, folder_name: str = "aerosonde", /, **changes: object) -> Path:
    """The Aerosonde's folder copied to tmp_path/copies/<folder_name> (the model renamed with
    the folder), aircraft.toml's keys changed ("envelope.min_altitude_m": value; None
    deletes)."""
    folder = tmp_path / "copies" / folder_name
    shutil.copytree(AEROSONDE, folder, ignore=shutil.ignore_patterns("__pycache__"))
    if folder_name != "aerosonde":
        (folder / "aerosonde.xml").rename(folder / f"{folder_name}.xml")
    if not changes:
        return folder
    doc = tomllib.loads((folder / "aircraft.toml").read_text())
    for dotted, value in changes.items():
        *tables, key = dotted.split(".")
        table = doc
        for t in tables:
            table = table[t]
        if value is None:
            del table[key]
        else:
            table[key] = value
    (folder / "aircraft.toml").write_text(tomli_w.dumps(doc))
    return folder


def short_head_on(tmp_path: Path, aircraft: str | None = None, seconds: float = 8.0) -> Path:
    """head-on.toml cut to `seconds` (a flight in a few seconds), naming `aircraft`: a run
    covers its mission and the closest approach, so the mission is cut to one waypoint 174 m
    ahead (two turn radii at 22 m/s and 30 deg: 171 m, flown in 7.9 s) and the intruder starts
    where it meets the ownship at three quarters of the run."""
    doc = tomllib.loads(HEAD_ON.read_text())
    doc["duration_s"] = seconds
    doc["ownship"]["waypoints_ned_m"] = [[174.0, 0.0, -200.0]]
    doc["intruders"][0]["position_ned_m"] = [(22.0 + 30.0) * 0.75 * seconds, -15.0, -210.0]
    if aircraft is not None:
        doc["aircraft"] = aircraft
    path = tmp_path / "encounters" / "head-on-short.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(tomli_w.dumps(doc))
    return path


def one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


# -- the loader ---------------------------------------------------------------------------


def test_the_aerosonde_s_data_are_what_the_python_constants_were() -> None:
    a = load_aircraft("aerosonde")
    assert (a.name, a.model, a.source) == ("Aerosonde", "aerosonde", "aerosonde")
    assert a.envelope.airspeed_mps == (14.0, 28.0) and a.envelope.min_altitude_m == 5.0
    assert (a.envelope.stall_airspeed_mps, a.envelope.stall_alpha_rad) == (12.0, 0.42)
    assert (a.limits.bank_rad, a.limits.climb_rate_mps) == (0.5236, 7.0)
    assert (a.limits.descent_rate_mps, a.limits.pitch_rad) == (4.0, 0.45)
    assert "aerosonde" in shipped_aircraft()
    # the autopilot's XML defaults are the same values (the Ownship overwrites them)
    xml = (AEROSONDE / "Systems" / "aerosonde_autopilot.xml").read_text()
    for key, prop in LIMIT_PROPERTIES.items():
        found = re.search(rf'<property value="([^"]+)"> {re.escape(prop)} </property>', xml)
        assert found and float(found.group(1)) == getattr(a.limits, key), prop


@pytest.mark.parametrize("key", KEYS, ids=".".join)
def test_every_key_is_required(tmp_path: Path, key: tuple[str, ...]) -> None:
    folder = copy(tmp_path, **{".".join(key): None})
    with pytest.raises(AircraftFileError) as info:
        load_aircraft(folder)
    assert str(info.value) == f"{folder / 'aircraft.toml'}: {'.'.join(key)}: missing key"


BAD_VALUES = {
    "name": ("", "expected a non-empty string"),
    "reference": (3, "expected a non-empty string"),
    "envelope.airspeed_mps": ([28.0, 14.0], "expected 0 < low < high"),
    "envelope.cruise_airspeed_mps": (30.0, "is outside [14, 28]"),
    "envelope.min_altitude_m": (-1.0, "is outside [0, inf]"),
    "envelope.stall_airspeed_mps": (15.0, "is outside (0, 14]"),
    "envelope.stall_alpha_rad": ("0.4", "expected a number"),
    "limits.bank_rad": (2.0, "is outside (0, 1.5708]"),
    "limits.climb_rate_mps": (0.0, "is outside (0, inf]"),
    "limits.descent_rate_mps": (-4.0, "is outside (0, inf]"),
    "limits.pitch_rad": (True, "expected a number"),
}


@pytest.mark.parametrize("dotted", sorted(BAD_VALUES))
def test_every_key_is_checked(tmp_path: Path, dotted: str) -> None:
    assert {".".join(k) for k in KEYS} == set(BAD_VALUES)  # every key has its bad value
    value, problem = BAD_VALUES[dotted]
    folder = copy(tmp_path, **{dotted: value})
    with pytest.raises(AircraftFileError) as info:
        load_aircraft(folder)
    assert str(info.value).startswith(f"{folder / 'aircraft.toml'}: {dotted}: "), info.value
    assert problem in info.value.problem, info.value


def test_unknown_keys_and_a_broken_file_are_refused(tmp_path: Path) -> None:
    folder = copy(tmp_path, **{"limits.yaw_rad": 1.0})
    with pytest.raises(AircraftFileError, match=r"aircraft.toml: limits.yaw_rad: unknown key"):
        load_aircraft(folder)
    (folder / "aircraft.toml").write_text("name = [")
    with pytest.raises(AircraftFileError, match=r"aircraft.toml: <toml>: not TOML"):
        load_aircraft(folder)


@pytest.mark.parametrize(
    ("part", "field"),
    [
        ("aerosonde.xml", "aerosonde.xml"),
        ("aircraft.toml", "aircraft.toml"),
        ("Systems", "Systems"),
    ],
)
def test_a_folder_without_one_of_its_three_parts_is_refused(
    tmp_path: Path, part: str, field: str
) -> None:
    folder = copy(tmp_path)
    target = folder / part
    shutil.rmtree(target) if target.is_dir() else target.unlink()
    with pytest.raises(AircraftFileError) as info:
        load_aircraft(folder)
    assert (info.value.source, info.value.field) == (str(folder), field)


def test_names_and_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(AircraftFileError, match=r"^no-such: aircraft: no such aircraft"):
        load_aircraft("no-such")
    folder = copy(tmp_path, "mine")
    monkeypatch.chdir(tmp_path)
    assert load_aircraft("copies/mine").folder == folder  # a path, from the working directory
    assert load_aircraft("./mine", base=tmp_path / "copies").source == str(folder)


def test_the_digest_follows_every_file(tmp_path: Path) -> None:
    folder = copy(tmp_path)
    before = load_aircraft(folder).sha256
    assert before == load_aircraft(AEROSONDE).sha256  # the same files, elsewhere
    autopilot = folder / "Systems" / "aerosonde_autopilot.xml"
    gain = 'value="1.2"> ap/gain/course-kp'
    text = autopilot.read_text()
    assert text.count(gain) == 1
    # one gain changed, the file's length kept: the bytes count, not only the size
    autopilot.write_text(text.replace(gain, gain.replace("1.2", "1.3")))
    assert load_aircraft(folder).sha256 != before


# -- the encounter file and the envelope ------------------------------------------------------


def test_an_encounter_is_checked_against_its_aircraft(tmp_path: Path) -> None:
    slow = copy(
        tmp_path,
        "slow",
        **{"envelope.airspeed_mps": [14.0, 20.0], "envelope.cruise_airspeed_mps": 18.0},
    )
    path = short_head_on(tmp_path, "../copies/slow")  # relative to the file
    with pytest.raises(
        InputError,
        match=r"ownship.airspeed_mps: 22.0 m/s is outside the "
        r"ownship's 14.0..20.0 m/s \(Aerosonde\)",
    ):
        encounters.load(path)
    # the aircraft the caller flies it with decides, over the file's
    assert encounters.load(path, load_aircraft("aerosonde")).aircraft == str(slow)
    # a smaller bank limit: the waypoints must be farther apart
    wide = copy(tmp_path, "wide", **{"limits.bank_rad": 0.015})
    with pytest.raises(InputError, match=r"waypoints_ned_m\[0\]: .* and a 0.8594 deg bank\)"):
        encounters.load(path, load_aircraft(wide))


def test_an_encounter_naming_a_missing_aircraft_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = short_head_on(tmp_path, "no-such-plane")
    assert main(["run", str(path), "--out", str(tmp_path / "run")]) == 2
    err = one_line(capsys)
    assert err.startswith(f"wellclear: error: {path}: aircraft: no-such-plane: no such"), err
    assert not (tmp_path / "run").exists()
    assert main(["validate", str(path)]) == 2
    assert f"{path}: aircraft: no-such-plane: no such" in capsys.readouterr().err
    # --aircraft overrides the file's
    bad = copy(tmp_path, "bad", **{"limits.pitch_rad": -1.0})
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--aircraft", str(bad)]) == 2
    assert one_line(capsys).endswith(
        f"{bad / 'aircraft.toml'}: limits.pitch_rad: -1.0 is outside (0, 1.5708]"
    )
    assert (
        main(
            [
                "batch",
                "--encounters",
                str(path),
                "--out",
                str(tmp_path / "b"),
                "--aircraft",
                "nowhere",
            ]
        )
        == 2
    )
    assert "arguments: --aircraft: nowhere: no such aircraft" in one_line(capsys)


def test_a_model_outside_the_aircraft_s_envelope_is_refused_up_front(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A model whose ownship the Aerosonde flies but the X8 cannot (15 m/s; 16-28 m/s), or
    that starts below the aircraft's floor: one line naming the model file and its key, and
    nothing written (before, each encounter became an error row)."""
    slow = tmp_path / "slow.toml"
    slow.write_text('name = "slow"\nownship_airspeed_mps = 15.0\n')
    out = tmp_path / "b"
    assert (
        main(["batch", "--model", str(slow), "--n", "2", "--out", str(out), "--aircraft", "x8"])
        == 2
    )
    assert one_line(capsys).endswith(
        f"{slow}: ownship_airspeed_mps: 15 m/s is outside the Skywalker X8's airspeeds [16, 28] m/s"
    )
    assert not out.exists()
    mitll = (MODELS_DIR / "mitll.toml").read_text()
    assert "airspeed_mps = 22.0" in mitll
    slow_mitll = tmp_path / "mitll-slow.toml"
    slow_mitll.write_text(mitll.replace("airspeed_mps = 22.0", "airspeed_mps = 15.0"))
    assert (
        main(
            ["batch", "--model", str(slow_mitll), "--n", "2", "--out", str(out), "--aircraft", "x8"]
        )
        == 2
    )
    assert one_line(capsys).endswith(
        f"{slow_mitll}: ownship.airspeed_mps: 15 m/s is outside "
        "the Skywalker X8's airspeeds [16, 28] m/s"
    )
    high_floor = copy(tmp_path, "high", **{"envelope.min_altitude_m": 250.0})
    assert (
        main(
            [
                "batch",
                "--model",
                "default",
                "--n",
                "2",
                "--out",
                str(out),
                "--aircraft",
                str(high_floor),
            ]
        )
        == 2
    )
    assert one_line(capsys).endswith(
        "<model default>: ownship_altitude_m: 200 m is below the "
        "Aerosonde's altitude floor of 250 m"
    )
    assert not out.exists()


def test_a_batch_flies_one_aircraft(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = copy(tmp_path, "other")
    mine = short_head_on(tmp_path, str(other))
    assert (
        main(["batch", "--encounters", str(HEAD_ON), str(mine), "--out", str(tmp_path / "b")]) == 2
    )
    err = one_line(capsys)
    assert f"{mine}: aircraft: {other}, but {HEAD_ON} flies aerosonde: one batch" in err


# -- flying it -------------------------------------------------------------------------------


def held_climb_rate(aircraft: object) -> float:
    """The climb rate (m/s) held from 8 to 14 s into a +100 m altitude step at 22 m/s (the
    altitude loop's rate limit holds it there; the overshoot of the rise has passed)."""
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft=aircraft)  # type: ignore[arg-type]
    ship.command(altitude_m=300.0)
    ship.run(8.0)
    start = ship.state.position_ned[2]
    ship.run(6.0)
    climbed = start - ship.state.position_ned[2]
    ship.close()
    return climbed / 6.0


def test_the_limits_reach_the_autopilot(tmp_path: Path) -> None:
    slow = copy(tmp_path, **{"limits.climb_rate_mps": 2.0, "limits.bank_rad": 0.3})
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft=slow)
    assert ship.get("ap/climb-rate-limit-mps") == 2.0 and ship.get("ap/bank-limit-rad") == 0.3
    ship.close()
    aerosonde = held_climb_rate("aerosonde")
    limited = held_climb_rate(slow)
    assert 6.5 < aerosonde < 7.5, aerosonde  # the Aerosonde's 7 m/s limit
    assert 1.8 < limited < 2.2, limited  # the copy's 2 m/s


def test_the_resolvers_take_the_aircraft_s_limits(tmp_path: Path) -> None:
    plane = load_aircraft(
        copy(
            tmp_path,
            **{
                "limits.climb_rate_mps": 5.0,
                "limits.descent_rate_mps": 2.5,
                "limits.bank_rad": 0.4,
            },
        )
    )
    cfg = LoopConfig().flying(plane)
    for resolver in (cfg.mvp, cfg.bands):
        assert (resolver.climb_rate_mps, resolver.bank_limit_rad) == (2.5, 0.4)
    aerosonde = LoopConfig().flying(load_aircraft())
    assert aerosonde.bands.climb_rate_mps == 4.0 and aerosonde.bands.bank_limit_rad == 0.5236
    with pytest.raises(InputError, match=r"^f.toml: equipage.bands.climb_rate_mps: set by the"):
        loop_config_from_dict({"equipage": {"bands": {"climb_rate_mps": 2.0}}}, "f.toml")


def test_a_copied_folder_flies_and_the_manifest_and_report_name_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = copy(tmp_path, "twin", name="Aerosonde twin", reference="a copy for the test")
    path = short_head_on(tmp_path)
    out = tmp_path / "batch"
    argv = [
        "batch",
        "--encounters",
        str(path),
        "--n",
        "1",
        "--equipage",
        "none",
        "--out",
        str(out),
        "--no-progress",
        "--workers",
        "1",
        "--aircraft",
        str(folder),
    ]
    assert main(argv) == 0, capsys.readouterr().err
    rows = (out / "encounters.csv").read_text()
    assert ",ok," in rows  # flown in JSBSim to its end
    manifest = json.loads((out / "manifest.json").read_text())
    flown = load_aircraft(folder)
    assert manifest["spec"]["loop"]["aircraft"] == {
        "source": str(folder),
        "name": "Aerosonde twin",
        "reference": "a copy for the test",
        "sha256": flown.sha256,
        "flight": flown.flight.record(),
    }
    # the manifest records the step flown, the aircraft's rate (the config sets none)
    assert manifest["spec"]["loop"]["dt_s"] == 1.0 / flown.flight.rate_hz
    for template in (manifest["rerun"], manifest["rerun_file"]):  # the re-runs fly it too
        assert template[template.index("--aircraft") + 1] == str(folder), template
    report = (out / "report.html").read_text()
    header = report.split('<p id="aircraft">', 1)[1].split("</p>", 1)[0]
    assert "<strong>Aerosonde twin</strong> (a copy for the test)" in header
    assert flown.sha256 in header

    # a resume with another aircraft, or with the same folder changed, is refused
    other = copy(tmp_path, "other")
    capsys.readouterr()
    assert main([*argv[:-1], str(other), "--resume"]) == 2
    err = one_line(capsys)
    assert (
        "manifest.json: spec.loop.aircraft.name: stored 'Aerosonde twin', this command 'Aerosonde'"
    ) in err, err
    (folder / "aircraft.toml").write_text(
        (folder / "aircraft.toml").read_text().replace("a copy for the test", "changed")
    )
    assert main([*argv, "--resume"]) == 2
    assert "spec.loop.aircraft.reference: stored 'a copy for the test'" in one_line(capsys)
    autopilot = folder / "Systems" / "aerosonde_autopilot.xml"
    (folder / "aircraft.toml").write_text(
        (folder / "aircraft.toml").read_text().replace("changed", "a copy for the test")
    )
    autopilot.write_text(autopilot.read_text() + "\n")
    assert main([*argv, "--resume"]) == 2
    assert "spec.loop.aircraft.sha256: stored" in one_line(capsys)
    assert json.loads((out / "manifest.json").read_text()) == manifest  # untouched


def test_run_names_the_aircraft_its_file_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = copy(tmp_path, "twin")
    path = short_head_on(tmp_path, "../copies/twin")
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--equipage", "none"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["loop"]["aircraft"]["source"] == str(folder)
    assert "--aircraft" not in manifest["command"]  # the file names it
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"


def test_every_point_of_a_sweep_flies_the_aircraft(tmp_path: Path) -> None:
    from harness.cli import sweep
    from harness.cli.main import build_parser

    folder = copy(tmp_path, "twin")
    args = build_parser().parse_args(
        [
            "sweep",
            "--encounters",
            str(HEAD_ON),
            "--n",
            "1",
            "--out",
            str(tmp_path / "s"),
            "--set",
            "equipage.local-level.c_z=10,20",
            "--aircraft",
            str(folder),
        ]
    )
    plan = sweep.build_plan(args)
    flown = load_aircraft(folder)
    for spec in (plan.base, *(p.spec for p in plan.points)):
        assert spec.loop_config is not None and spec.loop_config.aircraft == flown
        assert spec.record().loop["aircraft"]["source"] == str(folder)
    assert f"--aircraft {folder}" in sweep._command(args)


def test_the_stall_floors_are_the_aircraft_s(tmp_path: Path) -> None:
    from harness.flight.errors import Diverged

    def fly_at(aircraft: object, airspeed_mps: float) -> None:
        ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0, aircraft=aircraft)  # type: ignore[arg-type]
        ship.command(airspeed_mps=airspeed_mps)
        try:
            ship.run(30.0)
        finally:
            ship.close()

    fly_at("aerosonde", 13.0)  # above its 12 m/s floor: flies on
    # caught at the first 0.1 s check below the 14 m/s floor (printed to 0.1 m/s)
    with pytest.raises(Diverged, match=r"\(stall\) .*: airspeed (13\.9|14\.0) m/s"):
        fly_at(copy(tmp_path, "high", **{"envelope.stall_airspeed_mps": 14.0}), 13.0)
    with pytest.raises(Diverged, match=r"\(stall\) at t=0.10 s: .*alpha 0.08 rad"):
        fly_at(copy(tmp_path, "low", **{"envelope.stall_alpha_rad": 0.05}), 22.0)
