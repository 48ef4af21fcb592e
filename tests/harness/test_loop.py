"""The closed loop's parts: surveillance, the planner adapter; and flown encounters."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import encounters
from aircraft.data import load_aircraft
from encounters import Encounter, Environment
from encounters.types import IntruderSpec
from harness.flight.config import LoopConfig, SurveillanceConfig
from harness.flight.loop import run_encounter
from harness.flight.metrics import volume_entered
from harness.flight.planners import LocalLevelAvoidance, NoAvoidance, make_planner
from harness.flight.results import EncounterResult
from harness.flight.surveillance import SensorSurveillance, TruthSurveillance, make_surveillance
from planner import OwnshipState, Track, detect_threats
from planner.detection import linear_conflicts
from tests.harness.failing_planner import Failing

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

HEAD_ON = IntruderSpec("1", "small-uas", (1000.0, 25.0, -225.0), math.pi, 41.0)
FAR = IntruderSpec("far", "small-uas", (0.0, 3000.0, -200.0), 0.0, 22.0)


@dataclass(frozen=True)
class View:
    """An ownship state as the loop hands it to a planner (flying north at 22 m/s)."""

    position_ned: tuple[float, float, float] = (0.0, 0.0, -200.0)
    velocity_ned: tuple[float, float, float] = (22.0, 0.0, 0.0)
    course_rad: float = 0.0


def test_truth_surveillance_range() -> None:
    surv = TruthSurveillance(1500.0)
    obs = surv.observe(0.1, (0.0, 0.0, -200.0), [HEAD_ON, FAR])
    assert [o.id for o in obs] == ["1"]
    assert obs[0].position_ned == pytest.approx((1000.0 - 4.1, 25.0, -225.0))
    assert obs[0].velocity_ned == pytest.approx((-41.0, 0.0, 0.0), abs=1e-9)


def test_default_range_is_outer_ring() -> None:
    cfg = LoopConfig()
    surv = make_surveillance(cfg.surveillance, np.random.default_rng(0), 1500.0)
    assert isinstance(surv, TruthSurveillance) and surv.range_m == 1500.0


def test_sensor_noise_latency_dropout_seeded() -> None:
    cfg = SurveillanceConfig(
        position_sigma_m=10.0, velocity_sigma_mps=1.0, latency_s=0.5, dropout_probability=0.2
    )
    a = SensorSurveillance(cfg, np.random.default_rng(7), 1e6)
    b = SensorSurveillance(cfg, np.random.default_rng(7), 1e6)
    runs = [[s.observe(t, (0, 0, -200), [HEAD_ON]) for t in np.arange(0.0, 400.0)] for s in (a, b)]
    assert runs[0] == runs[1]
    obs = [o for step in runs[0] for o in step]
    assert runs[0][0] == ()  # no measurement is 0.5 s old yet at t = 0
    assert 0.7 < len(obs) / 399 < 0.9  # dropout 20 %
    truth = np.array([HEAD_ON.states_at([o.time_s])[0][0] for o in obs])
    err = np.array([o.position_ned for o in obs]) - truth
    assert np.std(err, axis=0) == pytest.approx([10.0, 10.0, 10.0], rel=0.15)
    stamped = [(t, o) for t, step in zip(np.arange(0.0, 400.0), runs[0], strict=True) for o in step]
    assert all(o.time_s == pytest.approx(t - 0.5) for t, o in stamped)
    c = SensorSurveillance(cfg, np.random.default_rng(8), 1e6)
    assert [c.observe(t, (0, 0, -200), [HEAD_ON]) for t in np.arange(0.0, 400.0)] != runs[0]


def test_planner_by_name() -> None:
    assert isinstance(make_planner("none"), NoAvoidance)
    assert isinstance(make_planner("local-level", LoopConfig().planner), LocalLevelAvoidance)
    with pytest.raises(ValueError, match="equipage"):
        make_planner("tcas")


def test_local_level_plans_only_against_a_threat() -> None:
    planner = LocalLevelAvoidance(LoopConfig().planner)
    surv = TruthSurveillance(1500.0)
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    d = planner.update(0.1, View(), surv.observe(0.1, (0, 0, -200), [HEAD_ON]), w_s, w_f)
    assert d.threat_ids == ("1",)
    assert d.waypoints_ned is not None and len(d.waypoints_ned) == LoopConfig().planner.m
    assert d.latency_s is not None and d.latency_s > 0
    # Deviates from the straight mission leg somewhere.
    off = [math.hypot(w[1], w[2] + 200.0) for w in d.waypoints_ned]
    assert max(off) > 10.0
    parallel = IntruderSpec("p", "small-uas", (0.0, 800.0, -200.0), 0.0, 22.0)
    obs = surv.observe(0.1, (0, 0, -200), [parallel])
    fresh = LocalLevelAvoidance(LoopConfig().planner)
    assert obs and fresh.update(0.1, View(), obs, w_s, w_f).waypoints_ned is None
    assert NoAvoidance().update(0.1, View(), obs, w_s, w_f).waypoints_ned is None


def test_threat_hold() -> None:
    # After the last update with a threat, avoidance goes on for threat_hold_s, then stops.
    # (a track missing from an update is coasted: no coasting past the hold here)
    planner = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=2.0, coast_s=0.0)
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    surv = TruthSurveillance(1500.0)
    assert planner.update(
        0.0, View(), surv.observe(0.0, (0, 0, -200), [HEAD_ON]), w_s, w_f
    ).threat_ids
    parallel = IntruderSpec("p", "small-uas", (0.0, 800.0, -200.0), 0.0, 22.0)
    obs = surv.observe(1.0, (0, 0, -200), [parallel])
    held = planner.update(2.0, View(), obs, w_s, w_f)
    assert held.threat_ids == () and held.waypoints_ned is not None
    assert planner.update(2.5, View(), obs, w_s, w_f).waypoints_ned is None


def test_fallback_volume_when_the_padded_one_is_blocked() -> None:
    # Head-on, 30 m off the nose, 900 m ahead: no path clears a 1 km volume, one clears 152 m.
    cfg = LoopConfig().planner.replace(d_s=1000.0, h_s=100.0)
    near = IntruderSpec("n", "small-uas", (900.0, 30.0, -200.0), math.pi, 30.0)
    obs = TruthSurveillance(1500.0).observe(0.0, (0, 0, -200), [near])
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    alone = LocalLevelAvoidance(cfg).update(0.0, View(), obs, w_s, w_f)
    assert not alone.collision_free
    ladder = LocalLevelAvoidance(cfg, fallback_volumes_m=((152.4, 61.0),))
    assert ladder.update(0.0, View(), obs, w_s, w_f).collision_free


def test_threat_when_descending_into_the_ownship() -> None:
    # Right above, same horizontal velocity, descending at 3 m/s: the CPA test (horizontal
    # t_cpa = 0, 100 m above) misses it; its straight-line motion enters the cylinder.
    above = IntruderSpec("a", "small-uas", (0.0, 0.0, -300.0), 0.0, 22.0, vertical_rate_mps=-3.0)
    obs = TruthSurveillance(1500.0).observe(0.0, (0, 0, -200), [above])
    cfg = LoopConfig().planner
    tracks = [Track(o.position_ned, o.velocity_ned, id=o.id) for o in obs]
    assert not detect_threats(OwnshipState((0.0, 0.0, -200.0), 0.0, 22.0), tracks, cfg).any
    d = LocalLevelAvoidance(cfg).update(0.0, View(), obs, (0, 0, -200), (1500, 0, -200))
    assert d.threat_ids == ("a",) and d.waypoints_ned is not None


def test_no_rejoin_into_a_conflict() -> None:
    # Avoiding, heading 45 deg right of the mission leg: an intruder 600 m north flying north
    # at 10 m/s stays > 500 m away on this course, but the way back to w_f runs into it.
    w_s, w_f = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
    away = View(velocity_ned=(15.556, 15.556, 0.0), course_rad=math.pi / 4)
    slow = IntruderSpec("s", "small-uas", (600.0, 0.0, -200.0), 0.0, 10.0)
    surv = TruthSurveillance(1500.0)
    fresh = LocalLevelAvoidance(LoopConfig().planner)
    assert (
        fresh.update(10.0, away, surv.observe(10.0, (0, 0, -200), [slow]), w_s, w_f).waypoints_ned
        is None
    )
    avoiding = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=0.0)
    assert avoiding.update(
        0.0, View(), surv.observe(0.0, (0, 0, -200), [HEAD_ON]), w_s, w_f
    ).waypoints_ned
    d = avoiding.update(10.0, away, surv.observe(10.0, (0, 0, -200), [slow]), w_s, w_f)
    assert d.threat_ids == ("s",) and d.waypoints_ned is not None


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.floats(-800.0, 800.0), min_size=3, max_size=3),
    st.lists(st.floats(-60.0, 60.0), min_size=3, max_size=3),
)
def test_linear_conflicts_agree_with_the_segment_metric(p: list[float], v: list[float]) -> None:
    # The threat test's closed form and the NMAC metric's segment test on one straight segment.
    horizon = 60.0
    got = linear_conflicts(np.array([p]), np.array([v]), horizon, 350.0, 65.0)[0]
    rel = np.array([p, np.add(p, np.multiply(v, horizon))])
    assert got == volume_entered([0.0, horizon], rel, np.zeros((2, 3)), 350.0, 65.0)


def test_loop_config_round_trips_to_json_and_refuses_bad_values() -> None:
    cfg = LoopConfig()
    d = json.loads(json.dumps(cfg.to_dict()))
    assert d["planner"]["d_s"] == 250.0 and d["planner"]["collision_check"] == "swept"
    assert d["surveillance"]["rate_hz"] == 1.0 and d["threat_hold_s"] == cfg.threat_hold_s
    with pytest.raises(ValueError, match="rate_hz"):
        SurveillanceConfig(rate_hz=0.0)
    with pytest.raises(ValueError, match="dropout_probability"):
        SurveillanceConfig(dropout_probability=1.0)
    with pytest.raises(ValueError, match="wall_time_budget_s"):
        LoopConfig(wall_time_budget_s=float("nan"))
    with pytest.raises(ValueError, match="surveillance.rate_hz"):
        LoopConfig(surveillance=SurveillanceConfig(rate_hz=3.0))  # 20 Hz guidance / 3
    assert LoopConfig(surveillance=SurveillanceConfig(rate_hz=2.0)).surveillance.rate_hz == 2.0


# --- flown by JSBSim -------------------------------------------------------------------------

ROW_COLUMNS = [
    "encounter_id",
    "equipage",
    "seed",
    "status",
    "error",
    "nmac",
    "lowc",
    "n_nmac_intruders",
    "min_horizontal_m",
    "vertical_at_min_m",
    "t_min_s",
    "worst_intruder",
    "path_length_m",
    "nominal_path_length_m",
    "path_ratio",
    "extra_path_m",
    "max_deviation_m",
    "time_lost_s",
    "mission_complete",
    "planner_cycles",
    "unresolved_cycles",
    "avoid_time_s",
    "latency_p50_ms",
    "latency_p99_ms",
    "latency_max_ms",
    "wall_time_s",
    "sim_time_s",
]
NOISY = SurveillanceConfig(
    position_sigma_m=15.0, velocity_sigma_mps=1.5, latency_s=0.5, dropout_probability=0.1
)


@pytest.fixture(scope="module")
def paper() -> Encounter:
    return encounters.load(encounters.library_file("paper-three-intruders"))


@pytest.fixture(scope="module")
def rough(paper: Encounter) -> Encounter:
    """The paper's scenario in moderate turbulence, 40 s."""
    env = Environment(turbulence="moderate")
    return dataclasses.replace(paper, environment=env, duration_s=40.0)


