"""The sweep's trade-off figure says why a panel is empty instead of warning about a legend."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from reports.sweep import trade_off_figure


def _table(ratio: float) -> pd.DataFrame:
    row = {
        "point": "p000",
        "equipage": "local-level",
        "extra_path_pct_p50": 1.5,
        "extra_path_pct_p50_lo95": 1.0,
        "extra_path_pct_p50_hi95": 2.0,
        "pareto": True,
    }
    for metric in ("lowc_ratio", "nmac_ratio"):
        row |= {metric: ratio, f"{metric}_lo95": ratio, f"{metric}_hi95": ratio}
    return pd.DataFrame([row])


def _texts(fig: object) -> list[list[str]]:
    return [[t.get_text() for t in ax.texts] for ax in fig.axes]  # type: ignore[attr-defined]


def test_undefined_ratios_are_said_without_a_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = trade_off_figure(_table(np.nan))
    assert all(ax.get_legend() is None for ax in fig.axes)
    assert _texts(fig) == [["no ratio defined: no event unequipped"]] * 2


def test_defined_ratios_get_a_legend() -> None:
    fig = trade_off_figure(_table(0.5))
    assert all(ax.get_legend() is not None for ax in fig.axes)
    assert all("no ratio defined" not in " ".join(t) for t in _texts(fig))
