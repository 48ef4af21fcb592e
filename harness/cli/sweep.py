"""Fly a grid of loop settings over one batch's encounters, a batch per point, and report the
trade-off between safety and path.

The grid: --set NAME=V1,V2,... (repeatable) and --grid FILE.toml (a --config file's tables and
keys, each key's value the list of values it takes), NAME a key as a --config file names it,
dotted: equipage.local-level.c_z, equipage.local-level.d_s, equipage.bands.look_ahead_s,
surveillance.range_m... Values are TOML values (150, 1.5e2, "swept"; a bare word is a string).
Every combination of the values is a point; each key and value is checked as --config checks
it. Every point flies the same encounters with the same run seeds (common random numbers):
those of `wellclear batch` with the same --model or --encounters, --n, --seed and --first.

The rest are batch's flags, meaning what they mean there: --equipage (default
none,local-level; it must hold none, the baseline of every ratio, and each equipage the grid
sets), --config (the base loop settings the points change), the executor (--workers,
--scheduler, --cluster), --chunk, --no-progress. When every key is an equipped equipage's
setting, the unequipped runs are flown once and paired with every point.

Writes OUT/manifest.json and OUT/sweep.json (the spec and the grid), OUT/configs/pNNN.toml
(point NNN's config file), OUT/baseline/ (the shared unequipped runs), OUT/pNNN/ (point NNN's
batch run directory, with its report: what `wellclear batch --config OUT/configs/pNNN.toml`
writes), then OUT/sweep.csv and OUT/sweep.html: per point and equipped equipage the NMAC and
LoWC ratios against none and the paired extra path, each with its interval, the Pareto front
marked. --resume continues a sweep that was stopped or killed: finished points are kept, a
point half flown continues as `batch --resume` does; another grid or spec is refused. OUT must
be new or empty, or hold a sweep (--force replaces it: its points' folders too); a folder
wellclear did not write is refused, naming the file it would replace.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tomllib
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

from encounters.errors import InputError
from harness.batch.errors import SchedulerUnreachable, interrupted_words
from harness.cli import batch
from harness.cli.common import (
    ARGUMENTS,
    argument_error,
    note_takeover,
    out_location,
    prepare_out,
    run_dir_error,
    scheduler_error,
    versions,
)
from harness.cli.outdir import check_out, replace_sweep
from reports.rundir.errors import RunDirError, RunDirExists

if TYPE_CHECKING:
    from harness.batch.executors import Executor
    from harness.batch.runner import BatchSpec, ChunkResult, StoredChunk
    from harness.batch.sweep import Grid, SweepDir, SweepPlan, TomlValue
    from reports.rundir.manifest import Manifest
    from reports.rundir.store import RunStore

HELP = "fly a grid of planner settings over the same encounters and report the trade-off"


def configure(parser: argparse.ArgumentParser) -> None:
    batch.configure(parser)
    parser.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="NAME=V1,V2,...",
        dest="settings",
        help="a config key and the values it takes (repeatable), e.g. "
        "equipage.local-level.c_z=50,150,500",
    )
    parser.add_argument(
        "--grid",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="the grid as a TOML file: a config file's keys, each with the list of its values",
    )


def _split_values(text: str) -> list[str]:
    """V1,V2,... split at the commas outside brackets and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _value(text: str) -> TomlValue:
    """A TOML value, or the text itself when it is a bare word."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def grid_of(args: argparse.Namespace) -> tuple[Grid, dict[str, str]]:
    """The grid --grid and --set name, and the source of each key (the file, or arguments)."""
    from harness.batch.sweep import grid_from_toml

    grid: Grid = {}
    sources: dict[str, str] = {}
    if args.grid is not None:
        grid = grid_from_toml(args.grid)
        sources = dict.fromkeys(grid, str(args.grid))
    for item in args.settings or []:
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or not name or not values.strip():
            raise argument_error("--set", f"expected NAME=V1,V2,..., got {item!r}")
        if name in grid:
            where = "--grid's file" if sources[name] != ARGUMENTS else "another --set"
            raise argument_error("--set", f"{name} is set by {where} too")
        grid[name] = tuple(_value(v) for v in _split_values(values))
        sources[name] = ARGUMENTS
    if not grid:
        raise argument_error(
            "--set", "a sweep needs a grid: --set NAME=V1,V2,... or --grid FILE.toml"
        )
    return grid, sources


def build_plan(args: argparse.Namespace) -> SweepPlan:
    """The sweep the arguments ask for (every input checked here, before anything is written)."""
    from harness.batch.sweep import SweepPlan, base_document, check_grid, equipages_set

    grid, sources = grid_of(args)
    spec = batch.build_spec(args)  # batch's checks: the encounters, --config, the executor
    if "none" not in spec.equipages:
        raise argument_error(
            "--equipage", "a sweep compares every point with the unequipped none: add none"
        )
    for eq in sorted(equipages_set(grid)):
        if eq not in spec.equipages:
            key = next(k for k in grid if k.startswith(f"equipage.{eq}."))
            raise argument_error(
                "--equipage", f"the grid sets {key}, but {eq} is not flown: add {eq}"
            )
    document = base_document(args.config)
    check_grid(grid, sources, document)
    source = sources[next(iter(grid))]
    return SweepPlan.build(spec, grid, document, source)


def _batch_args(
    args: argparse.Namespace, out: Path, equipages: tuple[str, ...], config: str | None
) -> argparse.Namespace:
    """The arguments of the `wellclear batch` that writes the same run directory."""
    skip = ("settings", "grid", "resume", "force")
    values = {k: v for k, v in vars(args).items() if k not in skip}
    values.update(out=out, equipage=",".join(equipages), config=config)
    return argparse.Namespace(**values)


def _command(args: argparse.Namespace) -> str:
    argv = ["wellclear", "sweep"]
    for key, value in sorted(vars(args).items()):
        if key.startswith("_") or key == "command" or value is None or value is False:
            continue
        flag = "--" + ("set" if key == "settings" else key.replace("_", "-"))
        if value is True:
            argv.append(flag)
        elif key == "settings":
            for item in value:
                argv += [flag, item]
        elif isinstance(value, list):
            argv += [flag, *map(str, value)]
        else:
            argv += [flag, str(value)]
    return shlex.join(argv)


def sweep_manifest(plan: SweepPlan, args: argparse.Namespace) -> Manifest:
    from harness.flight.config_record import config_record
    from reports.rundir.manifest import Manifest, utc_now

    spec = plan.base.record()
    return Manifest(
        kind="sweep",
        command=_command(args),
        time=utc_now(),
        spec=spec,
        versions=versions(),
        config=config_record(spec.loop),
    )


def main(args: argparse.Namespace) -> int:
    from harness.batch.executors import make_executor
    from harness.batch.sweep import SweepDir

    plan = build_plan(args)
    location = out_location(args.out)
    if location.path is None:
        raise InputError(
            str(args.out),
            "--out",
            "a sweep is written to a local folder (an object store takes single batches)",
        )
    args.out = location.path
    if args.out.exists() and not args.out.is_dir():
        raise InputError(str(args.out), "--out", "exists and is not a directory")
    force = check_out(location, "sweep", args.force, args.resume)  # before any worker starts
    security = batch.scheduler_security(args)
    try:
        with ExitStack() as held:
            with make_executor(
                args.workers, args.scheduler, args.cluster == "local", security
            ) as executor:
                prepare_out(args.out)
                if force:
                    replace_sweep(args.out, _command(args))
                sweep = held.enter_context(
                    SweepDir.open(args.out, plan, sweep_manifest(plan, args), args.resume)
                )
                note_takeover("sweep", sweep.took_over)
                code = _fly(plan, sweep, args, executor)
            if code != 0:
                return code
            _reports(plan, sweep)
            from reports.sweep import build_sweep_report

            html = build_sweep_report(args.out)
    except RunDirExists as exc:
        raise InputError(
            exc.path,
            "--out",
            "the directory already holds a sweep; pass --resume "
            "to continue it, or choose another --out",
        ) from None
    except RunDirError as exc:
        raise run_dir_error(exc) from None
    except SchedulerUnreachable as exc:
        raise scheduler_error(exc) from None
    from reports.html import counted

    print(
        f"wellclear sweep: {counted(len(plan.points), 'point')} x "
        f"{counted(plan.base.n, 'encounter')} -> {html}"
    )
    return 0


def _open_store(
    run_dir: Path, spec: BatchSpec, args: argparse.Namespace, config: str | None
) -> RunStore:
    """The run store of a point (or of the shared baseline), opened as `wellclear batch`
    would open it: continued when it holds a manifest."""
    from reports.rundir.store import RunStore

    resume = (run_dir / "manifest.json").exists()
    manifest = batch.manifest(spec, _batch_args(args, run_dir, spec.equipages, config))
    store = RunStore.open(run_dir, manifest, resume=resume)
    note_takeover("sweep", store.took_over)
    return store


def _fly(plan: SweepPlan, sweep: SweepDir, args: argparse.Namespace, executor: Executor) -> int:
    """Fly the shared unequipped runs, then every point; 130 when interrupted, 143 when
    terminated (what is done stays stored)."""
    from tqdm import tqdm

    from harness.batch.runner import default_chunk, run_batch
    from harness.batch.sweep import Baseline, fly_point, in_spec
    from reports.rundir.parts import stored_indices

    n = plan.base.n
    dirs = ([sweep.baseline_dir] if plan.shared_baseline else []) + [
        sweep.point_dir(p) for p in plan.points
    ]
    done = {d: in_spec(stored_indices(d), plan.base) for d in dirs}
    bar = tqdm(
        total=n * len(dirs),
        initial=sum(done.values()),
        unit="enc",
        desc="sweep",
        disable=args.no_progress,
        dynamic_ncols=True,
    )

    def on_chunk(result: StoredChunk | ChunkResult) -> None:
        bar.update(len(result.indices))

    def chunk(run_dir: Path) -> int:
        bar.set_description(f"sweep {run_dir.name}")
        return int(args.chunk or default_chunk(n - done[run_dir], executor.workers))

    try:
        baseline = None
        if plan.shared_baseline:
            run_dir = sweep.baseline_dir
            if done[run_dir] < n:
                with _open_store(run_dir, plan.baseline, args, args.config) as store:
                    run_batch(plan.baseline, store, executor.map_chunks, chunk(run_dir), on_chunk)
            baseline = Baseline.read(run_dir)
        for point in plan.points:
            run_dir = sweep.point_dir(point)
            if done[run_dir] < n:
                config = str(sweep.config_file(point))
                with _open_store(run_dir, point.spec, args, config) as store:
                    fly_point(
                        plan, point, store, executor.map_chunks, chunk(run_dir), baseline, on_chunk
                    )
    except KeyboardInterrupt as exc:
        bar.close()
        words, code = interrupted_words(exc)
        flown = sum(
            1 for p in plan.points if in_spec(stored_indices(sweep.point_dir(p)), plan.base) == n
        )
        print(
            f"wellclear sweep: {words}: {flown} of {len(plan.points)} points flown in "
            f"{args.out}; the same command with --resume continues",
            file=sys.stderr,
        )
        return code
    finally:
        bar.close()
    return 0


def _reports(plan: SweepPlan, sweep: SweepDir) -> None:
    """Each point's report (batch's), unless the point holds one newer than its parts."""
    from harness.batch.sweep import REPORT
    from reports.rundir.locks import claim
    from reports.rundir.parts import part_files

    for point in plan.points:
        run_dir = sweep.point_dir(point)
        report = run_dir / REPORT
        parts = part_files(run_dir)
        if report.is_file() and all(p.stat().st_mtime <= report.stat().st_mtime for p in parts):
            continue
        command = shlex.join(["wellclear", "sweep", "(point report)", str(run_dir)])
        with claim(run_dir, "batch", command):
            batch.finish(run_dir)
