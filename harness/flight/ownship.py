"""The JSBSim ownship: an aircraft folder's model flown by its autopilot (system XML) at the
rate and with the integrators its aircraft.toml's [flight] records (docs/error-budget.md).

Frames: NED metres relative to a fixed reference point at latitude 0, longitude 0, sea level
("Null Island"). At the equator meridians are parallel to first order, so the flat-earth
mapping north = M0 lat, east = N(lat) cos(lat) lon (WGS84 radii) agrees with JSBSim's local
velocities to ~1e-6 of the distance (< 0.1 m over 10 km). down = -altitude above sea level.

Autopilot command properties (aircraft/README.md; the Aerosonde's:
aircraft/aerosonde/Systems/aerosonde_autopilot.xml): ``ap/course-cmd-rad`` (course over
ground), ``ap/altitude-cmd-m`` (above sea level), ``ap/airspeed-cmd-mps`` (true airspeed);
``ap/engage`` switches the autopilot on; the aircraft's [limits] go into ``ap/*-limit-*``.
The path manager's segments go into ``ap/guidance/*`` (harness.flight.guidance's
SEGMENT_PROPERTIES): with ``ap/guidance/engage`` set, the autopilot's guidance channel flies
them and writes the course and altitude commands itself (docs/guidance.md).
"""

from __future__ import annotations

import math
import os
from itertools import repeat, starmap
from operator import call
from typing import NamedTuple

import jsbsim
import numpy as np

from aircraft.data import (
    LIMIT_PROPERTIES,
    SYSTEMS,
    AircraftData,
    FlightSettings,
    load_aircraft,
)
from harness.flight.errors import Diverged, FlightParameterError
from harness.flight.guidance import (
    EAST_PER_RAD_PROPERTY,
    ENGAGE_PROPERTY,
    GAIN_PROPERTIES,
    MODE_PROPERTY,
    PASSED_TIME_PROPERTY,
    SEGMENT_PROPERTIES,
)
from harness.flight.trim import FT, Aircraft, TrimPoint, trim_level_flight

WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
M0_M = WGS84_A_M * (1.0 - WGS84_E2)  # meridian radius of curvature at the equator

# Turbulence levels: MIL-F-8785C (JSBSim turb-type 3): wind at 20 ft (kt) and the
# probability-of-exceedance index (3: 1e-2 light, 4: 1e-3 moderate, 6: 1e-5 severe).
TURBULENCE_LEVELS: dict[str, tuple[float, int]] = {
    "light": (15.0, 3),
    "moderate": (30.0, 4),
    "severe": (45.0, 6),
}
KT = 1852.0 / 3600.0

CHECK_INTERVAL_S = 0.1  # divergence check period inside run()
GROUND_FLOOR_M = 1.0  # height above ground that counts as ground contact

_STATE_PROPS = (
    "simulation/sim-time-sec",
    "position/lat-geod-rad",
    "position/long-gc-rad",
    "position/h-sl-meters",
    "velocities/v-north-fps",
    "velocities/v-east-fps",
    "velocities/v-down-fps",
    "velocities/vt-fps",
    "flight-path/psi-gt-rad",
    "attitude/psi-rad",
    "attitude/phi-rad",
    "attitude/theta-rad",
)
_POSE_PROPS = (
    "position/lat-geod-rad",
    "position/long-gc-rad",
    "position/h-sl-meters",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
)
_CHECK_PROPS = ("position/h-agl-ft", "velocities/vt-fps", "aero/alpha-rad", "gear/wow")
# What the ownship commands: a model must define these (JSBSim would create a missing one
# silently, and the aircraft would fly without its autopilot).
_AUTOPILOT_PROPS = (
    "ap/engage",
    "ap/course-cmd-rad",
    "ap/altitude-cmd-m",
    "ap/airspeed-cmd-mps",
    "ap/theta-trim-rad",
    *LIMIT_PROPERTIES.values(),
    ENGAGE_PROPERTY,
    EAST_PER_RAD_PROPERTY,
    MODE_PROPERTY,
    PASSED_TIME_PROPERTY,
    *SEGMENT_PROPERTIES,
    *GAIN_PROPERTIES,
)
_TRACK_PROPS = ("ap/guidance/cross-track-m", "ap/guidance/along-track-m")


