"""`wellclear batch`'s one-line result: each equipped equipage's NMAC ratio, named."""

from __future__ import annotations

import pandas as pd

from harness.cli.batch import summary_line
from reports.stats import summarize


def _rows(outcomes: dict[str, list[bool]]) -> pd.DataFrame:
    """A paired batch: per equipage, each encounter's NMAC flag (lowc the same)."""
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


def test_every_equipped_equipage_has_its_named_ratio() -> None:
    base = [True] * 8 + [False] * 12
    s = summarize(
        _rows({"none": base, "mvp": [True] * 4 + [False] * 16, "local-level": [False] * 20}),
        order=["none", "mvp", "local-level"],
    )
    line = summary_line(s)
    assert list(s["equipages"]) == ["none", "mvp", "local-level"]  # the order asked for
    mvp = s["comparison"]["against_none"]["mvp"]
    lo, hi = mvp["nmac_ratio_ci95"]
    assert f"NMAC ratio mvp/none {mvp['nmac_ratio']:.3g} [{lo:.3g}, {hi:.3g}] (95 %)" in line
    hi = s["risk_ratio_ci95"][1]
    assert f"NMAC ratio local-level/none 0 [0, {hi:.3g}] (95 %)" in line
    assert "null" not in line and "risk ratio" not in line


def test_a_batch_without_an_equipped_equipage_names_none() -> None:
    s = summarize(_rows({"none": [True, False, False]}))
    assert s["equipped"] is None
    line = summary_line(s)
    assert "ratio" not in line and "null" not in line
    assert line.startswith("3 encounters; none 1 NMAC, P 0.333 [")


def test_a_batch_without_a_baseline_says_why_there_is_no_ratio() -> None:
    s = summarize(_rows({"mvp": [True, False]}))
    assert s["equipped"] == "mvp" and s["risk_ratio"] is None
    line = summary_line(s)
    assert line.endswith(
        "; no NMAC ratio (no unequipped 'none' runs to compare with); 0 failed runs"
    )


def test_one_encounter_is_said_in_the_singular() -> None:
    line = summary_line(summarize(_rows({"none": [False], "mvp": [False]})))
    assert line.startswith("1 encounter; none 0 NMAC")
