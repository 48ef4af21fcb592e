"""Flying encounters: the JSBSim ownship, guidance, intruders, the closed loop, batches, the CLI.

The public names load on first use (`harness.Ownship`, `harness.run_encounter`, ...), so
that importing the package starts nothing.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Ownship": "harness.ownship",
    "Diverged": "harness.errors",
    "PathManager": "harness.guidance",
    "fly_mission": "harness.mission",
    "run_encounter": "harness.loop",
    "LoopConfig": "harness.config",
    "EncounterResult": "harness.results",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'harness' has no attribute {name!r}")
