"""risk_by_geometry on rows without a weight column: every run weighs 1 (it raised
AttributeError: pd.to_numeric of the scalar default has no .fillna)."""

import pandas as pd
import pytest

from reports import tables


def _rows() -> pd.DataFrame:
    nmac = {"none": [True, True, False, False], "local-level": [False, True, False, False]}
    records = []
    for eq, hits in nmac.items():
        for i, hit in enumerate(hits):
            records.append(
                {
                    "encounter_id": f"e{i}",
                    "batch_index": i,
                    "equipage": eq,
                    "status": "ok",
                    "nmac": hit,
                    "geom_approach_deg": 10.0 + 90.0 * i,
                    "intruder_class": "cessna" if i < 2 else "quad",
                    "geom_vertical": "level",
                }
            )
    return pd.DataFrame.from_records(records)


def test_missing_weight_column_weighs_every_run_one() -> None:
    rows = _rows()
    without = tables.risk_by_geometry(rows)
    with_ones = tables.risk_by_geometry(rows.assign(weight=1.0))
    pd.testing.assert_frame_equal(without, with_ones)
    by_class = without[without["factor"] == "intruder class"].set_index(["level", "equipage"])
    assert by_class.loc[("cessna", "none"), "n_nmac"] == 2
    assert by_class.loc[("cessna", "local-level"), "p_nmac"] == pytest.approx(0.5)
    assert by_class.loc[("quad", "none"), "p_nmac"] == 0.0


def test_the_geometry_table_keeps_the_order_the_batch_asked_for() -> None:
    """The baseline first, then the equipages as --equipage named them, not alphabetically."""
    import pandas as pd

    from reports.tables import risk_by_geometry_wide

    geometry = pd.DataFrame(
        [
            {
                "factor": "approach",
                "level": "head-on",
                "equipage": eq,
                "n": 4,
                "n_nmac": 1,
                "p_nmac": 0.25,
                "ci95_low": 0.05,
                "ci95_high": 0.7,
            }
            for eq in ("bands", "none", "mvp", "daidalus")
        ]
    )
    wide = risk_by_geometry_wide(geometry, ["none", "mvp", "daidalus", "bands"])
    labels = [c[: -len(" n")] for c in wide.columns if c.endswith(" n")]
    assert labels == ["unequipped", "mvp", "daidalus", "bands"]
    assert [
        c[: -len(" n")] for c in risk_by_geometry_wide(geometry).columns if c.endswith(" n")
    ] == ["unequipped", "bands", "daidalus", "mvp"]  # no order given
