"""The external-process bridge's cost: the median wall time of one planner update, the
reference external planner (tests/data/external/reference.py, planner.mvp in a process of its
own, over JSON lines) against the same logic in process (harness.flight.planners' "mvp").

    python benchmarks/external_bridge.py          # a readable table
    python benchmarks/external_bridge.py --json   # one JSON line

The updates are the planner contract's scenario (harness.flight.contract.scenario: two to
five intruders, noisy late tracks at 1 Hz) for seeds 0.. --seeds - 1, each fed to a fresh
planner, both kinds interleaved per seed; the first --warm updates of each feed are not
timed (the child's imports and first calls). The external figure is the round trip: the
request written, the child's update, the answer read and checked.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the repo root, for tests/

from harness.flight.config import LoopConfig  # noqa: E402
from harness.flight.contract import W_F, W_S, scenario  # noqa: E402
from harness.flight.external import build_external, close_all  # noqa: E402
from harness.flight.planners import Planner, planner_for  # noqa: E402
from tests.harness.test_external_planner import reference_settings  # noqa: E402


def timed(planner: Planner, seed: int, warm: int) -> list[float]:
    out = []
    for k, u in enumerate(scenario(seed)):
        start = time.perf_counter()
        planner.update(u.time_s, u.ownship, u.tracks, W_S, W_F)
        took = time.perf_counter() - start
        if k >= warm:
            out.append(took)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--warm", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    cfg = LoopConfig()
    settings = reference_settings("mvp")
    inside: list[float] = []
    outside: list[float] = []
    for seed in range(args.seeds):
        inside += timed(planner_for("mvp", cfg), seed, args.warm)
        outside += timed(build_external("mvp-external", settings, cfg), seed, args.warm)
    close_all()
    result = {
        "updates": len(inside),
        "in_process_p50_us": round(statistics.median(inside) * 1e6, 1),
        "external_p50_us": round(statistics.median(outside) * 1e6, 1),
        "external_p99_us": round(sorted(outside)[int(0.99 * (len(outside) - 1))] * 1e6, 1),
        "loadavg": os.getloadavg()[0],
    }
    result["bridge_p50_us"] = round(result["external_p50_us"] - result["in_process_p50_us"], 1)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>20}  {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
