"""Fly a Monte Carlo batch: N encounters, each once per equipage, with paired seeds.

Encounters come from an encounter model (--model: "default" or a model TOML) or from files
(--encounters: flown in turn; N defaults to the number of files). Encounter i of seed S is
drawn from SeedSequence(S, spawn_key=(i,)), so `--seed S --first i --n 1` re-runs it.

Writes OUT/manifest.json, OUT/parts/*.parquet (rows), OUT/tracks/*.parquet (1 Hz tracks),
then OUT/encounters.csv, OUT/summary.json, OUT/summary.csv and OUT/report.html.
--resume continues an interrupted batch in OUT (same spec), flying only what is missing.

Executors: a local process pool (--workers W, default: the cores), a Dask cluster
(--scheduler tcp://HOST:PORT), or a Dask LocalCluster started here (--cluster local).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from encounters.errors import InputError
from harness.cli.common import (
    MAX_FIRST,
    argument_error,
    check_n,
    check_seed,
    positive,
    prepare_out,
    versions,
)

HELP = "fly a Monte Carlo batch of encounters (unequipped and equipped) and report"


def configure(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--model", default=None, help='encounter model: "default" or a TOML file')
    src.add_argument("--encounters", nargs="+", type=Path, metavar="FILE", help="encounter files")
    parser.add_argument("--n", type=int, default=None, help="number of encounters (at most 10M)")
    parser.add_argument("--seed", type=int, default=0, help="batch seed, >= 0 (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="run directory")
    parser.add_argument(
        "--equipage",
        default="none,local-level",
        help="comma-separated equipages (default none,local-level)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes of the local pool or of --cluster local (default: the cores)",
    )
    ex = parser.add_mutually_exclusive_group()
    ex.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask tcp://HOST:PORT")
    ex.add_argument("--cluster", choices=["local"], default=None, help="start a Dask LocalCluster")
    parser.add_argument("--resume", action="store_true", help="continue the batch in --out")
    parser.add_argument("--first", type=int, default=0, help="index of the first encounter")
    parser.add_argument("--chunk", type=int, default=None, help="encounters per work unit")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_spec(args: argparse.Namespace) -> Any:
    """The BatchSpec the arguments ask for (all input checked here, before anything is written)."""
    import encounters
    from harness.batch.runner import BatchSpec
    from harness.flight.planners import EQUIPAGES

    check_n(args.n)
    check_seed(args.seed)
    positive("--chunk", args.chunk)
    positive("--workers", args.workers)
    if args.workers is not None and args.scheduler is not None:
        raise argument_error("--workers", "the cluster at --scheduler has its own workers")
    if not 0 <= args.first <= MAX_FIRST:
        raise argument_error("--first", f"must be in [0, 2**62], got {args.first}")
    equipages = tuple(e.strip() for e in args.equipage.split(",") if e.strip())
    if not equipages or len(set(equipages)) != len(equipages):
        raise argument_error("--equipage", f"bad list {args.equipage!r}")
    for eq in equipages:
        if eq not in EQUIPAGES:
            raise argument_error("--equipage", f"unknown {eq!r} (known: {EQUIPAGES})")
    if args.encounters:
        files = tuple(args.encounters)
        for f in files:
            if not f.is_file():
                raise InputError(str(f), "--encounters", "no such file")
        loaded = tuple(encounters.load(f) for f in files)
        n = args.n if args.n is not None else len(files)
        return BatchSpec(
            seed=args.seed,
            n=n,
            first=args.first,
            equipages=equipages,
            encounters=loaded,
            sources=tuple(str(f.resolve()) for f in files),
        )
    if args.n is None:
        raise argument_error("--n", "required with --model (the number of encounters)")
    model = encounters.model_from_name(args.model or "default")
    return BatchSpec(seed=args.seed, n=args.n, first=args.first, equipages=equipages, model=model)


def _command(args: argparse.Namespace) -> str:
    argv = ["wellclear", "batch"]
    for key, value in sorted(vars(args).items()):
        if key.startswith("_") or key == "command" or value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            argv.append(flag)
        elif isinstance(value, list):
            argv += [flag, *map(str, value)]
        else:
            argv += [flag, str(value)]
    return shlex.join(argv)


def manifest(spec: Any, args: argparse.Namespace) -> dict[str, Any]:
    return {
        "format": 1,
        "command": _command(args),
        "argv": list(sys.argv),
        "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "spec": spec.to_dict(),
        "seeds": {"batch_seed": int(spec.seed), "first": spec.first, "n": spec.n},
        "versions": versions(),
    }


def _in_batch(indices: set[int], spec: Any) -> set[int]:
    """The stored indices that belong to spec (no set of all of spec's indices is built)."""
    return {i for i in indices if spec.first <= i < spec.first + spec.n}


def finish(run_dir: Path) -> dict[str, Any]:
    """encounters.csv, summary.json, summary.csv and report.html from the parts
    (reports.build_report), and the summary."""
    from reports import build_report

    build_report(run_dir)
    summary: dict[str, Any] = json.loads((run_dir / "summary.json").read_text())
    return summary


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from harness.batch.executors import make_executor
    from harness.batch.runner import ChunkResult, default_chunk, nmac_counts, run_batch
    from harness.batch.store import RunStore

    spec = build_spec(args)
    if args.out.exists() and not args.out.is_dir():
        raise InputError(str(args.out), "--out", "exists and is not a directory")
    with make_executor(args.workers, args.scheduler, args.cluster) as executor:
        prepare_out(args.out)
        try:
            store = RunStore.open(args.out, manifest(spec, args), resume=args.resume)
        except OSError as exc:
            raise InputError(str(args.out), "--out", f"cannot write: {exc}") from None
        done = _in_batch(store.stored_indices(), spec)
        n_todo = spec.n - len(done)
        counts = nmac_counts([store.read_rows()]) if done else {}
        chunk = args.chunk or default_chunk(n_todo, executor.workers)
        bar = tqdm(
            total=spec.n,
            initial=len(done),
            unit="enc",
            desc="batch",
            disable=args.no_progress,
            dynamic_ncols=True,
        )

        def on_chunk(result: ChunkResult) -> None:
            for eq, k in nmac_counts([result.rows]).items():
                counts[eq] = counts.get(eq, 0) + k
            bar.update(len(result.indices))
            bar.set_postfix({f"nmac[{eq}]": counts.get(eq, 0) for eq in spec.equipages})

        try:
            bar.set_postfix({f"nmac[{eq}]": counts.get(eq, 0) for eq in spec.equipages})
            run_batch(spec, store, executor.map_chunks, chunk, on_chunk)
        except KeyboardInterrupt:
            bar.close()
            stored = len(_in_batch(store.stored_indices(), spec))
            print(
                f"wellclear batch: interrupted: {stored} of {spec.n} encounters stored in "
                f"{args.out}; the same command with --resume continues",
                file=sys.stderr,
            )
            return 130
        finally:
            bar.close()
    summary = finish(store.run_dir)
    print(f"wellclear batch: {summary_line(summary)} -> {args.out}")
    return 0


def _num(value: Any) -> str:
    return "null" if value is None else f"{value:.3g}"


def summary_line(summary: dict[str, Any]) -> str:
    """The batch's result in one line: NMACs per equipage, the risk ratio, failures."""
    parts = []
    for eq, s in summary["equipages"].items():
        lo, hi = s["p_nmac_ci95"]
        parts.append(f"{eq} {s['n_nmac']} NMAC, P {_num(s['p_nmac'])} [{_num(lo)}, {_num(hi)}]")
    rr = f"risk ratio {_num(summary.get('risk_ratio'))}"
    ci = summary.get("risk_ratio_ci95")
    if ci:
        rr += f" [{_num(ci[0])}, {_num(ci[1])}]"
    return (
        f"{summary['n_encounters']} encounters; " + "; ".join(parts) + f"; {rr}; "
        f"{summary['failed']} failed runs"
    )
