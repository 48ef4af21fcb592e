"""Writes docs/cli.md, the command reference, from harness.cli's parser (each command's --help).

    python docs/cli_reference.py           # write docs/cli.md
    python docs/cli_reference.py --check   # exit 1 when docs/cli.md differs from the parser

The page is built from the parser's actions, not from argparse's formatted help, so that it
reads the same whatever the terminal's width or the Python version: a synopsis, the command's
own description (its module docstring, as --help prints it) and one line per argument.
tests/test_docs.py fails when the page is stale.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a source checkout
    sys.path.insert(0, str(ROOT))

from harness.cli.main import build_parser  # noqa: E402

PAGE = ROOT / "docs" / "cli.md"
REGENERATE = "python docs/cli_reference.py"


def subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands' parsers, in the order `wellclear --help` lists them."""
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def subcommand_help(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Each subcommand's one-line help, as `wellclear --help` lists it."""
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return {str(c.dest): str(c.help or "") for c in action._choices_actions}


def metavar(action: argparse.Action) -> str:
    """The value an argument takes, as argparse names it (METAVAR, {a,b} or DEST)."""
    if action.metavar is not None:
        name = str(action.metavar)
    elif action.choices is not None:
        name = "{" + ",".join(str(c) for c in action.choices) + "}"
    else:
        name = action.dest.upper() if action.option_strings else action.dest
    if action.nargs == "+":
        return f"{name} [{name} ...]"
    if action.nargs == "*":
        return f"[{name} ...]"
    if action.nargs == "?":
        return f"[{name}]"
    return name


def takes_value(action: argparse.Action) -> bool:
    return action.nargs != 0


def spelled(action: argparse.Action) -> str:
    """`--flag VALUE`, `-q, --quiet` or a positional's METAVAR."""
    if not action.option_strings:
        return metavar(action)
    value = f" {metavar(action)}" if takes_value(action) else ""
    return ", ".join(action.option_strings) + value


def synopsis(name: str, parser: argparse.ArgumentParser) -> str:
    parts = [f"wellclear {name}"]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        if not action.option_strings:
            parts.append(metavar(action))
            continue
        flag = action.option_strings[-1]
        text = f"{flag} {metavar(action)}" if takes_value(action) else flag
        parts.append(text if action.required else f"[{text}]")
    return " ".join(parts)


def notes(action: argparse.Action) -> list[str]:
    out = []
    if action.required and action.option_strings:
        out.append("required")
    if isinstance(action, argparse._AppendAction) and "repeatable" not in (action.help or ""):
        out.append("repeatable")
    default = action.default
    said = "default" in (action.help or "").lower()
    if (
        action.option_strings
        and takes_value(action)
        and default is not None
        and default is not argparse.SUPPRESS
        and not said
    ):
        out.append(f"default `{default}`")
    return out


def argument_line(action: argparse.Action) -> str:
    words = [" ".join((action.help or "").split())]
    extra = notes(action)
    if extra:
        words.append(f"({'; '.join(extra)})")
    text = " ".join(w for w in words if w)
    return f"- `{spelled(action)}`: {text}" if text else f"- `{spelled(action)}`"


def exclusive_groups(parser: argparse.ArgumentParser) -> list[str]:
    lines = []
    for group in parser._mutually_exclusive_groups:
        names = " / ".join(f"`{a.option_strings[-1]}`" for a in group._group_actions)
        lines.append(f"At most one of {names}.")
    return lines


def section(name: str, one_line: str, parser: argparse.ArgumentParser) -> list[str]:
    lines = [f"## wellclear {name}", "", one_line[:1].upper() + one_line[1:] + ".", ""]
    lines += ["```text", synopsis(name, parser), "```", ""]
    description = (parser.description or "").strip("\n")
    if description:
        lines += ["```text", description.rstrip(), "```", ""]
    arguments = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
    if arguments:
        lines += ["Arguments:", ""]
        lines += [argument_line(a) for a in arguments]
        lines.append("")
    groups = exclusive_groups(parser)
    if groups:
        lines += [*groups, ""]
    return lines


def page(parser: argparse.ArgumentParser | None = None) -> str:
    """The whole of docs/cli.md."""
    parser = parser or build_parser()
    commands = subparsers(parser)
    helps = subcommand_help(parser)
    lines = [
        "# Command reference",
        "",
        f"Written by `{REGENERATE}` from the `wellclear` parser (`harness.cli.main`); do not",
        "edit it by hand: tests/test_docs.py fails when it differs from the parser.",
        "",
        (parser.description or "").strip(),
        "",
        "`wellclear --help` lists the commands, `wellclear --version` prints the installed",
        "version, and every command takes `--help`, which prints what this page holds.",
        (parser.epilog or "").strip(),
        "",
        "| command | what it does |",
        "|---|---|",
    ]
    lines += [f"| [`wellclear {n}`](#wellclear-{n}) | {helps[n]} |" for n in commands]
    lines.append("")
    for name, sub in commands.items():
        lines += section(name, helps[name], sub)
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="exit 1 if docs/cli.md is stale; write nothing"
    )
    args = parser.parse_args(argv)
    text = page()
    current = PAGE.read_text(encoding="utf-8") if PAGE.is_file() else None
    if args.check:
        if current != text:
            print(
                f"cli_reference: {PAGE.relative_to(ROOT)} is stale: run `{REGENERATE}`",
                file=sys.stderr,
            )
            return 1
        return 0
    if current != text:
        PAGE.write_text(text, encoding="utf-8")
        print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
