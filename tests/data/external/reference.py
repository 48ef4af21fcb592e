"""A reference external planner: the project's own resolvers (planner.mvp, planner.bands)
behind the JSON-lines protocol of docs/external-protocol.md, in a process of its own.

The logic is the options' "logic" ("mvp" or "bands"), its settings the options' "config"
(planner.resolution.ResolutionConfig's fields) and "mode" (mvp's), with the flown aircraft's
limits from each reset, as harness.flight.config.resolver_limits gives them in process: the
climb rate the smaller of the climb and descent limits, the bank limit the autopilot's.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))  # the repository, for planner/

from planner.bands import KinematicBands  # noqa: E402
from planner.mvp import ModifiedVoltagePotential  # noqa: E402
from planner.resolution import ResolutionConfig, Resolver  # noqa: E402
from planner.state import track_of  # noqa: E402


class Own:
    def __init__(self, state: dict[str, Any]) -> None:
        self.position_ned = tuple(state["position_ned"])
        self.velocity_ned = tuple(state["velocity_ned"])
        self.course_rad = state["course_rad"]


def resolver(settings: dict[str, Any]) -> Resolver:
    options = settings["options"]
    limits = settings["aircraft"]["limits"]
    config = dataclasses.replace(
        ResolutionConfig(**options.get("config", {})),
        climb_rate_mps=min(limits["climb_rate_mps"], limits["descent_rate_mps"]),
        bank_limit_rad=limits["bank_rad"],
    )
    if options.get("logic", "mvp") == "bands":
        return KinematicBands(config)
    return ModifiedVoltagePotential(config, options.get("mode", "both"))


def main() -> None:
    logic: Resolver | None = None
    for line in sys.stdin:  # EOF: the harness is done with us
        msg = json.loads(line)
        answer: dict[str, Any] = {"type": msg["type"], "seq": msg["seq"]}
        if msg["type"] == "hello":
            answer |= {"protocol": 1, "name": "reference resolvers"}
        elif msg["type"] == "reset":
            logic = resolver(msg["settings"])
        elif msg["type"] == "update":
            assert logic is not None, "an update before any reset"
            tracks = [
                track_of(t["position_ned"], t["velocity_ned"], t["id"], t["time_s"])
                for t in msg["tracks"]
            ]
            mission = msg["mission"]
            d = logic.update(
                msg["time_s"],
                Own(msg["ownship"]),
                tracks,
                tuple(mission["w_s"]),
                tuple(mission["w_f"]),
            )
            answer |= {
                "type": "decision",
                "threat_ids": list(d.threat_ids),
                "waypoints_ned": None
                if d.waypoints_ned is None
                else [list(w) for w in d.waypoints_ned],
                "collision_free": d.collision_free,
                "latency_s": d.latency_s,
            }
        sys.stdout.write(json.dumps(answer) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
