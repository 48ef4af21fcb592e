"""Where the closed loop's time goes beyond bare JSBSim, and the best ratio each design allows.

    python benchmarks/loop_budget.py            # a readable table
    python benchmarks/loop_budget.py --json     # one JSON line

The encounter (default: the paper's three intruders) is flown in thread CPU time (robust to
other processes on the cores), each stage on a fresh executive of the same aircraft, trim,
wind and JSBSim seed, the stages in rotating order per repeat; figures are medians:

  setup        building and trimming the executive (`Ownship(...)`)
  bare         the executive's `run()` called once per JSBSim step, nothing else
  guided       the same with the autopilot's guidance channel engaged on the loop's first
               segment: what flying the path inside JSBSim costs (docs/guidance.md)
  blocks       `Ownship.run(period)` per loop tick, guided: + the divergence checks (10 Hz)
  replay       + what the unequipped loop does in Python at its ticks, replayed: the
               poll for a segment's end, the segments it wrote (at the ticks it wrote them)
               and the recorded poses; JSBSim flies the loop's own flight under it (checked
               to the bit), with the least Python the loop can do
  loop none    the unequipped loop's flight (`_Run.fly`: setup included)
  loop EQ      the equipped loop's flight; `planner updates` is the CPU time of its calls to
               the planner's update() (prediction, detection, the planning cycles), timed
               around each call; `planning cycles (wall)` the planner's own latencies, summed

From these: `guidance channel` = guided - bare, `checks` = blocks - guided, `segments and
records` = replay - blocks, `loop bookkeeping` = loop none - setup - replay (path manager,
mission tracking, the loop's own bookkeeping), `equipped extra` = loop EQ - loop none -
planner updates (surveillance, the loop's handling of a decision, replanning).

`ceiling` is bare / (setup + replay) for unequipped: the ratio the loop would reach if its
path manager and bookkeeping cost nothing. For the equipped loop it is bare / (setup + replay
+ planner updates): the same, with only the planner's own work added. `ratio` is the
measured one, bare / the loop's flight (both in CPU time, as closed_loop.py's `x bare cpu`
but over the flight alone, without the metrics).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import jsbsim

import encounters
from encounters.validation import aircraft_of
from harness.flight.config import LoopConfig
from harness.flight.loop import _clock, _Run, run_seeds
from harness.flight.ownship import Ownship
from harness.flight.planners import EQUIPAGES, planner_for, sensor_range_of

PAPER_FILE = (
    Path(__file__).resolve().parent.parent / "encounters" / "library" / "paper-three-intruders.toml"
)
CPU = time.thread_time


Sent = tuple[float, str, tuple[float, ...]]  # (sim time, what, values)


@contextmanager
def _guidance_sent(into: list[Sent]) -> Iterator[None]:
    """Keep every airspeed command, guidance engagement and segment the loop writes, with the
    simulated time it wrote them at, for the replay."""
    originals = (Ownship.command, Ownship.engage_guidance, Ownship.set_segment)

    def command(
        self: Ownship, course_rad: Any = None, altitude_m: Any = None, airspeed_mps: Any = None
    ) -> None:
        into.append((self.state.time_s, "command", (course_rad, altitude_m, airspeed_mps)))
        originals[0](self, course_rad, altitude_m, airspeed_mps)

    def engage(self: Ownship, gains: tuple[float, ...]) -> None:
        into.append((self.state.time_s, "engage", tuple(gains)))
        originals[1](self, gains)

    def segment(self: Ownship, values: tuple[float, ...]) -> None:
        into.append((self.state.time_s, "segment", tuple(values)))
        originals[2](self, values)

    Ownship.command = command  # type: ignore[method-assign]
    Ownship.engage_guidance = engage  # type: ignore[method-assign]
    Ownship.set_segment = segment  # type: ignore[method-assign]
    try:
        yield
    finally:
        Ownship.command, Ownship.engage_guidance, Ownship.set_segment = (  # type: ignore[method-assign]
            originals
        )


def _apply(ship: Ownship, sent: Sent) -> None:
    _, what, values = sent
    if what == "command":
        ship.command(*values)
    elif what == "engage":
        ship.engage_guidance(values)
    else:
        ship.set_segment(values)


def measure(path: Path, repeats: int, seed: int, equipage: str) -> dict[str, Any]:
    enc = encounters.load(path)
    cfg = LoopConfig().flying(aircraft_of(enc))
    clock = _clock(enc, cfg)
    jsbsim_seed, _ = run_seeds(seed)
    own = enc.ownship
    kwargs = {
        "position_ned": tuple(own.position_ned),
        "heading_rad": own.heading_rad,
        "airspeed_mps": own.airspeed_mps,
        "seed": jsbsim_seed,
        "wind_ned": enc.environment.wind_ned,
        "turbulence": enc.environment.turbulence,
        "aircraft": cfg.aircraft,
        "dt_s": cfg.flight_dt_s,
    }
    period = clock.dt_g

    update_cpu = [0.0]

    def fly(name: str) -> tuple[float, _Run]:
        _, rng = run_seeds(seed)
        planner = planner_for(name, cfg)
        update = planner.update

        def timed_update(*args: Any) -> Any:
            start = CPU()
            try:
                return update(*args)
            finally:
                update_cpu[0] += CPU() - start

        planner.update = timed_update  # type: ignore[method-assign]
        update_cpu[0] = 0.0
        run = _Run(enc, planner, cfg, jsbsim_seed, rng, sensor_range_of(name, planner, cfg))
        start = CPU()
        run.fly(*clock, time.perf_counter())
        return CPU() - start, run

    sent: list[Sent] = []
    with _guidance_sent(sent):
        _, flown = fly("none")
    # A run flies until its mission is complete (within clock.n_ticks, the time limit): the
    # stages fly as many ticks as the unequipped loop did.
    n = round(flown.sim_time_s / period)
    steps = round(n * period / cfg.flight_dt_s)
    t0 = sent[0][0]
    if [x[1] for x in sent[:3]] != ["command", "engage", "segment"]:
        raise RuntimeError("the loop did not start its guidance as the replay expects")
    start = sent[:3]
    later = sent[3:]
    half_step = 0.5 * cfg.flight_dt_s

    def begin(ship: Ownship) -> None:
        for x in start:
            _apply(ship, x)

    def replay(ship: Ownship) -> list[tuple[float, ...]]:
        run, poll, pose = ship.run, ship.segment_passed_s, ship.pose
        track: list[tuple[float, ...]] = []
        j = 0
        for k in range(n):
            t = k * period + t0
            while j < len(later) and later[j][0] <= t + half_step:  # written at this tick
                _apply(ship, later[j])
                j += 1
            if k % clock.rec_every == 0:
                track.append(pose())
            run(period)
            poll()
        return track

    # The replay stands for the loop only if JSBSim flies the same flight under it.
    ship = Ownship(**kwargs)
    begin(ship)
    track = [rec[:3] for rec in replay(ship)]
    ship.close()
    loop_track = [tuple(rec[:3]) for rec in flown.own_rec][: len(track)]
    if track != loop_track:
        pairs = enumerate(zip(track, loop_track, strict=False))
        differ = next((i for i, (a, b) in pairs if a != b), min(len(track), len(loop_track)))
        raise RuntimeError(f"the replay left the loop's flight at record {differ}")

    def staged(stage: Callable[[Ownship], object], guided: bool = True) -> Callable[[], float]:
        def timed() -> float:
            ship = Ownship(**kwargs)
            if guided:
                begin(ship)
            start = CPU()
            stage(ship)
            spent = CPU() - start
            ship.close()
            return spent

        return timed

    def setup() -> float:
        start = CPU()
        ship = Ownship(**kwargs)
        spent = CPU() - start
        ship.close()
        return spent

    def bare(ship: Ownship) -> None:
        run = ship._fdm.run
        for _ in range(steps):
            run()

    def blocks(ship: Ownship) -> None:
        run = ship.run
        for _ in range(n):
            run(period)

    planner_ms: list[float] = []
    updates_ms: list[float] = []

    equipped_periods: list[int] = []

    def loop_equipped() -> float:
        # An equipped run flies longer when its avoidance delays the mission: its times are
        # scaled to the unequipped flight's periods, so that the parts compare like with like.
        spent, run = fly(equipage)
        periods = round(run.sim_time_s / period)
        equipped_periods.append(periods)
        scale = n / periods
        planner_ms.append(sum(run.latencies) * 1e3 * scale)
        updates_ms.append(update_cpu[0] * 1e3 * scale)
        return spent * scale

    stages: dict[str, Callable[[], float]] = {
        "setup": setup,
        "bare": staged(bare, guided=False),
        "guided": staged(bare),
        "blocks": staged(blocks),
        "replay": staged(replay),
        "loop_none": lambda: fly("none")[0],
        "loop_equipped": loop_equipped,
    }
    cpu: dict[str, list[float]] = {name: [] for name in stages}
    names = list(stages)
    for i in range(repeats):
        for name in names[i % len(names) :] + names[: i % len(names)]:
            cpu[name].append(stages[name]())
    ms = {name: 1e3 * statistics.median(v) for name, v in cpu.items()}
    cycles_wall = statistics.median(planner_ms)
    planner = statistics.median(updates_ms)
    parts = {
        "setup": ms["setup"],
        "guidance_channel": ms["guided"] - ms["bare"],
        "checks": ms["blocks"] - ms["guided"],
        "segments_and_records": ms["replay"] - ms["blocks"],
        "loop_bookkeeping": ms["loop_none"] - ms["setup"] - ms["replay"],
        "planner_updates": planner,
        "equipped_extra": ms["loop_equipped"] - ms["loop_none"] - planner,
    }
    bare_ms = ms["bare"]
    out: dict[str, Any] = {
        "benchmark": "loop_budget",
        "encounter": enc.id,
        "equipage": equipage,
        "repeats": repeats,
        "steps": steps,
        "periods": n,
        "periods_equipped": statistics.median(equipped_periods),
        "cpu_ms": {k: round(v, 3) for k, v in ms.items()},
        "parts_ms": {k: round(v, 3) for k, v in parts.items()},
        "parts_share_of_bare": {k: round(v / bare_ms, 4) for k, v in parts.items()},
        "per_period_us": {
            k: round(1e3 * parts[k] / n, 3)
            for k in ("checks", "segments_and_records", "loop_bookkeeping")
        },
        "ratio_none": round(bare_ms / ms["loop_none"], 4),
        "ratio_equipped": round(bare_ms / ms["loop_equipped"], 4),
        "ceiling_none": round(bare_ms / (ms["setup"] + ms["replay"]), 4),
        "ceiling_equipped": round(bare_ms / (ms["setup"] + ms["replay"] + planner), 4),
        "planning_cycles_wall_ms": round(cycles_wall, 3),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "jsbsim": jsbsim.__version__,
    }
    return out


def print_table(r: dict[str, Any]) -> None:
    c, p, s = r["cpu_ms"], r["parts_ms"], r["parts_share_of_bare"]
    print(
        f"loop budget, {r['encounter']}: {r['steps']} JSBSim steps, {r['periods']} loop "
        f"ticks, {r['repeats']} repeats (medians, thread CPU), load average "
        f"{r['load_average_1min']}"
    )
    print(
        f"  bare JSBSim {c['bare']:.2f} ms; loop none {c['loop_none']:.2f} ms; "
        f"loop {r['equipage']} {c['loop_equipped']:.2f} ms"
    )
    print(f"  {'beyond bare':<26}{'ms':>9}{'x bare':>9}{'us/tick':>11}")
    for key, value in p.items():
        per = r["per_period_us"].get(key)
        per_text = f"{per:>11.3f}" if per is not None else ""
        print(f"  {key.replace('_', ' '):<26}{value:>9.2f}{s[key]:>9.4f}{per_text}")
    print(f"  the planner's own latencies, summed (wall): {r['planning_cycles_wall_ms']:.2f} ms")
    print(
        f"  ratio none {r['ratio_none']:.4f} (ceiling {r['ceiling_none']:.4f}); "
        f"ratio {r['equipage']} {r['ratio_equipped']:.4f} (ceiling {r['ceiling_equipped']:.4f})"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--repeats", type=int, default=9, help="repeats (default 9)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--encounter", type=Path, default=PAPER_FILE, help="encounter TOML")
    parser.add_argument(
        "--equipage",
        default="local-level",
        help=f"the equipped side (default local-level; known: "
        f"{','.join(e for e in EQUIPAGES if e != 'none')})",
    )
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be positive")
    if args.equipage not in EQUIPAGES or args.equipage == "none":
        parser.error("--equipage must name an avoiding equipage")
    result = measure(args.encounter, args.repeats, args.seed, args.equipage)
    if args.json:
        print(json.dumps(result))
    else:
        print_table(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
