"""The loop-budget benchmark runs through `wellclear bench --only loop_budget`: its replay of
the unequipped loop's commands must fly the loop's own flight to the bit (the benchmark
refuses otherwise), and its parts must add up to what it timed. No timing is asserted."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


@pytest.fixture(scope="module")
def budget() -> dict[str, object]:
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "bench", "--json", "--only", "loop_budget",
         "--quick"],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout.strip().splitlines()[-1])["loop_budget"]
    assert isinstance(figures, dict)
    return figures


def test_the_replay_flew_the_loop_and_every_stage_was_timed(budget: dict[str, object]) -> None:
    cpu = budget["cpu_ms"]
    assert isinstance(cpu, dict)
    assert set(cpu) == {"setup", "bare", "blocks", "state", "replay", "loop_none",
                        "loop_equipped"}  # fmt: skip
    assert all(v > 0 for v in cpu.values())
    assert budget["steps"] == 13200 and budget["periods"] == 2200  # 110 s at 120 Hz and 20 Hz


def test_the_parts_add_up_to_the_loops(budget: dict[str, object]) -> None:
    cpu, parts = budget["cpu_ms"], budget["parts_ms"]
    assert isinstance(cpu, dict) and isinstance(parts, dict)
    unequipped = cpu["bare"] + sum(
        parts[k] for k in ("setup", "checks", "state_read", "commands_and_manoeuvres",
                           "guidance_and_loop")
    )  # fmt: skip
    assert unequipped == pytest.approx(cpu["loop_none"], abs=0.01)
    equipped = cpu["loop_none"] + parts["planner_updates"] + parts["equipped_extra"]
    assert equipped == pytest.approx(cpu["loop_equipped"], abs=0.01)
    assert budget["ratio_none"] == pytest.approx(cpu["bare"] / cpu["loop_none"], abs=1e-4)
    # the planner's update calls hold its planning cycles, and take less than the whole flight
    assert 0 < budget["planning_cycles_wall_ms"]
    assert 0 < parts["planner_updates"] < cpu["loop_equipped"] - cpu["bare"]
