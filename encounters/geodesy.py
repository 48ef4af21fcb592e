"""Flat-earth geodesy about a reference point, one approximation for every file format: the
WGS84 meridian and prime-vertical radii of curvature at the reference latitude (good to a few
metres over tens of km). The .daa reader maps latitude/longitude onto north/east with it, the
export maps north/east back.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

WGS84_A_M = 6378137.0  # semi-major axis
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


def radii_m(lat0_rad: float) -> tuple[float, float]:
    """(meridian, prime vertical) radii of curvature (m) at latitude lat0_rad."""
    w = 1.0 - WGS84_E2 * math.sin(lat0_rad) ** 2
    return WGS84_A_M * (1.0 - WGS84_E2) / w**1.5, WGS84_A_M / math.sqrt(w)


def north_east_m(
    lat_rad: NDArray[np.float64], lon_rad: NDArray[np.float64], lat0_rad: float, lon0_rad: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """North and east (m) of latitudes/longitudes (rad) about (lat0, lon0)."""
    m, n = radii_m(lat0_rad)
    return m * (lat_rad - lat0_rad), n * math.cos(lat0_rad) * (lon_rad - lon0_rad)


def lat_lon_deg(
    north_m: NDArray[np.float64], east_m: NDArray[np.float64], reference: tuple[float, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Latitudes and longitudes (deg) of north/east (m) about reference (latitude, longitude
    in deg, then anything): the inverse of `north_east_m`."""
    lat0 = math.radians(reference[0])
    m, n = radii_m(lat0)
    return (
        reference[0] + np.degrees(north_m / m),
        reference[1] + np.degrees(east_m / (n * math.cos(lat0))),
    )
