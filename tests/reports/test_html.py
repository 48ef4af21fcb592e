"""report.html's content: the headline table shows summary.json, the page is self-contained,
every input string is escaped, and empty and all-failure batches still say what happened."""

from __future__ import annotations

import base64
import json
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pandas as pd

from reports import build_report

DASH = "\u2013"


class Page(HTMLParser):
    """The parts of report.html the tests read: headline rows, tags, attributes, text."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []
        self.headline: dict[str, list[str]] = {}
        self.tables: dict[str, list[list[str]]] = {}
        self._row: str | None = None
        self._cell: list[str] | None = None
        self._table: str | None = None
        self._table_row: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "table" and a.get("id"):
            self._table = str(a["id"])
            self.tables[self._table] = []
        if tag == "tr":
            self._row = a.get("data-figure")
            if self._row:
                self.headline[self._row] = []
            self._table_row = []
        if tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            text = "".join(self._cell).strip()
            if self._row and tag == "td":
                self.headline[self._row].append(text)
            if self._table_row is not None:
                self._table_row.append(text)
            self._cell = None
        if tag == "tr":
            if self._table and self._table_row is not None:
                self.tables[self._table].append(self._table_row)
            self._row = None
            self._table_row = None
        if tag == "table":
            self._table = None

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def number(text: str) -> float | None:
    return None if text == DASH else float(text)


def interval(text: str) -> list[float | None] | None:
    if text == DASH:
        return None
    low, high = text.strip("[]").split(", ")
    return [float(low), None if high == "unbounded" else float(high)]


def close(shown: float | None, value: Any) -> bool:
    if value is None or shown is None:
        return shown is None and value is None
    return abs(shown - float(value)) <= 5e-4 * abs(float(value)) + 1e-12


def expected_headline(summary: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    """(value, interval) of each headline row, read from summary.json by hand."""
    none, eq = summary["equipages"]["none"], summary["equipages"][summary["equipped"]]
    return {
        "n_encounters": (summary["n_encounters"], None),
        "n_analysed": (summary["n_analysed"], None),
        "p_nmac_unequipped": (none["p_nmac"], none["p_nmac_ci95"]),
        "n_nmac_unequipped": (none["n_nmac"], None),
        "p_nmac_equipped": (eq["p_nmac"], eq["p_nmac_ci95"]),
        "n_nmac_equipped": (eq["n_nmac"], None),
        "risk_ratio": (summary["risk_ratio"], summary["risk_ratio_ci95"]),
        "induced_nmac": (summary["induced_nmac"], None),
        "resolved_nmac": (summary["resolved_nmac"], None),
        "lowc_ratio": (summary["lowc_ratio"], summary["lowc_ratio_ci95"]),
        "failed": (summary["failed"], None),
        "failed_encounters": (summary["failed_encounters"], None),
    }


def test_headline_table_shows_summary_json(built_report: Path) -> None:
    summary = json.loads((built_report.parent / "summary.json").read_text())
    page = parse(built_report)
    expected = expected_headline(summary)
    assert set(page.headline) == set(expected)
    for key, (value, ci) in expected.items():
        shown_value, shown_ci = page.headline[key]
        assert close(number(shown_value), value), (key, shown_value, value)
        got = interval(shown_ci)
        if ci is None:
            assert got is None, key
        else:
            assert got is not None and len(got) == 2, key
            assert close(got[0], ci[0]) and close(got[1], ci[1]), (key, shown_ci, ci)


def test_report_holds_every_section(built_report: Path) -> None:
    page = parse(built_report)
    ids = {a.get("id") for _, a in page.tags}
    for section in ("run", "headline", "path-length", "latency", "miss-distances",
                    "risk-by-geometry", "worst", "failures"):
        assert section in ids, section
    text = " ".join(page.text)
    manifest = json.loads((built_report.parent / "manifest.json").read_text())
    assert manifest["command"] in text
    assert manifest["versions"]["jsbsim"] in text and manifest["time"] in text
    assert "1955 m" in text and "1.30" in text
    assert "budget: one surveillance period, 1000 ms" in " ".join(text.split()).replace(
        "Budget", "budget")
    worst = page.tables["worst-table"]
    commands = [c for row in worst for c in row if c.startswith("re-run alone: wellclear batch")]
    rows = pd.read_csv(built_report.parent / "encounters.csv")
    assert len(commands) == (rows["equipage"] == "local-level").sum()
    thumbs = [a for t, a in page.tags if t == "img" and "thumb" in (a.get("class") or "")]
    assert len(thumbs) == len(commands)
    assert "No run failed." in text


def test_report_is_self_contained(built_report: Path) -> None:
    page = parse(built_report)
    raw = built_report.read_text()
    assert "<script" not in raw.lower()
    for tag, attrs in page.tags:
        for name in ("src", "href"):
            value = attrs.get(name)
            if value is not None:
                assert value.startswith(("data:", "#")), (tag, name, value[:60])
        if tag == "img":
            src = str(attrs["src"])
            assert src.startswith("data:image/png;base64,")
            assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "http://" not in raw and "https://" not in raw
    assert any(tag == "style" for tag, _ in page.tags)


def test_markup_from_inputs_is_escaped(hostile_batch: Path) -> None:
    report = build_report(hostile_batch)
    raw = report.read_text()
    assert "<script" not in raw.lower()
    assert "<b>&" not in raw
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in raw
    page = parse(report)
    assert not [t for t, _ in page.tags if t in ("script", "b")]
    text = "".join(page.text)
    assert "<script>alert(1)</script>" in text  # shown as text
    assert "evil<b>&'x.toml" in text  # the file name in the command and the manifest


def test_empty_batch_renders_and_says_so(empty_batch: Path) -> None:
    """A batch stopped before its first part: a manifest, an empty parts/."""
    run = empty_batch
    report = build_report(run)
    text = " ".join(" ".join(parse(report).text).split())
    assert "This batch holds no encounters" in text
    assert "No finished equipped run to rank." in text and "No run failed." in text
    summary = json.loads((run / "summary.json").read_text())
    assert summary["n_encounters"] == 0
    csv = pd.read_csv(run / "encounters.csv")
    assert csv.empty and list(csv.columns[:2]) == ["encounter_id", "equipage"]
    headline = parse(report).headline
    assert headline["n_encounters"][0] == "0" and headline["p_nmac_equipped"][0] == DASH


def test_all_failure_batch_renders_and_says_so(failed_batch: Path) -> None:
    report = build_report(failed_batch)
    page = parse(report)
    text = " ".join(" ".join(page.text).split())
    rows = pd.read_csv(failed_batch / "encounters.csv")
    assert len(rows) == 4 and (rows["status"] == "diverged").all()
    # not flown to their end: the outcome is an empty cell, never False
    assert rows[["nmac", "lowc", "n_nmac_intruders"]].isna().all(axis=None)
    assert "Every one of the 4 runs failed (diverged 4): there are no statistics" in text
    failures = page.tables["failures-table"]
    assert failures[0] == ["encounter_id", "batch_index", "equipage", "seed", "status", "error"]
    assert len(failures) == 1 + 4
    for row in failures[1:]:
        assert row[4] == "diverged" and "ground" in row[5]
    assert page.headline["failed"][0] == "4"
    assert page.headline["p_nmac_unequipped"][0] == DASH
    assert "No finished equipped run to rank." in text

