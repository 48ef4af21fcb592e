"""benchmarks/peer_bluesky.py without BlueSky: the rebuild of encounters into BlueSky's stack
commands and scenario text (positions, speeds, waypoints, vertical rates, maneuvers), the
verdicts from a sim's samples, their comparison, and the one line it prints when BlueSky is
absent. Flying in BlueSky needs its own venv (the script's docstring); not run here."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from types import ModuleType

import pytest

from encounters import load, sample
from encounters.types import Environment

ROOT = Path(__file__).parents[2]
SCRIPT = ROOT / "benchmarks" / "peer_bluesky.py"
LIBRARY = ROOT / "encounters" / "library"
REF = (52.0, 4.0)


@pytest.fixture(scope="module")
def peer() -> ModuleType:
    spec = importlib.util.spec_from_file_location("peer_bluesky", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["peer_bluesky"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _fields(command: str) -> list[str]:
    return command.split()


def test_the_ownship_and_intruders_start_where_the_encounter_puts_them(peer: ModuleType) -> None:
    encounter = load(LIBRARY / "head-on.toml")
    pair = peer.rebuild(encounter, "E7", REF)
    assert pair.ownship == "E7O" and pair.intruders == ("E7I1",)
    creates = [c for t, c in pair.commands if c.startswith("CRE ")]
    assert all(t == 0.0 for t, _ in pair.commands)  # no maneuver: everything at the start
    specs = [
        (
            encounter.ownship.position_ned,
            encounter.ownship.heading_rad,
            encounter.ownship.airspeed_mps,
        )
    ] + [(i.position_ned, i.heading_rad, i.speed_mps) for i in encounter.intruders]
    assert len(creates) == len(specs)
    for command, (position, heading, speed) in zip(creates, specs, strict=True):
        _, acid, _, lat, lon, hdg, alt_ft, cas_kt = _fields(command)
        north, east = peer.latlon_to_ned(float(lat), float(lon), REF)
        assert math.hypot(north - position[0], east - position[1]) < 1e-3
        assert float(alt_ft) * 0.3048 == pytest.approx(-position[2], abs=1e-4)
        assert float(hdg) == pytest.approx(math.degrees(heading) % 360.0, abs=1e-5)
        # CAS for the true airspeed at that altitude: about sqrt(rho / rho0) of it, low and slow
        _, rho = peer.isa(-position[2])
        cas = float(cas_kt) * 1852.0 / 3600.0
        assert cas == pytest.approx(speed * math.sqrt(rho / 1.225), rel=2e-3)
        assert peer.cas_to_tas(cas, -position[2]) == pytest.approx(speed, abs=1e-4)
    waypoints = [c for _, c in pair.commands if c.startswith("ADDWPT ")]
    assert len(waypoints) == len(encounter.ownship.waypoints_ned)
    for command, wp in zip(waypoints, encounter.ownship.waypoints_ned, strict=True):
        _, acid, lat, lon, alt_ft, _ = _fields(command)
        assert acid == "E7O"
        north, east = peer.latlon_to_ned(float(lat), float(lon), REF)
        assert math.hypot(north - wp[0], east - wp[1]) < 1e-3
        assert float(alt_ft) * 0.3048 == pytest.approx(-wp[2], abs=1e-4)
    order = [c for _, c in pair.commands]
    assert order[order.index(waypoints[-1]) + 1] == "LNAV E7O ON"


def test_speeds_at_sea_level_are_calibrated_as_true(peer: ModuleType) -> None:
    assert peer.tas_to_cas(30.0, 0.0) == pytest.approx(30.0, abs=1e-9)
    assert peer.tas_to_cas(30.0, 1000.0) < 30.0


def test_a_climbing_intruder_gets_its_rate_and_a_target_beyond_the_flight(
    peer: ModuleType,
) -> None:
    encounter = load(LIBRARY / "climbing-through.toml")
    intruder = encounter.intruders[0]
    assert intruder.vertical_rate_mps > 0 and not intruder.maneuvers
    pair = peer.rebuild(encounter, "", REF)
    (alt,) = [c for _, c in pair.commands if c.startswith("ALT I1 ")]
    _, _, target_ft, vs_fpm = _fields(alt)
    assert float(vs_fpm) * 0.3048 / 60.0 == pytest.approx(intruder.vertical_rate_mps, abs=1e-5)
    end = -intruder.position_ned[2] + intruder.vertical_rate_mps * encounter.duration_s
    assert float(target_ft) * 0.3048 > end


def test_maneuvers_become_timed_commands_from_the_intruders_state(peer: ModuleType) -> None:
    encounter = load(LIBRARY / "paper-three-intruders.toml")
    pair = peer.rebuild(encounter, "", REF)
    timed = [(t, c) for t, c in pair.commands if t > 0.0]
    # intruder-3 at t = 10 s: turn right at 3 deg/s to 39 deg, descend at 1 m/s to 190 m,
    # speed up at 1 m/s^2 to 26 m/s
    assert [t for t, _ in timed] == [10.0] * 5
    words = {c.split()[0]: c.split() for _, c in timed}
    # BlueSky turns at g tan(bank) / V: the bank for 3 deg/s at 22 m/s
    bank = float(words["BANK"][2])
    assert 9.80665 * math.tan(math.radians(bank)) / 22.0 == pytest.approx(math.radians(3.0))
    assert float(words["HDG"][2]) == pytest.approx(39.0)
    assert float(words["ALT"][2]) * 0.3048 == pytest.approx(190.0)
    assert float(words["ALT"][3]) * 0.3048 / 60.0 == pytest.approx(-1.0)  # down: to 190 m
    assert float(words[peer.AX][2]) == pytest.approx(1.0)
    assert peer.cas_to_tas(float(words["SPD"][2]) * 1852 / 3600, 200.0) == pytest.approx(26.0)
    text = peer.scenario_text(pair.commands)
    assert text.splitlines()[0].startswith("00:00:00.00>CRE O UAS ")
    assert "00:00:10.00>HDG I3 39.000000" in text.splitlines()
    assert "# 00:00:10.00 #AX I3 1.000000" in text.splitlines()  # no scenario command for it


def test_what_bluesky_cannot_fly_is_refused_by_name(peer: ModuleType) -> None:
    encounter = load(LIBRARY / "tabulated-weave.toml")
    with pytest.raises(peer.NotRebuilt, match="tabulated-weave: .* tabulated track"):
        peer.rebuild(encounter, "", REF)
    windy = replace(load(LIBRARY / "head-on.toml"), environment=Environment((3.0, 0.0, 0.0)))
    with pytest.raises(peer.NotRebuilt, match="wind"):
        peer.rebuild(windy, "", REF)


def test_sampled_encounters_are_rebuilt(peer: ModuleType) -> None:
    maneuvering = 0
    for index in range(20):
        encounter = sample(5, index)
        maneuvering += any(i.maneuvers for i in encounter.intruders)
        pair = peer.rebuild(encounter, f"E{index}", peer.batched_ref(index))
        assert [t for t, _ in pair.commands] == sorted(t for t, _ in pair.commands)
        assert len(pair.intruders) == len(encounter.intruders)
    assert maneuvering > 0  # the default model's maneuvers were among them


def test_batched_pairs_are_far_apart(peer: ModuleType) -> None:
    refs = [peer.batched_ref(i) for i in range(100)]
    assert len(set(refs)) == 100
    near = min(math.dist(a, b) for k, a in enumerate(refs) for b in refs[k + 1 :])
    assert near * 111e3 * math.cos(math.radians(60.0)) > 20e3  # beyond any detection range


def test_the_mvp_settings_are_our_resolvers_volume(peer: ModuleType) -> None:
    pair = peer.rebuild(load(LIBRARY / "head-on.toml"), "", REF)
    assert peer.settings_commands(False, [pair]) == ["ASAS OFF"]
    on = peer.settings_commands(True, [pair])
    assert on[:2] == ["ASAS ON", "RESO MVP"]
    assert float(on[2].split()[1]) * 1852.0 == pytest.approx(609.6 + 50.0, abs=1e-3)
    assert float(on[3].split()[1]) * 0.3048 == pytest.approx(76.2 + 15.0, abs=1e-3)
    assert on[4] == "DTLOOK 60" and on[5:] == ["RESOOFF I1"]


def test_verdicts_need_both_distances_inside_at_once(peer: ModuleType) -> None:
    # close horizontally while far vertically, then close vertically while far: no NMAC
    apart = peer.verdicts([100.0, 400.0], [50.0, 10.0])
    assert apart == {"nmac": False, "lowc": True, "min_horizontal_m": 100.0}
    assert peer.verdicts([152.3], [30.4])["nmac"] is True
    assert peer.verdicts([152.4], [0.0])["nmac"] is False  # strictly inside, as Volume
    assert peer.verdicts([609.5], [-76.1]) == {
        "nmac": False,
        "lowc": True,
        "min_horizontal_m": 609.5,
    }
    assert peer.verdicts([700.0, 609.6], [0.0, 0.0])["lowc"] is False
    both = peer.combine([peer.verdicts([1000.0], [0.0]), peer.verdicts([100.0], [0.0])])
    assert both == {"nmac": True, "lowc": True, "min_horizontal_m": 100.0}


def test_agreement_counts_each_verdict_and_names_the_differences(peer: ModuleType) -> None:
    ours = {
        "a": {"nmac": True, "lowc": True},
        "b": {"nmac": False, "lowc": True},
        "c": {"nmac": False, "lowc": False},
    }
    theirs = {
        "a": {"nmac": True, "lowc": True},
        "b": {"nmac": True, "lowc": True},
        "c": {"nmac": False, "lowc": True},
        "d": {"nmac": True, "lowc": True},
    }
    got = peer.agreement(ours, theirs)
    assert got["n"] == 3  # d: flown by one side only
    assert got["nmac"] == {"agree": 2, "differ": ["b"], "ours": 1, "theirs": 2}
    assert got["lowc"] == {"agree": 2, "differ": ["c"], "ours": 2, "theirs": 3}


@pytest.mark.parametrize("python", ["missing", "without-bluesky"])
def test_without_bluesky_it_says_so_in_one_line_and_exits_0(
    python: str, tmp_path: Path, peer: ModuleType
) -> None:
    interpreter = str(tmp_path / "nothing") if python == "missing" else sys.executable
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--bluesky-python", interpreter],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [peer.skip_line(peer.default_venv())]
    assert "pip install bluesky-simulator" in done.stdout and done.stderr == ""


def test_the_table_states_the_figures_it_is_given(peer: ModuleType) -> None:
    runs = {
        "bluesky-single-off": (3.0, 2.0),
        "bluesky-single-mvp": (3.5, 2.5),
        "bluesky-batched-off": (0.5, 0.2),
        "bluesky-batched-mvp": (0.6, 0.25),
        "wellclear-none": (1.0, 0.1),
        "wellclear-mvp": (1.2, 0.3),
    }
    same = {
        "n": 4,
        "nmac": {"agree": 4, "differ": [], "ours": 1, "theirs": 1},
        "lowc": {"agree": 3, "differ": ["rnd-5-2"], "ours": 3, "theirs": 2},
    }
    result = {
        "medians": {k: {"start_s": s, "flight_s": f} for k, (s, f) in runs.items()},
        "n": 4,
        "seed": 5,
        "rounds": 2,
        "workers": 1,
        "bluesky": "1.1.1",
        "simdt_s": 0.05,
        "date": "D",
        "commit": "C",
        "load_before": "1.0",
        "load_after": "2.0",
        "skipped": [],
        "verdicts_repeat": True,
        "agreement": {
            "unequipped": {"single": same, "batched": same},
            "equipped": {"single": same, "batched": same},
        },
    }
    lines = peer.markdown(result, "cmd").splitlines()
    assert "| BlueSky, the pairs in one sim (off / MVP) | 0.500 / 0.600 | 0.200 / 0.250 |" in lines
    assert "| wellclear batch, none / mvp (1 worker) | 1.000 / 1.200 | 0.100 / 0.300 |" in lines
    # 0.1 / 0.2 and 1.0 / 0.5
    assert (
        "- wellclear none / BlueSky batched (unequipped): flight only 0.50, with start-up 2.00."
    ) in lines
    agree = [line for line in lines if line.startswith("- Unequipped")][0]
    assert ("loss of well clear 3/4 (ours 3, BlueSky's 2; differ: rnd-5-2)") in agree
    assert "NMAC 4/4 (ours 1, BlueSky's 1)" in agree
