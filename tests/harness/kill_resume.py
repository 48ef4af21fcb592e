"""kill -9 at random moments: a command (`wellclear batch` or `sweep`) SIGKILLed `kills` times
during one batch, resumed each time, then resumed to its end.

Each round meets the command at an event, never at a guessed time: a gate (tests/harness/gate.py)
at a random K-th part of a process (before or after it is stored, at random), so the command is
known to be alive and to have stored what it holds. From there the moment is random: the kill
lands at the gate itself, or a random 0..`max_delay_s` after the gate let go (mid-flight,
mid-write, mid-commit), on the driver alone or on its whole process group. What the killed
batch's processes leave running is waited for before the resume (a resume beside a straggler is
another fault, not this one). After each kill the stored encounters are read: what was stored
must stay stored, never fewer, never one twice.

Run as a tool, the issue's long version (`python -m tests.harness.kill_resume --help`):
    python -m tests.harness.kill_resume --n 500 --kills 20 --store local
    python -m tests.harness.kill_resume --n 500 --kills 20 --store s3
It flies an uninterrupted batch of the same seed and compares the rows (wall and latency
columns aside) and the tracks, and prints a tally.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import psutil

from tests.harness.gate import Gate
from tests.short_model import comparable, write_short_model


@dataclass
class Tally:
    kills: int = 0
    ways: Counter[str] = field(default_factory=Counter)  # how each kill landed
    stored_after_kill: list[int] = field(default_factory=list)
    stragglers_killed: int = 0  # processes of a killed batch still alive after 60 s
    ended_before_kill: int = 0  # rounds whose command ended before its kill could land
    runs: int = 0

    def line(self) -> str:
        ways = ", ".join(f"{k} {v}" for k, v in sorted(self.ways.items()))
        return (
            f"{self.kills} kills ({ways}); stored after each: {self.stored_after_kill}; "
            f"{self.runs} runs; stragglers killed: {self.stragglers_killed}; ended before "
            f"the kill: {self.ended_before_kill}"
        )


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def kill_and_resume(
    argv: list[str],
    env: dict[str, str],
    work: Path,
    kills: int,
    k_max: int,
    stored: Callable[[], set[int]],
    rng: random.Random,
    max_delay_s: float = 0.5,
    timeout_s: float = 3600.0,
) -> Tally:
    """Runs `argv` (a wellclear command line after `python -m harness.cli`) `kills` times,
    each with --resume but the first, SIGKILLing each run (see the module docstring), then
    once more with --resume to its end (asserted to exit 0). stored(): the encounters stored
    now (for a sweep: of every point, offset per point)."""
    tally = Tally()
    before: set[int] = set()
    for i in range(kills):
        k = rng.randint(1, max(1, k_max))
        # hold: let go, the gated process stops again before its next part, so the kill at
        # the random moment after the go lands while the batch runs (flights of 20 Hz end fast)
        gate = Gate(work / f"gate-{i}", k, before=rng.random() < 0.5, hold=True)
        cmd = [sys.executable, "-m", "harness.cli", *argv, *(["--resume"] if i else [])]
        log = work / f"run-{i}.log"
        with log.open("w") as out:
            proc = subprocess.Popen(
                cmd, env=gate.env(env), stdout=out, stderr=out, start_new_session=True
            )
        tally.runs += 1
        family: list[psutil.Process] = []
        try:
            gate.reached(proc, timeout_s)
            at_gate = rng.random() < 1 / 3
            if not at_gate:
                gate.go()
                time.sleep(rng.uniform(0.0, max_delay_s))  # the random moment past the event
            family = _descendants(proc.pid)
            group = rng.random() < 0.5
            if proc.poll() is not None:
                tally.ended_before_kill += 1
                break
            if group:
                os.killpg(proc.pid, signal.SIGKILL)
            else:
                os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
            tally.kills += 1
            tally.ways[f"{'group' if group else 'driver'} {'at gate' if at_gate else 'after'}"] += 1
        finally:
            gate.go()  # a gated process of the killed batch goes on, finds its driver gone
            _, alive = psutil.wait_procs(family, timeout=60)
            for p in alive:
                tally.stragglers_killed += 1
                p.kill()
            gate.close()
        assert proc.returncode == -signal.SIGKILL, log.read_text()
        now = stored()  # refuses an encounter stored twice
        assert before <= now, f"stored before the kill, gone after it: {sorted(before - now)}"
        tally.stored_after_kill.append(len(now))
        before = now
    cmd = [sys.executable, "-m", "harness.cli", *argv, *(["--resume"] if tally.runs else [])]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s)
    tally.runs += 1
    assert done.returncode == 0, done.stderr
    return tally


# ---- the long version, as a tool -----------------------------------------------------------

SEED = 17
BUCKET = "wellclear-kills"


@contextmanager
def moto_env() -> Iterator[dict[str, str]]:
    """moto's S3 server in a process of its own, a bucket, and the environment reaching it."""
    from tests.harness.s3_faults import moto_server

    with moto_server(BUCKET) as env:
        yield env


