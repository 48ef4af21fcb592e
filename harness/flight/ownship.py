"""The JSBSim ownship: the Aerosonde model flown by its autopilot (system XML) at 120 Hz.

Frames: NED metres relative to a fixed reference point at latitude 0, longitude 0, sea level
("Null Island"). At the equator meridians are parallel to first order, so the flat-earth
mapping north = M0 lat, east = N(lat) cos(lat) lon (WGS84 radii) agrees with JSBSim's local
velocities to ~1e-6 of the distance (< 0.1 m over 10 km). down = -altitude above sea level.

Autopilot command properties (aircraft/systems/aerosonde_autopilot.xml):
``ap/course-cmd-rad`` (course over ground), ``ap/altitude-cmd-m`` (above sea level),
``ap/airspeed-cmd-mps`` (true airspeed); ``ap/engage`` switches the autopilot on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jsbsim
import numpy as np

from aircraft import AIRCRAFT_DIR
from encounters.errors import InputError
from encounters.validation import OWNSHIP_AIRSPEED_MPS, OWNSHIP_MIN_ALTITUDE_M
from harness.flight.errors import Diverged, TrimFailed

FT = 0.3048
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
STALL_AIRSPEED_MPS = 12.0  # below this the Aerosonde is stalled (1 g stall ~10.6 m/s)
STALL_ALPHA_RAD = 0.42  # the lift curve peaks at ~0.44 rad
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
_CHECK_PROPS = ("position/h-agl-ft", "velocities/vt-fps", "aero/alpha-rad", "gear/wow")
_TRIM_CONTROLS = (
    "fcs/elevator-cmd-norm",
    "fcs/throttle-cmd-norm",
    "fcs/aileron-cmd-norm",
    "fcs/rudder-cmd-norm",
)
_TRIM_RESIDUALS = (
    "accelerations/udot-ft_sec2",
    "accelerations/wdot-ft_sec2",
    "accelerations/qdot-rad_sec2",
    "accelerations/pdot-rad_sec2",
    "accelerations/rdot-rad_sec2",
)
_TRIM_TOLERANCE = np.array([1e-3, 1e-3, 1e-4, 1e-4, 1e-4])


def ned_to_geodetic(north_m: float, east_m: float) -> tuple[float, float]:
    """Flat-earth NED (m) about the reference point -> (latitude, longitude) in rad."""
    lat = north_m / M0_M
    n_lat = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return lat, east_m / (n_lat * math.cos(lat))


def geodetic_to_ned(lat_rad: float, lon_rad: float) -> tuple[float, float]:
    """(latitude, longitude) in rad -> flat-earth (north, east) in m about the reference."""
    n_lat = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat_rad) ** 2)
    return M0_M * lat_rad, n_lat * math.cos(lat_rad) * lon_rad


@dataclass(frozen=True)
class OwnshipSnapshot:
    """The ownship's state; NED metres and m/s, angles in rad (course, heading in [-pi, pi])."""

    time_s: float
    position_ned: tuple[float, float, float]
    velocity_ned: tuple[float, float, float]
    airspeed_mps: float
    course_rad: float
    heading_rad: float
    roll_rad: float
    pitch_rad: float


@dataclass(frozen=True)
class TrimPoint:
    """The trimmed straight-and-level state the ownship started from."""

    airspeed_mps: float
    alpha_rad: float
    pitch_rad: float
    throttle_norm: float
    elevator_rad: float
    aileron_rad: float
    rudder_rad: float


_new_object = object.__new__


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
        raise InputError(source, field, f"expected {n} numbers, got {values!r}") from exc
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise InputError(source, field, f"expected {n} finite numbers, got {values!r}")
    return out


