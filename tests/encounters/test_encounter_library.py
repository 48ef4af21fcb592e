"""The library's geometry: every threat is an NMAC on the nominal paths, the non-threat is not.

The ownship is propagated here on its own (straight legs at its airspeed, calm air), not with
encounters' nominal path code, so the two check each other.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import encounters as E
from tests.encounters.encounter_walk import walk_legs


def separations(enc: E.Encounter, index: int, step_s: float = 0.02):
    t = np.arange(0.0, enc.duration_s, step_s)
    own = walk_legs(enc.ownship, t)
    intr, _ = enc.intruders[index].states_at(t)
    rel = intr - own
    return t, np.hypot(rel[:, 0], rel[:, 1]), np.abs(rel[:, 2])


LIBRARY = [E.load(p) for p in E.library_files()]


@pytest.mark.parametrize("enc", LIBRARY, ids=lambda e: e.id)
def test_library_geometry_matches_its_expectation(enc: E.Encounter) -> None:
    assert enc.expect_nmac is not None
    nmac_any = False
    for i in range(len(enc.intruders)):
        t, horiz, vert = separations(enc, i)
        j = int(np.argmin(horiz))  # CPA
        nmac_at_cpa = horiz[j] < 152.4 and vert[j] < 30.48
        nmac_any |= nmac_at_cpa
        if not enc.expect_nmac:
            assert horiz.min() > enc.well_clear.horizontal_m  # never even loses well clear
        # the library's own nominal-pass code agrees with this independent walk
        p = E.nominal_pass(enc, i)
        assert p.hmd_m == pytest.approx(horiz[j], abs=0.5)
        assert abs(p.vmd_m) == pytest.approx(vert[j], abs=0.5)
        assert p.nmac == bool(np.any((horiz < 152.4) & (vert < 30.48)))
    assert nmac_any == enc.expect_nmac


@pytest.mark.parametrize("enc", LIBRARY, ids=lambda e: e.id)
def test_library_conventions(enc: E.Encounter) -> None:
    own = enc.ownship
    assert own.airspeed_mps == 22.0
    assert own.position_ned == (0.0, 0.0, -200.0)
    pts = [own.position_ned, *own.waypoints_ned]
    mission_m = sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
    assert 1500.0 <= mission_m <= 3000.0
    assert mission_m / own.airspeed_mps <= enc.duration_s <= 150.0  # the mission is finished
    assert enc.geometry is None  # scripted
    cols = enc.geometry_columns()
    assert math.isnan(cols["geom_hmd_m"]) and cols["n_intruders"] == len(enc.intruders)


def test_paper_scenario_is_the_spec() -> None:
    enc = E.load(E.library_file("paper-three-intruders"))
    assert enc.ownship.waypoints_ned == ((1500.0, 0.0, -200.0),)
    starts = [
        (i.position_ned, round(math.degrees(i.heading_rad)), i.speed_mps) for i in enc.intruders
    ]
    assert starts == [
        ((1000.0, 25.0, -225.0), 180, 41.0),
        ((500.0, 1000.0, -180.0), -90, 63.0),
        ((25.0, -500.0, -200.0), 0, 22.0),
    ]
    # Table 1 of the paper for intruder 1, seen at t = 0.1 s: t_cpa 15.77 s, 25 m and 25 m.
    t, horiz, vert = separations(enc, 0, step_s=0.001)
    j = int(np.argmin(horiz))
    assert t[j] - 0.1 == pytest.approx(15.77, abs=0.01)
    assert horiz[j] == pytest.approx(25.0, abs=0.01) and vert[j] == pytest.approx(25.0)
    # intruder 2 at 63 m/s: the paper's Table 1 (t_cpa 16.56 s, 141.33 m) within a few tenths
    t2, horiz2, vert2 = separations(enc, 1, step_s=0.001)
    j2 = int(np.argmin(horiz2))
    assert t2[j2] - 0.1 == pytest.approx(16.56, abs=0.15)
    assert horiz2[j2] == pytest.approx(141.33, abs=2.0) and vert2[j2] < 30.48
    # intruder 3 is scripted into a real threat: an NMAC if nobody avoids
    _, horiz3, vert3 = separations(enc, 2)
    assert np.any((horiz3 < 152.4) & (vert3 < 30.48))
    assert enc.intruders[2].maneuvers


def test_geometry_columns_of_a_scripted_multi_intruder() -> None:
    cols = E.load(E.library_file("climbing-through")).geometry_columns()
    assert cols["geom_vertical"] == "climbing" and cols["intruder_class"] == "small-uas"
    cols = E.load(E.library_file("descending-through")).geometry_columns()
    assert cols["geom_vertical"] == "descending"
    assert cols["intruder_class"] == "general-aviation"
    cols = E.load(E.library_file("paper-three-intruders")).geometry_columns()
    assert cols["n_intruders"] == 3 and cols["weight"] == 1.0
    assert cols["intruder_class"] == "small-uas"  # intruder 3, nominally under 1 m away
    assert set(cols) == {
        "geom_t_cpa_s",
        "geom_hmd_m",
        "geom_vmd_m",
        "geom_approach_deg",
        "intruder_class",
        "geom_vertical",
        "n_intruders",
        "weight",
    }


def test_an_encounter_without_intruders_is_valid_and_has_columns() -> None:
    from dataclasses import replace

    enc = replace(E.load(E.library_file("head-on")), intruders=(), expect_nmac=False)
    E.validate(enc)
    cols = enc.geometry_columns()
    assert cols["n_intruders"] == 0 and cols["intruder_class"] == "none"
