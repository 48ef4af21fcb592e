"""What the commands share: argument checks, the --out folder, the versions a result depends on,
and the one-line wording of what can go wrong with a run directory or an executor."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from encounters.errors import InputError
from harness.batch.errors import SchedulerUnreachable
from reports.rundir.errors import (
    ForeignRunDir,
    LockHolder,
    PartsWithoutManifest,
    RunDirError,
    RunDirExists,
    RunDirLocked,
    RunDirUnwritable,
    SpecMismatch,
    StoreFull,
    StoreUnreachable,
    StoreURLError,
)

if TYPE_CHECKING:
    import argparse
    from collections.abc import Iterable

    from aircraft.data import AircraftData
    from encounters.types import Encounter
    from harness.flight.config import LoopConfig
    from reports.rundir.files import Location

ARGUMENTS = "arguments"  # the InputError source of a bad command-line value
MAX_N = 10_000_000  # encounters in one batch command (more: several --first ranges)
MAX_FIRST = 2**62  # batch_index is an int64 column


def argument_error(flag: str, problem: str) -> InputError:
    """A bad command-line value: "arguments: --flag: problem"."""
    return InputError(ARGUMENTS, flag, problem)


def add_config_flag(parser: argparse.ArgumentParser) -> None:
    """--config FILE.toml (run and batch): the loop's settings."""
    from harness.equipages import SHIPPED_CONFIGS as SHIPPED

    parser.add_argument(
        "--config",
        default=None,
        metavar="FILE.toml",
        help="loop settings (surveillance, rates, each equipage's planner, budgets): a TOML "
        f"file, or a shipped one by name ({', '.join(SHIPPED)})",
    )


def add_aircraft_flag(parser: argparse.ArgumentParser) -> None:
    """--aircraft NAME|PATH (run, batch, sweep): the aircraft flown, over the files' own."""
    parser.add_argument(
        "--aircraft",
        default=None,
        metavar="NAME|PATH",
        help="the ownship's aircraft: a shipped one by name (aircraft/NAME/) or an aircraft "
        "folder; default: the one the encounter files name, else aerosonde",
    )


def aircraft_argument(text: str) -> AircraftData:
    """The AircraftData --aircraft names (a bad folder or aircraft.toml: InputError)."""
    from aircraft.data import AircraftFileError, load_aircraft

    try:
        return load_aircraft(text)
    except AircraftFileError as exc:
        if exc.field == "aircraft":  # the name or folder itself
            raise argument_error("--aircraft", f"{exc.source}: {exc.problem}") from None
        raise InputError(exc.source, exc.field, exc.problem) from None


def flown_aircraft(
    override: AircraftData | None,
    flown: Iterable[Encounter],
    sources: Iterable[str | os.PathLike[str]],
) -> AircraftData:
    """The aircraft a command flies: --aircraft's (`override`, loaded), else the one the
    encounters `flown` (read from the files `sources`) name, which must agree: one run
    directory, one aircraft."""
    from encounters.validation import aircraft_of, default_aircraft

    if override is not None:
        return override
    first: tuple[AircraftData, str | os.PathLike[str]] | None = None
    for encounter, source in zip(flown, sources, strict=True):
        data = aircraft_of(encounter, str(source))
        if first is None:
            first = (data, source)
        elif data.folder != first[0].folder:
            raise InputError(
                str(source),
                "aircraft",
                f"{data.source}, but {first[1]} flies "
                f"{first[0].source}: one batch flies one aircraft (or pass "
                "--aircraft)",
            )
    return default_aircraft() if first is None else first[0]


def loop_config(config: str | None) -> LoopConfig:
    """The LoopConfig --config sets (the loop's default without it); bad keys are InputError
    ("file: key: problem")."""
    from harness.flight.config import LoopConfig

    if config is None:
        return LoopConfig()
    from harness.flight.configfile import load_loop_config

    return load_loop_config(config)


def config_argument(config: str) -> str:
    """--config as a re-run names it: a shipped name as it is, a file by its absolute path."""
    from harness.equipages import SHIPPED_CONFIGS as SHIPPED

    return config if config in SHIPPED else str(Path(config).resolve())


