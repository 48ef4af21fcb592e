"""Where and when the ownship is along each edge (E5-E7, E9-E11), precomputed per graph."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.graph import ManeuverGraph

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class EdgeSamples:
    """The S sample points of every flight edge and their times as multiples of T_s = T / S.

    An edge ending on level l is flown over [(l-1) T, l T]; sample q = 1..S is at
    tau_q = (S (l-1) + q) T_s (E10, E11). Its position (E9) is n_i + (q/S)(n_{i+1} - n_i)
    for spacing "fraction", or n_i + q (r/S) u for "fixed" (v_o T_s = r/S, the literal step).
    Arrays are flattened edge-major: entry e * S + (q - 1).
    """

    def __init__(self, graph: ManeuverGraph, samples_per_edge: int, spacing: str) -> None:
        flight = graph.num_flight_edges
        s = samples_per_edge
        src = graph.edges[:flight, 0]
        dst = graph.edges[:flight, 1]
        start = graph.positions[src]
        delta = graph.positions[dst] - start
        length = np.linalg.norm(delta, axis=1)
        unit = delta / length[:, None]
        fractions = np.arange(1, s + 1, dtype=np.float64) / s
        # Per-edge displacement over the whole edge interval, as the sampler sees it.
        step = delta if spacing == "fraction" else unit * graph.r
        points = start[:, None, :] + fractions[None, :, None] * step[:, None, :]
        level = graph.levels[dst]
        time_index = ((level - 1) * s)[:, None] + np.arange(s)[None, :]
        self.samples_per_edge = s
        self.num_edges = flight
        self.source: IntArray = src
        self.target: IntArray = dst
        self.level: IntArray = level
        self.length_m: FloatArray = length
        self.unit: FloatArray = unit
        self.delta: FloatArray = delta
        self.start: FloatArray = start
        self.step: FloatArray = step
        self.points: FloatArray = points.reshape(-1, 3)
        self.points_xyz: FloatArray = np.ascontiguousarray(self.points.T)
        self.time_index: IntArray = time_index.reshape(-1)
        # tau_j / T for j = 0..m S - 1 (the distinct sample instants).
        self.time_fraction: FloatArray = np.arange(1, graph.m * s + 1, dtype=np.float64) / s
        # tau_q / T of every sample.
        self.sample_fraction: FloatArray = self.time_fraction[self.time_index]
        # Start time of each edge as a multiple of T, for the swept check.
        self.start_fraction: FloatArray = (level - 1).astype(np.float64)
