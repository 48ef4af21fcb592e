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
from reports.rundir.schema import BASELINE

DASH = "\u2013"
UNBOUNDED = "unbounded"

Part = dict[str, str]


def lookup(summary: Mapping[str, Any], path: str) -> Any:
    """summary.json's value at a "/"-separated path, list items by their index (KeyError when
    it is not there)."""
    value: Any = summary
    for key in path.split("/"):
        if isinstance(value, list):
            if not key.isdigit() or int(key) >= len(value):
                raise KeyError(path)
            value = value[int(key)]
        else:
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


SAMPLE_ONLY = " over this sample (not the airspace)"
CI_LABEL = ", 95 % interval"
FILES_LABEL = " over these files (counts, no population)"
# A ratio's interval method (reports.stats) as the headline names it beside the interval.
RATIO_METHODS = {
    "paired bootstrap": "paired bootstrap",
    "paired Poisson bootstrap": "paired bootstrap",
    "exact conditional (Clopper-Pearson on discordant pairs)": "exact conditional bound",
}


def method_name(method: Any) -> str:
    """A ratio interval's method in a few words (summary.json's *_method in full)."""
    text = str(method or "")
    if text in RATIO_METHODS:
        return RATIO_METHODS[text]
    if text.startswith("exact conditional"):
        return "exact conditional"
    if text.startswith("MOVER"):
        return "MOVER"
    if text.startswith("Bonferroni"):
        return "Bonferroni bound"
    return text


def is_sampled(summary: Mapping[str, Any]) -> bool:
    """Whether the encounters are a random sample of a model (so intervals mean something);
    a batch of encounter files is not (summary.json's "sampled", true when absent)."""
    return summary.get("sampled") is not False


def _probability_row(
    summary: Mapping[str, Any], equipages: list[str], metric: str, weighted: bool
) -> dict[str, Any]:
    """P(metric) per equipage: value, interval (not for a batch of files), and (unweighted)
    the count of analysed."""
    name = "NMAC" if metric == "nmac" else "LoWC"
    suffix = "_weighted" if weighted else ""
    sampled = is_sampled(summary)
    cells = []
    for eq in equipages:
        base = f"equipages/{eq}"
        parts = [_n(summary, f"{base}/p_{metric}{suffix}")]
        if sampled:
            parts += [_t(" "), _ci(summary, f"{base}/p_{metric}{suffix}_ci95")]
        if not weighted:
            parts += [
                _t(" \u2014 "),
                _n(summary, f"{base}/n_{metric}"),
                _t(" of "),
                _n(summary, f"{base}/n_analysed"),
            ]
        cells.append(parts)
    label = f"P({name})" + (", importance-weighted" if weighted else "")
    if not weighted and summary.get("weighted"):
        label += SAMPLE_ONLY
    label += CI_LABEL if sampled else FILES_LABEL
    return {"key": f"p_{metric}{suffix}", "label": label, "cells": cells}


def _ratio_path(summary: Mapping[str, Any], eq: str, metric: str, field: str) -> str:
    """Where summary.json holds a ratio figure of `eq` against the baseline: at its top for
    the batch's equipped equipage, under comparison/against_none for the others.
    field: "ratio", "ratio_ci95", "ratio_note", or "induced", "resolved", "both"."""
    if eq == summary.get("equipped"):
        if field.startswith("ratio"):
            prefix = "risk_ratio" if metric == "nmac" else "lowc_ratio"
            return prefix + field.removeprefix("ratio")
        return f"{field}_{metric}"
    if field.startswith("ratio"):
        return f"comparison/against_none/{eq}/{metric}_{field}"
    return f"comparison/against_none/{eq}/{field}_{metric}"


def _baseline_cell(eq: str) -> list[Part]:
    return [_t("the baseline")] if eq == BASELINE else []


def _ratio_row(
    summary: Mapping[str, Any], equipages: list[str], metric: str, weighted: bool
) -> dict[str, Any]:
    """Each equipped equipage's ratio P(equipped) / P(unequipped), paired, with its interval
    (and why it is missing, when it is)."""
    cells = []
    for eq in equipages:
        if eq == BASELINE:
            cells.append(_baseline_cell(eq))
            continue
        path = _ratio_path(summary, eq, metric, "ratio") + ("_weighted" if weighted else "")
        if not _has(summary, path):
            cells.append([_t(DASH)])
            continue
        parts = [_n(summary, path)]
        if is_sampled(summary):
            parts += [_t(" "), _ci(summary, f"{path}_ci95")]
            method = f"{path}_method"
            if _has(summary, method) and lookup(summary, f"{path}_ci95") is not None:
                parts.append(_t(f" ({method_name(lookup(summary, method))})"))
        note = lookup(summary, f"{path}_note") if _has(summary, f"{path}_note") else ""
        if note and lookup(summary, path) is None:
            parts.append(_t(f" ({note})"))
        cells.append(parts)
    name = "NMAC ratio" if metric == "nmac" else "LoWC ratio"
    label = f"{name}, equipped / unequipped" + (", importance-weighted" if weighted else "")
    if not weighted and summary.get("weighted"):
        label += SAMPLE_ONLY
    label += CI_LABEL if is_sampled(summary) else FILES_LABEL
    return {
        "key": f"{metric}_ratio{'_weighted' if weighted else ''}",
        "label": label,
        "cells": cells,
    }


