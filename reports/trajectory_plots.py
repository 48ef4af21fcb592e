"""Figures of one encounter from its trajectory frame (the paper's Figs 9 and 10).

The frame is long format: ``t_s, object, north_m, east_m, down_m`` with object "ownship" or
an intruder id, and optionally ``equipage`` (several ownship tracks of the same encounter:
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
from matplotlib.patches import Circle, Rectangle
from numpy.typing import ArrayLike, NDArray

OWNSHIP = "ownship"
NMAC_VOLUME_M = (152.4, 30.48)  # (horizontal, vertical) half-sizes, metres
_OWN_STYLES = ("-", "--", ":", "-.")
_OWN_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown")
_INTRUDER_COLOURS = ("tab:red", "tab:orange", "tab:olive", "tab:pink", "tab:cyan", "tab:gray")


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
    if "equipage" in frame.columns:
        groups = {str(k): g for k, g in frame.groupby("equipage", sort=False)}
    else:
        groups = {"": frame}
    owns = {k: g[g["object"] == OWNSHIP] for k, g in groups.items()}
    owns = {k: g for k, g in owns.items() if len(g)}  # a run that failed before recording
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
                )  # fmt: skip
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


def _label(eq: str) -> str:
    return f"ownship ({eq})" if eq else "ownship"


def encounter_figure(
    trajectory: pd.DataFrame,
    avoidance_waypoints_ned: ArrayLike | Mapping[str, ArrayLike] | None = None,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    title: str | None = None,
    figsize: tuple[float, float] = (11.0, 5.0),
    legend: bool = True,
) -> Figure:
    """Top view (east, north) and side view (along the ownship track, altitude).

    Tracks of the ownship (one per equipage) and the intruders, the avoidance waypoints
    (an array, or {equipage: array}), and the collision volume drawn around each intruder
    at its closest approach (a circle on top, a rectangle on the side).
    """
    owns, intruders = _tracks(trajectory)
    if not owns:
        return _no_data(title, figsize)
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    top, side = fig.subplots(1, 2, width_ratios=(1.0, 1.4))
    origin, axis = _along_axis(owns)

    def along(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray((p[:, :2] - origin) @ axis)

    for i, (eq, own) in enumerate(owns.items()):
        p = _xyz(own)
        style = dict(color=_OWN_COLOURS[i % 4], ls=_OWN_STYLES[i % 4], lw=1.8, label=_label(eq))
        top.plot(p[:, 1], p[:, 0], **style)
        side.plot(along(p), -p[:, 2], **style)
        top.plot(p[0, 1], p[0, 0], "o", color=style["color"], ms=5)
    colours = {iid: _INTRUDER_COLOURS[j % 6] for j, iid in enumerate(intruders)}
    for iid, intr in intruders.items():
        p = _xyz(intr)
        top.plot(p[:, 1], p[:, 0], color=colours[iid], lw=1.2, label=f"intruder {iid}")
        top.plot(p[0, 1], p[0, 0], "^", color=colours[iid], ms=5)
        side.plot(along(p), -p[:, 2], color=colours[iid], lw=1.2, label=f"intruder {iid}")
    _waypoints(top, side, avoidance_waypoints_ned, along)
    h, v = nmac_volume_m
    for c in closest_approaches(trajectory):
        col = colours[c.intruder]
        pi = np.asarray([c.intruder_ned])
        po = np.asarray([c.ownship_ned])
        top.add_patch(Circle((pi[0, 1], pi[0, 0]), h, fill=False, ec=col, lw=1.0, ls="--"))
        top.plot([pi[0, 1], po[0, 1]], [pi[0, 0], po[0, 0]], ":", color=col, lw=0.8)
        a = float(along(pi)[0])
        side.add_patch(
            Rectangle((a - h, -pi[0, 2] - v), 2 * h, 2 * v, fill=False, ec=col, lw=1.0, ls="--")
        )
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
    top.set_title("top view")
    side.set_xlabel("along the ownship's track (m)")
    side.set_ylabel("altitude (m)")
    side.set_title("side view (volumes at closest approach)")
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
    if legend:
        side.legend(loc="best", fontsize="small")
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
            marker=".", ls="none", color="0.35", ms=2.5, alpha=0.35, zorder=1, label=label
        )
        top.plot(arr[:, 1], arr[:, 0], **style)
        side.plot(along(arr), -arr[:, 2], **style)  # type: ignore[operator]


def separation_figure(
    trajectory: pd.DataFrame,
    nmac_volume_m: tuple[float, float] = NMAC_VOLUME_M,
    title: str | None = None,
    figsize: tuple[float, float] = (9.0, 6.0),
    legend: bool = True,
) -> Figure:
    """Horizontal range and relative altitude (intruder minus ownship) over time, against the
    collision volume's limits (the paper's Fig. 10)."""
    owns, intruders = _tracks(trajectory)
    if not owns:
        return _no_data(title, figsize)
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    rng_ax, alt_ax = fig.subplots(2, 1, sharex=True)
    for i, (eq, own) in enumerate(owns.items()):
        for j, (iid, intr) in enumerate(intruders.items()):
            t, o, p = _aligned(own, intr)
            label = f"intruder {iid}" + (f" ({eq})" if eq else "")
            style = dict(color=_INTRUDER_COLOURS[j % 6], ls=_OWN_STYLES[i % 4], lw=1.3)
            horizontal = np.maximum(np.hypot(*(p - o)[:, :2].T), 1.0)  # log axis: floor 1 m
            rng_ax.plot(t, horizontal, label=label, **style)
            alt_ax.plot(t, o[:, 2] - p[:, 2], label=label, **style)
    h, v = nmac_volume_m
    rng_ax.axhline(h, color="k", ls="--", lw=1.0, label=f"d = {h:g} m")
    alt_ax.axhline(v, color="k", ls="--", lw=1.0, label=f"+-{v:g} m")
    alt_ax.axhline(-v, color="k", ls="--", lw=1.0)
    rng_ax.set_ylabel("horizontal range (m)")
    rng_ax.set_yscale("log")
    lo, hi = alt_ax.get_ylim()
    alt_ax.set_ylim(min(lo, -1.5 * v), max(hi, 1.5 * v))
    alt_ax.set_ylabel("relative altitude (m)")
    alt_ax.set_xlabel("time (s)")
    for ax in (rng_ax, alt_ax):
        ax.grid(True, alpha=0.3)
    if legend:
        rng_ax.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def ownship_ids(trajectory: pd.DataFrame) -> Sequence[str]:
    """The equipages drawn (one ownship track each)."""
    return list(_tracks(trajectory)[0])
