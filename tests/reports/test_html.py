"""report.html's content: the headline shows summary.json (every tagged number, P(LoWC) of every
equipage), the conditions box and the computed caveats lead the page, the worst encounters'
figures are large and open full size, the page is self-contained, every input string is escaped,
and empty and all-failure batches still say what happened."""

from __future__ import annotations

import base64
import json
import re
import struct
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from reports import build_report
from reports.headline import DASH, UNBOUNDED, lookup
from reports.html import format_value
from tests.reports.conftest import run_batch

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

LIBRARY = Path(__file__).parents[2] / "encounters" / "library"


class Page(HTMLParser):
    """The parts of report.html the tests read: tags, text, tables by id, the numbers tagged
    with their summary.json path, the caveats and the conditions box."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []
        self.tables: dict[str, list[list[str]]] = {}
        self.numbers: list[tuple[str, str]] = []  # (data-summary path, text shown)
        self.caveats: dict[str, str] = {}
        self.conditions: dict[str, str] = {}
        self._open: list[tuple[str, str, list[str]]] = []  # (kind, key, text) being read
        self._table: str | None = None
        self._table_row: list[str] | None = None
        self._cell: list[str] | None = None
        self._in_conditions = False
        self._dt: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "table" and a.get("id"):
            self._table = str(a["id"])
            self.tables[self._table] = []
        if tag == "tr":
            self._table_row = []
        if tag in ("td", "th"):
            self._cell = []
        if tag == "dl" and a.get("id") == "conditions":
            self._in_conditions = True
        if tag in ("span", "li", "dt", "dd"):  # each pushes one entry; its end tag pops it
            kind, key = "other", ""
            if a.get("data-summary") and not a.get("data-of"):  # data-of: check_boxes'
                kind, key = "number", str(a["data-summary"])
            elif tag == "li" and a.get("data-caveat"):
                kind, key = "caveat", str(a["data-caveat"])
            elif self._in_conditions and tag in ("dt", "dd"):
                kind = tag
            self._open.append((kind, key, []))

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            if self._table_row is not None:
                self._table_row.append("".join(self._cell).strip())
            self._cell = None
        if tag == "tr":
            if self._table and self._table_row is not None:
                self.tables[self._table].append(self._table_row)
            self._table_row = None
        if tag == "table":
            self._table = None
        if tag == "dl":
            self._in_conditions = False
        if tag in ("span", "li", "dt", "dd") and self._open:
            kind, key, text = self._open.pop()
            joined = " ".join("".join(text).split())
            if kind == "number":
                self.numbers.append((key, joined))
            elif kind == "caveat":
                self.caveats[key] = joined
            elif kind == "dt":
                self._dt = joined
            elif kind == "dd" and self._dt is not None:
                self.conditions[self._dt] = joined

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)
        for _, _, text in self._open:
            text.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def close(shown: float | None, value: Any) -> bool:
    """The page's 4 significant digits against summary.json's value."""
    if value is None or shown is None:
        return shown is None and value is None
    return abs(shown - float(value)) <= 5e-4 * abs(float(value)) + 1e-12


def shown_equals(text: str, value: Any) -> bool:
    """Whether a tagged number's text is summary.json's value: a number, an interval
    "[low, high]" ("unbounded": a null upper bound), or a dash for a missing value."""
    if text == DASH:  # no value, or no interval (summary.json: null, or [null, null])
        return value is None or (isinstance(value, list) and all(v is None for v in value))
    if text.startswith("["):
        if not isinstance(value, list) or len(value) != 2:
            return False
        low, high = text.strip("[]").split(", ")
        high_ok = value[1] is None if high == UNBOUNDED else close(float(high), value[1])
        return close(float(low), value[0]) and high_ok
    return not isinstance(value, list | dict) and close(float(text), value)


def required_paths(summary: dict[str, Any]) -> list[str]:
    """The numbers the headline must show: absolute P(NMAC) and P(LoWC) of every equipage with
    their intervals and counts; with both equipages, the ratios and the paired counts."""
    paths = ["n_encounters", "n_analysed"]
    sampled = summary.get("sampled") is not False  # a batch of files: counts, no intervals
    for eq in summary["equipages"]:
        paths += [
            f"equipages/{eq}/{k}"
            for k in (
                "p_nmac",
                "p_nmac_ci95",
                "n_nmac",
                "p_lowc",
                "p_lowc_ci95",
                "n_lowc",
                "n_analysed",
                "n_failed",
                "n_runs",
            )
            if sampled or not k.endswith("_ci95")
        ]
    if {"none", summary["equipped"]} <= set(summary["equipages"]):
        paths += [
            p
            for p in ("risk_ratio", "risk_ratio_ci95", "lowc_ratio", "lowc_ratio_ci95")
            if sampled or not p.endswith("_ci95")
        ]
        paths += [
            "induced_nmac",
            "resolved_nmac",
            "both_nmac",
            "induced_lowc",
            "resolved_lowc",
            "both_lowc",
            "failed_encounters",
        ]
    if "none" in summary["equipages"]:
        for eq in set(summary["equipages"]) - {"none", summary["equipped"]}:
            paths += [
                f"comparison/against_none/{eq}/{k}"
                for k in (
                    "nmac_ratio",
                    "nmac_ratio_ci95",
                    "lowc_ratio",
                    "lowc_ratio_ci95",
                    "induced_nmac",
                    "resolved_nmac",
                    "induced_lowc",
                    "resolved_lowc",
                )
            ]
            if summary.get("weighted"):
                paths += [
                    f"comparison/against_none/{eq}/{k}"
                    for k in (
                        "nmac_ratio_weighted",
                        "nmac_ratio_weighted_ci95",
                        "lowc_ratio_weighted",
                        "lowc_ratio_weighted_ci95",
                    )
                ]
    return paths


def _held(summary: dict[str, Any], path: str) -> bool:
    try:
        lookup(summary, path)
    except KeyError:
        return False
    return True


def check_headline(report: Path) -> Page:
    summary = json.loads((report.parent / "summary.json").read_text())
    page = parse(report)
    assert page.numbers, "no tagged number in the page"
    for path, text in page.numbers:
        assert shown_equals(text, lookup(summary, path)), (path, text, lookup(summary, path))
    shown = {p for p, _ in page.numbers}
    held = [p for p in required_paths(summary) if _held(summary, p)]
    missing = [p for p in held if p not in shown]
    assert not missing, missing
    return page


def test_headline_shows_summary_json(built_report: Path) -> None:
    page = check_headline(built_report)
    summary = json.loads((built_report.parent / "summary.json").read_text())
    assert set(summary["equipages"]) == {"none", "local-level"}
    assert all(_held(summary, p) for p in required_paths(summary))
    head = page.tables["headline-table"]
    assert head[0][1:] == ["unequipped (none)", "equipped (local-level)"]
    labels = [row[0] for row in head[1:]]
    assert labels == [
        "Encounters",
        "P(NMAC), 95 % interval",
        "P(LoWC), 95 % interval",
        "NMAC ratio, equipped / unequipped, 95 % interval",
        "LoWC ratio, equipped / unequipped, 95 % interval",
        "NMACs, paired",
        "Losses of well clear, paired",
        "Failed runs (excluded)",
    ]
    # the row P(LoWC) shows each equipage's absolute probability and its count, first
    lowc = head[1 + labels.index("P(LoWC), 95 % interval")]
    for cell, eq in zip(lowc[1:3], ("none", "local-level"), strict=True):
        s = summary["equipages"][eq]
        assert cell.startswith(f"{format_value(s['p_lowc'])} [")
        assert cell.endswith(f"{s['n_lowc']} of {s['n_analysed']}")


def test_the_check_of_the_numbers_can_fail(built_report: Path, tmp_path: Path) -> None:
    """A page whose P(LoWC) differs from summary.json's is caught."""
    summary = json.loads((built_report.parent / "summary.json").read_text())
    raw = built_report.read_text()
    path = "equipages/local-level/p_lowc"
    shown = f'data-summary="{path}">'
    at = raw.index(shown) + len(shown)
    value = summary["equipages"]["local-level"]["p_lowc"]
    forged = raw[:at] + ("0.5" if value != 0.5 else "0.25") + raw[raw.index("<", at) :]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    (tmp_path / "report.html").write_text(forged)
    with pytest.raises(AssertionError, match="p_lowc"):
        check_headline(tmp_path / "report.html")


