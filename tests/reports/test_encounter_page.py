"""encounter.html, the page `wellclear run` writes beside its PNGs: self-contained, the same
images as the files, the outcome of summary.json and the conditions of manifest.json."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import pytest

from tests.reports.test_html import parse

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


def test_the_page_embeds_the_pngs_and_is_self_contained(flown_run: Path) -> None:
    page_file = flown_run / "encounter.html"
    raw = page_file.read_text(encoding="utf-8")
    assert "<script" not in raw.lower() and "http://" not in raw and "https://" not in raw
    page = parse(page_file)
    images = [a for t, a in page.tags if t == "img"]
    embedded = [base64.b64decode(str(a["src"]).split(",", 1)[1]) for a in images]
    assert embedded == [(flown_run / n).read_bytes() for n in ("encounter.png", "separation.png")]
    for png in embedded:
        assert struct.unpack(">I", png[16:20])[0] >= 1000  # IHDR width, px
    for tag, attrs in page.tags:
        for name in ("src", "href"):
            value = attrs.get(name)
            assert value is None or value.startswith(("data:", "#")), (tag, value)
    opens = [str(a["href"]) for t, a in page.tags if t == "a" and a.get("class") == "open"]
    assert opens == ["#encounter", "#separation"]


def test_the_page_shows_the_outcome_and_the_conditions(flown_run: Path) -> None:
    summary = json.loads((flown_run / "summary.json").read_text())
    manifest = json.loads((flown_run / "manifest.json").read_text())
    page = parse(flown_run / "encounter.html")
    outcome = page.tables["run-table"]
    assert outcome[0][:4] == ["ownship", "status", "NMAC", "lost well clear"]
    shown = {row[0]: row for row in outcome[1:]}
    for eq, label in (
        ("none", "ownship unequipped"),
        ("local-level", "ownship equipped (local-level)"),
    ):
        s = summary[eq]
        assert shown[label][1:4] == [
            s["status"],
            "yes" if s["nmac"] else "no",
            "yes" if s["lowc"] else "no",
        ]
    intruders = page.tables["intruder-table"][1:]
    assert len(intruders) == sum(len(s["intruders"]) for s in summary.values())
    (sha,) = manifest["spec"]["source"]["sha256"]
    assert page.conditions["Encounter file"] == f"the encounter file head-on.toml (sha256 {sha})"
    flown = manifest["spec"]["loop"]["aircraft"]
    assert page.conditions["Aircraft"] == (
        f"Aerosonde ({flown['reference']}); model aerosonde, files sha256 {flown['sha256']}"
    )
    assert page.conditions["Surveillance"].startswith("truth")
    assert page.conditions["Seed"].startswith("run seed 0")
    assert manifest["command"] in " ".join(page.text)
