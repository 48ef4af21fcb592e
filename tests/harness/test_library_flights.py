"""Every library encounter flown by JSBSim, unequipped and equipped with the local-level planner.

Each encounter is flown once per equipage (module fixture, a few seconds in all); the tests
read the outcomes the issue asks for off those flights.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import encounters
from harness.flight.config import LoopConfig, SurveillanceConfig
from harness.flight.loop import run_encounter
from harness.flight.results import EncounterResult

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

PAPER = "paper-three-intruders"
NON_THREAT = "parallel-safe"
TABULATED = "tabulated-weave"

Flights = dict[str, tuple[encounters.Encounter, dict[str, EncounterResult]]]


@pytest.fixture(scope="module")
def flights() -> Flights:
    out: Flights = {}
    for path in encounters.library_files():
        enc = encounters.load(path)
        out[enc.id] = (enc, {eq: run_encounter(enc, eq) for eq in ("none", "local-level")})
    return out


@pytest.fixture(scope="module")
def paper_to_the_end(flights: Flights) -> EncounterResult:
    """The paper's scenario, equipped, flown long enough to reach its mission waypoint."""
    enc, _ = flights[PAPER]
    return run_encounter(dataclasses.replace(enc, duration_s=140.0), "local-level")


def test_library_is_there(flights: Flights) -> None:
    assert PAPER in flights and NON_THREAT in flights
    assert len(flights) >= 10


def test_every_flight_ends_ok(flights: Flights) -> None:
    failed = {
        (eid, eq): (r.status, r.error)
        for eid, (_, rs) in flights.items()
        for eq, r in rs.items()
        if r.status != "ok"
    }
    assert not failed


def test_unequipped_nmac_where_the_file_says(flights: Flights) -> None:
    wrong = {
        eid: (enc.expect_nmac, rs["none"].nmac)
        for eid, (enc, rs) in flights.items()
        if enc.expect_nmac is not None and rs["none"].nmac != enc.expect_nmac
    }
    assert not wrong


def test_equipped_never_nmac(flights: Flights) -> None:
    nmacs = {
        eid: [
            (m.id, round(m.min_horizontal_m, 1), round(m.vertical_at_min_m, 1))
            for m in r.intruders
            if m.nmac
        ]
        for eid, (_, rs) in flights.items()
        if (r := rs["local-level"]).nmac
    }
    assert not nmacs


def test_equipped_resolves_by_avoiding(flights: Flights) -> None:
    # Every encounter with an unequipped NMAC had the planner running and the path deviating.
    for eid, (_, rs) in flights.items():
        if rs["none"].nmac:
            eq = rs["local-level"]
            assert eq.planner_cycles > 0, eid
            assert eq.max_deviation_m > 20.0, eid
            assert eq.avoidance_waypoints_ned.shape[1] == 3


def test_non_threat_never_avoids(flights: Flights) -> None:
    enc, rs = flights[NON_THREAT]
    r = rs["local-level"]
    assert r.planner_cycles == 0 and r.avoid_time_s == 0.0 and not r.plans
    assert not r.lowc
    assert r.max_deviation_m < 10.0


def test_non_threat_seen_yet_not_a_threat(flights: Flights) -> None:
    # With surveillance out to 5 km the intruder is tracked every second; still no avoidance.
    enc, _ = flights[NON_THREAT]
    cfg = dataclasses.replace(LoopConfig(), surveillance=SurveillanceConfig(range_m=5000.0))
    r = run_encounter(enc, "local-level", cfg)
    assert r.status == "ok" and r.planner_cycles == 0 and r.avoid_time_s == 0.0


def test_tabulated_intruder_flies_its_table(flights: Flights) -> None:
    enc, rs = flights[TABULATED]
    (intr,) = enc.intruders
    assert intr.track is not None
    rows = np.array(intr.track.times_s)
    for r in rs.values():  # the run records the intruder at its table's rows
        rec = r.trajectory[r.trajectory.object == intr.id]
        t = rec.t_s.to_numpy()
        k = np.searchsorted(t, rows - 1e-9)
        hit = (k < len(t)) & (np.abs(t[np.minimum(k, len(t) - 1)] - rows) < 1e-9)
        assert hit.sum() >= 100
        got = rec[["north_m", "east_m", "down_m"]].to_numpy()[k[hit]]
        np.testing.assert_allclose(got, np.array(intr.track.positions_ned)[hit], atol=1e-6)
    # Unequipped: the file's NMAC (nominal CPA 10 m, 5 m above, at 50 s).
    m = rs["none"].intruders[0]
    assert m.nmac
    assert m.min_horizontal_m == pytest.approx(10.0, abs=3.0)
    assert m.vertical_at_min_m == pytest.approx(5.0, abs=3.0)
    assert m.t_min_s == pytest.approx(50.0, abs=0.5)
    # Equipped: avoided by deviating from the mission.
    eq = rs["local-level"]
    assert not eq.nmac and eq.planner_cycles > 0 and eq.max_deviation_m > 20.0