def _paired_row(summary: Mapping[str, Any], equipages: list[str], metric: str) -> dict[str, Any]:
    """Per equipped equipage: the encounters with the event equipped only (induced),
    unequipped only (resolved), and (for the batch's equipped equipage) under both."""
    cells = []
    for eq in equipages:
        if eq == BASELINE:
            cells.append(_baseline_cell(eq))
            continue
        parts = [
            _t("induced "),
            _n(summary, _ratio_path(summary, eq, metric, "induced")),
            _t(", resolved "),
            _n(summary, _ratio_path(summary, eq, metric, "resolved")),
        ]
        both = _ratio_path(summary, eq, metric, "both")
        if _has(summary, both):
            parts += [_t(", both "), _n(summary, both)]
        cells.append(parts)
    label = "NMACs, paired" if metric == "nmac" else "Losses of well clear, paired"
    return {"key": f"paired_{metric}", "label": label, "cells": cells}


def headline(summary: Mapping[str, Any], equipped: str) -> dict[str, Any]:
    """The headline table: a column per equipage (unequipped first); rows of parts (the
    module docstring): the absolute probabilities, then each equipped equipage's ratios and
    paired counts against the unequipped runs of the same encounters."""
    del equipped  # summary.json names its equipped equipage; every other one is compared too
    equipages = [str(e) for e in (summary.get("equipages") or {})]
    compared = BASELINE in equipages and len(equipages) > 1
    encounters = [
        _n(summary, "n_encounters"),
        _t(" encounters, "),
        _n(summary, "n_analysed"),
        _t(" analysed (every run ok, paired)"),
    ]
    is_weighted = bool(summary.get("weighted"))
    if is_weighted:  # importance weights: the weighted rows are the estimates, and come first
        encounters += [_t(", effective sample size "), _n(summary, "n_effective")]
    if _has(summary, "failed_encounters"):
        encounters += [
            _t("; "),
            _n(summary, "failed_encounters"),
            _t(" with a failed run, excluded"),
        ]
    rows: list[dict[str, Any]] = [
        {"key": "encounters", "label": "Encounters", "cells": [], "span_parts": encounters},
    ]
    if equipages:
        weighted = [
            m
            for m in ("nmac", "lowc")
            if any(_has(summary, f"equipages/{eq}/p_{m}_weighted") for eq in equipages)
        ]
        order = (True, False) if is_weighted else (False, True)

        def metrics(w: bool) -> tuple[str, ...]:
            return tuple(weighted) if w else ("nmac", "lowc")

        for w in order:
            for metric in metrics(w):
                rows.append(_probability_row(summary, equipages, metric, weighted=w))
        if compared:
            for w in order:
                for metric in metrics(w):
                    rows.append(_ratio_row(summary, equipages, metric, weighted=w))
            rows += [
                _paired_row(summary, equipages, "nmac"),
                _paired_row(summary, equipages, "lowc"),
            ]
        rows.append(
            {
                "key": "failed",
                "label": "Failed runs (excluded)",
                "cells": [
                    [
                        _n(summary, f"equipages/{eq}/n_failed"),
                        _t(" of "),
                        _n(summary, f"equipages/{eq}/n_runs"),
                    ]
                    for eq in equipages
                ],
            }
        )
    for row in rows:
        row.setdefault("span_parts", None)
    return {"columns": [equipage_label(e) for e in equipages], "rows": rows}


def numbers(table: Mapping[str, Any]) -> list[Part]:
    """Every part of the headline that names a summary.json path."""
    found = []
    for row in table["rows"]:
        for parts in [*row["cells"], row["span_parts"] or []]:
            found += [p for p in parts if "path" in p]
    return found


def _difference_method(summary: Mapping[str, Any], base: str) -> str:
    return (
        method_name(lookup(summary, f"{base}/difference_method"))
        if _has(summary, f"{base}/difference_method")
        else "method not recorded"
    )


def pairwise(summary: Mapping[str, Any]) -> list[list[Part]]:
    """Each pair of equipped equipages compared on the same encounters (summary.json's
    comparison/pairwise): per event, the encounters with it under one only, McNemar's exact
    two-sided p-value, and the paired difference with its interval and the interval's method
    named; tagged parts as the headline's."""
    lines = []
    entries = (summary.get("comparison") or {}).get("pairwise") or []
    for i, entry in enumerate(entries):
        a, b = str(entry.get("a")), str(entry.get("b"))
        for metric, name in (("nmac", "NMAC"), ("lowc", "Loss of well clear")):
            base = f"comparison/pairwise/{i}/{metric}"
            if not _has(summary, base):
                continue
            lines.append(
                [
                    _t(f"{name}, {a!r} against {b!r} over "),
                    _n(summary, f"comparison/pairwise/{i}/n"),
                    _t(" encounters: "),
                    _n(summary, f"{base}/a_only"),
                    _t(f" with it under {a!r} only, "),
                    _n(summary, f"{base}/b_only"),
                    _t(f" under {b!r} only; McNemar's exact test, two-sided p = "),
                    _n(summary, f"{base}/p_value"),
                    _t(f"; P({a!r}) \u2212 P({b!r}) = "),
                    _n(summary, f"{base}/difference"),
                    _t(", 95 % interval "),
                    _ci(summary, f"{base}/difference_ci95"),
                    _t(f" ({_difference_method(summary, base)})."),
                ]
            )
    return lines
