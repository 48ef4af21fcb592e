"""A sweep's --out and its cluster security are checked before anything is flown."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

GRID = ["--n", "1", "--set", "equipage.local-level.c_z=5,20"]


def sweep(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", "sweep", *GRID, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_an_object_store_out_is_refused_in_one_line() -> None:
    done = sweep("--out", "s3://bucket/prefix")
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0
    assert "s3://bucket/prefix: --out:" in done.stderr and "local folder" in done.stderr


def test_the_tls_files_are_checked_as_batch_checks_them(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-ca.pem"
    out = tmp_path / "sweep"
    done = sweep("--scheduler", "tls://127.0.0.1:1", "--tls-ca", str(missing), "--out", str(out))
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0
    assert str(missing) in done.stderr
    assert not out.exists()
