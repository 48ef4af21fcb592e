"""Configuration of the closed loop: rates, surveillance, the planner's parameters, budgets."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner import PlannerConfig


@dataclass(frozen=True)
class SurveillanceConfig:
    """How intruder truth becomes tracks.

    rate_hz: surveillance (and threat detection / planning) updates per second.
    position_sigma_m, velocity_sigma_mps: per-axis Gaussian noise (0 = exact).
    latency_s: age of each measurement when it is reported (the planner predicts each track
        to the update time from its time stamp and velocity).
    dropout_probability: chance that a track is missing at an update.
    range_m: detection range, metres; None = the planner graph's outer ring m * r
    (the paper's sensor range).
    """

    rate_hz: float = 1.0
    position_sigma_m: float = 0.0
    velocity_sigma_mps: float = 0.0
    latency_s: float = 0.0
    dropout_probability: float = 0.0
    range_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("rate_hz",):
            _require(name, getattr(self, name) > 0, "must be positive")
        for name in ("position_sigma_m", "velocity_sigma_mps", "latency_s"):
            _require(name, getattr(self, name) >= 0, "must be >= 0")
        _require("dropout_probability", 0 <= self.dropout_probability < 1, "must be in [0, 1)")
        if self.range_m is not None:
            _require("range_m", self.range_m > 0, "must be positive")

    @property
    def is_truth(self) -> bool:
        return (
            self.position_sigma_m == 0
            and self.velocity_sigma_mps == 0
            and self.latency_s == 0
            and self.dropout_probability == 0
        )


def _require(name: str, ok: bool, problem: str) -> None:
    if not ok:
        raise ValueError(f"{name}: {problem}")


# The loop's planner parameters, pinned here (every one, so that planner.PlannerConfig's own
# defaults may move without changing what the loop flies). Reasons: LoopConfig's docstring.
LOOP_PLANNER_PARAMETERS: dict[str, object] = {
    "r": 500.0,
    "m": 3,
    "k": 3,
    "psi_d": math.pi / 4,
    "h_d": 50.0,
    "d_s": 250.0,
    "h_s": 100.0,
    "k1": 2.0e4,
    "k2": 1.0,
    "k3": 300.0,
    "c_L": 1.0,
    "c_R": 0.5,
    "c_z": 20.0,
    "threat_buffer_horizontal_m": 100.0,
    "threat_buffer_vertical_m": 15.0,
    "collision_check": "swept",
    "intruder_velocity": "absolute",
}


def default_planner_config() -> PlannerConfig:
    """The planner parameters the loop flies with (LOOP_PLANNER_PARAMETERS)."""
    from planner import PlannerConfig

    return PlannerConfig(**LOOP_PLANNER_PARAMETERS)  # type: ignore[arg-type]


@dataclass(frozen=True)
class LoopConfig:
    """The closed loop's settings.

    planner: the local-level planner's parameters.
    surveillance: see SurveillanceConfig.
    guidance_rate_hz: path manager -> autopilot command rate (JSBSim runs at 1/dt_s).
    record_rate_hz: rate of the recorded states the metrics use.
    The threat buffers of CPA detection are the planner's (PlannerConfig.threat_buffer_*).
    fallback_volumes_m: (d_s, h_s) planning volumes to retry with, shrinking, when no path
    clears the planner's own (see harness.planners.LocalLevelAvoidance).
    threat_hold_s: avoidance goes on this long after the last update that found a threat.
    wall_time_budget_s: a run taking longer ends with status "timeout".

    Why these defaults (tuned on JSBSim flights of the whole library, calm, in moderate
    turbulence and with noisy surveillance, and on 300 sampled encounters):

    * graph r = 500 m, m = 3, k = 3, psi_d = 45 deg, h_d = 50 m: the paper's. 30 deg heading
      steps could not turn away in time (the paper's scenario never reached its waypoint);
      r = 400 m or h_d = 60 m lost encounters in turbulence or with noisy tracks.
    * planning volume d_s = 250 m, h_s = 100 m (the NMAC volume is 152.4 m, +-30.5 m): the
      flown path lags the planned one (fillets, autopilot, turbulence), so the plan keeps
      ~100 m of margin. With the NMAC-sized 152.4 m / 61 m, 9 of 15 library encounters still
      ended in an NMAC (misses of 140-150 m); 200 m / 80 m failed in turbulence.
    * fallback volumes (200, 80) then (152.4, 61): when no path clears 250 m, the least-cost
      path among colliding ones ignores how close it goes; a smaller volume keeps what
      clearance is left (resolved 3 of 5 sampled encounters the padded volume alone lost).
    * collision_check "swept": at the paper's 3 samples per 22.7 s edge a head-on intruder
      moves ~480 m between samples and the check steps over it.
    * k1 = 2e4 m^2 (threat), k2 = 1.0 (deviation): a stronger pull back to the mission once
      clear, and a weaker push from intruders already outside the volume; the paper's
      scenario went from 1863 m to ~1775 m flown (1794 m with the threat test below),
      sampled encounters from ~105 m to ~45 m extra path, with no NMAC lost.
    * k3 = 300, c_L = 1.0, c_R = 0.5: right turns preferred (right-of-way); halving c_R or
      doubling k3 changed nothing or lost an encounter.
    * c_z = 20: climbs and descents cost about as much as a 45 deg turn, so the plane is
      chosen by geometry; c_z = 150 gave more extra path and lost an encounter in noise.
    * threat buffers 100 m / 15 m (detection at 350 m / 65 m predicted miss): near misses
      that the flown path would turn into NMACs are avoided too; the non-threat at 1500 m
      is never flagged.
    * threat test (harness.planners.LocalLevelAvoidance): the CPA test, or the straight-line
      motion entering the threat cylinder within the look-ahead, or (while avoiding) a
      conflict on the way straight back to the mission waypoint. With the CPA test alone a
      slow overtaker descending with the ownship (sampled encounter 3/93) flickered in and
      out of "threat" and the ownship rejoined into it, and noisy tracks (15 m, 1.5 m/s,
      0.5 s, 10 % dropout) of the library's overtakes did the same; now neither does.
    * threat_hold_s = 3 s: avoidance lasts 3 s past the last threat; since the rejoin test
      it changes little (1785-1794 m on the paper's scenario, 95 m instead of 102 m mean
      extra path with noisy tracks), and it stays as a guard against flicker.
    """

    planner: PlannerConfig = field(default_factory=default_planner_config)
    surveillance: SurveillanceConfig = field(default_factory=SurveillanceConfig)
    guidance_rate_hz: float = 20.0
    record_rate_hz: float = 10.0
    dt_s: float = 1.0 / 120.0
    fallback_volumes_m: tuple[tuple[float, float], ...] = ((200.0, 80.0), (152.4, 61.0))
    threat_hold_s: float = 3.0
    wall_time_budget_s: float = 300.0
    model: str = "aerosonde"

    def __post_init__(self) -> None:
        _require("threat_hold_s", self.threat_hold_s >= 0, "must be >= 0")
        for name in ("guidance_rate_hz", "record_rate_hz", "dt_s", "wall_time_budget_s"):
            value = getattr(self, name)
            _require(name, math.isfinite(value) and value > 0, "must be positive")
        for name, fast, slow in (
            ("guidance_rate_hz", 1.0 / self.dt_s, self.guidance_rate_hz),
            ("record_rate_hz", self.guidance_rate_hz, self.record_rate_hz),
            ("surveillance.rate_hz", self.guidance_rate_hz, self.surveillance.rate_hz),
        ):
            n = round(fast / slow)
            _require(name, n >= 1 and abs(n - fast / slow) < 1e-6, f"must divide {fast:g} Hz")

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["surveillance"] = dataclasses.asdict(self.surveillance)
        planner = self.planner
        if dataclasses.is_dataclass(planner) and not isinstance(planner, type):
            out["planner"] = dataclasses.asdict(planner)
        elif hasattr(planner, "to_dict"):
            out["planner"] = planner.to_dict()
        return out
