"""The report's figures as matplotlib `Figure`s (no pyplot, no global state) from the rows."""

from __future__ import annotations

import zlib

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from reports.rundir.schema import BASELINE
from reports.tables import analysed_rows, equipped_name, equipped_names, paired_paths
from reports.volumes import NMAC_VOLUME_M, WELL_CLEAR_VOLUME_M

# The paper's single scenario: the avoidance path flew 1955 m against the 1500 m mission.
PAPER_PATH_M = 1955.0
PAPER_NOMINAL_M = 1500.0
PAPER_PATH_RATIO = PAPER_PATH_M / PAPER_NOMINAL_M
NMAC_COLOUR = "#d62728"
WELL_CLEAR_COLOUR = "#ff7f0e"
COLOURS = {
    BASELINE: "#7f7f7f",
    "local-level": "#1f77b4",
    "local-level-wc": "#17becf",
    "mvp": "#9467bd",
    "bands": "#8c564b",
    "daidalus": "#2ca02c",
}
# Equipages the table does not know (plugins, external processes): a colour picked by a stable
# hash of the name, so a name keeps its colour from page to page.
FALLBACK_COLOURS = ("#e377c2", "#bcbd22", "#393b79", "#637939", "#8c6d31", "#7b4173")
LABELS = {BASELINE: "unequipped"}


def _label(equipage: str) -> str:
    return LABELS.get(equipage, f"equipped ({equipage})")


def _colour(equipage: str) -> str:
    # no red or orange in either table: the volumes' colours
    known = COLOURS.get(equipage)
    if known is not None:
        return known
    return FALLBACK_COLOURS[zlib.crc32(equipage.encode()) % len(FALLBACK_COLOURS)]


def _numeric(series: pd.Series) -> np.ndarray:
    return np.asarray(pd.to_numeric(series, errors="coerce").dropna(), dtype=float)


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def path_length_histogram(frame: pd.DataFrame) -> Figure:
    """The avoidance cost, paired: per encounter, the equipped flown path over the same
    encounter's unequipped flown path (1 = no cost), for every equipped equipage (the batch's
    equipped one filled, the others outlined); the paper's 1.30 marked for scale."""
    fig = Figure(figsize=(9.6, 3.8), layout="constrained")
    ax = fig.add_subplot()
    ratios = {eq: _numeric(paired_paths(frame, eq)["path_ratio"]) for eq in equipped_names(frame)}
    ratios = {eq: r for eq, r in ratios.items() if r.size}
    if ratios:
        every = np.concatenate(list(ratios.values()))
        top = max(float(every.max()), PAPER_PATH_RATIO) * 1.02
        bins = np.linspace(min(1.0, float(every.min())), top, 41).tolist()
        for k, (eq, r) in enumerate(ratios.items()):
            style = dict(histtype="bar") if k == 0 else dict(histtype="step", linewidth=1.6)
            ax.hist(
                r,
                bins=bins,
                color=_colour(eq),
                **style,
                label=f"{_label(eq)} / unequipped, same encounter; n = {r.size}",
            )
    else:
        _no_data(ax, "no encounter flown to its end both unequipped and equipped")
    ax.axvline(
        PAPER_PATH_RATIO,
        color="#d62728",
        linestyle="--",
        label=f"paper, one scenario: {PAPER_PATH_M:.0f} m against its "
        f"{PAPER_NOMINAL_M:.0f} m mission = {PAPER_PATH_RATIO:.2f}",
    )
    ax.set_xlabel("equipped flown path / unequipped flown path (same encounter)")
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
    ax.axvline(
        budget_ms,
        color="#d62728",
        linestyle="--",
        label=f"budget: one planning cycle = {budget_ms:g} ms",
    )
    ax.set_xlabel("planner cycle time (ms)")
    ax.set_ylabel("runs")
    ax.legend(loc="upper left", fontsize="small")
    return fig


def _volume_label(name: str, volume: tuple[float, float]) -> str:
    return f"{name} volume ({volume[0]:g} m, {volume[1]:g} m)"


def _draw_volumes(ax: Axes, nmac: tuple[float, float], well_clear: tuple[float, float]) -> None:
    ax.add_patch(
        Rectangle(
            (0.0, 0.0),
            *well_clear,
            fill=False,
            edgecolor=WELL_CLEAR_COLOUR,
            linestyle=":",
            linewidth=1.8,
            label=_volume_label("well-clear", well_clear),
        )
    )
    ax.add_patch(
        Rectangle(
            (0.0, 0.0),
            *nmac,
            fill=True,
            facecolor=NMAC_COLOUR,
            alpha=0.15,
            edgecolor=NMAC_COLOUR,
            linestyle="--",
            linewidth=1.4,
            label=_volume_label("NMAC", nmac),
        )
    )


