"""The documentation site: it builds strict (no broken link or anchor), its command reference is
the parser's, and every `wellclear` command its pages show parses and names files that exist."""

from __future__ import annotations

import argparse
import contextlib
import glob
import importlib.util
import io
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from harness.cli.main import COMMANDS, build_parser

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
CLI_PAGE = DOCS / "cli.md"
GENERATOR = DOCS / "cli_reference.py"
REGENERATE = "python docs/cli_reference.py"


def _reference() -> ModuleType:
    spec = importlib.util.spec_from_file_location("cli_reference", GENERATOR)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- the command reference -------------------------------------------------------------------


def test_the_command_reference_is_the_parsers() -> None:
    page = _reference().page()
    assert CLI_PAGE.read_text(encoding="utf-8") == page, (
        f"docs/cli.md is stale (the parser changed): run `{REGENERATE}` and commit docs/cli.md"
    )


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


def command_section(page: str, name: str) -> str:
    parts = page.split(f"\n## wellclear {name}\n", 1)
    assert len(parts) == 2, f"docs/cli.md has no section `## wellclear {name}`"
    return parts[1].split("\n## ", 1)[0]


def named(flag: str, text: str) -> bool:
    """`flag` appears whole in text (a prefix of a flag, --no- of --no-progress, does not)."""
    return re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text) is not None


@pytest.mark.parametrize("name", list(COMMANDS))
def test_the_reference_names_every_argument(name: str) -> None:
    section = command_section(CLI_PAGE.read_text(encoding="utf-8"), name)
    subparser = _reference().subparsers(build_parser())[name]
    # each argument on a line of its own, in the arguments list
    listed = re.findall(r"^- `([^`]+)`", section, re.MULTILINE)
    missing = [a for a in arguments(subparser) if not any(named(a, item) for item in listed)]
    assert not missing, f"docs/cli.md's section of `wellclear {name}` does not list {missing}"
    assert (subparser.description or "").strip().splitlines()[0] in section


def test_a_new_flag_makes_the_reference_stale() -> None:
    reference = _reference()
    parser = build_parser()
    reference.subparsers(parser)["batch"].add_argument(
        "--no-such-flag-in-docs", action="store_true", help="new"
    )
    page = reference.page(parser)
    assert page != CLI_PAGE.read_text(encoding="utf-8")
    assert "- `--no-such-flag-in-docs`: new" in command_section(page, "batch")
    # --chunk is in batch's section; a prefix of a flag is not a match
    assert named("--chunk", command_section(page, "batch"))
    assert not named("--no", command_section(page, "batch"))


def test_the_reference_script_checks_and_writes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    reference: Any = _reference()
    assert reference.main(["--check"]) == 0
    # a stale page is refused with the command that writes it, then written
    reference.ROOT, reference.PAGE = tmp_path, tmp_path / "docs" / "cli.md"
    reference.PAGE.parent.mkdir()
    reference.PAGE.write_text("# old\n", encoding="utf-8")
    capsys.readouterr()
    assert reference.main(["--check"]) == 1
    assert capsys.readouterr().err.strip() == (
        f"cli_reference: docs/cli.md is stale: run `{REGENERATE}`"
    )
    assert reference.PAGE.read_text(encoding="utf-8") == "# old\n"
    assert reference.main([]) == 0
    assert reference.PAGE.read_text(encoding="utf-8") == CLI_PAGE.read_text(encoding="utf-8")
    assert reference.main(["--check"]) == 0


# --- the commands the pages show -------------------------------------------------------------

COMMAND = re.compile(r"(?:^|: |&& )(wellclear (?:\S.*)?)$")


def shown_commands(markdown: str) -> list[str]:
    """The `wellclear ...` commands of a page's code blocks (indented or fenced), each with its
    continuation lines joined and its trailing comment cut."""
    commands: list[str] = []
    lines = markdown.splitlines()
    fenced = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            fenced = not fenced
        code = fenced or line.startswith("    ")
        match = COMMAND.search(line.strip()) if code else None
        if match:
            text = match.group(1)
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1] + " " + lines[i].strip()
            commands.append(text)
        i += 1
    return commands


