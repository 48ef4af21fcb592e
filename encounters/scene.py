"""The ownship and the air of a sampled encounter: the mission as the random encounter model
draws it (RandomModelConfig's ownship, mission and environment fields; see
encounters/random_model.py), shared by every model that pairs intruders with that mission."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from encounters.model_config import RandomModelConfig
from encounters.motion import crab_heading_rad, ground_speed_mps, wrap_rad
from encounters.types import Environment, OwnshipSpec, Vec3
from encounters.validation import MIN_SPACING_TURN_RADII, turn_radius_m


def uniform_in(rng: np.random.Generator, pair: tuple[float, float]) -> float:
    return float(rng.uniform(pair[0], pair[1]))


def random_sign(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


@dataclass(frozen=True)
class Scene:
    """The ownship (start state and mission) and the air (wind, turbulence) of a sampled
    encounter: drawn first, then each intruder is built against them."""

    ownship: OwnshipSpec
    environment: Environment


def draw_scene(
    rng: np.random.Generator, cfg: RandomModelConfig, t_cpa: float, duration: float
) -> Scene:
    """The ownship's start and mission (straight or a dog-leg clear of the first CPA at t_cpa)
    and the air, for an encounter of duration seconds."""
    altitude = uniform_in(rng, cfg.ownship_altitude_m)
    course = math.radians(float(rng.uniform(0.0, 360.0)))
    wind_speed = uniform_in(rng, cfg.wind_speed_mps)
    wind_dir = math.radians(float(rng.uniform(0.0, 360.0)))
    wind: Vec3 = (wind_speed * math.cos(wind_dir), wind_speed * math.sin(wind_dir), 0.0)
    levels = [lvl for lvl, _ in cfg.turbulence_p]
    level = levels[int(rng.choice(len(levels), p=[p for _, p in cfg.turbulence_p]))]
    va = cfg.ownship_airspeed_mps
    start: Vec3 = (0.0, 0.0, -altitude)
    total = duration - cfg.mission_ends_before_s
    legs: list[tuple[float, float]] = []  # (course, seconds)
    if rng.random() < cfg.p_dogleg:
        turn = random_sign(rng) * math.radians(uniform_in(rng, cfg.dogleg_turn_deg))
        # legs long enough to turn (validation's spacing) and >= 10 s
        gap_m = MIN_SPACING_TURN_RADII * turn_radius_m(va + wind_speed)
        min_leg_s = max(10.0, 1.1 * gap_m / (va - wind_speed))
        before = (min_leg_s, t_cpa - cfg.dogleg_clear_of_cpa_s)
        after = (t_cpa + cfg.dogleg_clear_of_cpa_s, total - min_leg_s)
        pick_before = rng.random() < 0.5
        choices = [r for r in ((before, after) if pick_before else (after, before)) if r[1] > r[0]]
        if choices:
            t_wp = uniform_in(rng, choices[0])
            legs = [(course, t_wp), (wrap_rad(course + turn), total - t_wp)]
    if not legs:
        legs = [(course, total)]
    waypoints = []
    n, e = 0.0, 0.0
    for c, seconds in legs:
        vg = ground_speed_mps(va, c, wind)
        n, e = n + vg * seconds * math.cos(c), e + vg * seconds * math.sin(c)
        waypoints.append((n, e, -altitude))
    own = OwnshipSpec(start, crab_heading_rad(va, course, wind), va, tuple(waypoints))
    env = Environment(wind_ned=wind, turbulence=None if level == "none" else level)  # type: ignore[arg-type]
    return Scene(own, env)
