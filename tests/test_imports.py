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
    done = subprocess.run(
        [sys.executable, "-c", PROBE, module],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    value: dict[str, bool] = json.loads(done.stdout.strip().splitlines()[-1])
    return value


@pytest.mark.parametrize(
    "module",
    [
        "planner",
        "encounters",
        "aircraft",
        "harness",
        "harness.flight",
        "harness.flight.config",
        "harness.flight.configfile",
        "reports",
        "reports.rundir.store",
        "reports.build",
        "harness.cli.main",
    ],
)
def test_importing_a_package_loads_no_jsbsim_and_reads_no_aircraft(module: str) -> None:
    assert _imported(module) == {"jsbsim": False, "aircraft_read": False}


def test_the_probe_sees_the_flight_load_jsbsim() -> None:
    # Guards the check above against a probe that cannot see JSBSim load.
    assert _imported("harness.flight.ownship")["jsbsim"] is True


# Loaded only where a command needs them (the start-up budget, issue 26): the command line and
# a run's flight start without them; the rows, figures and report load them afterwards.
HEAVY = ("matplotlib", "pandas", "pyarrow", "dask", "distributed", "jinja2", "scipy")
LOADED = """
import importlib, json, sys
importlib.import_module(sys.argv[1])
print(json.dumps(sorted(m for m in sys.argv[2:] if m in sys.modules)))
"""
# `wellclear run` of the paper's scenario up to its first flight step (JSBSim built and
# trimmed), then what is loaded by then, and the process ends
FIRST_STEP = """
import json, os, sys
import harness.flight.ownship as ownship
def first_step(self, seconds):
    print(json.dumps(sorted(m for m in sys.argv[2:] if m in sys.modules)), flush=True)
    os._exit(0)
ownship.Ownship.run = first_step
from harness.cli.main import main
main(["run", "encounters/library/paper-three-intruders.toml", "--out", sys.argv[1]])
"""


def _loaded(code: str, first: str, names: tuple[str, ...]) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", code, first, *names],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    value: list[str] = json.loads(done.stdout.strip().splitlines()[-1])
    return value


def test_the_command_line_loads_no_heavy_library() -> None:
    assert _loaded(LOADED, "harness.cli.main", HEAVY) == []


def test_the_probe_sees_a_heavy_library_load() -> None:
    # Guards the check above against a probe that cannot see one load.
    assert _loaded(LOADED, "reports.rundir.parts", HEAVY) == ["pandas", "pyarrow"]


def test_a_run_starts_flying_before_pandas_matplotlib_and_jinja2(tmp_path: Path) -> None:
    names = ("matplotlib", "pandas", "pyarrow", "dask", "jinja2", "jsbsim")
    # jsbsim: the probe stopped at a real flight's first step
    assert _loaded(FIRST_STEP, str(tmp_path / "run"), names) == ["jsbsim"]
