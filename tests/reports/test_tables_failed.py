"""Failed runs (nmac / lowc <NA>, not measured) in the report's tables: they never count as
runs without an NMAC, and their partial separations never rank them among the worst."""

import pandas as pd

from reports import tables
from reports.rundir.schema import normalize_rows


def _rows() -> pd.DataFrame:
    records = []
    for i in range(4):
        for eq in ("none", "local-level"):
            failed = i == 3 and eq == "local-level"
            records.append(
                {
                    "encounter_id": f"e{i}",
                    "batch_index": i,
                    "equipage": eq,
                    "seed": 7,
                    "status": "diverged" if failed else "ok",
                    "error": "Diverged: ground" if failed else "",
                    "nmac": pd.NA if failed else (i == 0),
                    "lowc": pd.NA if failed else (i <= 1),
                    # the part flown before the failure came closest of all
                    "min_horizontal_m": 5.0 if failed else 200.0 + 10.0 * i,
                    "vertical_at_min_m": 1.0,
                    "geom_approach_deg": 170.0,
                    "intruder_class": "cessna",
                    "geom_vertical": "level",
                    "weight": 1.0,
                }
            )
    return normalize_rows(pd.DataFrame.from_records(records))


def test_failed_runs_are_not_counted_as_runs_without_nmac() -> None:
    geometry = tables.risk_by_geometry(_rows())
    by_class = geometry[geometry["factor"] == "intruder class"].set_index("equipage")
    # encounter 3 failed equipped: left out of both equipages (paired), not a non-NMAC
    assert by_class.loc["none", "n"] == 3 and by_class.loc["local-level", "n"] == 3
    assert by_class.loc["none", "n_nmac"] == 1 and by_class.loc["local-level", "n_nmac"] == 1


def test_failed_runs_are_not_among_the_worst_and_are_in_the_failures_table() -> None:
    rows = _rows()
    worst = tables.worst_encounters(rows, equipped="local-level")
    assert worst["encounter_id"].tolist() == ["e0", "e1", "e2"]
    assert worst["nmac"].tolist() == [True, False, False]
    failures = tables.failures_table(rows)
    assert failures["encounter_id"].tolist() == ["e3"]
    assert failures["status"].tolist() == ["diverged"]
