"""Nothing happens on import: each package, imported alone in a fresh interpreter, loads no
JSBSim (unless it is the flight) and reads no aircraft folder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PROBE = """
import importlib, json, sys
importlib.import_module(sys.argv[1])
v = sys.modules.get("encounters.validation")
print(json.dumps({"jsbsim": "jsbsim" in sys.modules,
                  "aircraft_read": v is not None and v.default_aircraft.cache_info().currsize > 0}))
"""


def _imported(module: str) -> dict[str, bool]:
    """What importing `module` alone did, in a fresh interpreter."""
    done = subprocess.run([sys.executable, "-c", PROBE, module], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True)
    value: dict[str, bool] = json.loads(done.stdout.strip().splitlines()[-1])
    return value


@pytest.mark.parametrize("module", [
    "planner", "encounters", "aircraft", "harness", "harness.flight", "harness.flight.config",
    "harness.flight.configfile", "reports", "reports.rundir.store", "reports.build",
    "harness.cli.main",
])
def test_importing_a_package_loads_no_jsbsim_and_reads_no_aircraft(module: str) -> None:
    assert _imported(module) == {"jsbsim": False, "aircraft_read": False}


def test_the_probe_sees_the_flight_load_jsbsim() -> None:
    # Guards the check above against a probe that cannot see JSBSim load.
    assert _imported("harness.flight.ownship")["jsbsim"] is True
