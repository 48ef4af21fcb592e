"""What makes an encounter impossible, as one InputError naming the field (file key names).

The ownship's limits are its aircraft's data (aircraft.toml, `aircraft.data`): the aircraft
the encounter names (`aircraft`, the Aerosonde when it names none) or the one the caller flies
it with. Waypoints must be at least MIN_SPACING_TURN_RADII turn radii apart (horizontally, the
start position counting as the first point): the radius is V^2 / (g tan bank), a coordinated
turn at the aircraft's bank limit at the highest ground speed V = airspeed + wind speed. For
the Aerosonde (30 deg) at 22 m/s in calm air that is 85.4 m, so 170.9 m between points. Its
envelope ([envelope]: airspeeds, the altitude floor) is what harness.flight.ownship.Ownship
refuses too, reading the same data. Positions are bounded because the ownship flies on a round
earth from a reference point: far positions would wrap around the globe.

A tabulated intruder's track is named as the file writes it, `intruders[i].track.rows[k][c]`
with the columns TRACK_COLUMNS; its rows hold the same limits as a closed-form intruder's start
state (speed, vertical rate, position) and it must cover the encounter: it may end at most
TRACK_END_TOLERANCE_S before duration_s (one step of a 1 Hz track; the motion goes straight
on along the last velocity past the end).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable

from aircraft.data import AircraftData, AircraftFileError, load_aircraft
from encounters.errors import InputError
from encounters.types import (
    INTRUDER_CLASSES,
    TURBULENCE_LEVELS,
    Encounter,
    Geometry,
    IntruderSpec,
    Maneuver,
    OwnshipSpec,
    Reference,
    StateTable,
    Volume,
    track_start,
)

G_MPS2 = 9.80665
# Object names the recorded tracks give other rows (the ownship's; each planning cycle's
# avoidance waypoints, reports.rundir.schema.WAYPOINT_OBJECT): an intruder may not take one.
RESERVED_IDS = ("ownship", "avoidance waypoint")
# The ground's altitude at the reference point: the Dead Sea shore to above Everest's summit.
REFERENCE_ALTITUDE_M = (-500.0, 9000.0)
# The bank the encounter models space their sampled waypoints for (encounters.scene,
# encounters.daa): 30 deg, within the Aerosonde's bank limit (0.5236 rad), so that what they
# sample passes the check below.
BANK_RAD = math.radians(30.0)
MIN_SPACING_TURN_RADII = 2.0
MIN_TURN_RATE_RAD_S = 1e-4

MAX_HORIZONTAL_M = 100_000.0  # |north| and |east| of every position and waypoint
MAX_DURATION_S = 3600.0
MAX_INTRUDER_SPEED_MPS = 300.0  # start speed and maneuver target speed
MAX_VERTICAL_RATE_MPS = 50.0  # |vertical rate| and maneuver vertical speed
MAX_TURN_RATE_RAD_S = math.radians(30.0)
MAX_ACCELERATION_MPS2 = 20.0
TRACK_COLUMNS = ("t_s", "north_m", "east_m", "down_m", "v_north_mps", "v_east_mps", "v_down_mps")
MIN_TRACK_ROWS = 2
TRACK_END_TOLERANCE_S = 1.0
MAX_HEADING_RAD = 2.0 * math.pi  # a heading (or a target heading) lies in [-360, 360] deg
GROUND_ALTITUDE_M = 0.0  # altitude 0 is the ground at the reference point: no intruder below
CPA_STEP_S = 0.25  # the grid an intruder's nominal closest approach is found on (then refined)


@functools.cache
def default_aircraft() -> AircraftData:
    """The default aircraft (aircraft/aerosonde), read on first use, once. Its envelope is what
    the encounter models sample within (airspeeds; the altitude floor of the start and every
    waypoint): it trims from 14 m/s (elevator travel) and reaches 32.4 m/s level at full
    throttle (aircraft/README.md); 28 m/s leaves the autopilot a margin to hold it."""
    return load_aircraft()


def turn_radius_m(speed_mps: float, bank_rad: float = BANK_RAD) -> float:
    return speed_mps * speed_mps / (G_MPS2 * math.tan(bank_rad))


def aircraft_of(encounter: Encounter, source: str = "<encounter>") -> AircraftData:
    """The aircraft an encounter names (a shipped name or an absolute folder path), the default
    one when it names none; a folder that cannot be loaded is an InputError naming it."""
    if encounter.aircraft is None:
        return default_aircraft()
    try:
        return load_aircraft(encounter.aircraft)
    except AircraftFileError as exc:
        if exc.field == "aircraft":  # no such aircraft: the encounter's key is what is wrong
            raise InputError(source, "aircraft", f"{exc.source}: {exc.problem}") from None
        raise InputError(exc.source, exc.field, exc.problem) from None


class _Checker:
    def __init__(self, source: str, aircraft: AircraftData | None = None) -> None:
        self.source = source
        self.aircraft = aircraft if aircraft is not None else default_aircraft()

    def fail(self, field: str, problem: str) -> InputError:
        return InputError(self.source, field, problem)

    def finite(self, field: str, value: float) -> None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(field, f"expected a number, got {type(value).__name__}")
        if not math.isfinite(value):
            raise self.fail(field, f"must be finite, got {value}")

    def positive(self, field: str, value: float) -> None:
        self.finite(field, value)
        if value <= 0:
            raise self.fail(field, f"must be > 0, got {value}")

    def vec3(self, field: str, value: Iterable[float]) -> None:
        vals = tuple(value)
        if len(vals) != 3:
            raise self.fail(field, f"expected 3 numbers, got {len(vals)}")
        for i, v in enumerate(vals):
            self.finite(f"{field}[{i}]", v)

    def at_most(self, field: str, value: float, limit: float, unit: str) -> None:
        if value > limit:
            raise self.fail(field, f"{value} {unit} is above the limit of {limit} {unit}")

    def position(self, field: str, value: Iterable[float]) -> None:
        """A finite NED position within MAX_HORIZONTAL_M of the origin (north and east)."""
        vals = tuple(value)
        self.vec3(field, vals)
        for i, axis in ((0, "north"), (1, "east")):
            if abs(vals[i]) > MAX_HORIZONTAL_M:
                raise self.fail(
                    f"{field}[{i}]",
                    f"{axis} {vals[i]} m is farther than {MAX_HORIZONTAL_M:.0f} m from the origin",
                )

    def heading(self, field: str, value_rad: float) -> None:
        self.finite(field, value_rad)
        if abs(value_rad) > MAX_HEADING_RAD * (1.0 + 1e-12):
            raise self.fail(field, f"{math.degrees(value_rad):.6g} deg is outside [-360, 360] deg")

    def above_ground(self, field: str, down_m: float, index: str = "[2]") -> None:
        """An intruder at or above the ground (altitude 0 at the reference point)."""
        if -down_m < GROUND_ALTITUDE_M:
            raise self.fail(
                f"{field}{index}",
                f"altitude {-down_m:g} m (down = {down_m:g}) is below the ground (altitude 0)",
            )

    def altitude_floor(self, field: str, down_m: float) -> None:
        floor = self.aircraft.envelope.min_altitude_m
        if -down_m < floor:
            raise self.fail(
                f"{field}[2]",
                f"altitude {-down_m} m (down = {down_m}) is below the ownship's floor of {floor} m",
            )


def validate(
    encounter: Encounter,
    source: str = "<encounter>",
    aircraft: AircraftData | None = None,
    envelope: bool = True,
) -> None:
    """Raise InputError(source, field, problem) for the first thing wrong with encounter, as
    `aircraft` flies it (None: the aircraft it names, `aircraft_of`). envelope=False checks
    the file as data only (`wellclear import`): the ownship's airspeeds and altitude floor are
    then left to `wellclear validate` and `run`."""
    if encounter.aircraft is not None and (
        not isinstance(encounter.aircraft, str) or not encounter.aircraft.strip()
    ):
        raise InputError(source, "aircraft", "must be a non-empty string (a name or a folder)")
    c = _Checker(source, aircraft if aircraft is not None else aircraft_of(encounter, source))
    if not isinstance(encounter.id, str) or not encounter.id.strip():
        raise c.fail("id", "must be a non-empty string")
    c.positive("duration_s", encounter.duration_s)
    c.at_most("duration_s", encounter.duration_s, MAX_DURATION_S, "s")
    c.positive("weight", encounter.weight)
    if encounter.expect_nmac is not None and not isinstance(encounter.expect_nmac, bool):
        raise c.fail("expect_nmac", "must be true or false")
    env = encounter.environment
    c.vec3("environment.wind_ned_mps", env.wind_ned)
    if env.turbulence is not None and env.turbulence not in TURBULENCE_LEVELS:
        raise c.fail(
            "environment.turbulence",
            f"unknown level {env.turbulence!r} (none, {', '.join(TURBULENCE_LEVELS)})",
        )
    _volume(c, "nmac", encounter.nmac)
    _volume(c, "well_clear", encounter.well_clear)
    if encounter.reference is not None:
        _reference(c, encounter.reference)
    if encounter.geometry is not None:
        _geometry(c, "geometry", encounter.geometry, encounter.duration_s)
    wind_h = math.hypot(env.wind_ned[0], env.wind_ned[1])
    _ownship(c, encounter.ownship, wind_h, envelope)
    seen: set[str] = set()
    for i, intr in enumerate(encounter.intruders):
        path = f"intruders[{i}]"
        _intruder(c, path, intr, encounter.duration_s)
        if intr.id in seen:
            raise c.fail(f"{path}.id", f"duplicate intruder id {intr.id!r}")
        seen.add(intr.id)
        own = encounter.ownship.position_ned
        h = math.hypot(intr.position_ned[0] - own[0], intr.position_ned[1] - own[1])
        v = intr.position_ned[2] - own[2]
        if encounter.nmac.contains(h, v):
            raise c.fail(
                f"{path}.track.rows[0]" if intr.track is not None else f"{path}.position_ned_m",
                f"starts inside the collision volume (horizontal {h:.1f} m < "
                f"{encounter.nmac.horizontal_m} m, vertical {abs(v):.1f} m < "
                f"{encounter.nmac.vertical_m} m)",
            )
    _run_length(c, encounter)


def mission_time_s(own: OwnshipSpec, wind_ned: tuple[float, float, float]) -> float:
    """How long the nominal mission takes: start to last waypoint at the airspeed, each leg at
    its ground speed in the wind (`encounters.motion.mission_legs`)."""
    from encounters.motion import mission_legs

    legs = mission_legs(own, wind_ned)
    last = own.waypoints_ned[-1]
    length = math.dist(tuple(legs.start_ned[-1]), last)
    return float(legs.t0_s[-1]) + length / float(legs.speed_mps[-1])


def _run_length(c: _Checker, encounter: Encounter) -> None:
    """The run covers the ownship's mission and every intruder's closest approach (a declared
    geometry's t_cpa_s is checked against duration_s on its own; without one, the nominal
    pass over the run must not fall at its end, the range still closing)."""
    from encounters.motion import closest_pass

    duration = encounter.duration_s
    wind = encounter.environment.wind_ned
    own = encounter.ownship
    mission = mission_time_s(own, wind)
    if duration < mission * (1.0 - 1e-9):
        points = (own.position_ned, *own.waypoints_ned)
        length = sum(math.dist(a[:2], b[:2]) for a, b in zip(points, points[1:], strict=False))
        air = "in calm air" if math.hypot(wind[0], wind[1]) == 0 else "in the encounter's wind"
        raise c.fail(
            "duration_s",
            f"{duration:g} s ends before the ownship's mission does: "
            f"{length:.0f} m take {mission:.1f} s at {own.airspeed_mps:g} m/s "
            f"airspeed {air}",
        )
    nmac = (encounter.nmac.horizontal_m, encounter.nmac.vertical_m)
    for i, intr in enumerate(encounter.intruders):
        if intr.geometry is not None:
            continue
        cpa = closest_pass(own, intr, wind, duration, nmac, CPA_STEP_S)
        if cpa.t_cpa_s >= duration - 1e-6:
            raise c.fail(
                "duration_s",
                f"{duration:g} s ends before intruders[{i}] "
                f"({intr.id}) passes its closest approach: the range is still closing "
                f"at the end ({cpa.hmd_m:.0f} m)",
            )


def _volume(c: _Checker, path: str, vol: Volume) -> None:
    c.positive(f"{path}.horizontal_m", vol.horizontal_m)
    c.positive(f"{path}.vertical_m", vol.vertical_m)


def _geometry(c: _Checker, path: str, g: Geometry, duration_s: float) -> None:
    for name in ("t_cpa_s", "hmd_m", "vmd_m", "approach_angle_deg"):
        c.finite(f"{path}.{name}", getattr(g, name))
    if not 0.0 <= g.t_cpa_s <= duration_s:
        raise c.fail(f"{path}.t_cpa_s", f"must lie in [0, duration_s], got {g.t_cpa_s}")
    if g.hmd_m < 0:
        raise c.fail(f"{path}.hmd_m", f"must be >= 0, got {g.hmd_m}")


def _ownship(c: _Checker, own: OwnshipSpec, wind_h_mps: float, envelope: bool = True) -> None:
    c.position("ownship.position_ned_m", own.position_ned)
    if envelope:
        c.altitude_floor("ownship.position_ned_m", own.position_ned[2])
    c.heading("ownship.heading_deg", own.heading_rad)
    c.positive("ownship.airspeed_mps", own.airspeed_mps)
    lo, hi = c.aircraft.envelope.airspeed_mps
    if envelope and not lo <= own.airspeed_mps <= hi:
        raise c.fail(
            "ownship.airspeed_mps",
            f"{own.airspeed_mps} m/s is outside the ownship's {lo}..{hi} m/s ({c.aircraft.name})",
        )
    if wind_h_mps >= own.airspeed_mps:
        raise c.fail(
            "environment.wind_ned_mps",
            f"wind speed {wind_h_mps:.1f} m/s is not below the airspeed {own.airspeed_mps} m/s",
        )
    if len(own.waypoints_ned) == 0:
        raise c.fail("ownship.waypoints_ned_m", "empty mission: give at least one waypoint")
    bank = c.aircraft.limits.bank_rad
    # as data only, the mission is spaced for the airspeed the aircraft can fly (the import's)
    speed = own.airspeed_mps if envelope else min(max(own.airspeed_mps, lo), hi)
    min_gap = MIN_SPACING_TURN_RADII * turn_radius_m(speed + wind_h_mps, bank)
    prev = own.position_ned
    for i, wp in enumerate(own.waypoints_ned):
        field = f"ownship.waypoints_ned_m[{i}]"
        c.position(field, wp)
        if envelope:
            c.altitude_floor(field, wp[2])
        gap = math.hypot(wp[0] - prev[0], wp[1] - prev[1])
        if gap < min_gap:
            what = "the start position" if i == 0 else f"waypoint {i - 1}"
            raise c.fail(
                field,
                f"{gap:.1f} m from {what}, closer than a turn can fly ({min_gap:.1f} m = 2 turn "
                f"radii at {speed + wind_h_mps:.1f} m/s and a "
                f"{math.degrees(bank):.4g} deg bank)",
            )
        prev = wp


def check_reference(reference: Reference, source: str, field: str = "reference") -> None:
    """InputError(source, field.key, problem) unless reference is a point the exports can map
    about."""
    _reference(_Checker(source), reference, field)


def _reference(c: _Checker, ref: Reference, field: str = "reference") -> None:
    """The flat-earth mapping of the exports needs a latitude off the poles."""
    bounds = (
        ("latitude_deg", ref.latitude_deg, -89.0, 89.0, "deg"),
        ("longitude_deg", ref.longitude_deg, -180.0, 180.0, "deg"),
        ("altitude_m", ref.altitude_m, *REFERENCE_ALTITUDE_M, "m"),
    )
    for key, value, low, high, unit in bounds:
        name = f"{field}.{key}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise c.fail(name, f"expected a number, got {value!r}")
        if not (low <= value <= high):  # NaN fails too
            raise c.fail(name, f"{value} {unit} is outside [{low:g}, {high:g}] {unit}")


def _intruder(c: _Checker, path: str, intr: IntruderSpec, duration_s: float) -> None:
    if not isinstance(intr.id, str) or not intr.id.strip():
        raise c.fail(f"{path}.id", "must be a non-empty string")
    if intr.id in RESERVED_IDS:
        raise c.fail(f"{path}.id", f"{intr.id!r} is reserved (the tracks name other rows so)")
    if intr.intruder_class not in INTRUDER_CLASSES:
        raise c.fail(
            f"{path}.class",
            f"unknown class {intr.intruder_class!r} (one of {', '.join(INTRUDER_CLASSES)})",
        )
    if intr.track is not None:
        _track(c, f"{path}.track", intr.track, duration_s)
        if intr.maneuvers:
            raise c.fail(
                f"{path}.maneuvers",
                "a tabulated intruder flies its track; it cannot have maneuvers too",
            )
        _track_start(c, path, intr, intr.track)
    else:
        _start_state(c, path, intr)
    if intr.geometry is not None:
        _geometry(c, f"{path}.geometry", intr.geometry, duration_s)
    last = 0.0
    for j, m in enumerate(intr.maneuvers):
        _maneuver(c, f"{path}.maneuvers[{j}]", m)
        if m.start_s < last:
            raise c.fail(
                f"{path}.maneuvers[{j}].start_s",
                f"maneuvers must be in start order ({m.start_s} < {last})",
            )
        last = m.start_s


def _start_state(c: _Checker, path: str, intr: IntruderSpec) -> None:
    c.position(f"{path}.position_ned_m", intr.position_ned)
    c.heading(f"{path}.heading_deg", intr.heading_rad)
    c.above_ground(f"{path}.position_ned_m", intr.position_ned[2])
    c.positive(f"{path}.speed_mps", intr.speed_mps)
    c.at_most(f"{path}.speed_mps", intr.speed_mps, MAX_INTRUDER_SPEED_MPS, "m/s")
    c.finite(f"{path}.vertical_rate_mps", intr.vertical_rate_mps)
    if abs(intr.vertical_rate_mps) > MAX_VERTICAL_RATE_MPS:
        raise c.fail(
            f"{path}.vertical_rate_mps",
            f"|{intr.vertical_rate_mps}| m/s is above the limit of {MAX_VERTICAL_RATE_MPS} m/s",
        )


def _track(c: _Checker, path: str, track: StateTable, duration_s: float) -> None:
    """Rows named as the file writes them: rows[k][column], columns TRACK_COLUMNS."""
    times, positions, velocities = track.times_s, track.positions_ned, track.velocities_ned
    n = len(times)
    if not n == len(positions) == len(velocities):
        raise c.fail(
            f"{path}.rows",
            f"columns of unequal length: {n} times, {len(positions)} positions, "
            f"{len(velocities)} velocities",
        )
    if n < MIN_TRACK_ROWS:
        raise c.fail(f"{path}.rows", f"a track needs at least {MIN_TRACK_ROWS} rows, got {n}")
    prev = -math.inf
    for k, (t, pos, vel) in enumerate(zip(times, positions, velocities, strict=True)):
        row = f"{path}.rows[{k}]"
        c.finite(f"{row}[0]", t)
        for offset, vec in ((1, pos), (4, vel)):
            vals = tuple(vec)
            if len(vals) != 3:
                raise c.fail(row, f"expected {len(TRACK_COLUMNS)} numbers {TRACK_COLUMNS}")
            for j, x in enumerate(vals):
                c.finite(f"{row}[{offset + j}]", x)
        if k == 0 and t != 0.0:
            raise c.fail(f"{row}[0]", f"a track starts at t_s = 0 (the encounter's start), got {t}")
        if t <= prev:
            raise c.fail(
                f"{row}[0]",
                f"t_s {t} is not after the previous row's {prev} (times must increase strictly)",
            )
        prev = t
        c.above_ground(row, pos[2], "[3]")
        for j, axis in ((0, "north"), (1, "east")):
            if abs(pos[j]) > MAX_HORIZONTAL_M:
                raise c.fail(
                    f"{row}[{1 + j}]",
                    f"{axis} {pos[j]} m is farther than {MAX_HORIZONTAL_M:.0f} m from the origin",
                )
        speed = math.hypot(vel[0], vel[1])
        if speed <= 0.0:
            raise c.fail(row, "horizontal speed (v_north_mps, v_east_mps) must be > 0, got 0")
        if speed > MAX_INTRUDER_SPEED_MPS:
            raise c.fail(
                row,
                f"horizontal speed {speed:.6g} m/s is above the limit of "
                f"{MAX_INTRUDER_SPEED_MPS} m/s",
            )
        if abs(vel[2]) > MAX_VERTICAL_RATE_MPS:
            raise c.fail(
                f"{row}[6]",
                f"|{vel[2]}| m/s vertical rate is above the limit of {MAX_VERTICAL_RATE_MPS} m/s",
            )
    if times[-1] < duration_s - TRACK_END_TOLERANCE_S:
        raise c.fail(
            f"{path}.rows[{n - 1}][0]",
            f"the track ends at {times[-1]} s, more than {TRACK_END_TOLERANCE_S} s before "
            f"duration_s = {duration_s} s (it must cover the encounter)",
        )


def _track_start(c: _Checker, path: str, intr: IntruderSpec, track: StateTable) -> None:
    """The start state of a tabulated intruder is its track's first row."""
    position, heading, speed, climb = track_start(track)
    for name, got, want in (
        ("position_ned_m", intr.position_ned, position),
        ("heading_deg", intr.heading_rad, heading),
        ("speed_mps", intr.speed_mps, speed),
        ("vertical_rate_mps", intr.vertical_rate_mps, climb),
    ):
        if got != want:
            raise c.fail(
                f"{path}.{name}",
                f"{got} is not the track's first row ({want}); build the intruder with "
                f"IntruderSpec.tabulated",
            )


