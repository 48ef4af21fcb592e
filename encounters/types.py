"""The encounter types: frozen dataclasses with tuples inside, so they compare, hash and pickle.

Frame and conventions: NED metres with the origin on the ground (altitude = -down); headings
and courses in radians clockwise from north; a positive turn rate turns right; vertical rates
are positive climbing. Intruders are kinematic and move over the ground (their speed is a
horizontal ground speed; wind does not carry them). An intruder flies either from its start
state through timed maneuvers (closed form) or along a track, a `StateTable` of timed states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from encounters.errors import InputError
from encounters.motion import (
    TrackArrays,
    closest_pass,
    integrate_rates,
    integrate_samples,
    intruder_states,
    ownship_states,
    tabulated_states,
    track_arrays,
)

Vec3 = tuple[float, float, float]
# A JSON object as json or tomllib gives it, or as it is written: its values are the format's.
JsonObject = dict[str, Any]
Turbulence = Literal["light", "moderate", "severe"]
TURBULENCE_LEVELS: tuple[str, ...] = get_args(Turbulence)

# Intruder classes and the speed range (m/s) the random model draws for each.
INTRUDER_CLASSES: dict[str, tuple[float, float]] = {
    "small-uas": (15.0, 45.0),
    "general-aviation": (45.0, 75.0),
}


@dataclass(frozen=True)
class Volume:
    """A cylinder about the ownship: inside when |horizontal| < horizontal_m and
    |vertical| < vertical_m (strict)."""

    horizontal_m: float
    vertical_m: float

    def contains(self, horizontal_m: float, vertical_m: float) -> bool:
        return abs(horizontal_m) < self.horizontal_m and abs(vertical_m) < self.vertical_m


NMAC_VOLUME = Volume(152.4, 30.48)  # 500 ft, 100 ft
WELL_CLEAR_VOLUME = Volume(609.6, 76.2)  # 2000 ft, 250 ft


@dataclass(frozen=True)
class Geometry:
    """Nominal geometry at the closest point of approach of a sampled intruder.

    hmd_m >= 0 is the horizontal miss; vmd_m is signed (intruder altitude minus ownship
    altitude); approach_angle_deg in [-180, 180) is the intruder's course minus the ownship's
    course at CPA (0: same direction, +-180: head-on, > 0: moving to the ownship's right).
    """

    t_cpa_s: float
    hmd_m: float
    vmd_m: float
    approach_angle_deg: float


@dataclass(frozen=True)
class Environment:
    """Steady wind (NED, m/s, the air's velocity over the ground) and a turbulence level."""

    wind_ned: Vec3 = (0.0, 0.0, 0.0)
    turbulence: Turbulence | None = None


@dataclass(frozen=True)
class Maneuver:
    """From start_s on, any of three channels (set each pair or neither):

    * turn at turn_rate_rad_s (signed, > 0 right) until target_heading_rad, then straight
      (the way the sign says, up to a full circle; no turn if already on that heading);
    * climb or descend at vertical_speed_mps (a magnitude; the sign follows the target)
      until target_altitude_m, then level;
    * accelerate at acceleration_mps2 (a magnitude) until target_speed_mps, then steady.

    A later maneuver takes over the channels it sets; the others carry on.
    """

    start_s: float
    turn_rate_rad_s: float | None = None
    target_heading_rad: float | None = None
    vertical_speed_mps: float | None = None
    target_altitude_m: float | None = None
    acceleration_mps2: float | None = None
    target_speed_mps: float | None = None


@dataclass(frozen=True)
class OwnshipSpec:
    """Start state and mission: waypoints_ned is the mission ahead (NED metres)."""

    position_ned: Vec3
    heading_rad: float
    airspeed_mps: float
    waypoints_ned: tuple[Vec3, ...]

    def nominal_states_at(
        self, times_s: ArrayLike, wind_ned: Vec3 = (0.0, 0.0, 0.0)
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The nominal mission: straight legs start -> waypoints at the ground speed that the
        airspeed gives along each leg in the steady wind, continuing along the last leg."""
        return ownship_states(self, times_s, wind_ned)


@dataclass(frozen=True)
class StateTable:
    """A track: the intruder's states at times_s (strictly increasing, from 0 s): positions
    NED (m) and velocities NED (m/s, the ground velocity; down > 0 descending).

    Between rows the motion is the cubic Hermite interpolation of positions and velocities
    (C1; the velocity is the position's derivative); after the last row it goes straight on
    along the last velocity, for at most `encounters.validation.TRACK_END_TOLERANCE_S` of an
    encounter (see `encounters.motion.tabulated_states`).
    """

    times_s: tuple[float, ...]
    positions_ned: tuple[Vec3, ...]
    velocities_ned: tuple[Vec3, ...]

    @cached_property
    def arrays(self) -> TrackArrays:
        """The columns as read-only numpy arrays (built once per table, not pickled)."""
        return track_arrays(self.times_s, self.positions_ned, self.velocities_ned)

    def __getstate__(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def states_at(self, times_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positions and velocities NED, each (n, 3), at times_s (vectorised)."""
        return tabulated_states(self.arrays, times_s)

    @classmethod
    def from_arrays(cls, arrays: TrackArrays) -> StateTable:
        t, p, v = arrays
        return cls(
            tuple(float(x) for x in t),
            tuple((float(a), float(b), float(c)) for a, b, c in p),
            tuple((float(a), float(b), float(c)) for a, b, c in v),
        )

    @classmethod
    def from_rates(
        cls,
        position_ned: Vec3,
        heading_rad: float,
        speed_mps: float,
        turn_rate_rad_s: ArrayLike,
        acceleration_mps2: ArrayLike,
        vertical_rate_mps: ArrayLike,
        dt_s: float = 1.0,
    ) -> StateTable:
        """A track from a start state and per-step rates (n turn rates > 0 right and n
        accelerations, one per step of dt_s; n + 1 vertical rates > 0 climbing, one per row):
        the MIT LL models' track update integrated exactly (`encounters.motion.integrate_rates`)."""
        n, n_accel, n_climb = map(_length, (turn_rate_rad_s, acceleration_mps2, vertical_rate_mps))
        if n_accel != n or n_climb != n + 1:
            raise InputError(
                "<rates>",
                "vertical_rate_mps" if n_accel == n else "acceleration_mps2",
                f"{n} turn rates need {n} accelerations and {n + 1} vertical rates, "
                f"got {n_accel} and {n_climb}",
            )
        return cls.from_arrays(
            integrate_rates(
                position_ned,
                heading_rad,
                speed_mps,
                turn_rate_rad_s,
                acceleration_mps2,
                vertical_rate_mps,
                dt_s,
            )
        )

    @classmethod
    def from_samples(
        cls,
        position_ned: Vec3,
        speed_mps: ArrayLike,
        heading_rad: ArrayLike,
        vertical_rate_mps: ArrayLike,
        dt_s: float = 1.0,
    ) -> StateTable:
        """A track from a start position and ground speed, heading and vertical rate sampled
        every dt_s (`encounters.motion.integrate_samples`)."""
        lengths = tuple(map(_length, (speed_mps, heading_rad, vertical_rate_mps)))
        if not lengths[0] == lengths[1] == lengths[2] >= 1:
            raise InputError(
                "<samples>",
                "speed_mps",
                "speed, heading and vertical rate need equal lengths (>= 1), got "
                + ", ".join(map(str, lengths)),
            )
        return cls.from_arrays(
            integrate_samples(position_ned, speed_mps, heading_rad, vertical_rate_mps, dt_s)
        )


def _length(values: ArrayLike) -> int:
    return int(np.atleast_1d(np.asarray(values)).shape[0])


@dataclass(frozen=True)
class IntruderSpec:
    """A kinematic intruder: start state at t = 0 and timed maneuvers (start_s ascending), or
    a track (then no maneuvers, and the start state is the track's first row: build it with
    `IntruderSpec.tabulated`).

    speed_mps is horizontal ground speed; vertical_rate_mps is positive climbing. geometry,
    when set, is the nominal CPA geometry this intruder was sampled with.
    """

    id: str
    intruder_class: str
    position_ned: Vec3
    heading_rad: float
    speed_mps: float
    vertical_rate_mps: float = 0.0
    maneuvers: tuple[Maneuver, ...] = ()
    geometry: Geometry | None = None
    track: StateTable | None = None

    @classmethod
    def tabulated(
        cls, id: str, intruder_class: str, track: StateTable, geometry: Geometry | None = None
    ) -> IntruderSpec:
        """An intruder flying a track, its start state the track's first row."""
        position, heading, speed, climb = track_start(track)
        return cls(id, intruder_class, position, heading, speed, climb, (), geometry, track)

    def states_at(self, times_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positions and velocities NED, each (n, 3), at times_s (vectorised: closed form, or
        interpolated along the track)."""
        return intruder_states(self, times_s)


def track_start(track: StateTable) -> tuple[Vec3, float, float, float]:
    """(position_ned, heading_rad, speed_mps, vertical_rate_mps) of a track's first row."""
    vn, ve, vd = track.velocities_ned[0]
    return track.positions_ned[0], math.atan2(ve, vn), math.hypot(vn, ve), 0.0 - vd


@dataclass(frozen=True)
class Reference:
    """Where the NED origin is on the earth: latitude and longitude (deg, WGS84) and the
    altitude of the ground there (m above mean sea level). The flight does not use it (the
    ownship flies the same NED metres anywhere); exports map NED onto latitude/longitude
    about it."""

    latitude_deg: float
    longitude_deg: float
    altitude_m: float = 0.0


@dataclass(frozen=True)
class Encounter:
    """Everything that happens to the ownship in one run.

    geometry is the nominal CPA geometry of a sampled encounter (that of intruders[0]), None
    for a scripted one. expect_nmac says whether the unequipped ownship flying its nominal
    mission has an NMAC (None: not stated). weight is an importance weight. reference places
    the NED origin on the earth for exports (None: not stated). aircraft is the ownship's
    aircraft: a shipped name (aircraft/<name>/) or a folder's absolute path (None: the
    default, the Aerosonde; `encounters.validation.aircraft_of` loads it).
    """

    id: str
    duration_s: float
    ownship: OwnshipSpec
    intruders: tuple[IntruderSpec, ...]
    environment: Environment = field(default_factory=Environment)
    nmac: Volume = NMAC_VOLUME
    well_clear: Volume = WELL_CLEAR_VOLUME
    geometry: Geometry | None = None
    weight: float = 1.0
    description: str = ""
    expect_nmac: bool | None = None
    reference: Reference | None = None
    aircraft: str | None = None

    def geometry_columns(self) -> dict[str, object]:
        """Columns for result rows: geom_t_cpa_s, geom_hmd_m, geom_vmd_m, geom_approach_deg
        (NaN when scripted), intruder_class and geom_vertical of the primary intruder
        (intruders[0] when sampled, the nominally closest one when scripted), n_intruders,
        weight."""
        g = self.geometry
        primary: IntruderSpec | None = None
        climb = 0.0
        if not self.intruders:
            pass
        elif g is not None:
            primary = self.intruders[0]
            _, vel = primary.states_at([g.t_cpa_s])
            climb = float(-vel[0, 2])
        else:
            nmac = (self.nmac.horizontal_m, self.nmac.vertical_m)
            wind = self.environment.wind_ned
            passes = [
                closest_pass(self.ownship, intruder, wind, self.duration_s, nmac, step_s=0.5)
                for intruder in self.intruders
            ]
            best = min(range(len(passes)), key=lambda i: passes[i].min_range_m)
            primary, climb = self.intruders[best], passes[best].climb_rate_mps
        nan = math.nan
        return {
            "geom_t_cpa_s": g.t_cpa_s if g else nan,
            "geom_hmd_m": g.hmd_m if g else nan,
            "geom_vmd_m": g.vmd_m if g else nan,
            "geom_approach_deg": g.approach_angle_deg if g else nan,
            "intruder_class": primary.intruder_class if primary is not None else "none",
            "geom_vertical": vertical_label(climb),
            "n_intruders": len(self.intruders),
            "weight": self.weight,
        }


VERTICAL_LEVEL_MPS = 0.5  # |vertical rate| below this at CPA counts as level


def vertical_label(climb_rate_mps: float) -> str:
    if climb_rate_mps > VERTICAL_LEVEL_MPS:
        return "climbing"
    if climb_rate_mps < -VERTICAL_LEVEL_MPS:
        return "descending"
    return "level"
