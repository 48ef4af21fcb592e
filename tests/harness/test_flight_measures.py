"""What a flight measures: flown to the mission's end, rejoined ahead, resolved in its plane.

Encounters from `encounters.random_model.sample(5, i)` (what `wellclear sample --n 50
--seed 5` writes as rnd-5-i.toml) that showed each fault on JSBSim: rnd-5-20 (mvp pushes the
ownship past its first waypoint), rnd-5-44 (mvp pushes it aside for 77 s: its mission ends
at 167 s, the encounter at 73 s; mvp "horizontal" changed its altitude by 199 m before the
fix) and rnd-5-23 (one level intruder: mvp's default mode changed the altitude by 165 m).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from encounters import Encounter
from encounters.random_model import sample
from harness.flight.config import LoopConfig
from harness.flight.loop import _MissionProgress, mission_time_limit_s, run_encounter
from harness.flight.metrics import _distance_to_polyline, closest_approach
from harness.flight.results import EncounterResult
from planner import Decision, Track
from planner.mvp import ModifiedVoltagePotential
from planner.resolution import ResolutionConfig

slow = pytest.mark.slow


def _mvp_mode(cfg: LoopConfig, mode: str) -> LoopConfig:
    """`cfg` with mvp resolving in `mode` ("both", "horizontal", "vertical")."""
    return cfg.with_settings("mvp", dataclasses.replace(cfg.settings("mvp"), mode=mode))


@dataclass(frozen=True)
class OwnView:
    """An ownship state as the loop hands it to a planner."""

    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    course_rad: float


def _own(result: EncounterResult) -> np.ndarray:
    tr = result.trajectory
    out: np.ndarray = tr[tr.object == "ownship"][["north_m", "east_m", "down_m"]].to_numpy()
    return out


def backtrack_m(encounter: Encounter, own: np.ndarray) -> float:
    """How far the ownship flew back along its mission: the largest drop of its progress
    (arc length of the nearest point of the nominal polyline) below the furthest reached."""
    line = np.vstack(
        [
            np.asarray(encounter.ownship.position_ned)[None, :2],
            np.asarray(encounter.ownship.waypoints_ned)[:, :2],
        ]
    )
    _, arc = _distance_to_polyline(np.ascontiguousarray(own[:, :2]), line)
    return float(np.max(np.maximum.accumulate(arc) - arc))


# --- A: flown until the mission is complete ---------------------------------------------------


@slow
def test_pushed_aside_ownship_flies_until_its_mission_is_complete() -> None:
    # sample(5, 44) served here until the Aerosonde flew at 20 Hz: there its mvp run now
    # avoids for 131 s and stops at the time limit, censored (complete at 152 s at 40 and
    # 120 Hz; docs/error-budget.md). sample(5, 4) is pushed aside past its end at every rate.
    enc = sample(5, 4)
    r = run_encounter(enc, "mvp", seed=0)
    assert r.status == "ok"
    # It did not finish by the encounter's end (76.3 s) before; now it flies on to finish.
    assert math.isfinite(r.mission_complete_s) and r.mission_complete_s > enc.duration_s
    assert r.sim_time_s == pytest.approx(r.mission_complete_s, abs=0.15)
    assert r.sim_time_s < mission_time_limit_s(enc)
    row = r.to_frame().iloc[0]
    assert bool(row["mission_complete"]) is True
    # The path is measured to the last waypoint, where the run ends, and is longer than any
    # path the encounter's duration could hold (the cap the rows showed before).
    assert row["path_length_m"] > enc.ownship.airspeed_mps * enc.duration_s + 1000.0
    assert row["extra_path_m"] == pytest.approx(row["path_length_m"] - row["nominal_path_length_m"])
    # Intruder metrics over the whole flight: the intruders are recorded as long as the
    # ownship, and the closest approach is the one over every record.
    tr = r.trajectory
    times = {o: g.t_s.to_numpy() for o, g in tr.groupby("object")}
    assert all(np.array_equal(times["ownship"], t) for t in times.values())
    assert times["ownship"][-1] == pytest.approx(r.sim_time_s, abs=0.1)
    intr = tr[tr.object == "intruder-1"][["north_m", "east_m", "down_m"]].to_numpy()
    ca = closest_approach(times["ownship"], _own(r), intr)
    (m,) = r.intruders
    assert m.min_horizontal_m == ca.min_horizontal_m and m.t_min_s == ca.t_min_s
    brute = np.hypot(*(_own(r)[:, :2] - intr[:, :2]).T).min()
    assert m.min_horizontal_m <= brute + 1e-9 and brute - m.min_horizontal_m < 5.0


@slow
def test_unequipped_run_still_ends_at_the_encounters_end() -> None:
    enc = sample(5, 20)
    r = run_encounter(enc, "none", seed=0)
    assert r.mission_complete_s < enc.duration_s
    tick = 1.0 / LoopConfig().guidance_rate_hz  # the loop's tick
    assert r.sim_time_s == pytest.approx(math.floor(enc.duration_s / tick + 1e-9) * tick)


class AlwaysAway:
    """A planner that pushes the ownship east for ever: its mission is never complete."""

    name = "always-away"

    def update(
        self,
        time_s: float,
        ownship: OwnView,
        tracks: Sequence[object],
        w_s: tuple[float, float, float],
        w_f: tuple[float, float, float],
    ) -> Decision:
        n, e, d = ownship.position_ned
        return Decision(waypoints_ned=((n, e + 2000.0, d), (n, e + 4000.0, d)))


@slow
def test_a_run_that_hits_the_time_limit_is_censored() -> None:
    enc = sample(5, 20)
    short = dataclasses.replace(
        enc, ownship=dataclasses.replace(enc.ownship, waypoints_ned=(enc.ownship.waypoints_ned[0],))
    )
    limit = mission_time_limit_s(short)
    nominal_s = math.hypot(*short.ownship.waypoints_ned[0][:2]) / short.ownship.airspeed_mps
    assert limit == pytest.approx(max(short.duration_s, 2.0 * nominal_s + 120.0))
    r = run_encounter(short, AlwaysAway(), LoopConfig(), seed=0)
    assert r.status == "ok" and math.isnan(r.mission_complete_s)
    assert r.sim_time_s == pytest.approx(limit, abs=1.0 / LoopConfig().guidance_rate_hz)  # a tick
    row = r.to_frame().iloc[0]
    assert bool(row["mission_complete"]) is False
    for col in ("path_length_m", "path_ratio", "extra_path_m", "time_lost_s"):
        assert math.isnan(row[col]), col
    s = r.summary()
    assert s["mission_complete"] is False and s["path_length_m"] is None


# --- B: the rejoin takes the next mission waypoint ahead ----------------------------------------

DOGLEG = ((500.0, 0.0, -200.0), (500.0, 800.0, -200.0))  # north 500 m, then east 800 m


def test_rejoin_skips_a_corner_the_ownship_was_pushed_past() -> None:
    m = _MissionProgress((0.0, 0.0, -200.0), DOGLEG, 1000.0)
    m.skip_passed((300.0, -50.0, -200.0))  # before the corner: it stays
    assert m.next == 0 and m.ahead()[0] == DOGLEG[0]
    m.skip_passed((450.0, 100.0, -200.0))  # pushed right, across the corner's bisector
    assert m.next == 1 and m.ahead()[0] == DOGLEG[1] and m.leg() == (DOGLEG[0], DOGLEG[1])
    m.skip_passed((900.0, 2000.0, -200.0))  # far past the last waypoint: it is never skipped
    assert m.next == 1 and not m.complete


@slow
def test_after_avoiding_the_ownship_does_not_fly_back_along_its_mission() -> None:
    enc = sample(5, 20)
    r = run_encounter(enc, "mvp", seed=0)
    assert r.status == "ok" and r.planner_cycles > 0
    # before the fix it flew 660 m back to the first waypoint it had been pushed past
    assert backtrack_m(enc, _own(r)) < 50.0


# --- C: mvp resolves in the plane it is asked to, from the commanded vertical rate --------------


def test_mvp_horizontal_ignores_a_measured_sag() -> None:
    cfg = ResolutionConfig(protected_horizontal_m=700.0, protected_vertical_m=90.0)
    intruder = Track((2000.0, 100.0, -180.0), (-30.0, 0.0, 0.0), id="a", time_s=0.0)  # 20 m low
    w_s, w_f = (0.0, 0.0, -200.0), (5000.0, 0.0, -200.0)
    for mode in ("horizontal", "both"):
        mvp = ModifiedVoltagePotential(cfg, mode=mode)
        sagging = OwnView((0.0, 0.0, -199.0), (20.0, 0.0, 0.8), 0.0)  # 1 m low, sinking
        d = mvp.update(0.0, sagging, [intruder], w_s, w_f)
        assert d.waypoints_ned is not None
        if mode == "horizontal":  # no altitude change at all: the mission's altitude
            assert all(w[2] == pytest.approx(-200.0) for w in d.waypoints_ned)
        else:  # it climbs to the volume's edge above the intruder, as from level flight
            level = ModifiedVoltagePotential(cfg, mode=mode).update(
                0.0, OwnView((0.0, 0.0, -200.0), (20.0, 0.0, 0.0), 0.0), [intruder], w_s, w_f
            )
            assert level.waypoints_ned is not None
            assert d.waypoints_ned[0][2] == pytest.approx(level.waypoints_ned[0][2])
            assert d.waypoints_ned[0][2] == pytest.approx(-180.0 - 90.0)


def _altitude_change_m(enc: Encounter, result: EncounterResult) -> float:
    return float(np.max(np.abs(_own(result)[:, 2] - enc.ownship.position_ned[2])))


@slow
@pytest.mark.parametrize("index", [20, 44])
def test_mvp_horizontal_holds_its_altitude_in_flight(index: int) -> None:
    enc = sample(5, index)
    r = run_encounter(enc, "mvp", _mvp_mode(LoopConfig(), "horizontal"), seed=0)
    assert r.status == "ok" and r.planner_cycles > 0
    assert _altitude_change_m(enc, r) < 15.0  # 61 m and 199 m before the fix


@slow
def test_mvp_default_mode_moves_no_further_than_its_volume() -> None:
    enc = sample(5, 23)  # one level intruder: MVP moves the vertical miss to the edge at most
    assert len(enc.intruders) == 1 and enc.intruders[0].vertical_rate_mps == 0.0
    cfg = LoopConfig()
    r = run_encounter(enc, "mvp", cfg, seed=0)
    assert r.status == "ok" and r.planner_cycles > 0
    assert _altitude_change_m(enc, r) < cfg.mvp.protected_vertical_m + 10.0  # 165 m before
