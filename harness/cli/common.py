"""What the commands share: argument checks, the --out folder, the versions a result depends on."""

from __future__ import annotations

import os
from pathlib import Path

from encounters.errors import InputError

ARGUMENTS = "arguments"  # the InputError source of a bad command-line value
MAX_N = 10_000_000  # encounters in one batch command (more: several --first ranges)
MAX_FIRST = 2**62  # batch_index is an int64 column


def argument_error(flag: str, problem: str) -> InputError:
    """A bad command-line value: "arguments: --flag: problem"."""
    return InputError(ARGUMENTS, flag, problem)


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
