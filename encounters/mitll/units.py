"""The file's units and their SI conversion: the one place MIT LL values become SI.

The models' variables (labels as the files spell them) and units: L altitude above ground
level, ft; v true airspeed, kt; \\dot v acceleration, kt/s; \\dot h vertical rate (climb
positive), ft/min; \\dot \\psi turn rate, deg/s (positive turns the heading clockwise seen from
above, as heading runs north to east). G (geographic domain) and A (airspace class) are
categorical: their value is the 1-based bin, with no unit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import pandas as pd

from encounters.errors import InputError

FT_M = 0.3048
KT_MPS = 1852.0 / 3600.0

ALTITUDE = "L"
SPEED = "v"
ACCELERATION = "\\dot v"
VERTICAL_RATE = "\\dot h"
TURN_RATE = "\\dot \\psi"


@dataclass(frozen=True)
class Unit:
    """A variable's unit in the file and its SI counterpart: si = value * to_si."""

    file_unit: str
    si_column: str
    si_unit: str
    to_si: float


UNITS: Mapping[str, Unit] = MappingProxyType(
    {
        ALTITUDE: Unit("ft", "altitude_m", "m", FT_M),
        SPEED: Unit("kt", "airspeed_mps", "m/s", KT_MPS),
        ACCELERATION: Unit("kt/s", "acceleration_mps2", "m/s^2", KT_MPS),
        VERTICAL_RATE: Unit("ft/min", "vertical_rate_mps", "m/s", FT_M / 60.0),
        TURN_RATE: Unit("deg/s", "turn_rate_rad_s", "rad/s", math.pi / 180.0),
    }
)
# Columns that pass through to_si unchanged: the time and the categorical variables.
PASS_THROUGH = frozenset({"t_s", "G", "A"})


def to_si(frame: pd.DataFrame, source: str = "MIT LL model") -> pd.DataFrame:
    """A sample or track frame in the file's units -> the same rows in SI, columns renamed
    to UNITS' si_column (altitude_m, airspeed_mps, ...); t_s, G and A unchanged."""
    out = {}
    for label in frame.columns:
        if label in PASS_THROUGH:
            out[str(label)] = frame[label]
        elif label in UNITS:
            unit = UNITS[str(label)]
            out[unit.si_column] = frame[label] * unit.to_si
        else:
            raise InputError(source, str(label), "no SI unit known for this variable")
    return pd.DataFrame(out, index=frame.index)