def ned_to_geodetic(north_m: float, east_m: float) -> tuple[float, float]:
    """Flat-earth NED (m) about the reference point -> (latitude, longitude) in rad."""
    lat = north_m / M0_M
    n_lat = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return lat, east_m / (n_lat * math.cos(lat))


def geodetic_to_ned(lat_rad: float, lon_rad: float) -> tuple[float, float]:
    """(latitude, longitude) in rad -> flat-earth (north, east) in m about the reference."""
    n_lat = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat_rad) ** 2)
    return M0_M * lat_rad, n_lat * math.cos(lat_rad) * lon_rad


class OwnshipSnapshot(NamedTuple):
    """The ownship's state; NED metres and m/s, angles in rad (course, heading in [-pi, pi]).
    A NamedTuple: the loop reads one every guidance period, and a tuple is the cheapest
    immutable record to build."""

    time_s: float
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    airspeed_mps: float
    course_rad: float
    heading_rad: float
    roll_rad: float
    pitch_rad: float


_new_tuple = tuple.__new__
_sin, _cos, _sqrt = math.sin, math.cos, math.sqrt


def _closed() -> bool:
    raise RuntimeError("the ownship is closed")


def _node(pm: jsbsim.FGPropertyManager, name: str) -> jsbsim.FGPropertyNode:
    node = pm.get_node(name)
    if node is None:
        raise RuntimeError(f"JSBSim property {name} does not exist")
    return node


def _finite(source: str, field: str, values: tuple[float, ...], n: int) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise FlightParameterError(source, field, f"expected {n} numbers, got {values!r}") from exc
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise FlightParameterError(source, field, f"expected {n} finite numbers, got {values!r}")
    return out


class _Start(NamedTuple):
    """The Ownship's arguments, checked: NED metres and m/s, rad, s."""

    north: float
    east: float
    down: float
    heading: float
    airspeed: float
    wind: tuple[float, ...]
    seed: int
    turbulence: str | None
    aircraft: Aircraft
    data: AircraftData
    dt: float


