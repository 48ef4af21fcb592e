"""Separation and path metrics on recorded states, against hand values and dense sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.flight.metrics import (
    closest_approach,
    intruder_metrics,
    latency_ms,
    path_metrics,
    volume_entered,
)


def head_on(offset_east_m: float, offset_down_m: float) -> tuple[np.ndarray, ...]:
    """Ownship north at 20 m/s, intruder south at 20 m/s, passing at t = 2.5 s; 1 Hz records."""
    t = np.arange(0.0, 6.0)
    own = np.column_stack([20.0 * t, np.zeros_like(t), np.full_like(t, -200.0)])
    intr = np.column_stack(
        [100.0 - 20.0 * t, np.full_like(t, offset_east_m), np.full_like(t, -200.0 + offset_down_m)]
    )
    return t, own, intr


def test_closest_approach_between_samples() -> None:
    t, own, intr = head_on(10.0, 5.0)
    # The records alone never come closer than hypot(20, 10) = 22.4 m.
    sampled = np.hypot(*(own - intr)[:, :2].T).min()
    assert sampled == pytest.approx(np.hypot(20.0, 10.0))
    ca = closest_approach(t, own, intr)
    assert ca.min_horizontal_m == pytest.approx(10.0)
    assert ca.t_min_s == pytest.approx(2.5)
    assert ca.vertical_at_min_m == pytest.approx(5.0)


def test_nmac_found_between_samples() -> None:
    t, own, intr = head_on(10.0, 0.0)
    assert volume_entered(t, own, intr, 15.0, 30.0)
    assert not volume_entered(t, own, intr, 9.0, 30.0)
    t, own, intr = head_on(10.0, 40.0)
    assert not volume_entered(t, own, intr, 15.0, 30.0)


def test_nmac_needs_both_at_once() -> None:
    # Horizontally inside 15 m during (0.625, 1.375) s, vertically inside 30 m during (3.5, 6.5) s.
    t = np.linspace(0.0, 10.0, 11)
    own = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)])
    intr = np.column_stack([-40.0 * (t - 1.0), np.zeros_like(t), 100.0 - 20.0 * t])
    assert not volume_entered(t, own, intr, 15.0, 30.0)
    assert volume_entered(t, own, intr, 15.0, 90.0)
    m = intruder_metrics("x", t, own, intr, (15.0, 30.0), (200.0, 100.0))
    assert m.min_horizontal_m == pytest.approx(0.0, abs=1e-9)
    assert m.vertical_at_min_m == pytest.approx(80.0)
    assert not m.nmac and m.lowc


def test_parallel_never_closer() -> None:
    t = np.linspace(0.0, 20.0, 201)
    own = np.column_stack([22.0 * t, np.zeros_like(t), np.full_like(t, -200.0)])
    intr = own + np.array([0.0, 1000.0, 0.0])
    m = intruder_metrics("p", t, own, intr, (152.4, 30.48), (609.6, 76.2))
    assert m.min_horizontal_m == pytest.approx(1000.0)
    assert not m.nmac and not m.lowc


tracks = st.lists(
    st.tuples(*[st.floats(-300.0, 300.0, allow_nan=False) for _ in range(6)]),
    min_size=2,
    max_size=6,
)


@settings(max_examples=60, deadline=None)
@given(tracks)
def test_segments_agree_with_dense_sampling(rows: list[tuple[float, ...]]) -> None:
    arr = np.asarray(rows)
    t = np.arange(len(arr), dtype=float)
    own, intr = arr[:, :3], arr[:, 3:]
    # Dense points on the same piecewise-linear tracks.
    td = np.linspace(0.0, t[-1], 400 * len(t))
    own_d = np.column_stack([np.interp(td, t, own[:, k]) for k in range(3)])
    intr_d = np.column_stack([np.interp(td, t, intr[:, k]) for k in range(3)])
    rel = own_d - intr_d
    dense_h = np.hypot(rel[:, 0], rel[:, 1])
    ca = closest_approach(t, own, intr)
    assert ca.min_horizontal_m <= dense_h.min() + 1e-9
    assert ca.min_horizontal_m >= dense_h.min() - 2.0  # dense step is < 1.5 m of relative motion
    inside = (dense_h < 100.0) & (np.abs(rel[:, 2]) < 50.0)
    entered = volume_entered(t, own, intr, 100.0, 50.0)
    if inside.any():
        assert entered
    if entered:
        near = (dense_h < 103.0) & (np.abs(rel[:, 2]) < 53.0)
        assert near.any()


def test_path_straight_mission() -> None:
    t = np.linspace(0.0, 60.0, 601)
    own = np.column_stack([25.0 * t, np.zeros_like(t), np.full_like(t, -200.0)])
    pm = path_metrics(t, own, (0, 0, -200), [(1000, 0, -200)], 25.0, t_reached_s=40.0)
    assert pm.reached
    assert pm.path_length_m == pytest.approx(1000.0)
    assert pm.nominal_path_length_m == pytest.approx(1000.0)
    assert pm.max_deviation_m == pytest.approx(0.0, abs=1e-9)
    assert pm.time_lost_s == pytest.approx(0.0, abs=1e-9)


def test_path_detour() -> None:
    # Out to (400, 300) and back to (800, 0) at 20 m/s (two 500 m legs); reached at t = 50 s.
    t = np.linspace(0.0, 80.0, 801)
    s = np.minimum(20.0 * t, 1200.0)
    north = np.where(s < 500.0, s / 500.0 * 400.0, 400.0 + (s - 500.0) / 500.0 * 400.0)
    east = np.where(s < 500.0, s / 500.0 * 300.0, np.maximum(300.0 - (s - 500.0) * 0.6, 0.0))
    own = np.column_stack([north, east, np.full_like(t, -200.0)])
    pm = path_metrics(t, own, (0, 0, -200), [(800, 0, -200)], 20.0, t_reached_s=50.0)
    assert pm.path_length_m == pytest.approx(1000.0)
    assert pm.nominal_path_length_m == pytest.approx(800.0)
    assert pm.max_deviation_m == pytest.approx(300.0)
    assert pm.time_lost_s == pytest.approx(50.0 - 800.0 / 20.0)
    # Reached between two records: the length is interpolated to that instant.
    pm1 = path_metrics(t, own, (0, 0, -200), [(800, 0, -200)], 20.0, t_reached_s=12.34)
    assert pm1.path_length_m == pytest.approx(20.0 * 12.34)
    # Not reached: length to the end, progress from the last position.
    pm2 = path_metrics(t[:301], own[:301], (0, 0, -200), [(800, 0, -200)], 20.0)
    assert not pm2.reached
    assert pm2.path_length_m == pytest.approx(20.0 * 30.0)
    assert pm2.time_lost_s == pytest.approx(30.0 - own[300, 0] / 20.0)


def test_latency() -> None:
    p50, p99, mx = latency_ms(np.array([0.001, 0.002, 0.003, 0.010]))
    # Percentiles interpolate linearly between the sorted values 1, 2, 3, 10 ms at rank
    # q (n - 1): p50 at rank 1.5, p99 at rank 2.97, 97 % of the way from 3 to 10 ms.
    assert p50 == pytest.approx(2.5, rel=1e-12)
    assert p99 == pytest.approx(3.0 + 0.97 * (10.0 - 3.0), rel=1e-12)  # 9.79
    assert mx == pytest.approx(10.0, rel=1e-12)
    assert all(np.isnan(latency_ms([])))
