"""A JSBSim terminate (FGFDMExec::run() returning False) stops the ownship with Diverged."""

from __future__ import annotations

import pytest

from harness.flight.errors import Diverged
from harness.flight.ownship import Ownship

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


def test_terminate_raises_diverged_at_the_step() -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    ship.run(1.03)  # mid-way between two divergence checks
    flown_s = ship.state.time_s
    ship.set("simulation/terminate", 1.0)
    with pytest.raises(Diverged) as err:
        ship.run(5.0)
    assert err.value.reason == "nan" and "terminated" in err.value.detail
    # raised at the first terminated step, not at the next periodic check
    assert err.value.time_s == pytest.approx(flown_s + ship.dt_s, abs=1e-9)


def test_terminate_in_the_trailing_steps_raises_too() -> None:
    ship = Ownship((0.0, 0.0, -200.0), 0.0, 22.0)
    ship.run(0.5)
    ship.set("simulation/terminate", 1.0)
    with pytest.raises(Diverged, match="terminated"):
        ship.run(0.05)  # fewer steps than the check interval: no periodic check runs
