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
    latency_s: age of each measurement when it is reported (not compensated).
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


def default_planner_config() -> PlannerConfig:
    """The planner parameters the loop flies with (see LoopConfig for the reasons)."""
    from planner import PlannerConfig

    return PlannerConfig(d_s=250.0, h_s=100.0)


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
    wall_time_budget_s: a run taking longer ends with status "timeout".
    """

    planner: PlannerConfig = field(default_factory=default_planner_config)
    surveillance: SurveillanceConfig = field(default_factory=SurveillanceConfig)
    guidance_rate_hz: float = 20.0
    record_rate_hz: float = 10.0
    dt_s: float = 1.0 / 120.0
    fallback_volumes_m: tuple[tuple[float, float], ...] = ((200.0, 80.0), (152.4, 61.0))
    wall_time_budget_s: float = 300.0
    model: str = "aerosonde"

    def __post_init__(self) -> None:
        for name in ("guidance_rate_hz", "record_rate_hz", "dt_s", "wall_time_budget_s"):
            value = getattr(self, name)
            _require(name, math.isfinite(value) and value > 0, "must be positive")

    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["surveillance"] = dataclasses.asdict(self.surveillance)
        planner = self.planner
        if dataclasses.is_dataclass(planner) and not isinstance(planner, type):
            out["planner"] = dataclasses.asdict(planner)
        elif hasattr(planner, "to_dict"):
            out["planner"] = planner.to_dict()
        return out
