"""Least-cost path from the start to the destination over precomputed adjacency (E21 costs)."""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from planner.graph import ManeuverGraph

FloatArray = NDArray[np.float64]


class NoPath(RuntimeError):
    """No finite-cost path reaches the destination (e.g. non-finite costs)."""


class GraphSearch:
    """Dijkstra (or an equivalent exact search) on one maneuver graph; built once per graph.

    Edges are sorted by source, so edge e is entry e of the CSR rows: costs need no permuting.
    ``run(costs)`` returns (node path, edge path, total cost).
    """

    def __init__(self, graph: ManeuverGraph, method: str) -> None:
        self.method = method
        n = graph.num_nodes
        src = graph.edges[:, 0]
        dst = graph.edges[:, 1]
        self.num_nodes = n
        self.source_node = graph.start
        self.target_node = graph.destination
        self.indptr = np.searchsorted(src, np.arange(n + 1)).astype(np.int32)
        self.indices = dst.astype(np.int32)
        self._indptr = self.indptr.tolist()
        self._targets = dst.tolist()
        # Each node's (edge, target) pairs, for the Python Dijkstra.
        self._out_edges = [
            [(e, self._targets[e]) for e in range(self._indptr[node], self._indptr[node + 1])]
            for node in range(n)
        ]
        self._sources = src.tolist()
        self._source_array = src
        self.edge_of = np.full((n, n), -1, dtype=np.int64)
        self.edge_of[src, dst] = np.arange(graph.num_edges)
        # For "levels": edges grouped by target level, sorted by target within a group.
        levels = graph.levels
        self._groups: list[
            tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]
        ] = []
        for level in range(1, graph.m + 2):
            edge_ids = np.flatnonzero(levels[dst] == level)
            edge_ids = edge_ids[np.argsort(dst[edge_ids], kind="stable")]
            targets, starts = np.unique(dst[edge_ids], return_index=True)
            self._groups.append((edge_ids, src[edge_ids], targets, starts))
        self._incoming = [np.flatnonzero(dst == node) for node in range(n)]

    def run(self, costs: FloatArray) -> tuple[list[int], list[int], float]:
        if self.method == "scipy":
            return self._scipy(costs)
        if self.method == "levels":
            return self._levels(costs)
        return self._dijkstra(costs.tolist())

    def _dijkstra(self, costs: list[float]) -> tuple[list[int], list[int], float]:
        out_edges = self._out_edges
        goal = self.target_node
        dist = [math.inf] * self.num_nodes
        pred_edge = [-1] * self.num_nodes
        done = [False] * self.num_nodes
        dist[self.source_node] = 0.0
        heap = [(0.0, self.source_node)]
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            d, node = pop(heap)
            if done[node]:
                continue
            done[node] = True
            if node == goal:
                break
            for e, t in out_edges[node]:  # in edge order, as the CSR rows give them
                nd = d + costs[e]
                if nd < dist[t]:
                    dist[t] = nd
                    pred_edge[t] = e
                    push(heap, (nd, t))
        if not math.isfinite(dist[goal]):
            raise NoPath("no finite-cost path to the destination")
        edge_path: list[int] = []
        node = goal
        while node != self.source_node:
            e = pred_edge[node]
            edge_path.append(e)
            node = self._sources[e]
        edge_path.reverse()
        return self._nodes(edge_path), edge_path, dist[goal]

    def _scipy(self, costs: FloatArray) -> tuple[list[int], list[int], float]:
        import scipy.sparse  # type: ignore[import-untyped]  # only this search needs scipy
        import scipy.sparse.csgraph  # type: ignore[import-untyped]

        matrix = scipy.sparse.csr_matrix(
            (costs, self.indices, self.indptr), shape=(self.num_nodes, self.num_nodes)
        )
        dist, pred = scipy.sparse.csgraph.dijkstra(
            matrix, indices=self.source_node, return_predecessors=True
        )
        goal = self.target_node
        if not math.isfinite(float(dist[goal])):
            raise NoPath("no finite-cost path to the destination")
        nodes = [goal]
        while nodes[-1] != self.source_node:
            nodes.append(int(pred[nodes[-1]]))
        nodes.reverse()
        edge_path = [int(self.edge_of[a, b]) for a, b in zip(nodes[:-1], nodes[1:], strict=True)]
        return nodes, edge_path, float(dist[goal])

    def _levels(self, costs: FloatArray) -> tuple[list[int], list[int], float]:
        dist = np.full(self.num_nodes, np.inf)
        dist[self.source_node] = 0.0
        for edge_ids, sources, targets, starts in self._groups:
            candidate = dist[sources] + costs[edge_ids]
            dist[targets] = np.minimum.reduceat(candidate, starts)
        goal = self.target_node
        if not math.isfinite(float(dist[goal])):
            raise NoPath("no finite-cost path to the destination")
        edge_path: list[int] = []
        node = goal
        while node != self.source_node:
            incoming = self._incoming[node]
            e = int(incoming[np.argmin(dist[self._source_array[incoming]] + costs[incoming])])
            edge_path.append(e)
            node = self._sources[e]
        edge_path.reverse()
        return self._nodes(edge_path), edge_path, float(dist[goal])

    def _nodes(self, edge_path: list[int]) -> list[int]:
        return [self.source_node] + [self._targets[e] for e in edge_path]
