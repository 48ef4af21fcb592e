"""The external planner protocol's messages (docs/external-protocol.md): an update as JSON,
and an answer read back as a `planner.Decision`, refused (`Failed`) naming the field when it
is not one."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from harness.flight.surveillance import Observation
from planner import Decision
from planner.avoidance import OwnshipMotion, Vec3


class Failed(Exception):
    """A problem of the process (it is killed before the error reaches the loop)."""


def is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _vec(v: Any) -> list[float]:
    return [float(v[0]), float(v[1]), float(v[2])]


_OWNSHIP_EXTRAS = ("time_s", "airspeed_mps", "heading_rad", "roll_rad", "pitch_rad")


def update_message(
    time_s: float, ownship: OwnshipMotion, tracks: Sequence[Observation], w_s: Vec3, w_f: Vec3
) -> dict[str, Any]:
    own: dict[str, Any] = {
        "position_ned": _vec(ownship.position_ned),
        "velocity_ned": _vec(ownship.velocity_ned),
        "course_rad": float(ownship.course_rad),
    }
    for key in _OWNSHIP_EXTRAS:  # what the flown ownship's state has beyond OwnshipMotion
        value = getattr(ownship, key, None)
        if isinstance(value, (int, float)):
            own[key] = float(value)
    return {
        "type": "update",
        "time_s": float(time_s),
        "ownship": own,
        "tracks": [
            {
                "id": str(o.id),
                "time_s": float(o.time_s),
                "position_ned": _vec(o.position_ned),
                "velocity_ned": _vec(o.velocity_ned),
            }
            for o in tracks
        ],
        "mission": {"w_s": _vec(w_s), "w_f": _vec(w_f)},
    }


def decision(answer: Mapping[str, Any], what: str, round_trip_s: float) -> Decision:
    """The answer to `what` (an update) as a Decision (Failed naming the field when it is not
    one). Without latency_s, a planning answer records the round trip."""
    where = f"wrong schema: the answer to {what}"
    raw = answer.get("waypoints_ned")
    waypoints: tuple[Vec3, ...] | None = None
    if raw is not None:
        if not (isinstance(raw, list) and raw and all(_is_point(p) for p in raw)):
            raise Failed(
                f"{where}: waypoints_ned must be null or a non-empty list of "
                f"[north, east, down] finite numbers, got {short(raw)}"
            )
        waypoints = tuple((float(p[0]), float(p[1]), float(p[2])) for p in raw)
    ids = answer.get("threat_ids", [])
    if not (isinstance(ids, list) and all(isinstance(i, str) for i in ids)):
        raise Failed(f"{where}: threat_ids must be a list of track ids (strings), got {short(ids)}")
    free = answer.get("collision_free", True)
    if not isinstance(free, bool):
        raise Failed(f"{where}: collision_free must be true or false, got {short(free)}")
    latency = answer.get("latency_s")
    if latency is not None and not (is_number(latency) and math.isfinite(latency) and latency >= 0):
        raise Failed(f"{where}: latency_s must be null or a number >= 0, got {short(latency)}")
    if latency is None and waypoints is not None:
        latency = round_trip_s
    return Decision(tuple(ids), waypoints, None if latency is None else float(latency), free)


def _is_point(p: object) -> bool:
    return isinstance(p, list) and len(p) == 3 and all(is_number(x) and math.isfinite(x) for x in p)


def short(value: object) -> str:
    text = json.dumps(value) if not isinstance(value, float) else repr(value)
    return text[:120] + ("..." if len(text) > 120 else "")
