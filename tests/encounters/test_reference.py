"""An encounter file's [reference]: where its NED origin is on the earth. It round-trips, a
bad one is one line naming the file and the field (tests/data/bad_encounters/reference-*),
and a lat/lon DAIDALUS file's import keeps the point it was mapped about."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import encounters as E
from encounters.daa import encounter_from_daa
from encounters.validation import RESERVED_IDS

DAA = Path(__file__).resolve().parents[1] / "data" / "daa"


def test_a_reference_round_trips_and_is_optional(tmp_path: Path) -> None:
    base = E.load(E.library_file("head-on"))
    assert base.reference is None and "reference" not in E.encounter_to_dict(base)
    placed = dataclasses.replace(base, reference=E.Reference(45.5, -73.6, 120.0))
    again = E.load(E.dump(placed, tmp_path / "placed.toml"))
    assert again == placed and again.reference == E.Reference(45.5, -73.6, 120.0)
    text = (tmp_path / "placed.toml").read_text()
    assert "[reference]\nlatitude_deg = 45.5\nlongitude_deg = -73.6\naltitude_m = 120.0" in text
    # the altitude may be left out: sea level
    (tmp_path / "sea.toml").write_text(text.replace("altitude_m = 120.0\n", ""))
    assert E.load(tmp_path / "sea.toml").reference == E.Reference(45.5, -73.6, 0.0)


def test_a_lat_lon_import_keeps_its_origin_as_the_reference() -> None:
    encounter, states = encounter_from_daa(DAA / "crossing-90.daa")
    assert states.origin_lat_lon_deg is not None
    assert encounter.reference == E.Reference(*states.origin_lat_lon_deg, 0.0)
    euclidean, _ = encounter_from_daa(DAA / "head-on.daa")
    assert euclidean.reference is None


def test_the_track_object_names_are_reserved() -> None:
    from reports.export import OWNSHIP
    from reports.rundir.schema import WAYPOINT_OBJECT

    assert {WAYPOINT_OBJECT, OWNSHIP} <= set(RESERVED_IDS)
    base = E.load(E.library_file("head-on"))
    for name in (WAYPOINT_OBJECT, OWNSHIP):
        intruder = dataclasses.replace(base.intruders[0], id=name)
        with pytest.raises(E.InputError) as info:
            E.validate(dataclasses.replace(base, intruders=(intruder,)), "x.toml")
        assert info.value.field == "intruders[0].id" and "reserved" in info.value.problem