def comparable(result: EncounterResult) -> pd.DataFrame:
    row = result.to_frame()
    return row.drop(columns=[c for c in row.columns if c.startswith(("wall_", "latency_"))])


def test_same_seed_same_result_with_turbulence_and_noise(rough: Encounter) -> None:
    cfg = dataclasses.replace(LoopConfig(), surveillance=NOISY)
    a = run_encounter(rough, "local-level", cfg, seed=5)
    b = run_encounter(rough, "local-level", cfg, seed=5)
    c = run_encounter(rough, "local-level", cfg, seed=6)
    assert a.status == b.status == c.status == "ok"
    assert a.planner_cycles > 0
    pd.testing.assert_frame_equal(comparable(a), comparable(b))
    pd.testing.assert_frame_equal(a.trajectory, b.trajectory)
    assert [p.waypoints_ned for p in a.plans] == [p.waypoints_ned for p in b.plans]
    own = [r.trajectory[r.trajectory.object == "ownship"] for r in (a, c)]
    n = min(map(len, own))  # each run ends when its mission is complete: compare the common part
    assert not np.allclose(
        own[0][["north_m", "east_m", "down_m"]][:n], own[1][["north_m", "east_m", "down_m"]][:n]
    )


def test_row_has_the_contract_columns(paper: Encounter) -> None:
    # a 500 m mission: the avoidance delays it past the encounter's 30 s end, and the run
    # goes on to the first record (10 Hz) at or after the mission's last waypoint
    own = dataclasses.replace(paper.ownship, waypoints_ned=((500.0, 0.0, -200.0),))
    r = run_encounter(
        dataclasses.replace(paper, ownship=own, duration_s=30.0), "local-level", seed=2
    )
    row = r.to_frame()
    assert len(row) == 1
    assert list(row.columns) == ROW_COLUMNS + list(paper.geometry_columns())
    assert row.loc[0, "equipage"] == "local-level" and row.loc[0, "seed"] == 2
    assert bool(row.loc[0, "mission_complete"]) and r.mission_complete_s > 30.0
    end_s = math.ceil(r.mission_complete_s * 10.0 - 1e-6) / 10.0
    assert row.loc[0, "sim_time_s"] == pytest.approx(end_s)
    assert row.loc[0, "planner_cycles"] == r.planner_cycles > 0
    assert r.status == "ok" and row.loc[0, "nmac"] is not pd.NA
    assert (str(row["nmac"].dtype), str(row["lowc"].dtype)) == ("boolean", "boolean")
    assert bool(row.loc[0, "nmac"]) == r.nmac and isinstance(r.summary()["nmac"], bool)
    traj = r.trajectory
    assert list(traj.columns) == [
        "t_s",
        "object",
        "north_m",
        "east_m",
        "down_m",
        "roll_rad",
        "pitch_rad",
        "heading_rad",
    ]  # JSBSim's Euler angles, ownship
    assert set(traj.object) == {"ownship", "intruder-1", "intruder-2", "intruder-3"}
    own = traj[traj.object == "ownship"]
    assert len(own) == round(end_s * 10.0) + 1 and np.allclose(np.diff(own.t_s), 0.1)
    s = r.summary()
    assert {"status", "equipage", "nmac", "lowc", "path_length_m", "nominal_path_length_m"} <= set(
        s
    )
    assert set(s["intruders"][0]) >= {
        "id",
        "min_horizontal_m",
        "vertical_at_min_m",
        "nmac",
        "t_min_s",
    }
    assert set(s["planner"]["latency_ms"]) == {"p50", "p99", "max", "mean", "total"}
    json.dumps(s, allow_nan=False)


