"""Flying one encounter: the JSBSim ownship, guidance and mission, surveillance, the avoidance
adapter, the closed loop, its metrics and results.

The names below load on first use (PEP 562): importing a module of the package, such as
`harness.flight.config`, loads neither JSBSim nor the loop.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig
    from harness.flight.errors import (
        AircraftDataError,
        Diverged,
        FlightParameterError,
        TrimFailed,
    )
    from harness.flight.guidance import PathManager
    from harness.flight.loop import run_encounter
    from harness.flight.mission import fly_mission
    from harness.flight.ownship import Ownship
    from harness.flight.results import EncounterResult

# Each name of the package's face, and the module that defines it.
_HOMES = {
    "AircraftDataError": "errors",
    "Diverged": "errors",
    "EncounterResult": "results",
    "FlightParameterError": "errors",
    "LoopConfig": "config",
    "Ownship": "ownship",
    "PathManager": "guidance",
    "TrimFailed": "errors",
    "fly_mission": "mission",
    "run_encounter": "loop",
}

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


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
