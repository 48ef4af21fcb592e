"""Kinematic heading and vertical-rate bands, in the spirit of DAIDALUS (Munoz et al. 2015,
the detect-and-avoid alerting and guidance logic of RTCA DO-365), flown as waypoints.

Each candidate manoeuvre is a heading (all round the compass, `heading_step_rad` apart)
joined with a vertical rate (level, the climb limit, the descent limit). Its trajectory is
projected kinematically over the look-ahead: a coordinated turn at the bank limit (rate
g tan(bank) / V) from the course flown to the candidate heading, then straight, at the
candidate vertical rate; every intruder flies straight. A candidate whose trajectory comes
inside the protected volume (well clear plus a margin) of any intruder at any test instant
is in a band; the ownship flies the conflict-free candidate nearest the mission's (the
heading straight to the mission waypoint, at the rate toward its altitude), the cost being
the heading difference plus `vertical_cost_rad` for a climb or descent. When the mission's
own candidate is conflict free the resolver releases (after the threat hold). When every
candidate is in a band (a recovery), the one that loses well clear latest wins, then the
one that stays farthest, in units of the protected volume.

    bands = KinematicBands(ResolutionConfig())
    decision = bands.update(time_s, ownship, tracks, w_s, w_f)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.resolution import GRAVITY_MPS2, FloatArray, ResolutionConfig, Resolver
from planner.volumes import protected_cylinder


def project_turns(
    course_rad: float,
    speed_mps: float,
    targets_rad: FloatArray,
    turn_rate_rps: float,
    times_s: FloatArray,
) -> FloatArray:
    """Horizontal ownship displacement (k, t, 2) at `times_s` for each target heading, turning
    the short way at `turn_rate_rps` from `course_rad`, then straight."""
    delta = (targets_rad - course_rad + math.pi) % (2 * math.pi) - math.pi
    turn_s = np.abs(delta) / turn_rate_rps
    sign = np.sign(delta)
    t = times_s[None, :]
    in_turn = np.minimum(t, turn_s[:, None])
    omega = (sign * turn_rate_rps)[:, None]
    # the arc: displacement of a turn at omega for in_turn seconds (straight when omega = 0)
    turning = omega[:, 0] != 0.0
    safe = np.where(turning[:, None], omega, 1.0)
    heading = course_rad + omega * in_turn
    arc_n = speed_mps * (np.sin(heading) - math.sin(course_rad)) / safe
    arc_e = -speed_mps * (np.cos(heading) - math.cos(course_rad)) / safe
    if not turning.all():  # the straight rows (elementwise, so a subset gives the same bits)
        still = in_turn[~turning]
        arc_n[~turning] = speed_mps * still * math.cos(course_rad)
        arc_e[~turning] = speed_mps * still * math.sin(course_rad)
    straight = t - in_turn
    final = course_rad + omega * turn_s[:, None]
    north = arc_n + speed_mps * straight * np.cos(final)
    east = arc_e + speed_mps * straight * np.sin(final)
    return np.stack([north, east], axis=-1)


class KinematicBands(Resolver):
    """Heading and vertical-rate bands at each update (planner.resolution.Resolver's cycle)."""

    name = "bands"
    holds = False

    def __init__(self, config: ResolutionConfig | None = None) -> None:
        super().__init__(config)
        cfg = self.config
        n = max(int(round(2 * math.pi / cfg.heading_step_rad)), 4)
        # from the mission heading
        self.offsets: FloatArray = ((np.arange(n) - n // 2) * (2 * math.pi / n)).astype(np.float64)
        self.times = np.arange(0.0, cfg.look_ahead_s + 1e-9, cfg.time_step_s)
        self._cost: FloatArray = np.abs(self.offsets)[:, None] + np.array([0.0, 1.0, 1.0])[None] * (
            cfg.vertical_cost_rad
        )  # (k, v): heading change, plus a climb's or descent's cost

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
        speed = max(math.hypot(own_vel[0], own_vel[1]), 1.0)
        mission_course = math.atan2(back[1], back[0])
        rates = np.array([float(back[2]), -cfg.climb_rate_mps, cfg.climb_rate_mps])
        headings: FloatArray = (mission_course + self.offsets).astype(np.float64)
        turn_rate = GRAVITY_MPS2 * math.tan(cfg.bank_limit_rad) / speed
        horiz = project_turns(course_rad, speed, headings, turn_rate, self.times)  # (k, t, 2)
        t = self.times
        # intruders relative to the ownship's start: (n, t, 3)
        intr = rel[:, None, :] + intr_vel[:, None, :] * t[None, :, None]
        dh = intr[None, :, :, :2] - horiz[:, None, :, :]  # (k, n, t, 2)
        volume = protected_cylinder(cfg)
        h_sep = np.hypot(dh[..., 0], dh[..., 1]) / volume.radius_m  # (k, n, t)
        own_z = rates[:, None] * t[None, :]  # (v, t)
        v_sep = np.abs(intr[None, :, :, 2] - own_z[:, None, :]) / volume.half_height_m
        cost = self._cost
        # A candidate is in a band when, for some intruder and instant, both separations are
        # under 1: counted as a product of 0/1 matrices (exact integers), without the
        # (k, v, n, t) array the recovery below needs.
        k_all = h_sep.shape[0]
        h_in = (h_sep < 1.0).reshape(k_all, -1).astype(np.float64)
        v_in = (v_sep < 1.0).reshape(rates.shape[0], -1).astype(np.float64)
        violates = (h_in @ v_in.T) > 0.0  # (k, v)
        if not violates.all():
            k, v = np.unravel_index(np.argmin(np.where(violates, np.inf, cost)), cost.shape)
            return float(headings[k]), self._target(position, float(rates[v])), True
        sep = np.maximum(h_sep[:, None], v_sep[None])  # (k, v, n, t); < 1 inside
        closest = sep.min(axis=2)  # (k, v, t) over the intruders
        inside = closest < 1.0
        first = np.where(inside, t[None, None, :], np.inf).min(axis=2)
        depth = closest.min(axis=2)
        order = np.lexsort((cost.ravel(), -depth.ravel(), -first.ravel()))
        k, v = np.unravel_index(order[0], cost.shape)
        return float(headings[k]), self._target(position, float(rates[v])), False

    def _target(self, position: FloatArray, rate: float) -> float:
        """The altitude (down, m) a candidate's vertical rate reaches over the look-ahead."""
        return float(position[2] + rate * self.config.look_ahead_s)
