"""Regenerate the golden flight data: one CSV a case of tests/harness/test_golden_flight.py.

Run from the repository root, only on a deliberate change of the flight (aircraft,
autopilot, trim, guidance), and say in the commit why the flights moved:

    python tests/data/golden_flight/regenerate.py

The mission, the cases, the sampled columns and their tolerances are defined in the test;
this script flies each case with the test's own `fly` and writes `<case>.csv` next to it.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))  # the repository root: `tests` is a package there

from tests.harness.test_golden_flight import CASES, fly, write  # noqa: E402


def main() -> int:
    for case, kwargs in CASES.items():
        path = HERE / f"{case}.csv"
        write(fly(**kwargs), path)  # type: ignore[arg-type]
        print(f"{path}: {path.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
