"""Fly a Monte Carlo batch: N encounters, each once per equipage, with paired seeds.

Encounters come from an encounter model (--model: a name, "default" or "mitll" as `wellclear
models` lists them, or a settings TOML whose kind selects the model) or from files
(--encounters: flown in turn; N defaults to the number of files). Encounter i of seed S is
drawn from SeedSequence(S, spawn_key=(i,)), so `--seed S --first i --n 1` re-runs it.

Writes OUT/manifest.json, OUT/parts/*.parquet (rows), OUT/tracks/*.parquet (1 Hz tracks),
then OUT/encounters.csv, OUT/summary.json, OUT/summary.csv and OUT/report.html. OUT is a
folder or an fsspec URL (s3://BUCKET/PREFIX, credentials from the AWS_* environment
variables), where the parts also get commit records (OUT/commits/*.json); the workers store
their parts themselves (a local OUT flown by --scheduler: the driver does, as the workers may
not see the folder).
--resume continues an interrupted batch in OUT (same spec), flying only what is missing; a
missing OUT is then an error, not a new batch. OUT must be new or empty, or hold a batch:
--force replaces an earlier batch (its files; a user's other files stay); a folder wellclear
did not write is refused, naming the file it would replace.
One process writes OUT at a time: a second one is refused, naming the holder; the lock of a
killed one is taken over. A directory that `wellclear run` wrote is refused.

Executors: a local process pool (--workers W, default: the cores), a Dask cluster
(--scheduler tcp://HOST:PORT, or tls://HOST:PORT with --tls-ca/--tls-cert/--tls-key or Dask's
configuration distributed.comm.tls.*), or a Dask LocalCluster started here (--cluster local).
A tcp:// scheduler off this machine gets a warning: whoever reaches it runs code on it.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, cast

from encounters.errors import InputError
from harness.batch.errors import SchedulerUnreachable, interrupted_words
from harness.cli.common import (
    MAX_FIRST,
    add_aircraft_flag,
    add_config_flag,
    aircraft_argument,
    argument_error,
    check_n,
    check_seed,
    config_argument,
    flown_aircraft,
    literal,
    loop_config,
    note_takeover,
    out_location,
    positive,
    prepare_out,
    run_dir_error,
    scheduler_error,
    versions,
)
from harness.cli.outdir import check_out, replace_batch
from reports.rundir.errors import RunDirError

if TYPE_CHECKING:
    from distributed.security import Security

    from encounters.types import JsonObject
    from harness.batch.executors import Executor
    from harness.batch.runner import BatchSpec
    from harness.flight.config import LoopConfig
    from reports.rundir.files import Where
    from reports.rundir.manifest import Manifest
    from reports.rundir.store import RunStore

HELP = "fly a Monte Carlo batch of encounters (unequipped and equipped) and report"
TLS_FLAGS = {
    "--tls-ca": "the cluster's CA certificate (PEM)",
    "--tls-cert": "this client's certificate (PEM)",
    "--tls-key": "this client's private key (PEM; default: in --tls-cert's file)",
}
TLS_ROLES = {"ca": "--tls-ca", "cert": "--tls-cert", "key": "--tls-key"}


def configure(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group()
    src.add_argument(
        "--model",
        default=None,
        help="encounter model: a name (default, mitll: see wellclear models) or a settings TOML",
    )
    src.add_argument("--encounters", nargs="+", type=Path, metavar="FILE", help="encounter files")
    parser.add_argument("--n", type=int, default=None, help="number of encounters (at most 10M)")
    parser.add_argument("--seed", type=int, default=0, help="batch seed, >= 0 (default 0)")
    parser.add_argument(
        "--out", required=True, help="run directory: a folder, or a URL such as s3://BUCKET/PREFIX"
    )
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
    ex.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="Dask tcp://HOST:PORT or tls://..."
    )
    ex.add_argument("--cluster", choices=["local"], default=None, help="start a Dask LocalCluster")
    for flag, what in TLS_FLAGS.items():
        parser.add_argument(
            flag,
            default=None,
            metavar="FILE",
            help=f"{what} for a tls:// --scheduler (default: Dask's configuration)",
        )
    parser.add_argument("--resume", action="store_true", help="continue the batch in --out")
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an earlier batch in --out (never another command's)",
    )
    parser.add_argument("--first", type=int, default=0, help="index of the first encounter")
    parser.add_argument("--chunk", type=int, default=None, help="encounters per work unit")
    parser.add_argument(
        "--part-size", type=int, default=None, help="encounters a stored part holds at most (250)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_flag(parser)
    add_aircraft_flag(parser)


def build_spec(args: argparse.Namespace) -> BatchSpec:
    """The BatchSpec the arguments ask for (all input checked here, before anything is written)."""
    import encounters
    from harness.batch.runner import BatchSpec

    check_n(args.n)
    check_seed(args.seed)
    config = loop_config(args.config)
    override = None if args.aircraft is None else aircraft_argument(args.aircraft)
    if override is not None:
        args.aircraft = override.source  # re-runs name it so (a folder by its absolute path)
    positive("--chunk", args.chunk)
    positive("--part-size", args.part_size)
    positive("--workers", args.workers)
    if args.workers is not None and args.scheduler is not None:
        raise argument_error("--workers", "the cluster at --scheduler has its own workers")
    for role, flag in TLS_ROLES.items():
        if getattr(args, f"tls_{role}") is not None and args.scheduler is None:
            raise argument_error(flag, "only for a tls:// --scheduler")
    if not 0 <= args.first <= MAX_FIRST:
        raise argument_error("--first", f"must be in [0, 2**62], got {args.first}")
    equipages = tuple(e.strip() for e in args.equipage.split(",") if e.strip())
    if not equipages:
        raise argument_error("--equipage", f"bad list {args.equipage!r}: it names no equipage")
    twice = sorted({e for e in equipages if equipages.count(e) > 1})
    if twice:
        raise argument_error(
            "--equipage", f"bad list {args.equipage!r}: {', '.join(map(repr, twice))} named twice"
        )
    if args.encounters:
        files = tuple(args.encounters)
        for f in files:
            if not f.is_file():
                raise InputError(str(f), "--encounters", "no such file")
        loaded = tuple(encounters.load(f, override) for f in files)
        config = config.flying(flown_aircraft(override, loaded, files))
        n = args.n if args.n is not None else len(files)
        check_equipages(equipages, config)
        return BatchSpec(
            seed=args.seed,
            n=n,
            first=args.first,
            equipages=equipages,
            encounters=loaded,
            sources=tuple(str(f.resolve()) for f in files),
            loop_config=config,
        )
    if args.n is None:
        raise argument_error("--n", "required with --model (the number of encounters)")
    model = encounters.model_from_name(args.model or "default")
    aircraft = flown_aircraft(override, (), ())
    config = config.flying(aircraft)
    model.check_aircraft(aircraft, encounters.model_source(args.model or "default"))
    check_equipages(equipages, config)
    return BatchSpec(
        seed=args.seed,
        n=args.n,
        first=args.first,
        equipages=equipages,
        model=model,
        loop_config=config,
    )


def check_equipages(equipages: tuple[str, ...], config: LoopConfig) -> None:
    """Refuse an equipage that is not registered, and one not built in that breaks the
    planner contract (harness.flight.contract: the check-equipage command's check)."""
    from harness.equipages import EquipageError, is_reference, known_names

    for eq in equipages:
        try:
            spec = config.spec(eq)
        except EquipageError as exc:
            if is_reference(eq) or eq in known_names():
                raise argument_error("--equipage", f"{eq}: {exc.problem}") from None
            raise argument_error(
                "--equipage", f"unknown {eq!r} (known: {', '.join(known_names())})"
            ) from None
        if not spec.built_in:
            from harness.cli.check_equipage import check

            check(eq, config, 0, "--equipage")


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


def _model_argument(name: str | None) -> str:
    """The model as a re-run names it: a file by its absolute path, a name as it is."""
    text = name or "default"
    path = Path(text)
    return str(path.resolve()) if path.is_file() else text


def rerun_templates(spec: BatchSpec, args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """The manifest's command templates, from the spec: encounter {index} alone (the same
    rows), and for encounter files, the file of encounter {index} flown by `wellclear run`."""
    if spec.model is not None:
        source = ["--model", _model_argument(args.model)]
    else:
        source = ["--encounters", *spec.sources]
    if args.config:
        source += ["--config", config_argument(args.config)]
    if args.aircraft:
        source += ["--aircraft", args.aircraft]
    rerun = [
        "wellclear",
        "batch",
        *map(literal, source),
        "--equipage",
        literal(",".join(spec.equipages)),
        "--seed",
        str(spec.seed),
        "--first",
        "{index}",
        "--n",
        "1",
        "--out",
        "runs/rerun-{index}",
    ]
    rerun_file = (
        []
        if spec.model is not None
        else [
            "wellclear",
            "run",
            "{file}",
            "--out",
            "runs/run-{index}",
            "--equipage",
            "both",
            "--seed",
            "{seed}",
            *(["--config", literal(config_argument(args.config))] if args.config else []),
            *(["--aircraft", literal(args.aircraft)] if args.aircraft else []),
        ]
    )
    return rerun, rerun_file


# `wellclear export` of one flown encounter of this directory, which the report fills in.
# --encounter=ID: an id may begin with a dash.
EXPORT_TEMPLATE = (
    "wellclear",
    "export",
    "{run_dir}",
    "--encounter={encounter}",
    "--equipage",
    "{equipage}",
    "--format",
    "{format}",
    "--out",
    "{stem}.{format}",
)


def manifest(spec: BatchSpec, args: argparse.Namespace) -> Manifest:
    from reports.rundir.manifest import Manifest, utc_now

    rerun, rerun_file = rerun_templates(spec, args)
    record = spec.record()
    return Manifest(
        kind="batch",
        command=_command(args),
        time=utc_now(),
        spec=record,
        versions=versions(),
        rerun=tuple(rerun),
        rerun_file=tuple(rerun_file),
        export=EXPORT_TEMPLATE,
        config=loop_record(spec.loop_config, record.loop),
        volumes=flown_volumes(spec.loop_config, spec.equipages),
    )


def flown_volumes(config: LoopConfig | None, equipages: tuple[str, ...]) -> dict[str, JsonObject]:
    """manifest.json's "volumes": each equipped equipage's cylinder, by the function its
    planner flies with (planner.volumes), and a local-level planner's fallback volumes (the
    configs it plans again with, in turn, when a plan does not clear its own)."""
    from harness.flight.config import LocalLevelSettings, LoopConfig
    from planner.volumes import fallback_configs, planning_cylinder, protected_cylinder
    from reports.equipages import PLANNERS

    config = config if config is not None else LoopConfig()  # the runner's default
    out: dict[str, JsonObject] = {}
    for eq in equipages:
        if eq not in PLANNERS:
            continue
        settings = getattr(config, PLANNERS[eq][1])
        if hasattr(settings, "h_s"):
            local = cast(LocalLevelSettings, config.settings(eq))  # a planner's: local-level's
            out[eq] = {
                "volume": "planning",
                **planning_cylinder(settings).to_dict(),
                "fallbacks": [
                    planning_cylinder(c).to_dict()
                    for c in fallback_configs(settings, local.fallback_volumes_m)
                ],
            }
        else:
            out[eq] = {"volume": "protected", **protected_cylinder(settings).to_dict()}
    return out


def loop_record(config: LoopConfig | None, loop: JsonObject) -> JsonObject:
    """manifest.json's "config" (harness.flight.config_record): a loop that is the defaults
    flying its aircraft (`--aircraft` without `--config`: the defaults with that aircraft's
    limits) is recorded as the defaults, against those defaults."""
    from harness.flight.config import LoopConfig
    from harness.flight.config_record import config_record

    record = config_record(loop)
    if record["kind"] == "own" and config is not None and config.aircraft is not None:
        flown = json.loads(json.dumps(LoopConfig().flying(config.aircraft).to_dict()))
        # "equipages": what was flown (labels, sources), no setting of the loop
        settings = {k: v for k, v in json.loads(json.dumps(loop)).items() if k != "equipages"}
        if settings == flown:
            record.update(kind="defaults", defaults=flown)
    return record


def _in_batch(indices: set[int], spec: BatchSpec) -> set[int]:
    """The stored indices that belong to spec (no set of all of spec's indices is built)."""
    return {i for i in indices if spec.first <= i < spec.first + spec.n}


def finish(run_dir: Where) -> JsonObject:
    """encounters.csv, summary.json, summary.csv and report.html from the parts
    (reports.build_report), and the summary written."""
    from reports.build import build_report_with_summary

    return build_report_with_summary(run_dir)[1]


def main(args: argparse.Namespace) -> int:
    from harness.batch.executors import make_executor
    from reports.rundir.store import RunStore

    spec = build_spec(args)
    out = out_location(args.out)
    if out.path is not None and out.path.exists() and not out.path.is_dir():
        raise InputError(str(args.out), "--out", "exists and is not a directory")
    force = check_out(out, "batch", args.force, args.resume)  # before any worker starts
    security = scheduler_security(args)
    try:
        # The store's lock is held from opening to the report; the executor closes first,
        # so that Ctrl-C while the report is written interrupts as usual.
        with ExitStack() as held:
            with make_executor(
                args.workers, args.scheduler, args.cluster == "local", security
            ) as executor:
                if out.path is not None:
                    prepare_out(out.path)
                if force:
                    replace_batch(out, _command(args))
                store = held.enter_context(
                    RunStore.open(out, manifest(spec, args), resume=args.resume)
                )
                note_takeover("batch", store.took_over)
                code = _fly(spec, args, executor, store)
            if code in (130, 143) and args.scheduler is None:  # Ctrl-C, SIGTERM
                # Our workers are stopped (a scheduler's may still be writing): what they
                # left half-done goes now rather than at the next opening.
                store.clean()
            if code != 0:
                return code
            summary = finish(store.run_dir)
    except RunDirError as exc:
        raise run_dir_error(exc) from None
    except SchedulerUnreachable as exc:
        raise scheduler_error(exc) from None
    print(f"wellclear batch: {summary_line(summary)} -> {args.out}")
    return 0


def scheduler_security(args: argparse.Namespace) -> Security | None:
    """The Security of a tls:// --scheduler (its files checked; None otherwise); a warning on
    stderr for a plain tcp:// one off this machine."""
    from harness.batch.security import (
        ClusterSecurityError,
        NoClientCertificate,
        cluster_security,
        plaintext_risk,
    )

    if args.scheduler is None:
        return None
    risk = plaintext_risk(args.scheduler)
    if risk is not None:
        print(f"wellclear batch: warning: {risk}", file=sys.stderr)
    try:
        return cluster_security(args.scheduler, args.tls_ca, args.tls_cert, args.tls_key)
    except NoClientCertificate as exc:
        raise InputError(
            exc.path,
            "--scheduler",
            "a tls:// scheduler needs --tls-ca and --tls-cert (or "
            "Dask's configuration distributed.comm.tls.ca-file and .client.cert)",
        ) from None
    except ClusterSecurityError as exc:
        field = exc.config_key or TLS_ROLES[exc.role]
        raise InputError(exc.path, field, exc.problem) from None


def _fly(spec: BatchSpec, args: argparse.Namespace, executor: Executor, store: RunStore) -> int:
    """Fly what the store lacks; 130 when interrupted, 143 when
    terminated (what is done stays stored)."""
    from tqdm import tqdm

    from harness.batch.runner import PART_SIZE, StoredChunk, default_chunk, run_batch

    done = _in_batch(store.stored_indices(), spec)
    n_todo = spec.n - len(done)
    counts = store.stored_nmac() if done else {}
    part_size = args.part_size or PART_SIZE
    chunk = args.chunk or default_chunk(n_todo, executor.workers, part_size)
    # A local folder and a cluster elsewhere: its workers may not see the folder.
    workers_write = store.remote or args.scheduler is None
    bar = tqdm(
        total=spec.n,
        initial=len(done),
        unit="enc",
        desc="batch",
        disable=args.no_progress,
        dynamic_ncols=True,
    )

    def on_chunk(result: StoredChunk) -> None:
        for eq, k in result.nmac.items():
            counts[eq] = counts.get(eq, 0) + k
        bar.update(len(result.indices))
        bar.set_postfix({f"nmac[{eq}]": counts.get(eq, 0) for eq in spec.equipages})

    try:
        bar.set_postfix({f"nmac[{eq}]": counts.get(eq, 0) for eq in spec.equipages})
        run_batch(spec, store, executor.map_chunks, chunk, on_chunk, workers_write, part_size)
    except KeyboardInterrupt as exc:
        bar.close()
        words, code = interrupted_words(exc)
        stored = len(_in_batch(store.stored_indices(), spec))
        print(
            f"wellclear batch: {words}: {stored} of {spec.n} encounters stored in "
            f"{args.out}; the same command with --resume continues",
            file=sys.stderr,
        )
        return code
    finally:
        bar.close()
    return 0


def _num(value: float | None) -> str:
    return "\u2013" if value is None else f"{value:.3g}"


def _ratio_text(summary: JsonObject, eq: str, w: str) -> str:
    """One equipped equipage's NMAC ratio against none, named, with its 95 % interval; why
    it is missing when it is."""
    from reports.stats import against_baseline  # scipy: only once a batch is summarised

    paired = against_baseline(summary, eq)
    name = f"{'weighted ' if w else ''}NMAC ratio {eq}/none"
    ratio = paired.get(f"risk_ratio{w}")
    if ratio is None:
        note = paired.get(f"risk_ratio{w}_note") or summary.get("risk_ratio_note") or "undefined"
        return f"{name} undefined ({note})"
    text = f"{name} {_num(ratio)}"
    ci = paired.get(f"risk_ratio{w}_ci95")
    if ci:
        text += f" [{_num(ci[0])}, {_num(ci[1]) if ci[1] is not None else 'unbounded'}] (95 %)"
    return text


def summary_line(summary: JsonObject) -> str:
    """The batch's result in one line: NMACs per equipage, each equipped equipage's NMAC
    ratio against the unequipped runs (none without a baseline), failures."""
    from reports.html import counted

    parts = []
    w = "_weighted" if summary.get("weighted") else ""  # importance weights: the estimates
    for eq, s in summary["equipages"].items():
        lo, hi = s[f"p_nmac{w}_ci95"]
        p = f"{'weighted ' if w else ''}P {_num(s[f'p_nmac{w}'])} [{_num(lo)}, {_num(hi)}]"
        parts.append(f"{eq} {s['n_nmac']} NMAC, {p}")
    equipped = [str(e) for e in summary["equipages"] if e != "none"]
    if "none" in summary["equipages"]:
        parts += [_ratio_text(summary, eq, w) for eq in equipped]
    elif equipped:
        parts.append("no NMAC ratio (no unequipped 'none' runs to compare with)")
    if w:
        parts.append(f"effective sample size {_num(summary.get('n_effective'))}")
    return (
        f"{counted(summary['n_encounters'], 'encounter')}; " + "; ".join(parts) + "; "
        f"{summary['failed']} failed runs"
    )
