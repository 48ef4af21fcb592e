"""The equipped loop's avoidance updates, recorded from real flights and replayed: the time of
LocalLevelAvoidance.update alone, and a digest of every decision it gives.

    python benchmarks/planner_replay.py                  # a readable table
    python benchmarks/planner_replay.py --json           # one JSON line
    python benchmarks/planner_replay.py --save calls.pkl # record the calls to a file
    python benchmarks/planner_replay.py --load calls.pkl # replay recorded calls

The library's encounters (default: all of them) are flown once each, equipped with
"local-level" under LoopConfig's defaults, and every update call (time, ownship position,
velocity and course, observations, leg) is recorded. The calls are then replayed, encounter by
encounter, on a fresh planner, `--repeats` times; `us_per_update` is the median over repeats
of the mean wall time per update call (`cpu_us_per_update`: this thread's CPU time, steadier
on a loaded machine). `digest` hashes every decision's threat ids,
waypoints (their exact float bits) and collision flag, latency excluded: two versions of the
planner that give the same digest on the same recorded calls answered those calls bit for
bit alike. Record once with `--save`, then `--load` the same calls into each version.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
import statistics
import struct
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import encounters
from harness.flight.config import LoopConfig
from harness.flight.loop import run_encounter
from harness.flight.planners import LocalLevelAvoidance, planner_for
from harness.flight.surveillance import Observation
from planner import Decision

LIBRARY = Path(__file__).resolve().parent.parent / "encounters" / "library"
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Motion:
    """The ownship as update saw it (a snapshot of the loop's state)."""

    position_ned: Vec3
    velocity_ned: Vec3
    course_rad: float


# (time, (position, velocity, course), observations, w_s, w_f): plain values, to pickle
Call = tuple[float, tuple[Vec3, Vec3, float], tuple[Observation, ...], Vec3, Vec3]


def record(paths: list[Path], seed: int) -> dict[str, list[Call]]:
    """Every update call of each encounter's equipped flight."""
    calls: dict[str, list[Call]] = {}
    original = LocalLevelAvoidance.update

    def spy(
        self: LocalLevelAvoidance, time_s: float, ownship: Any, tracks: Any, w_s: Vec3, w_f: Vec3
    ) -> Decision:
        motion = (
            tuple(float(x) for x in ownship.position_ned),
            tuple(float(x) for x in ownship.velocity_ned),
            float(ownship.course_rad),
        )
        current.append((time_s, motion, tuple(tracks), tuple(w_s), tuple(w_f)))
        return original(self, time_s, ownship, tracks, w_s, w_f)

    LocalLevelAvoidance.update = spy  # type: ignore[method-assign]
    try:
        for path in paths:
            enc = encounters.load(path)
            current: list[Call] = []
            run_encounter(enc, "local-level", LoopConfig(), seed=seed)
            calls[enc.id] = current
    finally:
        LocalLevelAvoidance.update = original  # type: ignore[method-assign]
    return calls


def _digest_into(h: Any, decision: Decision) -> None:
    h.update(repr(decision.threat_ids).encode())
    h.update(b"1" if decision.collision_free else b"0")
    if decision.waypoints_ned is None:
        h.update(b"none")
        return
    for w in decision.waypoints_ned:
        h.update(struct.pack("<3d", *w))


def replay(calls: dict[str, list[Call]], repeats: int) -> dict[str, Any]:
    cfg = LoopConfig()
    n_calls = sum(len(c) for c in calls.values())
    digest = ""
    per_repeat: list[float] = []
    per_repeat_cpu: list[float] = []
    planning = 0
    for _ in range(repeats):
        h = hashlib.sha256()
        spent = spent_cpu = 0.0
        planning = 0
        for enc_id, enc_calls in calls.items():
            avoid = planner_for("local-level", cfg)
            h.update(enc_id.encode())
            update = avoid.update
            decisions = []
            motions = [Motion(*m) for _, m, _, _, _ in enc_calls]
            start, start_cpu = time.perf_counter(), time.thread_time()
            for (t, _, tracks, w_s, w_f), motion in zip(enc_calls, motions, strict=True):
                decisions.append(update(t, motion, tracks, w_s, w_f))
            spent += time.perf_counter() - start
            spent_cpu += time.thread_time() - start_cpu
            for d in decisions:
                _digest_into(h, d)
                planning += d.latency_s is not None
        per_repeat.append(spent / n_calls)
        per_repeat_cpu.append(spent_cpu / n_calls)
        digest = h.hexdigest()
    return {
        "encounters": len(calls),
        "updates": n_calls,
        "planning_cycles": planning,
        "us_per_update": round(statistics.median(per_repeat) * 1e6, 2),
        "us_per_update_min": round(min(per_repeat) * 1e6, 2),
        "cpu_us_per_update": round(statistics.median(per_repeat_cpu) * 1e6, 2),
        "cpu_us_per_update_min": round(min(per_repeat_cpu) * 1e6, 2),
        "digest": digest,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--repeats", type=int, default=20, help="replays (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="flight seed (default 0)")
    parser.add_argument("--encounter", action="append", help="a library encounter's file stem")
    parser.add_argument("--save", type=Path, help="write the recorded calls here")
    parser.add_argument("--load", type=Path, help="replay the calls recorded in this file")
    args = parser.parse_args(argv)
    if args.load is not None:
        with args.load.open("rb") as f:
            calls = pickle.load(f)
    else:
        stems = args.encounter or sorted(p.stem for p in LIBRARY.glob("*.toml"))
        calls = record([LIBRARY / f"{s}.toml" for s in stems], args.seed)
    if args.save is not None:
        with args.save.open("wb") as f:
            pickle.dump(calls, f)
    out = replay(calls, args.repeats)
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"{out['encounters']} encounters, {out['updates']} updates "
            f"({out['planning_cycles']} planned): {out['us_per_update']:.1f} us per update "
            f"(min {out['us_per_update_min']:.1f}); CPU {out['cpu_us_per_update']:.1f} us "
            f"(min {out['cpu_us_per_update_min']:.1f}); load {out['load_average_1min']}"
        )
        print(f"digest {out['digest']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
