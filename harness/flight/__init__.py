"""Flying one encounter: the JSBSim ownship, guidance and mission, surveillance, the avoidance
adapter, the closed loop, its metrics and results."""

from harness.flight.config import LoopConfig
from harness.flight.errors import AircraftDataError, Diverged, FlightParameterError, TrimFailed
from harness.flight.guidance import PathManager
from harness.flight.loop import run_encounter
from harness.flight.mission import fly_mission
from harness.flight.ownship import Ownship
from harness.flight.results import EncounterResult

__all__ = [
    "AircraftDataError",
    "Diverged",
    "EncounterResult",
    "FlightParameterError",
    "LoopConfig",
    "Ownship",
    "PathManager",
    "TrimFailed",
    "fly_mission",
    "run_encounter",
]