def _checked(
    position_ned: tuple[float, float, float],
    heading_rad: float,
    airspeed_mps: float,
    seed: int,
    wind_ned: tuple[float, float, float],
    turbulence: str | None,
    data: AircraftData,
    dt_s: float,
) -> _Start:
    src = "Ownship"
    north, east, down = _finite(src, "position_ned", tuple(position_ned), 3)
    wind = _finite(src, "wind_ned", tuple(wind_ned), 3)
    (heading,) = _finite(src, "heading_rad", (heading_rad,), 1)
    (airspeed,) = _finite(src, "airspeed_mps", (airspeed_mps,), 1)
    (dt,) = _finite(src, "dt_s", (dt_s,), 1)
    envelope = data.envelope
    lo, hi = envelope.airspeed_mps
    if not lo <= airspeed <= hi:
        raise FlightParameterError(src, "airspeed_mps", f"{airspeed} is outside {lo:g}..{hi:g} m/s")
    if -down < envelope.min_altitude_m:
        raise FlightParameterError(
            src, "position_ned", f"altitude {-down} m is below {envelope.min_altitude_m:g} m"
        )
    if not 0.0 < dt <= 0.05:
        raise FlightParameterError(src, "dt_s", f"{dt} is outside (0, 0.05] s")
    if turbulence is not None and turbulence not in TURBULENCE_LEVELS:
        raise FlightParameterError(
            src,
            "turbulence",
            f"{turbulence!r} is not None or one of {sorted(TURBULENCE_LEVELS)}",
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise FlightParameterError(src, "seed", f"expected an integer, got {seed!r}")
    model = Aircraft(data.model, data.xml)
    return _Start(
        north, east, down, heading, airspeed, wind, int(seed), turbulence, model, data, dt
    )


def _load(aircraft: Aircraft, dt_s: float, flight: FlightSettings) -> jsbsim.FGFDMExec:
    """A JSBSim executive with the model loaded (its systems from the aircraft folder's
    Systems/, which JSBSim searches first, the systems path pointing there too), quiet,
    stepping dt_s with the integrators of `flight`; refuses a model without the autopilot's
    inputs."""
    folder = aircraft.path.parent
    jsbsim.FGJSBBase().debug_lvl = 0  # no start-up banner on stdout
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(folder.parent))
    fdm.set_engine_path(str(folder / "Engines"))
    fdm.set_systems_path(str(folder / SYSTEMS))
    # Before the model: each FCS component (filters, PIDs, servos) takes its step at load.
    fdm.set_dt(dt_s)
    try:
        loaded = fdm.load_model(aircraft.model)
    except jsbsim.BaseError as exc:  # XML that does not parse
        problem = " ".join(str(exc).split())
        raise aircraft.error("", f"JSBSim could not load it: {problem}") from exc
    if not loaded:
        raise aircraft.error("", "JSBSim could not load it (see its messages on stderr)")
    pm = fdm.get_property_manager()
    for prop in _AUTOPILOT_PROPS:
        if pm.get_node(prop) is None:
            raise aircraft.error(prop, "not defined: the ownship commands its autopilot there")
    for prop, value in flight.properties().items():
        fdm[prop] = value
    return fdm


