"""A full disk, for real: a batch into a small tmpfs (mounted here: the test needs root) that
a ballast file fills while the batch's one worker waits at the gate after its second part. The
next part cannot be written: the batch stops with one line naming the file and the space
left, leaves no temporary file and releases its lock; once the ballast is gone, --resume
completes with the rows of a batch that never ran short."""

from __future__ import annotations

import errno
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from reports.rundir.store import RunStore
from tests.harness.gate import Gate
from tests.short_model import comparable

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 4
SEED = 9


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


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=32m", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def fill(path: Path) -> None:
    """Write zeros into path until the file system has no space left."""
    block = b"\0" * (1 << 16)
    with path.open("wb", buffering=0) as fh:
        while True:
            try:
                fh.write(block)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                break
    small = b"\0" * 512
    with path.open("ab", buffering=0) as fh:  # the last bytes too
        while True:
            try:
                fh.write(small)
            except OSError:
                return


def test_a_full_disk_stops_the_batch_in_one_line_and_the_resume_completes(
    model_file: Path, small_disk: Path, tmp_path: Path
) -> None:
    reference = tmp_path / "reference"
    done = wellclear(*batch_args(model_file, reference))
    assert done.returncode == 0, done.stderr

    out = small_disk / "run"
    gate = Gate(tmp_path / "gate", 2)
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *batch_args(model_file, out)],
        env=gate.env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        gate.reached(proc)
        ballast = small_disk / "ballast"
        fill(ballast)
    finally:
        gate.go()
        _, err = proc.communicate(timeout=600)
        gate.close()
    assert proc.returncode == 2, err
    (line,) = err.strip().splitlines()
    head, free, tail = re.fullmatch(r"(.*\()([\d,]+)( bytes free .*)", line).groups()  # type: ignore[union-attr]
    assert head + tail == (
        f"wellclear: error: {out / 'tracks' / 'part-00000002-00000002.parquet'}: --out: cannot "
        "write: no space left on device ( bytes free on the file system of "
        f"{out / 'tracks'}); the parts stored are whole: free some space, then the same "
        "command with --resume continues"
    )
    # The space it states was too little for the file it could not write.
    assert (
        int(free.replace(",", ""))
        < (reference / "tracks" / "part-00000002-00000002.parquet").stat().st_size
    )
    assert not [p for p in out.rglob(".tmp-*")]  # nothing half-written
    assert RunStore(out).stored_indices() == {0, 1}
    assert (out / ".lock").read_text() == ""  # released

    ballast.unlink()
    again = wellclear(*batch_args(model_file, out), "--resume")
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(out).read_rows()), comparable(RunStore(reference).read_rows())
    )
    assert len(RunStore(out).read_tracks()) == len(RunStore(reference).read_tracks())
