"""The external-process bridge (harness.flight.external): a reference planner in a process of
its own flies, through the loop and JSBSim, the rows the same logic flies in process; five
broken ones each become a planner_error row naming the problem and quoting stderr, in bounded
time, leaving no process behind; the process is ended with the worker however it ends."""

from __future__ import annotations

import dataclasses
import os
import pickle
import shlex
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

import encounters
from encounters.validation import aircraft_of
from harness.flight.config import LoopConfig
from harness.flight.contract import W_F, W_S, check_planner, scenario
from harness.flight.errors import FlightConfigError
from harness.flight.external import (
    ExternalPlanner,
    ExternalPlannerError,
    ExternalSettings,
    build_external,
    close_all,
)
from harness.flight.loop import run_encounter
from harness.flight.planners import planner_for
from harness.flight.results import EncounterResult

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data" / "external"
REFERENCE = str(DATA / "reference.py")
BROKEN = str(DATA / "broken.py")
LIBRARY = Path(encounters.__file__).parent / "library"
# The columns that depend on the wall clock, and the equipage's name, differ by design.
CLOCK_COLUMNS = ("equipage", "wall_time_s", "latency_p50_ms", "latency_p99_ms", "latency_max_ms")
LIMITS = ("climb_rate_mps", "bank_limit_rad")  # the child takes them from the reset


def reference_settings(logic: str, **kw: object) -> ExternalSettings:
    """The reference planner running `logic` with the settings LoopConfig gives it in
    process (less the aircraft's limits, which the child applies from each reset)."""
    base = LoopConfig()
    config = getattr(base, logic).to_dict()
    for key in LIMITS:
        config.pop(key)
    return ExternalSettings(
        (sys.executable, REFERENCE),
        sensor_range_m=config["sensor_range_m"],
        options=(("logic", logic), ("config", config), ("mode", base.mvp_mode)),
        **kw,
    )  # type: ignore[arg-type]


def broken(mode: str, **kw: object) -> ExternalSettings:
    return ExternalSettings((sys.executable, BROKEN, mode), **kw)  # type: ignore[arg-type]


def flown(encounter_name: str) -> tuple[encounters.Encounter, LoopConfig]:
    enc = encounters.load(LIBRARY / f"{encounter_name}.toml")
    return enc, LoopConfig().flying(aircraft_of(enc))


def ours(command_part: str) -> list[psutil.Process]:
    """The living processes whose command line names command_part (a path of this
    worktree): this test's, its children's or orphans it left."""
    out = []
    for child in psutil.process_iter():
        try:
            if child.status() != psutil.STATUS_ZOMBIE and any(
                command_part in a for a in child.cmdline()
            ):
                out.append(child)
        except psutil.NoSuchProcess:
            pass
    return out


def same_flight(a: EncounterResult, b: EncounterResult) -> None:
    rows_a = a.to_frame().drop(columns=list(CLOCK_COLUMNS))
    rows_b = b.to_frame().drop(columns=list(CLOCK_COLUMNS))
    pd.testing.assert_frame_equal(rows_a, rows_b, check_exact=True)
    pd.testing.assert_frame_equal(a.trajectory, b.trajectory, check_exact=True)
    timeless = [
        [(p.time_s, p.threat_ids, p.waypoints_ned, p.collision_free) for p in r.plans]
        for r in (a, b)
    ]
    assert timeless[0] == timeless[1]


@pytest.fixture(autouse=True)
def _no_process_left() -> object:
    yield
    close_all()
    left = ours(str(DATA))
    for orphan in left:  # not left behind when the test fails
        orphan.kill()
    assert not left, "an external planner process outlived close_all()"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("logic", "encounter"),
    [("mvp", "head-on"), ("mvp", "paper-three-intruders"), ("bands", "crossing-right-90")],
)
def test_reference_flies_the_rows_of_the_same_logic_in_process(logic: str, encounter: str) -> None:
    enc, cfg = flown(encounter)
    inside = run_encounter(enc, planner_for(logic, cfg), cfg, seed=3)
    outside = run_encounter(
        enc, build_external(f"{logic}-external", reference_settings(logic), cfg), cfg, seed=3
    )
    assert inside.status == outside.status == "ok", outside.error
    assert inside.planner_cycles > 0  # it avoided: the comparison has plans in it
    assert outside.equipage == f"{logic}-external"
    same_flight(inside, outside)


@pytest.mark.slow
def test_one_process_flies_encounter_after_encounter_reset_between() -> None:
    settings = reference_settings("mvp")
    enc1, cfg1 = flown("head-on")
    enc2, cfg2 = flown("overtaking")
    planner = build_external("mvp-external", settings, cfg1)
    first = run_encounter(enc1, planner, cfg1, seed=1)
    pid = planner.pid
    # The same planner again, on another encounter: its time goes back, so it resets.
    again = run_encounter(enc2, planner, cfg2, seed=1)
    assert planner.pid == pid
    del planner
    # A new planner (as the loop builds one an encounter) takes the idle process.
    fresh = build_external("mvp-external", settings, cfg2)
    third = run_encounter(enc2, fresh, cfg2, seed=2)
    assert fresh.pid == pid
    assert len(ours(REFERENCE)) == 1
    same_flight(first, run_encounter(enc1, "mvp", cfg1, seed=1))
    same_flight(again, run_encounter(enc2, "mvp", cfg2, seed=1))
    same_flight(third, run_encounter(enc2, "mvp", cfg2, seed=2))


