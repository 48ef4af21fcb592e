"""Encounter and separation figures from a trajectory frame."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Circle, Rectangle

from reports.trajectory_plots import closest_approaches, encounter_figure, separation_figure


def frame(equipages: tuple[str, ...] = ()) -> pd.DataFrame:
    """Ownship north at 22 m/s; intruder "1" head-on, 30 m east, passing at t = 25 s."""
    t = np.arange(0.0, 50.0, 0.1)
    rows = []
    for k, eq in enumerate(equipages or ("",)):
        own = pd.DataFrame(
            {
                "t_s": t,
                "object": "ownship",
                "north_m": 22.0 * t,
                "east_m": -50.0 * k * np.sin(np.pi * t / 50.0),
                "down_m": -200.0,
            }
        )
        intr = pd.DataFrame(
            {
                "t_s": t,
                "object": "1",
                "north_m": 1100.0 - 22.0 * t,
                "east_m": 30.0,
                "down_m": -210.0,
            }
        )
        part = pd.concat([own, intr])
        if eq:
            part["equipage"] = eq
        rows.append(part)
    return pd.concat(rows, ignore_index=True)


def png_bytes(fig: object) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")  # type: ignore[attr-defined]
    return buf.getvalue()


def test_closest_approach_sampled() -> None:
    (c,) = closest_approaches(frame())
    assert c.t_s == pytest.approx(25.0)
    assert c.horizontal_m == pytest.approx(30.0)
    assert c.relative_altitude_m == pytest.approx(10.0)
    assert c.intruder_ned == pytest.approx((550.0, 30.0, -210.0))


def test_encounter_figure_draws_tracks_waypoints_and_volumes() -> None:
    wps = np.array([[400.0, 100.0, -200.0], [800.0, 100.0, -200.0]])
    fig = encounter_figure(frame(), avoidance_waypoints_ned=wps, title="t")
    top, side = fig.axes
    circles = [p for p in top.patches if isinstance(p, Circle)]
    rects = [p for p in side.patches if isinstance(p, Rectangle)]
    assert len(circles) == 1 and len(rects) == 1
    assert circles[0].center == pytest.approx((30.0, 550.0))
    assert circles[0].radius == pytest.approx(152.4)
    assert rects[0].get_height() == pytest.approx(2 * 30.48)
    labels = [ln.get_label() for ln in top.lines]
    assert "ownship" in labels and "intruder 1" in labels and "avoidance waypoints" in labels
    assert png_bytes(fig).startswith(b"\x89PNG")


def test_both_equipages_one_volume_each() -> None:
    f = frame(("none", "local-level"))
    assert len(closest_approaches(f)) == 2
    fig = encounter_figure(f, avoidance_waypoints_ned={"local-level": np.zeros((0, 3))})
    top = fig.axes[0]
    assert sum(isinstance(p, Circle) for p in top.patches) == 2
    labels = [ln.get_label() for ln in top.lines]
    assert "ownship (none)" in labels and "ownship (local-level)" in labels


def test_separation_figure_limits() -> None:
    fig = separation_figure(frame(("none", "local-level")))
    rng_ax, alt_ax = fig.axes
    hlines = [ln.get_ydata()[0] for ln in alt_ax.lines if ln.get_label().startswith(("+-", "_"))]
    assert 30.48 in hlines and -30.48 in hlines
    ranges = [ln for ln in rng_ax.lines if ln.get_label() == "intruder 1 (none)"]
    assert min(ranges[0].get_ydata()) == pytest.approx(30.0)
    assert png_bytes(fig).startswith(b"\x89PNG")


def test_missing_column_is_refused() -> None:
    with pytest.raises(ValueError, match="down_m"):
        encounter_figure(frame().drop(columns="down_m"))


@pytest.mark.parametrize("equipages", [(), ("none", "local-level")])
def test_empty_trajectory_draws_a_no_data_figure(equipages: tuple[str, ...]) -> None:
    empty = frame(equipages).iloc[:0]
    assert closest_approaches(empty) == []
    for fig in (encounter_figure(empty, title="t"), separation_figure(empty, title="t")):
        (ax,) = fig.axes
        assert [t.get_text() for t in ax.texts] == ["no data: no ownship state was recorded"]
        assert png_bytes(fig).startswith(b"\x89PNG")


def test_an_equipage_without_states_is_left_out() -> None:
    f = frame(("none", "local-level"))
    f = f[~((f["equipage"] == "none") & (f["object"] == "ownship"))]
    fig = encounter_figure(f)
    labels = [ln.get_label() for ln in fig.axes[0].lines]
    assert "ownship (local-level)" in labels and "ownship (none)" not in labels
    assert len(closest_approaches(f)) == 1


def test_top_view_keeps_its_limits_without_a_warning() -> None:
    fig = encounter_figure(frame(("none", "local-level")))
    top = fig.axes[0]
    limits = (top.get_xlim(), top.get_ylim())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "Ignoring fixed x limits ..." was a UserWarning
        png_bytes(fig)
    assert (top.get_xlim(), top.get_ylim()) == limits
    (x0, x1), (y0, y1) = limits
    assert x1 - x0 == pytest.approx(y1 - y0)  # equal aspect, square window
    assert x0 < -50.0 and x1 > 30.0 and y0 < 0.0 and y1 > 22.0 * 49.9  # the ownship inside
