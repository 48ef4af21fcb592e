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
    """Turns intruder truth into the tracks the ownship knows of at time_s.

    `observe` evaluates the intruders itself; `observe_states` takes their states already
    evaluated at the measurement time (`measurement_time`), as the loop does once for all its
    surveillance instants, and gives the same tracks."""

    def observe(
        self,
        time_s: float,
        ownship_position_ned: ArrayLike,
        intruders: Sequence[IntruderTruth],
    ) -> tuple[Observation, ...]: ...

    def measurement_time(self, time_s: float) -> float: ...

    def observe_states(
        self,
        time_s: float,
        ownship_position_ned: Sequence[float],
        ids: Sequence[str],
        positions: FloatArray,
        velocities: FloatArray,
    ) -> tuple[Observation, ...]: ...


def _truth(intruders: Sequence[IntruderTruth], time_s: float) -> tuple[FloatArray, FloatArray]:
    if not intruders:
        return np.zeros((0, 3)), np.zeros((0, 3))
    states = [i.states_at(np.array([time_s])) for i in intruders]
    pos = np.vstack([np.asarray(p, dtype=float).reshape(1, 3) for p, _ in states])
    vel = np.vstack([np.asarray(v, dtype=float).reshape(1, 3) for _, v in states])
    return pos, vel


def _in_range(own: Sequence[float], pos: Sequence[Sequence[float]], range_m: float) -> list[bool]:
    """|pos_i - own| <= range_m for each row, as numpy's norm rounds it (the squares summed
    left to right, then the square root), in plain floats: a few intruders, 1 Hz."""
    on, oe, od = float(own[0]), float(own[1]), float(own[2])
    seen = []
    for n, e, d in pos:
        dn, de, dd = n - on, e - oe, d - od
        seen.append(math.sqrt(dn * dn + de * de + dd * dd) <= range_m)
    return seen


_new_object = object.__new__


def _observation(id: str, time_s: float, pos: Sequence[float], vel: Sequence[float]) -> Observation:
    # Built without the frozen dataclass __init__ (its fields are plain floats already)
    obs = _new_object(Observation)
    obs.__dict__.update(
        id=id,
        time_s=time_s,
        position_ned=(pos[0], pos[1], pos[2]),
        velocity_ned=(vel[0], vel[1], vel[2]),
    )
    return obs


def _observations(
    time_s: float, ids: Sequence[str], seen: Sequence[bool], pos: FloatArray, vel: FloatArray
) -> tuple[Observation, ...]:
    # Python floats, as float(pos[i, j]) gives
    return _observed_rows(time_s, ids, seen, pos.tolist(), vel.tolist())


def _observed_rows(
    time_s: float,
    ids: Sequence[str],
    seen: Sequence[bool],
    rows_p: Sequence[Sequence[float]],
    rows_v: Sequence[Sequence[float]],
) -> tuple[Observation, ...]:
    return tuple(
        _observation(ids[i], time_s, rows_p[i], rows_v[i]) for i in range(len(ids)) if seen[i]
    )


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
        own = np.asarray(ownship_position_ned, dtype=float).tolist()
        ids = [str(intr.id) for intr in intruders]
        return self.observe_states(time_s, own, ids, pos, vel)

    def measurement_time(self, time_s: float) -> float:
        return time_s

    def observe_states(
        self,
        time_s: float,
        ownship_position_ned: Sequence[float],
        ids: Sequence[str],
        positions: FloatArray,
        velocities: FloatArray,
    ) -> tuple[Observation, ...]:
        rows_p = positions.tolist()  # once, for the range test and the tracks
        seen = _in_range(ownship_position_ned, rows_p, self.range_m)
        return _observed_rows(float(time_s), ids, seen, rows_p, velocities.tolist())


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
        t_meas = self.measurement_time(time_s)
        if t_meas < 0 or not intruders:
            return self._empty(len(intruders))
        pos, vel = _truth(intruders, t_meas)
        own = np.asarray(ownship_position_ned, dtype=float).tolist()
        ids = [str(intr.id) for intr in intruders]
        return self.observe_states(time_s, own, ids, pos, vel)

    def measurement_time(self, time_s: float) -> float:
        return time_s - self.config.latency_s

    def _draw(self, n: int) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        cfg = self.config
        pos_noise = self.rng.normal(0.0, 1.0, (n, 3)) * cfg.position_sigma_m
        vel_noise = self.rng.normal(0.0, 1.0, (n, 3)) * cfg.velocity_sigma_mps
        kept = self.rng.random(n) >= cfg.dropout_probability
        return pos_noise, vel_noise, kept

    def _empty(self, n: int) -> tuple[Observation, ...]:
        self._draw(n)  # the variates of this update are drawn whatever is seen
        return ()

    def observe_states(
        self,
        time_s: float,
        ownship_position_ned: Sequence[float],
        ids: Sequence[str],
        positions: FloatArray,
        velocities: FloatArray,
    ) -> tuple[Observation, ...]:
        n = len(ids)
        t_meas = self.measurement_time(time_s)
        if t_meas < 0 or n == 0:
            return self._empty(n)
        pos_noise, vel_noise, kept = self._draw(n)
        in_range = _in_range(ownship_position_ned, positions.tolist(), self.range_m)
        seen = [bool(r and k) for r, k in zip(in_range, kept.tolist(), strict=True)]
        return _observations(
            float(t_meas), ids, seen, positions + pos_noise, velocities + vel_noise
        )


def make_surveillance(
    config: SurveillanceConfig, rng: np.random.Generator, default_range_m: float
) -> Surveillance:
    """Truth when the config asks for no errors, else the noisy sensor."""
    range_m = config.range_m if config.range_m is not None else default_range_m
    if config.is_truth:
        return TruthSurveillance(range_m)
    return SensorSurveillance(config, rng, range_m)
