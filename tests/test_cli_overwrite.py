"""What a command may overwrite (docs/overwrite-and-import.md): a folder wellclear did not
write is refused, naming the file the command would replace; an earlier output of the same
command is replaced only with --force, never another command's; --resume into a folder that
does not exist is an error; sample never replaces a file that was edited. Each refusal is one
line, exit 2, before anything is flown, and leaves the folder as it was (bytes and mtimes).
The runs and batches that fly here fly JSBSim, on the short model's encounters."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import encounters
from encounters.random_model import sample_file
from harness.cli.main import main
from tests.short_model import write_short_model

HEAD_ON = encounters.library_file("head-on")

Snapshot = dict[str, tuple[bytes, int]]


def snapshot(folder: Path) -> Snapshot:
    return {
        str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("wellclear: error: "), err
    return err


def users_folder(tmp_path: Path, *names: str) -> Path:
    folder = tmp_path / "mine"
    folder.mkdir()
    for name in names:
        (folder / name).write_text(f"the user's {name}\n")
    return folder


def batch_argv(out: Path, model: Path, seed: int = 5) -> list[str]:
    return [
        "batch",
        "--model",
        str(model),
        "--n",
        "1",
        "--seed",
        str(seed),
        "--out",
        str(out),
        "--equipage",
        "none",
        "--workers",
        "1",
        "--no-progress",
    ]


def sweep_argv(out: Path) -> list[str]:
    return [
        "sweep",
        "--n",
        "1",
        "--out",
        str(out),
        "--set",
        "equipage.local-level.c_z=50,150",
        "--workers",
        "1",
        "--no-progress",
    ]


# -- a folder wellclear did not write ---------------------------------------------------------


def test_run_refuses_a_users_folder_naming_the_file_it_would_replace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = users_folder(tmp_path, "notes.txt", "summary.json")
    before = snapshot(folder)
    assert main(["run", str(HEAD_ON), "--out", str(folder), "--force"]) == 2
    err = one_line(capsys)
    assert f"{folder / 'summary.json'}: --out: " in err and "would replace" in err, err
    assert snapshot(folder) == before


def test_batch_refuses_a_users_folder_naming_the_file_it_would_replace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = users_folder(tmp_path, "report.html", "encounters.csv")
    before = snapshot(folder)
    for extra in ([], ["--force"]):
        assert main(["batch", "--encounters", str(HEAD_ON), "--out", str(folder), *extra]) == 2
        err = one_line(capsys)
        assert f"{folder / 'encounters.csv'}: --out: " in err and "would replace" in err, err
    assert snapshot(folder) == before


def test_a_folder_of_other_files_is_refused_naming_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = users_folder(tmp_path, "notes.txt")
    for argv in (
        ["run", str(HEAD_ON), "--out", str(folder)],
        ["batch", "--encounters", str(HEAD_ON), "--out", str(folder)],
        sweep_argv(folder),
    ):
        assert main(argv) == 2
        assert f"{folder / 'notes.txt'}: --out: the folder holds files wellclear did not " in (
            one_line(capsys)
        )
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]


def test_resume_into_a_folder_that_does_not_exist_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "typo"
    assert main(["batch", "--encounters", str(HEAD_ON), "--out", str(missing), "--resume"]) == 2
    assert f"{missing}: --resume: no such directory: nothing to resume" in one_line(capsys)
    assert main([*sweep_argv(missing), "--resume"]) == 2
    assert f"{missing}: --resume: no such directory" in one_line(capsys)
    assert not missing.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["batch", "--encounters", str(HEAD_ON), "--out", str(empty), "--resume"]) == 2
    assert f"{empty}: --resume: holds no batch to resume" in one_line(capsys)
    assert list(empty.iterdir()) == []


def test_force_and_resume_together_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "b"
    argv = ["batch", "--encounters", str(HEAD_ON), "--out", str(out), "--resume", "--force"]
    assert main(argv) == 2
    assert "arguments: --force: replaces the earlier output, --resume continues it" in (
        one_line(capsys)
    )
    assert not out.exists()


# -- an earlier output: --force, and only of the same command ---------------------------------


@pytest.fixture(scope="module")
def short(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The short model and one of its encounters (a flight of about 30 s)."""
    folder = tmp_path_factory.mktemp("inputs")
    model = write_short_model(folder)
    name, text = sample_file(8, 0, str(model))
    (folder / name).write_text(text)
    return model, folder / name