def test_diverged_is_a_result(paper: Encounter) -> None:
    # A mission into the ground: JSBSim reports ground contact.
    own = dataclasses.replace(
        paper.ownship, position_ned=(0.0, 0.0, -60.0), waypoints_ned=((1500.0, 0.0, 200.0),)
    )
    r = run_encounter(dataclasses.replace(paper, ownship=own, duration_s=60.0), "none")
    assert r.status == "diverged" and "ground" in r.error
    assert 0 < r.to_frame().loc[0, "sim_time_s"] < 60.0
    assert len(r.trajectory) > 0
    # Not flown to its end: NMAC / LoWC unknown (missing), the flown part's separations kept.
    assert r.nmac is None and r.lowc is None
    row = r.to_frame()
    for col in ("nmac", "lowc", "n_nmac_intruders"):
        assert row.loc[0, col] is pd.NA, col
    assert np.isfinite(row.loc[0, "min_horizontal_m"])
    s = r.summary()
    assert s["nmac"] is None and s["lowc"] is None
    assert len(s["intruders"]) == 3
    assert all(i["nmac"] is None and i["lowc"] is None for i in s["intruders"])
    assert all(isinstance(i["min_horizontal_m"], float) for i in s["intruders"])
    assert '"nmac": null' in json.dumps(s, allow_nan=False)


