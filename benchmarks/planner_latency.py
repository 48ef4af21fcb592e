"""Planner latency: one planning cycle of the local-level planner, in milliseconds.

    python benchmarks/planner_latency.py          # a readable table
    python benchmarks/planner_latency.py --json   # one JSON line

The headline figures (p50_ms, p99_ms) are for the paper's example graph (r=500, m=3, k=3,
psi_d=pi/4, h_d=50) with the paper's 3 intruders, at cycles spread over the first 12 s of
its scenario with small seeded perturbations. reference_p50_ms is a plain per-edge Python
implementation of the same cycle (tests/planner/planner_reference.py, which the tests also
check the planner against), timed in the same run; the benchmark checks it gives the same
plan and exits 1 if it does not. by_m and by_intruders show the growth of the cycle
time with the number of levels (2..6) and of intruders (1..20); by_search compares the three
exact searches on the paper's graph.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root, for tests/
from tests.planner.planner_reference import reference_plan  # noqa: E402

SPEED_MPS = 22.0
W_S = (0.0, 0.0, -200.0)
W_F = (1500.0, 0.0, -200.0)
PAPER_INTRUDERS = (
    ((1000.0, 25.0, -225.0), math.pi, 41.0),
    ((500.0, 1000.0, -180.0), -math.pi / 2, 65.0),
    ((25.0, -500.0, -200.0), 0.0, 22.0),
)
Situation = tuple[OwnshipState, list[Track]]


def paper_situations(rng: np.random.Generator, n: int) -> list[Situation]:
    """The paper's scenario at random times in [0, 12] s, positions jittered by ~10 m."""
    out = []
    for t_s in rng.uniform(0.0, 12.0, n):
        own = OwnshipState((SPEED_MPS * t_s, 0.0, -200.0), float(rng.normal(0.0, 0.02)), SPEED_MPS)
        tracks = []
        for number, (start, heading, speed) in enumerate(PAPER_INTRUDERS, start=1):
            vel = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
            pos = np.array(start) + vel * t_s + rng.normal(0.0, 10.0, 3)
            tracks.append(Track(pos, vel, id=number))
        out.append((own, tracks))
    return out


def random_situations(rng: np.random.Generator, n: int, n_intruders: int) -> list[Situation]:
    """Intruders anywhere within 2 km, any heading, 15-65 m/s, +-50 m of our altitude."""
    out = []
    for _ in range(n):
        own = OwnshipState((0.0, 0.0, -200.0), 0.0, SPEED_MPS)
        tracks = []
        for i in range(n_intruders):
            pos = (*rng.uniform(-2000.0, 2000.0, 2), -200.0 + rng.uniform(-50.0, 50.0))
            heading, speed = rng.uniform(-math.pi, math.pi), rng.uniform(15.0, 65.0)
            vel = (speed * math.cos(heading), speed * math.sin(heading), 0.0)
            tracks.append(Track(pos, vel, id=i))
        out.append((own, tracks))
    return out


def time_cycles(
    run: Callable[[OwnshipState, list[Track]], object],
    situations: Sequence[Situation],
    warmup: int = 50,
    cpu: list[float] | None = None,
) -> np.ndarray:
    """Wall time of each call, in ms (after `warmup` untimed calls); the thread's CPU time
    of each call is appended to `cpu` when given (it leaves out time spent descheduled)."""
    for own, tracks in situations[:warmup]:
        run(own, tracks)
    gc.collect()
    times = np.empty(len(situations))
    clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns
    for i, (own, tracks) in enumerate(situations):
        cpu_start = cpu_clock()
        start = clock()
        run(own, tracks)
        times[i] = (clock() - start) * 1e-6
        if cpu is not None:
            cpu.append((cpu_clock() - cpu_start) * 1e-6)
    return times


def stats(times: np.ndarray, cpu: list[float] | None = None) -> dict[str, float]:
    out = {
        "p50_ms": round(float(np.percentile(times, 50)), 4),
        "p99_ms": round(float(np.percentile(times, 99)), 4),
        "mean_ms": round(float(times.mean()), 4),
        "max_ms": round(float(times.max()), 4),
    }
    if cpu:
        out["cpu_p50_ms"] = round(float(np.percentile(cpu, 50)), 4)
        out["cpu_p99_ms"] = round(float(np.percentile(cpu, 99)), 4)
    return out


def timed(
    run: Callable[[OwnshipState, list[Track]], object], situations: Sequence[Situation]
) -> dict[str, float]:
    """Wall and CPU statistics of `run` over `situations`."""
    cpu: list[float] = []
    return stats(time_cycles(run, situations, cpu=cpu), cpu)