def _maneuver(c: _Checker, path: str, m: Maneuver) -> None:
    c.finite(f"{path}.start_s", m.start_s)
    if m.start_s < 0:
        raise c.fail(f"{path}.start_s", f"must be >= 0, got {m.start_s}")
    pairs = (
        ("turn_rate_deg_s", m.turn_rate_rad_s, "target_heading_deg", m.target_heading_rad),
        ("vertical_speed_mps", m.vertical_speed_mps, "target_altitude_m", m.target_altitude_m),
        ("acceleration_mps2", m.acceleration_mps2, "target_speed_mps", m.target_speed_mps),
    )
    if all(rate is None and target is None for _, rate, _, target in pairs):
        raise c.fail(path, "a maneuver needs a turn, a climb/descent or a speed change")
    for rate_name, rate, target_name, target in pairs:
        if (rate is None) != (target is None):
            missing = rate_name if rate is None else target_name
            present = target_name if rate is None else rate_name
            raise c.fail(f"{path}.{missing}", f"missing key (given with {present})")
        if rate is None or target is None:
            continue
        c.finite(f"{path}.{target_name}", target)
        if rate_name == "turn_rate_deg_s":
            c.heading(f"{path}.{target_name}", target)
            c.finite(f"{path}.{rate_name}", rate)
            if abs(rate) < MIN_TURN_RATE_RAD_S:
                raise c.fail(f"{path}.{rate_name}", "must be nonzero (> 0 right, < 0 left)")
            if abs(rate) > MAX_TURN_RATE_RAD_S:
                raise c.fail(
                    f"{path}.{rate_name}",
                    f"|{math.degrees(rate):.6g}| deg/s is above the limit of "
                    f"{math.degrees(MAX_TURN_RATE_RAD_S):.6g} deg/s",
                )
        else:
            c.positive(f"{path}.{rate_name}", rate)
    if m.vertical_speed_mps is not None:
        c.at_most(f"{path}.vertical_speed_mps", m.vertical_speed_mps, MAX_VERTICAL_RATE_MPS, "m/s")
    if m.acceleration_mps2 is not None:
        c.at_most(f"{path}.acceleration_mps2", m.acceleration_mps2, MAX_ACCELERATION_MPS2, "m/s^2")
    if m.target_speed_mps is not None:
        if m.target_speed_mps <= 0:
            raise c.fail(f"{path}.target_speed_mps", f"must be > 0, got {m.target_speed_mps}")
        c.at_most(f"{path}.target_speed_mps", m.target_speed_mps, MAX_INTRUDER_SPEED_MPS, "m/s")


def check_envelope(
    aircraft: AircraftData,
    source: str,
    airspeed_mps: float,
    airspeed_key: str,
    lowest_altitude_m: float,
    altitude_key: str,
) -> None:
    """Refuse a model whose ownship leaves the aircraft's envelope: InputError naming source
    and the model's key for its airspeed or its lowest altitude."""
    env = aircraft.envelope
    lo, hi = env.airspeed_mps
    if not lo <= airspeed_mps <= hi:
        raise InputError(
            source,
            airspeed_key,
            f"{airspeed_mps:g} m/s is outside the {aircraft.name}'s airspeeds [{lo:g}, {hi:g}] m/s",
        )
    if lowest_altitude_m < env.min_altitude_m:
        floor = env.min_altitude_m
        raise InputError(
            source,
            altitude_key,
            f"{lowest_altitude_m:g} m is below the {aircraft.name}'s altitude floor of {floor:g} m",
        )
