"""One writer at a time, with real processes: a second `wellclear batch --resume` (or a report)
started while a batch runs into the same --out is refused naming the holder; the lock a killed
batch leaves is taken over by the next one; the rows are stored once each."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pandas as pd
import psutil
import pytest

from reports.rundir.store import RunStore
from tests.harness.gate import Gate

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 6
SEED = 11


def batch_args(model_file: Path, out: Path, n: int = N) -> list[str]:
    return [
        "batch",
        "--model",
        str(model_file),
        "--n",
        str(n),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--equipage",
        "none",
        "--no-progress",
    ]


def wellclear(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def start_batch(
    model_file: Path, out: Path, gate: Gate, pipes: bool = True
) -> subprocess.Popen[str]:
    """A real batch, one encounter a part, one worker, in a process of its own, stopped by
    the gate after its gate.k-th part (without pipes, when it is to be killed: its worker
    processes would hold them open a while)."""
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        *batch_args(model_file, out),
        "--workers",
        "1",
        "--chunk",
        "1",
    ]
    pipe = subprocess.PIPE if pipes else subprocess.DEVNULL
    return subprocess.Popen(
        cmd, start_new_session=True, stdout=pipe, stderr=pipe, text=True, env=gate.env()
    )


def holder(out: Path) -> dict[str, object]:
    value: dict[str, object] = json.loads((out / ".lock").read_text())
    return value


def test_a_second_writer_is_refused_naming_the_holder(model_file: Path, tmp_path: Path) -> None:
    """The first batch's worker waits at the gate after its first part, the driver holding
    the lock, while the second batch and the report are refused; no sleep decides it. Proved
    with the test below: both passed 50 runs in a row (fresh pytest processes, 10:36-11:36 UTC on
    2026-12-25 at e9c4c89) beside two `python -c 'while 1: pass'` loads on the shared 2-core
    machine, 1-minute load 4.2-10.7 (docs/faults.md)."""
    out = tmp_path / "run"
    gate = Gate(tmp_path / "gate", 1)
    first = start_batch(model_file, out, gate)
    try:
        pid, part = gate.reached(first)
        assert pid != first.pid and part == "part-00000000-00000000.parquet"  # a pool worker
        record = holder(out)
        assert record["pid"] == first.pid and record["host"] == socket.gethostname()
        before = {p: p.read_bytes() for p in (out / "parts").glob("part-*.parquet")}
        assert [p.name for p in before] == [part]
        second = wellclear(*batch_args(model_file, out), "--resume", "--workers", "1")
        report = wellclear("report", str(out))
        assert first.poll() is None  # held at the gate, by construction
    finally:
        gate.go()
        _, err = first.communicate(timeout=600)
        gate.close()
    assert first.returncode == 0, err
    for proc in (second, report):
        assert proc.returncode == 2, proc.stderr
        (line,) = proc.stderr.strip().splitlines()
        assert line.startswith(f"wellclear: error: {out}: ") and "Traceback" not in proc.stderr
        assert f"in use by pid {first.pid} on {socket.gethostname()}" in line
        assert "wellclear batch" in line  # the holder's command
    assert "--out" in second.stderr and "--resume" not in second.stderr.split("since")[0]
    # The refused commands changed nothing the first one wrote, and flew nothing.
    for path, data in before.items():
        assert path.read_bytes() == data
    rows = RunStore(out).read_rows()
    assert len(rows) == N and not rows.duplicated(["batch_index", "equipage"]).any()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_encounters"] == N
    assert (out / ".lock").read_text() == ""  # released


def test_a_killed_writers_lock_is_taken_over(model_file: Path, tmp_path: Path) -> None:
    """Killed while its worker waits at the gate after the second part: exactly 2 of N
    stored. Proved 50 runs in a row under two busy loops, with the test above."""
    out = tmp_path / "run"
    gate = Gate(tmp_path / "gate", 2)
    first = start_batch(model_file, out, gate, pipes=False)
    gate.reached(first)
    workers = psutil.Process(first.pid).children(recursive=True)
    os.kill(first.pid, signal.SIGKILL)  # the driver, mid-batch: no chance to release
    first.wait(timeout=60)
    _, alive = psutil.wait_procs(workers, timeout=15)  # they stop themselves, gated or not
    gate.close()
    assert not alive, "the workers outlived their driver"
    stale = holder(out)
    assert stale["pid"] == first.pid  # its record is left behind
    assert RunStore(out).stored_indices() == {0, 1}
    again = wellclear(*batch_args(model_file, out), "--resume", "--workers", "1")
    assert again.returncode == 0, again.stderr
    assert "took over the run directory's lock" in again.stderr
    assert f"pid {first.pid}" in again.stderr
    rows = RunStore(out).read_rows()
    assert rows["batch_index"].tolist() == list(range(N))
    assert rows["status"].eq("ok").all()
    assert (out / ".lock").read_text() == ""


def test_report_refuses_a_store_holding_a_run_twice(model_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    done = wellclear(*batch_args(model_file, out, 2), "--chunk", "1", "--workers", "1")
    assert done.returncode == 0, done.stderr
    # Two writers at once (before the lock) stored encounter 1 in two parts.
    part = out / "parts" / "part-00000001-00000001.parquet"
    pd.read_parquet(part).to_parquet(out / "parts" / "part-00000001-00000002.parquet")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    report = wellclear("report", str(out))
    assert report.returncode == 2
    (line,) = report.stderr.strip().splitlines()
    assert line == (
        f"wellclear: error: {out / 'parts'}: batch_index, equipage: batch_index 1 equipage none "
        "is stored twice (in part-00000001-00000001.parquet, part-00000001-00000002.parquet)"
    )
    resume = wellclear(*batch_args(model_file, out, 2), "--resume", "--workers", "1")
    assert resume.returncode == 2
    (line,) = resume.stderr.strip().splitlines()
    assert line == (
        f"wellclear: error: {out / 'parts'}: batch_index: encounter 1 is stored twice (in "
        "part-00000001-00000001.parquet, part-00000001-00000002.parquet)"
    )
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
