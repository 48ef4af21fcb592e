"""An independent nominal ownship for the encounters tests: straight legs at airspeed."""

from __future__ import annotations

import numpy as np

import encounters as E


def walk_legs(own: E.OwnshipSpec, t: np.ndarray) -> np.ndarray:
    """The ownship along start -> waypoints at airspeed (level legs), straight on after."""
    points = [np.array(own.position_ned)] + [np.array(w) for w in own.waypoints_ned]
    out = np.empty((len(t), 3))
    for k, time in enumerate(t):
        remaining = own.airspeed_mps * time
        p, q = points[0], points[1]
        for i in range(len(points) - 1):
            p, q = points[i], points[i + 1]
            leg = float(np.linalg.norm(q - p))
            if remaining <= leg or i == len(points) - 2:
                break
            remaining -= leg
        out[k] = p + (q - p) / np.linalg.norm(q - p) * remaining
    return out
