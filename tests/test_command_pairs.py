"""No command overwrites what another command wrote: for every pair of the commands that write
into one directory (run, batch, batch --resume, sample, report, and run and batch with
--force), the second one, given the directory the first left, either refuses with exit 2 and
one line, changing nothing (bytes and mtimes), or works and leaves every file of the first as
it was. run and batch own their folder: one sample wrote is not theirs (refused), and one they
wrote before is replaced only with --force (docs/overwrite-and-import.md).

The one planned exception is a batch's report: `wellclear batch` ends by writing it and
`wellclear report` exists to rebuild it, so after batch or report, a report or a batch --resume
rebuilds encounters.csv, summary.json and summary.csv (byte for byte the same) and report.html,
and leaves the store (parts/, tracks/, manifest.json but for the resume it records) untouched.
JSBSim flies every run and batch here; the encounters are short.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from encounters.random_model import sample_file
from harness.cli.main import main
from reports.rundir.manifest import read_manifest
from tests.short_model import write_short_model

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

REPORT_FILES = ("encounters.csv", "summary.json", "summary.csv")
FIRSTS = ("run", "batch", "sample", "report")
SECONDS = ("run", "run --force", "batch", "batch --force", "batch --resume", "sample", "report")

# What the second command does with the directory the first left.
REFUSED, WORKS, REBUILDS, REPLACES = "refused", "works", "rebuilds", "replaces"
EXPECTED = {
    ("run", "run"): REFUSED,
    ("run", "run --force"): REPLACES,
    ("run", "batch"): REFUSED,
    ("run", "batch --force"): REFUSED,
    ("run", "batch --resume"): REFUSED,
    ("run", "sample"): WORKS,
    ("run", "report"): REFUSED,
    ("batch", "run"): REFUSED,
    ("batch", "run --force"): REFUSED,
    ("batch", "batch"): REFUSED,
    ("batch", "batch --force"): REPLACES,
    ("batch", "batch --resume"): REBUILDS,
    ("batch", "sample"): WORKS,
    ("batch", "report"): REBUILDS,
    ("sample", "run"): REFUSED,
    ("sample", "run --force"): REFUSED,
    ("sample", "batch"): REFUSED,
    ("sample", "batch --force"): REFUSED,
    ("sample", "batch --resume"): REFUSED,
    ("sample", "sample"): WORKS,
    ("sample", "report"): REFUSED,
    ("report", "run"): REFUSED,
    ("report", "run --force"): REFUSED,
    ("report", "batch"): REFUSED,
    ("report", "batch --force"): REPLACES,
    ("report", "batch --resume"): REBUILDS,
    ("report", "sample"): WORKS,
    ("report", "report"): REBUILDS,
}


@dataclasses.dataclass(frozen=True)
class Inputs:
    model: Path
    encounter: Path


def argv(command: str, out: Path, inputs: Inputs) -> list[str]:
    batch = [
        "batch",
        "--model",
        str(inputs.model),
        "--n",
        "1",
        "--seed",
        "5",
        "--out",
        str(out),
        "--equipage",
        "none",
        "--workers",
        "1",
        "--no-progress",
    ]
    return {
        "run": ["run", str(inputs.encounter), "--out", str(out), "--equipage", "none"],
        "run --force": [
            "run",
            str(inputs.encounter),
            "--out",
            str(out),
            "--equipage",
            "none",
            "--force",
        ],
        "batch": batch,
        "batch --force": [*batch, "--force"],
        "batch --resume": [*batch, "--resume"],
        "sample": [
            "sample",
            "--model",
            str(inputs.model),
            "--n",
            "1",
            "--seed",
            "5",
            "--out",
            str(out),
        ],
        "report": ["report", str(out)],
    }[command]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Inputs:
    folder = tmp_path_factory.mktemp("inputs")
    model = write_short_model(folder)
    name, text = sample_file(8, 0, str(model))
    encounter = folder / name
    encounter.write_text(text)
    return Inputs(model, encounter)


@pytest.fixture(scope="module")
def firsts(inputs: Inputs, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The directory each first command leaves (report: run on a batch's directory)."""
    root = tmp_path_factory.mktemp("firsts")
    out: dict[str, Path] = {}
    for first in ("run", "batch", "sample"):
        out[first] = root / first
        assert main(argv(first, out[first], inputs)) == 0, first
    out["report"] = Path(shutil.copytree(out["batch"], root / "report"))
    assert main(argv("report", out["report"], inputs)) == 0
    return out


Snapshot = dict[str, tuple[bytes, int]]


def snapshot(folder: Path) -> Snapshot:
    return {
        str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def unchanged(before: Snapshot, after: Snapshot, keep: Callable[[str], bool]) -> list[str]:
    """The files of before (those keep() selects) that changed or went."""
    return [name for name, value in before.items() if keep(name) and after.get(name) != value]


@pytest.mark.parametrize(("first", "second"), sorted(EXPECTED))
def test_the_second_command_refuses_or_leaves_the_first_ones_files(
    first: str,
    second: str,
    firsts: dict[str, Path],
    inputs: Inputs,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    folder = Path(shutil.copytree(firsts[first], tmp_path / "out"))  # copy2 keeps the mtimes
    before = snapshot(folder)
    manifest_before = read_manifest(folder) if (folder / "manifest.json").exists() else None
    capsys.readouterr()
    code = main(argv(second, folder, inputs))
    err = capsys.readouterr().err
    after = snapshot(folder)
    expected = EXPECTED[(first, second)]

    if expected == REFUSED:
        assert code == 2, err
        (line,) = err.strip().splitlines()
        assert line.startswith("wellclear: error: ") and str(folder) in line
        assert after == before  # not a byte, not an mtime, not a new file (not even a lock)
        return
    assert code == 0, err
    assert err == ""
    if expected == WORKS:
        if first != second:
            assert unchanged(before, after, lambda name: True) == []
        return
    if expected == REPLACES:  # the same command's output written anew: a new manifest
        assert after["manifest.json"] != before["manifest.json"]
        assert read_manifest(folder).resumes == ()
        assert set(after) >= {name for name in before if not name.startswith("parts/")}
        return

    # REBUILDS: the store is left alone; the report's data files come out the same.
    def store(name: str) -> bool:
        return name.startswith(("parts/", "tracks/"))

    assert unchanged(before, after, store) == []
    for name in REPORT_FILES:
        assert after[name][0] == before[name][0], name
    assert manifest_before is not None
    manifest_after = read_manifest(folder)
    if second == "report":
        assert after["manifest.json"] == before["manifest.json"]
    else:  # a resume records itself in the manifest, and changes nothing else of it
        assert len(manifest_after.resumes) == len(manifest_before.resumes) + 1
        assert dataclasses.replace(manifest_after, resumes=manifest_before.resumes) == (
            manifest_before
        )


def test_every_pair_is_covered() -> None:
    assert set(EXPECTED) == {(a, b) for a in FIRSTS for b in SECONDS}
