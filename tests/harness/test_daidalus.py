"""The `daidalus` equipage: NASA DAIDALUS v2.0.4 in process through JPype.

The JVM starts in this process on the first test that needs it (a JVM cannot be stopped and
started again, so every test shares it); the no-Java and lazy-start tests run in
subprocesses of their own.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

import encounters
from aircraft.data import load_aircraft
from encounters.errors import InputError
from encounters.validation import aircraft_of
from harness.flight import daidalus as dd
from harness.flight import daidalus_java
from harness.flight.config import LoopConfig
from harness.flight.contract import check_planner
from harness.flight.daidalus import (
    CONFIGURATIONS,
    DaidalusPlanner,
    DaidalusSettings,
    build_daidalus,
    kinematics_for,
    provenance,
)
from harness.flight.errors import DaidalusUnavailable, FlightConfigError
from harness.flight.loop import run_encounter
from harness.flight.surveillance import Observation
from planner import Decision

ROOT = Path(__file__).resolve().parents[2]
FT = 0.3048
W_S = (0.0, 0.0, -200.0)
W_F = (3000.0, 0.0, -200.0)


@dataclass(frozen=True)
class _Own:
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    course_rad: float


def _north(t: float) -> _Own:
    """The ownship flying north at 22 m/s at 200 m, at time t."""
    return _Own((22.0 * t, 0.0, -200.0), (22.0, 0.0, 0.0), 0.0)


def _head_on(t: float, gap_m: float, measured: float | None = None) -> Observation:
    """An intruder `gap_m` ahead of _north(t), 15 m left and 10 m above, flying south."""
    at = t if measured is None else measured
    north = 22.0 * t + gap_m - 30.0 * (at - t)
    return Observation("i1", at, (north, -15.0, -210.0), (-30.0, 0.0, 0.0))


def _planner(
    configuration: str = "sUAS", maneuver: str = "horizontal", aircraft: str = "aerosonde"
) -> DaidalusPlanner:
    loop = LoopConfig().flying(load_aircraft(aircraft))
    return build_daidalus(DaidalusSettings(configuration, maneuver), loop)


def _started(planner: DaidalusPlanner) -> Any:
    """The planner's Daidalus object (the JVM started)."""
    return planner._daidalus()


def _course(decision: Decision, own: _Own) -> float:
    """The course from the ownship to the first avoidance waypoint (rad from north)."""
    assert decision.waypoints_ned is not None
    n, e, _ = decision.waypoints_ned[0]
    return math.atan2(e - own.position_ned[1], n - own.position_ned[0])


