"""The closed loop's parts: surveillance, the planner adapter; and flown encounters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from encounters.types import IntruderSpec
from harness.config import LoopConfig, SurveillanceConfig
from harness.planners import LocalLevelAvoidance, NoAvoidance, make_planner
from harness.surveillance import SensorSurveillance, TruthSurveillance, make_surveillance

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
    planner = LocalLevelAvoidance(LoopConfig().planner, threat_hold_s=2.0)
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
