"""The random encounter model's parameters: a frozen config, its TOML form and its checks.

Every `(lo, hi)` pair is a uniform distribution on [lo, hi). See encounters/random_model.py for
what is drawn in which order, and encounters/models/default.toml for the defaults as a file.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields
from typing import Any

from encounters.errors import InputError
from encounters.tomlfile import read_toml
from encounters.types import INTRUDER_CLASSES, TURBULENCE_LEVELS
from encounters.validation import (
    MAX_ACCELERATION_MPS2,
    MAX_DURATION_S,
    MAX_INTRUDER_SPEED_MPS,
    MAX_TURN_RATE_RAD_S,
    MAX_VERTICAL_RATE_MPS,
    default_aircraft,
)

Range = tuple[float, float]


@dataclass(frozen=True)
class IntruderClassConfig:
    """An intruder class: its probability, speed range and |vertical rate| range (m/s) when
    not level."""

    name: str
    probability: float
    speed_mps: Range
    vertical_rate_mps: Range


DEFAULT_CLASSES = (
    IntruderClassConfig("small-uas", 0.7, INTRUDER_CLASSES["small-uas"], (0.5, 2.5)),
    IntruderClassConfig("general-aviation", 0.3, INTRUDER_CLASSES["general-aviation"], (0.5, 3.0)),
)


@dataclass(frozen=True)
class RandomModelConfig:
    """Parameters of RandomEncounterModel (defaults: calm air, P(NMAC) unequipped ~ 0.3)."""

    name: str = "default"
    # CPA geometry, per intruder.
    t_cpa_s: Range = (30.0, 60.0)
    hmd_m: Range = (0.0, 400.0)
    vmd_m: Range = (-45.0, 45.0)  # intruder above the ownship > 0
    approach_angle_deg: Range = (-180.0, 180.0)
    # Intruders: how many (P(1), P(2), ...), their class, vertical rate, maneuver.
    n_intruders_p: tuple[float, ...] = (0.8, 0.15, 0.05)
    classes: tuple[IntruderClassConfig, ...] = DEFAULT_CLASSES
    p_level: float = 0.5  # else climbing or descending (50/50) at the class's rate range
    p_maneuver: float = 0.3
    maneuver_kind_p: tuple[float, float, float] = (0.5, 0.3, 0.2)  # turn, vertical, speed
    maneuver_start_from_cpa_s: Range = (-20.0, 5.0)
    turn_rate_deg_s: Range = (1.5, 6.0)  # left or right 50/50
    turn_angle_deg: Range = (30.0, 120.0)
    vertical_speed_mps: Range = (1.0, 3.0)
    altitude_change_m: Range = (20.0, 80.0)  # up or down 50/50
    acceleration_mps2: Range = (0.5, 2.0)  # to a new speed drawn from the class's range
    # Ownship and mission.
    ownship_airspeed_mps: float = 22.0
    ownship_altitude_m: Range = (200.0, 400.0)
    p_dogleg: float = 0.5
    dogleg_turn_deg: Range = (20.0, 90.0)  # left or right 50/50
    dogleg_clear_of_cpa_s: float = 15.0
    duration_after_cpa_s: float = 40.0  # after the last intruder's t_cpa
    mission_ends_before_s: float = 10.0  # the nominal mission ends this long before the end
    # Environment.
    wind_speed_mps: Range = (0.0, 0.0)  # direction uniform
    turbulence_p: tuple[tuple[str, float], ...] = (("none", 1.0),)
    # Validity: redraw an intruder that starts closer or flies lower than this.
    min_start_range_m: float = 300.0
    min_intruder_altitude_m: float = 15.0
    # Importance sampling: this fraction of intruders draws (hmd, vmd) from the core box
    # [0, core_hmd] x [-core_vmd, core_vmd]; weights undo it. 0: no importance sampling.
    importance_core_fraction: float = 0.0
    importance_core_hmd_m: float = 152.4
    importance_core_vmd_m: float = 30.48

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready (lists for tuples)."""
        out: dict[str, Any] = _lists(asdict(self))
        out["turbulence_p"] = dict(self.turbulence_p)
        return out


def _lists(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_lists(v) for v in value]
    return value