def _batch_argv(
    model: Path, n: int, out: str, workers: int, extra: list[str], chunk: int = 1
) -> list[str]:
    return [
        "batch",
        "--model",
        str(model),
        "--n",
        str(n),
        "--seed",
        str(SEED),
        "--out",
        out,
        "--workers",
        str(workers),
        "--chunk",
        str(chunk),
        "--no-progress",
        *extra,
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=500)
    parser.add_argument("--kills", type=int, default=20)
    parser.add_argument("--store", choices=("local", "s3"), default="local")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rng", type=int, default=1, help="seed of the kills' randomness")
    parser.add_argument(
        "--reference",
        type=Path,
        help="an uninterrupted batch of the same --n, flown before (else flown here)",
    )
    args = parser.parse_args(argv)
    from reports.rundir.store import RunStore

    work = Path(tempfile.mkdtemp(prefix="kill-resume-"))
    model = write_short_model(work)
    print(f"work folder: {work}", flush=True)
    started = time.monotonic()
    with moto_env() as env:
        reference = args.reference or work / "reference"
        if args.reference is None:
            t0 = time.monotonic()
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
            print(f"reference: {args.n} encounters in {time.monotonic() - t0:.0f} s", flush=True)
        out = str(work / "killed") if args.store == "local" else f"s3://{BUCKET}/killed"
        extra = ["--cluster", "local"] if args.store == "s3" else []
        run = _batch_argv(model, args.n, out, args.workers, extra)
        t0 = time.monotonic()
        tally = kill_and_resume(
            run,
            env,
            work,
            args.kills,
            k_max=args.n // ((args.kills + 1) * args.workers),
            stored=lambda: RunStore(out).stored_indices(),
            rng=random.Random(args.rng),
        )
        rows, ref = RunStore(out).read_rows(), RunStore(reference).read_rows()
        equal = comparable(rows).equals(comparable(ref))
        tracks = len(RunStore(out).read_tracks()) == len(RunStore(reference).read_tracks())
        lost = len(set(ref["batch_index"]) - set(rows["batch_index"]))
        differ = _differing(rows, ref)
    print(
        f"{args.store}: {args.n} encounters, {tally.line()}; "
        f"{time.monotonic() - t0:.0f} s killed and resumed ({time.monotonic() - started:.0f} s "
        f"in all)"
    )
    print(
        f"rows equal the uninterrupted batch's: {equal}; tracks as many: {tracks}; encounters "
        f"lost: {lost}; encounters whose rows differ: {differ}"
    )
    return 0 if equal and tracks and tally.kills == args.kills else 1


def _differing(rows: pd.DataFrame, ref: pd.DataFrame) -> int:
    a, b = comparable(rows), comparable(ref)
    if len(a) != len(b) or list(a.columns) != list(b.columns):
        return len(set(b["batch_index"]) ^ set(a["batch_index"])) or len(b)
    same = (a == b) | (a.isna() & b.isna())
    return int(a.loc[~same.all(axis=1), "batch_index"].nunique())


if __name__ == "__main__":
    sys.exit(main())
