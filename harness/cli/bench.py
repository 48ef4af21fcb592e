"""Run the performance benchmarks and print their figures.

The benchmarks live in the source tree's benchmarks/ folder (they are not timed tests):
planner latency against a plain per-edge reference, the planner's updates recorded from the
library's equipped flights and replayed (time per update, a digest of every decision's bits),
loop throughput against bare JSBSim on the same aircraft, the closed loop (a whole encounter,
unequipped and equipped, against bare JSBSim, with the paper's Table 2 figures), the loop's
budget (its time beyond bare JSBSim part by part, and the best ratio a 20 Hz Python loop
allows), batch scaling over 1 and 2 workers with the memory of 2,000 encounters in sequence,
and the run store (a 1,000-encounter batch into a local folder and into a local S3 server:
rate, driver and worker CPU, memory, store size, report time; --n sets its size, --n 10000
gives the README's figures, over an hour a target here; --keep DIR keeps its runs, for
`benchmarks/store_scaling.py --report-only DIR`).
Each prints one JSON line; with --json this command prints one JSON object holding all of them.

With the defaults batch_scaling's memory run (2,000 full encounters) takes minutes on one
core. --quick passes every benchmark smaller sizes (QUICK_ARGS: fewer cycles and repeats,
batch_scaling --n 8 --memory-n 100) for a run of about a minute; each figure's JSON
still records the sizes it used.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from encounters.errors import InputError

HELP = (
    "run the performance benchmarks (planner latency, loop throughput, closed loop, batch scaling)"
)

BENCHMARKS = (
    "planner_latency",
    "planner_replay",
    "loop_throughput",
    "closed_loop",
    "loop_budget",
    "batch_scaling",
    "mitll_sampling",
    "store_scaling",
)
# Smaller sizes for --quick (the full defaults take minutes, mostly batch_scaling's memory run).
QUICK_ARGS: dict[str, tuple[str, ...]] = {
    "planner_latency": ("--cycles", "1000"),
    "planner_replay": ("--repeats", "3"),
    "loop_throughput": ("--repeats", "3"),
    "closed_loop": ("--repeats", "3"),
    "loop_budget": ("--repeats", "3"),
    "batch_scaling": ("--n", "8", "--memory-n", "100"),
    "mitll_sampling": ("--quick",),
    "store_scaling": ("--n", "24"),
}


def benchmarks_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "benchmarks"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--only",
        choices=BENCHMARKS,
        action="append",
        help="run just this benchmark (repeatable); default: all",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smaller sizes (about a minute; batch_scaling's memory run: 100 encounters, "
        "not 2,000)",
    )
    parser.add_argument(
        "--n",
        type=int,
        metavar="N",
        help="store_scaling's encounters per batch (default 1,000; the README's figures: 10,000)",
    )
    parser.add_argument(
        "--keep",
        metavar="DIR",
        help="keep store_scaling's runs in DIR (DIR/local, the S3 run's objects in DIR/s3), so "
        "that `benchmarks/store_scaling.py --report-only DIR` measures the report on them again",
    )


def main(args: argparse.Namespace) -> int:
    folder = benchmarks_dir()
    if not folder.is_dir():
        raise InputError(str(folder), "benchmarks", "not found: run from a source checkout")
    if args.n is not None and args.n < 1:
        raise InputError("--n", "n", f"expected a count of encounters >= 1, got {args.n}")
    figures: dict[str, object] = {}
    for name in args.only or BENCHMARKS:
        script = folder / f"{name}.py"
        if not script.is_file():
            raise InputError(str(script), name, "benchmark script missing")
        if not args.json:
            print(f"== {name}", flush=True)
        extra = QUICK_ARGS[name] if args.quick else ()
        if name == "store_scaling" and args.n is not None:
            extra = (*extra, "--n", str(args.n))  # the last --n is the one it takes
        if name == "store_scaling" and args.keep is not None:
            extra = (*extra, "--keep", str(Path(args.keep).resolve()))
        done = subprocess.run(
            [sys.executable, str(script), "--json", *extra],
            capture_output=True,
            text=True,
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
