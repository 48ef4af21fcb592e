"""What makes an encounter impossible, as one InputError naming the field (file key names).

Waypoints must be at least MIN_SPACING_TURN_RADII turn radii apart (horizontally, the start
position counting as the first point): the radius is V^2 / (g tan 30 deg), a coordinated turn
at a 30 deg bank at the highest ground speed V = airspeed + wind speed. At 22 m/s in calm air
that is 85.4 m, so 170.9 m between points.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from encounters.errors import InputError
from encounters.types import (
    INTRUDER_CLASSES,
    TURBULENCE_LEVELS,
    Encounter,
    Geometry,
    IntruderSpec,
    Maneuver,
    OwnshipSpec,
    Volume,
)

G_MPS2 = 9.80665
BANK_RAD = math.radians(30.0)
MIN_SPACING_TURN_RADII = 2.0
MIN_TURN_RATE_RAD_S = 1e-4


def turn_radius_m(speed_mps: float, bank_rad: float = BANK_RAD) -> float:
    return speed_mps * speed_mps / (G_MPS2 * math.tan(bank_rad))


class _Checker:
    def __init__(self, source: str) -> None:
        self.source = source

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


def validate(encounter: Encounter, source: str = "<encounter>") -> None:
    """Raise InputError(source, field, problem) for the first thing wrong with encounter."""
    c = _Checker(source)
    if not isinstance(encounter.id, str) or not encounter.id.strip():
        raise c.fail("id", "must be a non-empty string")
    c.positive("duration_s", encounter.duration_s)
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
    if encounter.geometry is not None:
        _geometry(c, "geometry", encounter.geometry, encounter.duration_s)
    wind_h = math.hypot(env.wind_ned[0], env.wind_ned[1])
    _ownship(c, encounter.ownship, wind_h)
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
                f"{path}.position_ned_m",
                f"starts inside the collision volume (horizontal {h:.1f} m < "
                f"{encounter.nmac.horizontal_m} m, vertical {abs(v):.1f} m < "
                f"{encounter.nmac.vertical_m} m)",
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


def _ownship(c: _Checker, own: OwnshipSpec, wind_h_mps: float) -> None:
    c.vec3("ownship.position_ned_m", own.position_ned)
    c.finite("ownship.heading_deg", own.heading_rad)
    c.positive("ownship.airspeed_mps", own.airspeed_mps)
    if wind_h_mps >= own.airspeed_mps:
        raise c.fail(
            "environment.wind_ned_mps",
            f"wind speed {wind_h_mps:.1f} m/s is not below the airspeed {own.airspeed_mps} m/s",
        )
    if len(own.waypoints_ned) == 0:
        raise c.fail("ownship.waypoints_ned_m", "empty mission: give at least one waypoint")
    min_gap = MIN_SPACING_TURN_RADII * turn_radius_m(own.airspeed_mps + wind_h_mps)
    prev = own.position_ned
    for i, wp in enumerate(own.waypoints_ned):
        field = f"ownship.waypoints_ned_m[{i}]"
        c.vec3(field, wp)
        gap = math.hypot(wp[0] - prev[0], wp[1] - prev[1])
        if gap < min_gap:
            what = "the start position" if i == 0 else f"waypoint {i - 1}"
            raise c.fail(
                field,
                f"{gap:.1f} m from {what}, closer than a turn can fly ({min_gap:.1f} m = 2 turn "
                f"radii at {own.airspeed_mps + wind_h_mps:.1f} m/s and a 30 deg bank)",
            )
        prev = wp


def _intruder(c: _Checker, path: str, intr: IntruderSpec, duration_s: float) -> None:
    if not isinstance(intr.id, str) or not intr.id.strip():
        raise c.fail(f"{path}.id", "must be a non-empty string")
    if intr.id == "ownship":
        raise c.fail(f"{path}.id", "'ownship' is reserved")
    if intr.intruder_class not in INTRUDER_CLASSES:
        raise c.fail(
            f"{path}.class",
            f"unknown class {intr.intruder_class!r} (one of {', '.join(INTRUDER_CLASSES)})",
        )
    c.vec3(f"{path}.position_ned_m", intr.position_ned)
    c.finite(f"{path}.heading_deg", intr.heading_rad)
    c.positive(f"{path}.speed_mps", intr.speed_mps)
    c.finite(f"{path}.vertical_rate_mps", intr.vertical_rate_mps)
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
            c.finite(f"{path}.{rate_name}", rate)
            if abs(rate) < MIN_TURN_RATE_RAD_S:
                raise c.fail(f"{path}.{rate_name}", "must be nonzero (> 0 right, < 0 left)")
        else:
            c.positive(f"{path}.{rate_name}", rate)
    if m.target_speed_mps is not None and m.target_speed_mps <= 0:
        raise c.fail(f"{path}.target_speed_mps", f"must be > 0, got {m.target_speed_mps}")
