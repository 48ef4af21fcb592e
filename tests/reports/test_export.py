"""reports.export: a flown run as csv, DAIDALUS .daa and Tacview ACMI; export -> import -> fly
reproduces the intruders' motion (JSBSim flies the ownship both times)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import encounters
from encounters.daa import encounter_from_daa, read_daa
from encounters.errors import InputError
from harness.cli.main import main
from reports.export import (
    OWNSHIP,
    lat_lon_deg,
    load_flight,
    to_acmi,
    to_csv,
    to_daa,
)

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

LIBRARY = encounters.LIBRARY_DIR


def _fly(tmp: Path, name: str, equipage: str = "local-level") -> Path:
    out = tmp / name
    assert (
        main(["run", str(LIBRARY / f"{name}.toml"), "--out", str(out), "--equipage", equipage]) == 0
    )
    return out


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("flown")
    names = ("tabulated-weave", "late-turn", "paper-three-intruders")
    runs = {name: _fly(tmp, name) for name in names}
    runs["head-on-none"] = _fly(tmp, "head-on", "none")
    return runs


@pytest.mark.parametrize("name", ["tabulated-weave", "late-turn", "paper-three-intruders"])
@pytest.mark.parametrize("rate", [1.0, 10.0])
def test_export_import_fly_reproduces_the_intruders(
    flown: dict[str, Path], tmp_path: Path, name: str, rate: float
) -> None:
    from harness.flight.loop import run_encounter

    flight = load_flight(flown[name], rate_hz=rate)
    assert flight.intruders_exact
    path = tmp_path / f"{name}.daa"
    path.write_text(to_daa(flight))
    imported, _ = encounter_from_daa(path)
    encounters.validate(imported, str(path))
    original = encounters.load(LIBRARY / f"{name}.toml")
    result = run_encounter(imported, "none")
    assert result.ok
    traj = result.trajectory
    worst = 0.0
    for spec in original.intruders:
        rows = traj[traj["object"] == spec.id]
        t = rows["t_s"].to_numpy(dtype=float)
        want, _ = spec.states_at(t)
        got = rows[["north_m", "east_m", "down_m"]].to_numpy(dtype=float)
        worst = max(worst, float(np.abs(got - want).max()))
    assert len(original.intruders) == len(imported.intruders)
    assert worst < 1.0, f"{name} at {rate} Hz: {worst:.3f} m"
    # the re-flown ownship starts where the flown one did, heading its way
    first = flight.states.iloc[0]
    assert imported.ownship.position_ned == pytest.approx(
        (first.north_m, first.east_m, first.down_m), abs=1e-3
    )


def test_daa_layout_and_velocities_consistent_with_positions(flown: dict[str, Path]) -> None:
    flight = load_flight(flown["late-turn"])
    lines = to_daa(flight).splitlines()
    body = [line for line in lines if not line.startswith("#")]
    assert body[0] == "NAME, sx, sy, sz, vx, vy, vz, time"
    assert body[1] == "[none], [m], [m], [m], [m/s], [m/s], [m/s], [s]"
    rows = [r.split(", ") for r in body[2:]]
    times = [float(r[-1]) for r in rows]
    assert times == sorted(times)
    starts = [r[0] for k, r in enumerate(rows) if k == 0 or times[k] != times[k - 1]]
    assert set(starts) == {OWNSHIP} and len(starts) == len(set(times))  # ownship first
    own = np.array([[float(x) for x in r[1:]] for r in rows if r[0] == OWNSHIP])
    pos, vel, t = own[:, 0:3], own[:, 3:6], own[:, 6]
    np.testing.assert_allclose(np.diff(t), 1.0)
    central = (pos[2:] - pos[:-2]) / 2.0
    np.testing.assert_allclose(vel[1:-1], central, atol=2e-4)  # 4-decimal rounding
    # x east, y north, z up: the first row is the ownship's start, 200 m up
    first = flight.states.iloc[0]
    assert own[0, 0] == pytest.approx(first.east_m, abs=1e-4)
    assert own[0, 1] == pytest.approx(first.north_m, abs=1e-4)
    assert own[0, 2] == pytest.approx(-first.down_m, abs=1e-4) and own[0, 2] > 0
    # what DAIDALUS reads is what was written
    states = read_daa_text(to_daa(flight))
    n = len(flight.states)
    np.testing.assert_allclose(
        states.positions_ned,
        flight.states[["north_m", "east_m", "down_m"]].to_numpy()[:n],
        atol=1e-4,
    )


def read_daa_text(text: str):  # type: ignore[no-untyped-def]
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "x.daa"
        path.write_text(text)
        return read_daa(path)


def test_csv_is_the_table_the_others_are_built_from(flown: dict[str, Path]) -> None:
    import io

    flight = load_flight(flown["paper-three-intruders"])
    table = pd.read_csv(io.StringIO(to_csv(flight)))
    assert list(table.columns) == [
        "t_s",
        "object",
        "north_m",
        "east_m",
        "down_m",
        "v_north_mps",
        "v_east_mps",
        "v_down_mps",
        "roll_deg",
        "pitch_deg",
        "heading_deg",
    ]
    assert set(table["object"]) == {OWNSHIP, "intruder-1", "intruder-2", "intruder-3"}
    firsts = table.groupby("t_s", sort=True)["object"].first()
    assert (firsts == OWNSHIP).all()
    # the ownship is the flown one: it matches trajectory.csv's samples on the 1 Hz grid
    traj = pd.read_csv(flown["paper-three-intruders"] / "trajectory.csv")
    own = traj[traj["object"] == OWNSHIP]
    own = own.set_index(np.round(own["t_s"], 3))
    mine = table[table["object"] == OWNSHIP].set_index("t_s")
    np.testing.assert_allclose(mine["north_m"], own.loc[mine.index, "north_m"], atol=1e-3)


ACMI_T = re.compile(r"^(\w+),T=([^,|]+)\|([^,|]+)\|([^,|]+)\|([^,|]+)\|([^,|]+)\|([^,|]+)")


def test_acmi_positions_map_back_and_nmac_is_an_event(flown: dict[str, Path]) -> None:
    flight = load_flight(flown["head-on-none"])
    reference = (45.5, -73.6)
    text = to_acmi(flight, encounters.Reference(*reference, 120.0))
    lines = text.splitlines()
    assert lines[:2] == ["FileType=text/acmi/tacview", "FileVersion=2.2"]
    assert any(line.startswith("0,ReferenceTime=") for line in lines)
    assert "0,ReferenceLatitude=45.500000,ReferenceLongitude=-73.600000" in lines
    named = [line for line in lines if ",Name=" in line]
    assert len(named) == 2 and all("Type=Air+FixedWing" in x and "Color=" in x for x in named)
    frames = [line for line in lines if line.startswith("#")]
    assert len(frames) == flight.states["t_s"].nunique()
    # T=lon|lat|alt relative to the reference maps back onto the NED states
    now, got = 0.0, []
    for line in lines:
        if line.startswith("#"):
            now = float(line[1:])
        m = ACMI_T.match(line)
        if m and m.group(1) == "100":
            got.append((now, float(m.group(2)), float(m.group(3)), float(m.group(4))))
    own = flight.states[flight.states["object"] == OWNSHIP]
    arr = np.array(got)
    lat, lon = lat_lon_deg(own["north_m"].to_numpy(), own["east_m"].to_numpy(), reference)
    np.testing.assert_allclose(arr[:, 0], own["t_s"])
    np.testing.assert_allclose(arr[:, 2] + reference[0], lat, atol=2e-7)  # ~2 cm
    np.testing.assert_allclose(arr[:, 1] + reference[1], lon, atol=2e-7)
    np.testing.assert_allclose(arr[:, 3], 120.0 - own["down_m"], atol=0.01)  # above sea level
    # 1 degree of latitude is ~111 km: the mapping has the scale of the earth
    north1, _ = lat_lon_deg(np.array([111_132.0]), np.array([0.0]), (0.0, 0.0))
    assert north1[0] == pytest.approx(1.0, abs=0.01)
    # head-on unequipped is an NMAC (the library says so): one event, when it begins, after
    # the one where the intruder comes within well clear
    events = [line for line in lines if "Event=Message" in line]
    assert [e.rsplit("|", 1)[1] for e in events] == [
        "loss of well clear with intruder-1",
        "NMAC with intruder-1",
    ]
    # both volumes are the ownship's engagement ranges (Tacview draws them about it)
    (own_props,) = [line for line in lines if "CallSign=ownship" in line]
    for prop in (
        "EngagementRange=609.6",
        "VerticalEngagementRange=76.2",
        "EngagementRange2=152.4",
        "VerticalEngagementRange2=30.48",
    ):
        assert f",{prop}," in f"{own_props},", prop


def test_refusals_name_what_is_wrong(flown: dict[str, Path], batch_dir: Path) -> None:
    with pytest.raises(InputError) as info:
        load_flight(flown["late-turn"], equipage="none")
    assert info.value.field == "equipage" and "flown: local-level" in info.value.problem
    with pytest.raises(InputError) as info:
        load_flight(batch_dir)
    assert info.value.field == "encounter" and "holds 4 encounters" in info.value.problem
    with pytest.raises(InputError) as info:
        load_flight(batch_dir, "rnd-1-0", rate_hz=10.0)
    assert info.value.field == "rate" and "stores 1 Hz" in info.value.problem


def test_a_batch_exports_with_the_sampled_intruders(batch_dir: Path) -> None:
    flight = load_flight(batch_dir, "rnd-1-0", "none")
    assert flight.intruders_exact  # the encounter re-sampled from the manifest's model
    from reports.rundir.parts import read_tracks

    tracks = read_tracks(batch_dir, ["rnd-1-0"])
    stored = tracks[(tracks["encounter_id"] == "rnd-1-0") & (tracks["equipage"] == "none")]
    for obj, rows in flight.states.groupby("object"):
        mine = rows.set_index("t_s")[["north_m", "east_m", "down_m"]]
        sel = stored[stored["object"] == obj]
        theirs = sel.set_index(np.round(sel["t_s"], 6))[["north_m", "east_m", "down_m"]]
        common = mine.index.intersection(theirs.index)
        assert len(common) >= len(mine) - 1
        err = np.abs(mine.loc[common].to_numpy() - theirs.loc[common].to_numpy()).max()
        assert err < 1e-6, obj
    assert math.isfinite(float(flight.states["v_north_mps"].abs().max()))


@pytest.mark.parametrize(("vertical_m", "events"), [(10.0, 1), (50.0, 0)])
def test_an_nmac_event_needs_both_horizontal_and_vertical(vertical_m: float, events: int) -> None:
    from reports.export import Flight

    t = np.arange(0.0, 21.0)
    own = pd.DataFrame(
        {
            "t_s": t,
            "object": OWNSHIP,
            "north_m": 20.0 * t,
            "east_m": 0.0,
            "down_m": -200.0,
            "v_north_mps": 20.0,
            "v_east_mps": 0.0,
            "v_down_mps": 0.0,
        }
    )
    # head-on along the same line, 10 m to the side: horizontally inside 152.4 m for ~8 s
    intr = own.assign(
        object="intruder-1",
        north_m=800.0 - 20.0 * t,
        east_m=10.0,
        down_m=-200.0 - vertical_m,
        v_north_mps=-20.0,
    )
    states = pd.concat([own, intr]).sort_values("t_s", kind="stable").reset_index(drop=True)
    encounter = encounters.load(LIBRARY / "head-on.toml")
    flight = Flight(Path("."), "x", "none", "run", 1.0, states, encounter, True)
    text = to_acmi(flight)
    assert sum("|NMAC with" in line for line in text.splitlines()) == events


def _acmi_rows(text: str, object_id: str) -> np.ndarray:
    """(time, lon, lat, alt, roll, pitch, yaw) of every T= line of one ACMI object."""
    now, got = 0.0, []
    for line in text.splitlines():
        if line.startswith("#"):
            now = float(line[1:])
        m = ACMI_T.match(line)
        if m and m.group(1) == object_id:
            got.append((now, *(float(m.group(k)) for k in range(2, 8))))
    return np.array(got)


def test_the_ownship_attitude_is_jsbsims_euler_angles(
    flown: dict[str, Path], tmp_path: Path
) -> None:
    import shutil

    run = flown["late-turn"]
    flight = load_flight(run, rate_hz=10.0)
    assert flight.attitude_flown
    traj = pd.read_csv(run / "trajectory.csv")
    own = traj[traj["object"] == OWNSHIP].set_index(
        np.round(traj["t_s"], 3)[traj["object"] == OWNSHIP]
    )
    mine = flight.states[flight.states["object"] == OWNSHIP]
    jsbsim = own.loc[np.round(mine["t_s"], 3)]
    np.testing.assert_allclose(mine["roll_deg"], np.degrees(jsbsim["roll_rad"]), atol=1e-9)
    np.testing.assert_allclose(mine["pitch_deg"], np.degrees(jsbsim["pitch_rad"]), atol=1e-9)
    np.testing.assert_allclose(
        mine["heading_deg"], np.mod(np.degrees(jsbsim["heading_rad"]), 360.0), atol=1e-9
    )
    acmi = _acmi_rows(to_acmi(flight), "100")
    np.testing.assert_allclose(acmi[:, 4], mine["roll_deg"], atol=0.051)  # 0.1 deg written
    np.testing.assert_allclose(acmi[:, 5], mine["pitch_deg"], atol=0.051)
    # the airframe's bank is the turn's: where the track turns hard, the same side and size
    derived = _derived_roll(mine)
    turning = np.abs(derived) > 10.0
    assert turning.sum() >= 20
    assert (np.sign(mine["roll_deg"].to_numpy()[turning]) == np.sign(derived[turning])).all()
    assert np.median(np.abs(mine["roll_deg"].to_numpy()[turning] - derived[turning])) < 5.0
    # a directory written before the loop recorded the angles exports its track's
    old = Path(shutil.copytree(run, tmp_path / "old"))
    traj.drop(columns=["roll_rad", "pitch_rad", "heading_rad"]).to_csv(
        old / "trajectory.csv", index=False
    )
    # a `wellclear run` directory stores the planning cycles' waypoints too
    assert flight.waypoints is not None and len(flight.waypoints) > 0
    before = load_flight(old, rate_hz=10.0)
    assert not before.attitude_flown
    mine_old = before.states[before.states["object"] == OWNSHIP]
    np.testing.assert_allclose(mine_old["roll_deg"], derived, atol=1e-9)
    assert "the ownship's attitude its track's" in to_acmi(before)


def _derived_roll(states: pd.DataFrame) -> np.ndarray:
    from reports.export import attitude_deg

    return attitude_deg(states)[0]


@pytest.fixture(scope="module")
def placed_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real one-encounter batch of the paper's scenario, its file placing the NED origin at
    45.5 N, 73.6 W, the ground 120 m above sea level."""
    import dataclasses

    from tests.reports.conftest import run_batch

    tmp = tmp_path_factory.mktemp("placed")
    paper = encounters.load(LIBRARY / "paper-three-intruders.toml")
    placed = dataclasses.replace(paper, reference=encounters.Reference(45.5, -73.6, 120.0))
    path = encounters.dump(placed, tmp / "placed.toml")
    out = tmp / "run"
    run_batch(out, "--encounters", str(path), "--n", "1")
    return out


