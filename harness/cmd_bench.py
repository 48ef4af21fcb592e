"""Run the performance benchmarks and print their figures.

The benchmarks live in the source tree's benchmarks/ folder (they are not timed tests):
planner latency against a plain per-edge reference, loop throughput against bare JSBSim on
the same aircraft, and batch scaling over 1 and 2 workers. Each prints one JSON line; with
--json this command prints one JSON object holding all of them.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from encounters.errors import InputError

HELP = "run the performance benchmarks (planner latency, loop throughput, batch scaling)"

BENCHMARKS = ("planner_latency", "loop_throughput", "batch_scaling")


def benchmarks_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "benchmarks"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--only",
        choices=BENCHMARKS,
        action="append",
        help="run just this benchmark (repeatable); default: all",
    )


def main(args: argparse.Namespace) -> int:
    folder = benchmarks_dir()
    if not folder.is_dir():
        raise InputError(str(folder), "benchmarks", "not found: run from a source checkout")
    figures: dict[str, object] = {}
    for name in args.only or BENCHMARKS:
        script = folder / f"{name}.py"
        if not script.is_file():
            raise InputError(str(script), name, "benchmark script missing")
        if not args.json:
            print(f"== {name}", flush=True)
        done = subprocess.run(
            [sys.executable, str(script), "--json"], capture_output=True, text=True
        )
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        line = done.stdout.strip().splitlines()[-1]
        figures[name] = json.loads(line)
        if not args.json:
            print(json.dumps(figures[name], indent=2))
    if args.json:
        print(json.dumps(figures))
    return 0
