"""Configuration of the closed loop: rates, surveillance, the planner's parameters, budgets."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

from harness.flight.errors import FlightConfigError

if TYPE_CHECKING:
    from aircraft.data import AircraftData, Limits
    from encounters.types import JsonObject
    from harness.equipages import EquipageSpec
    from planner import PlannerConfig
    from planner.resolution import ResolutionConfig

WELL_CLEAR_HORIZONTAL_M = 609.6  # 2000 ft
WELL_CLEAR_VERTICAL_M = 76.2  # 250 ft


@dataclass(frozen=True)
class SurveillanceConfig:
    """How intruder truth becomes tracks.

    rate_hz: surveillance (and threat detection / planning) updates per second.
    position_sigma_m, velocity_sigma_mps: per-axis Gaussian noise (0 = exact).
    latency_s: age of each measurement when it is reported (the planner predicts each track
        to the update time from its time stamp and velocity).
    dropout_probability: chance that a track is missing at an update.
    range_m: detection range, metres; None = the planner's sensor range
        (PlannerConfig.sensor_range_m, the graph's outer ring m * r).
    """

    rate_hz: float = 1.0
    position_sigma_m: float = 0.0
    velocity_sigma_mps: float = 0.0
    latency_s: float = 0.0
    dropout_probability: float = 0.0
    range_m: float | None = None

    def __post_init__(self) -> None:
        _require("rate_hz", self.rate_hz > 0, "must be positive")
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
        raise FlightConfigError(name, problem)


# The loop's planner parameters, pinned here (every one, so that planner.PlannerConfig's own
# defaults may move without changing what the loop flies). The flights behind them:
# docs/tuning.md.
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
    "min_height_m": 60.0,  # the resolvers' floor (ResolutionConfig.min_height_m)
    "collision_check": "swept",
    "intruder_velocity": "absolute",
}


def default_planner_config() -> PlannerConfig:
    """The planner parameters the loop flies with (LOOP_PLANNER_PARAMETERS)."""
    from planner import PlannerConfig

    return PlannerConfig(**LOOP_PLANNER_PARAMETERS)  # type: ignore[arg-type]


# local-level-wc: the same planner sized to keep well clear (609.6 m, 76.2 m): a planning
# volume of the well-clear volume plus a margin, a graph that reaches past it. The flights
# behind it: docs/tuning.md.
WC_PLANNER_PARAMETERS: dict[str, object] = {
    **LOOP_PLANNER_PARAMETERS,
    "r": 800.0,
    "m": 4,
    "d_s": WELL_CLEAR_HORIZONTAL_M + 100.0,
    "h_s": 2 * (WELL_CLEAR_VERTICAL_M + 20.0),
    "threat_buffer_horizontal_m": 50.0,
}
WC_FALLBACK_VOLUMES_M: tuple[tuple[float, float], ...] = (
    (WELL_CLEAR_HORIZONTAL_M + 20.0, 2 * (WELL_CLEAR_VERTICAL_M + 5.0)),
    (250.0, 100.0),
    (200.0, 80.0),
    (152.4, 61.0),
)


def wc_planner_config() -> PlannerConfig:
    """The planner parameters of local-level-wc (WC_PLANNER_PARAMETERS)."""
    from planner import PlannerConfig

    return PlannerConfig(**WC_PLANNER_PARAMETERS)  # type: ignore[arg-type]


def default_resolution_config() -> ResolutionConfig:
    """The settings of bands (planner.resolution.ResolutionConfig's defaults)."""
    from planner.resolution import ResolutionConfig

    return ResolutionConfig()


def default_mvp_config() -> ResolutionConfig:
    """The settings of mvp: a margin of 150 m beyond well clear horizontally (MVP turns
    later and less than bands; with bands' 50 m it loses well clear in the library's
    overtaking encounter by 3 m: docs/tuning.md)."""
    from planner.resolution import WELL_CLEAR_HORIZONTAL_M as WC_H
    from planner.resolution import ResolutionConfig

    return ResolutionConfig(protected_horizontal_m=WC_H + 150.0)


def resolver_limits(config: ResolutionConfig, limits: Limits) -> ResolutionConfig:
    """A resolver's settings with the flown aircraft's limits: its climb rate the smaller of
    the autopilot's climb and descent limits (the resolvers' one vertical rate is both), its
    bank limit the autopilot's."""
    rate = min(limits.climb_rate_mps, limits.descent_rate_mps)
    return dataclasses.replace(config, climb_rate_mps=rate, bank_limit_rad=limits.bank_rad)


def record_resolution(config: ResolutionConfig) -> dict[str, object]:
    return config.to_dict()


@dataclass(frozen=True)
class LocalLevelSettings:
    """The settings of a local-level equipage: the planner's parameters (planner.PlannerConfig)
    and the (d_s, h_s) planning volumes, m, to plan again with, in turn, when the path does not
    clear the planner's own (planner.Avoidance)."""

    planner: PlannerConfig
    fallback_volumes_m: tuple[tuple[float, float], ...] = ()


def local_level_defaults() -> LocalLevelSettings:
    """local-level: LOOP_PLANNER_PARAMETERS, two smaller fallback volumes."""
    return LocalLevelSettings(default_planner_config(), ((200.0, 80.0), (152.4, 61.0)))


def local_level_wc_defaults() -> LocalLevelSettings:
    """local-level-wc: WC_PLANNER_PARAMETERS and WC_FALLBACK_VOLUMES_M."""
    return LocalLevelSettings(wc_planner_config(), WC_FALLBACK_VOLUMES_M)


@dataclass(frozen=True)
class MvpSettings:
    """The settings of mvp: the resolver's (ResolutionConfig), and mode: "both",
    "horizontal" or "vertical", the dimensions MVP resolves in."""

    resolution: ResolutionConfig
    mode: str = "both"

    def __post_init__(self) -> None:
        from planner.mvp import MVP_MODES

        _require("mode", self.mode in MVP_MODES, f"must be one of {MVP_MODES}")


def mvp_defaults() -> MvpSettings:
    return MvpSettings(default_mvp_config())


def fit_mvp(settings: MvpSettings, limits: Limits) -> MvpSettings:
    return dataclasses.replace(settings, resolution=resolver_limits(settings.resolution, limits))


def record_mvp(settings: MvpSettings) -> dict[str, object]:
    return {"resolution": settings.resolution.to_dict(), "mode": settings.mode}


def _built_in_settings() -> tuple[tuple[str, object], ...]:
    """The built-ins' default settings, held by every LoopConfig (what the manifest's
    built-in keys record)."""
    return (
        ("local-level", local_level_defaults()),
        ("local-level-wc", local_level_wc_defaults()),
        ("mvp", mvp_defaults()),
        ("bands", default_resolution_config()),
    )


@dataclass(frozen=True)
class LoopConfig:
    """The closed loop's settings.

    surveillance: how intruder truth becomes tracks (SurveillanceConfig).
    guidance_rate_hz: the loop's tick: how often Python looks whether the autopilot's
        guidance ended its segment (the autopilot flies the segments itself, at the
        flight rate: docs/guidance.md); divides 1 / dt_s.
    record_rate_hz: rate of the recorded states the metrics use; divides guidance_rate_hz.
    dt_s: JSBSim's time step, s; None: the flown aircraft's (its aircraft.toml's [flight]
        rate_hz, with its integrators: docs/error-budget.md), the default aircraft's while
        `aircraft` is None.
    threat_hold_s: avoidance goes on this long, s, after the last update that found a
        threat (planner.Avoidance, for the local-level equipages).
    wall_time_budget_s: a run taking longer (wall clock, s) ends with status "timeout".
    aircraft: the aircraft flown (aircraft.data.AircraftData); None: each encounter's own
        (its `aircraft`, the Aerosonde when it names none). An equipage with a `fit`
        (mvp, bands: `resolver_limits`) flies within its limits.
    equipage_settings: (equipage name, settings) pairs; an equipage not named takes its
        defaults (harness.equipages.EquipageSpec). The built-ins' are always held:
        local-level and local-level-wc a LocalLevelSettings (LOOP_PLANNER_PARAMETERS,
        WC_PLANNER_PARAMETERS; docs/tuning.md has the flights), mvp an MvpSettings, bands a
        planner.resolution.ResolutionConfig.
    equipages: equipages the config itself defines (an [equipage.NAME] table with a
        command: the external-process bridge).

    `planner` (local-level's planner parameters) also sets the loop's default sensor range
    (m * r) and the mission's look-ahead.
    """

    surveillance: SurveillanceConfig = field(default_factory=SurveillanceConfig)
    guidance_rate_hz: float = 10.0
    record_rate_hz: float = 10.0
    dt_s: float | None = None
    threat_hold_s: float = 3.0
    wall_time_budget_s: float = 300.0
    aircraft: AircraftData | None = None
    equipage_settings: tuple[tuple[str, object], ...] = field(default_factory=_built_in_settings)
    equipages: tuple[EquipageSpec, ...] = ()

    def __post_init__(self) -> None:
        _require("threat_hold_s", self.threat_hold_s >= 0, "must be >= 0")
        for name in ("guidance_rate_hz", "record_rate_hz", "dt_s", "wall_time_budget_s"):
            value = getattr(self, name)
            if value is None and name == "dt_s":
                continue
            _require(name, math.isfinite(value) and value > 0, "must be positive")
        for name, fast, slow in (
            ("guidance_rate_hz", 1.0 / self.flight_dt_s, self.guidance_rate_hz),
            ("record_rate_hz", self.guidance_rate_hz, self.record_rate_hz),
            ("surveillance.rate_hz", self.guidance_rate_hz, self.surveillance.rate_hz),
        ):
            n = round(fast / slow)
            _require(name, n >= 1 and abs(n - fast / slow) < 1e-6, f"must divide {fast:g} Hz")
        names = [n for n, _ in self.equipage_settings]
        _require("equipage_settings", len(set(names)) == len(names), "names an equipage twice")

    @property
    def flight_dt_s(self) -> float:
        """The JSBSim step flown: dt_s, else the aircraft's (the default aircraft's while
        `aircraft` is None)."""
        if self.dt_s is not None:
            return self.dt_s
        if self.aircraft is not None:
            return self.aircraft.flight.dt_s
        from aircraft.data import load_aircraft

        return load_aircraft().flight.dt_s

    def spec(self, name: str) -> EquipageSpec:
        """The equipage called `name` (harness.equipages.equipage_spec, with this config's)."""
        from harness.equipages import equipage_spec

        return equipage_spec(name, self.equipages)

    def stored_settings(self, name: str) -> object:
        """The settings this config holds for `name` (None: it holds none, the defaults)."""
        for held, value in self.equipage_settings:
            if held == name:
                return value
        return None

    def settings(self, name: str) -> object:
        """The settings `name` flies with: held here or its defaults, within the flown
        aircraft's limits when it has a `fit`."""
        value = self.stored_settings(name)
        spec = self.spec(name) if value is None or self.aircraft is not None else None
        if value is None and spec is not None:
            value = spec.default_settings()
        fit = spec.function("fit") if spec is not None and self.aircraft is not None else None
        if fit is not None and self.aircraft is not None:
            value = fit(value, self.aircraft.limits)
        return value

    def with_settings(self, name: str, value: object) -> LoopConfig:
        """This config with `name`'s settings `value`."""
        held = [(n, v) for n, v in self.equipage_settings if n != name]
        return dataclasses.replace(self, equipage_settings=(*held, (name, value)))

    # The built-ins' settings as their own names (the keys manifests have always held).
    @property
    def planner(self) -> PlannerConfig:
        """local-level's planner parameters."""
        return cast("LocalLevelSettings", self.settings("local-level")).planner

    @property
    def fallback_volumes_m(self) -> tuple[tuple[float, float], ...]:
        return cast("LocalLevelSettings", self.settings("local-level")).fallback_volumes_m

    @property
    def planner_wc(self) -> PlannerConfig:
        return cast("LocalLevelSettings", self.settings("local-level-wc")).planner

    @property
    def fallback_volumes_wc_m(self) -> tuple[tuple[float, float], ...]:
        return cast("LocalLevelSettings", self.settings("local-level-wc")).fallback_volumes_m

    @property
    def mvp(self) -> ResolutionConfig:
        return cast("MvpSettings", self.settings("mvp")).resolution

    @property
    def mvp_mode(self) -> str:
        return cast("MvpSettings", self.settings("mvp")).mode

    @property
    def bands(self) -> ResolutionConfig:
        return cast("ResolutionConfig", self.settings("bands"))

    def flying(self, aircraft: AircraftData) -> LoopConfig:
        """This config flying `aircraft`."""
        return dataclasses.replace(self, aircraft=aircraft)

    def to_dict(self) -> JsonObject:
        """The settings as a manifest records them: with aircraft None, those of the default
        aircraft (what an encounter that names none flies). The built-ins' under the keys
        manifests have always had; any other equipage's this config holds under
        "equipage_settings"."""
        if self.aircraft is None:
            from aircraft.data import load_aircraft

            return self.flying(load_aircraft()).to_dict()
        out: JsonObject = {
            "planner": self.planner.to_dict(),
            "surveillance": dataclasses.asdict(self.surveillance),
            "guidance_rate_hz": self.guidance_rate_hz,
            "record_rate_hz": self.record_rate_hz,
            "dt_s": self.flight_dt_s,
            "fallback_volumes_m": self.fallback_volumes_m,
            "threat_hold_s": self.threat_hold_s,
            "wall_time_budget_s": self.wall_time_budget_s,
            "aircraft": self.aircraft.record(),
            "planner_wc": self.planner_wc.to_dict(),
            "fallback_volumes_wc_m": self.fallback_volumes_wc_m,
            "mvp": self.mvp.to_dict(),
            "bands": self.bands.to_dict(),
            "mvp_mode": self.mvp_mode,
        }
        from harness.equipages import OWN_KEYS, record_settings

        others = {
            name: record_settings(self.spec(name), self.settings(name))
            for name, _ in self.equipage_settings
            if name not in OWN_KEYS
        }
        if others:
            out["equipage_settings"] = others
        return out
