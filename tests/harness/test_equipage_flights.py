"""Every library encounter flown by JSBSim with each registered equipage beyond the paper's
tuning (the registry's, so a new one is flown here without editing this file; today
local-level-wc, mvp, bands): no NMAC anywhere, the resolution flown by the same autopilot,
and the planner contract kept."""

from __future__ import annotations

import pytest

import encounters
from harness.equipages import BUILT_IN, EQUIPAGES
from harness.flight.config import LoopConfig
from harness.flight.contract import check_equipages
from harness.flight.loop import run_encounter
from harness.flight.planners import planner_for, sensor_range_for, sensor_range_of
from harness.flight.results import EncounterResult

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

# Every built-in but the unequipped baseline and the paper's planner (tests/harness/
# test_library_flights.py flies that one).
NEW = tuple(s.name for s in BUILT_IN if s.name not in ("none", "local-level"))
Flights = dict[str, dict[str, EncounterResult]]


@pytest.fixture(scope="module")
def flights() -> Flights:
    out: Flights = {}
    for path in encounters.library_files():
        enc = encounters.load(path)
        out[enc.id] = {eq: run_encounter(enc, eq) for eq in ("none", *NEW)}
    return out


def test_registered_and_contract_kept() -> None:
    assert {"local-level-wc", "mvp", "bands"} <= set(NEW) and set(NEW) <= set(EQUIPAGES)
    reports = check_equipages()
    for eq in NEW:
        assert reports[eq].plans > 0 and reports[eq].threats > 0, eq


def test_surveillance_reaches_what_each_needs() -> None:
    cfg = LoopConfig()
    assert sensor_range_for(planner_for("local-level", cfg), cfg) == 1500.0
    assert sensor_range_for(planner_for("local-level-wc", cfg), cfg) == (
        cfg.planner_wc.sensor_range_m
    )
    assert sensor_range_for(planner_for("mvp", cfg), cfg) == cfg.mvp.sensor_range_m
    # The registry's range (from the settings) is the one the planner says it needs.
    for eq in EQUIPAGES:
        planner = planner_for(eq, cfg)
        assert sensor_range_of(eq, planner, cfg) == sensor_range_for(planner, cfg), eq


@pytest.mark.parametrize("equipage", NEW)
def test_every_flight_ok_and_never_nmac(flights: Flights, equipage: str) -> None:
    bad = {
        eid: (rs[equipage].status, rs[equipage].nmac)
        for eid, rs in flights.items()
        if rs[equipage].status != "ok" or rs[equipage].nmac
    }
    assert not bad


@pytest.mark.parametrize("equipage", NEW)
def test_resolves_by_deviating(flights: Flights, equipage: str) -> None:
    for eid, rs in flights.items():
        if rs["none"].nmac:
            r = rs[equipage]
            assert r.planner_cycles > 0 and r.max_deviation_m > 20.0, eid


@pytest.mark.parametrize("equipage", NEW)
def test_keeps_well_clear_in_most(flights: Flights, equipage: str) -> None:
    # The unequipped ownship loses well clear in nearly every library encounter; each of
    # these keeps it in most (docs/tuning.md has the per-encounter table).
    lowc = [eid for eid, rs in flights.items() if rs[equipage].lowc]
    unequipped = [eid for eid, rs in flights.items() if rs["none"].lowc]
    assert len(unequipped) >= 12
    assert len(lowc) <= 4, lowc


@pytest.mark.parametrize("equipage", NEW)
def test_non_threat_never_avoids(flights: Flights, equipage: str) -> None:
    r = flights["parallel-safe"][equipage]
    assert r.planner_cycles == 0 and not r.lowc and r.max_deviation_m < 10.0


# Wall-clock columns: the only ones a second flight of the same seed may change.
WALL = ("wall_time_s", "latency_p50_ms", "latency_p99_ms", "latency_max_ms")


@pytest.mark.parametrize("equipage", EQUIPAGES)
def test_the_same_seed_flies_the_same_rows(equipage: str) -> None:
    """Every registered equipage, twice with one seed through noisy surveillance (the
    shipped `noisy-adsb` config) on the paper's three intruders: the same rows, and the same
    avoidance waypoints; another seed changes the flight."""
    from harness.flight.configfile import load_loop_config

    cfg = load_loop_config("noisy-adsb")
    enc = encounters.load(encounters.library_file("paper-three-intruders"))
    first, again, other = (run_encounter(enc, equipage, cfg, seed=s) for s in (7, 7, 8))
    assert first.status == "ok", first.error
    rows = [r.to_frame().drop(columns=list(WALL)) for r in (first, again, other)]
    assert rows[0].equals(rows[1])
    assert (first.avoidance_waypoints_ned == again.avoidance_waypoints_ned).all()
    assert not rows[0].equals(rows[2])  # the seed reaches the flight (the sensor noise)