def positive(name: str, value: int | None) -> None:
    if value is not None and value <= 0:
        raise argument_error(name, f"must be a positive integer, got {value}")


def check_seed(seed: int) -> None:
    if seed < 0:
        raise argument_error("--seed", f"must be >= 0, got {seed}")


def check_n(n: int | None) -> None:
    positive("--n", n)
    if n is not None and n > MAX_N:
        raise argument_error(
            "--n", f"at most {MAX_N:,} in one command (got {n:,}); split it with --first"
        )


def prepare_out(out: Path) -> None:
    """Create the output folder (and its parents) or say why it cannot be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise InputError(str(out), "--out", "exists and is not a directory") from None
    except OSError as exc:
        raise InputError(str(out), "--out", f"cannot create it: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(str(out), "--out", "is not writable")


def out_location(text: str, option: str = "--out") -> Location:
    """The run directory a path or an fsspec URL names (s3://BUCKET/PREFIX...)."""
    from reports.rundir.files import Location

    try:
        return Location.of(text)
    except StoreURLError as exc:
        raise InputError(exc.path, option, exc.problem) from None


def versions() -> dict[str, str | None]:
    """The versions a result depends on (manifest.json's "versions", of batch and run)."""
    import platform
    from importlib import metadata

    import jsbsim
    import numpy

    def version(dist: str) -> str | None:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None

    return {
        "wellclear": version("wellclear"),
        "jsbsim": getattr(jsbsim, "__version__", version("jsbsim")),
        "numpy": numpy.__version__,
        "pandas": version("pandas"),
        "pyarrow": version("pyarrow"),
        "distributed": version("distributed"),
        "python": platform.python_version(),
    }


def run_dir_error(exc: RunDirError, option: str | None = "--out") -> InputError:
    """The one line for a run directory that cannot be used as asked. option: the flag that
    named the directory (None: a positional DIR, as `wellclear report` takes)."""
    if isinstance(exc, RunDirExists):
        return InputError(
            exc.path,
            "--out",
            "the directory already holds a batch; pass --resume "
            "to continue it, or choose another --out",
        )
    if isinstance(exc, SpecMismatch):
        return InputError(
            exc.path,
            exc.field,
            f"stored {exc.stored!r}, this command {exc.wanted!r}: resume needs the same spec",
        )
    if isinstance(exc, PartsWithoutManifest):
        return InputError(exc.path, "--out", "holds parts but no manifest.json")
    if isinstance(exc, ForeignRunDir) and option is not None:
        return InputError(
            exc.path,
            option,
            f"holds the output of `wellclear {exc.written_by}`; choose another --out",
        )
    if isinstance(exc, RunDirLocked):
        holder = exc.holder.describe() if exc.holder else "another process"
        then = "wait until it ends" + (", or choose another --out" if option else "")
        return InputError(
            exc.path, option or "lock", f"in use by {holder}; one writer at a time: {then}"
        )
    if isinstance(exc, StoreUnreachable):
        return InputError(
            exc.path, option or exc.field, f"cannot reach the store ({exc.field}): {exc.problem}"
        )
    if isinstance(exc, StoreFull) and option is not None:
        return InputError(
            exc.path,
            option,
            f"cannot write: {exc.problem}, then the same command with --resume continues",
        )
    if isinstance(exc, RunDirUnwritable) and option is not None:
        return InputError(exc.path, option, f"cannot write: {exc.problem}")
    return InputError(exc.path, exc.field, exc.problem)


def scheduler_error(exc: SchedulerUnreachable) -> InputError:
    return InputError(exc.address, "--scheduler", f"cannot connect: {exc.reason}")


def note_takeover(command: str, holder: LockHolder | None) -> None:
    """Say on stderr that a lock left by a killed process was taken over."""
    if holder is not None:
        print(
            f"wellclear {command}: took over the run directory's lock from a process that "
            f"is gone ({holder.describe()})",
            file=sys.stderr,
        )


def literal(text: str) -> str:
    """text as a part of a manifest's command template (str.format: braces doubled)."""
    return text.replace("{", "{{").replace("}", "}}")