def test_conditions_box_says_what_was_flown(built_report: Path) -> None:
    page = parse(built_report)
    c = page.conditions
    assert list(c) == [
        "Encounter model",
        "One encounter",
        "Volumes",
        "Surveillance",
        "Wind and turbulence",
        "Planner",
        "Encounters",
    ]
    assert c["Encounter model"].startswith("'default' (random encounter model)")
    assert "horizontal miss of 0\u2013400 m" in c["One encounter"]
    assert "not rates per flight hour" in c["One encounter"]
    assert "152.4 m" in c["Volumes"] and "609.6 m" in c["Volumes"] and "76.2 m" in c["Volumes"]
    assert c["Surveillance"].startswith("truth: exact intruder positions")
    assert "1500 m" in c["Surveillance"]  # m r = 3 x 500 m: the planner graph's outer ring
    assert c["Wind and turbulence"] == "no wind; no turbulence"
    assert "Sahawneh & Beard" in c["Planner"] and "flight-tuned defaults" in c["Planner"]
    assert c["Encounters"].startswith("4 of the 4 asked for") and "no run failed" in c["Encounters"]
    raw = built_report.read_text()
    assert raw.index('id="conditions"') < raw.index('id="headline-table"') < raw.index('id="run"')


def test_every_equipped_loss_of_well_clear_is_a_caveat_in_the_headline(
    built_report: Path,
) -> None:
    summary = json.loads((built_report.parent / "summary.json").read_text())
    eq = summary["equipages"]["local-level"]
    assert eq["n_lowc"] == eq["n_analysed"] == 4, "the batch no longer loses well clear"
    page = parse(built_report)
    assert page.caveats["equipped_lowc"].startswith(
        "The equipped ownship lost well clear in every one of 4 encounters"
    )
    assert "no_equipped_nmac" in page.caveats  # 0 equipped NMACs in this batch
    assert "the NMAC ratio's 95 % upper bound" in page.caveats["no_equipped_nmac"]
    assert page.caveats["ideal"].startswith("Flown with perfect surveillance (truth) in calm air")
    assert "failed" not in page.caveats and "weighted" not in page.caveats
    raw = built_report.read_text()
    # in the headline: after the headline table, before the next section
    assert (
        raw.index('id="headline-table"')
        < raw.index('data-caveat="equipped_lowc"')
        < raw.index('id="run"')
    )


