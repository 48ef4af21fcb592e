"""The run store: a batch's run directory (`harness.batch.rundir`) opened by its one writer.

`RunStore.open` takes the directory's lock for the whole batch, so a second writer is refused
(`RunDirLocked`) and the parts never hold an encounter twice. Resuming reads the stored
``batch_index`` values, deletes what an interrupted write left (temporary files, tracks without
their part) and flies the rest; a resume that asks for another spec than the stored one is
refused, naming the first field that differs (`SpecMismatch`). `RunStore(path)` alone reads.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import pandas as pd

from harness.batch import rundir
from harness.batch.errors import (
    LockHolder,
    PartsWithoutManifest,
    RunDirExists,
    RunDirUnwritable,
    SpecMismatch,
)
from harness.batch.rundir import MANIFEST, Manifest, RunDirLock, normalize_rows

__all__ = ["RunStore", "normalize_rows"]


def _first_difference(stored: Any, wanted: Any, path: str = "spec") -> str | None:
    """Dotted path of the first field where two JSON values differ, or None."""
    if isinstance(stored, dict) and isinstance(wanted, dict):
        for key in sorted(set(stored) | set(wanted)):
            if key not in stored or key not in wanted:
                return f"{path}.{key}"
            diff = _first_difference(stored[key], wanted[key], f"{path}.{key}")
            if diff:
                return diff
        return None
    if isinstance(stored, list) and isinstance(wanted, list) and len(stored) == len(wanted):
        for i, (a, b) in enumerate(zip(stored, wanted, strict=True)):
            diff = _first_difference(a, b, f"{path}[{i}]")
            if diff:
                return diff
        return None
    return None if stored == wanted else path


def _lookup(value: Any, dotted: str) -> Any:
    for part in dotted.replace("[", ".").replace("]", "").split(".")[1:]:
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            return None
    return value


def _json(value: Any) -> Any:
    return json.loads(json.dumps(value, allow_nan=False))  # tuples -> lists, as stored


class RunStore:
    """A batch's run directory (see the module docstring). Opened with `open`, it holds the
    directory's lock until `close` (or the end of a with block)."""

    def __init__(self, run_dir: Path | str) -> None:
        self.run_dir = Path(run_dir)
        self.parts_dir = self.run_dir / rundir.PARTS
        self.tracks_dir = self.run_dir / rundir.TRACKS
        self.manifest_path = self.run_dir / MANIFEST
        self._lock: RunDirLock | None = None

    # ---- opening -------------------------------------------------------------------------
    @classmethod
    def open(cls, run_dir: Path | str, manifest: Manifest, resume: bool) -> RunStore:
        """Lock the run dir and create it (or, with resume, reopen one holding the same spec).

        The manifest is written on creation; a resume appends its command to the stored one's
        resumes. Refuses a directory another command wrote (`ForeignRunDir`), one that holds a
        batch when resume is not asked (`RunDirExists`), one locked by another process
        (`RunDirLocked`) and one it cannot write (`RunDirUnwritable`).
        """
        store = cls(run_dir)
        try:
            store.run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirUnwritable(store.run_dir, "run directory", str(exc)) from None
        store._check(manifest, resume)  # a refusal leaves the directory as it was, lock file too
        lock = rundir.claim(store.run_dir, manifest.kind, manifest.command)
        try:
            store._write(manifest, store._check(manifest, resume))
        except BaseException:
            lock.release()
            raise
        store._lock = lock
        return store

    def _check(self, manifest: Manifest, resume: bool) -> Manifest | None:
        """Refuse what cannot be opened as asked; the stored manifest of a batch to resume."""
        rundir.refuse_foreign(self.run_dir, manifest.kind)
        if not self.manifest_path.exists():
            if rundir.part_files(self.run_dir):
                raise PartsWithoutManifest(self.run_dir, MANIFEST, "parts but no manifest.json")
            return None
        if not resume:
            raise RunDirExists(self.manifest_path, "manifest", "holds a batch already")
        stored = self.read_manifest()
        want = _json(manifest.spec.to_dict())
        have = _json(stored.spec.to_dict())
        diff = _first_difference(have, want)
        if diff:
            raise SpecMismatch(self.manifest_path, diff, _lookup(have, diff), _lookup(want, diff))
        rundir.stored_indices(self.run_dir)  # parts holding an encounter twice: DuplicateRuns
        return stored

    def _write(self, manifest: Manifest, stored: Manifest | None) -> None:
        """Under the lock: clean up, then write the manifest (or append this resume)."""
        try:
            self.parts_dir.mkdir(parents=True, exist_ok=True)
            self.tracks_dir.mkdir(parents=True, exist_ok=True)
            rundir.clean(self.run_dir)
            if stored is None:
                rundir.write_json(self.manifest_path, manifest.to_dict())
            else:
                resumed = stored.resumed(manifest.command, manifest.time)
                rundir.write_json(self.manifest_path, resumed.to_dict())
        except OSError as exc:
            raise RunDirUnwritable(self.run_dir, "run directory", str(exc)) from None

    def close(self) -> None:
        """Release the directory's lock."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def took_over(self) -> LockHolder | None:
        """The holder a killed process left in the lock file, taken over on opening."""
        return self._lock.stale if self._lock is not None else None

    def read_manifest(self) -> Manifest:
        return rundir.read_manifest(self.run_dir)

    # ---- parts ---------------------------------------------------------------------------
    def part_files(self) -> list[Path]:
        return rundir.part_files(self.run_dir)

    def stored_indices(self) -> set[int]:
        """batch_index values of every stored encounter."""
        return rundir.stored_indices(self.run_dir)

    def write_part(self, indices: Iterable[int], rows: pd.DataFrame, tracks: pd.DataFrame) -> Path:
        """Store one chunk: its tracks, then its rows (the part is the commit)."""
        return rundir.write_part(self.run_dir, indices, rows, tracks)

    def read_rows(self) -> pd.DataFrame:
        """Every stored row, sorted by (batch_index, equipage)."""
        return rundir.read_parts(self.run_dir)

    def read_tracks(self) -> pd.DataFrame:
        return rundir.read_tracks(self.run_dir)

