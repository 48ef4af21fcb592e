"""Rebuild the report of a batch's run directory from what it stores.

Reads DIR/parts/*.parquet (the rows), DIR/tracks/*.parquet (1 Hz tracks) and DIR/manifest.json,
and writes (into DIR itself, also when DIR is a URL such as s3://BUCKET/PREFIX: the report
stays beside its parts):
  encounters.csv  one row per encounter and equipage, keyed by encounter_id and equipage, with
                  the encounter's geometry columns (sorted by the key)
  summary.json    the batch statistics (reports.stats.summarize)
  summary.csv     the headline figures, one row per equipage
  report.html     the self-contained safety report (open it in any browser)
A missing directory, one that is not a batch's run directory (a `wellclear run` directory
has its own summary.json and figures, and is refused: nothing in it is touched), one whose
parts hold a run twice, and one that another process writes at the time are bad input (exit 2).
"""

from __future__ import annotations

import argparse
import shlex

from encounters.errors import InputError
from harness.cli.common import note_takeover, out_location, run_dir_error
from reports.rundir.errors import ForeignRunDir, RunDirError
from reports.rundir.locks import claim
from reports.rundir.manifest import read_manifest

HELP = "rebuild a batch's report.html, summary.json/.csv and encounters.csv from its run dir"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "run_dir", metavar="DIR", help="a batch's run directory (a folder or a URL: s3://...)"
    )


def main(args: argparse.Namespace) -> int:
    from reports import build_report
    from reports.rundir.checks import check_parts  # pandas: only when a report is built

    command = shlex.join(["wellclear", "report", str(args.run_dir)])
    where = out_location(args.run_dir, "DIR")
    try:
        read_manifest(where)  # a missing or bad one: before any lock file
        with claim(where, "batch", command) as lock:
            note_takeover("report", lock.stale)
            check_parts(where)  # a damaged part: refused, named, rather than reported from
            path = build_report(where if where.remote else where.local())
    except ForeignRunDir as exc:
        raise InputError(
            exc.path,
            exc.field,
            f"written by `wellclear {exc.written_by}`, not by "
            "`wellclear batch`: `wellclear report` rebuilds only a batch's run "
            "directory, and leaves this one as it is",
        ) from None
    except RunDirError as exc:
        raise run_dir_error(exc, option=None) from None
    print(path)
    return 0
