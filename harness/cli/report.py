"""Rebuild the report of a batch's run directory from what it stores.

Reads DIR/parts/*.parquet (the rows), DIR/tracks/*.parquet (1 Hz tracks) and DIR/manifest.json,
and writes:
  encounters.csv  one row per encounter and equipage, keyed by encounter_id and equipage, with
                  the encounter's geometry columns (sorted by the key)
  summary.json    the batch statistics (reports.stats.summarize)
  summary.csv     the headline figures, one row per equipage
  report.html     the self-contained safety report (open it in any browser)
A missing directory, or one that is not a run directory, is bad input (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "rebuild a batch's report.html, summary.json/.csv and encounters.csv from its run dir"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, metavar="DIR", help="a batch's run directory")


def main(args: argparse.Namespace) -> int:
    from reports import build_report

    path = build_report(args.run_dir)
    print(path)
    return 0
