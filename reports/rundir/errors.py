"""What can go wrong with a run directory, in the terms of the batch.

Library code raises these; the CLI words them as one line (naming its options) and exits 2.
Each error carries the path it is about, the field (a manifest key, a column, a file) and the
problem, like `encounters.errors.InputError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


class RunDirError(Exception):
    """A run directory that cannot be read or written as asked."""

    def __init__(self, path: str | Path, field: str, problem: str) -> None:
        self.path = str(path)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.path}: {field}: {problem}")


class NotARunDir(RunDirError):
    """The directory is missing, or holds no run directory (no manifest.json)."""


class ManifestError(RunDirError):
    """manifest.json is unreadable, or a field of it is missing or mistyped."""


class PartError(RunDirError):
    """A part or track file is unreadable, or lacks a column every row has."""


class RunDirExists(RunDirError):
    """The directory holds a batch already, and continuing it was not asked for."""


class PartsWithoutManifest(RunDirError):
    """The directory holds parts but no manifest.json: not a batch this store wrote."""


class RunDirUnwritable(RunDirError):
    """The directory (or a file in it) cannot be created or written."""


class StoreFull(RunDirUnwritable):
    """The file system holding the directory has no space left (or the user's quota is
    used up): the batch stops, keeping what is stored whole, and resumes once space is freed.
    Raised in a worker, it reaches the driver as itself (it pickles)."""

    def __reduce__(self) -> tuple[type[StoreFull], tuple[str, str, str]]:
        return (type(self), (self.path, self.field, self.problem))


class ForeignRunDir(RunDirError):
    """The directory was written by another command (manifest.json's kind)."""

    def __init__(self, path: str | Path, written_by: str, wanted: str) -> None:
        self.written_by = written_by
        self.wanted = wanted
        super().__init__(path, "kind", f"holds the output of {written_by!r}, not of {wanted!r}")


class SpecMismatch(RunDirError):
    """A resumed batch asks for another spec than the one its manifest stores."""

    def __init__(self, path: str | Path, field: str, stored: object, wanted: object) -> None:
        self.stored = stored
        self.wanted = wanted
        super().__init__(path, field, f"stored {stored!r}, asked for {wanted!r}")


class DuplicateRuns(RunDirError):
    """The parts hold one run (an encounter under one equipage) more than once."""


@dataclass(frozen=True)
class LockHolder:
    """Who holds (or last held) a run directory's lock."""

    pid: int
    host: str
    started_utc: str
    command: str

    def describe(self) -> str:
        return f"pid {self.pid} on {self.host}, since {self.started_utc}: {self.command}"


class RunDirLocked(RunDirError):
    """Another process writes the directory now (it holds the lock)."""

    def __init__(self, path: str | Path, holder: LockHolder | None) -> None:
        self.holder = holder
        who = holder.describe() if holder is not None else "another process (not yet recorded)"
        super().__init__(path, "lock", f"in use by {who}")


class StoreURLError(RunDirError):
    """--out names no store that can be opened: a malformed URL, an unknown protocol, one
    whose package is not installed, or credentials written into the URL."""


class StoreUnreachable(RunDirError):
    """The store named by a URL does not answer (endpoint down, bucket refused, no access, a
    fault that outlasts the retries: `reports.rundir.files.S3_ATTEMPTS`). Raised in a worker, it
    reaches the driver as itself (it pickles)."""

    def __reduce__(self) -> tuple[type[StoreUnreachable], tuple[str, str, str]]:
        return (type(self), (self.path, self.field, self.problem))


class LockLost(RunDirError):
    """Another process took over the run directory's lock: this writer must not commit."""
