"""Repair a batch's run directory holding damaged parts, and finish it.

A part is damaged when its bytes, or its tracks', are not those its commit record's sha256
names (a truncated or altered file), or when its tracks are missing; `wellclear batch --resume`
and `wellclear report` refuse such a directory, naming the part. This command moves every
damaged part, with its tracks and record, into DIR/damaged/<UTC time>/ (kept: nothing is
deleted), then continues the batch as its own command with --resume would: the encounters of
the parts set aside are flown again, and the report is rebuilt. The rows then equal those of
the batch before the damage (the same seed gives the same rows).
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys

from harness.cli.common import note_takeover, out_location, run_dir_error
from reports.rundir.errors import RunDirError
from reports.rundir.locks import claim
from reports.rundir.manifest import read_manifest

HELP = "move a batch's damaged parts aside and fly their encounters again"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "run_dir", metavar="DIR", help="a batch's run directory (a folder or a URL: s3://...)"
    )


def resume_argv(command: str, run_dir: str) -> list[str]:
    """The batch's own command (manifest.json's), into run_dir, with --resume."""
    argv = shlex.split(command)[1:]  # less "wellclear"
    if "--out" in argv:
        argv[argv.index("--out") + 1] = run_dir
    return [*argv, *([] if "--resume" in argv else ["--resume"])]


def main(args: argparse.Namespace) -> int:
    from reports.rundir.checks import damaged_parts, set_aside

    command = shlex.join(["wellclear", "repair", str(args.run_dir)])
    where = out_location(args.run_dir, "DIR")
    try:
        manifest = read_manifest(where)  # a missing or bad one: before any lock file
        with claim(where, "batch", command) as lock:
            note_takeover("repair", lock.stale)
            damage = damaged_parts(where)
            aside = set_aside(where, damage) if damage else None
    except RunDirError as exc:
        raise run_dir_error(exc, option=None) from None
    if aside is not None:
        names = ", ".join(d.part for d in damage)
        print(
            f"wellclear repair: {len(damage)} damaged part(s) moved to {aside} ({names}); "
            "flying their encounters again",
            file=sys.stderr,
        )
    else:
        print(f"wellclear repair: {args.run_dir}: no damaged part", file=sys.stderr)
    # The batch's own command, resumed, in a process of its own (the CLI's entry point is
    # above this module: importing it here would make a circle).
    argv = resume_argv(manifest.command, str(args.run_dir))
    return subprocess.call([sys.executable, "-m", "harness.cli", *argv])