def check_config(cfg: RandomModelConfig, source: str = "<config>") -> None:
    """Raise InputError naming the field for an impossible configuration."""

    def fail(field: str, problem: str) -> InputError:
        return InputError(source, field, problem)

    def rng(
        field: str,
        pair: Range,
        lo_min: float | None = None,
        positive: bool = False,
        hi_max: float | None = None,
    ) -> None:
        if len(pair) != 2 or not all(_finite(x) for x in pair):
            raise fail(field, f"expected [lo, hi] finite numbers, got {list(pair)}")
        if pair[0] > pair[1]:
            raise fail(field, f"lo > hi in {list(pair)}")
        if lo_min is not None and pair[0] < lo_min:
            raise fail(field, f"lo must be >= {lo_min}, got {pair[0]}")
        if positive and pair[0] <= 0:
            raise fail(field, f"must be > 0, got {list(pair)}")
        if hi_max is not None and pair[1] > hi_max:
            raise fail(field, f"hi must be <= {hi_max:.6g}, got {pair[1]}")

    def probs(field: str, ps: tuple[float, ...]) -> None:
        if not ps or not all(_finite(p) and p >= 0 for p in ps):
            raise fail(field, f"expected probabilities >= 0, got {list(ps)}")
        if abs(sum(ps) - 1.0) > 1e-9:
            raise fail(field, f"probabilities sum to {sum(ps)}, not 1")

    def prob(field: str, p: float) -> None:
        if not _finite(p) or not 0.0 <= p <= 1.0:
            raise fail(field, f"must be a probability in [0, 1], got {p}")

    if not isinstance(cfg.name, str) or not cfg.name:
        raise fail("name", "must be a non-empty string")
    rng("t_cpa_s", cfg.t_cpa_s, positive=True)
    rng("hmd_m", cfg.hmd_m, lo_min=0.0)
    rng("vmd_m", cfg.vmd_m)
    rng("approach_angle_deg", cfg.approach_angle_deg, lo_min=-180.0)
    if cfg.approach_angle_deg[1] > 180.0:
        raise fail("approach_angle_deg", "hi must be <= 180")
    probs("n_intruders_p", cfg.n_intruders_p)
    probs("maneuver_kind_p", cfg.maneuver_kind_p)
    if len(cfg.maneuver_kind_p) != 3:
        raise fail("maneuver_kind_p", "expected 3 probabilities: turn, vertical, speed")
    if not cfg.classes:
        raise fail("classes", "give at least one intruder class")
    probs("classes.probability", tuple(c.probability for c in cfg.classes))
    for i, c in enumerate(cfg.classes):
        if c.name not in INTRUDER_CLASSES:
            raise fail(f"classes[{i}].name", f"unknown class {c.name!r}")
        rng(f"classes[{i}].speed_mps", c.speed_mps, positive=True, hi_max=MAX_INTRUDER_SPEED_MPS)
        rng(
            f"classes[{i}].vertical_rate_mps",
            c.vertical_rate_mps,
            lo_min=0.0,
            hi_max=MAX_VERTICAL_RATE_MPS,
        )
    for field in ("p_level", "p_maneuver", "p_dogleg", "importance_core_fraction"):
        prob(field, getattr(cfg, field))
    rng("maneuver_start_from_cpa_s", cfg.maneuver_start_from_cpa_s)
    limits = {
        "turn_rate_deg_s": math.degrees(MAX_TURN_RATE_RAD_S),
        "turn_angle_deg": None,
        "vertical_speed_mps": MAX_VERTICAL_RATE_MPS,
        "altitude_change_m": None,
        "acceleration_mps2": MAX_ACCELERATION_MPS2,
    }
    for field, hi_max in limits.items():
        rng(field, getattr(cfg, field), positive=True, hi_max=hi_max)
    envelope = default_aircraft().envelope
    rng("ownship_altitude_m", cfg.ownship_altitude_m, lo_min=envelope.min_altitude_m)
    rng("dogleg_turn_deg", cfg.dogleg_turn_deg, positive=True)
    rng("wind_speed_mps", cfg.wind_speed_mps, lo_min=0.0)
    for field in (
        "ownship_airspeed_mps",
        "duration_after_cpa_s",
        "importance_core_hmd_m",
        "importance_core_vmd_m",
    ):
        v = getattr(cfg, field)
        if not _finite(v) or v <= 0:
            raise fail(field, f"must be a finite number > 0, got {v}")
    for field in (
        "dogleg_clear_of_cpa_s",
        "mission_ends_before_s",
        "min_start_range_m",
        "min_intruder_altitude_m",
    ):
        v = getattr(cfg, field)
        if not _finite(v) or v < 0:
            raise fail(field, f"must be a finite number >= 0, got {v}")
    lo, hi = envelope.airspeed_mps
    if not lo <= cfg.ownship_airspeed_mps <= hi:
        raise fail("ownship_airspeed_mps", f"must lie in [{lo}, {hi}] m/s (the ownship's range)")
    if cfg.t_cpa_s[1] + cfg.duration_after_cpa_s > MAX_DURATION_S:
        raise fail(
            "duration_after_cpa_s",
            f"t_cpa_s hi + duration_after_cpa_s exceeds the {MAX_DURATION_S} s duration limit",
        )
    if cfg.duration_after_cpa_s - cfg.mission_ends_before_s < 10.0:
        raise fail("mission_ends_before_s", "the mission must end >= 10 s after the last CPA")
    if cfg.wind_speed_mps[1] >= 0.5 * cfg.ownship_airspeed_mps:
        raise fail("wind_speed_mps", "wind must stay below half the ownship's airspeed")
    probs("turbulence_p", tuple(p for _, p in cfg.turbulence_p))
    for level, _ in cfg.turbulence_p:
        if level != "none" and level not in TURBULENCE_LEVELS:
            raise fail(f"turbulence_p.{level}", "unknown turbulence level")
    if cfg.importance_core_fraction > 0:
        if cfg.importance_core_hmd_m > cfg.hmd_m[1] or cfg.hmd_m[0] > 0:
            raise fail("importance_core_hmd_m", "the core must lie inside hmd_m")
        cv = cfg.importance_core_vmd_m
        if not cfg.vmd_m[0] <= -cv <= cv <= cfg.vmd_m[1]:
            raise fail("importance_core_vmd_m", "the core must lie inside vmd_m")