@pytest.fixture(scope="session")
def clear_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real batch whose one encounter (an intruder 800 m abeam) never loses well clear."""
    out = tmp_path_factory.mktemp("clear") / "run"
    run_batch(out, "--encounters", str(LIBRARY / "parallel-safe.toml"), "--n", "1")
    return out


def test_a_batch_without_loss_of_well_clear_has_no_such_caveat(clear_batch: Path) -> None:
    report = build_report(clear_batch)
    summary = json.loads((clear_batch / "summary.json").read_text())
    assert [s["n_lowc"] for s in summary["equipages"].values()] == [0, 0]
    page = check_headline(report)
    assert "equipped_lowc" not in page.caveats and "unequipped_lowc" not in page.caveats
    assert "no_unequipped_nmac" in page.caveats  # nothing to compare: said so
    assert page.conditions["Encounter model"].startswith("the encounter file parallel-safe.toml")
    assert "scripted encounter file" in page.conditions["One encounter"]


def _png_width(data_uri: str) -> int:
    raw = base64.b64decode(data_uri.split(",", 1)[1])
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and raw[12:16] == b"IHDR"
    width: int = struct.unpack(">I", raw[16:20])[0]
    return width


def test_worst_encounters_have_large_figures_that_open_full_size(built_report: Path) -> None:
    page = parse(built_report)
    rows = pd.read_csv(built_report.parent / "encounters.csv")
    n_equipped = int((rows["equipage"] == "local-level").sum())
    figures = [a for t, a in page.tags if t == "figure" and "zoom" in (a.get("class") or "")]
    images = [a for t, a in page.tags if t == "img" and "worst-figure" in (a.get("class") or "")]
    assert len(figures) == len(images) == 2 * n_equipped
    assert all(_png_width(str(i["src"])) >= 1000 for i in images)
    ids = [str(f["id"]) for f in figures]
    assert len(set(ids)) == len(ids)
    opens = [str(a["href"]) for t, a in page.tags if t == "a" and a.get("class") == "open"]
    assert opens == [f"#{i}" for i in ids]  # each figure is the target of its own link
    css = built_report.read_text().split("<style>", 1)[1].split("</style>", 1)[0]
    assert "figure.zoom:target img { max-width: none; width: auto; }" in css
    # the table links each encounter to its figures
    anchors = {str(a["href"]) for t, a in page.tags if t == "a"}
    assert {f"#worst-{k}" for k in range(1, n_equipped + 1)} <= anchors


def test_report_holds_every_section(built_report: Path) -> None:
    page = parse(built_report)
    ids = {a.get("id") for _, a in page.tags}
    for section in (
        "conditions",
        "run",
        "headline",
        "path-length",
        "latency",
        "miss-distances",
        "risk-by-geometry",
        "worst",
        "failures",
        "paired-path-table",
        "path-table",
    ):
        assert section in ids, section
    text = " ".join(page.text)
    manifest = json.loads((built_report.parent / "manifest.json").read_text())
    assert manifest["command"] in text
    assert manifest["versions"]["jsbsim"] in text and manifest["time"] in text
    assert "1955 m" in text and "1.30" in text
    assert "budget: one surveillance period, 1000 ms" in " ".join(text.split()).replace(
        "Budget", "budget"
    )
    worst = page.tables["worst-table"]
    commands = [c for row in worst for c in row if c.startswith("re-run alone: wellclear batch")]
    rows = pd.read_csv(built_report.parent / "encounters.csv")
    assert len(commands) == (rows["equipage"] == "local-level").sum()
    paired = page.tables["paired-path-table"]
    assert [r[:2] for r in paired[1:]] == [
        ["local-level", "equipped / unequipped flown path"],
        ["local-level", "equipped - unequipped flown path (m)"],
    ]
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
    assert "evil<b>&'x.toml" in text  # the file name in the command, manifest and conditions
    assert page.conditions["Encounter model"].startswith("the encounter file evil<b>&'x.toml")


def test_empty_batch_renders_and_says_so(empty_batch: Path) -> None:
    """A batch stopped before its first part: a manifest, an empty parts/."""
    run = empty_batch
    report = build_report(run)
    page = parse(report)
    text = " ".join(" ".join(page.text).split())
    assert "This batch holds no encounters" in text
    assert "No finished equipped run to rank." in text and "No run failed." in text
    summary = json.loads((run / "summary.json").read_text())
    assert summary["n_encounters"] == 0
    csv = pd.read_csv(run / "encounters.csv")
    assert csv.empty and list(csv.columns[:2]) == ["encounter_id", "equipage"]
    assert dict(page.numbers) == {"n_encounters": "0", "n_analysed": "0", "failed_encounters": "0"}
    assert page.caveats == {}


def test_all_failure_batch_renders_and_says_so(failed_batch: Path) -> None:
    report = build_report(failed_batch)
    page = check_headline(report)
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
    numbers = dict(page.numbers)
    assert numbers["equipages/none/n_failed"] == "2" and numbers["failed_encounters"] == "2"
    assert numbers["equipages/none/p_nmac"] == DASH and numbers["equipages/none/p_lowc"] == DASH
    assert page.caveats["failed"].startswith("4 run(s) failed (diverged 4) and are excluded")
    assert "failed in 2 encounter(s)" not in page.conditions["Encounters"]
    assert (
        "4 run(s) failed (diverged 4) in 2 encounter(s), excluded" in page.conditions["Encounters"]
    )
    assert "No finished equipped run to rank." in text


@pytest.fixture(scope="session")
def weighted_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real importance-sampled batch: the default model with half its intruders drawn from
    the NMAC core, so that the encounters carry unequal weights; two equipped equipages."""
    tmp = tmp_path_factory.mktemp("weighted")
    model = tmp / "core.toml"
    text = (LIBRARY.parent / "models" / "default.toml").read_text()
    assert "importance_core_fraction = 0.0" in text
    model.write_text(
        text.replace('name = "default"', 'name = "core-half"').replace(
            "importance_core_fraction = 0.0", "importance_core_fraction = 0.5"
        )
    )
    out = tmp / "run"
    run_batch(
        out, "--model", str(model), "--n", "4", "--seed", "3", "--equipage", "none,local-level,mvp"
    )
    return out


