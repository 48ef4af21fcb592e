"""What the planner is told: the ownship's state and the intruder tracks (NED, SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.validation import Vector3, finite_float, is_clean3, positive_float, vector3


@dataclass(frozen=True)
class OwnshipState:
    """Ownship at planning time: NED position (m), heading (rad from north), speed (m/s > 0).

    The planner assumes level flight along `heading_rad` at `speed_mps`: the graph's x axis
    and the nodes' timing come from them. In wind, pass the course and the ground speed.
    """

    position_ned: Vector3
    heading_rad: float
    speed_mps: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_ned", vector3("ownship.position_ned", self.position_ned))
        object.__setattr__(
            self, "heading_rad", finite_float("ownship.heading_rad", self.heading_rad)
        )
        object.__setattr__(self, "speed_mps", positive_float("ownship.speed_mps", self.speed_mps))


@dataclass(frozen=True)
class Track:
    """One intruder as surveillance reports it: NED position (m) and velocity (m/s), and when
    they were measured (``time_s``, s on the caller's clock; None: now). The planning cycle
    takes a track as it is; `planner.Avoidance` predicts each to its update's time."""

    position_ned: Vector3
    velocity_ned: Vector3
    id: str | int = ""
    time_s: float | None = None

    def __post_init__(self) -> None:
        name = f"track[{self.id!r}]"
        object.__setattr__(self, "position_ned", vector3(f"{name}.position_ned", self.position_ned))
        object.__setattr__(self, "velocity_ned", vector3(f"{name}.velocity_ned", self.velocity_ned))
        if self.time_s is not None:
            object.__setattr__(self, "time_s", finite_float(f"{name}.time_s", self.time_s))


_new_object = object.__new__


def track_of(position_ned: object, velocity_ned: object, id: str | int, time_s: object) -> Track:
    """Track(position_ned, velocity_ned, id=id, time_s=time_s), quicker when the values are
    already clean (tuples of three finite floats, a finite float time or None); anything
    else goes through the checks."""
    if (
        is_clean3(position_ned)
        and is_clean3(velocity_ned)
        and (time_s is None or (type(time_s) is float and math.isfinite(time_s)))
    ):
        return trusted_track(position_ned, velocity_ned, id, time_s)  # type: ignore[arg-type]
    return Track(position_ned, velocity_ned, id=id, time_s=time_s)  # type: ignore[arg-type]


def trusted_track(
    position_ned: Vector3, velocity_ned: Vector3, id: str | int, time_s: float | None
) -> Track:
    """A Track from values already checked (tuples of three finite floats, a finite time or
    None), without the checks: for the planner's own per-update copies of tracks it took."""
    track: Track = _new_object(Track)
    track.__dict__.update(
        position_ned=position_ned, velocity_ned=velocity_ned, id=id, time_s=time_s
    )
    return track
