"""Reading results: statistics with confidence intervals, figures, HTML and CSV.

`reports.build_report(run_dir)` rebuilds a run directory's encounters.csv, summary.json,
summary.csv and report.html; `reports.figures` and `reports.tables` give a notebook the same
figures (matplotlib) and tables (pandas). Submodules load on first use: importing `reports`
pulls in neither matplotlib nor pandas.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from reports.build import RunData
    from reports.rundir.files import Location

__all__ = ["build_report", "load_run"]


def build_report(run_dir: str | os.PathLike[str] | Location) -> Path | str:
    """Rebuild DIR/encounters.csv, summary.json, summary.csv and report.html; returns the HTML
    (its path, or its URL when DIR is an object store's)."""
    from reports.build import build_report as build

    return build(run_dir)


def load_run(run_dir: str | os.PathLike[str] | Location) -> RunData:
    """A run directory's manifest, rows and 1 Hz tracks (`reports.build.RunData`)."""
    from reports.build import load_run as load

    return load(run_dir)
