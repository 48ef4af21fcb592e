"""Check encounter files.

Each FILE is read and validated like `wellclear run` and `wellclear batch --encounters` would:
unknown, missing or mistyped keys, NaN and infinity, non-positive speeds and durations, an
empty mission, waypoints closer than a turn can fly (two turn radii at the airspeed plus the
wind speed and a 30 deg bank), intruders starting inside the collision volume, and what the
harness cannot fly: an ownship airspeed outside its envelope or an ownship below 5 m, positions
more than 100 km from the origin, durations over an hour, intruder speeds over 300 m/s.

Prints one line per bad file (file: field: problem) on stderr and exits 2 if any file is bad;
prints "ok FILE" per good file (unless --quiet) and exits 0 if all are good.
"""

from __future__ import annotations

import argparse
import sys

from encounters import InputError, load

HELP = "check encounter files (exit 0 if all good, 2 if any is bad)"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="encounter TOML files")
    parser.add_argument("-q", "--quiet", action="store_true", help="print only the bad files")


def main(args: argparse.Namespace) -> int:
    bad = 0
    for path in args.files:
        try:
            load(path)
        except InputError as exc:
            bad += 1
            print(f"wellclear: error: {exc}", file=sys.stderr)
            continue
        if not args.quiet:
            print(f"ok {path}")
    return 2 if bad else 0
