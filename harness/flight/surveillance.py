"""Surveillance: intruder truth -> tracks, perfect or with seeded noise, latency and dropout.

Both implementations limit detection to a range (by default the planner's sensor range,
PlannerConfig.sensor_range_m: the graph's outer ring m * r). Intruder truth comes in closed
form from `IntruderSpec.states_at`, evaluated only at the surveillance instants.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from harness.flight.config import SurveillanceConfig
from harness.flight.errors import FlightConfigError

FloatArray = NDArray[np.float64]


class IntruderTruth(Protocol):
    """What surveillance needs of an intruder (encounters.IntruderSpec has it)."""

    @property
    def id(self) -> str: ...

    def states_at(self, times_s: ArrayLike) -> tuple[FloatArray, FloatArray]: ...


@dataclass(frozen=True)
class Observation:
    """One intruder track: position and velocity (NED) as measured at time_s."""

    id: str
    time_s: float
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]


class Surveillance(Protocol):
    """Turns intruder truth into the tracks the ownship knows of at time_s."""

    def observe(
        self,
        time_s: float,
        ownship_position_ned: ArrayLike,
        intruders: Sequence[IntruderTruth],
    ) -> tuple[Observation, ...]: ...


def _truth(intruders: Sequence[IntruderTruth], time_s: float) -> tuple[FloatArray, FloatArray]:
    if not intruders:
        return np.zeros((0, 3)), np.zeros((0, 3))
    states = [i.states_at(np.array([time_s])) for i in intruders]
    pos = np.vstack([np.asarray(p, dtype=float).reshape(1, 3) for p, _ in states])
    vel = np.vstack([np.asarray(v, dtype=float).reshape(1, 3) for _, v in states])
    return pos, vel


def _in_range(own: ArrayLike, pos: FloatArray, range_m: float) -> NDArray[np.bool_]:
    return np.asarray(np.linalg.norm(pos - np.asarray(own, dtype=float), axis=1) <= range_m)


class TruthSurveillance:
    """Perfect tracks of every intruder within range_m (metres; inf = unlimited)."""

    def __init__(self, range_m: float = math.inf) -> None:
        if not range_m > 0:
            raise FlightConfigError("range_m", f"must be positive, got {range_m}")
        self.range_m = float(range_m)

    def observe(
        self,
        time_s: float,
        ownship_position_ned: ArrayLike,
        intruders: Sequence[IntruderTruth],
    ) -> tuple[Observation, ...]:
        pos, vel = _truth(intruders, time_s)
        seen = _in_range(ownship_position_ned, pos, self.range_m)
        return tuple(
            Observation(str(intr.id), float(time_s), _t3(pos[i]), _t3(vel[i]))
            for i, intr in enumerate(intruders)
            if seen[i]
        )


class SensorSurveillance:
    """Tracks with Gaussian position/velocity noise, a fixed latency and random dropout.

    The measurement reported at time t is the intruder's state at t - latency_s (not
    extrapolated here: Observation.time_s says when it was measured, and the planner predicts
    it on to its own time), with independent per-axis noise; each track is lost with probability
    dropout_probability at each update. The generator draws the same number of variates at
    every update, whatever is in range, so paired runs share their noise.
    """

    def __init__(
        self, config: SurveillanceConfig, rng: np.random.Generator, range_m: float
    ) -> None:
        if not range_m > 0:
            raise FlightConfigError("range_m", f"must be positive, got {range_m}")
        self.config = config
        self.rng = rng
        self.range_m = float(range_m)

    def observe(
        self,
        time_s: float,
        ownship_position_ned: ArrayLike,
        intruders: Sequence[IntruderTruth],
    ) -> tuple[Observation, ...]:
        cfg = self.config
        n = len(intruders)
        pos_noise = self.rng.normal(0.0, 1.0, (n, 3)) * cfg.position_sigma_m
        vel_noise = self.rng.normal(0.0, 1.0, (n, 3)) * cfg.velocity_sigma_mps
        kept = self.rng.random(n) >= cfg.dropout_probability
        t_meas = time_s - cfg.latency_s
        if t_meas < 0 or n == 0:
            return ()
        pos, vel = _truth(intruders, t_meas)
        seen = _in_range(ownship_position_ned, pos, self.range_m) & kept
        pos = pos + pos_noise
        vel = vel + vel_noise
        return tuple(
            Observation(str(intr.id), float(t_meas), _t3(pos[i]), _t3(vel[i]))
            for i, intr in enumerate(intruders)
            if seen[i]
        )


def make_surveillance(
    config: SurveillanceConfig, rng: np.random.Generator, default_range_m: float
) -> Surveillance:
    """Truth when the config asks for no errors, else the noisy sensor."""
    range_m = config.range_m if config.range_m is not None else default_range_m
    if config.is_truth:
        return TruthSurveillance(range_m)
    return SensorSurveillance(config, rng, range_m)


def _t3(v: FloatArray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
