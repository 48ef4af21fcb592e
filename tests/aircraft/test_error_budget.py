"""The error budget on the library (docs/error-budget.md): each shipped aircraft flown at the
rate and with the integrators its aircraft.toml records, against a 1 kHz reference flight
with JSBSim's most accurate integrators (benchmarks/error_budget.py), on every library
encounter: unequipped within the position and separation budget, and with mvp (which
manoeuvres) every NMAC and loss-of-well-clear verdict the reference's. (Equipped, the
equipage's decisions amplify any difference, at 120 Hz as well: docs/error-budget.md.)"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from aircraft.data import load_aircraft, shipped_aircraft

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
import error_budget as eb  # noqa: E402  (benchmarks/ is no package)

pytestmark = pytest.mark.slow  # flies JSBSim at 1 kHz

EQUIPAGES = ("none", "mvp")


def recorded(name: str) -> eb.Setting:
    flight = load_aircraft(name).flight
    return eb.Setting(flight.rate_hz, ",".join(str(c) for c in flight.integrators))


@pytest.mark.parametrize("name", shipped_aircraft())
def test_the_recorded_flight_meets_the_budget_on_the_library(name: str) -> None:
    setting = recorded(name)
    reference = eb.Setting(eb.REFERENCE_RATE_HZ, eb.REFERENCE_INTEGRATORS)
    assert setting.rate_hz < reference.rate_hz  # a cheaper flight than the reference
    failures = []
    for case in eb.cases(["library"], EQUIPAGES):
        ref = eb.fly(case, name, reference)
        assert ref.status == "ok", (case, ref.status)
        e = eb.compare(ref, eb.fly(case, name, setting))
        if not (eb.meets(e) if case.equipage == "none" else e.verdict_same):
            failures.append((Path(case.key).name, case.equipage, e))
    assert not failures, f"{setting.label} over the budget: {failures}"
