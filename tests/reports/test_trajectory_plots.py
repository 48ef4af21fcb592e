"""Encounter and separation figures from a trajectory frame."""

from __future__ import annotations

import io
import warnings

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Circle, Rectangle

from reports.rundir.schema import WAYPOINT_OBJECT
from reports.trajectory_plots import (
    closest_approaches,
    encounter_figure,
    separation_figure,
    stored_waypoints,
)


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
    assert len(circles) == 2 and len(rects) == 2  # the NMAC and the well-clear volume
    assert all(c.center == pytest.approx((30.0, 550.0)) for c in circles)
    assert [c.radius for c in circles] == pytest.approx([152.4, 609.6])
    assert [r.get_height() for r in rects] == pytest.approx([2 * 30.48, 2 * 76.2])
    labels = [ln.get_label() for ln in top.lines]
    assert "ownship" in labels and "intruder 1" in labels and "avoidance waypoints" in labels
    assert png_bytes(fig).startswith(b"\x89PNG")


def test_both_equipages_one_volume_each() -> None:
    f = frame(("none", "local-level"))
    assert len(closest_approaches(f)) == 2
    fig = encounter_figure(f, avoidance_waypoints_ned={"local-level": np.zeros((0, 3))})
    top = fig.axes[0]
    assert sum(isinstance(p, Circle) for p in top.patches) == 4  # 2 volumes, 2 approaches
    labels = [ln.get_label() for ln in top.lines]
    assert "ownship unequipped" in labels and "ownship equipped (local-level)" in labels


def test_separation_figure_limits() -> None:
    fig = separation_figure(frame(("none", "local-level")))
    rng_ax, alt_ax = fig.axes
    hlines = [
        ln.get_ydata()[0]
        for ln in alt_ax.lines
        if "volume" in ln.get_label() or ln.get_label().startswith("_")
    ]
    assert sorted(hlines) == [-76.2, -30.48, 30.48, 76.2]
    ranges = [ln for ln in rng_ax.lines if ln.get_label() == "intruder 1, ownship unequipped"]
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
    assert "ownship equipped (local-level)" in labels and "ownship unequipped" not in labels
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


def with_waypoints(f: pd.DataFrame) -> pd.DataFrame:
    """The frame with two avoidance waypoints of the equipped run, as a batch stores them."""
    wps = pd.DataFrame(
        {
            "t_s": [10.0, 10.0],
            "object": WAYPOINT_OBJECT,
            "north_m": [400.0, 800.0],
            "east_m": [100.0, 100.0],
            "down_m": [-200.0, -200.0],
            "equipage": "local-level",
        }
    )
    return pd.concat([f, wps], ignore_index=True)


def legend_texts(fig: object) -> list[str]:
    (legend,) = fig.legends  # type: ignore[attr-defined]
    return [t.get_text() for t in legend.get_texts()]


@pytest.mark.parametrize("fixed_layout", [False, True])
def test_stored_waypoints_are_drawn_and_every_line_is_in_the_legend(fixed_layout: bool) -> None:
    f = with_waypoints(frame(("none", "local-level")))
    assert list(stored_waypoints(f)) == ["local-level"]
    assert len(closest_approaches(f)) == 2  # the waypoints are not an intruder
    fig = encounter_figure(f, fixed_layout=fixed_layout)
    top = fig.axes[0]
    (drawn,) = [ln for ln in top.lines if ln.get_label() == "avoidance waypoints (local-level)"]
    assert drawn.get_xydata().tolist() == [[100.0, 400.0], [100.0, 800.0]]
    named = [ln.get_label() for ln in top.lines if not ln.get_label().startswith("_")]
    assert named == [
        "ownship unequipped",
        "ownship equipped (local-level)",
        "intruder 1",
        "avoidance waypoints (local-level)",
    ]
    texts = legend_texts(fig)
    assert texts[:4] == named
    assert "NMAC volume (152.4 m, \u00b130.48 m) at closest approach" in texts
    assert "well-clear volume (609.6 m, \u00b176.2 m) at closest approach" in texts
    sep = separation_figure(f, fixed_layout=fixed_layout)
    lines = {
        ln.get_label() for ax in sep.axes for ln in ax.lines if not ln.get_label().startswith("_")
    }
    assert set(legend_texts(sep)) == lines
    assert "well-clear volume: horizontal 609.6 m, vertical \u00b176.2 m" in lines
    for figure in (fig, sep):
        png_bytes(figure)
        (legend,) = figure.legends
        box = legend.get_window_extent()
        width, height = figure.canvas.get_width_height()
        assert 0 <= box.x0 and box.x1 <= width and 0 <= box.y0 and box.y1 <= height
        axes_boxes = [ax.get_window_extent() for ax in figure.axes]
        assert not any(box.overlaps(a) for a in axes_boxes), "the legend covers a view"


def test_an_equipped_run_without_waypoints_draws_none() -> None:
    fig = encounter_figure(frame(("none", "local-level")))
    assert not [ln for ln in fig.axes[0].lines if "waypoints" in ln.get_label()]


def test_the_side_view_marks_each_start_the_legend_names() -> None:
    # The legend lists an ownship start (o) and an intruder start (^): both views draw them.
    fig = encounter_figure(frame(), title="t")
    for view in fig.axes[:2]:
        markers = {ln.get_marker() for ln in view.lines if len(ln.get_xdata()) == 1}
        assert {"o", "^"} <= markers, (view, markers)
