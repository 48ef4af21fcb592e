"""The report's figures as matplotlib `Figure`s (no pyplot, no global state) from the rows."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from reports.tables import BASELINE, analysed_rows, equipped_name

# The paper's single scenario: the avoidance path flew 1955 m against the 1500 m mission.
PAPER_PATH_M = 1955.0
PAPER_NOMINAL_M = 1500.0
PAPER_PATH_RATIO = PAPER_PATH_M / PAPER_NOMINAL_M
NMAC_HORIZONTAL_M = 152.4
NMAC_VERTICAL_M = 30.48
COLOURS = {BASELINE: "#7f7f7f", "local-level": "#1f77b4"}
LABELS = {BASELINE: "unequipped", "local-level": "equipped (local-level)"}


def _label(equipage: str) -> str:
    return LABELS.get(equipage, f"equipped ({equipage})")


def _colour(equipage: str) -> str:
    return COLOURS.get(equipage, "#2ca02c")


def _numeric(series: pd.Series) -> np.ndarray:
    return np.asarray(pd.to_numeric(series, errors="coerce").dropna(), dtype=float)


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def path_length_histogram(frame: pd.DataFrame) -> Figure:
    """Histogram of flown / nominal path length of the equipped runs, the paper's 1.30 marked."""
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    rows = analysed_rows(frame)
    equipped = equipped_name(frame)
    ratios = _numeric(rows.loc[rows["equipage"] == equipped, "path_ratio"])
    if ratios.size:
        top = max(float(ratios.max()), PAPER_PATH_RATIO) * 1.02
        bins = np.linspace(min(1.0, float(ratios.min())), top, 31).tolist()
        ax.hist(ratios, bins=bins, color=_colour(equipped), label=f"{_label(equipped)}, "
                f"n = {ratios.size}")
    else:
        _no_data(ax, "no finished equipped runs")
    ax.axvline(PAPER_PATH_RATIO, color="#d62728", linestyle="--",
               label=f"paper, one scenario: {PAPER_PATH_M:.0f} / {PAPER_NOMINAL_M:.0f} m "
               f"= {PAPER_PATH_RATIO:.2f}")
    ax.set_xlabel("flown / nominal path length")
    ax.set_ylabel("encounters")
    ax.legend(loc="upper right", fontsize="small")
    return fig


def latency_histogram(frame: pd.DataFrame, budget_ms: float) -> Figure:
    """Histogram of each equipped run's median and worst planning-cycle time, against the budget."""
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    rows = analysed_rows(frame)
    rows = rows[pd.to_numeric(rows["latency_max_ms"], errors="coerce").notna()]
    p50 = _numeric(rows["latency_p50_ms"])
    worst = _numeric(rows["latency_max_ms"])
    if p50.size or worst.size:
        values = np.concatenate([p50, worst, [budget_ms]])
        values = values[values > 0]
        bins = np.geomspace(values.min() / 1.5, values.max() * 1.5, 40).tolist()
        ax.hist(p50, bins=bins, alpha=0.7, color="#1f77b4", label="median cycle, per run")
        ax.hist(worst, bins=bins, alpha=0.6, color="#ff7f0e", label="worst cycle, per run")
        ax.set_xscale("log")
    else:
        _no_data(ax, "no planner cycles")
    ax.axvline(budget_ms, color="#d62728", linestyle="--",
               label=f"budget: one planning cycle = {budget_ms:g} ms")
    ax.set_xlabel("planner cycle time (ms)")
    ax.set_ylabel("runs")
    ax.legend(loc="upper left", fontsize="small")
    return fig


def _draw_nmac_box(ax: Axes) -> None:
    ax.add_patch(Rectangle((0.0, 0.0), NMAC_HORIZONTAL_M, NMAC_VERTICAL_M, fill=True,
                           facecolor="#d62728", alpha=0.12, edgecolor="#d62728",
                           label="NMAC volume (152.4 m, 30.48 m)"))


def miss_scatter(frame: pd.DataFrame) -> Figure:
    """Horizontal against vertical miss at the closest approach, one panel per equipage."""
    rows = analysed_rows(frame)
    equipages = [BASELINE, equipped_name(frame)]
    extra = sorted(set(map(str, rows["equipage"])) - set(equipages))
    equipages += extra
    fig = Figure(figsize=(6.4 * len(equipages) / 1.6, 3.8), layout="constrained")
    axes = fig.subplots(1, len(equipages), sharex=True, sharey=True, squeeze=False)[0]
    h_all = _numeric(rows["min_horizontal_m"])
    v_all = np.abs(_numeric(rows["vertical_at_min_m"]))
    h_top = max(float(h_all.max()) if h_all.size else 0.0, NMAC_HORIZONTAL_M) * 1.1
    v_top = max(float(v_all.max()) if v_all.size else 0.0, NMAC_VERTICAL_M) * 1.1
    for ax, eq in zip(axes, equipages, strict=True):
        sub = rows[rows["equipage"] == eq]
        h = pd.to_numeric(sub["min_horizontal_m"], errors="coerce").to_numpy(float)
        v = np.abs(pd.to_numeric(sub["vertical_at_min_m"], errors="coerce").to_numpy(float))
        nmac = sub["nmac"].astype("boolean").fillna(False).to_numpy(dtype=bool)
        _draw_nmac_box(ax)
        ax.scatter(h[~nmac], v[~nmac], s=12, color=_colour(eq), label="no NMAC")
        ax.scatter(h[nmac], v[nmac], s=16, color="#d62728", marker="x",
                   label=f"NMAC ({int(nmac.sum())})")
        ax.set_title(f"{_label(eq)}, n = {len(sub)}", fontsize="medium")
        ax.set_xlabel("min horizontal separation (m)")
        ax.set_xlim(0.0, h_top)
        ax.set_ylim(0.0, v_top)
        ax.legend(loc="upper right", fontsize="x-small")
    axes[0].set_ylabel("|vertical separation| at that time (m)")
    return fig


def separation_cdf(frame: pd.DataFrame) -> Figure:
    """Empirical CDFs of the minimum horizontal separation and of the vertical one at that time."""
    rows = analysed_rows(frame)
    fig = Figure(figsize=(9.6, 3.6), layout="constrained")
    ax_h, ax_v = fig.subplots(1, 2)
    for eq in [BASELINE, *sorted(set(map(str, rows["equipage"])) - {BASELINE})]:
        sub = rows[rows["equipage"] == eq]
        for ax, col, absolute in ((ax_h, "min_horizontal_m", False),
                                  (ax_v, "vertical_at_min_m", True)):
            values = np.sort(_numeric(sub[col]))
            if absolute:
                values = np.sort(np.abs(values))
            if values.size:
                ax.step(values, np.arange(1, values.size + 1) / values.size, where="post",
                        color=_colour(eq), label=f"{_label(eq)}, n = {values.size}")
    ax_h.axvline(NMAC_HORIZONTAL_M, color="#d62728", linestyle="--", label="NMAC 152.4 m")
    ax_v.axvline(NMAC_VERTICAL_M, color="#d62728", linestyle="--", label="NMAC 30.48 m")
    ax_h.set_xlabel("min horizontal separation (m)")
    ax_v.set_xlabel("|vertical separation| at min horizontal (m)")
    for ax in (ax_h, ax_v):
        ax.set_ylabel("fraction of runs")
        ax.set_ylim(0.0, 1.02)
        ax.legend(loc="lower right", fontsize="x-small")
    return fig

