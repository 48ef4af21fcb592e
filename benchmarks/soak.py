"""The soak: one batch into S3 on moto through `--cluster local`, with driver kills, Dask worker
kills and injected S3 faults all at once, resumed until it ends; then its rows are compared
with an uninterrupted local batch's of the same seed.

    python benchmarks/soak.py [--n 2000] [--kills 20] [--every 25] [--reference DIR]

The batch: the short model (tests/short_model.py), seed 17, --workers 2, --chunk 5,
--part-size 5, into s3://wellclear-soak/soak on moto's server (a process of its own on
127.0.0.1), reached through the fault proxy (tests/harness/s3_faults.py), which answers every
--every-th request of every process with 503 SlowDown, 500, a reset connection or a 1.5 s
delay, in turn, and, once a run, loses the answer of a commit record's create after it reached
moto. Each run meets a gate (tests/harness/gate.py) at a random K-th part of one process, then
at random: SIGKILLs that Dask worker (the gate opened for good, the run goes on), and/or
SIGKILLs the driver or its process group a random 0..3 s later; a run left alone goes on to
its end. A run stopped by a fault that outlasted the retries (exit 2) is resumed like a killed
one. After --kills driver kills the batch is resumed to its end, without kills (the faults
go on).

The tally printed: the faults injected by kind, the runs, and what survived: encounters
stored (each once), the rows equal to the reference's (wall and latency columns aside), and
the encounters lost (missing, or rows differing). --reference DIR: an uninterrupted batch of
the same --n flown before (by `python -m tests.harness.kill_resume`, which uses the same
model and seed), else flown here first.
"""

from __future__ import annotations

import argparse
import os
import random
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from reports.rundir.store import RunStore  # noqa: E402
from tests.harness.gate import Gate  # noqa: E402
from tests.harness.kill_resume import _batch_argv, _descendants, _differing  # noqa: E402
from tests.harness.s3_faults import FaultProxy, moto_server  # noqa: E402
from tests.short_model import comparable, write_short_model  # noqa: E402

BUCKET = "wellclear-soak"


def _wait_gate(gate: Gate, proc: subprocess.Popen[bytes], timeout_s: float) -> int | None:
    """The pid the gate holds, or None when the run ended first."""
    deadline = time.monotonic() + timeout_s
    while not select.select([gate._reached], [], [], 0.5)[0]:
        if proc.poll() is not None:
            return None
        assert time.monotonic() < deadline, "the run reached no gate in time"
    return int(os.read(gate._reached, 4096).decode().split()[1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--kills", type=int, default=20, help="driver kills in all")
    parser.add_argument("--every", type=int, default=25, help="one S3 request in this many faulted")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rng", type=int, default=1)
    parser.add_argument("--reference", type=Path)
    args = parser.parse_args(argv)
    rng = random.Random(args.rng)
    work = Path(tempfile.mkdtemp(prefix="soak-"))
    model = write_short_model(work)
    print(f"work folder: {work}", flush=True)
    started = time.monotonic()
    tally: Counter[str] = Counter()
    with moto_server(BUCKET) as env:
        reference = args.reference or work / "reference"
        if args.reference is None:
            done = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "harness.cli",
                    *_batch_argv(model, args.n, str(reference), args.workers, []),
                ],
                env=env,
                capture_output=True,
                text=True,
            )
            assert done.returncode == 0, done.stderr
        proxy = FaultProxy(int(env["AWS_ENDPOINT_URL"].rsplit(":", 1)[1]), every=args.every)
        faulty = {**env, "AWS_ENDPOINT_URL": proxy.url}
        url = f"s3://{BUCKET}/soak"
        run = _batch_argv(
            model, args.n, url, args.workers, ["--cluster", "local", "--part-size", "5"], chunk=5
        )
        before: set[int] = set()
        i = 0
        while True:
            killing = tally["driver kills"] < args.kills
            k = rng.randint(1, max(1, args.n // (5 * (args.kills + 1) * args.workers)))
            gate = Gate(work / f"gate-{i}", k, before=rng.random() < 0.5)
            proxy.lose_answer = "/commits/"
            cmd = [sys.executable, "-m", "harness.cli", *run, *(["--resume"] if i else [])]
            with (work / f"run-{i}.log").open("w") as log:
                proc = subprocess.Popen(
                    cmd,
                    env=gate.env(faulty) if killing else faulty,
                    stdout=log,
                    stderr=log,
                    start_new_session=True,
                )
            i += 1
            tally["runs"] += 1
            family: list[psutil.Process] = []
            killed = False
            try:
                pid = _wait_gate(gate, proc, 3600) if killing else None
                if pid is not None:
                    worker = rng.random() < 0.5
                    if worker and pid != proc.pid:
                        os.kill(pid, signal.SIGKILL)
                        tally["worker kills"] += 1
                    gate.open_for_good()
                    if not worker or rng.random() < 0.5:
                        time.sleep(rng.uniform(0.0, 3.0))  # a random moment past the event
                        family = _descendants(proc.pid)
                        if proc.poll() is None:
                            group = rng.random() < 0.5
                            if group:
                                os.killpg(proc.pid, signal.SIGKILL)
                            else:
                                os.kill(proc.pid, signal.SIGKILL)
                            killed = True
                            tally["driver kills"] += 1
                            whom = "the group" if group else "the driver alone"
                            tally[f"driver kills, of them {whom}"] += 1
                code = proc.wait()
            finally:
                gate.open_for_good()
                _, alive = psutil.wait_procs(family, timeout=60)
                for p in alive:
                    tally["stragglers killed"] += 1
                    p.kill()
                gate.close()
            now = RunStore(url).stored_indices()  # refuses an encounter stored twice
            lost = before - now
            assert not lost, f"stored, then gone: {sorted(lost)}"
            before = now
            if killed:
                continue
            if code == 0:
                break
            assert code == 2, (work / f"run-{i - 1}.log").read_text()
            tally["runs stopped by a fault outlasting the retries"] += 1
            assert tally["runs"] < 10 * (args.kills + 5), "the batch never ends"
        proxy.close()
        rows, ref = RunStore(url).read_rows(), RunStore(reference).read_rows()
        equal = comparable(rows).equals(comparable(ref))
        tracks = len(RunStore(url).read_tracks()) == len(RunStore(reference).read_tracks())
        missing = len(set(ref["batch_index"]) - set(rows["batch_index"]))
        differ = _differing(rows, ref)
        stored = len(RunStore(url).stored_indices())
    print(f"soak: n {args.n}, {time.monotonic() - started:.0f} s")
    print("faults injected:")
    for kind, count in sorted(proxy.tally.items()):
        print(f"  S3 {kind}: {count}")
    for kind in sorted(tally):
        print(f"  {kind}: {tally[kind]}")
    print(
        f"survived: {stored} of {args.n} encounters stored, each once; rows equal the "
        f"uninterrupted batch's: {equal}; tracks as many: {tracks}"
    )
    print(f"rows lost: {missing} encounters missing, {differ} with rows differing")
    return 0 if equal and tracks and not missing and not differ else 1


if __name__ == "__main__":
    sys.exit(main())
