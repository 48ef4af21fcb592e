"""Nominal geometry: each intruder against the ownship flying its mission (no avoidance)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from encounters.types import Encounter, Geometry, IntruderSpec, wrap_deg

VERTICAL_LEVEL_MPS = 0.5  # |vertical rate| below this at CPA counts as level


@dataclass(frozen=True)
class NominalPass:
    """One intruder's nominal closest approach (by horizontal range) within the duration."""

    t_cpa_s: float
    hmd_m: float
    vmd_m: float  # intruder altitude minus ownship altitude at t_cpa_s
    approach_angle_deg: float
    climb_rate_mps: float  # the intruder's, at t_cpa_s
    nmac: bool  # inside the NMAC volume at any time of the duration
    min_range_m: float  # smallest horizontal range at any time

    def geometry(self) -> Geometry:
        return Geometry(self.t_cpa_s, self.hmd_m, self.vmd_m, self.approach_angle_deg)


def nominal_pass(encounter: Encounter, index: int, step_s: float = 0.05) -> NominalPass:
    """Closest approach of intruders[index] to the nominal ownship, on a step_s grid refined
    to 1e-3 s around the horizontal minimum."""
    own, intr = encounter.ownship, encounter.intruders[index]
    wind = encounter.environment.wind_ned
    t = np.arange(0.0, encounter.duration_s + step_s / 2, step_s)
    po, _ = own.nominal_states_at(t, wind)
    pi, _ = intr.states_at(t)
    rel = pi - po
    horiz = np.hypot(rel[:, 0], rel[:, 1])
    vert = np.abs(rel[:, 2])
    nmac = bool(np.any((horiz < encounter.nmac.horizontal_m) & (vert < encounter.nmac.vertical_m)))
    j = int(np.argmin(horiz))
    lo, hi = max(0.0, t[j] - step_s), min(encounter.duration_s, t[j] + step_s)
    tf = np.linspace(lo, hi, 201)
    po_f, vo_f = own.nominal_states_at(tf, wind)
    pi_f, vi_f = intr.states_at(tf)
    rel_f = pi_f - po_f
    hf = np.hypot(rel_f[:, 0], rel_f[:, 1])
    m = int(np.argmin(hf))
    angle = math.degrees(math.atan2(vi_f[m, 1], vi_f[m, 0]) - math.atan2(vo_f[m, 1], vo_f[m, 0]))
    return NominalPass(
        t_cpa_s=float(tf[m]),
        hmd_m=float(hf[m]),
        vmd_m=float(-rel_f[m, 2]),
        approach_angle_deg=wrap_deg(angle),
        climb_rate_mps=float(-vi_f[m, 2]),
        nmac=nmac,
        min_range_m=float(min(horiz.min(), hf.min())),
    )


def vertical_label(climb_rate_mps: float) -> str:
    if climb_rate_mps > VERTICAL_LEVEL_MPS:
        return "climbing"
    if climb_rate_mps < -VERTICAL_LEVEL_MPS:
        return "descending"
    return "level"


def geometry_columns(encounter: Encounter) -> dict[str, object]:
    """geom_t_cpa_s, geom_hmd_m, geom_vmd_m, geom_approach_deg (NaN when scripted),
    intruder_class and geom_vertical of the primary intruder (intruders[0] when sampled, the
    nominally closest one when scripted), n_intruders, weight."""
    g = encounter.geometry
    primary: IntruderSpec | None = None
    climb = 0.0
    if not encounter.intruders:
        pass
    elif g is not None:
        primary = encounter.intruders[0]
        _, vel = primary.states_at([g.t_cpa_s])
        climb = float(-vel[0, 2])
    else:
        passes = [nominal_pass(encounter, i, step_s=0.5) for i in range(len(encounter.intruders))]
        best = min(range(len(passes)), key=lambda i: passes[i].min_range_m)
        primary, climb = encounter.intruders[best], passes[best].climb_rate_mps
    nan = math.nan
    return {
        "geom_t_cpa_s": g.t_cpa_s if g else nan,
        "geom_hmd_m": g.hmd_m if g else nan,
        "geom_vmd_m": g.vmd_m if g else nan,
        "geom_approach_deg": g.approach_angle_deg if g else nan,
        "intruder_class": primary.intruder_class if primary is not None else "none",
        "geom_vertical": vertical_label(climb),
        "n_intruders": len(encounter.intruders),
        "weight": encounter.weight,
    }
