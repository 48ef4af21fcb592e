"""Figures of one encounter from its trajectory frame (the paper's Figs 9 and 10).

The frame is long format: ``t_s, object, north_m, east_m, down_m`` with object "ownship", an
intruder id or `reports.rundir.schema.WAYPOINT_OBJECT` (a planning cycle's avoidance waypoint, as
a batch stores them), and optionally ``equipage`` (several ownship tracks of the same encounter:
the intruders, flown in closed form, are the same in each). Functions return
`matplotlib.figure.Figure` objects (Agg canvas, no pyplot state): save them with
``fig.savefig(path)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
from matplotlib.ticker import LogLocator, NullLocator, ScalarFormatter
from numpy.typing import ArrayLike, NDArray

from reports.rundir.schema import BASELINE, WAYPOINT_OBJECT
from reports.volumes import NMAC_VOLUME_M, WELL_CLEAR_VOLUME_M

OWNSHIP = "ownship"
# Figure sizes (inches): 1250 px wide at 100 dpi, legible at 100 % zoom.
VIEW_SIZE_IN = (12.5, 5.6)
SEPARATION_SIZE_IN = (12.5, 5.0)
NMAC_STYLE: dict[str, Any] = dict(color="#d62728", ls=(0, (6, 3)), lw=1.6)
WELL_CLEAR_STYLE: dict[str, Any] = dict(color="#ff7f0e", ls=":", lw=1.8)
_OWN_COLOURS = ("tab:blue", "tab:green", "tab:olive", "tab:brown")
UNEQUIPPED_STYLE: dict[str, Any] = dict(color="0.4", ls="--")
# No red or orange: those are the volumes'.
_INTRUDER_COLOURS = ("tab:purple", "tab:cyan", "tab:pink", "tab:brown", "black", "tab:olive")


@dataclass(frozen=True)
class Closest:
    """Closest horizontal approach of one ownship track to one intruder (sampled)."""

    equipage: str
    intruder: str
    t_s: float
    horizontal_m: float
    relative_altitude_m: float
    ownship_ned: tuple[float, float, float]
    intruder_ned: tuple[float, float, float]


def _tracks(trajectory: pd.DataFrame) -> tuple[dict[str, pd.DataFrame], dict[str, pd.DataFrame]]:
    """({equipage: ownship track}, {intruder id: track}), each sorted by time."""
    missing = {"t_s", "object", "north_m", "east_m", "down_m"} - set(trajectory.columns)
    if missing:
        raise ValueError(f"trajectory: missing columns {sorted(missing)}")
    frame = trajectory.sort_values("t_s", kind="stable")
    frame = frame[frame["object"].astype(str) != WAYPOINT_OBJECT]
    if "equipage" in frame.columns:
        groups = {str(k): g for k, g in frame.groupby("equipage", sort=False)}
    else:
        groups = {"": frame}
    owns = {k: g[g["object"] == OWNSHIP] for k, g in groups.items()}
    owns = {k: g for k, g in owns.items() if len(g)}  # a run that failed before recording
    owns = dict(sorted(owns.items(), key=lambda kv: kv[0] != BASELINE))  # unequipped first
    if not owns:
        return {}, {}
    first = groups[next(iter(owns))]
    ids = [str(o) for o in pd.unique(first["object"]) if o != OWNSHIP]
    intruders = {i: first[first["object"].astype(str) == i] for i in ids}
    return owns, intruders


def _no_data(title: str | None, figsize: tuple[float, float]) -> Figure:
    """The figure of a trajectory without ownship states (the run failed before recording)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.text(0.5, 0.5, "no data: no ownship state was recorded", ha="center", va="center")
    ax.set_axis_off()
    if title:
        fig.suptitle(title)
    return fig


def _xyz(track: pd.DataFrame) -> NDArray[np.float64]:
    out: NDArray[np.float64] = track[["north_m", "east_m", "down_m"]].to_numpy(dtype=float)
    return out


def _aligned(own: pd.DataFrame, intr: pd.DataFrame) -> tuple[NDArray[np.float64], ...]:
    """Intruder positions interpolated to the ownship's record times."""
    t = own["t_s"].to_numpy(dtype=float)
    ti = intr["t_s"].to_numpy(dtype=float)
    if len(ti) == 0:
        return t[:0], _xyz(own)[:0], _xyz(intr)
    p = _xyz(intr)
    q = np.column_stack([np.interp(t, ti, p[:, k]) for k in range(3)])
    keep = (t >= ti.min()) & (t <= ti.max())
    return t[keep], _xyz(own)[keep], q[keep]