def measure(cycles: int, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    cfg = PlannerConfig()
    planner = LocalLevelPlanner(cfg)
    graph = planner.graph
    situations = paper_situations(rng, cycles)

    def cycle(own: OwnshipState, tracks: list[Track]) -> object:
        return planner.plan(own, tracks, W_S, W_F)

    cpu: list[float] = []
    headline = stats(time_cycles(cycle, situations, cpu=cpu))
    cpu_stats = stats(np.array(cpu))

    ref_situations = situations[: max(50, cycles // 20)]

    def ref_cycle(own: OwnshipState, tracks: list[Track]) -> object:
        return reference_plan(graph, cfg, own, tracks, W_S, W_F)

    reference = stats(time_cycles(ref_cycle, ref_situations, warmup=5))
    mismatches = 0
    for own, tracks in ref_situations:
        path, cost = reference_plan(graph, cfg, own, tracks, W_S, W_F)
        plan = planner.plan(own, tracks, W_S, W_F)
        if list(plan.node_path) != path or not math.isclose(plan.cost, cost, rel_tol=1e-9):
            mismatches += 1

    by_search = {}
    for method in ("dijkstra", "scipy", "levels"):
        other = LocalLevelPlanner(cfg.replace(search=method))
        by_search[method] = timed(
            lambda o, t, p=other: p.plan(o, t, W_S, W_F), situations[: cycles // 2]
        )

    by_m = {}
    for m in range(2, 7):
        other = LocalLevelPlanner(cfg.replace(m=m))
        row: dict[str, object] = {"nodes": other.graph.num_nodes, "edges": other.graph.num_edges}
        row.update(timed(lambda o, t, p=other: p.plan(o, t, W_S, W_F), situations[: cycles // 3]))
        by_m[str(m)] = row

    by_intruders = {}
    for count in (1, 2, 3, 5, 10, 15, 20):
        cases = random_situations(rng, cycles // 3, count)
        by_intruders[str(count)] = timed(cycle, cases)

    return {
        "benchmark": "planner_latency",
        "graph": {
            "r": cfg.r,
            "m": cfg.m,
            "k": cfg.k,
            "psi_d": cfg.psi_d,
            "h_d": cfg.h_d,
            "nodes": graph.num_nodes,
            "edges": graph.num_edges,
        },
        "intruders": 3,
        "cycles": cycles,
        **headline,
        "cpu_p50_ms": cpu_stats["p50_ms"],
        "cpu_p99_ms": cpu_stats["p99_ms"],
        "reference_p50_ms": reference["p50_ms"],
        "reference_p99_ms": reference["p99_ms"],
        "speedup_p50": round(reference["p50_ms"] / headline["p50_ms"], 1),
        "reference_cycles": len(ref_situations),
        "reference_same_plan": mismatches == 0,
        "reference_mismatches": mismatches,
        "search": cfg.search,
        "collision_check": cfg.collision_check,
        "by_search": by_search,
        "by_m": by_m,
        "by_intruders": by_intruders,
        "paper_matlab_ms": {"mean": 20.6, "max": 132.6},
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def print_table(result: dict[str, object]) -> None:
    print(
        f"local-level planner, one cycle, paper graph ({result['graph']}), 3 intruders, "
        f"{result['cycles']} cycles"
    )
    print(
        f"  p50 {result['p50_ms']:.3f} ms   p99 {result['p99_ms']:.3f} ms   "
        f"max {result['max_ms']:.3f} ms   (target p50 < 0.5, p99 < 2)"
    )
    print(
        f"  CPU time: p50 {result['cpu_p50_ms']:.3f} ms   p99 {result['cpu_p99_ms']:.3f} ms"
        f"   (load average {result['load_average_1min']} on {result['cpus']} CPUs)"
    )
    print(
        f"  plain-Python reference p50 {result['reference_p50_ms']:.3f} ms "
        f"(x{result['speedup_p50']}), same plan: {result['reference_same_plan']}"
    )
    head = "p50 ms   p99 ms  cpu p50  cpu p99"

    def cells(row: dict[str, float]) -> str:
        return (
            f"{row['p50_ms']:8.3f} {row['p99_ms']:8.3f} {row['cpu_p50_ms']:8.3f} "
            f"{row['cpu_p99_ms']:8.3f}"
        )

    print(f"\n  search       {head}")
    for name, row in result["by_search"].items():  # type: ignore[attr-defined]
        print(f"  {name:<10} {cells(row)}")
    print(f"\n  m   nodes  edges   {head}")
    for m, row in result["by_m"].items():  # type: ignore[attr-defined]
        print(f"  {m:<3} {row['nodes']:5d} {row['edges']:6d} {cells(row)}")
    print(f"\n  intruders   {head}")
    for n, row in result["by_intruders"].items():  # type: ignore[attr-defined]
        print(f"  {n:<9} {cells(row)}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--cycles", type=int, default=3000, help="timed cycles (headline)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    result = measure(args.cycles, args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        print_table(result)
    if not result["reference_same_plan"]:
        print(
            f"planner_latency: the reference disagrees on {result['reference_mismatches']} of "
            f"{result['reference_cycles']} cycles",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
