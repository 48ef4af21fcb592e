"""Batch throughput and memory: encounters/s on 1 and 2 workers, wall time, RSS growth.

    python benchmarks/batch_scaling.py [--n 16] [--memory-n 2000] [--json]

* Throughput: the same N encounters of the default model (seed 1, both equipages) through a
  local process pool of 1 and of 2 workers, one encounter a chunk; the pools are started and
  warmed (one encounter each) before the clock starts. Scaling = rate(2) / rate(1). The load
  average is printed with it (the cores may be shared), and the workers' CPU seconds per
  encounter, which show the parallel overhead apart from the competition for cores, and a
  control: the same ratio for a pure-Python loop (no project code), i.e. what the cores of
  this machine deliver (a VM's vCPUs may not be whole cores).
* Wall time per encounter (both equipages) and per run, from the rows' wall_time_s.
* Memory: this process flies --memory-n encounters in sequence exactly as a worker does
  (harness.batch.fly_chunk, one at a time), equipage --memory-equipage, each encounter flown
  for its full duration unless --memory-duration-s cuts it (a JSBSim executive is built per
  run whatever the duration, which is what could leak); RSS (psutil) after a 20-encounter
  warm-up and at the end. The JSON says which: memory_duration_s ("full" or the cut, s) and
  memory_sim_s_mean, the simulated seconds per encounter actually flown.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import time
from typing import Any

import numpy as np
import psutil


def _spec(n: int, equipages: tuple[str, ...] = ("none", "local-level")) -> Any:
    import encounters
    from harness.batch.runner import BatchSpec

    return BatchSpec(seed=1, n=n, equipages=equipages, model=encounters.model_from_name("default"))


def timed_chunk(spec: Any, indices: list[int]) -> tuple[Any, float]:
    """fly_chunk and the worker's CPU seconds for it."""
    from harness.batch.runner import fly_chunk

    cpu0 = time.process_time()
    result = fly_chunk(spec, indices)
    return result, time.process_time() - cpu0


def burn(n: int) -> float:
    """Pure-Python arithmetic (no project code): the control for what the cores deliver."""
    x = 0
    for i in range(n):
        x += i * i
    return float(x % 7)


def control_scaling(loops: int = 40_000_000) -> float:
    """Throughput of `burn` on 2 processes over 1: what this machine's cores allow."""
    ctx = multiprocessing.get_context("forkserver")
    walls = []
    for workers in (1, 2):
        with ctx.Pool(workers) as pool:
            pool.map(burn, [1000] * workers)  # started
            start = time.perf_counter()
            pool.map(burn, [loops] * workers)
            walls.append(time.perf_counter() - start)
    return 2.0 * walls[0] / walls[1]


def throughput(n: int, workers: int) -> dict[str, float]:
    from harness.batch.executors import LocalPool
    from harness.batch.runner import chunked

    spec = _spec(n)
    with LocalPool(workers) as pool:
        # Warm-up: start every worker and fly one encounter in each (not timed).
        warm = _spec(workers, ("none",))
        list(pool.map_chunks(timed_chunk, warm, chunked(list(warm.indices), 1)))
        start = time.perf_counter()
        results = list(pool.map_chunks(timed_chunk, spec, chunked(list(spec.indices), 1)))
        wall = time.perf_counter() - start
    rows = [r.rows for r, _ in results]
    run_wall = np.concatenate([r["wall_time_s"].to_numpy(dtype=float) for r in rows])
    return {
        "wall_s": wall,
        "encounters_per_s": n / wall,
        "worker_cpu_s_per_encounter": sum(cpu for _, cpu in results) / n,
        "run_wall_s_p50": float(np.nanmedian(run_wall)),
        "encounter_wall_s_mean": float(np.nansum(run_wall) / n),
    }


def memory(n: int, equipage: str, duration_s: float | None) -> dict[str, Any]:
    from harness.batch.runner import BatchSpec, fly_chunk

    base = _spec(n, (equipage,))

    class Shortened:
        """The default model with every encounter cut to duration_s."""

        def __init__(self, model: Any) -> None:
            self.model = model

        def sample(self, rng: np.random.Generator, encounter_id: str | None = None) -> Any:
            enc = self.model.sample(rng, encounter_id=encounter_id)
            return dataclasses.replace(enc, duration_s=min(enc.duration_s, duration_s))

        def to_dict(self) -> dict[str, Any]:
            return {"shortened_s": duration_s, "model": self.model.to_dict()}

    model = base.model if duration_s is None else Shortened(base.model)
    spec = BatchSpec(seed=base.seed, n=n, equipages=(equipage,), model=model)
    proc = psutil.Process()
    warm = min(20, n)
    samples: list[float] = []
    statuses: dict[str, int] = {}
    sim_s = 0.0
    start = time.perf_counter()
    for i in spec.indices:
        res = fly_chunk(spec, [i])
        sim_s += float(res.rows["sim_time_s"].sum())
        for s in res.rows["status"]:
            statuses[str(s)] = statuses.get(str(s), 0) + 1
        if i + 1 == warm or (i + 1) % 100 == 0 or i + 1 == n:
            samples.append(proc.memory_info().rss / 2**20)
    wall = time.perf_counter() - start
    return {
        "memory_encounters": n,
        "memory_equipage": equipage,
        "memory_duration_s": "full" if duration_s is None else duration_s,
        "memory_sim_s_mean": sim_s / n,
        "memory_wall_s": wall,
        "rss_after_warmup_mb": samples[0],
        "rss_end_mb": samples[-1],
        "rss_max_mb": max(samples),
        "rss_growth_mb": samples[-1] - samples[0],
        # after the warm-up, then every 100 encounters and at the end: a leak grows linearly
        "rss_samples_mb": [round(x, 2) for x in samples],
        "memory_statuses": statuses,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16, help="encounters for the throughput runs")
    parser.add_argument("--memory-n", type=int, default=2000, help="encounters in sequence")
    parser.add_argument("--memory-equipage", default="local-level")
    parser.add_argument(
        "--memory-duration-s",
        type=float,
        default=None,
        help="cut each memory-run encounter to this many s (default: full)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    one = throughput(args.n, 1)
    two = throughput(args.n, 2)
    out: dict[str, Any] = {
        "benchmark": "batch_scaling",
        "cpu_count": psutil.cpu_count(),
        "load_avg_1min_before": load_before,
        "load_avg_1min_after": os.getloadavg()[0],
        "n": args.n,
        "encounters_per_s_1": one["encounters_per_s"],
        "encounters_per_s_2": two["encounters_per_s"],
        "scaling_2_workers": two["encounters_per_s"] / one["encounters_per_s"],
        "control_scaling_2_processes": control_scaling(),
        "wall_s_per_encounter_1": one["wall_s"] / args.n,
        "worker_cpu_s_per_encounter_1": one["worker_cpu_s_per_encounter"],
        "worker_cpu_s_per_encounter_2": two["worker_cpu_s_per_encounter"],
        "encounter_wall_s_mean": one["encounter_wall_s_mean"],
        "run_wall_s_p50": one["run_wall_s_p50"],
    }
    if args.memory_n > 0:
        out.update(memory(args.memory_n, args.memory_equipage, args.memory_duration_s))
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:28s} {value}")


if __name__ == "__main__":
    main()