def test_a_weighted_batch_shows_its_weighted_rows_and_its_effective_size(
    weighted_batch: Path,
) -> None:
    report = build_report(weighted_batch)
    summary = json.loads((weighted_batch / "summary.json").read_text())
    assert summary["weighted"], "the batch drew equal weights: the test proves nothing"
    page = check_headline(report)
    shown = dict(page.numbers)
    for eq in summary["equipages"]:
        assert f"equipages/{eq}/p_nmac_weighted" in shown
        assert f"equipages/{eq}/p_nmac_weighted_ci95" in shown
    # the second equipped equipage's ratios are weighted too (reports.compare)
    assert "comparison/against_none/mvp/lowc_ratio_weighted" in shown
    assert "comparison/against_none/mvp/lowc_ratio_weighted_ci95" in shown
    labels = [row[0] for row in page.tables["headline-table"]]
    assert "P(NMAC), importance-weighted, 95 % interval" in labels
    assert "P(NMAC) over this sample (not the airspace), 95 % interval" in labels
    assert (
        "NMAC ratio, equipped / unequipped over this sample (not the airspace), 95 % "
        "interval" in labels
    )
    n_eff = summary.get("n_effective") or min(
        e["n_effective"] for e in summary["equipages"].values()
    )
    assert page.caveats["weighted"].startswith(
        f"Importance-weighted batch: the effective sample size is {format_value(n_eff)} (of 4"
    )
    assert "importance-sampled: 0.5 of the intruders" in page.conditions["One encounter"]


