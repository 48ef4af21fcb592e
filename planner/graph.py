"""The maneuver graph (E1-E3): rings of nodes ahead of the ownship, in the local frame."""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from planner.config import _heading_step, _odd
from planner.validation import integer, positive_float

HORIZONTAL = 0
CLIMB = 1
DESCEND = -1

_A = TypeVar("_A", bound=NDArray[np.generic])


class ManeuverGraph:
    """Directed graph of the ownship's candidate future positions.

    Node 0 is the start (the origin); levels l = 1..m are rings at range l r; the last node
    is the virtual destination (its position is NaN: its cost depends on the waypoint).
    Level l holds the horizontal nodes j in -R_l..R_l, R_l = q (2^l - 1), q = (k - 1) / 2, at
    heading j psi_d / 2^(l-1) (E1, E2), then the climb nodes jbar = 1..l at z = -jbar h_d,
    then the descend nodes at z = +jbar h_d (E3). Edges are sorted by source node; the
    level-m -> destination edges come last.
    """

    def __init__(self, r: float, m: int, k: int, psi_d: float, h_d: float) -> None:
        self.r = positive_float("r", r)
        self.m = integer("m", m, 1)
        self.k = _odd("k", k)
        self.psi_d = _heading_step("psi_d", psi_d)
        self.h_d = positive_float("h_d", h_d)
        q = (self.k - 1) // 2
        positions: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]
        levels = [0]
        kinds = [HORIZONTAL]
        offsets = [0]
        index: dict[tuple[int, int, int], int] = {(0, HORIZONTAL, 0): 0}
        for level in range(1, self.m + 1):
            reach = q * (2**level - 1)
            for j in range(-reach, reach + 1):
                heading = j * self.psi_d / 2 ** (level - 1)
                positions.append(
                    (level * self.r * math.cos(heading), level * self.r * math.sin(heading), 0.0)
                )
                index[(level, HORIZONTAL, j)] = len(levels)
                levels.append(level)
                kinds.append(HORIZONTAL)
                offsets.append(j)
            for sign in (CLIMB, DESCEND):
                for jbar in range(1, level + 1):
                    positions.append((level * self.r, 0.0, -sign * jbar * self.h_d))
                    index[(level, sign, jbar)] = len(levels)
                    levels.append(level)
                    kinds.append(sign)
                    offsets.append(jbar)
        destination = len(levels)
        positions.append((math.nan, math.nan, math.nan))
        levels.append(self.m + 1)
        kinds.append(HORIZONTAL)
        offsets.append(0)

        edges: list[tuple[int, int]] = []
        for node in range(destination):
            level, kind, offset = levels[node], kinds[node], offsets[node]
            if level == self.m:
                edges.append((node, destination))
                continue
            nxt = level + 1
            targets: list[tuple[int, int, int]] = []
            if level == 0:
                targets += [(1, HORIZONTAL, j) for j in range(-q, q + 1)]
                targets += [(1, CLIMB, 1), (1, DESCEND, 1)]
            elif kind == HORIZONTAL:
                targets += [(nxt, HORIZONTAL, 2 * offset + d) for d in range(-q, q + 1)]
                if offset == 0:
                    targets += [(nxt, CLIMB, 1), (nxt, DESCEND, 1)]
            else:
                for jbar in (offset - 1, offset, offset + 1):
                    targets.append((nxt, HORIZONTAL, 0) if jbar == 0 else (nxt, kind, jbar))
            edges += [(node, index[target]) for target in targets]

        self.num_nodes = destination + 1
        self.start = 0
        self.destination = destination
        self.positions: NDArray[np.float64] = _frozen(np.array(positions, dtype=np.float64))
        self.levels: NDArray[np.int64] = _frozen(np.array(levels, dtype=np.int64))
        self.kinds: NDArray[np.int64] = _frozen(np.array(kinds, dtype=np.int64))
        self.offsets: NDArray[np.int64] = _frozen(np.array(offsets, dtype=np.int64))
        self.edges: NDArray[np.int64] = _frozen(np.array(edges, dtype=np.int64).reshape(-1, 2))
        self._index = index

    @property
    def num_edges(self) -> int:
        return int(self.edges.shape[0])

    @property
    def num_flight_edges(self) -> int:
        """Edges between real nodes (all but the level-m -> destination edges)."""
        return self.num_edges - int(np.count_nonzero(self.levels == self.m))

    def horizontal_node(self, level: int, j: int) -> int:
        """Index of horizontal node j of `level` (level 0, j 0 is the start)."""
        return self._index[(level, HORIZONTAL, j)]

    def vertical_node(self, level: int, jbar: int) -> int:
        """Index of the vertical node of `level` at jbar h_d above (jbar > 0) or below (< 0)."""
        if jbar == 0:
            return self.horizontal_node(level, 0)
        return self._index[(level, CLIMB if jbar > 0 else DESCEND, abs(jbar))]

    def level_sizes(self) -> list[int]:
        """|L_l| for l = 1..m."""
        return [int(np.count_nonzero(self.levels == level)) for level in range(1, self.m + 1)]


def _frozen(array: _A) -> _A:
    array.flags.writeable = False
    return array
