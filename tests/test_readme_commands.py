"""README's command table lists every flag each command takes (and `wellclear --version`)."""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli.main import COMMANDS, build_parser, version

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

README = Path(__file__).parents[1] / "README.md"


def commands_section() -> str:
    text = README.read_text(encoding="utf-8")
    return text.split("## The commands", 1)[1].split("\n## ", 1)[0]


def readme_row(name: str) -> str:
    """The command table's row of `wellclear NAME`."""
    rows = re.findall(rf"^\| `wellclear {name}\b.*$", commands_section(), re.MULTILINE)
    assert len(rows) == 1, f"README's command table has {len(rows)} rows for {name}"
    return str(rows[0])


def subparsers() -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def arguments(parser: argparse.ArgumentParser) -> list[str]:
    """Every option string (but --help) and the metavar of every positional argument."""
    names: list[str] = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        if action.option_strings:
            names += action.option_strings
        else:
            names.append(str(action.metavar or action.dest))
    return names


@pytest.mark.parametrize("name", list(COMMANDS))
def test_readme_row_names_every_argument(name: str) -> None:
    row = readme_row(name)
    missing = [a for a in arguments(subparsers()[name])
               if not re.search(rf"(?<![\w-]){re.escape(a)}(?![\w-])", row)]
    assert not missing, f"README's row of `wellclear {name}` does not name {missing}"


def test_the_check_sees_a_missing_flag() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--no-such-flag-in-readme")
    row = readme_row("batch")
    assert "--no-such-flag-in-readme" in arguments(parser)
    assert not re.search(r"(?<![\w-])--no-such-flag-in-readme(?![\w-])", row)
    # --chunk is in batch's row; a prefix of a flag (--no- of --no-progress) is not a match
    assert re.search(r"(?<![\w-])--chunk(?![\w-])", row)
    assert not re.search(r"(?<![\w-])--no(?![\w-])", row)


def test_version_is_printed_and_documented() -> None:
    proc = subprocess.run([sys.executable, "-m", "harness.cli", "--version"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"wellclear {version()}"
    from importlib import metadata

    assert version() == metadata.version("wellclear")
    assert "`wellclear --version`" in commands_section()