class Ownship:
    """An aircraft in JSBSim, trimmed in straight and level flight, flown by its autopilot.

    ``position_ned`` is relative to the reference point (down = -altitude), ``heading_rad``
    the initial true heading, ``airspeed_mps`` the trim true airspeed. ``seed`` goes to
    JSBSim's random seeds (turbulence). ``wind_ned`` is the air-mass velocity (m/s, NED).
    ``aircraft`` is an aircraft folder's data (aircraft.data.AircraftData), or a shipped name
    or a folder's path to load it from: its envelope bounds the start, its limits are written
    into the autopilot (aircraft.data.LIMIT_PROPERTIES), its stall airspeed and alpha are the
    divergence floors; the trim reads what it needs from the model (harness.flight.trim).
    JSBSim steps ``dt_s`` (None: the aircraft's [flight] rate) with the aircraft's [flight]
    integrators.
    Raises ``FlightParameterError`` (an ``InputError``) on bad arguments,
    ``aircraft.data.AircraftFileError`` on a folder that cannot be loaded,
    ``AircraftDataError`` when the model lacks what the trim or the autopilot needs,
    ``TrimFailed`` when no trim exists.
    """

    def __init__(
        self,
        position_ned: tuple[float, float, float],
        heading_rad: float,
        airspeed_mps: float,
        seed: int = 0,
        wind_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
        turbulence: str | None = None,
        aircraft: AircraftData | str | os.PathLike[str] = "aerosonde",
        dt_s: float | None = None,
    ) -> None:
        data = aircraft if isinstance(aircraft, AircraftData) else load_aircraft(aircraft)
        if dt_s is None:
            dt_s = data.flight.dt_s
        start = _checked(
            position_ned,
            heading_rad,
            airspeed_mps,
            seed,
            wind_ned,
            turbulence,
            data,
            dt_s,
        )
        self.aircraft = data
        self._stall_mps = data.envelope.stall_airspeed_mps
        self._stall_alpha = data.envelope.stall_alpha_rad
        self.dt_s = start.dt
        self._fdm = _load(start.aircraft, start.dt, data.flight)
        self._seed(start.seed)
        self._ground_velocity_fps = self._set_initial_conditions(start)
        self._set_targets(start)
        self.trim: TrimPoint = trim_level_flight(
            self._fdm, start.airspeed, self._ground_velocity_fps, start.aircraft
        )
        self._bind_properties()
        self._engage(start)
        self._start_clock(start.dt)

    # -- start-up steps ---------------------------------------------------------------------
    def _seed(self, seed: int) -> None:
        # JSBSim's generators map seed 0 to 1 (minstd): shift so that every seed is distinct
        seed_value = seed % 2_147_483_646 + 1
        self._fdm["simulation/randomseed"] = seed_value
        self._fdm["atmosphere/randomseed"] = seed_value

    def _set_initial_conditions(self, start: _Start) -> tuple[float, float, float]:
        """Position, heading, horizontal wind; returns the ground velocity (ft/s, NED)."""
        fdm = self._fdm
        lat, lon = ned_to_geodetic(start.north, start.east)
        fdm["ic/lat-geod-rad"] = lat
        fdm["ic/long-gc-rad"] = lon
        fdm["ic/h-sl-ft"] = -start.down / FT
        fdm["ic/terrain-elevation-ft"] = 0.0
        # run_ic() sets JSBSim's wind from the initial conditions (horizontal only: the
        # direction is where the air goes); the vertical wind is applied after the trim.
        wn, we, _ = start.wind
        fdm["ic/vw-mag-fps"] = math.hypot(wn, we) / FT
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))
        fdm["ic/psi-true-rad"] = start.heading
        fdm["ic/phi-rad"] = 0.0
        # Level flight through the air mass: the ground velocity is the air velocity (the
        # airspeed along the heading) plus the wind; the trim sets pitch = alpha.
        return (
            (start.airspeed * math.cos(start.heading) + wn) / FT,
            (start.airspeed * math.sin(start.heading) + we) / FT,
            0.0,
        )

    def _set_targets(self, start: _Start) -> None:
        """The autopilot's targets, set before the trim so that its filters start quiet."""
        fdm = self._fdm
        vn, ve, _ = self._ground_velocity_fps
        fdm["ap/course-cmd-rad"] = math.atan2(ve, vn)
        fdm["ap/altitude-cmd-m"] = -start.down
        fdm["ap/airspeed-cmd-mps"] = start.airspeed
        for prop, value in start.data.limits.properties().items():
            fdm[prop] = value

    def _bind_properties(self) -> None:
        """Cached property nodes for the state, the divergence checks and the commands."""
        pm = self._fdm.get_property_manager()
        self._state_nodes = [_node(pm, p) for p in _STATE_PROPS]
        self._check_nodes = [_node(pm, p) for p in _CHECK_PROPS]
        self._state_reads = [node.get_double_value for node in self._state_nodes]
        self._check_reads = [node.get_double_value for node in self._check_nodes]
        self._pose_reads = [self._state_reads[_STATE_PROPS.index(p)] for p in _POSE_PROPS]
        self._cmd_course = _node(pm, "ap/course-cmd-rad")
        self._cmd_altitude = _node(pm, "ap/altitude-cmd-m")
        self._cmd_airspeed = _node(pm, "ap/airspeed-cmd-mps")
        self._segment_sets = [_node(pm, p).set_double_value for p in SEGMENT_PROPERTIES]
        self._mode_node = _node(pm, MODE_PROPERTY)
        self._east_per_rad_node = _node(pm, EAST_PER_RAD_PROPERTY)
        self._passed_node = _node(pm, PASSED_TIME_PROPERTY)
        self.segment_passed_s = self._passed_node.get_double_value
        self._track_reads = [_node(pm, p).get_double_value for p in _TRACK_PROPS]

    def _engage(self, start: _Start) -> None:
        """From the trim: the autopilot on, the vertical wind and the turbulence in."""
        fdm = self._fdm
        fdm["ap/theta-trim-rad"] = self.trim.pitch_rad
        if start.turbulence is not None and start.wind[0] == start.wind[1] == 0.0:
            # JSBSim turns the turbulence by the wind's azimuth, which it takes from the
            # initial conditions' round-off when there is no wind: set it (to north: with
            # no horizontal wind JSBSim resets it so), before the vertical wind goes in.
            fdm["atmosphere/psiw-rad"] = 0.0
        fdm["atmosphere/wind-down-fps"] = start.wind[2] / FT
        fdm["ap/engage"] = 1.0
        if start.turbulence is not None:
            w20_kt, severity = TURBULENCE_LEVELS[start.turbulence]
            fdm["atmosphere/turb-type"] = 3
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_kt * KT / FT
            fdm["atmosphere/turbulence/milspec/severity"] = severity

    def _start_clock(self, dt_s: float) -> None:
        """`run()`'s step counting: whole JSBSim steps, a divergence check every ~0.1 s."""
        self._step = self._fdm.run
        self._steps_per_s = 1.0 / dt_s
        self._steps_pending = 0.0
        self._check_steps = max(1, round(CHECK_INTERVAL_S / dt_s))
        self._since_check = 0

    # -- flying -----------------------------------------------------------------------------
    def command(
        self,
        course_rad: float | None = None,
        altitude_m: float | None = None,
        airspeed_mps: float | None = None,
    ) -> None:
        """Set the autopilot targets; None keeps a target as it is.

        A non-finite target raises ``FlightParameterError``."""
        src = "Ownship.command"
        if course_rad is not None:
            if not math.isfinite(course_rad):
                raise FlightParameterError(src, "course_rad", f"{course_rad} is not finite")
            self._cmd_course.set_double_value(course_rad)
        if altitude_m is not None:
            if not math.isfinite(altitude_m):
                raise FlightParameterError(src, "altitude_m", f"{altitude_m} is not finite")
            self._cmd_altitude.set_double_value(altitude_m)
        if airspeed_mps is not None:
            if not math.isfinite(airspeed_mps):
                raise FlightParameterError(src, "airspeed_mps", f"{airspeed_mps} not finite")
            self._cmd_airspeed.set_double_value(airspeed_mps)

    def engage_guidance(self, gains: tuple[float, ...]) -> None:
        """Switch the autopilot's guidance channel on, with its settings (GAIN_PROPERTIES'
        order); from the next step it commands the course and altitude from the segment."""
        for prop, value in zip(GAIN_PROPERTIES, gains, strict=True):
            self._fdm[prop] = value
        self._fdm[ENGAGE_PROPERTY] = 1.0

    def set_segment(self, values: tuple[float, ...]) -> None:
        """The segment for the guidance channel to fly (SEGMENT_PROPERTIES' order), from its
        start: mode 0 (its line), not yet ended (`segment_passed_s()` is -1 until it ends)."""
        for put, value in zip(self._segment_sets, values, strict=True):
            put(value)
        # the channel's east coordinate: longitude times N(lat) cos(lat) here (at lat 0 it
        # changes by a relative 1e-6 over 10 km north)
        lat = self._state_reads[1]()
        self._east_per_rad_node.set_double_value(
            WGS84_A_M / _sqrt(1.0 - WGS84_E2 * _sin(lat) ** 2) * _cos(lat)
        )
        self._mode_node.set_double_value(0.0)
        self._passed_node.set_double_value(-1.0)

    def guidance_figures(self) -> tuple[int, float, float]:
        """The guidance channel's mode (0 line, 1 fillet, 2 ended), cross- and along-track
        position (m) relative to the line it flies."""
        cross, along = map(call, self._track_reads)
        return round(self._mode_node.get_double_value()), cross, along

    def run(self, seconds: float) -> None:
        """Advance by ``seconds`` (whole JSBSim steps; fractions carry to the next call).

        Checks for divergence every ~0.1 s of simulated time (counted across calls) and at
        the end of a call that reaches it; raises ``Diverged`` then, and ("nan") at the first
        step that JSBSim's ``run()`` reports as terminated.
        """
        pending = self._steps_pending + seconds * self._steps_per_s
        n = int(pending + 1e-6)
        self._steps_pending = pending - n
        step = self._step
        block = self._check_steps
        due = block - self._since_check
        # The steps are called from C (starmap), all() stopping at the first False return.
        while n >= due:
            if not all(starmap(step, repeat((), due))):
                self._terminated()
            n -= due
            due = block
            self._check()
        if n and not all(starmap(step, repeat((), n))):
            self._terminated()
        self._since_check = block - due + n

    def _terminated(self) -> None:
        # FGFDMExec::Run() returns False once JSBSim terminates the run (simulation/terminate)
        raise Diverged("nan", "JSBSim terminated the run", self._time())

    def _check(self) -> None:
        h_agl_ft, vt_fps, alpha, wow = map(call, self._check_reads)
        if not (math.isfinite(h_agl_ft) and math.isfinite(vt_fps) and math.isfinite(alpha)):
            raise Diverged("nan", "non-finite state", self._time())
        if wow > 0.0 or h_agl_ft * FT < GROUND_FLOOR_M:
            raise Diverged("ground", f"height {h_agl_ft * FT:.1f} m", self._time())
        if vt_fps * FT < self._stall_mps or alpha > self._stall_alpha:
            raise Diverged(
                "stall", f"airspeed {vt_fps * FT:.1f} m/s, alpha {alpha:.2f} rad", self._time()
            )

    def _time(self) -> float:
        return self._state_nodes[0].get_double_value()

    @property
    def state(self) -> OwnshipSnapshot:
        """The current state, read from cached property nodes."""
        t, lat, lon, h, vn, ve, vd, vt, chi, psi, phi, theta = map(call, self._state_reads)
        n_lat = WGS84_A_M / _sqrt(1.0 - WGS84_E2 * _sin(lat) ** 2)
        if chi > math.pi:
            chi -= 2.0 * math.pi
        if psi > math.pi:
            psi -= 2.0 * math.pi
        # tuple.__new__ rather than the NamedTuple's own __new__ (a Python call): same fields
        return _new_tuple(
            OwnshipSnapshot,
            (
                t,
                (M0_M * lat, n_lat * _cos(lat) * lon, -h),  # position_ned
                (vn * FT, ve * FT, vd * FT),  # velocity_ned
                vt * FT,  # airspeed_mps
                chi,  # course_rad
                psi,  # heading_rad
                phi,  # roll_rad
                theta,  # pitch_rad
            ),
        )

    def pose(self) -> tuple[float, float, float, float, float, float]:
        """(north, east, down, roll, pitch, heading): what the closed loop records at 10 Hz,
        half the reads of `state` (heading in [-pi, pi])."""
        lat, lon, h, phi, theta, psi = map(call, self._pose_reads)
        n_lat = WGS84_A_M / _sqrt(1.0 - WGS84_E2 * _sin(lat) ** 2)
        if psi > math.pi:
            psi -= 2.0 * math.pi
        return (M0_M * lat, n_lat * _cos(lat) * lon, -h, phi, theta, psi)

    def get(self, prop: str) -> float:
        """Any JSBSim property (for diagnostics and tests)."""
        return float(self._fdm[prop])

    def set(self, prop: str, value: float) -> None:
        """Set any JSBSim property (for diagnostics and tests)."""
        self._fdm[prop] = float(value)

    def close(self) -> None:
        """Release the JSBSim executive."""
        self._state_nodes = []
        self._check_nodes = []
        self._state_reads = []
        self._check_reads = []
        self._pose_reads = []
        self._segment_sets = []
        self._track_reads = []
        self._step = _closed
        self._fdm = None  # type: ignore[assignment]

    def __enter__(self) -> Ownship:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
