"""Nominal geometry: each intruder against the ownship flying its mission (no avoidance).

The figures are computed by `encounters.motion.closest_pass`, which `Encounter.geometry_columns`
uses too (so that the types need no import of this module).
"""

from __future__ import annotations

from encounters.motion import Pass, closest_pass
from encounters.types import Encounter, Geometry


class NominalPass(Pass):
    """One intruder's nominal closest approach (by horizontal range) within the duration: the
    figures of `encounters.motion.Pass` and the `Geometry` they give."""

    def geometry(self) -> Geometry:
        return Geometry(self.t_cpa_s, self.hmd_m, self.vmd_m, self.approach_angle_deg)


def nominal_pass(encounter: Encounter, index: int, step_s: float = 0.05) -> NominalPass:
    """Closest approach of intruders[index] to the nominal ownship, on a step_s grid refined
    to 1e-3 s around the horizontal minimum."""
    nmac = (encounter.nmac.horizontal_m, encounter.nmac.vertical_m)
    figures = closest_pass(
        encounter.ownship,
        encounter.intruders[index],
        encounter.environment.wind_ned,
        encounter.duration_s,
        nmac,
        step_s,
    )
    return NominalPass(*figures)


def geometry_columns(encounter: Encounter) -> dict[str, object]:
    """The encounter's columns for result rows (`Encounter.geometry_columns`)."""
    return encounter.geometry_columns()