def test_timeout_is_a_result(paper: Encounter) -> None:
    cfg = dataclasses.replace(LoopConfig(), wall_time_budget_s=1e-6)
    r = run_encounter(paper, "local-level", cfg)
    assert r.status == "timeout" and "budget" in r.error
    row = r.to_frame()
    assert row[["nmac", "lowc", "n_nmac_intruders"]].isna().all(axis=None)
    assert str(row["nmac"].dtype) == "boolean" and r.summary()["nmac"] is None


def test_other_failures_are_results(paper: Encounter) -> None:
    # an aircraft whose folder went away after it was loaded: JSBSim finds no model
    gone = dataclasses.replace(load_aircraft(), folder=Path("/nonexistent/no-such-aircraft"))
    r = run_encounter(paper, "none", LoopConfig(aircraft=gone))
    # The error names what failed: the exception, the model and the aircraft not found.
    assert r.status == "error"
    assert re.match(r"[A-Z]\w*: ", r.error), r.error
    assert "JSBSim could not load" in r.error and "no-such-aircraft" in r.error, r.error
    row = r.to_frame()
    assert row.loc[0, "status"] == "error"
    # Nothing flown: nothing measured.
    assert row.loc[0, "nmac"] is pd.NA and row.loc[0, "lowc"] is pd.NA
    assert np.isnan(row.loc[0, "min_horizontal_m"]) and np.isnan(row.loc[0, "path_length_m"])


def test_planner_exception_is_a_result(paper: Encounter) -> None:
    r = run_encounter(paper, Failing())
    assert r.status == "planner_error" and "planner broke" in r.error
    assert r.equipage == "failing"
    assert r.sim_time_s == pytest.approx(2.0)