def _angle(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


# --- configuration, kinematics, provenance ---------------------------------------------------


def test_the_suas_configuration_is_the_2000_ft_250_ft_well_clear_without_tau() -> None:
    daa = _started(_planner())
    assert daa.numberOfAlerters() == 1
    alerter = daa.getAlerterAt(1)
    assert alerter.mostSevereAlertLevel() == 1
    assert str(alerter.getLevel(1).getRegion()) == str(daa.getCorrectiveRegion()) == "MID"
    wcv = alerter.getDetector(1).get()
    assert type(wcv).__name__.endswith("WCV_TAUMOD")
    assert wcv.getDTHR("ft") == pytest.approx(2000.0)
    assert wcv.getZTHR("ft") == pytest.approx(250.0)
    assert wcv.getTTHR("s") == 0.0 and wcv.getTCOA("s") == 0.0
    # DAIDALUS's metres are the harness's well clear
    assert wcv.getDTHR("m") == pytest.approx(609.6) and wcv.getZTHR("m") == pytest.approx(76.2)
    assert daa.getLookaheadTime() == 60.0


def test_nasa_do_365b_is_shipped_and_differs() -> None:
    assert CONFIGURATIONS == ("sUAS", "DO_365B_no_SUM")
    daa = _started(_planner("DO_365B_no_SUM"))
    assert daa.numberOfAlerters() == 3
    assert daa.getAlerterAt(1).getDetector(2).get().getDTHR("nmi") == pytest.approx(0.66)


@pytest.mark.parametrize("aircraft", ["aerosonde", "x8"])
def test_the_kinematics_are_the_flown_aircrafts(aircraft: str) -> None:
    limits = load_aircraft(aircraft).limits
    daa = _started(_planner(aircraft=aircraft))
    assert daa.getBankAngle() == pytest.approx(limits.bank_rad)
    assert daa.getTurnRate() == 0.0  # DAIDALUS takes one of them
    assert daa.getVerticalRate() == pytest.approx(
        min(limits.climb_rate_mps, limits.descent_rate_mps)
    )
    assert daa.getMaxVerticalSpeed() == pytest.approx(limits.climb_rate_mps)
    assert daa.getMinVerticalSpeed() == pytest.approx(-limits.descent_rate_mps)
    assert daa.getVerticalAcceleration() == pytest.approx(
        9.80665 * (1 / math.cos(limits.bank_rad) - 1)
    )
    assert daa.getHorizontalAcceleration() == 0.0


def test_provenance_records_version_configuration_and_kinematics() -> None:
    loop = LoopConfig().flying(load_aircraft("x8"))
    out = provenance(DaidalusSettings(), loop)
    conf = dd.CONFIGURATION_DIR / "sUAS.conf"
    assert out["daidalus_version"] == "2.0.4"
    assert out["configuration_sha256"] == hashlib.sha256(conf.read_bytes()).hexdigest()
    assert out["jar_sha256"] == hashlib.sha256(dd.JAR.read_bytes()).hexdigest()
    assert out["kinematics"] == kinematics_for(load_aircraft("x8").limits).to_dict()
    assert out["kinematics"]["max_vertical_speed_mps"] == 5.0
    other = provenance(DaidalusSettings("DO_365B_no_SUM"), loop)
    assert other["configuration_sha256"] != out["configuration_sha256"]


def test_the_version_read_from_the_jar_is_the_jvms() -> None:
    jpype = daidalus_java.jvm()
    jvm = str(jpype.JClass("gov.nasa.larcfm.ACCoRD.DaidalusParameters").VERSION)
    assert dd.jar_version() == jvm == "2.0.4"


def test_the_licence_ships_beside_the_jar() -> None:
    assert dd.JAR.is_file() and dd.LICENCE.is_file()
    assert dd.LICENCE.read_bytes()[:5] == b"%PDF-"


def test_pyproject_ships_the_jar_its_licence_and_the_configurations() -> None:
    """pyproject.toml's package-data patterns match every file of daidalus_data (a built
    wheel's listing was checked by hand: pip wheel . --no-deps)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["harness"]
    root = ROOT / "harness"
    shipped = {p for pattern in patterns for p in root.glob(pattern)}
    files = {p for p in dd.DATA_DIR.rglob("*") if p.is_file()}
    assert {dd.JAR, dd.LICENCE} | {dd.configuration_path(c) for c in CONFIGURATIONS} <= files
    assert files <= shipped


def test_a_configuration_path_is_read(tmp_path: Path) -> None:
    own = tmp_path / "mine.conf"
    own.write_text(
        (dd.CONFIGURATION_DIR / "sUAS.conf")
        .read_text()
        .replace("sUAS_WC_det_1_WCV_DTHR = 2000.0 [ft]", "sUAS_WC_det_1_WCV_DTHR = 3000.0 [ft]")
    )
    daa = _started(_planner(str(own)))
    assert daa.getAlerterAt(1).getDetector(1).get().getDTHR("ft") == pytest.approx(3000.0)


def test_bad_configurations_and_settings_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="configuration: must be one of"):
        _planner("DO_365Z")
    with pytest.raises(InputError, match="no such DAIDALUS configuration file"):
        _planner(str(tmp_path / "missing.conf"))
    empty = tmp_path / "empty.conf"
    empty.write_text("# nothing\n")
    planner = _planner(str(empty))
    with pytest.raises(InputError, match="read no alerter"):
        planner.update(0.0, _north(0.0), [_head_on(0.0, 1500.0)], W_S, W_F)
    with pytest.raises(FlightConfigError, match="maneuver"):
        DaidalusSettings(maneuver="sideways")
    with pytest.raises(FlightConfigError, match="coast_s"):
        DaidalusSettings(coast_s=-1.0)


# --- states: NED to ENU, measurement times ----------------------------------------------------


def test_states_go_to_daidalus_in_enu_at_their_measurement_times() -> None:
    planner = _planner()
    own = _Own((100.0, 50.0, -200.0), (20.0, 5.0, -1.0), math.atan2(5.0, 20.0))
    late = Observation("i1", 9.5, (900.0, -300.0, -230.0), (-25.0, 10.0, 2.0))
    planner.update(10.0, own, [late], W_S, W_F)
    daa = planner._daa
    o = daa.getOwnshipState()
    assert (o.getPosition().x(), o.getPosition().y(), o.getPosition().z()) == pytest.approx(
        (50.0, 100.0, 200.0)
    )  # x east, y north, z up
    assert (o.getVelocity().x(), o.getVelocity().y(), o.getVelocity().z()) == pytest.approx(
        (5.0, 20.0, 1.0)
    )
    assert daa.getCurrentTime() == 10.0
    i = daa.getAircraftStateAt(1)
    assert str(i.getId()) == "i1"
    # measured 0.5 s before the update: DAIDALUS projects it to the ownship's time
    assert (i.getPosition().x(), i.getPosition().y(), i.getPosition().z()) == pytest.approx(
        (-300.0 + 10.0 * 0.5, 900.0 - 25.0 * 0.5, 230.0 - 2.0 * 0.5)
    )
    assert (i.getVelocity().x(), i.getVelocity().y(), i.getVelocity().z()) == pytest.approx(
        (10.0, -25.0, -2.0)
    )


def test_a_missing_track_is_coasted_then_dropped() -> None:
    planner = _planner()
    planner.update(0.0, _north(0.0), [_head_on(0.0, 1500.0)], W_S, W_F)
    planner.update(2.0, _north(2.0), [], W_S, W_F)  # coasted from t = 0
    assert planner._daa.lastTrafficIndex() == 1
    assert planner._daa.getAircraftStateAt(1).getPosition().y() == pytest.approx(1500.0 - 60.0)
    assert planner.update(3.0, _north(3.0), [], W_S, W_F) == Decision()  # 3 s old: dropped


# --- the cycle: resolution, hold, release, fallbacks -----------------------------------------


def test_a_head_on_conflict_turns_to_the_preferred_resolution() -> None:
    planner = _planner()
    own = _north(0.0)
    d = planner.update(0.0, own, [_head_on(0.0, 1500.0)], W_S, W_F)
    daa = planner._daa
    preferred = daa.horizontalDirectionResolution(daa.preferredHorizontalDirectionRightOrLeft())
    assert math.isfinite(preferred) and _angle(preferred, 0.0) > math.radians(5)
    assert d.threat_ids == ("i1",) and d.collision_free
    assert d.latency_s is not None and d.latency_s >= 0
    assert _course(d, own) == pytest.approx(preferred, abs=1e-9)
    assert d.waypoints_ned is not None and all(w[2] == -200.0 for w in d.waypoints_ned)
    assert planner.counts == {"resolution": 1, "recovery": 0, "no_resolution": 0}


def test_no_conflict_no_avoidance() -> None:
    planner = _planner()
    far = Observation("i1", 0.0, (0.0, 3000.0, -200.0), (22.0, 0.0, 0.0))  # parallel, 3 km
    assert planner.update(0.0, _north(0.0), [far], W_S, W_F) == Decision()
    assert planner.update(1.0, _north(1.0), [], W_S, W_F) == Decision()
    assert planner.counts == {"resolution": 0, "recovery": 0, "no_resolution": 0}


def test_outside_the_configured_range_is_no_conflict() -> None:
    """Below the configuration's min_alt (200 ft) DAIDALUS's altitude region is UNKNOWN: no
    band, so no avoidance (and nothing counted) without a conflict."""
    planner = _planner(maneuver="altitude")
    low = _Own((0.0, 0.0, -40.0), (22.0, 0.0, 0.0), 0.0)
    far = Observation("i1", 0.0, (0.0, 3000.0, -40.0), (22.0, 0.0, 0.0))
    assert planner.update(0.0, low, [far], W_S, (3000.0, 0.0, -40.0)) == Decision()
    assert str(planner._daa.regionOfAltitude(40.0)) == "UNKNOWN"
    assert planner.counts == {"resolution": 0, "recovery": 0, "no_resolution": 0}


def test_inside_well_clear_it_takes_the_recovery_direction() -> None:
    planner = _planner()
    own = _north(0.0)
    d = planner.update(0.0, own, [_head_on(0.0, 400.0)], W_S, W_F)  # inside 609.6 m
    daa = planner._daa
    assert daa.horizontalDirectionRecoveryInformation().recoveryBandsComputed()
    preferred = daa.horizontalDirectionResolution(daa.preferredHorizontalDirectionRightOrLeft())
    assert math.isfinite(preferred)
    assert _course(d, own) == pytest.approx(preferred, abs=1e-9)
    assert d.collision_free is False
    assert planner.counts == {"resolution": 0, "recovery": 1, "no_resolution": 0}


def test_no_resolution_holds_the_course_flown() -> None:
    """An intruder at zero range: DAIDALUS's recovery saturates and it gives no resolution
    (not finite); the planner holds the course and altitude flown, and counts it."""
    planner = _planner()
    own = _Own((0.0, 0.0, -200.0), (20.0, 8.0, 0.0), math.atan2(8.0, 20.0))
    on_top = Observation("i1", 0.0, (0.0, 0.0, -200.0), (-30.0, 0.0, 0.0))
    d = planner.update(0.0, own, [on_top], W_S, W_F)
    daa = planner._daa
    assert daa.horizontalDirectionRecoveryInformation().recoveryBandsSaturated()
    assert not math.isfinite(
        daa.horizontalDirectionResolution(daa.preferredHorizontalDirectionRightOrLeft())
    )
    assert planner.counts == {"resolution": 0, "recovery": 0, "no_resolution": 1}
    assert d.collision_free is False and d.threat_ids == ("i1",)
    assert _course(d, own) == pytest.approx(math.atan2(8.0, 20.0), abs=1e-9)
    assert d.waypoints_ned is not None and d.waypoints_ned[0][2] == -200.0


def test_no_resolution_after_a_resolution_holds_the_resolution() -> None:
    planner = _planner()
    first = planner.update(0.0, _north(0.0), [_head_on(0.0, 1500.0)], W_S, W_F)
    resolved = _course(first, _north(0.0))
    own = _north(1.0)
    on_top = Observation("i1", 1.0, own.position_ned, (-30.0, 0.0, 0.0))
    d = planner.update(1.0, own, [on_top], W_S, W_F)
    assert planner.counts == {"resolution": 1, "recovery": 0, "no_resolution": 1}
    assert _course(d, own) == pytest.approx(resolved, abs=1e-9)


def test_a_vertical_speed_resolution_climbs_or_descends_on_course() -> None:
    planner = _planner(maneuver="vertical_speed")
    own = _north(0.0)
    d = planner.update(0.0, own, [_head_on(0.0, 1500.0)], W_S, W_F)
    daa = planner._daa
    vs = daa.verticalSpeedResolution(daa.preferredVerticalSpeedUpOrDown())
    assert math.isfinite(vs) and abs(vs) > 0.5
    assert d.waypoints_ned is not None
    assert _course(d, own) == pytest.approx(0.0, abs=1e-9)
    target = -200.0 - vs * 60.0  # the vertical speed over the look-ahead (down, m)
    assert d.waypoints_ned[0][2] == pytest.approx(min(target, -60.0))


def test_an_altitude_resolution_goes_to_daidalus_altitude() -> None:
    planner = _planner(maneuver="altitude")
    own = _north(0.0)
    d = planner.update(0.0, own, [_head_on(0.0, 1500.0)], W_S, W_F)
    daa = planner._daa
    alt = daa.altitudeResolution(daa.preferredAltitudeUpOrDown())
    assert math.isfinite(alt) and abs(alt - 200.0) > 50.0
    assert d.waypoints_ned is not None and d.waypoints_ned[0][2] == pytest.approx(-alt)


# --- determinism, the contract ---------------------------------------------------------------


def test_same_inputs_same_decisions() -> None:
    def fly() -> list[Decision]:
        planner = _planner()
        out = []
        for k in range(40):
            t = float(k)
            d = planner.update(t, _north(t), [_head_on(t, 1500.0 - 52.0 * t, t - 0.3)], W_S, W_F)
            out.append(Decision(d.threat_ids, d.waypoints_ned, None, d.collision_free))
        return out

    first, again = fly(), fly()
    assert first == again
    assert sum(d.waypoints_ned is not None for d in first) >= 5


@pytest.mark.parametrize("maneuver", ["horizontal", "vertical_speed"])
def test_the_planner_contract(maneuver: str) -> None:
    report = check_planner(lambda: _planner(maneuver=maneuver))
    assert report.name == "daidalus" and report.plans >= 5 and report.threats >= 5


def test_a_jvm_from_a_parent_process_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    daidalus_java.jvm()
    monkeypatch.setattr(daidalus_java, "_jvm_pid", os.getpid() + 1)
    with pytest.raises(RuntimeError, match="does not survive a fork"):
        daidalus_java.jvm()


# --- without Java, without JPype; the lazy JVM ------------------------------------------------


def _run(code: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**env, "PYTHONPATH": str(ROOT)},
        timeout=120,
    )


@pytest.mark.parametrize("java_home", [None, "/nonexistent-java"])
def test_without_java_one_line_and_exit_2(java_home: str | None, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "JAVA_HOME"}
    env["PATH"] = str(tmp_path)  # no java there
    if java_home:
        env["JAVA_HOME"] = java_home
    done = _run("import sys; from harness.flight.daidalus import main; sys.exit(main())", env)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and done.stdout == ""
    assert lines[0] == (
        "wellclear: error: daidalus: java: no Java runtime (no `java` on PATH "
        "or in JAVA_HOME); install it: apt-get install default-jre-headless"
    )


def test_without_java_build_and_provenance_raise(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("JAVA_HOME", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    for call in (build_daidalus, provenance):
        with pytest.raises(DaidalusUnavailable) as caught:
            call(DaidalusSettings(), LoopConfig())
        assert caught.value.field == "java" and isinstance(caught.value, InputError)
        assert caught.value.install == "apt-get install default-jre-headless"


def test_without_jpype_one_line_and_exit_2() -> None:
    code = """
        import sys
        sys.modules["jpype"] = None  # as if not installed
        from harness.flight.daidalus import main
        sys.exit(main())
    """
    done = _run(code, dict(os.environ))
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.splitlines() == [
        "wellclear: error: daidalus: jpype: JPype (the Python-Java bridge) is not installed; "
        'install it: pip install "wellclear[daidalus]"'
    ]


@pytest.mark.slow  # a new interpreter and its forkserver worker each load the harness and a JVM
def test_the_jvm_starts_on_the_first_update_in_the_worker() -> None:
    """Building a planner starts no JVM; a forkserver worker's first update starts one there,
    and the driver has none after the batch."""
    code = """
        import multiprocessing, os
        from concurrent.futures import ProcessPoolExecutor
        import jpype
        from harness.flight.config import LoopConfig
        from harness.flight.daidalus import DaidalusSettings, build_daidalus
        from tests.harness.test_daidalus import worker_update

        planner = build_daidalus(DaidalusSettings(), LoopConfig())
        assert not jpype.isJVMStarted()
        ctx = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(1, mp_context=ctx) as pool:
            before, after, pid, threats = pool.submit(worker_update).result()
        assert (before, after, threats) == (False, True, ("i1",)), (before, after, threats)
        assert pid != os.getpid() and not jpype.isJVMStarted()
        print("ok")
    """
    done = _run(code, dict(os.environ))
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def worker_update() -> tuple[bool, bool, int, tuple[str, ...]]:
    """(JVM started before, after the first update, the worker's pid, the threats)."""
    import jpype  # type: ignore[import-untyped]

    before = bool(jpype.isJVMStarted())
    planner = build_daidalus(DaidalusSettings(), LoopConfig())
    d = planner.update(0.0, _north(0.0), [_head_on(0.0, 1500.0)], W_S, W_F)
    return before, bool(jpype.isJVMStarted()), os.getpid(), d.threat_ids


# --- flown by JSBSim ---------------------------------------------------------------------------


@pytest.mark.slow
def test_head_on_flown_with_daidalus_avoids() -> None:
    enc = encounters.load(ROOT / "encounters" / "library" / "head-on.toml")
    loop = LoopConfig().flying(aircraft_of(enc))
    unequipped = run_encounter(enc, "none", loop)
    planner = build_daidalus(DaidalusSettings(), loop)
    equipped = run_encounter(enc, planner, loop)
    assert unequipped.status == equipped.status == "ok", equipped.error
    assert equipped.equipage == "daidalus"
    assert unequipped.nmac is True and equipped.nmac is False
    own, theirs = equipped.intruders[0], unequipped.intruders[0]
    assert own.min_horizontal_m > theirs.min_horizontal_m + 500.0
    assert planner.counts["resolution"] >= 1 and equipped.planner_cycles >= 1
    # the same flight again: the same outcome (JSBSim and DAIDALUS both deterministic)
    again = run_encounter(enc, build_daidalus(DaidalusSettings(), loop), loop)
    assert again.intruders[0].min_horizontal_m == own.min_horizontal_m
    assert [p.waypoints_ned for p in again.plans] == [p.waypoints_ned for p in equipped.plans]


@pytest.mark.slow
def test_every_library_encounter_flown_with_daidalus_ends_ok_without_nmac() -> None:
    results = {}
    for path in encounters.library_files():
        enc = encounters.load(path)
        loop = LoopConfig().flying(aircraft_of(enc))
        results[enc.id] = run_encounter(enc, build_daidalus(DaidalusSettings(), loop), loop)
    assert len(results) >= 10
    assert {k: r.error for k, r in results.items() if r.status != "ok"} == {}
    assert [k for k, r in results.items() if r.nmac] == []


@pytest.mark.slow
def test_the_row_counts_the_updates_daidalus_could_not_resolve() -> None:
    """The paper's scenario starts inside well clear of intruder-3: DAIDALUS answers with
    recovery bands there. Each such update, and each without a preferred resolution, is a
    planning cycle that is not conflict-free, and the row's unresolved_cycles counts them
    (summary.json's planning and the report's latency table add them up)."""
    enc = encounters.load(ROOT / "encounters" / "library" / "paper-three-intruders.toml")
    loop = LoopConfig().flying(aircraft_of(enc))
    planner = build_daidalus(DaidalusSettings(), loop)
    result = run_encounter(enc, planner, loop)
    assert result.status == "ok", result.error
    fallback = planner.counts["recovery"] + planner.counts["no_resolution"]
    assert fallback > 0
    assert result.unresolved_cycles == fallback
    assert int(result.to_frame()["unresolved_cycles"].iloc[0]) == fallback
    assert result.summary()["planner"]["unresolved_cycles"] == fallback