def test_avoidance_waypoints_are_markers_not_an_aircraft(placed_batch: Path) -> None:
    from reports.rundir.parts import read_tracks
    from reports.rundir.schema import WAYPOINT_OBJECT

    stored = read_tracks(placed_batch)
    stored = stored[(stored["equipage"] == "local-level") & (stored["object"] == WAYPOINT_OBJECT)]
    assert len(stored) > 0  # the equipped flight planned
    flight = load_flight(placed_batch, equipage="local-level")
    assert WAYPOINT_OBJECT not in set(flight.states["object"])
    assert flight.waypoints is not None and len(flight.waypoints) == len(stored)
    text = to_acmi(flight)
    lines = text.splitlines()
    marks = [line for line in lines if "Type=Navaid+Static+Waypoint" in line]
    cycles = [
        c[["north_m", "east_m", "down_m"]].to_numpy()
        for _, c in flight.waypoints.groupby("t_s", sort=True)
    ]
    changed = [
        c
        for k, c in enumerate(cycles)
        if k == 0 or c.shape != cycles[k - 1].shape or not np.allclose(c, cycles[k - 1], atol=0.01)
    ]
    assert len(marks) == sum(len(c) for c in changed)
    # each cycle's markers replace the last one's: every id shown before is removed once
    removed = [line[1:] for line in lines if line.startswith("-")]
    created = [line.split(",", 1)[0] for line in marks]
    assert len(set(created)) == len(created)
    assert removed == created[: len(created) - len(changed[-1])]
    # linked in order, and where the planner put them, about the encounter's reference
    first = [line for line in marks[: len(changed[0])]]
    assert all(f",Next={created[k + 1]}" in line for k, line in enumerate(first[:-1]))
    assert ",Next=" not in first[-1]
    assert "0,ReferenceLatitude=45.500000,ReferenceLongitude=-73.600000" in lines
    ned = changed[0]
    lat, lon = lat_lon_deg(ned[:, 0], ned[:, 1], (45.5, -73.6))
    for k, line in enumerate(first):
        lon_k, lat_k, alt_k = (float(x) for x in line.split("T=", 1)[1].split(",")[0].split("|"))
        assert lon_k + (-73.6) == pytest.approx(lon[k], abs=2e-7)
        assert lat_k + 45.5 == pytest.approx(lat[k], abs=2e-7)
        assert alt_k == pytest.approx(120.0 - ned[k, 2], abs=0.01)
    # the unequipped flight planned nothing
    assert load_flight(placed_batch, equipage="none").waypoints.empty  # type: ignore[union-attr]


