"""kill -9 at random moments (tests/harness/kill_resume.py), the short version: a batch into a
local folder and one into S3 on moto through a Dask LocalCluster, each SIGKILLed 5 times at
random moments met through the gate and resumed each time; a sweep 3 times. The final rows
equal an uninterrupted run's of the same seed (wall and latency columns aside), the tracks
too; nothing stored is lost by a later kill, nothing is stored twice. The long version (500
encounters, 20 kills) is the same code run as a tool: docs/faults.md."""

from __future__ import annotations

import random
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from reports.rundir.parts import read_parts
from reports.rundir.store import RunStore
from tests.harness.kill_resume import kill_and_resume
from tests.short_model import VOLATILE, comparable

pytestmark = pytest.mark.slow  # flies JSBSim through the CLI

pytest.importorskip("moto")
pytest.importorskip("s3fs")

N = 30
KILLS = 5
WORKERS = 2
SEED = 23
BUCKET = "wellclear-kill-test"


@pytest.fixture(scope="module")
def s3_env() -> Iterator[dict[str, str]]:
    from tests.harness.s3_faults import moto_server

    with moto_server(BUCKET) as env:
        yield env


def batch_argv(model: Path, out: str, *extra: str) -> list[str]:
    return [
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
        str(WORKERS),
        "--chunk",
        "1",
        "--no-progress",
        *extra,
    ]


@pytest.fixture(scope="module")
def reference(
    model_file: Path, tmp_path_factory: pytest.TempPathFactory, s3_env: dict[str, str]
) -> Path:
    out = tmp_path_factory.mktemp("ref") / "run"
    done = subprocess.run(
        [sys.executable, "-m", "harness.cli", *batch_argv(model_file, str(out))],
        env=s3_env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.mark.parametrize("store", ["local", "s3"])
def test_kill_9_at_random_moments_then_resume_equals_uninterrupted(
    store: str, model_file: Path, reference: Path, s3_env: dict[str, str], tmp_path: Path
) -> None:
    out = str(tmp_path / "killed") if store == "local" else f"s3://{BUCKET}/killed"
    extra = ("--cluster", "local") if store == "s3" else ()
    tally = kill_and_resume(
        batch_argv(model_file, out, *extra),
        s3_env,
        tmp_path,
        KILLS,
        k_max=N // ((KILLS + 1) * WORKERS),
        stored=lambda: RunStore(out).stored_indices(),
        rng=random.Random(f"{store}-{SEED}"),
    )
    print(tally.line())
    assert tally.kills == KILLS and tally.ended_before_kill == 0, tally.line()
    assert tally.stored_after_kill[-1] < N  # the last kill still left work to resume
    rows = RunStore(out).read_rows()
    assert rows["batch_index"].tolist() == sorted(list(range(N)) * 2)  # none lost, none twice
    pd.testing.assert_frame_equal(comparable(rows), comparable(RunStore(reference).read_rows()))
    assert len(RunStore(out).read_tracks()) == len(RunStore(reference).read_tracks())


SWEEP_N = 6
POINTS = ("baseline", "p000", "p001")


def sweep_argv(model: Path, out: Path) -> list[str]:
    return [
        "sweep",
        "--model",
        str(model),
        "--n",
        str(SWEEP_N),
        "--seed",
        "3",
        "--out",
        str(out),
        "--set",
        "equipage.local-level.c_z=2,200",
        "--workers",
        "2",
        "--chunk",
        "1",
        "--no-progress",
    ]


def stable(rows: pd.DataFrame) -> pd.DataFrame:
    return rows[[c for c in rows.columns if not c.startswith(VOLATILE)]].reset_index(drop=True)


def test_a_sweep_killed_at_random_moments_then_resumed_equals_uninterrupted(
    model_file: Path, tmp_path: Path, s3_env: dict[str, str]
) -> None:
    whole = tmp_path / "whole"
    done = subprocess.run(
        [sys.executable, "-m", "harness.cli", *sweep_argv(model_file, whole)],
        env=s3_env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert done.returncode == 0, done.stderr
    out = tmp_path / "killed"

    def stored() -> set[int]:  # every point's encounters, point k's offset by k * SWEEP_N
        return {
            k * SWEEP_N + i
            for k, name in enumerate(POINTS)
            for i in RunStore(out / name).stored_indices()
        }

    kills = 3
    tally = kill_and_resume(
        sweep_argv(model_file, out),
        s3_env,
        tmp_path,
        kills,
        k_max=len(POINTS) * SWEEP_N // (kills + 1),
        stored=stored,
        rng=random.Random(5),
    )
    print(tally.line())
    assert tally.kills == kills and tally.ended_before_kill == 0, tally.line()
    for name in POINTS:
        pd.testing.assert_frame_equal(
            stable(read_parts(out / name)), stable(read_parts(whole / name))
        )
    pd.testing.assert_frame_equal(
        stable(pd.read_csv(out / "sweep.csv")), stable(pd.read_csv(whole / "sweep.csv"))
    )
