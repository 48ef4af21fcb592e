"""The local-level planner of Sahawneh and Beard (2017). numpy and scipy only.

    planner = LocalLevelPlanner(PlannerConfig())
    plan = planner.plan(OwnshipState(position_ned, heading_rad, speed_mps), tracks, w_s, w_f)
"""

from planner.config import PlannerConfig
from planner.core import LocalLevelPlanner, Plan
from planner.costs import EdgeCostTerms
from planner.detection import ThreatReport, detect_threats
from planner.frame import LocalFrame
from planner.graph import ManeuverGraph
from planner.search import NoPath
from planner.state import OwnshipState, Track

__all__ = [
    "EdgeCostTerms",
    "LocalFrame",
    "LocalLevelPlanner",
    "ManeuverGraph",
    "NoPath",
    "OwnshipState",
    "Plan",
    "PlannerConfig",
    "ThreatReport",
    "Track",
    "detect_threats",
]
