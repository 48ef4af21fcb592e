"""A batch into an object store, for real: moto's S3 server on 127.0.0.1 (a process of its
own), a Dask LocalCluster whose workers write the parts, a driver SIGKILLed mid-batch and
resumed; the rows equal a local batch's of the same seed. Credentials come from the AWS_*
environment variables only, and reach neither the manifest nor the logs."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import psutil
import pytest

from reports.rundir.commits import Commit
from reports.rundir.errors import LockLost, RunDirLocked
from reports.rundir.files import OBJECT_LOCK, S3_ATTEMPTS, json_text, parquet_bytes
from reports.rundir.locks import claim, holder_token
from reports.rundir.parts import clean, write_part
from reports.rundir.store import RunStore
from tests.harness.gate import Gate
from tests.harness.s3_faults import KINDS, FaultProxy
from tests.short_model import comparable

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

pytest.importorskip("moto")
s3fs = pytest.importorskip("s3fs")

N = 6
SEED = 11
BUCKET = "wellclear-test"
SECRET = "not-a-real-secret-Zq8w3"  # must appear in no stored object and no log line


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def s3_env() -> Iterator[dict[str, str]]:
    """moto's server mode in a process of its own; the environment that reaches it."""
    port = free_port()
    log = open(os.devnull, "w")  # noqa: SIM115 - closed below
    server = subprocess.Popen(
        [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
        stdout=log,
        stderr=log,
        start_new_session=True,
    )
    env = {
        "AWS_ACCESS_KEY_ID": "wellclear-test-key",
        "AWS_SECRET_ACCESS_KEY": SECRET,
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
        "AWS_DEFAULT_REGION": "us-east-1",
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert server.poll() is None, "moto's server did not start"
                assert time.monotonic() < deadline, "moto's server did not listen in time"
                time.sleep(0.2)
        fs().mkdir(BUCKET)
        yield {**os.environ, **env}
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        server.terminate()
        server.wait(timeout=30)
        log.close()


def fs() -> object:
    return s3fs.S3FileSystem(skip_instance_cache=True)


def batch_args(model_file: Path, out: str) -> list[str]:
    return [
        "batch",
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        out,
        "--no-progress",
    ]


def wellclear(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


@pytest.fixture(scope="module")
def reference(
    model_file: Path, tmp_path_factory: pytest.TempPathFactory, s3_env: dict[str, str]
) -> Path:
    """An uninterrupted local batch; chunks of 3 stored as parts of at most 2."""
    out = tmp_path_factory.mktemp("ref") / "run"
    done = wellclear(
        *batch_args(model_file, str(out)),
        "--workers",
        "2",
        "--chunk",
        "3",
        "--part-size",
        "2",
        env=s3_env,
    )
    assert done.returncode == 0, done.stderr
    return out


def test_parts_hold_part_size_encounters_whatever_the_chunk(reference: Path) -> None:
    names = [p.name for p in RunStore(reference).part_files()]
    assert names == [
        "part-00000000-00000001.parquet",
        "part-00000002-00000002.parquet",
        "part-00000003-00000004.parquet",
        "part-00000005-00000005.parquet",
    ]


def committed(prefix: str, store: object = None) -> list[str]:
    """The commit records under prefix (store: an S3FileSystem to reuse, when polling fast)."""
    try:
        return sorted((store or fs()).ls(f"{BUCKET}/{prefix}/commits", refresh=True))  # type: ignore[attr-defined]
    except FileNotFoundError:
        return []


def test_a_killed_s3_batch_resumed_on_a_dask_cluster_equals_the_local_batch(
    model_file: Path, reference: Path, s3_env: dict[str, str], tmp_path: Path
) -> None:
    url = f"s3://{BUCKET}/killed"
    # One worker, one encounter a part: killed at the first commit, most are still to fly.
    args = [*batch_args(model_file, url), "--cluster", "local", "--workers", "1", "--chunk", "1"]
    logs = tmp_path / "first.log"
    # Killed while its one worker waits at the gate after its first commit: exactly 1 of N
    # stored, whatever the load (the gate the lock tests ran 50 times in a row under two busy
    # loops; this test itself was run 3 times: docs/faults.md).
    gate = Gate(tmp_path / "gate", 1)
    with logs.open("w") as log:
        first = subprocess.Popen(
            [sys.executable, "-m", "harness.cli", *args],
            env=gate.env(s3_env),
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        _, part = gate.reached(first)
        workers = psutil.Process(first.pid).children(recursive=True)
        os.kill(first.pid, signal.SIGKILL)  # the driver, mid-batch
        first.wait(timeout=60)
        index = int(part.split("-")[1])
        assert RunStore(url).stored_indices() == {index}
        gate.go()  # the gated worker goes on: it finds no scheduler, and stops
        _, alive = psutil.wait_procs(workers, timeout=30)
        for proc in alive:  # none should be; none may write during the resume
            proc.kill()
        gate.close()
    again = wellclear(*args, "--resume", env=s3_env)
    assert again.returncode == 0, again.stderr
    assert "took over the run directory's lock" in again.stderr
    assert f"pid {first.pid}" in again.stderr
    rows = RunStore(url).read_rows()
    assert rows["batch_index"].tolist() == sorted(list(range(N)) * 2)  # none lost, none twice
    pd.testing.assert_frame_equal(comparable(rows), comparable(RunStore(reference).read_rows()))
    assert len(RunStore(url).read_tracks()) == len(RunStore(reference).read_tracks())
    # Every part once, each with its commit record, and the lock released.
    store = fs()
    names = {
        p.rsplit("/", 1)[-1].removesuffix(".parquet")
        for p in store.ls(f"{BUCKET}/killed/parts", refresh=True)
    }  # type: ignore[attr-defined]
    assert names == {p.rsplit("/", 1)[-1].removesuffix(".json") for p in committed("killed")}
    assert not store.exists(f"{BUCKET}/killed/{OBJECT_LOCK}")  # type: ignore[attr-defined]
    # No credential in the manifest, any stored object, or the logs.
    manifest = json.loads(store.cat_file(f"{BUCKET}/killed/manifest.json"))  # type: ignore[attr-defined]
    assert manifest["command"].count(url) == 1 and len(manifest["resumes"]) == 1
    for key in store.find(f"{BUCKET}/killed"):  # type: ignore[attr-defined]
        data = store.cat_file(key)  # type: ignore[attr-defined]
        assert SECRET.encode() not in data and b"wellclear-test-key" not in data, key
    for text in (logs.read_text(), again.stdout, again.stderr):
        assert SECRET not in text and "wellclear-test-key" not in text
    # The report reads the s3:// run, and writes beside its parts.
    report = wellclear("report", url, env=s3_env)
    assert report.returncode == 0, report.stderr
    assert report.stdout.strip() == f"{url}/report.html"
    html = store.cat_file(f"{BUCKET}/killed/report.html").decode()  # type: ignore[attr-defined]
    assert f"{N} encounters" in html or str(N) in html
    local = json.loads((reference / "summary.json").read_text())
    remote = json.loads(store.cat_file(f"{BUCKET}/killed/summary.json"))  # type: ignore[attr-defined]
    assert remote["n_encounters"] == local["n_encounters"] == N
    assert remote["equipages"].keys() == local["equipages"].keys()
    for eq in local["equipages"]:
        assert remote["equipages"][eq]["n_nmac"] == local["equipages"][eq]["n_nmac"]


@pytest.mark.parametrize("when", ["after", "before"])
def test_a_dask_worker_killed_mid_chunk_loses_nothing_and_stores_nothing_twice(
    when: str, model_file: Path, reference: Path, s3_env: dict[str, str], tmp_path: Path
) -> None:
    """--cluster local, chunks of 3 stored as parts of 1: the first Dask worker to store its
    first part (after) or to be about to (before) is held there by the gate, mid-chunk, and
    SIGKILLed. Dask runs its chunk again on a worker alive; the part it committed is not
    flown again, the others are; the rows equal the local pool's, none stored twice."""
    url = f"s3://{BUCKET}/worker-killed-{when}"
    args = [
        *batch_args(model_file, url),
        "--cluster",
        "local",
        "--workers",
        "2",
        "--chunk",
        "3",
        "--part-size",
        "1",
    ]
    gate = Gate(tmp_path / "gate", 1, before=when == "before")
    logs = tmp_path / "batch.log"
    with logs.open("w") as log:
        batch = subprocess.Popen(
            [sys.executable, "-m", "harness.cli", *args],
            env=gate.env(s3_env),
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        try:
            pid, part = gate.reached(batch)
            worker = psutil.Process(pid)
            # A worker process of the cluster (the nannies live in the driver), not the driver.
            assert pid != batch.pid and worker.parent().pid == batch.pid
            held = RunStore(url).stored_parts()
            assert (part in held) == (when == "after")  # its chunk's first part, or none
            worker.send_signal(signal.SIGKILL)
            worker.wait(timeout=60)  # gone (reaped by the driver; TimeoutExpired if not)
        finally:
            gate.open_for_good()  # the other worker, and the one the nanny starts anew
        assert batch.wait(timeout=900) == 0, logs.read_text()
        gate.close()
    rows = RunStore(url).read_rows()
    assert rows["batch_index"].tolist() == sorted(list(range(N)) * 2)  # none lost, none twice
    pd.testing.assert_frame_equal(comparable(rows), comparable(RunStore(reference).read_rows()))
    assert len(RunStore(url).read_tracks()) == len(RunStore(reference).read_tracks())
    records = committed(url.removeprefix(f"s3://{BUCKET}/"))
    assert len(records) == N  # one record a part, one part an encounter
    if when == "after":  # the killed worker's part was kept, not flown and stored again
        assert part in RunStore(url).stored_parts()


def test_readers_ignore_a_part_without_its_commit_record(
    reference: Path, s3_env: dict[str, str]
) -> None:
    url = f"s3://{BUCKET}/uncommitted"
    store = fs()
    manifest = (reference / "manifest.json").read_bytes()
    store.pipe_file(f"{BUCKET}/uncommitted/manifest.json", manifest)  # type: ignore[attr-defined]
    rows = RunStore(reference).read_rows()
    tracks = RunStore(reference).read_tracks()
    with claim(url, "batch", "test") as lock:
        write_part(
            url,
            [0, 1],
            rows[rows["batch_index"] <= 1],
            tracks[tracks["batch_index"] <= 1],
            writer=lock.token,
        )
    # What a worker killed between the part and its commit record leaves.
    part = rows[rows["batch_index"] == 2]
    store.pipe_file(
        f"{BUCKET}/uncommitted/parts/part-00000002-00000002.parquet",  # type: ignore[attr-defined]
        parquet_bytes(part),
    )
    # And what one of a killed batch leaves when it commits after the next holder cleaned up:
    # a record without its part.
    orphan = Commit("part-00000003-00000003.parquet", (3,), 2, {}, "killed-token")
    store.pipe_file(
        f"{BUCKET}/uncommitted/commits/part-00000003-00000003.json",  # type: ignore[attr-defined]
        json_text(orphan.to_dict()).encode(),
    )
    assert RunStore(url).stored_indices() == {0, 1}
    assert set(RunStore(url).read_rows()["batch_index"]) == {0, 1}
    with claim(url, "batch", "test") as lock:
        clean(url)
        left = {p.rsplit("/", 1)[-1] for p in store.ls(f"{BUCKET}/uncommitted/parts", refresh=True)}  # type: ignore[attr-defined]
        assert left == {"part-00000000-00000001.parquet"}
        assert not store.exists(f"{BUCKET}/uncommitted/commits/part-00000002-00000002.json")  # type: ignore[attr-defined]
        # The holder flies encounter 3 again: its record replaces one the killed batch made.
        store.pipe_file(
            f"{BUCKET}/uncommitted/commits/part-00000003-00000003.json",  # type: ignore[attr-defined]
            json_text(orphan.to_dict()).encode(),
        )
        write_part(
            url,
            [3],
            rows[rows["batch_index"] == 3],
            tracks[tracks["batch_index"] == 3],
            writer=lock.token,
        )
        with pytest.raises(RuntimeError, match="stored twice"):  # but never its own
            write_part(
                url,
                [3],
                rows[rows["batch_index"] == 3],
                tracks[tracks["batch_index"] == 3],
                writer=lock.token,
            )
    assert RunStore(url).stored_indices() == {0, 1, 3}
    assert set(RunStore(url).read_rows()["batch_index"]) == {0, 1, 3}


def test_one_writer_at_a_time_on_s3(model_file: Path, s3_env: dict[str, str]) -> None:
    url = f"s3://{BUCKET}/locked"
    with claim(url, "batch", "wellclear batch A") as lock:
        with pytest.raises(RunDirLocked) as err:
            claim(url, "batch", "wellclear batch B")
        assert err.value.holder is not None and err.value.holder.command == "wellclear batch A"
        refused = wellclear(*batch_args(model_file, url), "--workers", "1", env=s3_env)
        assert refused.returncode == 2
        assert "in use by pid" in refused.stderr and "wellclear batch A" in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
        # A part is committed only under the holder's token.
        empty = pd.DataFrame(
            {"batch_index": [0], "encounter_id": ["e"], "equipage": ["none"], "status": ["ok"]}
        )
        with pytest.raises(LockLost):
            write_part(url, [0], empty, pd.DataFrame(), writer="not-the-token")
        assert lock.token and holder_token(url) == lock.token
    assert holder_token(url) is None  # released
    # A record left by a process of this host that is gone is stale: taken over.
    dead = {
        "pid": 2**22 + 12345,
        "host": socket.gethostname(),
        "started_utc": "then",
        "command": "old",
        "token": "t0",
        "renewed": time.time(),
    }
    fs().pipe_file(f"{BUCKET}/locked/{OBJECT_LOCK}", json.dumps(dead).encode())  # type: ignore[attr-defined]
    with claim(url, "batch", "new") as lock:
        assert lock.stale is not None and lock.stale.command == "old"
    # One of another host, renewed just now, is not.
    alive = {**dead, "host": "elsewhere.invalid"}
    fs().pipe_file(f"{BUCKET}/locked/{OBJECT_LOCK}", json.dumps(alive).encode())  # type: ignore[attr-defined]
    with pytest.raises(RunDirLocked):
        claim(url, "batch", "new")


@pytest.mark.parametrize(
    ("out", "says"),
    [
        ("nosuchproto://bucket/prefix", "unknown protocol 'nosuchproto'"),
        ("s3://KEY:SECRET@bucket/prefix", "holds credentials"),
        ("s3://no-such-bucket-here/prefix", "no such bucket"),
        ("s3://", "expected PROTOCOL://BUCKET/PREFIX"),
    ],
)
def test_a_bad_store_url_is_one_line_and_exit_2(
    out: str, says: str, model_file: Path, s3_env: dict[str, str]
) -> None:
    done = wellclear(*batch_args(model_file, out), "--workers", "1", env=s3_env)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and says in done.stderr, done.stderr
    assert "KEY:SECRET" not in done.stderr and "Traceback" not in done.stderr


def test_an_unreachable_endpoint_is_one_line_and_exit_2(
    model_file: Path, s3_env: dict[str, str]
) -> None:
    env = {**s3_env, "AWS_ENDPOINT_URL": f"http://127.0.0.1:{free_port()}"}
    done = wellclear(*batch_args(model_file, f"s3://{BUCKET}/x"), "--workers", "1", env=env)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "cannot reach the store" in done.stderr and "--out" in done.stderr
    assert SECRET not in done.stderr


def test_a_damaged_s3_part_is_refused_by_name_and_set_aside_whole(s3_env: dict[str, str]) -> None:
    """On moto: a part whose bytes were flipped, and one whose tracks are gone, are found by
    their commit records' sha256; a resume is refused naming the first; set_aside moves both
    (part, tracks, record) under damaged/, where they are kept byte for byte."""
    from reports.rundir.checks import DamagedPart, damaged_parts, set_aside
    from tests.harness.test_store import manifest, ok_rows, tracks

    url = f"s3://{BUCKET}/damaged"
    with RunStore.open(url, manifest(), resume=False) as store:
        for i in range(3):
            store.write_part([i], ok_rows([i]), tracks([i]))
    store_fs = fs()
    key = f"{BUCKET}/damaged/parts/part-00000000-00000000.parquet"
    data = bytearray(store_fs.cat_file(key))  # type: ignore[attr-defined]
    data[len(data) // 3] ^= 0xFF
    store_fs.pipe_file(key, bytes(data))  # type: ignore[attr-defined]
    store_fs.rm(f"{BUCKET}/damaged/tracks/part-00000002-00000002.parquet")  # type: ignore[attr-defined]
    found = damaged_parts(url)
    assert [d.part for d in found] == [
        "part-00000000-00000000.parquet",
        "part-00000002-00000002.parquet",
    ]
    assert "truncated or altered" in found[0].problem and "missing" in found[1].problem
    with pytest.raises(DamagedPart) as err:
        RunStore.open(url, manifest(), resume=True)
    assert err.value.path == f"{url}/parts/part-00000000-00000000.parquet"
    assert "(and 1 more)" in err.value.problem and f"wellclear repair {url}" in err.value.problem
    with claim(url, "batch", "test") as _:
        aside = set_aside(url, found)
    assert aside.startswith(f"{url}/damaged/")
    prefix = aside.removeprefix("s3://")
    assert store_fs.cat_file(f"{prefix}/parts/part-00000000-00000000.parquet") == bytes(data)  # type: ignore[attr-defined]
    assert store_fs.exists(f"{prefix}/commits/part-00000002-00000002.json")  # type: ignore[attr-defined]
    assert RunStore(url).stored_indices() == {1}  # the rest flies again on a resume
    assert damaged_parts(url) == []


@pytest.fixture
def proxy(s3_env: dict[str, str]) -> Iterator[FaultProxy]:
    """A fault-injecting proxy (tests/harness/s3_faults.py) in front of the moto server."""
    faults = FaultProxy(int(s3_env["AWS_ENDPOINT_URL"].rsplit(":", 1)[1]))
    try:
        yield faults
    finally:
        faults.close()


def test_transient_s3_faults_are_retried_and_lose_nothing(
    model_file: Path, reference: Path, s3_env: dict[str, str], proxy: FaultProxy
) -> None:
    """Every 4th request of the batch (driver and workers) answered 503 SlowDown, 500, a reset
    connection or 1.5 s late: botocore's standard retries ride them out."""
    url = f"s3://{BUCKET}/faulty"
    env = {**s3_env, "AWS_ENDPOINT_URL": proxy.url}
    done = wellclear(
        *batch_args(model_file, url), "--workers", "2", "--chunk", "3", "--part-size", "2", env=env
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert all(proxy.tally[kind] >= 2 for kind in KINDS), proxy.tally  # each kind, and again
    pd.testing.assert_frame_equal(
        comparable(RunStore(url).read_rows()), comparable(RunStore(reference).read_rows())
    )
    assert len(RunStore(url).read_tracks()) == len(RunStore(reference).read_tracks())


def test_a_fault_outlasting_the_retries_stops_the_batch_in_one_line_and_resumes(
    model_file: Path,
    reference: Path,
    s3_env: dict[str, str],
    proxy: FaultProxy,
    tmp_path: Path,
) -> None:
    """Once the worker stored part 1 (held at the gate), every PUT of a part answers 503
    SlowDown: the next part fails after S3_ATTEMPTS attempts, and the batch stops in one line
    naming the store, keeping part 1 and releasing its lock; the resume, the store healed,
    gives the reference rows."""
    url = f"s3://{BUCKET}/outlasting"
    proxy.every = 0
    args = [*batch_args(model_file, url), "--workers", "1", "--chunk", "1"]
    gate = Gate(tmp_path / "gate", 1)
    env = {**s3_env, "AWS_ENDPOINT_URL": proxy.url}
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *args],
        env=gate.env(env),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        gate.reached(proc)
        proxy.down = "/parts/"
    finally:
        gate.go()
        _, err = proc.communicate(timeout=300)
        gate.close()
    assert proc.returncode == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith(
        f"wellclear: error: {url}: --out: cannot reach the store "
        "(parts/part-00000001-00000001.parquet): "
    )
    assert line.endswith("Please reduce your request rate.")  # SlowDown's message
    assert proxy.tally["503 SlowDown"] == S3_ATTEMPTS, proxy.faulted  # the bound, no more
    proxy.down = None
    assert RunStore(url).stored_indices() == {0}
    assert not fs().exists(f"{BUCKET}/outlasting/{OBJECT_LOCK}")  # type: ignore[attr-defined]
    again = wellclear(*args, "--resume", env=s3_env)
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(url).read_rows()), comparable(RunStore(reference).read_rows())
    )


@pytest.mark.parametrize("path", ["/commits/", f"/{OBJECT_LOCK}"])
def test_a_conditional_create_whose_answer_is_lost_is_taken_for_its_own(
    path: str, model_file: Path, reference: Path, s3_env: dict[str, str], proxy: FaultProxy
) -> None:
    """The first PUT of a commit record (or of the lock record) reaches moto, and its answer
    is lost (a reset connection): botocore retries the create and meets the object it made
    itself (412). The writer knows it for its own, so the batch goes on: nothing refused as
    stored twice, no lock refused to its own holder."""
    url = f"s3://{BUCKET}/lost-answer-{path.strip('/').split('.')[0]}"
    proxy.every = 0
    proxy.lose_answer = path
    env = {**s3_env, "AWS_ENDPOINT_URL": proxy.url}
    done = wellclear(
        *batch_args(model_file, url), "--workers", "2", "--chunk", "3", "--part-size", "2", env=env
    )
    assert proxy.tally["reset after the store"] == 1, proxy.faulted
    assert done.returncode == 0, done.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(url).read_rows()), comparable(RunStore(reference).read_rows())
    )
    assert not fs().exists(f"{url.removeprefix('s3://')}/{OBJECT_LOCK}")  # type: ignore[attr-defined]
