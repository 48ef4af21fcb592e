"""Fly `wellclear batch --seed 5`'s encounters alone and print what docs/flight-measures.md
quotes beside the batch: per equipage, runs complete, how many flew back along their mission
after the last planning cycle, the altitude change and the vertical miss.

    python docs/flight_measures.py                 # this tree, runs as the loop flies them
    python docs/flight_measures.py --extra-s 150   # each encounter 150 s longer (a tree
                                                   # whose runs end at the encounter's end)

Backtrack: the largest drop of the ownship's progress along its nominal mission (the arc
length of the polyline's nearest point) below the furthest it had reached, over the records
after its last planning cycle; "flew back" is a backtrack over 100 m. The altitude change is
the largest |altitude - start altitude| over the run.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from typing import Any

import numpy as np

from encounters.random_model import sample
from harness.batch.runner import encounter_seeds
from harness.flight.config import LoopConfig
from harness.flight.loop import run_encounter
from harness.flight.metrics import _distance_to_polyline

FLOWN = (("none", "both"), ("local-level", "both"), ("mvp", "both"), ("mvp", "horizontal"))


def _mvp_mode(cfg: LoopConfig, mode: str) -> LoopConfig:
    """`cfg` with mvp resolving in `mode` ("both", "horizontal", "vertical")."""
    return cfg.with_settings("mvp", dataclasses.replace(cfg.settings("mvp"), mode=mode))


def _backtrack(arc: np.ndarray) -> float:
    return float(np.max(np.maximum.accumulate(arc) - arc)) if arc.size else 0.0


def fly(index: int, extra_s: float) -> list[dict[str, Any]]:
    enc = sample(5, index)
    enc = dataclasses.replace(enc, duration_s=enc.duration_s + extra_s)
    _, seed = encounter_seeds(5, index)
    line = np.vstack(
        [
            np.asarray(enc.ownship.position_ned)[None, :2],
            np.asarray(enc.ownship.waypoints_ned)[:, :2],
        ]
    )
    out = []
    for equipage, mode in FLOWN:
        r = run_encounter(enc, equipage, _mvp_mode(LoopConfig(), mode), seed=seed)
        own = r.trajectory[r.trajectory.object == "ownship"]
        t = own.t_s.to_numpy()
        ned = own[["north_m", "east_m", "down_m"]].to_numpy()
        _, arc = _distance_to_polyline(np.ascontiguousarray(ned[:, :2]), line)
        last_plan = max((p.time_s for p in r.plans), default=math.inf)
        worst = min(r.intruders, key=lambda m: m.min_horizontal_m)
        out.append(
            {
                "name": equipage if equipage != "mvp" else f"mvp {mode}",
                "complete": math.isfinite(r.mission_complete_s),
                "back_m": _backtrack(arc[t >= last_plan]),
                "dalt_m": float(np.max(np.abs(ned[:, 2] - enc.ownship.position_ned[2]))),
                "vmiss_m": worst.vertical_at_min_m,
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--extra-s", type=float, default=0.0)
    args = ap.parse_args(argv)
    runs = [row for i in range(args.n) for row in fly(i, args.extra_s)]
    print(
        "| equipage | mission complete | flew back > 100 m after the last plan "
        "| altitude change, median (> 100 m) | vertical miss, median |"
    )
    print("|---|---|---|---|---|")
    for name in dict.fromkeys(r["name"] for r in runs):
        rows = [r for r in runs if r["name"] == name]
        dalt = [r["dalt_m"] for r in rows]
        print(
            f"| {name} | {sum(r['complete'] for r in rows)} of {len(rows)} "
            f"| {sum(r['back_m'] > 100.0 for r in rows)} "
            f"| {statistics.median(dalt):.1f} m ({sum(d > 100.0 for d in dalt)}) "
            f"| {statistics.median(r['vmiss_m'] for r in rows):.1f} m |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
