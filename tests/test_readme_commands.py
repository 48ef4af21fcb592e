"""The README is an entrance, and what it says of the commands is true: its command table has a
row per command, each naming only flags the command takes and every argument it requires; the
commands it shows parse; its set-up commands are the ones CI runs; it links only to files that
exist, and stays under 200 lines. (Every flag of every command: docs/cli.md, which
tests/test_docs.py holds to the parser.)"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli.main import COMMANDS, build_parser, version
from tests.test_docs import arguments, command_problems, named, shown_commands

ROOT = Path(__file__).parents[1]
README = ROOT / "README.md"
INSTALL_AND_RUN = (
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && "
    "wellclear batch --n 300 --seed 1 --out runs/demo"
)
INSTALL_AND_TEST = (
    "python3 -m venv .venv && . .venv/bin/activate && pip install --require-hashes -r "
    ".ci/lock.txt && pip install --no-deps --no-build-isolation -e . && pytest -q"
)
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z-]*")


def readme() -> str:
    return README.read_text(encoding="utf-8")


def commands_section() -> str:
    return readme().split("## The commands", 1)[1].split("\n## ", 1)[0]


def readme_row(name: str, section: str | None = None) -> str:
    """The command table's row of `wellclear NAME`."""
    rows = re.findall(rf"^\| `wellclear {name}\b.*$", section or commands_section(), re.MULTILINE)
    assert len(rows) == 1, f"README's command table has {len(rows)} rows for {name}"
    return str(rows[0])


def subparsers() -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def row_problems(name: str, row: str, parser: argparse.ArgumentParser) -> list[str]:
    """A row names a flag the command does not take, or leaves out an argument it requires."""
    takes = arguments(parser)
    problems = [
        f"names {f}, which `wellclear {name}` does not take"
        for f in FLAG.findall(row)
        if f not in takes
    ]
    usage = row.split("|")[1]  # the row's command cell: the arguments a run needs
    for action in parser._actions:
        needed = action.required or (not action.option_strings and action.nargs != "?")
        spelled = action.option_strings or [str(action.metavar or action.dest)]
        if needed and not any(named(s, usage) for s in spelled):
            problems.append(f"leaves out the required {spelled[-1]}")
    return problems


@pytest.mark.parametrize("name", list(COMMANDS))
def test_readme_row_is_true(name: str) -> None:
    row = readme_row(name)
    problems = row_problems(name, row, subparsers()[name])
    assert not problems, f"README's row of `wellclear {name}`: {problems}"


def test_the_row_check_sees_a_false_row() -> None:
    parser = subparsers()["export"]
    good = "| `wellclear export RUN_DIR --format daa --out FILE` | one flown encounter |"
    assert row_problems("export", good, parser) == []
    flagless = "| `wellclear export RUN_DIR` | writes it with --no-such-flag |"
    assert row_problems("export", flagless, parser) == [
        "names --no-such-flag, which `wellclear export` does not take",
        "leaves out the required --format",
        "leaves out the required --out",
    ]
    # a prefix of a flag (--no- of --no-progress) is not the flag
    assert (
        row_problems(
            "batch", "| `wellclear batch --n N --out D` | --no-progress |", subparsers()["batch"]
        )
        == []
    )
    assert "--no" not in arguments(subparsers()["batch"])


def test_every_command_the_readme_shows_is_true() -> None:
    shown = shown_commands(readme())
    assert len(shown) == 2  # the main job and the paper scenario
    bad = {c: p for c in shown if (p := command_problems(c))}
    assert not bad, f"README: {bad}"


def test_the_set_up_commands_are_cis() -> None:
    """The README's two set-up commands, verbatim, and the test one installs as .ci/run does."""
    lines = readme().splitlines()
    assert f"    {INSTALL_AND_RUN}" in lines
    assert f"    {INSTALL_AND_TEST}" in lines
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    for step in (
        "pip install --require-hashes -r .ci/lock.txt",
        "pip install --no-deps --no-build-isolation -e .",
    ):
        assert step in INSTALL_AND_TEST
        assert step.replace("pip install", "pip install -q") in ci, f".ci/run does not {step}"


def test_the_readme_is_an_entrance() -> None:
    text = readme()
    assert len(text.splitlines()) < 200
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert len(links) >= 10
    missing = [link for link in links if not (ROOT / link).exists()]
    assert not missing, f"README links to files that do not exist: {missing}"
    # each page of the documentation site is linked from the entrance
    pages = {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md") if p.name != "index.md"}
    assert pages <= set(links), f"README does not link {sorted(pages - set(links))}"


@pytest.mark.slow  # starts the CLI
def test_version_is_printed_and_documented() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"wellclear {version()}"
    from importlib import metadata

    assert version() == metadata.version("wellclear")
    assert "`wellclear --version`" in commands_section()
    assert "`wellclear --version`" in (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
