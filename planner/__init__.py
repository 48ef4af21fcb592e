"""The local-level planner of Sahawneh and Beard (2017), and the avoidance that flies it at
each surveillance update. numpy and scipy only.

    planner = LocalLevelPlanner(PlannerConfig())
    plan = planner.plan(OwnshipState(position_ned, heading_rad, speed_mps), tracks, w_s, w_f)

    avoid = Avoidance(PlannerConfig(), threat_hold_s=3.0)
    decision = avoid.update(time_s, ownship, tracks, w_s, w_f)

Two rivals with the same `update`, keeping well clear: ModifiedVoltagePotential (Eby 1994,
planner.mvp) and KinematicBands (DAIDALUS-style bands, planner.bands), set by
ResolutionConfig (planner.resolution).
"""

from planner.avoidance import Avoidance, Decision, OwnshipMotion
from planner.bands import KinematicBands
from planner.config import PlannerConfig
from planner.core import LocalLevelPlanner, Plan
from planner.costs import EdgeCostTerms
from planner.detection import ThreatReport, detect_threats
from planner.errors import PlannerInputError
from planner.frame import LocalFrame
from planner.graph import ManeuverGraph
from planner.mvp import ModifiedVoltagePotential
from planner.resolution import ResolutionConfig
from planner.search import NoPath
from planner.state import OwnshipState, Track

__all__ = [
    "Avoidance",
    "Decision",
    "EdgeCostTerms",
    "KinematicBands",
    "LocalFrame",
    "LocalLevelPlanner",
    "ManeuverGraph",
    "ModifiedVoltagePotential",
    "NoPath",
    "OwnshipMotion",
    "OwnshipState",
    "Plan",
    "PlannerConfig",
    "PlannerInputError",
    "ResolutionConfig",
    "ThreatReport",
    "Track",
    "detect_threats",
]
