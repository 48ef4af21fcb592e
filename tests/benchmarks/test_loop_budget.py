"""The loop-budget benchmark runs through `wellclear bench --only loop_budget`: its replay of
the unequipped loop's guidance (the segments it wrote, at the ticks it wrote them) must fly
the loop's own flight to the bit (the benchmark refuses otherwise), and every stage must fly
the unequipped flight's length. No timing bound is asserted."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from aircraft.data import load_aircraft

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


@pytest.fixture(scope="module")
def budget() -> dict[str, object]:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "bench",
            "--json",
            "--only",
            "loop_budget",
            "--quick",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout.strip().splitlines()[-1])["loop_budget"]
    assert isinstance(figures, dict)
    return figures


def test_the_replay_flew_the_loop_and_every_stage_was_timed(budget: dict[str, object]) -> None:
    cpu = budget["cpu_ms"]
    assert isinstance(cpu, dict)
    assert set(cpu) == {"setup", "bare", "guided", "blocks", "replay", "loop_none", "loop_equipped"}
    assert all(v > 0 for v in cpu.values())
    # 110 s at the Aerosonde's recorded rate (aircraft.toml [flight]) and at the 10 Hz tick
    steps = round(110.0 * load_aircraft().flight.rate_hz)
    assert budget["steps"] == steps and budget["periods"] == 1100


def test_every_stage_flies_the_unequipped_flight_and_the_planner_is_part_of_the_loop(
    budget: dict[str, object],
) -> None:
    """The parts are differences of stages, so they mean something only if every stage flew
    as long as the unequipped loop: it flies to the mission's end (110 s on the paper's
    scenario, 1100 ticks), bare JSBSim the same steps, and the equipped loop, which may fly
    longer, is scaled to it (its own periods recorded). The planner's update calls are timed
    inside the equipped loop, so they cost less than all it adds to bare JSBSim."""
    cpu, parts = budget["cpu_ms"], budget["parts_ms"]
    assert isinstance(cpu, dict) and isinstance(parts, dict)
    # JSBSim steps at the recorded rate in 10 Hz ticks
    assert budget["steps"] == round(load_aircraft().flight.rate_hz / 10.0) * budget["periods"]
    periods_equipped = budget["periods_equipped"]
    assert isinstance(periods_equipped, (int, float)) and periods_equipped >= 1100
    assert 0 < budget["planning_cycles_wall_ms"]
    assert 0 < parts["planner_updates"] < cpu["loop_equipped"] - cpu["bare"]
