"""Surveillance from intruder states evaluated once for all instants (the loop's way) gives
the tracks that evaluating them at each update gives, to the bit; the range test in plain
floats decides as numpy's norm does, also on the boundary."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from encounters.types import IntruderSpec, Maneuver
from harness.flight.config import SurveillanceConfig
from harness.flight.surveillance import (
    Observation,
    SensorSurveillance,
    TruthSurveillance,
    _in_range,
)

coordinate = st.floats(-5e4, 5e4, allow_nan=False)
point = st.tuples(coordinate, coordinate, coordinate)


@given(
    own=point,
    intruders=st.lists(point, min_size=1, max_size=6),
    which=st.integers(0, 5),
    scale=st.sampled_from([1.0, 1.0 + 1e-15, 0.5, 2.0]),
)
def test_the_range_test_decides_as_numpys_norm(
    own: tuple[float, float, float],
    intruders: list[tuple[float, float, float]],
    which: int,
    scale: float,
) -> None:
    pos = np.array(intruders)
    norms = np.linalg.norm(pos - np.asarray(own), axis=1)
    # The range exactly one intruder's distance (scale 1): that one is in range.
    range_m = float(norms[which % len(intruders)]) * scale
    assert _in_range(own, pos.tolist(), range_m) == list(norms <= range_m)


INTRUDERS = [
    IntruderSpec("1", "small-uas", (1000.0, 25.0, -225.0), math.pi, 41.0),
    IntruderSpec(
        "turn",
        "small-uas",
        (600.0, -900.0, -180.0),
        1.2,
        30.0,
        1.5,
        (Maneuver(10.0, turn_rate_rad_s=0.05, target_heading_rad=2.5),),
    ),
    IntruderSpec("far", "small-uas", (0.0, 3000.0, -200.0), 0.0, 22.0),
]


def _reference(
    config: SurveillanceConfig,
    rng: np.random.Generator,
    t: float,
    own: tuple[float, float, float],
    range_m: float,
) -> tuple[Observation, ...]:
    """The tracks as the surveillance made them before it took states evaluated once: numpy
    throughout, each intruder evaluated at this update alone."""
    n = len(INTRUDERS)
    if config.is_truth:
        pos_noise = vel_noise = np.zeros((n, 3))
        kept = np.ones(n, dtype=bool)
    else:
        pos_noise = rng.normal(0.0, 1.0, (n, 3)) * config.position_sigma_m
        vel_noise = rng.normal(0.0, 1.0, (n, 3)) * config.velocity_sigma_mps
        kept = rng.random(n) >= config.dropout_probability
    t_meas = t - config.latency_s
    if t_meas < 0:
        return ()
    states = [i.states_at(np.array([t_meas])) for i in INTRUDERS]
    pos = np.vstack([p.reshape(1, 3) for p, _ in states])
    vel = np.vstack([v.reshape(1, 3) for _, v in states])
    seen = (np.linalg.norm(pos - np.asarray(own), axis=1) <= range_m) & kept
    if not config.is_truth:
        pos, vel = pos + pos_noise, vel + vel_noise
    return tuple(
        Observation(
            str(intr.id),
            float(t_meas),
            tuple(map(float, pos[i])),  # type: ignore[arg-type]
            tuple(map(float, vel[i])),
        )  # type: ignore[arg-type]
        for i, intr in enumerate(INTRUDERS)
        if seen[i]
    )


def _flown_own(t: float) -> tuple[float, float, float]:
    return (22.0 * t, 3.0 * math.sin(t / 7.0), -200.0 - 0.1 * t)


def test_states_evaluated_once_give_the_tracks_of_each_update() -> None:
    """The loop's way (observe_states), the per-update way (observe) and the implementation
    before both (the reference) agree to the bit, noise, latency and dropout included."""
    times = np.arange(0, 60) * 1.0
    sensor = SurveillanceConfig(
        position_sigma_m=15.0, velocity_sigma_mps=1.0, latency_s=0.5, dropout_probability=0.3
    )
    for config in (SurveillanceConfig(), sensor):
        pair = []
        for _ in range(2):  # each side its own generator of one seed
            rng = np.random.default_rng(7)
            pair.append(
                TruthSurveillance(1500.0)
                if config.is_truth
                else SensorSurveillance(config, rng, 1500.0)
            )
        each, once = pair
        reference_rng = np.random.default_rng(7)
        measured = times - config.latency_s  # as the loop evaluates them, at once
        states = [s.states_at(measured) for s in INTRUDERS]
        pos = np.stack([p for p, _ in states], axis=1)
        vel = np.stack([v for _, v in states], axis=1)
        ids = [s.id for s in INTRUDERS]
        seen = 0
        for j, t in enumerate(times.tolist()):
            own = _flown_own(t)
            expected = _reference(config, reference_rng, t, own, 1500.0)
            assert each.observe(t, own, INTRUDERS) == expected
            assert once.observe_states(t, own, ids, pos[j], vel[j]) == expected
            seen += len(expected)
        assert 0 < seen < len(times) * len(INTRUDERS)  # some in range, some not
