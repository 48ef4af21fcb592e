"""`wellclear export` and `wellclear import` from the command line: they write what they say,
refuse bad input with one line and exit 2, and never replace a file."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import encounters
from harness.cli.main import main

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

DATA = Path(__file__).parent / "data"
BAD = DATA / "bad_daa"
DAA = DATA / "daa"


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    done = _cli(
        "run", str(encounters.library_file("head-on")), "--out", str(out), "--equipage", "both"
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.mark.parametrize("fmt", ["daa", "acmi", "csv"])
def test_export_writes_each_format(run_dir: Path, tmp_path: Path, fmt: str) -> None:
    out = tmp_path / f"head-on.{fmt}"
    done = _cli("export", str(run_dir), "--equipage", "none", "--format", fmt, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    text = out.read_text()
    first = {
        "daa": "# wellclear export",
        "acmi": "FileType=text/acmi/tacview",
        "csv": "t_s,object,",
    }[fmt]
    assert text.startswith(first)
    assert "head-on (none)" in done.stdout


def test_export_then_import_then_run(run_dir: Path, tmp_path: Path) -> None:
    daa, toml = tmp_path / "h.daa", tmp_path / "h.toml"
    assert main(["export", str(run_dir), "--format", "daa", "--rate", "10", "--out", str(daa)]) == 0
    assert main(["import", str(daa), "--out", str(toml)]) == 0
    imported = encounters.load(toml)  # a valid encounter file
    assert imported.intruders[0].track is not None
    assert imported.duration_s == pytest.approx(130.0, abs=0.11)
    assert main(["run", str(toml), "--out", str(tmp_path / "again"), "--equipage", "none"]) == 0


@pytest.mark.parametrize("name", sorted(p.name for p in BAD.glob("*.daa")))
def test_import_refuses_a_bad_file_in_one_line(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.toml"
    assert main(["import", str(BAD / name), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"wellclear: error: {BAD / name}: line ")
    assert not out.exists()


def test_import_in_a_fresh_process_is_one_line(tmp_path: Path) -> None:
    done = _cli("import", str(BAD / "time-backwards.daa"), "--out", str(tmp_path / "x.toml"))
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"wellclear: error: {BAD / 'time-backwards.daa'}: line 8: time 0.5 s is before the "
        "previous row's 1 s"
    ]


def test_import_and_export_never_replace_a_file(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    kept = tmp_path / "kept"
    kept.write_text("another command's file\n")
    assert main(["import", str(DAA / "head-on.daa"), "--out", str(kept)]) == 2
    assert main(["export", str(run_dir), "--format", "csv", "--out", str(kept)]) == 2
    assert kept.read_text() == "another command's file\n"
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all("--out" in line and "never replaces" in line for line in err)


def test_an_encounter_the_ownship_cannot_fly_imports_and_run_refuses_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An encounter file is data: import writes it; run and validate refuse it for the
    flown aircraft's envelope, in one line."""
    fast = tmp_path / "fast.daa"
    text = (DAA / "head-on.daa").read_text().replace(" 43.0 0.0 ", " 250.0 0.0 ")
    fast.write_text(text)
    toml = tmp_path / "f.toml"
    assert main(["import", str(fast), "--out", str(toml)]) == 0
    capsys.readouterr()
    for argv in (["validate", str(toml)], ["run", str(toml), "--out", str(tmp_path / "r")]):
        assert main(argv) == 2
        (err,) = capsys.readouterr().err.strip().splitlines()
        assert f"{toml}: ownship.airspeed_mps: " in err and "outside the ownship's" in err
    assert not (tmp_path / "r").exists()


def test_export_bad_arguments(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.daa"
    assert main(["export", str(run_dir), "--format", "daa", "--rate", "20", "--out", str(out)]) == 2
    assert (
        main(["export", str(run_dir), "--format", "daa", "--encounter", "nope", "--out", str(out)])
        == 2
    )
    assert main(["export", str(tmp_path), "--format", "daa", "--out", str(out)]) == 2
    assert (
        main(
            ["export", str(run_dir), "--format", "acmi", "--reference", "north", "--out", str(out)]
        )
        == 2
    )
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 4
    assert "--rate: 20 Hz asked, the run directory stores 10 Hz" in err[0]
    assert "--encounter: no encounter 'nope'" in err[1]
    assert "manifest.json" in err[2]
    assert "--reference" in err[3]
    assert not out.exists()
