"""The tables of docs/findings.md, printed as markdown from a run directory.

    python docs/findings.py RUN_DIR      # a batch: one row per equipped equipage
    python docs/findings.py SWEEP_DIR    # a sweep: one row per point and equipped equipage
    python docs/findings.py --page docs/findings.md   # write every table of the page again

A batch's table comes from its summary.json (`comparison.against_none`: the figures its
report.html shows), a sweep's from its sweep.csv; nothing is computed here but the rounding
(three significant digits). On the page each table sits between `<!-- findings.py RUN_DIR -->`
and `<!-- /findings.py -->`, below the command that made RUN_DIR; `--page` replaces each with
the table of its RUN_DIR (relative to the current directory), or, when one of them is not a
finished batch or sweep, names it and leaves the page as it was.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

BATCH_HEADER = (
    "equipage",
    "NMAC",
    "NMAC ratio [95 %]",
    "LoWC ratio [95 %]",
    "paired extra path, median",
    "latency p50 / p99 ms",
)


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
        rows.append(
            [
                eq,
                str(c.get("n_nmac")),
                with_interval(c.get("nmac_ratio"), c.get("nmac_ratio_ci95")),
                with_interval(c.get("lowc_ratio"), c.get("lowc_ratio_ci95")),
                f"{number(metres)} m ({number(pct)} %)",
                f"{number(latency.get('p50'))} / {number(latency.get('p99'))}",
            ]
        )
    none = summary.get("equipages", {}).get("none", {})
    analysed = summary.get("n_analysed")
    head = (
        f'{summary.get("n_encounters")} encounters, {analysed} analysed (flown "ok" under '
        f"every equipage); unequipped: {none.get('n_nmac')} NMACs, {none.get('n_lowc')} "
        f"losses of well clear; {summary.get('failed')} failed runs"
    )
    return head + "\n\n" + markdown(BATCH_HEADER, rows)


def sweep_table(rows: Sequence[Mapping[str, str]], keys: Sequence[str]) -> str:
    """The sweep's table from sweep.csv's rows: a row per point and equipped equipage."""
    header = [
        "point",
        *(k.rsplit(".", 1)[-1] for k in keys),
        "equipage",
        "NMAC ratio [95 %]",
        "LoWC ratio [95 %]",
        "extra path, median m [95 %]",
        "median %",
        "Pareto front",
    ]
    out = []
    for r in rows:
        out.append(
            [
                r["point"],
                *(r[k] for k in keys),
                r["equipage"],
                with_interval(r["nmac_ratio"], (r["nmac_ratio_lo95"], r["nmac_ratio_hi95"])),
                with_interval(r["lowc_ratio"], (r["lowc_ratio_lo95"], r["lowc_ratio_hi95"])),
                with_interval(
                    r["extra_path_m_p50"], (r["extra_path_m_p50_lo95"], r["extra_path_m_p50_hi95"])
                ),
                number(r["extra_path_pct_p50"]),
                "**yes**" if r["pareto"] == "True" else "no",
            ]
        )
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


# A table of the page: its run directory, then the table the script printed for it.
BLOCK = re.compile(
    r"^<!-- findings\.py (\S+) -->\n(.*?)\n<!-- /findings\.py -->$", re.MULTILINE | re.DOTALL
)


def blocks(page: str) -> list[tuple[str, str]]:
    """Each table of a findings page: (its run directory as written, the table)."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(page)]


def finished(run_dir: Path) -> bool:
    return any((run_dir / name).is_file() for name in ("sweep.csv", "summary.json"))


def not_finished(run_dir: Path) -> str:
    return f"findings: {run_dir}: neither summary.json nor sweep.csv: not a finished batch or sweep"


def fill(page: str, root: Path) -> str:
    """The page with every table printed again from its run directory (under root)."""
    return BLOCK.sub(
        lambda m: (
            f"<!-- findings.py {m.group(1)} -->\n{table(root / m.group(1))}\n<!-- /findings.py -->"
        ),
        page,
    )


def write_page(page_file: Path, root: Path) -> int:
    text = page_file.read_text(encoding="utf-8")
    names = [name for name, _ in blocks(text)]
    if not names:
        print(f"findings: {page_file}: no <!-- findings.py RUN_DIR --> table", file=sys.stderr)
        return 2
    for name in names:
        if not finished(root / name):
            print(not_finished(root / name), file=sys.stderr)
            return 2
    new = fill(text, root)
    if new != text:
        page_file.write_text(new, encoding="utf-8")
    print(f"findings: {page_file}: {len(names)} tables from {', '.join(names)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "run_dir", type=Path, nargs="?", help="a batch's or a sweep's run directory"
    )
    parser.add_argument(
        "--page",
        type=Path,
        metavar="FILE.md",
        help="write the tables of a findings page from their run directories",
    )
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.page is None):
        parser.error("give a RUN_DIR or --page FILE.md")
    if args.page is not None:
        return write_page(args.page, Path.cwd())
    if not finished(args.run_dir):
        print(not_finished(args.run_dir), file=sys.stderr)
        return 2
    print(table(args.run_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