@pytest.fixture(scope="session")
def many_equipages_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real batch flying three equipages: none, local-level and mvp."""
    out = tmp_path_factory.mktemp("many") / "run"
    run_batch(
        out, "--model", "default", "--n", "2", "--seed", "1", "--equipage", "none,local-level,mvp"
    )
    return out


def test_every_equipped_equipage_has_its_ratios_and_caveats(many_equipages_batch: Path) -> None:
    report = build_report(many_equipages_batch)
    summary = json.loads((many_equipages_batch / "summary.json").read_text())
    assert list(summary["equipages"]) == ["none", "local-level", "mvp"]
    page = check_headline(report)  # with the comparison/against_none paths of mvp
    head = page.tables["headline-table"]
    assert head[0][1:] == ["unequipped (none)", "equipped (local-level)", "equipped (mvp)"]
    rows = {row[0]: row[1:] for row in head[1:]}
    ratio = rows["NMAC ratio, equipped / unequipped, 95 % interval"]
    assert ratio[0] == "the baseline"
    mvp = summary["comparison"]["against_none"]["mvp"]
    for key, name in (("equipped_lowc", "local-level"), ("no_equipped_nmac", "local-level")):
        shown = [k for k in page.caveats if k.startswith(key)]
        expected = set()
        for eq in ("local-level", "mvp"):
            s = summary["equipages"][eq]
            hit = (
                s["n_lowc"] >= 0.5 * s["n_analysed"] if key == "equipped_lowc" else s["n_nmac"] == 0
            )
            if hit:
                expected.add(key if eq == name else f"{key}/{eq}")
        assert set(shown) == expected, (key, shown)
    assert "'mvp': Modified Voltage Potential (Eby 1994)" in page.conditions["Planner"]
    assert mvp["n"] == summary["n_analysed"]


# -- every number of the conditions box and the caveats names its source ----------------------

# Numbers the text states as words of its own, not values of the batch: the cited papers'
# years (Sahawneh & Beard 2017, Eby 1994) and the intervals' fixed confidence level.
FIXED_NUMBERS = {"2017", "1994", "95"}
NUMBER = re.compile(r"(?<![\w.\-/])\d+(?:\.\d+)?(?![\w.])")


class Boxes(HTMLParser):
    """The conditions box's dd and the caveats' li, each as a list of (tag attributes or None,
    text): a tagged number's attributes, or None for untagged text."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.boxes: dict[str, list[tuple[dict[str, str | None] | None, str]]] = {}
        self._box: str | None = None
        self._dt = ""
        self._span: dict[str, str | None] | None = None
        self._in_dl = False
        self._in_dt = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "dl" and a.get("id") == "conditions":
            self._in_dl = True
        elif tag == "dt" and self._in_dl:
            self._in_dt, self._dt = True, ""
        elif tag == "dd" and self._in_dl:
            self._box = f"conditions/{self._dt}"
        elif tag == "li" and a.get("data-caveat"):
            self._box = f"caveat/{a['data-caveat']}"
        elif tag == "span" and self._box is not None and "class" in a:
            self._span = a
        if self._box is not None:
            self.boxes.setdefault(self._box, [])

    def handle_endtag(self, tag: str) -> None:
        if tag == "span":
            self._span = None
        elif tag == "dt":
            self._in_dt = False
        elif tag in ("dd", "li"):
            self._box = None
        elif tag == "dl":
            self._in_dl = False

    def handle_data(self, data: str) -> None:
        if self._in_dt:
            self._dt += data
        elif self._box is not None:
            self.boxes[self._box].append((self._span, data))


