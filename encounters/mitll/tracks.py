"""Tracks from sampled rates: many tracks at once in the file's units, and in SI as NED.

The kinematics (the published track generator's, forward Euler at the sample interval dt):
    h[t+1] = h[t] + hdot[t] dt,   v[t+1] = v[t] + vdot[t] dt,   psi[t+1] = psi[t] + psidot[t] dt,
    (north, east)[t+1] = (north, east)[t] + v[t] (cos psi[t], sin psi[t]) dt,
so the rates at row t act from t to t + dt (the last row's rates act on nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from encounters.mitll.units import (
    ACCELERATION,
    ALTITUDE,
    SPEED,
    TURN_RATE,
    UNITS,
    VERTICAL_RATE,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def integrate(start: FloatArray, rate: FloatArray, dt_s: float = 1.0) -> FloatArray:
    """x[:, 0] = start, x[:, t+1] = x[:, t] + rate[:, t] dt (rate: (n, T+1))."""
    out = np.empty(rate.shape, dtype=np.float64)
    out[:, 0] = start
    np.cumsum(rate[:, :-1] * dt_s, axis=1, out=out[:, 1:])
    out[:, 1:] += out[:, :1]
    return out


@dataclass(frozen=True, eq=False)
class NedTracks:
    """n tracks in SI, arrays (n, T+1): NED positions (down = -altitude AGL) and the rates."""

    t_s: FloatArray
    position_ned_m: FloatArray  # (n, T+1, 3)
    speed_mps: FloatArray
    heading_rad: FloatArray  # wrapped to [-pi, pi)
    climb_rate_mps: FloatArray
    turn_rate_rad_s: FloatArray
    acceleration_mps2: FloatArray

    def __len__(self) -> int:
        return int(self.position_ned_m.shape[0])


def track_from_rates(
    altitude_m: FloatArray | float,
    speed_mps: FloatArray | float,
    heading_rad: FloatArray | float,
    acceleration_mps2: FloatArray,
    climb_rate_mps: FloatArray,
    turn_rate_rad_s: FloatArray,
    dt_s: float = 1.0,
    origin_ne_m: tuple[float, float] = (0.0, 0.0),
) -> NedTracks:
    """Rates (n, T+1) in SI and initial values (scalars or (n,)) -> NED tracks from origin."""
    acc = np.atleast_2d(np.asarray(acceleration_mps2, dtype=np.float64))
    climb = np.atleast_2d(np.asarray(climb_rate_mps, dtype=np.float64))
    turn = np.atleast_2d(np.asarray(turn_rate_rad_s, dtype=np.float64))
    if not acc.shape == climb.shape == turn.shape:
        raise ValueError(f"rate arrays differ in shape: {acc.shape}, {climb.shape}, {turn.shape}")
    n, samples = acc.shape

    def column(x: FloatArray | float) -> FloatArray:
        return np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)).copy()

    speed = integrate(column(speed_mps), acc, dt_s)
    heading = integrate(column(heading_rad), turn, dt_s)
    altitude = integrate(column(altitude_m), climb, dt_s)
    position = np.empty((n, samples, 3))
    position[:, :, 0] = integrate(np.full(n, origin_ne_m[0]), speed * np.cos(heading), dt_s)
    position[:, :, 1] = integrate(np.full(n, origin_ne_m[1]), speed * np.sin(heading), dt_s)
    position[:, :, 2] = -altitude
    wrapped = (heading + math.pi) % (2.0 * math.pi) - math.pi
    return NedTracks(
        t_s=np.arange(samples, dtype=np.float64) * dt_s,
        position_ned_m=position,
        speed_mps=speed,
        heading_rad=wrapped,
        climb_rate_mps=climb,
        turn_rate_rad_s=turn,
        acceleration_mps2=acc,
    )


@dataclass(frozen=True)
class TrackLimits:
    """What a sampled track must stay within (file units), else it is redrawn: the speed and
    vertical-rate bins from the one holding the model's 1st percentile to the one holding its
    99th (edges of those bins), and the ground."""

    speed_kt: tuple[float, float] | None
    vertical_rate_ft_min: tuple[float, float] | None
    min_altitude_ft: float | None = 0.0

    def __str__(self) -> str:
        parts = []
        if self.speed_kt is not None:
            parts.append(f"speed {self.speed_kt[0]:g} to {self.speed_kt[1]:g} kt")
        if self.vertical_rate_ft_min is not None:
            lo, hi = self.vertical_rate_ft_min
            parts.append(f"vertical rate {lo:g} to {hi:g} ft/min")
        if self.min_altitude_ft is not None:
            parts.append(f"altitude >= {self.min_altitude_ft:g} ft")
        return ", ".join(parts) or "none"

    def accept(self, values: dict[str, FloatArray]) -> npt.NDArray[np.bool_]:
        """Which of the (n, T+1) tracks stay within the limits at every sample."""
        n = next(iter(values.values())).shape[0]
        ok = np.ones(n, dtype=bool)
        for label, span in ((SPEED, self.speed_kt), (VERTICAL_RATE, self.vertical_rate_ft_min)):
            if span is not None and label in values:
                x = values[label]
                ok &= np.all((x >= span[0]) & (x <= span[1]), axis=1)
        if self.min_altitude_ft is not None and ALTITUDE in values:
            ok &= np.all(values[ALTITUDE] >= self.min_altitude_ft, axis=1)
        return ok


@dataclass(frozen=True, eq=False)
class TrackSet:
    """n sampled tracks at 1 Hz in the file's units: one (n, T+1) array per variable.

    values: L and v are the altitude and airspeed integrated from the rates, the dynamic
    variables their sampled values, the others constant. bins: 1-based bins of the Bayesian
    network's state (the static variables keep their initial bins, as the model's transition
    network conditions on them)."""

    labels: tuple[str, ...]
    categorical: tuple[bool, ...]
    t_s: IntArray
    values: dict[str, FloatArray]
    bins: dict[str, npt.NDArray[np.int16]]
    rejected: int  # tracks drawn and refused by the limits before these n were accepted
    empty_columns: int  # transition draws whose parent configuration had no counts

    def __len__(self) -> int:
        return int(next(iter(self.values.values())).shape[0])

    def frame(self, i: int) -> pd.DataFrame:
        """Track i: t_s and one column per variable, named as the file labels them."""
        out: dict[str, object] = {"t_s": self.t_s.copy()}
        for label, cat in zip(self.labels, self.categorical, strict=True):
            x = self.values[label][i]
            out[label] = x.astype(np.int64) if cat else x.copy()
        return pd.DataFrame(out)

    def to_ned(
        self, heading_rad: FloatArray | float = 0.0, origin_ne_m: tuple[float, float] = (0.0, 0.0)
    ) -> NedTracks:
        """These tracks in SI (NED metres) from an initial heading (scalar or (n,))."""
        n, samples = len(self), self.t_s.size

        def rate(label: str) -> FloatArray:
            if label not in self.values:
                return np.zeros((n, samples))
            return np.asarray(self.values[label]) * UNITS[label].to_si

        def first(label: str) -> FloatArray:
            if label not in self.values:
                return np.zeros(n)
            return np.asarray(self.values[label][:, 0]) * UNITS[label].to_si

        return track_from_rates(
            first(ALTITUDE),
            first(SPEED),
            heading_rad,
            rate(ACCELERATION),
            rate(VERTICAL_RATE),
            rate(TURN_RATE),
            1.0,
            origin_ne_m,
        )