def test_paper_unequipped_nmac_with_intruders_1_and_2(flights: Flights) -> None:
    enc, rs = flights[PAPER]
    by_id = {m.id: m for m in rs["none"].intruders}
    assert by_id["intruder-1"].nmac and by_id["intruder-2"].nmac
    # The paper's Table 1: 25 m / 25 m at 15.8 s; 141 m / 20 m at 16.6 s.
    assert by_id["intruder-1"].min_horizontal_m == pytest.approx(25.0, abs=3.0)
    assert by_id["intruder-1"].vertical_at_min_m == pytest.approx(25.0, abs=3.0)
    assert by_id["intruder-2"].min_horizontal_m == pytest.approx(141.3, abs=5.0)
    assert by_id["intruder-2"].t_min_s == pytest.approx(16.5, abs=0.5)


def test_paper_equipped(flights: Flights) -> None:
    enc, rs = flights[PAPER]
    r = rs["local-level"]
    assert not any(m.nmac for m in r.intruders)
    # The paper's Table 2 (total, maximum and average planning time over the scenario): one
    # cycle a plan, each with its measured latency, and the figures are those cycles' figures.
    assert r.planner_cycles > 0
    assert r.planner_cycles == len(r.plans)
    per_cycle_ms = np.array([p.latency_s * 1e3 for p in r.plans])
    assert np.isfinite(per_cycle_ms).all() and (per_cycle_ms > 0).all()
    p50, p99 = np.percentile(per_cycle_ms, [50, 99])
    assert r.latency_p50_ms == pytest.approx(p50, rel=1e-12)
    assert r.latency_p99_ms == pytest.approx(p99, rel=1e-12)
    assert r.latency_max_ms == pytest.approx(per_cycle_ms.max(), rel=1e-12)
    assert r.latency_total_ms == pytest.approx(per_cycle_ms.sum(), rel=1e-12)
    assert r.latency_mean_ms == pytest.approx(per_cycle_ms.mean(), rel=1e-12)
    # summary.json carries the same figures (rounded to 1e-6 ms).
    s = r.summary()
    assert s["planner"]["cycles"] == len(r.plans)
    lat = s["planner"]["latency_ms"]
    want = {
        "p50": p50,
        "p99": p99,
        "max": per_cycle_ms.max(),
        "mean": per_cycle_ms.mean(),
        "total": per_cycle_ms.sum(),
    }
    assert lat == pytest.approx(want, abs=1e-6)
    # Unequipped, no planner ran: no cycles, and the latencies are missing, not zero.
    none = rs["none"]
    assert none.planner_cycles == 0 and not none.plans
    assert all(math.isnan(v) for v in (none.latency_p50_ms, none.latency_max_ms))
    assert none.summary()["planner"]["latency_ms"]["max"] is None


def test_paper_avoidance_path_length(paper_to_the_end: EncounterResult) -> None:
    r = paper_to_the_end
    assert r.status == "ok" and not r.nmac
    # Flown to the mission waypoint: no longer than the paper's 1955 m (our goal: 1800 m).
    assert math.isfinite(r.mission_complete_s)  # reached
    assert r.nominal_path_length_m == pytest.approx(1500.0)
    assert 1500.0 < r.path_length_m <= 1955.0


def test_paper_rejoins_the_mission(paper_to_the_end: EncounterResult) -> None:
    r = paper_to_the_end
    last_plan = max(p.time_s for p in r.plans)
    own = r.trajectory[r.trajectory.object == "ownship"]
    after = own[own.t_s > r.mission_complete_s]
    # Avoidance ends, the ownship reaches its waypoint and flies on along the mission line.
    assert last_plan < r.mission_complete_s
    assert len(after) > 0
    assert (after.north_m > 1400.0).all()
    assert (abs(after.east_m) < 40.0).all() and (abs(after.down_m + 200.0) < 10.0).all()