def _constant(path: str) -> Any:
    from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME

    name, field = path.split("/")
    volume = {"NMAC_VOLUME": NMAC_VOLUME, "WELL_CLEAR_VOLUME": WELL_CLEAR_VOLUME}[name]
    return getattr(volume, field)


def _source_value(documents: dict[str, Any], attrs: dict[str, str | None]) -> tuple[str, Any]:
    for source in ("summary", "manifest", "constant"):
        path = attrs.get(f"data-{source}")
        if path is None:
            continue
        if source == "constant":
            return path, _constant(path)
        value = documents[source]
        for key in path.split("/"):
            value = value[int(key)] if isinstance(value, list) else value[key]
        return path, value
    raise AssertionError(f"a number tagged with no source: {attrs}")


def _stated(value: Any, of: str | None) -> str:
    """What the page must show of a source value (its data-of says how it is made)."""
    import math

    if of == "percent":
        return format_value(100.0 * float(value))
    if of == "half":
        return format_value(0.5 * float(value))
    if of == "period_ms":
        return format_value(1000.0 / float(value))
    if of == "product":
        return format_value(float(value["m"]) * float(value["r"]))
    if of == "count":
        return str(len(value))
    if of == "round1":
        return f"{float(value):.1f}"
    if of == "last":
        return str(int(value["first"]) + int(value["n"]) - 1)
    if of in ("wind_min", "wind_max"):
        speeds = [
            math.hypot(*((e.get("environment") or {}).get("wind_ned_mps") or [0, 0, 0]))
            for e in value
        ]
        return format_value(min(speeds) if of == "wind_min" else max(speeds))
    assert of is None, of
    return format_value(value)


