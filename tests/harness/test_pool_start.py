"""The local pool's workers start warm (the start-up budget, issue 26): the forkserver imports
the flight once, and a worker forked from it has JSBSim mapped before its first task imports
anything. Checked in a fresh interpreter (the forkserver is one per process)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]
# os.getpid imports nothing when unpickled: what the worker has loaded, it had at its start
PROBE = """
import os, sys
from pathlib import Path
from harness.batch.executors import LocalPool
with LocalPool(1) as pool:
    pid = pool._pool.submit(os.getpid).result()
    maps = Path(f"/proc/{pid}/maps").read_text()
print("jsbsim" in maps, "pandas" in maps, "jsbsim" in sys.modules)
"""


def test_a_pool_worker_starts_with_the_flight_and_the_rows_imported() -> None:
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    # the worker has JSBSim's and pandas' libraries mapped; the driver imported neither
    assert done.stdout.split() == ["True", "True", "False"]