def closest_approaches(trajectory: pd.DataFrame) -> list[Closest]:
    """Per ownship track and intruder: the recorded instant of least horizontal range."""
    owns, intruders = _tracks(trajectory)
    out = []
    for eq, own in owns.items():
        for iid, intr in intruders.items():
            t, o, p = _aligned(own, intr)
            if len(t) == 0:
                continue
            rng = np.hypot(*(p - o)[:, :2].T)
            j = int(np.argmin(rng))
            out.append(
                Closest(
                    eq,
                    iid,
                    float(t[j]),
                    float(rng[j]),
                    float(o[j, 2] - p[j, 2]),
                    _t3(o[j]),
                    _t3(p[j]),
                )
            )
    return out


def _t3(v: ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float)
    return (float(a[0]), float(a[1]), float(a[2]))


def _along_axis(owns: dict[str, pd.DataFrame]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Origin and unit direction of the side view: the first ownship track's start -> end."""
    p = _xyz(next(iter(owns.values())))
    origin = p[0, :2]
    d = p[-1, :2] - origin
    norm = float(np.hypot(*d))
    return origin, (d / norm if norm > 1e-6 else np.array([1.0, 0.0]))


def ownship_label(eq: str) -> str:
    """ "ownship unequipped", "ownship equipped (local-level)", or "ownship" (no equipage)."""
    if not eq:
        return "ownship"
    return "ownship unequipped" if eq == BASELINE else f"ownship equipped ({eq})"


def intruder_label(iid: str) -> str:
    return iid if iid.lower().startswith("intruder") else f"intruder {iid}"


def _own_styles(equipages: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The unequipped ownship grey and dashed; equipped ones in colour, the first solid."""
    styles = {}
    equipped = [eq for eq in equipages if eq != BASELINE]
    for eq in equipages:
        i = equipped.index(eq) if eq in equipped else 0
        styles[eq] = (
            dict(UNEQUIPPED_STYLE)
            if eq == BASELINE
            else dict(color=_OWN_COLOURS[i % 4], ls=("-", "-.", ":", (0, (3, 1, 1, 1)))[i % 4])
        )
    return styles


def stored_waypoints(trajectory: pd.DataFrame) -> dict[str, NDArray[np.float64]]:
    """{equipage: n x 3 NED} of the avoidance waypoints a batch's tracks hold (object
    WAYPOINT_OBJECT); empty when there are none."""
    if "object" not in trajectory.columns:
        return {}
    rows = trajectory[trajectory["object"].astype(str) == WAYPOINT_OBJECT]
    if rows.empty:
        return {}
    if "equipage" not in rows.columns:
        return {"": _xyz(rows)}
    return {str(eq): _xyz(g) for eq, g in rows.groupby("equipage", sort=False)}


def _volume_text(volume: tuple[float, float]) -> str:
    return f"{volume[0]:g} m, \u00b1{volume[1]:g} m"


def encounter_figure(
    trajectory: pd.DataFrame,
    avoidance_waypoints_ned: ArrayLike | Mapping[str, ArrayLike] | None = None,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    title: str | None = None,
    figsize: tuple[float, float] = VIEW_SIZE_IN,
    legend: bool = True,
    well_clear_volume_m: tuple[float, float] | None = WELL_CLEAR_VOLUME_M,
    fixed_layout: bool = False,
) -> Figure:
    """Top view (east, north) and side view (along the ownship track, altitude).

    Tracks of the ownship (one per equipage) and the intruders, the avoidance waypoints
    (an array, or {equipage: array}; by default those the frame holds), and the NMAC and
    well-clear volumes drawn around each intruder at its closest approach (circles on top,
    rectangles on the side). The legend, below both views, names every line. fixed_layout
    places the axes by fixed margins instead of matplotlib's constrained layout (a third of
    the drawing time, for the report's many figures).
    """
    owns, intruders = _tracks(trajectory)
    if not owns:
        return _no_data(title, figsize)
    if avoidance_waypoints_ned is None:
        avoidance_waypoints_ned = stored_waypoints(trajectory) or None
    fig = Figure(figsize=figsize, layout=None if fixed_layout else "constrained")
    FigureCanvasAgg(fig)
    top, side = fig.subplots(1, 2, width_ratios=(1.0, 1.4))
    if fixed_layout:
        _place(
            fig, (top, side), (1.0, 1.4), rows=1, bottom_in=1.3 if legend else 0.6, right_in=0.25
        )
    origin, axis = _along_axis(owns)

    def along(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray((p[:, :2] - origin) @ axis)

    own_styles = _own_styles(list(owns))
    for eq, own in owns.items():
        p = _xyz(own)
        style = dict(
            own_styles[eq], lw=1.8, label=ownship_label(eq), zorder=3 if eq == BASELINE else 2
        )  # dashed over the equipped track
        top.plot(p[:, 1], p[:, 0], **style)
        side.plot(along(p), -p[:, 2], **style)
        top.plot(p[0, 1], p[0, 0], "o", color=style["color"], ms=5)
        side.plot(float(along(p)[0]), -p[0, 2], "o", color=style["color"], ms=5)
    colours = {iid: _INTRUDER_COLOURS[j % 6] for j, iid in enumerate(intruders)}
    for iid, intr in intruders.items():
        p = _xyz(intr)
        label = intruder_label(iid)
        top.plot(p[:, 1], p[:, 0], color=colours[iid], lw=1.2, label=label)
        top.plot(p[0, 1], p[0, 0], "^", color=colours[iid], ms=5)
        side.plot(float(along(p)[0]), -p[0, 2], "^", color=colours[iid], ms=5)  # as the legend
        side.plot(along(p), -p[:, 2], color=colours[iid], lw=1.2, label=label)
    _waypoints(top, side, avoidance_waypoints_ned, along)
    volumes = [(nmac_volume_m, NMAC_STYLE, "NMAC")]
    if well_clear_volume_m is not None:
        volumes.append((well_clear_volume_m, WELL_CLEAR_STYLE, "well-clear"))
    for c in closest_approaches(trajectory):
        col = colours[c.intruder]
        pi = np.asarray([c.intruder_ned])
        po = np.asarray([c.ownship_ned])
        a = float(along(pi)[0])
        for (h, v), vstyle, _ in volumes:
            line = dict(fill=False, ec=vstyle["color"], ls=vstyle["ls"], lw=vstyle["lw"])
            top.add_patch(Circle((pi[0, 1], pi[0, 0]), h, **line))
            side.add_patch(Rectangle((a - h, -pi[0, 2] - v), 2 * h, 2 * v, **line))
        top.plot([pi[0, 1], po[0, 1]], [pi[0, 0], po[0, 0]], ":", color=col, lw=0.8)
        side.plot(float(along(po)[0]), -po[0, 2], "x", color=col, ms=6)
    # Frame the ownship's tracks (intruders come from far away and would shrink them).
    own_all = np.vstack([_xyz(o) for o in owns.values()])
    lo, hi = own_all.min(axis=0), own_all.max(axis=0)
    pad = max(400.0, 0.25 * float(np.max(hi[:2] - lo[:2])))
    # A square window about the tracks: with the equal aspect it fills the (square-ish) box.
    half = 0.5 * float(np.max(hi[:2] - lo[:2])) + pad
    mid = 0.5 * (lo + hi)
    top.set_xlim(mid[1] - half, mid[1] + half)
    top.set_ylim(mid[0] - half, mid[0] + half)
    span = along(own_all)
    side.set_xlim(float(span.min()) - pad, float(span.max()) + pad)
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.set_aspect("equal", adjustable="box")  # the limits above stay; the box fits them
    top.set_title("top view", y=1.0)  # a fixed y: no search for room above the ticks
    side.set_xlabel("along the ownship's track (m)")
    side.set_ylabel("altitude (m)")
    side.set_title("side view (volumes at closest approach)", y=1.0)
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
    if legend:
        handles = [h for h in top.get_lines() if not h.get_label().startswith("_")]
        handles += [
            Line2D([], [], ls="none", marker="o", color="0.3", label="ownship start"),
            Line2D([], [], ls="none", marker="^", color="0.3", label="intruder start"),
            Line2D(
                [],
                [],
                ls="none",
                marker="x",
                color="0.3",
                label="ownship at closest approach (side view)",
            ),
        ]
        handles += [
            Patch(
                fill=False,
                ec=st["color"],
                ls=st["ls"],
                lw=st["lw"],
                label=f"{name} volume ({_volume_text(vol)}) at closest approach",
            )
            for vol, st, name in volumes
        ]
        where = (
            dict(loc="lower center", bbox_to_anchor=(0.5, 0.0))
            if fixed_layout
            else dict(loc="outside lower center")
        )
        fig.legend(handles=handles, ncols=3, fontsize="small", **where)
    if title:
        fig.suptitle(title)
    return fig


def _waypoints(
    top: Axes,
    side: Axes,
    waypoints: ArrayLike | Mapping[str, ArrayLike] | None,
    along: object,
) -> None:
    if waypoints is None:
        return
    sets = waypoints if isinstance(waypoints, Mapping) else {"": waypoints}
    for eq, w in sets.items():
        arr = np.asarray(w, dtype=float).reshape(-1, 3)
        if len(arr) == 0:
            continue
        label = f"avoidance waypoints ({eq})" if eq else "avoidance waypoints"
        # Every planning cycle's waypoints (each replaced the last): faint, under the tracks.
        style: dict[str, Any] = dict(
            marker="s", ls="none", color="0.25", ms=3.0, alpha=0.4, zorder=1, label=label
        )
        top.plot(arr[:, 1], arr[:, 0], **style)
        side.plot(along(arr), -arr[:, 2], **style)  # type: ignore[operator]


def separation_figure(
    trajectory: pd.DataFrame,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    title: str | None = None,
    figsize: tuple[float, float] = SEPARATION_SIZE_IN,
    legend: bool = True,
    well_clear_volume_m: tuple[float, float] | None = WELL_CLEAR_VOLUME_M,
    fixed_layout: bool = False,
) -> Figure:
    """Horizontal range and relative altitude (intruder minus ownship) over time, against the
    NMAC and well-clear volumes' limits (the paper's Fig. 10). A volume is entered when both
    limits are broken at once; the legend, at the right, names every line."""
    owns, intruders = _tracks(trajectory)
    if not owns:
        return _no_data(title, figsize)
    fig = Figure(figsize=figsize, layout=None if fixed_layout else "constrained")
    FigureCanvasAgg(fig)
    rng_ax, alt_ax = fig.subplots(2, 1, sharex=True)
    if fixed_layout:
        _place(
            fig, (rng_ax, alt_ax), (1.0, 1.0), rows=2, left_in=1.0, right_in=4.0 if legend else 0.25
        )
    own_styles = _own_styles(list(owns))
    for eq, own in owns.items():
        for j, (iid, intr) in enumerate(intruders.items()):
            t, o, p = _aligned(own, intr)
            label = intruder_label(iid) + (f", {ownship_label(eq)}" if eq else "")
            style = dict(color=_INTRUDER_COLOURS[j % 6], ls=own_styles[eq]["ls"], lw=1.3)
            horizontal = np.maximum(np.hypot(*(p - o)[:, :2].T), 1.0)  # log axis: floor 1 m
            rng_ax.plot(t, horizontal, label=label, **style)
            alt_ax.plot(t, o[:, 2] - p[:, 2], label=label, **style)
    volumes = [(nmac_volume_m, NMAC_STYLE, "NMAC")]
    if well_clear_volume_m is not None:
        volumes.append((well_clear_volume_m, WELL_CLEAR_STYLE, "well-clear"))
    for (h, v), vstyle, name in volumes:
        label = f"{name} volume: horizontal {h:g} m, vertical \u00b1{v:g} m"
        rng_ax.axhline(h, **vstyle, label=label)
        alt_ax.axhline(v, **vstyle, label=label)
        alt_ax.axhline(-v, **vstyle)
    rng_ax.set_ylabel("horizontal range (m)")
    rng_ax.set_yscale("log")
    rng_ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    rng_ax.yaxis.set_major_formatter(ScalarFormatter())
    rng_ax.yaxis.set_minor_locator(NullLocator())  # majors at 1, 2, 5 per decade suffice
    v_max = max(v for (_, v), _, _ in volumes)
    lo, hi = alt_ax.get_ylim()
    alt_ax.set_ylim(min(lo, -1.5 * v_max), max(hi, 1.5 * v_max))
    alt_ax.set_ylabel("relative altitude,\nintruder \u2212 ownship (m)")
    alt_ax.set_xlabel("time (s)")
    for ax in (rng_ax, alt_ax):
        ax.grid(True, alpha=0.3)
    if legend:
        # One legend for both panels: they draw the same lines (each volume's limit in its own).
        where = (
            dict(loc="upper right", bbox_to_anchor=(1.0, 1.0 - 0.5 / figsize[1]))
            if fixed_layout
            else dict(loc="outside right upper")
        )
        fig.legend(handles=rng_ax.get_lines(), fontsize="small", **where)
    if title:
        fig.suptitle(title)
    return fig


def _place(
    fig: Figure,
    axes: Sequence[Axes],
    ratios: tuple[float, float],
    rows: int,
    left_in: float = 0.8,
    right_in: float = 0.25,
    bottom_in: float = 0.6,
    top_in: float = 0.6,
    gap_in: float = 0.9,
) -> None:
    """Two axes side by side (rows=1, widths in `ratios`) or stacked (rows=2), by margins in
    inches: the fixed layout of encounter_figure and separation_figure."""
    width, height = fig.get_size_inches()
    x0, y0 = left_in / width, bottom_in / height
    w = (width - left_in - right_in - (gap_in if rows == 1 else 0.0)) / width
    h = (height - bottom_in - top_in - (0.25 if rows == 2 else 0.0)) / height
    if rows == 1:
        w1 = w * ratios[0] / sum(ratios)
        axes[0].set_position((x0, y0, w1, h))
        axes[1].set_position((x0 + w1 + gap_in / width, y0, w - w1, h))
    else:
        axes[0].set_position((x0, y0 + h / 2 + 0.25 / height, w, h / 2))
        axes[1].set_position((x0, y0, w, h / 2))


def ownship_ids(trajectory: pd.DataFrame) -> Sequence[str]:
    """The equipages drawn (one ownship track each)."""
    return list(_tracks(trajectory)[0])
