"""Closed-loop throughput: a whole encounter flown by harness.loop.run_encounter, in JSBSim
steps per wall second, against a bare JSBSim executive of the same aircraft.

    python benchmarks/closed_loop.py          # a readable table
    python benchmarks/closed_loop.py --json   # one JSON line

Per repeat, in rotating order (so all see the same machine load): the encounter (default:
the paper's three intruders) with each equipage (default "none" and "local-level"; --equipage
names others), and a bare
executive (benchmarks/loop_throughput.time_bare: the same model, trim point, wind, rate and
JSBSim seed as the loop's, calling only `run()`) for as many JSBSim steps as the
encounter's simulated duration.
Closed-loop steps/s = steps / the result's wall_time_s (which includes building and trimming
the executive, as the bare figure with `_with_setup` does; `bare_steps_per_s` is the run
alone). Ratios are closed / bare, per repeat; all figures are medians over the repeats.
`encounter_wall_s` is the wall time of the whole run_encounter call (metrics included).
`ratio_cpu` is the same comparison in this thread's CPU time (robust when other processes
take the cores): the bare run's CPU seconds over the whole run_encounter call's (setup and
metrics included, so it is the stricter figure). `*_ratio_guided` and `*_ratio_cpu_guided`
compare with a bare executive whose autopilot's guidance channel is engaged too (on a
straight line: `time_bare(guided=True)`, docs/guidance.md): JSBSim doing the guidance's work
as well, so that they measure what the Python around JSBSim costs.

`table2` holds the equipped run's planner figures as the paper's Table 2 gives them (number
of cycles, total, mean and max cycle time, ms; medians over the repeats), next to the paper's
Matlab figures (total 370.3 ms, max 132.6 ms, mean 20.6 ms; ~18 cycles implied).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import jsbsim
from loop_throughput import time_bare  # benchmarks/, the script's folder

import encounters
from encounters.validation import aircraft_of
from harness.flight.config import LoopConfig
from harness.flight.loop import run_encounter, run_seeds
from harness.flight.planners import EQUIPAGES

PAPER_FILE = (
    Path(__file__).resolve().parent.parent / "encounters" / "library" / "paper-three-intruders.toml"
)
PAPER_TABLE2_MS = {"total": 370.3, "max": 132.6, "mean": 20.6}
PAPER_PATH_LENGTH_M = 1955.0
DEFAULT_BENCHED = ("none", "local-level")  # the unequipped and equipped figures


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


def measure(
    path: Path, repeats: int, seed: int, equipages: tuple[str, ...] = DEFAULT_BENCHED
) -> dict[str, Any]:
    enc = encounters.load(path)
    cfg = LoopConfig().flying(aircraft_of(enc))
    own = enc.ownship
    bare_kwargs = {
        "position_ned": tuple(own.position_ned),
        "heading_rad": own.heading_rad,
        "airspeed_mps": own.airspeed_mps,
        "seed": run_seeds(seed)[0],
        "wind_ned": enc.environment.wind_ned,
        "turbulence": enc.environment.turbulence,
        "aircraft": aircraft_of(enc),
        "dt_s": cfg.flight_dt_s,
    }
    rates: dict[str, list[float]] = {
        name: [] for name in (*equipages, "bare", "bare_setup", "bare_guided")
    }
    enc_wall: dict[str, list[float]] = {name: [] for name in equipages}
    ratios: dict[str, list[float]] = {name: [] for name in equipages}
    ratios_setup: dict[str, list[float]] = {name: [] for name in equipages}
    ratios_cpu: dict[str, list[float]] = {name: [] for name in equipages}
    ratios_guided: dict[str, list[float]] = {name: [] for name in equipages}
    ratios_cpu_guided: dict[str, list[float]] = {name: [] for name in equipages}
    enc_cpu: dict[str, list[float]] = {name: [] for name in equipages}
    table: dict[str, list[float]] = {
        "cycles": [],
        "total": [],
        "mean": [],
        "max": [],
        "p50": [],
        "p99": [],
    }
    statuses: dict[str, set[str]] = {name: set() for name in equipages}
    path_length: list[float] = []
    # Warm-up (not timed): loads the model files and imports, and gives the step count.
    warm = run_encounter(enc, "none", cfg, seed=seed)
    sim_s = warm.sim_time_s
    steps = round(sim_s / cfg.flight_dt_s)
    time_bare(steps // 10, bare_kwargs)
    for i in range(repeats):
        order: tuple[str, ...] = (*equipages, "bare", "bare_guided")
        order = order[i % len(order) :] + order[: i % len(order)]
        flown: dict[str, Any] = {}
        for name in order:
            if name == "bare":
                bare = time_bare(steps, bare_kwargs)
                continue
            if name == "bare_guided":
                guided = time_bare(steps, bare_kwargs, guided=True)
                continue
            start, start_cpu = time.perf_counter(), time.thread_time()
            flown[name] = run_encounter(enc, name, cfg, seed=seed)
            enc_wall[name].append(time.perf_counter() - start)
            enc_cpu[name].append(time.thread_time() - start_cpu)
        bare_rate = steps / bare.run_s
        bare_setup_rate = steps / (bare.setup_s + bare.run_s)
        rates["bare"].append(bare_rate)
        rates["bare_setup"].append(bare_setup_rate)
        rates["bare_guided"].append(steps / guided.run_s)
        for name, res in flown.items():
            statuses[name].add(res.status)
            if round(res.sim_time_s / cfg.flight_dt_s) != steps:
                raise RuntimeError(f"{name} flew {res.sim_time_s} s, the bare run {sim_s} s")
            rate = steps / res.wall_time_s
            rates[name].append(rate)
            ratios[name].append(rate / bare_rate)
            ratios_setup[name].append(rate / bare_setup_rate)
            ratios_cpu[name].append(bare.run_cpu_s / enc_cpu[name][-1])
            ratios_guided[name].append(rate * guided.run_s / steps)
            ratios_cpu_guided[name].append(guided.run_cpu_s / enc_cpu[name][-1])
        if "local-level" not in flown:
            continue
        eq = flown["local-level"]
        table["cycles"].append(eq.planner_cycles)
        table["total"].append(eq.latency_total_ms)
        table["mean"].append(eq.latency_mean_ms)
        table["max"].append(eq.latency_max_ms)
        table["p50"].append(eq.latency_p50_ms)
        table["p99"].append(eq.latency_p99_ms)
        path_length.append(eq.path_length_m)
    out: dict[str, Any] = {
        "benchmark": "closed_loop",
        "encounter": enc.id,
        "repeats": repeats,
        "seed": seed,
        "sim_s": sim_s,
        "steps": steps,
        "dt_s": cfg.flight_dt_s,
        "guidance_rate_hz": cfg.guidance_rate_hz,
        "surveillance_rate_hz": cfg.surveillance.rate_hz,
        "equipages": list(equipages),
        "status": {name: sorted(s) for name, s in statuses.items()},
    }
    for name in equipages:
        key = name.replace("-", "_")
        out[f"{key}_steps_per_s"] = round(_median(rates[name]), 1)
        out[f"{key}_ratio"] = round(_median(ratios[name]), 4)
        out[f"{key}_ratio_with_setup"] = round(_median(ratios_setup[name]), 4)
        out[f"{key}_ratio_cpu"] = round(_median(ratios_cpu[name]), 4)
        out[f"{key}_ratio_guided"] = round(_median(ratios_guided[name]), 4)
        out[f"{key}_ratio_cpu_guided"] = round(_median(ratios_cpu_guided[name]), 4)
        out[f"{key}_encounter_wall_s"] = round(_median(enc_wall[name]), 4)
        out[f"{key}_encounter_wall_s_min"] = round(min(enc_wall[name]), 4)
        out[f"{key}_encounter_wall_s_max"] = round(max(enc_wall[name]), 4)
    out["bare_steps_per_s"] = round(_median(rates["bare"]), 1)
    out["bare_steps_per_s_with_setup"] = round(_median(rates["bare_setup"]), 1)
    out["bare_guided_steps_per_s"] = round(_median(rates["bare_guided"]), 1)
    if not table["cycles"]:
        return _environment(out)
    out["table2"] = {
        "planner_cycles": int(_median(table["cycles"])),
        "planner_cycles_min": int(min(table["cycles"])),
        "planner_cycles_max": int(max(table["cycles"])),
        "total_ms": round(_median(table["total"]), 3),
        "mean_ms": round(_median(table["mean"]), 4),
        "max_ms": round(_median(table["max"]), 4),
        "p50_ms": round(_median(table["p50"]), 4),
        "p99_ms": round(_median(table["p99"]), 4),
        "paper_matlab_ms": PAPER_TABLE2_MS,
        "paper_cycles_implied": round(PAPER_TABLE2_MS["total"] / PAPER_TABLE2_MS["mean"], 1),
    }
    out["path_length_m"] = round(_median(path_length), 1)
    out["paper_path_length_m"] = PAPER_PATH_LENGTH_M
    return _environment(out)


def _environment(out: dict[str, Any]) -> dict[str, Any]:
    out["load_average_1min"] = round(os.getloadavg()[0], 2)
    out["python"] = platform.python_version()
    out["jsbsim"] = jsbsim.__version__
    return out


def print_table(r: dict[str, Any]) -> None:
    print(
        f"closed loop, {r['encounter']}: {r['sim_s']} s simulated, {r['steps']} JSBSim steps "
        f"at dt {r['dt_s']:.5f} s, {r['repeats']} repeats (medians), "
        f"load average {r['load_average_1min']}"
    )
    print(
        f"  {'':<14}{'steps/s':>12}{'x bare':>9}{'x bare+setup':>14}{'x bare cpu':>12}"
        f"{'wall s':>9}  status"
    )
    for name in r["equipages"]:
        key = name.replace("-", "_")
        print(
            f"  {name:<14}{r[f'{key}_steps_per_s']:>12.1f}{r[f'{key}_ratio']:>9.4f}"
            f"{r[f'{key}_ratio_with_setup']:>14.4f}{r[f'{key}_ratio_cpu']:>12.4f}"
            f"{r[f'{key}_encounter_wall_s']:>9.4f}  "
            f"{','.join(r['status'][name])}"
        )
    print(
        f"  {'bare JSBSim':<14}{r['bare_steps_per_s']:>12.1f}   (with setup "
        f"{r['bare_steps_per_s_with_setup']:.1f}; guidance channel engaged "
        f"{r['bare_guided_steps_per_s']:.1f})"
    )
    if "table2" not in r:
        return
    t = r["table2"]
    paper = t["paper_matlab_ms"]
    print("\n  Table 2 (equipped)      here      paper (Matlab)")
    print(
        f"  planner cycles    {t['planner_cycles']:>10d}   "
        f"{t['paper_cycles_implied']:>10} (implied)"
    )
    print(f"  total ms          {t['total_ms']:>10.3f}   {paper['total']:>10.1f}")
    print(f"  mean ms / cycle   {t['mean_ms']:>10.4f}   {paper['mean']:>10.1f}")
    print(f"  max ms / cycle    {t['max_ms']:>10.4f}   {paper['max']:>10.1f}")
    print(f"  path length m     {r['path_length_m']:>10.1f}   {r['paper_path_length_m']:>10.1f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument("--repeats", type=int, default=9, help="repeats (default 9)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--encounter", type=Path, default=PAPER_FILE, help="encounter TOML")
    parser.add_argument(
        "--equipage",
        default=",".join(DEFAULT_BENCHED),
        help=f"comma-separated equipages (default {','.join(DEFAULT_BENCHED)}; "
        f"known: {','.join(EQUIPAGES)})",
    )
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be positive")
    equipages = tuple(e.strip() for e in args.equipage.split(",") if e.strip())
    if not equipages or not set(equipages) <= set(EQUIPAGES):
        parser.error(f"--equipage must name some of {','.join(EQUIPAGES)}")
    result = measure(args.encounter, args.repeats, args.seed, equipages)
    if args.json:
        print(json.dumps(result))
    else:
        print_table(result)
    bad = {s for name in equipages for s in result["status"][name]} - {"ok"}
    if bad:
        print(f"closed_loop: runs ended with status {sorted(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
