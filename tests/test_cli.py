"""The CLI lists its commands and explains each; bad arguments are one clean line."""

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli.main import COMMANDS, build_parser, main

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

README = Path(__file__).parents[1] / "README.md"


def _listed_commands(help_text: str) -> list[str]:
    """The subcommands in `wellclear --help`'s COMMAND list, in order (argparse indents a name
    by four spaces; its help's continuation lines by more)."""
    section = help_text.split("\n  COMMAND\n", 1)[1].split("\n\n", 1)[0]
    return [m.group(1) for m in re.finditer(r"^ {4}(\S+)", section, re.MULTILINE)]


def test_help_lists_every_command() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "harness.cli", "--help"], capture_output=True, text=True, check=True
    ).stdout
    # The commands README's table documents, in its order: the help lists exactly those.
    documented = re.findall(r"^\| `wellclear ([\w-]+)", README.read_text(), re.MULTILINE)
    assert documented == [
        "run",
        "batch",
        "sweep",
        "report",
        "validate",
        "sample",
        "models",
        "equipages",
        "check-equipage",
        "bench",
        "export",
        "import",
        "repair",
    ]
    assert _listed_commands(out) == documented
    assert list(COMMANDS) == documented


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_help(name: str) -> None:
    parser = build_parser()
    buf = io.StringIO()
    with pytest.raises(SystemExit) as exc, contextlib.redirect_stdout(buf):
        parser.parse_args([name, "--help"])
    assert exc.value.code == 0
    text = buf.getvalue()
    assert text.startswith(f"usage: wellclear {name}")
    assert len(text.splitlines()) > 3  # the long help (module docstring) and the options


def test_sample_bad_arguments_one_clean_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s"
    assert main(["sample", "--n", "0", "--seed", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wellclear: error: arguments: --n: must be a positive integer, got 0"
    assert main(["sample", "--n", "1", "--seed", "-1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wellclear: error: arguments: --seed: must be >= 0, got -1"
    assert not out.exists()


@pytest.mark.parametrize("kind", ["file", "proc"])
def test_sample_out_that_cannot_be_created_exits_2(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "taken"
    out.write_text("keep me\n")
    target = out if kind == "file" else Path("/proc/wellclear-no-such/x")
    assert main(["sample", "--n", "2", "--seed", "1", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(target) in err and "--out" in err
    assert out.read_text() == "keep me\n"


def test_sample_bad_model_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "s"
    assert main(["sample", "--n", "1", "--seed", "1", "--out", str(out), "--model", "nope"]) == 2
    assert not out.exists()


def test_bench_finds_every_benchmark_script() -> None:
    from harness.cli.bench import BENCHMARKS, benchmarks_dir

    missing = [name for name in BENCHMARKS if not (benchmarks_dir() / f"{name}.py").is_file()]
    assert missing == []
