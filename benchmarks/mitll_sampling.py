"""MIT LL encounter model sampling: speed (single core) and fidelity against the counts.

    python benchmarks/mitll_sampling.py            # a readable table
    python benchmarks/mitll_sampling.py --json     # one JSON line
    python benchmarks/mitll_sampling.py --quick    # fewer repeats and samples

Model: the vendored uncor_1200code_v2p1 (encounters.mitll). Speed: the median wall time of
`sample_initial(1e6)` (aim < 1 s) and of `sample_tracks(1e4, 180 s)` with the track limits
(aim < 5 s) over --repeats runs, with their CPU time (numpy's element-wise work is one
thread). Fidelity: chi-square p-values of each initial variable's marginal over the 1e6
samples against the counts' marginal (and of the joint of the first six variables against
\\dot h's table), the README's marginals; from a fixed start, the sampled bins one step on
against the product of the counts' columns, and two steps on against the exact two-step
Markov chain and against the published fast path (the first step's columns again), with
chi-square p-values and total variation distances.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from encounters import mitll

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root, for tests/
from tests.encounters.mitll_exact import (  # noqa: E402
    bins_of,
    chi2_p,
    compare,
    observed_joint,
    start_state,
    step_joint,
    two_step_joint,
)

MODEL = mitll.STANDARD_MODEL
START = {
    "G": 1,
    "A": 4,
    "L": 2000.0,
    "v": 100.0,
    "\\dot v": 0.0,
    "\\dot h": 0.0,
    "\\dot \\psi": 3.0,
}
README_SPEED_PCT = [0.41, 2.40, 20.06, 41.00, 16.81, 11.66, 7.06, 0.58]


def timed(run: Callable[[], Any], repeats: int) -> tuple[dict[str, float], Any]:
    """Median / min / max wall and median CPU seconds of run() over repeats; the last result."""
    walls, cpus = [], []
    result = None
    for _ in range(repeats):
        cpu, wall = time.process_time(), time.perf_counter()
        result = run()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return {
        "median_s": round(statistics.median(walls), 4),
        "min_s": round(min(walls), 4),
        "max_s": round(max(walls), 4),
        "cpu_median_s": round(statistics.median(cpus), 4),
    }, result


def measure(
    repeats: int, n_initial: int, n_tracks: int, duration_s: int, n_steps: int, seed: int
) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    path = mitll.vendored_path(MODEL)
    load, model = timed(lambda: mitll.load(path), 3)

    model.sample_initial(1000, rng)  # warm-up
    initial_time, frame = timed(lambda: model.sample_initial(n_initial, rng), repeats)
    tracks_time, tracks = timed(lambda: model.sample_tracks(n_tracks, duration_s, rng), repeats)
    free_time, _ = timed(
        lambda: model.sample_tracks(n_tracks, duration_s, rng, limits=False), max(1, repeats // 2)
    )

    marginals = {}
    for label in model.labels:
        i = model.labels.index(label)
        counts = model.params.initial.counts[i]
        assert counts is not None
        observed = np.bincount(
            bins_of(model, label, frame[label]), minlength=model.params.initial.r[i]
        )
        expected = counts.sum(axis=0) / counts.sum()
        marginals[label] = {
            "p": round(chi2_p(observed, expected), 4),
            "max_abs_diff_pct": round(
                float(100 * np.abs(observed / n_initial - expected).max()), 4
            ),
        }
    config = np.zeros(n_initial, dtype=np.int64)
    stride = 1
    for label in model.labels[:5]:
        config += bins_of(model, label, frame[label]) * stride
        stride *= model.params.initial.r[model.labels.index(label)]
    hdot = model.params.initial.counts[5]
    assert hdot is not None
    joint_p = chi2_p(
        np.bincount(config * 7 + bins_of(model, "\\dot h", frame["\\dot h"]), minlength=hdot.size),
        hdot,
    )
    speed_pct = np.bincount(bins_of(model, "v", frame["v"]), minlength=8) / n_initial * 100

    s0 = start_state(model, START)
    chain = model.sample_tracks(n_steps, 2, rng, start=START, limits=False)
    one = compare(observed_joint(model, chain.bins, 1), step_joint(model, s0))
    at_two = observed_joint(model, chain.bins, 2)
    two = compare(at_two, two_step_joint(model, s0))
    fast = compare(at_two, step_joint(model, s0))
    draws = n_tracks * duration_s * len(model.params.temporal_map)

    return {
        "benchmark": "mitll_sampling",
        "model": MODEL,
        "sha256": model.sha256,
        "load_ms": round(1000 * load["median_s"], 1),
        "initial": {
            "n": n_initial,
            "repeats": repeats,
            **initial_time,
            "states_per_s": round(n_initial / initial_time["median_s"]),
        },
        "tracks": {
            "n": n_tracks,
            "duration_s": duration_s,
            "repeats": repeats,
            **tracks_time,
            "tracks_per_s": round(n_tracks / tracks_time["median_s"]),
            "rejected_share": round(tracks.rejected / (tracks.rejected + n_tracks), 4),
            "limits": {
                "speed_kt": model.limits.speed_kt,
                "vertical_rate_ft_min": model.limits.vertical_rate_ft_min,
            },
            "empty_column_draws_per_million": round(1e6 * tracks.empty_columns / draws, 2),
            "without_limits_median_s": free_time["median_s"],
        },
        "fidelity": {
            "n_initial": n_initial,
            "marginals": marginals,
            "joint_first_six_p": round(joint_p, 4),
            "speed_bins_pct": [round(float(x), 2) for x in speed_pct],
            "readme_speed_bins_pct": README_SPEED_PCT,
            "level_share_pct": round(float(100 * (frame["\\dot h"] == 0).mean()), 2),
            "no_turn_share_pct": round(float(100 * (frame["\\dot \\psi"] == 0).mean()), 2),
            "readme_level_no_turn_pct": [77.74, 88.5],
            "transition_start": START,
            "transition_n": n_steps,
            "one_step": {"p": round(one[0], 4), "tv": round(one[1], 5)},
            "two_steps_markov": {"p": round(two[0], 4), "tv": round(two[1], 5)},
            "two_steps_vs_fast_path": {"p": float(f"{fast[0]:.3g}"), "tv": round(fast[1], 5)},
        },
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def print_table(r: dict[str, Any]) -> None:
    ini, tr, fid = r["initial"], r["tracks"], r["fidelity"]
    print(
        f"MIT LL model {r['model']} (load {r['load_ms']} ms; load average "
        f"{r['load_average_1min']} on {r['cpus']} CPUs)"
    )
    print(
        f"  initial states: {ini['n']:,} in {ini['median_s']:.3f} s median "
        f"(CPU {ini['cpu_median_s']:.3f} s) = {ini['states_per_s']:,}/s   (aim: 1e6 < 1 s)"
    )
    print(
        f"  tracks of {tr['duration_s']} s: {tr['n']:,} in {tr['median_s']:.3f} s median "
        f"(CPU {tr['cpu_median_s']:.3f} s) = {tr['tracks_per_s']:,}/s   (aim: 1e4 < 5 s)"
    )
    print(
        f"    limits {tr['limits']}, {100 * tr['rejected_share']:.1f} % redrawn; "
        f"without limits {tr['without_limits_median_s']:.3f} s; "
        f"{tr['empty_column_draws_per_million']} empty-column draws per million"
    )
    print(f"  marginals over {fid['n_initial']:,} samples (chi-square p, max |diff| pct pts):")
    for label, m in fid["marginals"].items():
        print(f"    {label:<10} p = {m['p']:.4f}   {m['max_abs_diff_pct']:.4f}")
    print(f"  joint of the first six variables: p = {fid['joint_first_six_p']:.4f}")
    print(f"  speed bins % {fid['speed_bins_pct']} (README {fid['readme_speed_bins_pct']})")
    print(
        f"  level {fid['level_share_pct']} %, no turn {fid['no_turn_share_pct']} % "
        f"(README {fid['readme_level_no_turn_pct']})"
    )
    print(f"  from {fid['transition_start']}, {fid['transition_n']:,} chains:")
    for key in ("one_step", "two_steps_markov", "two_steps_vs_fast_path"):
        print(f"    {key:<24} p = {fid[key]['p']:<10g} TV = {fid[key]['tv']:.5f}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="3 repeats, 2e5 chains for the transitions (default 7, 1e6)",
    )
    parser.add_argument("--repeats", type=int, default=None, help="timed repeats (default 7)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    result = measure(
        repeats, 1_000_000, 10_000, 180, 200_000 if args.quick else 1_000_000, args.seed
    )
    if args.json:
        print(json.dumps(result))
    else:
        print_table(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
