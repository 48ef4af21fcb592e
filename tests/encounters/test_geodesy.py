"""encounters.geodesy: the one flat-earth mapping, both ways (the .daa reader's and the
export's)."""

from __future__ import annotations

import math

import numpy as np

from encounters.geodesy import lat_lon_deg, north_east_m, radii_m


def test_export_maps_back_what_the_reader_maps() -> None:
    lat0, lon0 = 45.5, -73.6
    north = np.array([-20_000.0, 0.0, 1234.5, 30_000.0])
    east = np.array([15_000.0, 0.0, -987.6, -30_000.0])
    lat, lon = lat_lon_deg(north, east, (lat0, lon0, 120.0))
    back_n, back_e = north_east_m(
        np.radians(lat), np.radians(lon), math.radians(lat0), math.radians(lon0)
    )
    np.testing.assert_allclose(back_n, north, atol=1e-6)
    np.testing.assert_allclose(back_e, east, atol=1e-6)


def test_the_radii_are_wgs84s() -> None:
    # At the equator the meridian radius is a (1 - e^2) and the prime vertical a; at the
    # pole both are a / sqrt(1 - e^2) (published: 6,335,439 m, 6,378,137 m, 6,399,594 m).
    m0, n0 = radii_m(0.0)
    assert round(m0) == 6_335_439 and n0 == 6_378_137.0
    m90, n90 = radii_m(math.pi / 2)
    assert round(m90) == round(n90) == 6_399_594
