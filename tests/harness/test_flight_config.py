"""The flown loop's settings refuse bad values with FlightConfigError naming the field; the
planner's own settings with planner.PlannerInputError (no encounters error in either)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from encounters.errors import InputError
from harness.flight.config import LoopConfig, SurveillanceConfig
from harness.flight.errors import FlightConfigError
from harness.flight.planners import make_planner
from harness.flight.surveillance import SensorSurveillance, TruthSurveillance
from planner import PlannerInputError


@pytest.mark.parametrize(
    ("build", "field", "problem"),
    [
        (lambda: SurveillanceConfig(rate_hz=0.0), "rate_hz", "must be positive"),
        (lambda: SurveillanceConfig(latency_s=-0.1), "latency_s", "must be >= 0"),
        (lambda: SurveillanceConfig(position_sigma_m=-1.0), "position_sigma_m", "must be >= 0"),
        (
            lambda: SurveillanceConfig(dropout_probability=1.0),
            "dropout_probability",
            "must be in [0, 1)",
        ),
        (lambda: SurveillanceConfig(range_m=0.0), "range_m", "must be positive"),
        (lambda: LoopConfig(threat_hold_s=-1.0), "threat_hold_s", "must be >= 0"),
        (lambda: LoopConfig(wall_time_budget_s=math.nan), "wall_time_budget_s", "must be positive"),
        (lambda: LoopConfig(dt_s=0.0), "dt_s", "must be positive"),
        (
            lambda: LoopConfig(dt_s=1.0 / 120.0, guidance_rate_hz=7.0),
            "guidance_rate_hz",
            "must divide 120 Hz",
        ),
        (lambda: LoopConfig(record_rate_hz=3.0), "record_rate_hz", "must divide 10 Hz"),
        (
            lambda: LoopConfig(surveillance=SurveillanceConfig(rate_hz=3.0)),
            "surveillance.rate_hz",
            "must divide 10 Hz",
        ),
        (
            lambda: make_planner("tcas"),
            "equipage",
            "must be one of none, local-level, local-level-wc, mvp, bands, daidalus or "
            "package.module:Factory, got 'tcas'",
        ),
        (lambda: TruthSurveillance(0.0), "range_m", "must be positive, got 0.0"),
        (
            lambda: SensorSurveillance(SurveillanceConfig(), np.random.default_rng(0), -1.0),
            "range_m",
            "must be positive, got -1.0",
        ),
    ],
)
def test_a_bad_setting_names_its_field(
    build: Callable[[], object], field: str, problem: str
) -> None:
    with pytest.raises(FlightConfigError) as info:
        build()
    assert (info.value.field, info.value.problem) == (field, problem)
    assert str(info.value) == f"{field}: {problem}"
    assert not isinstance(info.value, InputError)


def test_the_planner_settings_inside_refuse_with_the_planner_error() -> None:
    with pytest.raises(PlannerInputError) as info:
        dataclasses.replace(LoopConfig(), planner=LoopConfig().planner.replace(k=4))
    assert info.value.field == "k" and not isinstance(info.value, InputError)
    with pytest.raises(PlannerInputError) as info:
        make_planner("local-level", LoopConfig().planner, fallback_volumes_m=((150.0, -1.0),))
    assert info.value.field == "h_s"


def test_the_defaults_are_valid_and_round_trip() -> None:
    cfg = LoopConfig()
    d = cfg.to_dict()
    assert d["planner"] == cfg.planner.to_dict() and d["planner"]["k1"] == 2.0e4
    assert d["surveillance"] == dataclasses.asdict(cfg.surveillance)
    assert d["fallback_volumes_m"] == ((200.0, 80.0), (152.4, 61.0))
