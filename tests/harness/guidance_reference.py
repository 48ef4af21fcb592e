"""The path manager's field in Python: the reference the autopilot's guidance channel
(aircraft/*/Systems/*_autopilot.xml, "AP guidance") is checked against, and the unit tests'
way to probe the switching and the field at chosen points without flying.

`ReferencePathManager.update(state)` switches by half-planes and returns the command to fly,
as the XML does at each JSBSim step (alg. 3, 4 and 6 of Beard & McLain 2012, ch. 10).
"""

from __future__ import annotations

import math

from harness.flight.guidance import (
    DONE,
    LINE,
    ORBIT,
    Command,
    GuidanceState,
    PathManager,
)

_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


class ReferencePathManager(PathManager):
    """A `PathManager` that computes its commands in Python."""

    def update(self, state: GuidanceState) -> Command:
        """Switch by half-planes, then the course, altitude and airspeed to fly now."""
        self._state = state
        pn, pe, _ = state.position_ned
        vn, ve, _ = state.velocity_ned
        chi = state.course_rad
        ground_speed = math.hypot(vn, ve)
        lead_m = self._transition_lead_s * ground_speed  # roll in and out that much early
        seg = self._seg
        mode = self.mode
        while True:  # alg. 6: may cross several half-planes after a replan
            if mode == LINE:  # H(z, q): (p - z) . q >= 0, crossed `early` ahead
                early = lead_m if lead_m < seg.tangent_m else seg.tangent_m
                if pn * seg.qn + pe * seg.qe < seg.z_dot - early:
                    break
                if seg.fillet:
                    mode = self.mode = ORBIT
                    continue
            elif mode == ORBIT:  # H(x, q_next), on the exit's side of the centre
                early = lead_m if lead_m < seg.tangent_m else seg.tangent_m
                if pn * seg.xqn + pe * seg.xqe < seg.x_dot - early:
                    break
                if pn * seg.sn + pe * seg.se < seg.s_dot:
                    break  # past the line only across the centre: the arc is still ahead
            else:
                break
            self._advance(state.time_s)
            seg = self._seg
            mode = self.mode

        qn = seg.qn
        qe = seg.qe
        e_py = qn * pe - qe * pn - seg.r_cross  # cross-track, positive right of the line
        along = qn * pn + qe * pe - seg.r_dot
        self.cross_track_m = e_py
        self.along_track_m = along
        if mode == ORBIT:  # alg. 4: orbit vector field
            on = pn - seg.cn
            oe = pe - seg.ce
            radius = seg.radius_m
            offset = (  # from the bearing out of the centre: pi/2 on the circle, pi inwards
                _HALF_PI
                + math.atan(self._k_orbit * (math.hypot(on, oe) - radius) / radius)
                + self._inv_course_kp * math.atan(seg.ff_per_mps * ground_speed)
            )
            if offset > math.pi:  # the feed-forward never points past the centre
                offset = math.pi
            course = chi + math.remainder(math.atan2(oe, on) + seg.lam * offset - chi, _TWO_PI)
            # the altitude profile read ahead along the path, this leg's then the next one's,
            # at the path coordinate of the fillet's share of the turn: from the entry, a
            # tangent before the corner, to the exit, a tangent past it; the command goes on
            # with no step where the orbit takes over from a line or hands over to the next
            # (the orbit starts transition_lead_s early: before its entry, as on the line)
            share = math.remainder(seg.lam * (math.atan2(oe, on) - seg.arc_start_rad), _TWO_PI)
            if share < 0.0:
                ahead = along + self._altitude_lead_s * ground_speed
            else:
                share = 1.0 if share > seg.arc_rad else share / seg.arc_rad
                ahead = (
                    seg.length_m
                    + (2.0 * share - 1.0) * seg.tangent_m
                    + self._altitude_lead_s * ground_speed
                )
            if ahead <= seg.length_m:
                altitude = seg.h0 + ahead / seg.length_m * (seg.h1 - seg.h0)
            else:
                frac = (ahead - seg.length_m) / seg.next_length_m
                altitude = seg.h1 + (frac if frac < 1.0 else 1.0) * (seg.next_h1 - seg.h1)
        else:  # alg. 3: straight-line vector field
            course = chi + math.remainder(
                seg.chi_q - self._field_gain * math.atan(self._k_path * e_py) - chi, _TWO_PI
            )
            if mode == DONE:
                altitude = seg.h1
            else:
                frac = (along + self._altitude_lead_s * ground_speed) / seg.length_m
                frac = 0.0 if frac < 0.0 else 1.0 if frac > 1.0 else frac
                altitude = seg.h0 + frac * (seg.h1 - seg.h0)
        self._altitude_cmd_m = altitude
        return Command(course, altitude, self.airspeed_mps)
