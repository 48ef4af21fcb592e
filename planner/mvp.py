"""Modified Voltage Potential resolution (Eby 1994), the default conflict resolution of TU
Delft's BlueSky simulator, flown as waypoints.

M. S. Eby, "A self-organizational approach for resolving air traffic conflicts", Lincoln
Laboratory Journal 7(2), 1994. For each intruder in conflict (straight-line motion entering
the protected volume within the look-ahead), the closest point of approach is predicted at
t_cpa; the miss vector m (intruder minus ownship there) is pushed out to the edge of the
protected volume by a change of the ownship's velocity along -m:

    dv_h = -(R - |m_h|) m_h / (|m_h| t_cpa)        (horizontally, R the protected radius)
    dv_z = -(H - |m_z|) sign(m_z) / t_cpa          (vertically, H the half-height)

summed over the intruders (Eby's superposition of the potentials). A miss vector of zero
length (an exact head-on) moves the ownship to its right. The ownship flies at its own
airspeed, so the new velocity v + dv gives a course (its direction) and a vertical rate
(clipped to the climb limit) flown to the altitude it reaches at the first CPA; each update
resolves again from the velocity flown, so the heading converges where one step falls short.

Vertically, v and the ownship's altitude are the commanded ones, not the measured: the
resolution being flown (its rate, until the altitude it aims at), else the mission leg's
profile (w_s -> w_f). A measured sag (an aircraft sinks a little in a turn) would otherwise be
extrapolated to the CPA as a descent, resolved from, flown, and measured again: a loop that
runs away to the climb limit.

`mode` resolves horizontally (the course alone: the ownship keeps its airspeed and its
mission's altitude), vertically, or both (the default here). BlueSky 1.1's default MVP is
horizontal only, in heading and speed; this one changes no speed.

    mvp = ModifiedVoltagePotential(ResolutionConfig(), mode="both")
    decision = mvp.update(time_s, ownship, tracks, w_s, w_f)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.avoidance import Decision, OwnshipMotion, Vec3
from planner.errors import PlannerInputError
from planner.resolution import FloatArray, ResolutionConfig, Resolver, conflicts
from planner.state import Track
from planner.volumes import protected_cylinder

MvpMode = Literal["both", "horizontal", "vertical"]
MVP_MODES: tuple[str, ...] = ("both", "horizontal", "vertical")


def mvp_velocity_change(
    rel: FloatArray,
    intr_vel: FloatArray,
    own_vel: FloatArray,
    course_rad: float,
    radius_m: float,
    half_height_m: float,
    look_ahead_s: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per intruder (rows of rel, intr_vel), the (horizontal (n, 2), vertical (n,)) velocity
    change that moves its CPA to the protected volume's edge (zero where it is outside), and
    the time it is resolved at (t_cpa within [1 s, look-ahead])."""
    u = intr_vel - own_vel
    speed2 = u[:, 0] ** 2 + u[:, 1] ** 2
    closing = -(rel[:, 0] * u[:, 0] + rel[:, 1] * u[:, 1])
    t_cpa = np.where(speed2 > 1e-9, closing / np.where(speed2 > 1e-9, speed2, 1.0), 0.0)
    t = np.clip(t_cpa, 1.0, look_ahead_s)  # an intruder close now: resolve within a second
    miss = rel + u * t[:, None]
    d = np.hypot(miss[:, 0], miss[:, 1])
    right = np.array([-math.sin(course_rad), math.cos(course_rad)])
    away = np.where(d[:, None] > 1e-3, -miss[:, :2] / np.maximum(d, 1e-3)[:, None], right)
    dv_h = away * (np.maximum(radius_m - d, 0.0) / t)[:, None]
    z = miss[:, 2]
    up_or_down = np.where(z > 0.0, -1.0, np.where(z < 0.0, 1.0, -1.0))  # NED; 0: climb
    dv_z = up_or_down * np.maximum(half_height_m - np.abs(z), 0.0) / t
    return dv_h, dv_z, t