def command_problems(command: str) -> list[str]:
    """What is wrong with a command a page shows: it does not parse, or a repository file it
    names (a lowercase .toml path not written by it) does not exist."""
    argv = shlex.split(command, comments=True)[1:]
    parser = build_parser()
    for p in (parser, *_reference().subparsers(parser).values()):
        p.allow_abbrev = False  # a page spells every flag whole
    problems = []
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            parser.parse_args(argv)
    except SystemExit:
        problems.append(f"does not parse: {stderr.getvalue().strip().splitlines()[-1]}")
    for before, token in zip(["", *argv], argv, strict=False):
        if before == "--out" or not re.fullmatch(r"[a-z0-9_./*-]+\.toml", token):
            continue
        if not glob.glob(str(ROOT / token)):
            problems.append(f"names {token}, which is not in the repository")
    return problems


def test_the_command_check_sees_a_bad_command() -> None:
    assert command_problems("wellclear batch --n 300 --seed 1 --out runs/demo") == []
    assert command_problems("wellclear batch --n 300 --no-such-flag --out x")[0].startswith(
        "does not parse"
    )
    assert command_problems("wellclear run --equipage nobody a.toml --out x")  # a bad choice
    assert command_problems("wellclear run encounters/library/no-such.toml --out x") == [
        "names encounters/library/no-such.toml, which is not in the repository"
    ]
    assert command_problems("wellclear run x.toml --out out.toml") != []  # x.toml is missing
    assert command_problems("wellclear batch --n 3 --se 1 --out x")  # no abbreviation
    text = (
        "Run:\n\n    wellclear sweep --n 1 \\\n        --out runs/s   # a sweep\n\n`wellclear x`\n"
    )
    assert shown_commands(text) == ["wellclear sweep --n 1  --out runs/s   # a sweep"]


PAGES = sorted(p for p in DOCS.glob("*.md") if p != CLI_PAGE)
# the pages that show commands (test_the_pages_show_the_commands says they are there)
SHOWING = [p for p in PAGES if shown_commands(p.read_text(encoding="utf-8"))]


@pytest.mark.parametrize("page", SHOWING, ids=[p.name for p in SHOWING])
def test_every_command_a_page_shows_is_true(page: Path) -> None:
    shown = shown_commands(page.read_text(encoding="utf-8"))
    assert shown
    bad = {c: p for c in shown if (p := command_problems(c))}
    assert not bad, f"{page.name}: {bad}"


def test_the_pages_show_the_commands() -> None:
    """The check above has commands to check: the pages moved out of the README show them."""
    shown = [c for p in PAGES for c in shown_commands(p.read_text(encoding="utf-8"))]
    assert len(shown) >= 12
    assert {p.name for p in SHOWING} >= {
        "guide.md",
        "cluster.md",
        "interop.md",
        "findings.md",
        "performance.md",
        "encounter-models.md",
    }
    assert {c.split()[1] for c in shown} >= {"run", "batch", "sweep", "export", "import", "bench"}


# --- the site --------------------------------------------------------------------------------


def mkdocs_build(config: Path, site: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_site_builds_strict(tmp_path: Path) -> None:
    proc = mkdocs_build(ROOT / "mkdocs.yml", tmp_path / "site")
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" not in proc.stderr, proc.stderr
    for page in ("index.html", "cli/index.html", "findings/index.html", "tuning/index.html"):
        assert (tmp_path / "site" / page).is_file()


def test_a_broken_link_fails_the_build(tmp_path: Path) -> None:
    shutil.copy(ROOT / "mkdocs.yml", tmp_path / "mkdocs.yml")
    shutil.copytree(DOCS, tmp_path / "docs", ignore=shutil.ignore_patterns("__pycache__"))
    guide = tmp_path / "docs" / "guide.md"
    guide.write_text(
        guide.read_text(encoding="utf-8") + "\nSee [the run](run-directory.md"
        "#no-such-section) and [x](no-such-page.md).\n",
        encoding="utf-8",
    )
    proc = mkdocs_build(tmp_path / "mkdocs.yml", tmp_path / "site")
    assert proc.returncode != 0
    assert "no-such-page.md" in proc.stderr and "no-such-section" in proc.stderr


def test_the_citation_and_the_licence_agree_with_pyproject() -> None:
    import tomllib

    import yaml  # type: ignore[import-untyped]

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0"
    assert {"message", "title", "authors"} <= set(cff)
    assert cff["version"] == project["version"]
    assert cff["license"] == project["license"]["text"] == "MIT"
    licence = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert licence.startswith("MIT License\n")
    # the vendored data's own licences are named, and the file named is there
    assert "BSD 2-Clause" in licence and "encounters/mitll/data/LICENSE" in licence
    assert (ROOT / "encounters" / "mitll" / "data" / "LICENSE").is_file()
    assert "NOSA 1.3" in licence
