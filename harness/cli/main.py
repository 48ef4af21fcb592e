"""The `wellclear` command: the parser, and one subcommand a module of harness/cli/."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence
from importlib import metadata
from types import FrameType, ModuleType

from aircraft.data import AircraftFileError
from encounters.errors import InputError
from harness.batch.errors import ExecutorError, Terminated, interrupted_words
from harness.cli import (
    batch,
    bench,
    check_equipage,
    equipages,
    export,
    import_,
    models,
    repair,
    report,
    run,
    sample,
    sweep,
    validate,
)
from reports.rundir.errors import RunDirError

# name -> module; each module has HELP, configure(parser) and main(args) -> exit code.
COMMANDS: dict[str, ModuleType] = {
    "run": run,
    "batch": batch,
    "sweep": sweep,
    "report": report,
    "validate": validate,
    "sample": sample,
    "models": models,
    "equipages": equipages,
    "check-equipage": check_equipage,
    "bench": bench,
    "export": export,
    "import": import_,
    "repair": repair,
}


def version() -> str:
    """The installed wellclear's version (its package metadata)."""
    try:
        return metadata.version("wellclear")
    except metadata.PackageNotFoundError:
        return "(not installed: run from a source tree)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wellclear",
        description=(
            "Evaluate small-UAS collision avoidance: fly encounters with a JSBSim ownship, "
            "unequipped and equipped with the local-level planner, and report NMAC statistics."
        ),
        epilog="Exit codes: 0 done, 2 bad input (one line: file and field), 1 internal error.",
    )
    parser.add_argument("--version", action="version", version=f"wellclear {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module in COMMANDS.items():
        p = sub.add_parser(
            name,
            help=module.HELP,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.configure(p)
        p.set_defaults(_main=module.main)
    return parser


def _terminate(signum: int, frame: FrameType | None) -> None:
    del signum, frame
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # SIGTERM stops a command as Ctrl-C does (an executor defers both to a safe point).
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        code: int = args._main(args)
    except (InputError, AircraftFileError, RunDirError, ExecutorError) as exc:
        # Each command words its run directory's and executor's errors with its flags; a
        # reader's error (a damaged part, a run stored twice) names its file and field.
        print(f"wellclear: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        words, code = interrupted_words(exc)
        print(f"wellclear: {words}", file=sys.stderr)
        return code
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    return code


if __name__ == "__main__":
    sys.exit(main())
