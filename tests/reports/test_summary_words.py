"""summary.json's words and summary.csv for batches of few or many equipages, from real
summaries of synthetic rows (reports.stats.summarize)."""

from __future__ import annotations

import pandas as pd

from reports.build import headline_notes, summary_csv
from reports.headline import headline
from reports.stats import summarize


def _rows(outcomes: dict[str, list[bool]]) -> pd.DataFrame:
    out = []
    for eq, flags in outcomes.items():
        for i, flag in enumerate(flags):
            out.append(
                {
                    "batch_index": i,
                    "encounter_id": f"e{i}",
                    "equipage": eq,
                    "status": "ok",
                    "error": "",
                    "nmac": flag,
                    "lowc": flag,
                }
            )
    return pd.DataFrame(out)


def test_an_unequipped_batch_names_no_equipped_equipage() -> None:
    s = summarize(_rows({"none": [True, False, False, False]}))
    assert s["equipped"] is None
    notes = headline_notes(s, "local-level")
    assert notes == [
        "Every run flew unequipped ('none'): there is no equipped equipage and no "
        "comparison; the headline gives the unequipped probabilities alone."
    ]
    assert "local-level" not in " ".join(notes)
    table = headline(s, "local-level")
    assert table["columns"] == ["unequipped (none)"]


def test_summary_csv_carries_every_equipped_equipages_ratios_in_the_order_asked() -> None:
    base = [True] * 10 + [False] * 30
    s = summarize(
        _rows({"none": base, "bands": [True] * 5 + [False] * 35, "mvp": [True] * 2 + [False] * 38}),
        order=["none", "mvp", "bands"],
    )
    csv = summary_csv(s)
    assert list(csv["equipage"]) == ["none", "mvp", "bands"]
    rows = csv.set_index("equipage")
    for eq in ("mvp", "bands"):
        c = s["comparison"]["against_none"][eq]
        assert rows.loc[eq, "risk_ratio"] == c["nmac_ratio"]
        assert [rows.loc[eq, "risk_ratio_lo95"], rows.loc[eq, "risk_ratio_hi95"]] == c[
            "nmac_ratio_ci95"
        ]
        assert rows.loc[eq, "lowc_ratio"] == c["lowc_ratio"]
        assert rows.loc[eq, "induced_nmac"] == c["induced_nmac"]
    assert pd.isna(rows.loc["none", "risk_ratio"])


def test_the_headline_names_each_ratios_method_and_labels_95_percent() -> None:
    # 0 discordant LoWC pairs: the exact conditional interval, named; not [1, 1].
    flags = [True] * 6 + [False] * 14
    s = summarize(_rows({"none": flags, "local-level": flags}))
    table = headline(s, "local-level")
    rows = {r["key"]: r for r in table["rows"]}
    assert rows["lowc_ratio"]["label"] == "LoWC ratio, equipped / unequipped, 95 % interval"
    cell = "".join(p["text"] for p in rows["lowc_ratio"]["cells"][1])
    assert cell.endswith("(exact conditional)") and "[1, 1]" not in cell
    assert s["lowc_ratio_ci95"][0] < 1.0 < s["lowc_ratio_ci95"][1]


def test_the_pairwise_line_gives_the_difference_interval_and_names_its_method() -> None:
    # Two equipped equipages with the same outcomes: 0 discordant pairs, the interval is the
    # exact conditional one (not [0, 0]), named, each number tagged with its summary path.
    from reports.headline import format_interval, lookup, pairwise

    flags = [True] * 4 + [False] * 16
    s = summarize(_rows({"none": flags, "mvp": flags, "bands": flags}))
    lines = pairwise(s)
    nmac = next(line for line in lines if line[0]["text"].startswith("NMAC"))
    text = "".join(p["text"] for p in nmac)
    assert text.endswith("(exact conditional).") and "[0, 0]" not in text
    ci = next(p for p in nmac if p.get("path", "").endswith("/difference_ci95"))
    lo, hi = lookup(s, ci["path"])
    assert ci["text"] == format_interval([lo, hi]) and lo < 0.0 < hi
    assert any(p.get("path", "").endswith("nmac/difference") for p in nmac)
