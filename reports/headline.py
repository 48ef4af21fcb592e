"""The report's headline: absolute P(NMAC) and P(LoWC) of every equipage with their intervals,
beside the ratios and the paired counts, each number tagged with where summary.json holds it.

Every number is a part {"text", "path"}: path is its place in summary.json ("/"-separated keys,
e.g. "equipages/none/p_nmac"), which the page carries as a data-summary attribute, so a reader
(and the tests) can check that the page shows summary.json and nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from reports.html import format_value

BASELINE = "none"
DASH = "\u2013"
UNBOUNDED = "unbounded"

Part = dict[str, str]


def lookup(summary: Mapping[str, Any], path: str) -> Any:
    """summary.json's value at a "/"-separated path (KeyError when it is not there)."""
    value: Any = summary
    for key in path.split("/"):
        value = value[key]
    return value


def format_interval(value: Any) -> str:
    """[low, high] as the page writes it: a missing upper bound (JSON null: infinite) is
    "unbounded"; no interval is a dash."""
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        return DASH
    low, high = value
    if low is None and high is None:
        return DASH
    if isinstance(low, float) and math.isnan(low) and isinstance(high, float) and math.isnan(high):
        return DASH
    high_text = UNBOUNDED if high is None else format_value(high)
    return f"[{format_value(low)}, {high_text}]"


def _has(summary: Mapping[str, Any], path: str) -> bool:
    try:
        lookup(summary, path)
    except (KeyError, TypeError):
        return False
    return True


def _n(summary: Mapping[str, Any], path: str) -> Part:
    """A number, tagged with its path; a plain dash when summary.json does not hold it."""
    if not _has(summary, path):
        return {"text": DASH}
    return {"text": format_value(lookup(summary, path)), "path": path}


def _ci(summary: Mapping[str, Any], path: str) -> Part:
    if not _has(summary, path):
        return {"text": DASH}
    return {"text": format_interval(lookup(summary, path)), "path": path}


def _t(text: str) -> Part:
    return {"text": text}


def equipage_label(name: str) -> str:
    return f"unequipped ({name})" if name == BASELINE else f"equipped ({name})"


def _probability_row(summary: Mapping[str, Any], equipages: list[str], metric: str,
                     weighted: bool) -> dict[str, Any]:
    """P(metric) per equipage: value, interval, count of analysed; the ratio beside."""
    name = "NMAC" if metric == "nmac" else "LoWC"
    suffix = "_weighted" if weighted else ""
    cells = []
    for eq in equipages:
        base = f"equipages/{eq}"
        parts = [_n(summary, f"{base}/p_{metric}{suffix}"), _t(" "),
                 _ci(summary, f"{base}/p_{metric}{suffix}_ci95")]
        if not weighted:
            parts += [_t(" \u2014 "), _n(summary, f"{base}/n_{metric}"), _t(" of "),
                      _n(summary, f"{base}/n_analysed")]
        cells.append(parts)
    prefix = "risk_ratio" if metric == "nmac" else "lowc_ratio"
    ratio_label = "risk ratio " if metric == "nmac" else "LoWC ratio "
    ratio = [_t(ratio_label), _n(summary, f"{prefix}{suffix}"), _t(" "),
             _ci(summary, f"{prefix}{suffix}_ci95")]
    note = summary.get(f"{prefix}{suffix}_note")
    if note and summary.get(f"{prefix}{suffix}") is None:
        ratio.append(_t(f" ({note})"))
    label = f"P({name})" + (", importance-weighted" if weighted else "")
    if not weighted and summary.get("weighted"):
        label += " in the sample (the proposal's, not the airspace's)"
    return {"key": f"p_{metric}{suffix}", "label": label, "cells": cells, "ratio": ratio,
            "span": None}


def _paired_row(summary: Mapping[str, Any], metric: str) -> dict[str, Any]:
    name = "NMAC" if metric == "nmac" else "loss of well clear"
    ratio = [_t("induced "), _n(summary, f"induced_{metric}"), _t(", resolved "),
             _n(summary, f"resolved_{metric}"), _t(", in both "), _n(summary, f"both_{metric}")]
    span = (f"encounters with a {name}: equipped only (induced), unequipped only (resolved), "
            "or both")
    label = "NMAC, paired" if metric == "nmac" else "LoWC, paired"
    return {"key": f"paired_{metric}", "label": label, "cells": [], "ratio": ratio,
            "span": span}


def headline(summary: Mapping[str, Any], equipped: str) -> dict[str, Any]:
    """The headline table: a column per equipage (unequipped first), the ratio column when the
    batch flew both the baseline and `equipped`; rows of parts (see the module docstring)."""
    equipages = [str(e) for e in (summary.get("equipages") or {})]
    has_ratio = BASELINE in equipages and equipped in equipages
    encounters = [_n(summary, "n_encounters"), _t(" encounters, "),
                  _n(summary, "n_analysed"), _t(" analysed (every run ok, paired)")]
    weighted = bool(summary.get("weighted"))
    if weighted:  # importance weights: the weighted rows are the estimates, and come first
        encounters += [_t(", effective sample size "), _n(summary, "n_effective")]
    rows: list[dict[str, Any]] = [
        {"key": "encounters", "label": "Encounters", "cells": [], "ratio": None,
         "span_parts": encounters, "span": None},
    ]
    if equipages:
        for w in ((True, False) if weighted else (False, True)):
            for metric in ("nmac", "lowc"):
                if not w or any(_has(summary, f"equipages/{eq}/p_{metric}_weighted")
                                for eq in equipages):
                    rows.append(_probability_row(summary, equipages, metric, weighted=w))
        if has_ratio:
            rows += [_paired_row(summary, "nmac"), _paired_row(summary, "lowc")]
        rows.append({"key": "failed", "label": "Failed runs (excluded)",
                     "cells": [[_n(summary, f"equipages/{eq}/n_failed"), _t(" of "),
                                _n(summary, f"equipages/{eq}/n_runs")] for eq in equipages],
                     "ratio": [_t("encounters with a failed run: "),
                               _n(summary, "failed_encounters")], "span": None})
    for row in rows:
        row.setdefault("span_parts", None)
        if not has_ratio:
            row["ratio"] = None
    return {"columns": [equipage_label(e) for e in equipages], "has_ratio": has_ratio,
            "rows": rows}


def numbers(table: Mapping[str, Any]) -> list[Part]:
    """Every part of the headline that names a summary.json path."""
    found = []
    for row in table["rows"]:
        for parts in [*row["cells"], row["ratio"] or [], row["span_parts"] or []]:
            found += [p for p in parts if "path" in p]
    return found
