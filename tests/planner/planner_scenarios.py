"""Shared situations for the planner tests: the paper's reconstructed scenario (spec section 8)."""

from __future__ import annotations

import math

import numpy as np

from planner import OwnshipState, Track

OWN_SPEED_MPS = 22.0
# (start NED m, heading rad, speed m/s) of the spec's three intruders.
PAPER_INTRUDERS = (
    ((1000.0, 25.0, -225.0), math.pi, 41.0),
    ((500.0, 1000.0, -180.0), -math.pi / 2, 65.0),
    ((25.0, -500.0, -200.0), 0.0, 22.0),
)


def paper_situation(t_s: float) -> tuple[OwnshipState, list[Track]]:
    """Ownship and intruders of the paper's scenario, states at t=0 propagated to t_s."""
    own = OwnshipState((OWN_SPEED_MPS * t_s, 0.0, -200.0), 0.0, OWN_SPEED_MPS)
    tracks = []
    for number, (start, heading, speed) in enumerate(PAPER_INTRUDERS, start=1):
        velocity = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
        tracks.append(Track(np.array(start) + velocity * t_s, velocity, id=number))
    return own, tracks