def test_zipped_acmi_holds_the_text_acmi(
    placed_batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import zipfile

    plain, zipped = tmp_path / "paper.acmi", tmp_path / "paper.zip.acmi"
    assert main(["export", str(placed_batch), "--format", "acmi", "--out", str(plain)]) == 0
    assert main(["export", str(placed_batch), "--format", "acmi", "--out", str(zipped)]) == 0
    assert zipfile.is_zipfile(zipped)
    with zipfile.ZipFile(zipped) as archive:
        assert archive.testzip() is None
        (info,) = archive.infolist()
        assert info.filename == "paper.acmi" and info.compress_type == zipfile.ZIP_DEFLATED
        text = archive.read(info).decode("utf-8")
    assert text == plain.read_text(encoding="utf-8")
    assert text.startswith("FileType=text/acmi/tacview\nFileVersion=2.2\n")
    assert len(_acmi_rows(text, "100")) == load_flight(placed_batch).states["t_s"].nunique()
    assert zipped.stat().st_size < plain.stat().st_size / 3
    capsys.readouterr()
    bad = tmp_path / "paper-daa.zip.acmi"
    assert main(["export", str(placed_batch), "--format", "daa", "--out", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--out" in err[0] and "holds --format acmi" in err[0]
    assert not bad.exists()


def test_the_reference_flag_overrides_the_encounters(
    placed_batch: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "elsewhere.acmi"
    # a southern latitude takes the = form (argparse reads "-33.9,..." as an option)
    assert (
        main(
            [
                "export",
                str(placed_batch),
                "--format",
                "acmi",
                "--reference=-33.9,151.2,5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    lines = out.read_text().splitlines()
    assert "0,ReferenceLatitude=-33.900000,ReferenceLongitude=151.200000" in lines
    flight = load_flight(placed_batch)
    own = flight.states[flight.states["object"] == OWNSHIP]
    np.testing.assert_allclose(
        _acmi_rows("\n".join(lines), "100")[:, 3], 5.0 - own["down_m"], atol=0.01
    )
    capsys.readouterr()
    for bad in ("95,10", "1,2,3,4", "north", "45,10,20000"):
        assert (
            main(
                [
                    "export",
                    str(placed_batch),
                    "--format",
                    "acmi",
                    "--reference",
                    bad,
                    "--out",
                    str(tmp_path / "x.acmi"),
                ]
            )
            == 2
        )
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 4 and all(
        line.startswith("wellclear: error: ")
        and "--reference: " in line
        and "Traceback" not in line
        for line in err
    )
    assert "latitude_deg: 95.0 deg is outside [-89, 89] deg" in err[0]
    assert "expected LAT,LON or LAT,LON,ALT" in err[1] and "'north'" in err[2]
    assert "altitude_m: 20000.0 m is outside [-500, 9000] m" in err[3]
    assert not (tmp_path / "x.acmi").exists()


@pytest.fixture(scope="module")
def mitll_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real one-encounter batch of the shipped MIT LL model, flown unequipped."""
    from tests.reports.conftest import run_batch

    out = tmp_path_factory.mktemp("mitll") / "run"
    run_batch(out, "--model", "mitll", "--n", "1", "--seed", "5", "--equipage", "none")
    return out


def test_a_mitll_batch_exports_its_encounter_rebuilt_from_the_manifest(
    mitll_batch: Path, tmp_path: Path
) -> None:
    from reports.rundir.parts import read_parts, read_tracks

    flight = load_flight(mitll_batch)
    flown = encounters.sample(5, 0, "mitll")  # the batch's encounter 0, sampled again here
    assert flight.encounter == flown
    assert flight.intruders_exact and all(i.track is not None for i in flown.intruders)
    (row,) = read_parts(mitll_batch).itertuples()
    assert row.encounter_id == flight.encounter_id == flown.id
    assert flown.geometry is not None and row.geom_hmd_m == pytest.approx(flown.geometry.hmd_m)
    assert row.n_intruders == len(flown.intruders) and row.worst_intruder in {
        i.id for i in flown.intruders
    }
    stored = read_tracks(mitll_batch)
    paths = {}
    for fmt in ("daa", "csv", "acmi"):
        paths[fmt] = tmp_path / f"out.{fmt}"
        assert main(["export", str(mitll_batch), "--format", fmt, "--out", str(paths[fmt])]) == 0
    daa = read_daa(paths["daa"])
    table = pd.read_csv(paths["csv"])
    for k, name in enumerate(daa.names):
        mine = daa.aircraft == k
        t = daa.times_s[mine] + daa.start_time_s
        flown_rows = stored[stored["object"] == name].set_index("t_s").loc[t]
        want = flown_rows[["north_m", "east_m", "down_m"]].to_numpy(dtype=float)
        assert np.abs(daa.positions_ned[mine] - want).max() < 1e-3, name  # the tracks' states
        csv_rows = table[table["object"] == name]
        assert np.abs(csv_rows[["north_m", "east_m", "down_m"]].to_numpy() - want).max() < 1e-3
        if name == OWNSHIP:
            continue
        # the intruder's velocities are the model's own track's, not differences of positions
        track = next(i.track for i in flown.intruders if i.id == name)
        assert track is not None
        rows = np.searchsorted(np.asarray(track.times_s), t)
        assert np.asarray(track.times_s)[rows] == pytest.approx(t)
        model_v = np.asarray(track.velocities_ned)[rows]
        assert np.abs(daa.velocities_ned[mine] - model_v).max() < 1e-3, name
    h = np.inf
    for name in daa.names[1:]:
        own, other = (table[table["object"] == n].set_index("t_s") for n in (OWNSHIP, name))
        h = min(h, float(np.hypot(other.north_m - own.north_m, other.east_m - own.east_m).min()))
    assert row.min_horizontal_m <= h + 1e-6  # the row's minimum, over every step, is below
    acmi = paths["acmi"].read_text()
    assert f"EngagementRange={flown.well_clear.horizontal_m:g}" in acmi  # the volumes it knows