def check_boxes(report: Path) -> dict[str, str]:
    """Every number in the conditions box and the caveats: tagged, and equal to the value it
    names (summary.json, manifest.json or encounters.types); no untagged number but the fixed
    ones. Returns each box's text."""
    documents = {
        name: json.loads((report.parent / f"{name}.json").read_text())
        for name in ("summary", "manifest")
    }
    parser = Boxes()
    parser.feed(report.read_text(encoding="utf-8"))
    texts = {}
    assert any(k.startswith("conditions/") for k in parser.boxes), "no conditions box"
    for box, pieces in parser.boxes.items():
        for attrs, text in pieces:
            if attrs is None:
                loose = set(NUMBER.findall(text)) - FIXED_NUMBERS
                assert not loose, (box, loose, text)
            else:
                path, value = _source_value(documents, attrs)
                assert text == _stated(value, attrs.get("data-of")), (box, path, text, value)
        texts[box] = "".join(t for _, t in pieces)
    return texts


def test_every_number_of_the_conditions_and_the_caveats_names_its_source(
    built_report: Path,
) -> None:
    texts = check_boxes(built_report)
    assert "conditions/Volumes" in texts and "conditions/Encounters" in texts
    assert "the fallback planning volumes in turn: radius" in texts["conditions/Planner"]
    assert any(k.startswith("caveat/") for k in texts)


def test_the_check_of_the_boxes_can_fail(built_report: Path, tmp_path: Path) -> None:
    # A caveat or a condition whose number differs from its source, or a number left
    # untagged, is caught.
    raw = built_report.read_text()
    for name in ("summary.json", "manifest.json"):
        (tmp_path / name).write_text((built_report.parent / name).read_text())
    shown = 'data-summary="n_encounters">'
    at = raw.index(shown, raw.index('id="conditions"')) + len(shown)
    forged = raw[:at] + "999" + raw[raw.index("<", at) :]
    (tmp_path / "report.html").write_text(forged)
    with pytest.raises(AssertionError, match="n_encounters"):
        check_boxes(tmp_path / "report.html")
    at = raw.index("<li data-caveat=")
    (tmp_path / "report.html").write_text(
        raw[:at] + '<li data-caveat="x">lost in 42 of them</li>' + raw[at:]
    )
    with pytest.raises(AssertionError, match="42"):
        check_boxes(tmp_path / "report.html")


def test_the_boxes_of_other_batches_name_their_sources(
    weighted_batch: Path, many_equipages_batch: Path
) -> None:
    for run in (weighted_batch, many_equipages_batch):
        check_boxes(run / "report.html")


def test_a_batch_of_chosen_files_gives_counts_without_intervals(hostile_batch: Path) -> None:
    # One hand-picked encounter file: no Wilson interval, no "95 % confidence", a caveat
    # saying what the figures are; every number still names its source.
    report = build_report(hostile_batch)
    page = check_headline(report)
    texts = check_boxes(report)
    summary = json.loads((hostile_batch / "summary.json").read_text())
    assert summary["sampled"] is False
    assert page.caveats["files"].startswith(
        "A batch of 1 chosen encounter file, not a random sample of a model: its figures are "
        "counts over these files, with no interval"
    )
    labels = [row[0] for row in page.tables["headline-table"]]
    assert "P(NMAC) over these files (counts, no population)" in labels
    head = " ".join(" ".join(row) for row in page.tables["headline-table"])
    assert "[" not in head and "95 %" not in head
    assert not any("confidence" in t for k, t in texts.items() if k.startswith("caveat/"))