# mode -> (what the error must say of the problem, a line of stderr it must quote)
BROKEN_MODES = {
    "crash": (
        "crashed: exited with status 3 before answering update 3",
        "RuntimeError: the logic fell over",
    ),
    "hang": (
        "timeout: no answer to update 3 (t = 2 s) within 1 s",
        "broken planner: hang at update 3",
    ),
    "garbage": (
        "malformed output: the answer to update 3 (t = 2 s) is not a JSON line: 'this is not json'",
        "broken planner: garbage at update 3",
    ),
    "schema": (
        "wrong schema: the answer to update 3 (t = 2 s): waypoints_ned must be null "
        "or a non-empty list",
        "broken planner: schema at update 3",
    ),
    "slow": (
        "timeout: no answer to update 3 (t = 2 s) within 1 s",
        "broken planner: slow at update 3",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("mode", sorted(BROKEN_MODES))
def test_broken_planner_is_a_planner_error_row_and_leaves_no_process(mode: str) -> None:
    problem, quoted = BROKEN_MODES[mode]
    enc, cfg = flown("head-on")
    settings = broken(mode, timeout_s=1.0)
    for _ in range(2):  # the next encounter starts a new process, which breaks the same way
        planner = build_external("broken", settings, cfg)
        start = time.monotonic()
        result = run_encounter(enc, planner, cfg, seed=0)
        took = time.monotonic() - start
        assert result.status == "planner_error"
        assert result.error.startswith("ExternalPlannerError: external planner 'broken': ")
        assert problem in result.error, result.error
        assert quoted in result.error, result.error
        assert BROKEN in result.error  # the command
        # Within the timeout of the update that broke, with room for a loaded machine; a
        # hang not caught would never end.
        assert took < 15.0, took
        assert result.sim_time_s == pytest.approx(2.0)  # it flew until the failing update
        assert not ours(BROKEN), "the broken planner's process outlived its failure"
        row = result.to_frame()
        assert row["status"][0] == "planner_error" and pd.isna(row["nmac"][0])


@pytest.mark.slow
def test_slow_within_its_timeout_is_flown() -> None:
    enc, cfg = flown("head-on")
    result = run_encounter(
        enc, build_external("slow", broken("slow", timeout_s=6.0), cfg), cfg, seed=0
    )
    assert result.status == "ok", result.error


@pytest.mark.slow
def test_missing_command_is_a_planner_error_row() -> None:
    enc, cfg = flown("head-on")
    missing = str(DATA / "no-such-planner")
    result = run_encounter(enc, build_external("gone", ExternalSettings((missing,)), cfg), cfg)
    assert result.status == "planner_error"
    assert "cannot start the command" in result.error and missing in result.error


def test_a_new_encounter_after_a_failure_restarts_the_process() -> None:
    feed = scenario(0, updates=6)
    planner = build_external("broken", broken("crash"), LoopConfig())
    pids = []
    for _ in range(2):
        for k, u in enumerate(feed):
            if k < 2:
                planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F)
                pids.append(planner.pid)
            else:
                with pytest.raises(ExternalPlannerError, match="crashed: exited with status 3"):
                    planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F)
                break
    assert pids[0] == pids[1] and pids[2] == pids[3] and pids[0] != pids[2]


def feed_until_it_fails(planner: ExternalPlanner, updates: int = 6) -> ExternalPlannerError:
    for u in scenario(0, updates=updates):
        try:
            planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F)
        except ExternalPlannerError as exc:
            return exc
    raise AssertionError("it did not fail")


def test_a_process_killed_by_a_signal_is_named() -> None:
    exc = feed_until_it_fails(build_external("b", broken("signal"), LoopConfig()))
    assert exc.problem == "crashed: killed by signal SIGSEGV before answering update 3 (t = 2 s)"
    assert exc.stderr_tail[-1] == "broken planner: signal at update 3"


def test_what_the_command_started_is_killed_with_it() -> None:
    # A shell that runs the planner as its child (not exec'ed): the timeout kills the group.
    script = f"{shlex.quote(sys.executable)} {shlex.quote(BROKEN)} hang; echo unreachable"
    settings = ExternalSettings(("sh", "-c", script), timeout_s=0.5)
    exc = feed_until_it_fails(build_external("b", settings, LoopConfig()))
    assert exc.problem.startswith("timeout: no answer to update 3")
    left = ours(BROKEN)
    for orphan in left:
        orphan.kill()
    assert not left


