"""The local-level planner through dropouts and latency: coasted tracks, predicted tracks."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

import encounters
from encounters.types import IntruderSpec
from harness.flight.config import LoopConfig, SurveillanceConfig
from harness.flight.contract import W_F as CONTRACT_W_F
from harness.flight.contract import W_S as CONTRACT_W_S
from harness.flight.contract import scenario
from harness.flight.loop import run_encounter
from harness.flight.planners import LocalLevelAvoidance
from harness.flight.surveillance import Observation, SensorSurveillance, TruthSurveillance
from planner import Avoidance, Track

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

W_S, W_F = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)
HEAD_ON = IntruderSpec("1", "small-uas", (1000.0, 25.0, -225.0), math.pi, 41.0)


@dataclass(frozen=True)
class View:
    """The ownship as the loop hands it to a planner (flying north at 22 m/s)."""

    position_ned: tuple[float, float, float] = (0.0, 0.0, -200.0)
    velocity_ned: tuple[float, float, float] = (22.0, 0.0, 0.0)
    course_rad: float = 0.0


def test_an_empty_update_within_the_hold_still_avoids() -> None:
    planner = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=3.0)
    obs = TruthSurveillance(1500.0).observe(0.0, W_S, [HEAD_ON])
    assert planner.update(0.0, View(), obs, W_S, W_F).threat_ids == ("1",)
    later = View(position_ned=(22.0, 0.0, -200.0))
    d = planner.update(1.0, later, (), W_S, W_F)  # the track dropped out
    assert d.threat_ids == ("1",) and d.waypoints_ned is not None


def test_a_dropped_track_is_coasted_then_forgotten() -> None:
    # Coasted while younger than max(coast_s, threat_hold_s); a dropped threat among other
    # tracks is still planned against.
    planner = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=0.0, coast_s=2.0)
    surv = TruthSurveillance(1500.0)
    assert planner.update(0.0, View(), surv.observe(0.0, W_S, [HEAD_ON]), W_S, W_F).threat_ids
    parallel = IntruderSpec("p", "small-uas", (0.0, 800.0, -200.0), 0.0, 22.0)
    only_p = surv.observe(1.0, W_S, [parallel])
    assert planner.update(1.0, View(), only_p, W_S, W_F).threat_ids == ("1",)
    gone = planner.update(2.0, View(), surv.observe(2.0, W_S, [parallel]), W_S, W_F)
    assert gone.threat_ids == () and gone.waypoints_ned is None


def test_tracks_are_predicted_to_the_update_time() -> None:
    # A 41 m/s intruder measured 0.5 s late is planned where it is now, not 20 m behind.
    cfg = SurveillanceConfig(latency_s=0.5)
    sensor = SensorSurveillance(cfg, np.random.default_rng(0), 1500.0)
    obs = sensor.observe(10.0, W_S, [HEAD_ON])
    assert obs and obs[0].time_s == 9.5
    pos_now, _ = HEAD_ON.states_at(np.array([10.0]))
    assert np.linalg.norm(np.subtract(obs[0].position_ned, pos_now[0])) > 20.0
    avoidance = Avoidance(LoopConfig().planner)
    tracks = [Track(o.position_ned, o.velocity_ned, id=o.id, time_s=o.time_s) for o in obs]
    (track,) = avoidance.predicted(10.0, tracks)
    assert track.time_s == 10.0
    np.testing.assert_allclose(track.position_ned, pos_now[0], atol=1e-9)


def test_a_late_track_makes_the_threat_call_of_the_current_one() -> None:
    # Crossing from the east at 41 m/s, measured 0.5 s late (20.5 m further east): where the
    # call is close, the late measurement taken as current would miss (north 40 m) or invent
    # (north 830 m) a threat; predicted to now it makes the call of the current state.
    for north_m in (40.0, 830.0):
        now = Observation("x", 10.0, (north_m, 800.0, -200.0), (0.0, -41.0, 0.0))
        late = Observation("x", 9.5, (north_m, 820.5, -200.0), (0.0, -41.0, 0.0))
        as_now = Observation("x", 10.0, late.position_ned, late.velocity_ned)
        calls = [
            LocalLevelAvoidance(LoopConfig().planner).update(10.0, View(), [o], W_S, W_F)
            for o in (now, late, as_now)
        ]
        assert calls[0].threat_ids == calls[1].threat_ids != calls[2].threat_ids
        assert (calls[0].waypoints_ned is None) == (calls[1].waypoints_ned is None)


@pytest.mark.parametrize("dropout", [0.3, 0.5])
def test_library_through_dropouts_without_nmac(dropout: float) -> None:
    # JSBSim flies the library x 3 seeds equipped with tracks dropping out; before coasting,
    # 0.3 gave an NMAC (late-turn) and 0.5 three (late-turn x 2, paper-three-intruders).
    cfg = dataclasses.replace(
        LoopConfig(), surveillance=SurveillanceConfig(dropout_probability=dropout)
    )
    nmacs, cycles = [], 0
    for path in encounters.library_files():
        enc = encounters.load(path)
        for seed in range(3):
            r = run_encounter(enc, "local-level", cfg, seed=seed)
            row = r.to_frame().iloc[0]
            assert row.status == "ok", (enc.id, seed, r.error)
            cycles += int(row.planner_cycles)
            if row.nmac:
                nmacs.append((enc.id, seed, float(row.min_horizontal_m)))
    assert cycles > 0
    assert nmacs == []


def test_the_adapter_only_hands_observations_on_as_tracks() -> None:
    # The loop's local-level planner decides exactly as planner.Avoidance fed the same
    # observations as planner tracks, over the contract check's noisy, late, dropping feed.
    cfg = LoopConfig()
    flown = LocalLevelAvoidance(cfg.planner, cfg.fallback_volumes_m, cfg.threat_hold_s)
    lifted = Avoidance(cfg.planner, cfg.fallback_volumes_m, cfg.threat_hold_s)
    planned = 0
    for u in scenario(seed=4):
        tracks = [Track(o.position_ned, o.velocity_ned, id=o.id, time_s=o.time_s) for o in u.tracks]
        a = flown.update(u.time_s, u.ownship, u.tracks, CONTRACT_W_S, CONTRACT_W_F)
        b = lifted.update(u.time_s, u.ownship, tracks, CONTRACT_W_S, CONTRACT_W_F)
        assert dataclasses.replace(a, latency_s=None) == dataclasses.replace(b, latency_s=None)
        planned += a.waypoints_ned is not None
    assert planned >= 20
