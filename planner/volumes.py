"""The cylinders the planners protect, in one place: what a flight avoids and what a report
states of it are read here.

A cylinder is a radius and a half-height: a point is inside when its horizontal distance is
under the radius and its vertical distance under the half-height (|dz| < half_height_m).

- The local-level planner's collision volume (E12, E13): radius ``d_s`` and full height
  ``h_s``, so the half-height is ``h_s / 2`` (planner.config.PlannerConfig).
- The local-level avoidance's fallback volumes: when a plan does not clear the planner's own,
  it plans again with the planner's config given each (d_s, h_s) pair in turn
  (`fallback_configs`), whose collision volumes are `fallback_cylinders`.
- A tactical resolver's protected volume: radius ``protected_horizontal_m`` and half-height
  ``protected_vertical_m`` (planner.resolution.ResolutionConfig).

The NMAC and well-clear volumes the metrics measure are each encounter's (encounters.types'
Volume: horizontal_m and vertical_m, a half-height too).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Protocol, Self, TypeVar


class _Planning(Protocol):
    @property
    def d_s(self) -> float: ...
    @property
    def h_s(self) -> float: ...


class _Protected(Protocol):
    @property
    def protected_horizontal_m(self) -> float: ...
    @property
    def protected_vertical_m(self) -> float: ...


@dataclass(frozen=True)
class Cylinder:
    """A volume about an aircraft: inside when horizontal < radius_m and |dz| < half_height_m."""

    radius_m: float
    half_height_m: float

    def to_dict(self) -> dict[str, float]:
        return {"radius_m": self.radius_m, "half_height_m": self.half_height_m}


def planning_cylinder(config: _Planning) -> Cylinder:
    """The local-level planner's collision volume: radius d_s, half-height h_s / 2."""
    return Cylinder(config.d_s, 0.5 * config.h_s)


class _Replaceable(_Planning, Protocol):
    def replace(self, **changes: Any) -> Self: ...


_C = TypeVar("_C", bound=_Replaceable)


def fallback_configs(config: _C, volumes_m: Sequence[tuple[float, float]]) -> tuple[_C, ...]:
    """The configs the local-level avoidance plans again with, in turn, when a plan does not
    clear config's volume: config with each (d_s, h_s) pair of volumes_m (metres)."""
    return tuple(config.replace(d_s=float(d), h_s=float(h)) for d, h in volumes_m)


def fallback_cylinders(volumes_m: Sequence[tuple[float, float]]) -> tuple[Cylinder, ...]:
    """The collision volumes of `fallback_configs`: each pair's planning cylinder (radius d_s,
    half-height h_s / 2)."""
    return tuple(
        planning_cylinder(SimpleNamespace(d_s=float(d), h_s=float(h))) for d, h in volumes_m
    )


def protected_cylinder(config: _Protected) -> Cylinder:
    """A resolver's protected volume: radius protected_horizontal_m, half-height
    protected_vertical_m."""
    return Cylinder(config.protected_horizontal_m, config.protected_vertical_m)


def settings_cylinder(settings: Mapping[str, Any]) -> tuple[str, Cylinder] | None:
    """("planning" | "protected", its cylinder) of a planner's or a resolver's settings as a
    manifest holds them (their to_dict keys), by the functions above; None for neither."""
    if "d_s" in settings and "h_s" in settings:
        return "planning", planning_cylinder(
            SimpleNamespace(d_s=float(settings["d_s"]), h_s=float(settings["h_s"]))
        )
    if "protected_horizontal_m" in settings and "protected_vertical_m" in settings:
        return "protected", protected_cylinder(
            SimpleNamespace(
                protected_horizontal_m=float(settings["protected_horizontal_m"]),
                protected_vertical_m=float(settings["protected_vertical_m"]),
            )
        )
    return None