class ModifiedVoltagePotential(Resolver):
    """MVP resolution at each update (planner.resolution.Resolver's cycle)."""

    name = "mvp"

    def __init__(self, config: ResolutionConfig | None = None, mode: str = "both") -> None:
        if mode not in MVP_MODES:
            raise PlannerInputError("mode", f"must be one of {MVP_MODES}, got {mode!r}")
        super().__init__(config)
        self.mode = mode
        self._time_s = 0.0
        self._leg: tuple[Vec3, Vec3] | None = None
        # the vertical resolution being flown: (since, down then, rate, down aimed at), NED
        self._flying: tuple[float, float, float, float] | None = None

    def update(
        self, time_s: float, ownship: OwnshipMotion, tracks: Sequence[Track], w_s: Vec3, w_f: Vec3
    ) -> Decision:
        self._time_s, self._leg = time_s, (w_s, w_f)
        decision = super().update(time_s, ownship, tracks, w_s, w_f)
        if decision.waypoints_ned is None:  # released: the mission's profile commands again
            self._flying = None
        return decision

    def commanded_vertical(self, position: FloatArray, speed_mps: float) -> tuple[float, float]:
        """(down, vertical rate) the ownship is commanded now, NED: the vertical resolution
        being flown (its rate until its altitude, then level), else the mission leg's profile
        at the ownship's projection on it (horizontal mode always: it commands no other), else
        (no leg known) level where it is."""
        if self._flying is not None and self.mode != "horizontal":
            since, down0, rate, aim = self._flying
            down = down0 + rate * (self._time_s - since)
            if rate == 0.0 or (down - aim) * rate >= 0.0:
                return aim, 0.0
            return down, rate
        if self._leg is None:
            return float(position[2]), 0.0
        w_s, w_f = (np.asarray(w, dtype=float) for w in self._leg)
        leg = w_f[:2] - w_s[:2]
        length2 = float(leg @ leg)
        if length2 < 1e-6:
            return float(w_f[2]), 0.0
        rho = float(np.clip((position[:2] - w_s[:2]) @ leg / length2, 0.0, 1.0))
        down = float(w_s[2] + rho * (w_f[2] - w_s[2]))
        if self._flying is None and self.mode != "horizontal":
            down = float(position[2])  # a first resolution starts where the ownship is
        rate = speed_mps * float(w_f[2] - w_s[2]) / math.sqrt(length2) if rho < 1.0 else 0.0
        return down, rate

    def resolve(
        self,
        position: FloatArray,
        own_vel: FloatArray,
        course_rad: float,
        rel: FloatArray,
        intr_vel: FloatArray,
        ahead: NDArray[np.bool_],
        back: FloatArray,
    ) -> tuple[float, float, bool]:
        cfg = self.config
        speed = math.hypot(own_vel[0], own_vel[1])
        down, rate_now = self.commanded_vertical(position, speed)
        if not ahead.any():  # a conflict only on the way back: fly on as now
            return course_rad, down, True
        # the ownship where it is commanded to be vertically, at the rate commanded
        vel = np.array([own_vel[0], own_vel[1], rate_now])
        rel_c = rel + np.array([0.0, 0.0, float(position[2]) - down])
        volume = protected_cylinder(cfg)
        dv_h, dv_z, t = mvp_velocity_change(
            rel_c[ahead],
            intr_vel[ahead],
            vel,
            course_rad,
            volume.radius_m,
            volume.half_height_m,
            cfg.look_ahead_s,
        )
        new = vel.copy()
        if self.mode != "vertical":
            new[:2] += dv_h.sum(axis=0)
        if self.mode != "horizontal":
            new[2] += float(dv_z.sum())
        course = math.atan2(new[1], new[0]) if math.hypot(new[0], new[1]) > 1e-6 else course_rad
        rate = float(np.clip(new[2], -cfg.climb_rate_mps, cfg.climb_rate_mps))
        flown = np.array([speed * math.cos(course), speed * math.sin(course), rate])
        # the altitude the new rate reaches at the first CPA, held from there
        target = float(down + rate * float(t.min()))
        self._flying = (self._time_s, down, rate, target)
        return course, target, not bool(conflicts(rel_c, intr_vel, flown, cfg).any())
