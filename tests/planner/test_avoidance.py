"""planner.Avoidance on its own (no harness): prediction, coasting, the hold, the rejoin test,
the fallback volumes; and the one detector's two tests."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from planner import Avoidance, OwnshipState, PlannerConfig, PlannerInputError, Track, detect_threats
from planner.detection import linear_conflicts

# The loop's planning volume and weights, as flown (harness.flight.config).
FLOWN = PlannerConfig(d_s=250.0, h_s=100.0, k1=2.0e4, k2=1.0, c_z=20.0)
W_S, W_F = (0.0, 0.0, -200.0), (1500.0, 0.0, -200.0)


@dataclass(frozen=True)
class Motion:
    """The ownship flying north at 22 m/s (planner.OwnshipMotion)."""

    position_ned: tuple[float, float, float] = (0.0, 0.0, -200.0)
    velocity_ned: tuple[float, float, float] = (22.0, 0.0, 0.0)
    course_rad: float = 0.0


def head_on(time_s: float = 0.0, measured_s: float | None = None) -> Track:
    """41 m/s from 1000 m ahead at t = 0, 25 m right and 25 m below, measured at measured_s."""
    at = time_s if measured_s is None else measured_s
    return Track((1000.0 - 41.0 * at, 25.0, -175.0), (-41.0, 0.0, 0.0), id="1", time_s=at)


PARALLEL = Track((0.0, 800.0, -200.0), (22.0, 0.0, 0.0), id="p")


def test_plans_against_a_threat_and_not_otherwise() -> None:
    d = Avoidance(FLOWN).update(0.0, Motion(), [head_on()], W_S, W_F)
    assert d.threat_ids == ("1",) and d.waypoints_ned is not None
    assert len(d.waypoints_ned) == FLOWN.m and d.collision_free
    assert d.latency_s is not None and d.latency_s > 0
    assert max(math.hypot(w[1], w[2] + 200.0) for w in d.waypoints_ned) > 10.0
    quiet = Avoidance(FLOWN).update(0.0, Motion(), [PARALLEL], W_S, W_F)
    assert quiet.threat_ids == () and quiet.waypoints_ned is None and quiet.latency_s is None


def test_hold_then_stop() -> None:
    avoid = Avoidance(FLOWN, threat_hold_s=2.0, coast_s=0.0)
    assert avoid.update(0.0, Motion(), [head_on()], W_S, W_F).threat_ids == ("1",)
    held = avoid.update(2.0, Motion(), [PARALLEL], W_S, W_F)
    assert held.threat_ids == () and held.waypoints_ned is not None
    assert avoid.update(2.5, Motion(), [PARALLEL], W_S, W_F).waypoints_ned is None


def test_a_dropped_track_is_coasted_then_forgotten() -> None:
    avoid = Avoidance(FLOWN, coast_s=2.0)
    assert avoid.update(0.0, Motion(), [head_on()], W_S, W_F).threat_ids
    coasted = avoid.update(1.0, Motion(), [PARALLEL], W_S, W_F)
    assert coasted.threat_ids == ("1",)
    assert avoid.update(2.0, Motion(), [PARALLEL], W_S, W_F).waypoints_ned is None
    # The hold lengthens the coasting: no dropout ends the hold early.
    assert Avoidance(FLOWN, threat_hold_s=5.0, coast_s=1.0).coast_s == 5.0


def test_tracks_are_predicted_to_the_update_time() -> None:
    avoid = Avoidance(FLOWN)
    late = head_on(10.0, measured_s=9.5)
    (now,) = avoid.predicted(10.0, [late])
    assert now.time_s == 10.0 and now.velocity_ned == late.velocity_ned
    assert now.position_ned == pytest.approx(head_on(10.0).position_ned, abs=1e-9)
    # Coasted from its measurement, not from the last prediction.
    (coasted,) = avoid.predicted(11.0, [])
    assert coasted.position_ned == pytest.approx(head_on(11.0).position_ned, abs=1e-9)
    # A track without a time is taken as measured now.
    (untimed,) = Avoidance(FLOWN).predicted(4.0, [Track((1.0, 2.0, 3.0), (1.0, 0.0, 0.0))])
    assert untimed.position_ned == (1.0, 2.0, 3.0)


def test_a_late_track_decides_as_the_current_one() -> None:
    for north_m in (40.0, 830.0):  # crossing from the east, the call close either way
        now = Track((north_m, 800.0, -200.0), (0.0, -41.0, 0.0), id="x", time_s=10.0)
        late = Track((north_m, 820.5, -200.0), (0.0, -41.0, 0.0), id="x", time_s=9.5)
        as_now = Track(late.position_ned, late.velocity_ned, id="x", time_s=10.0)
        calls = [
            dataclasses.replace(
                Avoidance(FLOWN).update(10.0, Motion(), [t], W_S, W_F), latency_s=None
            )
            for t in (now, late, as_now)
        ]
        assert calls[0] == calls[1]
        assert calls[0].threat_ids != calls[2].threat_ids


def test_threat_when_descending_into_the_ownship() -> None:
    # Right above, same horizontal velocity, descending at 3 m/s: the CPA test (horizontal
    # t_cpa 0, 100 m above) misses it; the entry test of the same detector flags it.
    above = Track((0.0, 0.0, -300.0), (22.0, 0.0, 3.0), id="a", time_s=0.0)
    report = detect_threats(OwnshipState((0.0, 0.0, -200.0), 0.0, 22.0), [above], FLOWN)
    assert not report.is_threat[0] and report.enters_volume[0] and report.conflicts[0]
    d = Avoidance(FLOWN).update(0.0, Motion(), [above], W_S, W_F)
    assert d.threat_ids == ("a",) and d.waypoints_ned is not None


def test_no_rejoin_into_a_conflict() -> None:
    # Avoiding, 45 deg right of the leg: an intruder 600 m north flying north at 10 m/s is
    # no conflict on this course, but the way straight back to w_f runs into it.
    away = Motion(velocity_ned=(15.556, 15.556, 0.0), course_rad=math.pi / 4)
    slow = Track((600.0, 0.0, -200.0), (10.0, 0.0, 0.0), id="s", time_s=10.0)
    assert Avoidance(FLOWN).update(10.0, away, [slow], W_S, W_F).waypoints_ned is None
    avoiding = Avoidance(FLOWN)
    assert avoiding.update(0.0, Motion(), [head_on()], W_S, W_F).waypoints_ned
    d = avoiding.update(10.0, away, [slow], W_S, W_F)
    assert d.threat_ids == ("s",) and d.waypoints_ned is not None


def test_fallback_volume_when_the_padded_one_is_blocked() -> None:
    # Head-on, 30 m off the nose, 900 m ahead: no path clears a 1 km volume, one clears 152 m.
    blocked = FLOWN.replace(d_s=1000.0)
    near = Track((900.0, 30.0, -200.0), (-30.0, 0.0, 0.0), id="n", time_s=0.0)
    assert not Avoidance(blocked).update(0.0, Motion(), [near], W_S, W_F).collision_free
    ladder = Avoidance(blocked, fallback_volumes_m=((152.4, 61.0),))
    assert ladder.update(0.0, Motion(), [near], W_S, W_F).collision_free


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: Avoidance(FLOWN, threat_hold_s=-1.0), "threat_hold_s"),
        (lambda: Avoidance(FLOWN, threat_hold_s=math.nan), "threat_hold_s"),
        (lambda: Avoidance(FLOWN, coast_s=-0.5), "coast_s"),
        (lambda: Avoidance(FLOWN, fallback_volumes_m=((0.0, 61.0),)), "d_s"),
        (lambda: Track((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), id=3, time_s=math.inf), "track[3].time_s"),
    ],
)
def test_bad_settings_name_the_field(build: object, field: str) -> None:
    with pytest.raises(PlannerInputError) as info:
        build()  # type: ignore[operator]
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")


def test_the_entry_test_agrees_with_dense_sampling() -> None:
    # Closed-form interval intersection against p + v t sampled every 1 ms over 60 s, on
    # random relative motions (the cases passing within 10 cm of the boundary left out).
    rng = np.random.default_rng(5)
    n, horizon, radius, half = 400, 60.0, 350.0, 65.0
    p = rng.uniform(-900.0, 900.0, (n, 3)) * np.array([1.0, 1.0, 0.2])
    v = rng.uniform(-60.0, 60.0, (n, 3)) * np.array([1.0, 1.0, 0.1])
    v[:20, :2] = 0.0  # no horizontal motion, half of them inside horizontally
    p[:10, :2] = rng.uniform(-240.0, 240.0, (10, 2))
    v[20:40, 2] = 0.0  # level, half of them inside vertically
    p[20:30, 2] = rng.uniform(-60.0, 60.0, 10)
    got = linear_conflicts(p, v, horizon, radius, half)
    assert 0 < got[:20].sum() < 20 and 0 < got[20:40].sum() < 20
    t = np.linspace(0.0, horizon, 60001)
    checked = 0
    for i in range(n):
        path = p[i] + v[i] * t[:, None]
        h = np.hypot(path[:, 0], path[:, 1]) - radius
        z = np.abs(path[:, 2]) - half
        margin = np.maximum(h, z)  # < 0 inside the cylinder
        if np.min(np.abs(margin)) < 0.1:  # grazing: a 1 ms step can step over it
            continue
        checked += 1
        assert got[i] == bool((margin < 0).any()), (p[i], v[i])
    assert checked > 300 and 20 < got.sum() < n - 20
