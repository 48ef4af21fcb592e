"""A run stopped at the time limit before its mission was complete has no path cost: the
statistics and the report's path tables leave it out and say how many they left out."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from reports.stats import summarize
from reports.tables import paired_path_percentiles, paired_paths, path_length_percentiles

N = 10
CENSORED = (3, 7)  # encounters whose mvp run hit the limit


def _rows() -> pd.DataFrame:
    rows = []
    for i in range(N):
        for eq in ("none", "mvp"):
            censored = eq == "mvp" and i in CENSORED
            length = 1000.0 + (0.0 if eq == "none" else 100.0 * i)
            rows.append(
                {
                    "batch_index": i,
                    "encounter_id": f"e{i}",
                    "equipage": eq,
                    "status": "ok",
                    "nmac": False,
                    "lowc": False,
                    "weight": 1.0,
                    "mission_complete": not censored,
                    "path_length_m": math.nan if censored else length,
                    "nominal_path_length_m": 1000.0,
                    "path_ratio": math.nan if censored else length / 1000.0,
                    "extra_path_m": math.nan if censored else length - 1000.0,
                    "time_lost_s": math.nan if censored else 0.0,
                    "latency_p50_ms": 1.0,
                    "latency_p99_ms": 2.0,
                }
            )
    frame = pd.DataFrame(rows)
    frame["mission_complete"] = frame["mission_complete"].astype("boolean")
    return frame


MEASURED = [100.0 * i for i in range(N) if i not in CENSORED]


def test_summary_leaves_censored_paths_out_and_counts_them() -> None:
    s = summarize(_rows(), equipped="mvp")
    mvp = s["comparison"]["against_none"]["mvp"]
    assert mvp["n_path_censored"] == len(CENSORED)
    assert mvp["paired_extra_path_m"]["p50"] == pytest.approx(float(np.median(MEASURED)))
    assert mvp["paired_extra_path_m"]["mean"] == pytest.approx(float(np.mean(MEASURED)))
    assert s["equipages"]["mvp"]["n_path_censored"] == len(CENSORED)
    assert s["equipages"]["none"]["n_path_censored"] == 0
    assert s["equipages"]["mvp"]["extra_path_m"]["p50"] == pytest.approx(np.median(MEASURED))


def test_the_path_tables_count_what_they_leave_out() -> None:
    frame = _rows()
    paired = paired_paths(frame, "mvp")
    assert paired["censored"].tolist() == [i in CENSORED for i in range(N)]
    table = paired_path_percentiles(frame, "mvp")
    assert (table["n"] == N - len(CENSORED)).all()
    assert (table["censored"] == len(CENSORED)).all()
    extra = table[table["quantity"].str.contains("-")].iloc[0]
    assert extra["p50"] == pytest.approx(float(np.median(MEASURED)))
    own = path_length_percentiles(frame)
    assert own.set_index("equipage")["censored"].to_dict() == {"mvp": len(CENSORED), "none": 0}