@pytest.mark.slow  # flies JSBSim
def test_run_replaces_an_earlier_run_only_with_force(
    short: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, encounter = short
    out = tmp_path / "run"
    assert main(["run", str(encounter), "--out", str(out), "--equipage", "both"]) == 0
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    capsys.readouterr()
    assert main(["run", str(encounter), "--out", str(out), "--equipage", "none"]) == 2
    err = one_line(capsys)
    assert f"{out / 'manifest.json'}: --out: the directory already holds an earlier " in err
    assert "pass --force to replace it" in err
    assert snapshot(out) == before
    assert main(["run", str(encounter), "--out", str(out), "--equipage", "none", "--force"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["equipage"] == "none"  # one equipage now, where two were
    assert (out / "notes.txt").read_text() == "mine\n"


@pytest.mark.slow  # flies JSBSim
def test_batch_replaces_an_earlier_batch_only_with_force_and_never_a_run(
    short: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, encounter = short
    out = tmp_path / "batch"
    assert main(batch_argv(out, model, seed=5)) == 0
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    capsys.readouterr()
    assert main(batch_argv(out, model, seed=6)) == 2
    err = one_line(capsys)
    assert f"{out / 'manifest.json'}: --out: the directory already holds a batch; pass " in err
    assert "--force to replace it" in err
    assert snapshot(out) == before
    assert main([*batch_argv(out, model, seed=6), "--force"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["seed"] == 6 and manifest["resumes"] == []
    after = snapshot(out)
    parts = [name for name in after if name.startswith("parts/")]
    assert len(parts) == 1 and after[parts[0]][0] != before[parts[0]][0]  # seed 6's rows
    assert after["encounters.csv"][0] != before["encounters.csv"][0]
    assert (out / "notes.txt").read_text() == "mine\n"

    # never a folder another command wrote, with --force or without
    ran = tmp_path / "ran"
    assert main(["run", str(encounter), "--out", str(ran), "--equipage", "none"]) == 0
    before = snapshot(ran)
    capsys.readouterr()
    for extra in ([], ["--force"]):
        assert main([*batch_argv(ran, model), *extra]) == 2
        assert "holds the output of `wellclear run`" in one_line(capsys)
    assert main(["run", str(encounter), "--out", str(out), "--force"]) == 2
    assert "holds the output of `wellclear batch`" in one_line(capsys)
    assert snapshot(ran) == before


# -- sample: a file edited by hand is never replaced ------------------------------------------


def test_sample_never_replaces_an_edited_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    argv = ["sample", "--n", "2", "--seed", "5", "--out", str(out)]
    assert main(argv) == 0
    first = out / "rnd-5-0.toml"
    encounters.load(first)  # the stamp line is a comment: the file stays an encounter file
    before = snapshot(out)
    assert main(argv) == 0  # the same files again: left as they are
    assert snapshot(out) == before
    edited = first.read_text().replace("duration_s = ", "duration_s = 1", 1)
    first.write_text(edited)
    before = snapshot(out)
    capsys.readouterr()
    for extra in ([], ["--force"]):
        assert main([*argv, *extra]) == 2
        err = one_line(capsys)
        assert f"{first}: --out: exists, edited since `wellclear sample` wrote it" in err, err
        assert snapshot(out) == before  # rnd-5-1.toml not rewritten either


def test_sample_replaces_its_own_earlier_file_only_with_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    model = write_short_model(tmp_path)
    assert main(["sample", "--n", "1", "--seed", "5", "--out", str(out)]) == 0
    before = snapshot(out)
    capsys.readouterr()
    other = ["sample", "--n", "1", "--seed", "5", "--out", str(out), "--model", str(model)]
    assert main(other) == 2
    err = one_line(capsys)
    assert f"{out / 'rnd-5-0.toml'}: --out: exists, written by an earlier `wellclear sample`" in err
    assert snapshot(out) == before
    assert main([*other, "--force"]) == 0
    assert "model 'short'" in (out / "rnd-5-0.toml").read_text()
    # a file sample did not write (no stamp) is not its to replace
    (out / "rnd-5-0.toml").write_text(sample_file(5, 0)[1])
    assert main(["sample", "--n", "1", "--seed", "5", "--out", str(out), "--force"]) == 2
    assert "edited since `wellclear sample` wrote it or not written by it" in one_line(capsys)


@pytest.mark.slow  # flies JSBSim
def test_sweep_replaces_an_earlier_sweep_only_with_force(
    short: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model, _ = short
    out = tmp_path / "sweep"

    def argv(values: str) -> list[str]:
        return [
            "sweep",
            "--model",
            str(model),
            "--n",
            "1",
            "--seed",
            "3",
            "--out",
            str(out),
            "--set",
            f"equipage.local-level.c_z={values}",
            "--workers",
            "1",
            "--no-progress",
        ]

    assert main(argv("50,150")) == 0
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    capsys.readouterr()
    assert main(argv("500")) == 2
    err = one_line(capsys)
    assert f"{out / 'manifest.json'}: --out: the directory already holds a sweep; pass " in err
    assert snapshot(out) == before
    assert main([*argv("500"), "--force"]) == 0
    grid = json.loads((out / "sweep.json").read_text())["grid"]
    assert grid == {"equipage.local-level.c_z": [500]}, grid
    points = sorted(p.name for p in out.iterdir() if p.name.startswith("p"))
    assert points == ["p000"]  # the old p001 went with the old sweep
    assert sorted(p.name for p in (out / "configs").iterdir()) == ["p000.toml"]
    assert (out / "notes.txt").read_text() == "mine\n"
