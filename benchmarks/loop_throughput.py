"""Loop throughput: the guided ownship against bare JSBSim, in JSBSim steps per wall second.

loop: the Aerosonde, its autopilot (JSBSim system XML) and the path manager flying a square
mission, stepped by `GuidedOwnship` at the guidance rate and recorded at 10 Hz, as
`fly_mission` does. bare: the same aircraft (same model, trim and engaged autopilot) at the
same rate, calling only the executive's `run()` for as many steps. Both fly side by side in
the same process, alternating every `--chunk-s` simulated seconds so that both see the same
machine load; `--repeats` such runs give the medians and the spread (min, max).

    python benchmarks/loop_throughput.py --json
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from collections.abc import Callable

import jsbsim

from harness.guidance import PathManager
from harness.mission import GuidedOwnship, TrajectoryRecorder
from harness.ownship import Ownship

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


def time_pair(
    sim_s: float, guidance_rate_hz: float, chunk_s: float
) -> tuple[int, float, float, float, float]:
    """Loop and bare flown side by side in alternating chunks of `chunk_s` simulated seconds,
    so that both see the same machine load; (JSBSim steps each, loop wall s, bare wall s,
    loop CPU s, bare CPU s)."""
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
    n_chunks = max(1, round(sim_s / (periods_per_chunk / guidance_rate_hz)))
    t0_s = guided.state.time_s
    step = guided.step
    record = recorder.record
    clock = time.perf_counter
    cpu = time.process_time
    loop_s = bare_s = loop_cpu_s = bare_cpu_s = 0.0
    k = 0
    for _ in range(n_chunks):
        start, start_cpu = clock(), cpu()
        for _ in range(periods_per_chunk):
            state = step()
            k += 1
            if k % every == 0:
                record(state, pm)
        loop_s += clock() - start
        loop_cpu_s += cpu() - start_cpu
        start, start_cpu = clock(), cpu()
        for _ in range(periods_per_chunk * steps_per_period):
            run()
        bare_s += clock() - start
        bare_cpu_s += cpu() - start_cpu
    steps = round((guided.state.time_s - t0_s) / guided_ship.dt_s)
    if steps != n_chunks * periods_per_chunk * steps_per_period:
        raise RuntimeError(f"the loop ran {steps} JSBSim steps, the bare one a different count")
    if pm.done or len(pm.passed) < 3:
        raise RuntimeError("the benchmark mission was not flown as intended")
    guided_ship.close()
    bare_ship.close()
    return steps, loop_s, bare_s, loop_cpu_s, bare_cpu_s


def measure(
    repeats: int, sim_s: float, guidance_rate_hz: float, chunk_s: float
) -> dict[str, object]:
    loop_rates, bare_rates, ratios, cpu_ratios = [], [], [], []
    for _ in range(repeats):
        steps, loop_s, bare_s, loop_cpu_s, bare_cpu_s = time_pair(sim_s, guidance_rate_hz, chunk_s)
        loop_rates.append(steps / loop_s)
        bare_rates.append(steps / bare_s)
        ratios.append(bare_s / loop_s)
        cpu_ratios.append(bare_cpu_s / loop_cpu_s)
    loop_med = statistics.median(loop_rates)
    bare_med = statistics.median(bare_rates)
    return {
        "benchmark": "loop_throughput",
        "loop_steps_per_s": round(loop_med, 1),
        "bare_steps_per_s": round(bare_med, 1),
        "ratio": round(statistics.median(ratios), 4),
        "ratio_min": round(min(ratios), 4),
        "ratio_max": round(max(ratios), 4),
        "ratio_cpu": round(statistics.median(cpu_ratios), 4),  # process CPU time: less noisy
        "ratio_cpu_min": round(min(cpu_ratios), 4),
        "ratio_cpu_max": round(max(cpu_ratios), 4),
        "loop_steps_per_s_min": round(min(loop_rates), 1),
        "loop_steps_per_s_max": round(max(loop_rates), 1),
        "bare_steps_per_s_min": round(min(bare_rates), 1),
        "bare_steps_per_s_max": round(max(bare_rates), 1),
        "n": repeats,
        "sim_s": sim_s,
        "chunk_s": chunk_s,
        "steps_per_repeat": steps,
        "dt_s": 1.0 / 120.0,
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