class Ownship:
    """The Aerosonde in JSBSim, trimmed in straight and level flight, flown by its autopilot.

    ``position_ned`` is relative to the reference point (down = -altitude), ``heading_rad``
    the initial true heading, ``airspeed_mps`` the trim true airspeed. ``seed`` goes to
    JSBSim's random seeds (turbulence). ``wind_ned`` is the air-mass velocity (m/s, NED).
    Raises ``TrimFailed`` when no trim exists, ``InputError`` on bad arguments.
    """

    def __init__(
        self,
        position_ned: tuple[float, float, float],
        heading_rad: float,
        airspeed_mps: float,
        seed: int = 0,
        wind_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
        turbulence: str | None = None,
        model: str = "aerosonde",
        dt_s: float = 1.0 / 120.0,
    ) -> None:
        src = "Ownship"
        north, east, down = _finite(src, "position_ned", tuple(position_ned), 3)
        wind = _finite(src, "wind_ned", tuple(wind_ned), 3)
        (heading,) = _finite(src, "heading_rad", (heading_rad,), 1)
        (airspeed,) = _finite(src, "airspeed_mps", (airspeed_mps,), 1)
        (dt,) = _finite(src, "dt_s", (dt_s,), 1)
        lo, hi = OWNSHIP_AIRSPEED_MPS
        if not lo <= airspeed <= hi:
            raise InputError(src, "airspeed_mps", f"{airspeed} is outside {lo:g}..{hi:g} m/s")
        if -down < OWNSHIP_MIN_ALTITUDE_M:
            raise InputError(
                src, "position_ned", f"altitude {-down} m is below {OWNSHIP_MIN_ALTITUDE_M:g} m"
            )
        if not 0.0 < dt <= 0.05:
            raise InputError(src, "dt_s", f"{dt} is outside (0, 0.05] s")
        if turbulence is not None and turbulence not in TURBULENCE_LEVELS:
            raise InputError(
                src,
                "turbulence",
                f"{turbulence!r} is not None or one of {sorted(TURBULENCE_LEVELS)}",
            )
        if not (AIRCRAFT_DIR / model / f"{model}.xml").is_file():
            raise InputError(src, "model", f"no model {model!r} in {AIRCRAFT_DIR}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise InputError(src, "seed", f"expected an integer, got {seed!r}")

        self.dt_s = dt
        jsbsim.FGJSBBase().debug_lvl = 0  # no start-up banner on stdout
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(AIRCRAFT_DIR))
        fdm.set_engine_path(str(AIRCRAFT_DIR / "engine"))
        fdm.set_systems_path(str(AIRCRAFT_DIR / "systems"))
        if not fdm.load_model(model):
            raise InputError(src, "model", f"JSBSim could not load {model!r}")
        fdm.set_dt(dt)
        self._fdm = fdm
        # JSBSim's generators map seed 0 to 1 (minstd): shift so that every seed is distinct
        seed_value = int(seed) % 2_147_483_646 + 1
        fdm["simulation/randomseed"] = seed_value
        fdm["atmosphere/randomseed"] = seed_value

        lat, lon = ned_to_geodetic(north, east)
        fdm["ic/lat-geod-rad"] = lat
        fdm["ic/long-gc-rad"] = lon
        fdm["ic/h-sl-ft"] = -down / FT
        fdm["ic/terrain-elevation-ft"] = 0.0
        # run_ic() sets JSBSim's wind from the initial conditions (horizontal only: the
        # direction is where the air goes); the vertical wind is applied after the trim.
        fdm["ic/vw-mag-fps"] = math.hypot(wind[0], wind[1]) / FT
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(wind[1], wind[0]))
        # Level flight through the air mass: the ground velocity is the air velocity (the
        # airspeed along the heading) plus the wind; the trim sets pitch = alpha.
        self._ground_velocity_fps = (
            (airspeed * math.cos(heading) + wind[0]) / FT,
            (airspeed * math.sin(heading) + wind[1]) / FT,
            0.0,
        )
        fdm["ic/psi-true-rad"] = heading
        fdm["ic/phi-rad"] = 0.0
        # the autopilot's targets are set before the trim, so that its filters start quiet
        fdm["ap/course-cmd-rad"] = math.atan2(
            self._ground_velocity_fps[1], self._ground_velocity_fps[0]
        )
        fdm["ap/altitude-cmd-m"] = -down
        fdm["ap/airspeed-cmd-mps"] = airspeed
        self.trim = self._trim(airspeed)

        pm = fdm.get_property_manager()
        self._state_nodes = [_node(pm, p) for p in _STATE_PROPS]
        self._check_nodes = [_node(pm, p) for p in _CHECK_PROPS]
        self._state_reads = [node.get_double_value for node in self._state_nodes]
        self._check_reads = [node.get_double_value for node in self._check_nodes]
        self._cmd_course = _node(pm, "ap/course-cmd-rad")
        self._cmd_altitude = _node(pm, "ap/altitude-cmd-m")
        self._cmd_airspeed = _node(pm, "ap/airspeed-cmd-mps")
        fdm["ap/theta-trim-rad"] = self.trim.pitch_rad
        fdm["atmosphere/wind-down-fps"] = wind[2] / FT
        fdm["ap/engage"] = 1.0
        if turbulence is not None:
            w20_kt, severity = TURBULENCE_LEVELS[turbulence]
            fdm["atmosphere/turb-type"] = 3
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_kt * KT / FT
            fdm["atmosphere/turbulence/milspec/severity"] = severity
        self._step = fdm.run
        self._steps_per_s = 1.0 / dt
        self._steps_pending = 0.0
        self._check_steps = max(1, round(CHECK_INTERVAL_S / dt))
        self._since_check = 0

    # -- trim -------------------------------------------------------------------------------
    def _trim(self, airspeed_mps: float) -> TrimPoint:
        """Newton iteration on alpha and the four controls for zero body accelerations.

        JSBSim's own trim cannot start the electric propeller from rest (its engine loop
        steps 0.5 s), so the propeller is spun up here, then kept at its steady state.
        """
        fdm = self._fdm
        prop = fdm.get_propulsion()
        q_s = 0.5 * fdm["atmosphere/rho-slugs_ft3"] * 515.379 * airspeed_mps**2 * 0.55
        cl = 11.0 * 9.80665 / q_s
        alpha0 = (cl - 0.23) / 5.61
        x = np.array([alpha0, (0.0135 - 2.74 * alpha0) / 0.99 / 0.7854, 0.3, 0.0, 0.0])

        vn, ve, vd = self._ground_velocity_fps

        def apply(v: np.ndarray) -> None:
            fdm["ic/theta-rad"] = float(v[0])
            fdm["ic/vn-fps"] = vn
            fdm["ic/ve-fps"] = ve
            fdm["ic/vd-fps"] = vd
            for name, value in zip(_TRIM_CONTROLS, v[1:], strict=True):
                fdm[name] = float(value)

        def residual(v: np.ndarray) -> np.ndarray:
            apply(v)
            fdm.run_ic()
            prop.get_steady_state()
            fdm.run_ic()
            return np.array([fdm[name] for name in _TRIM_RESIDUALS])

        # Spin the propeller up gently: from rest the engine loop overshoots.
        apply(x)
        for throttle in (0.002, 0.01, 0.03, 0.1, x[2]):
            fdm["fcs/throttle-cmd-norm"] = throttle
            fdm.run_ic()
            prop.get_steady_state()

        steps = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1e-4])
        r = residual(x)
        for _ in range(20):
            if np.all(np.abs(r) < _TRIM_TOLERANCE):
                break
            jac = np.empty((5, 5))
            for j in range(5):
                xp = x.copy()
                xp[j] += steps[j]
                jac[:, j] = (residual(xp) - r) / steps[j]
            try:
                dx = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError as exc:
                raise TrimFailed(f"singular trim Jacobian at {airspeed_mps} m/s") from exc
            x = x + np.clip(dx, -0.1, 0.1)
            r = residual(x)
        if not np.all(np.abs(r) < _TRIM_TOLERANCE) or not np.all(np.isfinite(r)):
            raise TrimFailed(f"no trim at {airspeed_mps} m/s: residuals {r.tolist()}")
        if not (0.0 <= x[2] <= 1.0 and np.all(np.abs(x[[1, 3, 4]]) <= 1.0)):
            raise TrimFailed(f"trim at {airspeed_mps} m/s needs controls beyond limits: {x}")
        return TrimPoint(
            airspeed_mps=fdm["velocities/vt-fps"] * FT,
            alpha_rad=fdm["aero/alpha-rad"],
            pitch_rad=fdm["attitude/theta-rad"],
            throttle_norm=float(x[2]),
            elevator_rad=fdm["fcs/elevator-pos-rad"],
            aileron_rad=fdm["fcs/aileron-pos-rad"],
            rudder_rad=fdm["fcs/rudder-pos-rad"],
        )

    # -- flying -----------------------------------------------------------------------------
    def command(
        self,
        course_rad: float | None = None,
        altitude_m: float | None = None,
        airspeed_mps: float | None = None,
    ) -> None:
        """Set the autopilot targets; None keeps a target as it is. NaN raises InputError."""
        if course_rad is not None:
            if not math.isfinite(course_rad):
                raise InputError("Ownship.command", "course_rad", f"{course_rad} is not finite")
            self._cmd_course.set_double_value(course_rad)
        if altitude_m is not None:
            if not math.isfinite(altitude_m):
                raise InputError("Ownship.command", "altitude_m", f"{altitude_m} is not finite")
            self._cmd_altitude.set_double_value(altitude_m)
        if airspeed_mps is not None:
            if not math.isfinite(airspeed_mps):
                raise InputError("Ownship.command", "airspeed_mps", f"{airspeed_mps} not finite")
            self._cmd_airspeed.set_double_value(airspeed_mps)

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
        while n >= due:
            for _ in range(due):
                if not step():
                    self._terminated()
            n -= due
            due = block
            self._check()
        for _ in range(n):
            if not step():
                self._terminated()
        self._since_check = block - due + n

    def _terminated(self) -> None:
        # FGFDMExec::Run() returns False once JSBSim terminates the run (simulation/terminate)
        raise Diverged("nan", "JSBSim terminated the run", self._time())

    def _check(self) -> None:
        h_agl_ft, vt_fps, alpha, wow = [read() for read in self._check_reads]
        if not (math.isfinite(h_agl_ft) and math.isfinite(vt_fps) and math.isfinite(alpha)):
            raise Diverged("nan", "non-finite state", self._time())
        if wow > 0.0 or h_agl_ft * FT < GROUND_FLOOR_M:
            raise Diverged("ground", f"height {h_agl_ft * FT:.1f} m", self._time())
        if vt_fps * FT < STALL_AIRSPEED_MPS or alpha > STALL_ALPHA_RAD:
            raise Diverged(
                "stall", f"airspeed {vt_fps * FT:.1f} m/s, alpha {alpha:.2f} rad", self._time()
            )

    def _time(self) -> float:
        return self._state_nodes[0].get_double_value()

    @property
    def state(self) -> OwnshipSnapshot:
        """The current state, read from cached property nodes."""
        t, lat, lon, h, vn, ve, vd, vt, chi, psi, phi, theta = [
            read() for read in self._state_reads
        ]
        n_lat = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
        if chi > math.pi:
            chi -= 2.0 * math.pi
        if psi > math.pi:
            psi -= 2.0 * math.pi
        # Built without the frozen dataclass __init__ (2x faster; the guidance rate reads it)
        snap = _new_object(OwnshipSnapshot)
        snap.__dict__.update(
            time_s=t,
            position_ned=(M0_M * lat, n_lat * math.cos(lat) * lon, -h),
            velocity_ned=(vn * FT, ve * FT, vd * FT),
            airspeed_mps=vt * FT,
            course_rad=chi,
            heading_rad=psi,
            roll_rad=phi,
            pitch_rad=theta,
        )
        return snap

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
        self._step = _closed
        self._fdm = None  # type: ignore[assignment]

    def __enter__(self) -> Ownship:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
