"""The README's "What it finds today" tables, printed as markdown from a run directory.

    python docs/findings.py RUN_DIR      # a batch: one row per equipped equipage
    python docs/findings.py SWEEP_DIR    # a sweep: one row per point and equipped equipage

A batch's table comes from its summary.json (`comparison.against_none`: the figures its
report.html shows), a sweep's from its sweep.csv; nothing is computed here but the rounding
(three significant digits). The README says which command made each run directory.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

BATCH_HEADER = ("equipage", "NMAC", "NMAC ratio [95 %]", "LoWC ratio [95 %]",
                "paired extra path, median", "latency p50 / p99 ms")


def number(value: Any) -> str:
    """Three significant digits; a dash when there is no value."""
    if value is None or value == "":
        return "\u2013"
    x = float(value)
    if not math.isfinite(x):
        return "\u2013" if math.isnan(x) else "inf"
    return f"{x:.3g}"


def with_interval(value: Any, interval: Sequence[Any] | None) -> str:
    lo, hi = interval if interval else (None, None)
    return f"{number(value)} [{number(lo)}, {number(hi)}]"


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def batch_table(summary: Mapping[str, Any], equipages: Sequence[str]) -> str:
    """The equipage table of a batch's summary.json (rows in the batch's equipage order),
    with the unequipped counts above it."""
    against = summary.get("comparison", {}).get("against_none", {})
    order = [e for e in equipages if e in against]
    rows = []
    for eq in order:
        c = against[eq]
        metres = (c.get("paired_extra_path_m") or {}).get("p50")
        pct = (c.get("paired_extra_path_pct") or {}).get("p50")
        latency = c.get("latency_ms") or {}
        rows.append([
            eq, str(c.get("n_nmac")),
            with_interval(c.get("nmac_ratio"), c.get("nmac_ratio_ci95")),
            with_interval(c.get("lowc_ratio"), c.get("lowc_ratio_ci95")),
            f"{number(metres)} m ({number(pct)} %)",
            f"{number(latency.get('p50'))} / {number(latency.get('p99'))}",
        ])
    none = summary.get("equipages", {}).get("none", {})
    analysed = summary.get("n_analysed")
    head = (f"{summary.get('n_encounters')} encounters, {analysed} analysed (flown \"ok\" under "
            f"every equipage); unequipped: {none.get('n_nmac')} NMACs, {none.get('n_lowc')} "
            f"losses of well clear; {summary.get('failed')} failed runs")
    return head + "\n\n" + markdown(BATCH_HEADER, rows)


def sweep_table(rows: Sequence[Mapping[str, str]], keys: Sequence[str]) -> str:
    """The sweep's table from sweep.csv's rows: a row per point and equipped equipage."""
    header = ["point", *(k.rsplit(".", 1)[-1] for k in keys), "equipage", "NMAC ratio [95 %]",
              "LoWC ratio [95 %]", "extra path, median m [95 %]", "median %", "Pareto front"]
    out = []
    for r in rows:
        out.append([
            r["point"], *(r[k] for k in keys),
            r["equipage"],
            with_interval(r["nmac_ratio"], (r["nmac_ratio_lo95"], r["nmac_ratio_hi95"])),
            with_interval(r["lowc_ratio"], (r["lowc_ratio_lo95"], r["lowc_ratio_hi95"])),
            with_interval(r["extra_path_m_p50"], (r["extra_path_m_p50_lo95"],
                                                  r["extra_path_m_p50_hi95"])),
            number(r["extra_path_pct_p50"]),
            "**yes**" if r["pareto"] == "True" else "no",
        ])
    return markdown(header, out)


def table(run_dir: Path) -> str:
    """The markdown of a batch's or a sweep's run directory."""
    if (run_dir / "sweep.json").is_file():
        keys = list(json.loads((run_dir / "sweep.json").read_text(encoding="utf-8"))["grid"])
        with (run_dir / "sweep.csv").open(encoding="utf-8", newline="") as f:
            return sweep_table(list(csv.DictReader(f)), keys)
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    manifest = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))
    return batch_table(summary, manifest["spec"]["equipages"])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a batch's or a sweep's run directory")
    args = parser.parse_args(argv)
    for name in ("sweep.csv", "summary.json"):
        if (args.run_dir / name).is_file():
            break
    else:
        print(f"findings: {args.run_dir}: neither summary.json nor sweep.csv: not a finished "
              "batch or sweep", file=sys.stderr)
        return 2
    print(table(args.run_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