def miss_scatter(
    frame: pd.DataFrame,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    well_clear_volume_m: tuple[float, float] = WELL_CLEAR_VOLUME_M,
) -> Figure:
    """Horizontal against vertical miss at the closest approach, one panel per equipage, with
    the NMAC and well-clear volumes; each run marked NMAC, lost well clear, or well clear."""
    rows = analysed_rows(frame)
    equipages = [BASELINE, equipped_name(frame)]
    extra = sorted(set(map(str, rows["equipage"])) - set(equipages))
    equipages += extra
    fig = Figure(figsize=(6.4 * len(equipages) / 1.6, 4.2), layout="constrained")
    axes = fig.subplots(1, len(equipages), sharex=True, sharey=True, squeeze=False)[0]
    h_all = _numeric(rows["min_horizontal_m"])
    v_all = np.abs(_numeric(rows["vertical_at_min_m"]))
    h_top = max(float(h_all.max()) if h_all.size else 0.0, well_clear_volume_m[0]) * 1.08
    v_top = max(float(v_all.max()) if v_all.size else 0.0, well_clear_volume_m[1]) * 1.08
    for ax, eq in zip(axes, equipages, strict=True):
        sub = rows[rows["equipage"] == eq]
        h = pd.to_numeric(sub["min_horizontal_m"], errors="coerce").to_numpy(float)
        v = np.abs(pd.to_numeric(sub["vertical_at_min_m"], errors="coerce").to_numpy(float))
        nmac = sub["nmac"].astype("boolean").fillna(False).to_numpy(dtype=bool)
        lowc = sub["lowc"].astype("boolean").fillna(False).to_numpy(dtype=bool) & ~nmac
        clear = ~nmac & ~lowc
        _draw_volumes(ax, nmac_volume_m, well_clear_volume_m)
        ax.scatter(
            h[clear],
            v[clear],
            s=14,
            facecolors="none",
            edgecolors=_colour(eq),
            label=f"stayed well clear ({int(clear.sum())})",
        )
        ax.scatter(
            h[lowc],
            v[lowc],
            s=12,
            color=_colour(eq),
            label=f"lost well clear, no NMAC ({int(lowc.sum())})",
        )
        ax.scatter(
            h[nmac], v[nmac], s=18, color=NMAC_COLOUR, marker="x", label=f"NMAC ({int(nmac.sum())})"
        )
        ax.set_title(f"{_label(eq)}, n = {len(sub)}", fontsize="medium")
        ax.set_xlabel("min horizontal separation (m)")
        ax.set_xlim(0.0, h_top)
        ax.set_ylim(0.0, v_top)
        ax.legend(loc="upper right", fontsize="x-small", framealpha=0.9)
    axes[0].set_ylabel("|vertical separation| at that time (m)")
    return fig


def separation_cdf(
    frame: pd.DataFrame,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    well_clear_volume_m: tuple[float, float] = WELL_CLEAR_VOLUME_M,
) -> Figure:
    """Empirical CDFs of the minimum horizontal separation and of the vertical one at that time,
    against the NMAC and well-clear limits."""
    rows = analysed_rows(frame)
    fig = Figure(figsize=(9.6, 3.6), layout="constrained")
    ax_h, ax_v = fig.subplots(1, 2)
    for eq in [BASELINE, *sorted(set(map(str, rows["equipage"])) - {BASELINE})]:
        sub = rows[rows["equipage"] == eq]
        for ax, col, absolute in (
            (ax_h, "min_horizontal_m", False),
            (ax_v, "vertical_at_min_m", True),
        ):
            values = np.sort(_numeric(sub[col]))
            if absolute:
                values = np.sort(np.abs(values))
            if values.size:
                ax.step(
                    values,
                    np.arange(1, values.size + 1) / values.size,
                    where="post",
                    color=_colour(eq),
                    label=f"{_label(eq)}, n = {values.size}",
                )
    for ax, k in ((ax_h, 0), (ax_v, 1)):
        ax.axvline(
            nmac_volume_m[k],
            color=NMAC_COLOUR,
            linestyle="--",
            label=f"NMAC {nmac_volume_m[k]:g} m",
        )
        ax.axvline(
            well_clear_volume_m[k],
            color=WELL_CLEAR_COLOUR,
            linestyle=":",
            linewidth=1.8,
            label=f"well clear {well_clear_volume_m[k]:g} m",
        )
    ax_h.set_xlabel("min horizontal separation (m)")
    ax_v.set_xlabel("|vertical separation| at min horizontal (m)")
    for ax in (ax_h, ax_v):
        ax.set_ylabel("fraction of runs")
        ax.set_ylim(0.0, 1.02)
        ax.legend(loc="lower right", fontsize="x-small")
    return fig
