"""A lock holder that hangs, neither dead nor renewing: its whole process group SIGSTOPped
while its worker is held by the gate (tests/harness/gate.py) just before storing its second
part. On S3 (moto) a second writer is refused naming it, then takes the lock over once the
record is older than the staleness it states, never before; the hung batch, woken (SIGCONT)
while the other holds the lock, writes nothing more into the store and stops in one line; the
resume gives an uninterrupted batch's rows. In a local folder the kernel's flock outlives no
process and is never taken from a live one: the second writer is refused for as long as the
holder is stopped, and the holder, woken, finishes its batch."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from reports.rundir.errors import RunDirLocked
from reports.rundir.files import OBJECT_LOCK
from reports.rundir.locks import STALE_ENV, claim
from reports.rundir.store import RunStore
from tests.harness.gate import Gate
from tests.short_model import comparable

pytestmark = pytest.mark.slow  # flies JSBSim through the CLI

pytest.importorskip("moto")
s3fs = pytest.importorskip("s3fs")

N = 6
SEED = 13
BUCKET = "wellclear-hung"
STALE_S = 20.0  # the hung holder's stated staleness (WELLCLEAR_LOCK_STALE_S of its environment)


@pytest.fixture(scope="module")
def s3_env() -> Iterator[dict[str, str]]:
    from tests.harness.s3_faults import moto_server

    with moto_server(BUCKET) as env:
        yield env


def batch_argv(model: Path, out: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "harness.cli",
        "batch",
        "--model",
        str(model),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        out,
        "--workers",
        "1",
        "--chunk",
        "1",
        "--no-progress",
    ]


@pytest.fixture(scope="module")
def reference(
    model_file: Path, tmp_path_factory: pytest.TempPathFactory, s3_env: dict[str, str]
) -> Path:
    out = tmp_path_factory.mktemp("ref") / "run"
    done = subprocess.run(
        batch_argv(model_file, str(out)), env=s3_env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr
    return out


def objects(prefix: str) -> dict[str, str]:
    """Every object under the prefix, with its ETag (a rewrite with other bytes changes it)."""
    found = s3fs.S3FileSystem(skip_instance_cache=True).find(prefix, detail=True)
    return {k: str(v.get("ETag")) for k, v in found.items()}


def lock_record(prefix: str) -> dict[str, object]:
    data = s3fs.S3FileSystem(skip_instance_cache=True).cat_file(f"{prefix}/{OBJECT_LOCK}")
    value: dict[str, object] = json.loads(data)
    return value


def test_a_hung_s3_holder_is_refused_then_taken_over_after_its_staleness_and_writes_no_more(
    model_file: Path, reference: Path, s3_env: dict[str, str], tmp_path: Path
) -> None:
    url = f"s3://{BUCKET}/hung"
    prefix = url.removeprefix("s3://")
    gate = Gate(tmp_path / "gate", 2, before=True)
    env = gate.env({**s3_env, STALE_ENV: str(STALE_S)})
    proc = subprocess.Popen(
        batch_argv(model_file, url),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        gate.reached(proc)  # one part stored, the worker about to store its second
        os.killpg(proc.pid, signal.SIGSTOP)  # driver, renewal thread, worker: all hung
        assert RunStore(url).stored_indices() == {0}
        record = lock_record(prefix)
        assert record["pid"] == proc.pid and record["stale_after_s"] == STALE_S
        refused, lock = 0, None
        deadline = time.monotonic() + 10 * STALE_S
        while lock is None:
            assert time.monotonic() < deadline, f"never taken over ({refused} refusals)"
            seen = lock_record(prefix)  # the hung holder's last renewal may land late
            renewed = float(seen["renewed"])  # type: ignore[arg-type]
            asked = time.time()
            try:
                lock = claim(url, "batch", "wellclear batch --resume (the test)")
            except RunDirLocked as err:
                assert err.holder is not None and err.holder.pid == proc.pid
                refused += 1
                time.sleep(0.25)  # staleness is a time: measured, not waited on as an event
        assert refused >= 1  # refused while the staleness had not passed
        assert asked - renewed >= STALE_S  # taken over only after it, never before
        assert lock.stale is not None and lock.stale.pid == proc.pid
        before = objects(prefix)
        # The hung batch wakes while the lock is another's: its worker goes on to store its
        # second part, and must not.
        os.killpg(proc.pid, signal.SIGCONT)
        gate.go()
        _, err = proc.communicate(timeout=300)
        after = objects(prefix)
        lock.release()
    finally:
        gate.go()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGCONT)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        gate.close()
    assert proc.returncode == 2, err
    (line,) = err.strip().splitlines()
    assert "another process holds the run directory now" in line, line
    assert after == before  # not one object written or rewritten after the takeover
    again = subprocess.run(
        [*batch_argv(model_file, url), "--resume"],
        env=s3_env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(url).read_rows()), comparable(RunStore(reference).read_rows())
    )
    assert len(RunStore(url).read_tracks()) == len(RunStore(reference).read_tracks())


def test_a_hung_local_holder_keeps_its_lock_until_it_wakes_and_finishes(
    model_file: Path, reference: Path, s3_env: dict[str, str], tmp_path: Path
) -> None:
    out = tmp_path / "hung"
    gate = Gate(tmp_path / "gate", 2, before=True)
    proc = subprocess.Popen(
        batch_argv(model_file, str(out)),
        env=gate.env(s3_env),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        gate.reached(proc)
        os.killpg(proc.pid, signal.SIGSTOP)
        refused = subprocess.run(
            [*batch_argv(model_file, str(out)), "--resume"],
            env=s3_env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert refused.returncode == 2, refused.stderr
        assert f"in use by pid {proc.pid}" in refused.stderr
        assert RunStore(out).stored_indices() == {0}
        os.killpg(proc.pid, signal.SIGCONT)
        gate.go()
        _, err = proc.communicate(timeout=600)
    finally:
        gate.go()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGCONT)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        gate.close()
    assert proc.returncode == 0, err
    pd.testing.assert_frame_equal(
        comparable(RunStore(out).read_rows()), comparable(RunStore(reference).read_rows())
    )


def test_a_holder_not_renewed_for_half_its_staleness_writes_nothing(
    s3_env: dict[str, str],
) -> None:
    """The lease: the record still holds the writer's token, but was last renewed 61 s ago of
    a stated 120 s (what a holder that hung 61 s, or whose renewals failed that long, leaves):
    its writers store nothing, not even the tracks, though no one took the lock over."""
    from reports.rundir.errors import LockLost
    from reports.rundir.parts import write_part
    from tests.harness.test_store import ok_rows, tracks

    url = f"s3://{BUCKET}/lapsed"
    prefix = url.removeprefix("s3://")
    store = s3fs.S3FileSystem(skip_instance_cache=True)
    with claim(url, "batch", "test") as lock:
        write_part(url, [0], ok_rows([0]), tracks([0]), writer=lock.token)  # renewed just now
        record = {**lock_record(prefix), "renewed": time.time() - 61.0, "stale_after_s": 120.0}
        store.pipe_file(f"{prefix}/{OBJECT_LOCK}", json.dumps(record).encode())
        before = objects(prefix)
        with pytest.raises(LockLost, match=r"not renewed for 6\d s .* after 120 s"):
            write_part(url, [1], ok_rows([1]), tracks([1]), writer=lock.token)
        assert objects(prefix) == before