def _finite(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def config_from_dict(data: dict[str, Any], source: str = "<config>") -> RandomModelConfig:
    """Build and check a config from parsed TOML; missing keys take the defaults."""
    known = {f.name for f in fields(RandomModelConfig)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in known:
            raise InputError(source, key, f"unknown key (allowed: {', '.join(sorted(known))})")
        default = getattr(RandomModelConfig, key)
        if key == "classes":
            kwargs[key] = _classes(value, source)
        elif key == "turbulence_p":
            if not isinstance(value, dict):
                raise InputError(source, key, "expected a table level = probability")
            kwargs[key] = tuple((str(k), _num(source, f"{key}.{k}", v)) for k, v in value.items())
        elif isinstance(default, tuple):
            if not isinstance(value, list):
                raise InputError(source, key, f"expected an array, got {type(value).__name__}")
            kwargs[key] = tuple(_num(source, f"{key}[{i}]", v) for i, v in enumerate(value))
        elif isinstance(default, str):
            if not isinstance(value, str):
                raise InputError(source, key, f"expected a string, got {type(value).__name__}")
            kwargs[key] = value
        else:
            kwargs[key] = _num(source, key, value)
    cfg = RandomModelConfig(**kwargs)
    check_config(cfg, source)
    return cfg


def _classes(value: object, source: str) -> tuple[IntruderClassConfig, ...]:
    if not isinstance(value, list):
        raise InputError(source, "classes", "expected an array of tables [[classes]]")
    allowed = {"name", "probability", "speed_mps", "vertical_rate_mps"}
    out = []
    for i, t in enumerate(value):
        path = f"classes[{i}]"
        if not isinstance(t, dict):
            raise InputError(source, path, "expected a table")
        for key in t:
            if key not in allowed:
                raise InputError(source, f"{path}.{key}", "unknown key")
        for key in allowed:
            if key not in t:
                raise InputError(source, f"{path}.{key}", "missing key")
        if not isinstance(t["name"], str):
            raise InputError(source, f"{path}.name", "expected a string")
        pairs = []
        for key in ("speed_mps", "vertical_rate_mps"):
            v = t[key]
            if not isinstance(v, list) or len(v) != 2:
                raise InputError(source, f"{path}.{key}", "expected [lo, hi]")
            pairs.append(
                (_num(source, f"{path}.{key}[0]", v[0]), _num(source, f"{path}.{key}[1]", v[1]))
            )
        prob = _num(source, f"{path}.probability", t["probability"])
        out.append(IntruderClassConfig(t["name"], prob, pairs[0], pairs[1]))
    return tuple(out)


def _num(source: str, field: str, value: object) -> float:
    if not _finite(value):
        raise InputError(source, field, f"expected a finite number, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def load_config(path: str | os.PathLike[str]) -> RandomModelConfig:
    """Read a model TOML file (keys as RandomModelConfig's fields)."""
    return config_from_dict(read_toml(path), str(path))
