"""DAIDALUS latency: wall time of one `daidalus` update, in milliseconds, on the paper's scenario.

    python benchmarks/daidalus_latency.py                 # a readable summary
    python benchmarks/daidalus_latency.py --json          # one JSON line
    python benchmarks/daidalus_latency.py --configuration DO_365B_no_SUM

The paper's scenario (encounters/library/paper-three-intruders.toml) is flown once by JSBSim
with `daidalus`, every surveillance update's inputs recorded; the recorded updates are then
fed to fresh planners `--repeats` times (the first replay warms the JVM's compiler up and is
not counted). Each update is timed whole (setting the states, reading the bands and the
preferred resolution, building the waypoints), updates that return no avoidance included.
The headline is the median over the warm replays; beside it the median of the updates that
avoid and of those that fly DAIDALUS's recovery bands (the scenario starts inside well clear
of intruder-3, 500 m abeam); `cold_median_ms` is the median of the flight itself, the JVM's
first minute in the process. The aim (issue 22): at most 2 ms.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root

import encounters  # noqa: E402
from encounters.validation import aircraft_of  # noqa: E402
from harness.flight.config import LoopConfig  # noqa: E402
from harness.flight.daidalus import (  # noqa: E402
    DaidalusPlanner,
    DaidalusSettings,
    build_daidalus,
    jar_version,
)
from harness.flight.loop import run_encounter  # noqa: E402
from harness.flight.surveillance import Observation  # noqa: E402
from planner import Decision  # noqa: E402
from planner.avoidance import OwnshipMotion, Vec3  # noqa: E402

PAPER = "paper-three-intruders"
AIM_MS = 2.0


@dataclass(frozen=True)
class _Own:
    position_ned: Vec3
    velocity_ned: Vec3
    course_rad: float


Update = tuple[float, _Own, tuple[Observation, ...], Vec3, Vec3]


class _Recording:
    """A daidalus planner that records its inputs and times each update."""

    def __init__(self, planner: DaidalusPlanner) -> None:
        self.planner = planner
        self.name = planner.name
        self.sensor_range_m = planner.sensor_range_m
        self.updates: list[Update] = []
        self.times_s: list[float] = []

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        own = _Own(
            _vec(ownship.position_ned), _vec(ownship.velocity_ned), float(ownship.course_rad)
        )
        self.updates.append((time_s, own, tuple(tracks), w_s, w_f))
        start = time.perf_counter()
        decision = self.planner.update(time_s, ownship, tracks, w_s, w_f)
        self.times_s.append(time.perf_counter() - start)
        return decision


def _vec(v: Any) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parent,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def measure(configuration: str, repeats: int) -> dict[str, Any]:
    path = encounters.library_files()
    enc = encounters.load(next(p for p in path if p.stem == PAPER))
    loop = LoopConfig().flying(aircraft_of(enc))
    settings = DaidalusSettings(configuration=configuration)
    recording = _Recording(build_daidalus(settings, loop))
    result = run_encounter(enc, recording, loop)
    warm: list[float] = []
    avoiding: list[float] = []  # the updates that returned avoidance waypoints
    recovering: list[float] = []  # those that flew DAIDALUS's recovery bands
    counts: dict[str, int] = {}
    for k in range(repeats + 1):
        planner = build_daidalus(settings, loop)
        for t, own, tracks, w_s, w_f in recording.updates:
            recoveries = planner.counts["recovery"]
            start = time.perf_counter()
            decision = planner.update(t, own, tracks, w_s, w_f)
            took = (time.perf_counter() - start) * 1e3
            if k == 0:  # the first replay warms the compiler up
                continue
            warm.append(took)
            if decision.waypoints_ned is not None:
                avoiding.append(took)
            if planner.counts["recovery"] > recoveries:
                recovering.append(took)
        counts = planner.counts
    ms = sorted(warm)
    return {
        "benchmark": "daidalus_latency",
        "scenario": PAPER,
        "configuration": configuration,
        "daidalus_version": jar_version(),
        "status": result.status,
        "nmac": result.nmac,
        "lowc": result.lowc,
        "updates": len(recording.updates),
        "repeats": repeats,
        "median_ms": statistics.median(ms),
        "p90_ms": ms[int(0.9 * (len(ms) - 1))],
        "max_ms": ms[-1],
        "avoiding_updates": len(avoiding) // repeats,
        "avoiding_median_ms": statistics.median(avoiding) if avoiding else None,
        "recovery_median_ms": statistics.median(recovering) if recovering else None,
        "cold_median_ms": statistics.median(recording.times_s) * 1e3,
        "aim_ms": AIM_MS,
        "counts": counts,
        "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        "commit": _git_commit(),
        "loadavg": Path("/proc/loadavg").read_text().split()[:3]
        if Path("/proc/loadavg").exists()
        else [],
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--configuration", default="sUAS")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out = measure(args.configuration, max(1, args.repeats))
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"daidalus {out['daidalus_version']} ({out['configuration']}) on {PAPER}: "
            f"median {out['median_ms']:.3f} ms per update (p90 {out['p90_ms']:.3f}, max "
            f"{out['max_ms']:.3f}) over {out['repeats']} warm replays of {out['updates']} "
            f"updates; the flight itself (cold JVM) {out['cold_median_ms']:.3f} ms; aim "
            f"{AIM_MS} ms"
        )
        print(
            f"the {out['avoiding_updates']} updates that avoid: median "
            f"{out['avoiding_median_ms']:.3f} ms; those on recovery bands: median "
            f"{out['recovery_median_ms']:.3f} ms"
        )
        print(
            f"flight: {out['status']}, NMAC {out['nmac']}, LoWC {out['lowc']}; counts "
            f"{out['counts']}"
        )
        print(
            f"{out['date_utc']} UTC, commit {out['commit']}, load {' '.join(out['loadavg'])}, "
            f"{out['cpus']} CPUs"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
