"""The closed loop: fly one encounter, equipped or not, and measure it.

JSBSim steps the ownship at the aircraft's rate (aircraft.toml [flight]) inside `Ownship.run`,
its autopilot flying the path manager's segments itself (docs/guidance.md); around it, in
Python: at the 10 Hz tick one
property read (has the segment ended? then the next goes in), surveillance at 1 Hz by default,
each update handed to the equipage's planner (planner.Avoidance when equipped): while it
avoids, its waypoints replace the mission's ahead; when it stops, the ownship rejoins its
mission at the next mission waypoint ahead of it (corners it was pushed past are skipped,
`_MissionProgress.skip_passed`). Intruders are closed-form, evaluated once for all the
surveillance instants (and the record instants, for the metrics); the unequipped ownship has
no planner to read tracks, so no surveillance runs for it. Positions are recorded at ~10 Hz;
metrics are computed afterwards.

A run lasts the encounter's duration_s, and longer while the ownship has not yet passed its
mission's last waypoint: an avoidance that pushed it aside costs the path it takes to finish.
It stops at `mission_time_limit_s` (twice the nominal mission's time + 120 s); a run stopped
there has not completed its mission, and its path cost is censored (results.EncounterResult).
The intruders fly on past duration_s as their motion does (closed form; a track straight on
along its last velocity), and separations are measured over the whole run.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from encounters.types import Encounter
from encounters.validation import aircraft_of
from harness.flight.config import LoopConfig
from harness.flight.errors import Diverged
from harness.flight.guidance import GuidanceConfig, PathManager
from harness.flight.metrics import intruder_metrics, latency_ms, path_metrics
from harness.flight.mission import GuidedOwnship, mission_length_m
from harness.flight.ownship import Ownship
from harness.flight.planners import NoAvoidance, Planner, planner_for, sensor_range_of
from harness.flight.results import EncounterResult, IntruderMetrics, PlanRecord, Status
from harness.flight.surveillance import make_surveillance
from planner import Decision

if TYPE_CHECKING:
    import pandas as pd  # loaded after the flight, for its trajectory: it starts sooner

Vec3 = tuple[float, float, float]


class _PlannerFailed(Exception):
    pass


class _OverBudget(Exception):
    pass


def _ratio(fast_hz: float, slow_hz: float) -> int:
    """Ticks of the fast rate per tick of the slow one (LoopConfig checks that it divides)."""
    return round(fast_hz / slow_hz)


def _flyable(
    waypoints: Sequence[Vec3], min_leg_m: float = 2 * GuidanceConfig().min_leg_m
) -> list[Vec3]:
    """Drop a waypoint horizontally within min_leg_m of the next one (keeping the later, so a
    plan's last node that lands on the mission waypoint gives way to it)."""
    out: list[Vec3] = []
    for i, w in enumerate(waypoints):
        nxt = waypoints[i + 1] if i + 1 < len(waypoints) else None
        if nxt is not None and math.hypot(nxt[0] - w[0], nxt[1] - w[1]) < min_leg_m:
            continue
        out.append(w)
    return out


def run_seeds(seed: int) -> tuple[int, np.random.Generator]:
    """(JSBSim seed, surveillance generator), both from SeedSequence(seed)."""
    jsbsim_ss, surveillance_ss = np.random.SeedSequence(seed).spawn(2)
    return int(jsbsim_ss.generate_state(1)[0] % 2**31), np.random.default_rng(surveillance_ss)


def _vec(v: Sequence[float]) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


class _MissionProgress:
    """Where the ownship is on its mission, read from the path manager's remaining waypoints.

    The path manager always flies the mission's remaining waypoints and then a point `reach_m`
    beyond the last one along the last mission leg, so that after the mission (and after an
    avoidance that ended on a diagonal rejoin) the ownship flies on along the mission line.
    """

    def __init__(self, start: Vec3, waypoints: Sequence[Sequence[float]], reach_m: float):
        self.start = start
        self.waypoints = tuple(_vec(w) for w in waypoints)
        self.next = 0
        last = np.asarray(self.waypoints[-1])
        before = np.asarray(self.waypoints[-2] if len(self.waypoints) > 1 else start)
        leg = last[:2] - before[:2]
        n, e = last[:2] + leg / max(float(np.linalg.norm(leg)), 1e-9) * reach_m
        self.beyond: Vec3 = (float(n), float(e), float(last[2]))
        self.route = (*self.waypoints, self.beyond)
        self._corners = [self._corner(i) for i in range(len(self.waypoints) - 1)]

    def _corner(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(w_i, n_i): corner i horizontally and the bisector of its legs in and out (the leg
        in alone where the mission turns straight back)."""
        before = np.asarray(self.waypoints[i - 1] if i else self.start)[:2]
        w, after = np.asarray(self.waypoints[i])[:2], np.asarray(self.waypoints[i + 1])[:2]
        q_in = (w - before) / max(float(np.linalg.norm(w - before)), 1e-9)
        q_out = (after - w) / max(float(np.linalg.norm(after - w)), 1e-9)
        n = q_in + q_out
        norm = float(np.linalg.norm(n))
        return w, (n / norm if norm > 1e-6 else q_in)

    def sync(self, remaining: Sequence[Vec3]) -> None:
        """The route still ahead is the tail of the path manager's list."""
        k = 0
        n = len(self.route)
        while k < len(remaining) and k < n and remaining[-1 - k] == self.route[-1 - k]:
            k += 1
        self.next = max(self.next, n - k)

    @property
    def complete(self) -> bool:
        return self.next >= len(self.waypoints)

    def leg(self) -> tuple[Vec3, Vec3]:
        """(w_s, w_f): the mission leg being flown (after the end: the last leg extended)."""
        if self.complete:
            return self.waypoints[-1], self.beyond
        w_s = self.start if self.next == 0 else self.waypoints[self.next - 1]
        return w_s, self.waypoints[self.next]

    def skip_passed(self, position: Sequence[float]) -> None:
        """Pass the mission's corners the ownship has gone beyond off the path manager's route
        (pushed aside while avoiding), so that it rejoins at the next one ahead (the paper's
        "next waypoint of its original path"), not one behind it. A corner is behind once the
        ownship is across its half-plane H(w_i, n_i), n_i the bisector of the legs in and out
        (the switching of Beard & McLain's straight-line paths). The last waypoint, the
        mission's destination, is never skipped: the path manager must pass it."""
        p = np.asarray(position, dtype=float)[:2]
        while (
            self.next < len(self.waypoints) - 1
            and float(np.dot(p - self._corners[self.next][0], self._corners[self.next][1])) >= 0.0
        ):
            self.next += 1

    def ahead(self) -> list[Vec3]:
        return list(self.route[min(self.next, len(self.waypoints)) :])


# A run goes on past the encounter's end until the ownship completes its mission, at most
# MISSION_TIME_FACTOR times the nominal mission's flight time plus MISSION_TIME_MARGIN_S.
MISSION_TIME_FACTOR = 2.0
MISSION_TIME_MARGIN_S = 120.0


def mission_time_limit_s(encounter: Encounter) -> float:
    """How long a run may fly: the encounter's duration, or longer for the ownship to finish
    its mission (start -> waypoints at its airspeed) within twice the nominal time + 120 s."""
    own = encounter.ownship
    nominal_s = mission_length_m(own.position_ned, own.waypoints_ned) / own.airspeed_mps
    return max(float(encounter.duration_s), MISSION_TIME_FACTOR * nominal_s + MISSION_TIME_MARGIN_S)


class _Clock(NamedTuple):
    """The loop's ticks: at most n_ticks guidance periods of dt_g s (the time limit), at least
    min_ticks (the encounter's duration); records and surveillance every rec_every and
    surv_every ticks."""

    n_ticks: int
    dt_g: float
    rec_every: int
    surv_every: int
    min_ticks: int


def _clock(encounter: Encounter, cfg: LoopConfig) -> _Clock:
    g_every = _ratio(1.0 / cfg.flight_dt_s, cfg.guidance_rate_hz)
    dt_g = g_every * cfg.flight_dt_s
    return _Clock(
        int(math.floor(mission_time_limit_s(encounter) / dt_g + 1e-9)),
        dt_g,
        _ratio(cfg.guidance_rate_hz, cfg.record_rate_hz),
        _ratio(cfg.guidance_rate_hz, cfg.surveillance.rate_hz),
        int(math.floor(encounter.duration_s / dt_g + 1e-9)),
    )


def run_encounter(
    encounter: Encounter, equipage: str | Planner, config: LoopConfig | None = None, seed: int = 0
) -> EncounterResult:
    """Fly `encounter` with `equipage` ("none" | "local-level", or any `Planner`, whose `name`
    becomes the result's equipage); failures come back as results.

    Status: "ok"; "diverged" (JSBSim NaN, ground contact or stall); "planner_error" (the
    planner raised); "timeout" (over config.wall_time_budget_s); "error" (anything else).
    The aircraft is config.aircraft, else the encounter's (`encounters.validation.aircraft_of`).
    The same seed gives the same result: JSBSim's seed and the surveillance generator both
    come from numpy.random.SeedSequence(seed).
    """
    cfg = config if config is not None else LoopConfig()
    if cfg.aircraft is None:
        cfg = cfg.flying(aircraft_of(encounter))
    planner = planner_for(equipage, cfg)
    name = planner.name
    clock = _clock(encounter, cfg)
    rec_times = np.arange(clock.n_ticks // clock.rec_every + 1) * (clock.rec_every * clock.dt_g)
    jsbsim_seed, rng = run_seeds(seed)

    run = _Run(encounter, planner, cfg, jsbsim_seed, rng, sensor_range_of(equipage, planner, cfg))
    wall0 = time.perf_counter()
    status: Status
    status, error = "ok", ""
    try:
        run.fly(*clock, wall0)
    except Diverged as exc:
        status, error = "diverged", str(exc)
    except _PlannerFailed as exc:
        cause = exc.__cause__
        status, error = "planner_error", f"{type(cause).__name__}: {cause}"
    except _OverBudget as exc:
        status, error = "timeout", str(exc)
    except Exception as exc:  # noqa: BLE001 - a failed run is a result
        status = "error"
        error = f"{type(exc).__name__}: {exc} | {traceback.format_exc(limit=3).splitlines()[-3]}"
    wall = time.perf_counter() - wall0
    return _result(encounter, name, seed, status, error, run, rec_times, wall, cfg)


class _Run:
    """The mutable state of one flight (kept apart so a failure keeps what was recorded)."""

    def __init__(
        self,
        encounter: Encounter,
        planner: Planner,
        cfg: LoopConfig,
        jsbsim_seed: int,
        rng: np.random.Generator,
        sensor_range_m: float,
    ) -> None:
        self.encounter = encounter
        self.sensor_range_m = sensor_range_m  # how far the equipage needs to see
        self.planner = planner
        if cfg.aircraft is None:  # resolved once, by the caller (run_encounter)
            raise ValueError("a run flies cfg.aircraft: resolve it first (LoopConfig.flying)")
        self.cfg = cfg
        self.aircraft = cfg.aircraft
        self.jsbsim_seed = jsbsim_seed
        self.rng = rng
        # NED position (m), then JSBSim's Euler angles phi, theta, psi (rad) for the exports
        self.own_rec: list[tuple[float, ...]] = []
        self.plans: list[PlanRecord] = []
        self.latencies: list[float] = []
        self.avoid_time_s = 0.0
        self.t_reached: float | None = None
        self.sim_time_s = 0.0

    def fly(
        self,
        n_ticks: int,
        dt_g: float,
        rec_every: int,
        surv_every: int,
        min_ticks: int,
        wall0: float,
    ) -> None:
        enc, cfg = self.encounter, self.cfg
        spec = enc.ownship
        env = enc.environment
        ownship = Ownship(
            spec.position_ned,
            spec.heading_rad,
            spec.airspeed_mps,
            seed=self.jsbsim_seed,
            wind_ned=env.wind_ned,
            turbulence=env.turbulence,
            aircraft=self.aircraft,
            dt_s=cfg.dt_s,
        )
        try:
            self._fly(ownship, n_ticks, dt_g, rec_every, surv_every, min_ticks, wall0)
        finally:
            ownship.close()

    def _fly(
        self,
        ownship: Ownship,
        n_ticks: int,
        dt_g: float,
        rec_every: int,
        surv_every: int,
        min_ticks: int,
        wall0: float,
    ) -> None:
        enc, cfg = self.encounter, self.cfg
        spec = enc.ownship
        start = _vec(spec.position_ned)
        sensor_range_m = cfg.planner.sensor_range_m
        mission = _MissionProgress(start, spec.waypoints_ned, sensor_range_m)
        bank_limit = ownship.aircraft.limits.bank_rad
        guidance = GuidanceConfig.for_bank_limit(bank_limit)
        pm = PathManager(mission.route, start, spec.airspeed_mps, guidance)
        leg_number = pm.leg_number
        # Period dt_g (whole JSBSim steps, the loop's clock); commands the first leg.
        guided = GuidedOwnship(ownship, pm, 1.0 / dt_g)
        step = guided.step
        surveillance = make_surveillance(cfg.surveillance, self.rng, self.sensor_range_m)
        # Unequipped: no planner reads tracks, so there is no surveillance to run.
        equipped = not isinstance(self.planner, NoAvoidance)
        surv_period = surv_every * dt_g
        # Every intruder's closed-form state at every surveillance instant, evaluated at once.
        measured = np.arange(0, n_ticks, surv_every) * dt_g - cfg.surveillance.latency_s
        ids = [str(s.id) for s in enc.intruders]
        truth = [s.states_at(measured) for s in enc.intruders] if equipped else []
        shape = (len(measured), len(ids), 3)
        truth_pos = np.stack([p for p, _ in truth], axis=1) if truth else np.zeros(shape)
        truth_vel = np.stack([v for _, v in truth], axis=1) if truth else np.zeros(shape)
        observe = surveillance.observe_states
        update = self.planner.update
        clock = time.perf_counter
        budget_s = cfg.wall_time_budget_s
        avoiding = False
        record = self.own_rec.append
        pose = ownship.pose
        k = 0
        try:
            for k in range(n_ticks + 1):
                if k % rec_every == 0:
                    record(pose())
                if k == n_ticks or (  # the limit; or the encounter's end, the mission complete
                    k >= min_ticks
                    and self.t_reached is not None
                    and (k == min_ticks or k % rec_every == 0)
                ):
                    break
                if k % surv_every == 0:
                    t = k * dt_g
                    if clock() - wall0 > budget_s:
                        raise _OverBudget(
                            f"over the wall-time budget of {budget_s} s at t = {t:.1f} s"
                        )
                    if equipped:
                        state = ownship.state
                        mission.sync(pm.remaining_waypoints)
                        mission.skip_passed(state.position_ned)
                        j = k // surv_every
                        tracks = observe(t, state.position_ned, ids, truth_pos[j], truth_vel[j])
                        w_s, w_f = mission.leg()
                        try:
                            decision = update(t, state, tracks, w_s, w_f)
                        except Exception as exc:
                            raise _PlannerFailed() from exc
                        if decision.waypoints_ned is not None:
                            ahead = _flyable([*decision.waypoints_ned, *mission.ahead()])
                            guided.replace_ahead(ahead)
                            avoiding = True
                            self._record_plan(t, decision)
                        elif avoiding:
                            guided.replace_ahead(mission.ahead())
                            avoiding = False
                        if avoiding:
                            self.avoid_time_s += surv_period
                step()  # the autopilot flies the segment; Python books its end
                if pm.leg_number != leg_number and self.t_reached is None:  # switch or replan
                    leg_number = pm.leg_number
                    mission.sync(pm.remaining_waypoints)
                    if mission.complete:
                        passed = pm.passed
                        last = mission.waypoints[-1]
                        hits = [p.time_s for p in passed if p.waypoint_ned == last]
                        self.t_reached = hits[-1] if hits else ownship.state.time_s
        finally:
            self.sim_time_s = k * dt_g  # the tick reached (kept when a step fails)

    def _record_plan(self, t: float, decision: Decision) -> None:
        latency = decision.latency_s if decision.latency_s is not None else math.nan
        if decision.latency_s is not None:
            self.latencies.append(decision.latency_s)
        waypoints = decision.waypoints_ned or ()
        self.plans.append(
            PlanRecord(t, decision.threat_ids, waypoints, latency, decision.collision_free)
        )


def _result(
    encounter: Encounter,
    equipage: str,
    seed: int,
    status: Status,
    error: str,
    run: _Run,
    rec_times: np.ndarray,
    wall_s: float,
    cfg: LoopConfig,
) -> EncounterResult:
    recorded = np.array(run.own_rec, dtype=np.float64).reshape(-1, 6)
    n = len(recorded)
    finite = np.isfinite(recorded[:, :3]).all(axis=1)
    if not finite.all():
        n = int(np.argmin(finite))
    t = rec_times[:n]
    own = np.ascontiguousarray(recorded[:n, :3])
    intr_pos = [spec.states_at(t)[0] if n else np.zeros((0, 3)) for spec in encounter.intruders]
    attitude = recorded[:n, 3:]
    trajectory = _trajectory(
        t, ["ownship", *(str(s.id) for s in encounter.intruders)], [own, *intr_pos], attitude
    )
    nmac = (encounter.nmac.horizontal_m, encounter.nmac.vertical_m)
    wc = (encounter.well_clear.horizontal_m, encounter.well_clear.vertical_m)
    intruders: tuple[IntruderMetrics, ...] = ()
    extra: dict[str, float] = {}
    if n >= 1:
        intruders = tuple(
            intruder_metrics(str(s.id), t, own, p, nmac, wc)
            for s, p in zip(encounter.intruders, intr_pos, strict=True)
        )
        pm = path_metrics(
            t,
            own,
            encounter.ownship.position_ned,
            encounter.ownship.waypoints_ned,
            encounter.ownship.airspeed_mps,
            run.t_reached,
        )
        extra = {
            "path_length_m": pm.path_length_m,
            "nominal_path_length_m": pm.nominal_path_length_m,
            "max_deviation_m": pm.max_deviation_m,
            "time_lost_s": pm.time_lost_s,
            "mission_complete_s": pm.t_end_s if pm.reached else math.nan,
        }
    p50, p99, mx = latency_ms(run.latencies)
    return EncounterResult(
        encounter=encounter,
        equipage=equipage,
        seed=int(seed),
        status=status,
        error=error,
        intruders=intruders,
        trajectory=trajectory,
        planner_cycles=len(run.latencies),
        latency_p50_ms=p50,
        latency_p99_ms=p99,
        latency_max_ms=mx,
        avoid_time_s=run.avoid_time_s,
        wall_time_s=wall_s,
        sim_time_s=run.sim_time_s,
        plans=tuple(run.plans),
        config=cfg.to_dict(),
        **extra,
    )


def _trajectory(
    t: np.ndarray, names: list[str], positions: list[np.ndarray], attitude: np.ndarray
) -> pd.DataFrame:
    """The long trajectory table (one row per object and record, the ownship first, attitude
    on its rows only), built in one go: one frame a run, not one a track and their concat."""
    import pandas as pd

    n, k = len(t), len(names)
    pos = np.concatenate(positions) if n else np.zeros((0, 3))
    angles = np.full((n * k, 3), np.nan)
    angles[:n] = attitude
    return pd.DataFrame(
        {
            "t_s": np.tile(t, k),
            "object": np.repeat(np.array(names, dtype=object), n),
            "north_m": pos[:, 0],
            "east_m": pos[:, 1],
            "down_m": pos[:, 2],
            "roll_rad": angles[:, 0],
            "pitch_rad": angles[:, 1],
            "heading_rad": angles[:, 2],
        }
    )