def test_a_planner_flown_again_from_the_start_is_reset() -> None:
    # The same object fed the same updates twice (its time goes back to 0 between): the
    # second pass decides as the first. Without a reset, the tracks the logic remembers from
    # the first pass would be coasted into the second's dropouts.
    feed = scenario(1)
    planner = build_external("mvp-external", reference_settings("mvp"), LoopConfig())
    passes = [
        [
            dataclasses.replace(
                planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F), latency_s=None
            )
            for u in feed
        ]
        for _ in range(2)
    ]
    assert any(d.waypoints_ned is not None for d in passes[0])
    assert passes[0] == passes[1]


def test_the_documented_example_client_keeps_the_planner_contract(tmp_path: Path) -> None:
    doc = (REPO / "docs" / "external-protocol.md").read_text()
    block = doc.split("## Example client", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    client = tmp_path / "client.py"
    client.write_text(block)
    report = check_planner(
        lambda: build_external(
            "example", ExternalSettings((sys.executable, str(client))), LoopConfig()
        )
    )
    assert report.plans > 0 and report.threats > 0


def test_a_pickled_planner_flies_with_a_process_of_its_own() -> None:
    feed = scenario(2)
    planner = build_external("mvp-external", reference_settings("mvp"), LoopConfig())
    planner.update(feed[0].time_s, feed[0].ownship, feed[0].tracks, W_S, W_F)
    copy = pickle.loads(pickle.dumps(planner))
    assert copy.pid is None
    # Both fed the whole feed, interleaved: the original's time goes back to 0 (a reset),
    # the copy starts its own process; each decides as a fresh planner.
    decided = [
        dataclasses.replace(p.update(u.time_s, u.ownship, u.tracks, W_S, W_F), latency_s=None)
        for u in feed
        for p in (planner, copy)
    ]
    assert copy.pid is not None and copy.pid != planner.pid
    assert any(d.waypoints_ned is not None for d in decided)
    assert decided[0::2] == decided[1::2]


def test_reference_keeps_the_planner_contract() -> None:
    report = check_planner(
        lambda: build_external("mvp-external", reference_settings("mvp"), LoopConfig())
    )
    assert report.plans > 0 and report.threats > 0


WORKER = textwrap.dedent("""
    import sys, time
    from harness.flight.config import LoopConfig
    from harness.flight.contract import W_F, W_S, scenario
    from harness.flight.external import ExternalSettings, build_external
    mode, script = sys.argv[1], sys.argv[2:]
    planner = build_external("p", ExternalSettings(tuple(script), timeout_s=600.0),
                             LoopConfig())
    feed = scenario(0, updates=5)
    for u in feed[:2]:
        planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F)
    print(planner.pid, flush=True)
    if mode == "exit":
        sys.exit(0)
    planner.update(feed[2].time_s, feed[2].ownship, feed[2].tracks, W_S, W_F)  # hangs
""")


@pytest.mark.slow  # each worker loads the harness (JSBSim) in a new interpreter
@pytest.mark.parametrize(
    ("end", "script"),
    [
        ("exit", [sys.executable, REFERENCE]),  # EOF on its stdin: it exits
        ("exit", [sys.executable, BROKEN, "hang"]),  # it ignores EOF: killed after the grace
        ("SIGTERM", [sys.executable, BROKEN, "hang"]),  # no atexit runs
        ("SIGKILL", [sys.executable, BROKEN, "hang"]),
    ],
    ids=["exit-reference", "exit-hang", "SIGTERM-hang", "SIGKILL-hang"],
)
def test_the_process_ends_with_the_worker(end: str, script: list[str]) -> None:
    worker = subprocess.Popen(
        [sys.executable, "-c", WORKER, end, *script],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert worker.stdout is not None
    pid = int(worker.stdout.readline())
    child = psutil.Process(pid)
    assert child.is_running()
    if end != "exit":
        time.sleep(0.5)  # the worker is waiting on the hung third update
        worker.send_signal(signal.SIGTERM if end == "SIGTERM" else signal.SIGKILL)
    worker.wait(30)
    _, alive = psutil.wait_procs([child], timeout=10)
    for orphan in alive:  # the test's own process, not left behind when it fails
        orphan.kill()
    assert not alive, f"the planner process {pid} outlived its worker ({end})"


def test_settings_are_checked_naming_the_field() -> None:
    with pytest.raises(FlightConfigError, match="^command: "):
        ExternalSettings(())
    with pytest.raises(FlightConfigError, match="^timeout_s: "):
        ExternalSettings(("x",), timeout_s=0.0)
    with pytest.raises(FlightConfigError, match="^options: "):
        ExternalSettings(("x",), options=(("a", float("nan")),))
    with pytest.raises(FlightConfigError, match="^timeout: is not a setting"):
        ExternalSettings.from_table({"command": ["x"], "timeout": 2})
    table = {"command": ["prog", "--fast"], "timeout_s": 0.5, "options": {"gain": 2}}
    assert ExternalSettings.from_table(table) == ExternalSettings(
        ("prog", "--fast"), timeout_s=0.5, options=(("gain", 2),)
    )
    assert isinstance(build_external("x", ExternalSettings(("x",)), LoopConfig()), ExternalPlanner)
    assert dataclasses.is_dataclass(ExternalSettings)
