"""A damaged part, for real: a batch's part truncated, with bytes flipped, or without its
tracks is found by its commit record's sha256; `wellclear batch --resume` and `wellclear report`
refuse the directory naming the part (exit 2, one line, nothing touched); `wellclear repair`
moves it aside (kept) and flies its encounters again, and the rows equal the intact batch's.
A run directory written before records carried checksums still reads."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from reports.rundir.store import RunStore
from tests.short_model import comparable

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 4
SEED = 5
DAMAGED = "part-00000002-00000002.parquet"


def batch_args(model_file: Path, out: Path) -> list[str]:
    return [
        "batch",
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--equipage",
        "none",
        "--workers",
        "1",
        "--chunk",
        "1",
        "--no-progress",
    ]


def wellclear(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def intact(model_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("intact") / "run"
    done = wellclear(*batch_args(model_file, out))
    assert done.returncode == 0, done.stderr
    return out


def truncate(run: Path) -> None:
    part = run / "parts" / DAMAGED
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])


def flip(run: Path) -> None:
    part = run / "parts" / DAMAGED
    data = bytearray(part.read_bytes())
    for k in range(len(data) // 3, len(data) // 3 + 8):  # inside the data, not the footer
        data[k] ^= 0xFF
    part.write_bytes(bytes(data))


def lose_tracks(run: Path) -> None:
    (run / "tracks" / DAMAGED).unlink()


def snapshot(run: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in run.rglob("*") if p.is_file() and p.name != ".lock"}


@pytest.mark.parametrize(
    ("damage", "problem"),
    [
        (truncate, "truncated or altered"),
        (flip, "truncated or altered"),
        (lose_tracks, f"its tracks (tracks/{DAMAGED}) are missing"),
    ],
    ids=["truncated", "flipped", "tracks-missing"],
)
def test_a_damaged_part_is_refused_by_name_then_repaired_to_the_intact_rows(
    intact: Path, model_file: Path, tmp_path: Path, damage: object, problem: str
) -> None:
    run = tmp_path / "run"
    shutil.copytree(intact, run)
    damage(run)  # type: ignore[operator]
    bad = (run / "parts" / DAMAGED).read_bytes()
    before = snapshot(run)
    for proc in (
        wellclear("report", str(run)),
        wellclear(*batch_args(model_file, run), "--resume"),
    ):
        assert proc.returncode == 2, proc.stderr
        (line,) = proc.stderr.strip().splitlines()
        assert line.startswith(f"wellclear: error: {run / 'parts' / DAMAGED}: sha256: {problem}")
        assert f"`wellclear repair {run}`" in line and "Traceback" not in proc.stderr
    assert snapshot(run) == before  # refused: nothing touched, no report from the bad part

    fixed = wellclear("repair", str(run))
    assert fixed.returncode == 0, fixed.stderr
    assert f"1 damaged part(s) moved to {run / 'damaged'}/" in fixed.stderr
    (aside,) = (run / "damaged").iterdir()
    assert (aside / "parts" / DAMAGED).read_bytes() == bad  # kept, not deleted
    assert (run / "parts" / DAMAGED).is_file()  # flown again (its wall times differ)
    pd.testing.assert_frame_equal(
        comparable(RunStore(run).read_rows()), comparable(RunStore(intact).read_rows())
    )
    assert len(RunStore(run).read_tracks()) == len(RunStore(intact).read_tracks())
    again = wellclear("report", str(run))
    assert again.returncode == 0, again.stderr


def test_a_run_directory_written_before_checksums_still_reads(intact: Path, tmp_path: Path) -> None:
    """No commits/ folder (a local run written before records): read unchecked, as before."""
    run = tmp_path / "old"
    shutil.copytree(intact, run)
    shutil.rmtree(run / "commits")
    report = wellclear("report", str(run))
    assert report.returncode == 0, report.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(run).read_rows()), comparable(RunStore(intact).read_rows())
    )
