"""Loop throughput: the guided ownship against bare JSBSim, in JSBSim steps per wall second.

loop: the Aerosonde, its autopilot (JSBSim system XML) and the path manager flying a square
mission, stepped by `GuidedOwnship` at the guidance rate and recorded at 10 Hz, as
`fly_mission` does. bare: the same aircraft (same model, trim and engaged autopilot) at the
same rate, calling only the executive's `run()` for as many steps. Both fly side by side in
the same process, alternating every `--chunk-s` simulated seconds so that both see the same
machine load. Steps per second come from the median chunk and the ratio from the median of
the chunk pairs (robust to the moments another process takes the core); `ratio_cpu` is the
same ratio in process CPU time. `--repeats` such runs give the medians and the spread.

    python benchmarks/loop_throughput.py --json
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jsbsim

from aircraft.data import load_aircraft
from harness.flight.guidance import PathManager
from harness.flight.mission import GuidedOwnship, TrajectoryRecorder
from harness.flight.ownship import Ownship

RECORD_RATE_HZ = 10.0
START_NED = (0.0, 0.0, -200.0)
AIRSPEED_MPS = 22.0
SQUARE_NED = [
    (800.0, 0.0, -200.0),
    (800.0, 800.0, -200.0),
    (0.0, 800.0, -200.0),
    (0.0, 0.0, -200.0),
]


def _ownship() -> Ownship:
    return Ownship(START_NED, 0.0, AIRSPEED_MPS, seed=0)


class BareTiming(NamedTuple):
    """A bare JSBSim executive: seconds to build and trim it, and to run `steps` steps (wall,
    and this thread's CPU time)."""

    steps: int
    setup_s: float
    run_s: float
    setup_cpu_s: float = math.nan
    run_cpu_s: float = math.nan


def time_bare(
    steps: int, ownship_kwargs: dict[str, Any] | None = None, guided: bool = False
) -> BareTiming:
    """Build an `Ownship` (model, trim, engaged autopilot; default: this benchmark's) and
    call only its executive's `run()` `steps` times, nothing around it. Used by
    benchmarks/closed_loop.py for the bare side of its comparison. `guided`: the autopilot's
    guidance channel engaged too (docs/guidance.md), on a line straight ahead (100 km), so
    that the executive does the guidance's work as well (the flight is the same straight
    line as without it)."""
    start, start_cpu = time.perf_counter(), time.thread_time()
    ship = Ownship(**ownship_kwargs) if ownship_kwargs is not None else _ownship()
    if guided:
        s = ship.state
        n, e, d = s.position_ned
        ahead = (n + 1e5 * math.cos(s.heading_rad), e + 1e5 * math.sin(s.heading_rad), d)
        GuidedOwnship(ship, PathManager([ahead], s.position_ned, s.airspeed_mps))
    run: Callable[[], bool] = ship._fdm.run  # the executive itself, nothing around it
    built, built_cpu = time.perf_counter(), time.thread_time()
    for _ in range(steps):
        run()
    done, done_cpu = time.perf_counter(), time.thread_time()
    ship.close()
    return BareTiming(
        steps, built - start, done - built, built_cpu - start_cpu, done_cpu - built_cpu
    )


class PairTiming(NamedTuple):
    """One side-by-side run: JSBSim steps per chunk, and each chunk's wall and CPU seconds."""

    chunk_steps: int
    loop_wall_s: list[float]
    bare_wall_s: list[float]
    loop_cpu_s: float
    bare_cpu_s: float


def time_pair(sim_s: float, guidance_rate_hz: float, chunk_s: float) -> PairTiming:
    """Loop and bare flown side by side in alternating chunks of `chunk_s` simulated seconds
    (which one goes first alternates too), so that both see the same machine load."""
    guided_ship = _ownship()
    laps = int(sim_s * AIRSPEED_MPS / 3200.0) + 1  # the square is 3.2 km round
    pm = PathManager(SQUARE_NED * laps, START_NED, AIRSPEED_MPS)
    guided = GuidedOwnship(guided_ship, pm, guidance_rate_hz)
    recorder = TrajectoryRecorder()
    every = round(guidance_rate_hz / RECORD_RATE_HZ)
    bare_ship = _ownship()
    run: Callable[[], bool] = bare_ship._fdm.run  # the executive itself, nothing around it
    steps_per_period = round(1.0 / (guidance_rate_hz * bare_ship.dt_s))
    periods_per_chunk = max(1, round(chunk_s * guidance_rate_hz))
    chunk_steps = periods_per_chunk * steps_per_period
    n_chunks = max(1, round(sim_s / (periods_per_chunk / guidance_rate_hz)))
    t0_s = guided.state.time_s
    step = guided.step
    record = recorder.record
    clock = time.perf_counter
    cpu = time.process_time
    loop_wall: list[float] = []
    bare_wall: list[float] = []
    loop_cpu = bare_cpu = 0.0
    k = 0

    def fly_loop() -> None:
        nonlocal k, loop_cpu
        start, start_cpu = clock(), cpu()
        for _ in range(periods_per_chunk):
            step()
            k += 1
            if k % every == 0:
                record(guided.state, guided)
        loop_wall.append(clock() - start)
        loop_cpu += cpu() - start_cpu

    def fly_bare() -> None:
        nonlocal bare_cpu
        start, start_cpu = clock(), cpu()
        for _ in range(chunk_steps):
            run()
        bare_wall.append(clock() - start)
        bare_cpu += cpu() - start_cpu

    for i in range(n_chunks):
        first, second = (fly_loop, fly_bare) if i % 2 == 0 else (fly_bare, fly_loop)
        first()
        second()
    steps = round((guided.state.time_s - t0_s) / guided_ship.dt_s)
    if steps != n_chunks * chunk_steps:
        raise RuntimeError(f"the loop ran {steps} JSBSim steps, the bare one a different count")
    if pm.done or len(pm.passed) < 3:
        raise RuntimeError("the benchmark mission was not flown as intended")
    guided_ship.close()
    bare_ship.close()
    return PairTiming(chunk_steps, loop_wall, bare_wall, loop_cpu, bare_cpu)


def measure(
    repeats: int, sim_s: float, guidance_rate_hz: float, chunk_s: float
) -> dict[str, object]:
    """Per repeat: steps per second from the median chunk (robust to the moments another
    process takes the core), the ratio as the median of the chunk pairs' ratios, and the CPU
    time ratio of the whole run; then medians over the repeats, with min and max."""
    loop_rates, bare_rates, ratios, cpu_ratios = [], [], [], []
    for _ in range(repeats):
        t = time_pair(sim_s, guidance_rate_hz, chunk_s)
        loop_rates.append(t.chunk_steps / statistics.median(t.loop_wall_s))
        bare_rates.append(t.chunk_steps / statistics.median(t.bare_wall_s))
        pairs = zip(t.loop_wall_s, t.bare_wall_s, strict=True)
        ratios.append(statistics.median(bare / loop for loop, bare in pairs))
        cpu_ratios.append(t.bare_cpu_s / t.loop_cpu_s)
    return {
        "benchmark": "loop_throughput",
        "loop_steps_per_s": round(statistics.median(loop_rates), 1),
        "bare_steps_per_s": round(statistics.median(bare_rates), 1),
        "ratio": round(statistics.median(ratios), 4),
        "ratio_min": round(min(ratios), 4),
        "ratio_max": round(max(ratios), 4),
        "ratio_cpu": round(statistics.median(cpu_ratios), 4),  # process CPU time
        "ratio_cpu_min": round(min(cpu_ratios), 4),
        "ratio_cpu_max": round(max(cpu_ratios), 4),
        "loop_steps_per_s_min": round(min(loop_rates), 1),
        "loop_steps_per_s_max": round(max(loop_rates), 1),
        "bare_steps_per_s_min": round(min(bare_rates), 1),
        "bare_steps_per_s_max": round(max(bare_rates), 1),
        "n": repeats,
        "sim_s": sim_s,
        "chunk_s": chunk_s,
        "steps_per_repeat": round(sim_s / load_aircraft().flight.dt_s),
        "dt_s": load_aircraft().flight.dt_s,
        "guidance_rate_hz": guidance_rate_hz,
        "record_rate_hz": RECORD_RATE_HZ,
        "python": platform.python_version(),
        "jsbsim": jsbsim.__version__,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats (default 7)")
    parser.add_argument("--sim-s", type=float, default=150.0, help="simulated s per repeat")
    parser.add_argument("--guidance-rate-hz", type=float, default=20.0)
    parser.add_argument("--chunk-s", type=float, default=1.0, help="alternation chunk, sim s")
    args = parser.parse_args(argv)
    if min(args.repeats, args.sim_s, args.guidance_rate_hz, args.chunk_s) <= 0:
        parser.error("--repeats, --sim-s, --guidance-rate-hz and --chunk-s must be positive")
    result = measure(args.repeats, args.sim_s, args.guidance_rate_hz, args.chunk_s)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>26}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
