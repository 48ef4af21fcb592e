"""A real tiny batch (`wellclear batch --n 4`, JSBSim flying every run), once per session, for the
report's tests; and the report built from it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

BATCH_SEED = 1
BATCH_N = 4


def run_batch(out: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """`wellclear batch ... --out OUT` in a fresh process; fails the test on a non-zero exit."""
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        "batch",
        *args,
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="session")
def batch_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The pristine run directory of a 4-encounter batch of the default model, seed 1."""
    out = tmp_path_factory.mktemp("batch") / "run"
    run_batch(out, "--model", "default", "--n", str(BATCH_N), "--seed", str(BATCH_SEED))
    return out


@pytest.fixture()
def run_copy(batch_dir: Path, tmp_path: Path) -> Path:
    """A copy of the batch's run directory that a test may change."""
    return Path(shutil.copytree(batch_dir, tmp_path / "run"))


@pytest.fixture(scope="session")
def built_report(batch_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """report.html rebuilt by reports.build_report from a copy of the batch."""
    import reports

    copy = Path(shutil.copytree(batch_dir, tmp_path_factory.mktemp("built") / "run"))
    return reports.build_report(copy)


def library_variant(tmp: Path, filename: str, **changes: object) -> Path:
    """The library's head-on encounter with fields replaced, written as an encounter file."""
    import dataclasses

    import encounters

    base = encounters.load(encounters.library_file("head-on"))
    ownship = changes.pop("ownship", None)
    encounter = dataclasses.replace(base, **changes)  # type: ignore[arg-type]
    if ownship is not None:
        encounter = dataclasses.replace(encounter, ownship=ownship)
    path = tmp / filename
    encounters.dump(encounter, path)
    return path


@pytest.fixture(scope="session")
def hostile_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real one-encounter batch whose encounter id and file name are markup."""
    tmp = tmp_path_factory.mktemp("hostile")
    path = library_variant(
        tmp,
        "evil<b>&'x.toml",
        id="<script>alert(1)</script>",
        description="<img src=x onerror=alert(2)> & co",
    )
    out = tmp / "run"
    run_batch(out, "--encounters", str(path), "--n", "1")
    return out


@pytest.fixture(scope="session")
def failed_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real batch where every run fails: 30 m up, its mission at the 5 m floor, in a 10 m/s
    downdraft, the ownship meets the terrain (a mission underground is refused as input)."""
    import dataclasses

    import encounters

    tmp = tmp_path_factory.mktemp("failed")
    head_on = encounters.load(encounters.library_file("head-on"))
    ownship = dataclasses.replace(
        head_on.ownship, position_ned=(0.0, 0.0, -30.0), waypoints_ned=((2860.0, 0.0, -5.0),)
    )
    environment = dataclasses.replace(head_on.environment, wind_ned=(0.0, 0.0, 10.0))
    path = library_variant(
        tmp, "into-the-ground.toml", id="into-the-ground", ownship=ownship, environment=environment
    )
    out = tmp / "run"
    run_batch(out, "--encounters", str(path), "--n", "2")
    return out


@pytest.fixture()
def empty_batch(batch_dir: Path, tmp_path: Path) -> Path:
    """A batch stopped before its first part was written: its manifest and an empty parts/."""
    run = tmp_path / "empty"
    (run / "parts").mkdir(parents=True)
    (run / "tracks").mkdir()
    shutil.copy(batch_dir / "manifest.json", run / "manifest.json")
    return run


@pytest.fixture(scope="session")
def flown_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`wellclear run` of the library's head-on encounter, both equipages: its directory."""
    out = tmp_path_factory.mktemp("flown") / "head-on"
    library = Path(__file__).parents[2] / "encounters" / "library" / "head-on.toml"
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        "run",
        str(library),
        "--out",
        str(out),
        "--equipage",
        "both",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    return out
