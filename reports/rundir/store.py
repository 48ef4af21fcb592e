"""The run store: a batch's run directory (`reports.rundir`) opened by its one writer.

`RunStore.open` takes the directory's lock for the whole batch, so a second writer is refused
(`RunDirLocked`) and the parts never hold an encounter twice. Resuming reads the stored
``batch_index`` values, deletes what an interrupted write left (temporary files, tracks without
their part) and flies the rest; a resume that asks for another spec than the stored one is
refused, naming the first field that differs (`SpecMismatch`). `RunStore(path)` alone reads.

The directory is a local folder or an object store's prefix (`files.Location`: a path or an
fsspec URL). Workers store their parts themselves through `target` (the location and the
lock's token, a few bytes to pickle); the driver writes the manifest and coordinates.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import pandas as pd

from reports.rundir.checks import check_parts
from reports.rundir.errors import (
    LockHolder,
    PartsWithoutManifest,
    RunDirExists,
    RunDirUnwritable,
    SpecMismatch,
)
from reports.rundir.files import MANIFEST, PARTS, TRACKS, Location, json_text, store_file
from reports.rundir.locks import Lock, claim
from reports.rundir.manifest import Manifest, has_manifest, read_manifest, refuse_foreign
from reports.rundir.parts import (
    clean,
    part_files,
    read_parts,
    read_tracks,
    stored_indices,
    stored_nmac,
    stored_parts,
    write_part,
)
from reports.rundir.scan import PartScan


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

    def __init__(self, run_dir: Path | str | Location) -> None:
        self.location = Location.of(run_dir)
        # The local folder (or, for an object store, its URL) as the readers name it.
        self.run_dir: Any = self.location.path if self.location.path is not None else self.location
        self._lock: Lock | None = None
        if self.location.path is not None:  # a local directory's folders, by path
            self.parts_dir = self.location.path / PARTS
            self.tracks_dir = self.location.path / TRACKS
            self.manifest_path = self.location.path / MANIFEST

    @property
    def remote(self) -> bool:
        return self.location.remote

    @property
    def token(self) -> str | None:
        """The lock's token while open: parts committed under it belong to this batch."""
        return self._lock.token if self._lock is not None else None

    # ---- opening -------------------------------------------------------------------------
    @classmethod
    def open(cls, run_dir: Path | str | Location, manifest: Manifest, resume: bool) -> RunStore:
        """Lock the run dir and create it (or, with resume, reopen one holding the same spec).

        The manifest is written on creation; a resume appends its command to the stored one's
        resumes. Refuses a directory another command wrote (`ForeignRunDir`), one that holds a
        batch when resume is not asked (`RunDirExists`), one locked by another process
        (`RunDirLocked`) and one it cannot write (`RunDirUnwritable`).
        """
        store = cls(run_dir)
        if not store.remote:
            try:
                store.location.local().mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise RunDirUnwritable(store.run_dir, "run directory", str(exc)) from None
        store._check(manifest, resume)  # a refusal leaves the directory as it was, lock file too
        lock = claim(store.location, manifest.kind, manifest.command)
        try:
            store._write(manifest, store._check(manifest, resume))
        except BaseException:
            lock.release()
            raise
        store._lock = lock
        return store

    def _check(self, manifest: Manifest, resume: bool) -> Manifest | None:
        """Refuse what cannot be opened as asked; the stored manifest of a batch to resume."""
        loc = self.location
        refuse_foreign(loc, manifest.kind)
        manifest_path = loc.child(MANIFEST)
        if not has_manifest(loc):
            if stored_parts(loc):
                raise PartsWithoutManifest(loc.url, MANIFEST, "parts but no manifest.json")
            return None
        if not resume:
            raise RunDirExists(manifest_path, "manifest", "holds a batch already")
        stored = self.read_manifest()
        want = _json(manifest.spec.to_dict())
        have = _json(stored.spec.to_dict())
        diff = _first_difference(have, want)
        if diff:
            raise SpecMismatch(manifest_path, diff, _lookup(have, diff), _lookup(want, diff))
        check_parts(loc)  # a damaged part: DamagedPart, before any is read
        stored_indices(loc)  # parts holding an encounter twice: DuplicateRuns
        return stored

    def _write(self, manifest: Manifest, stored: Manifest | None) -> None:
        """Under the lock: clean up, then write the manifest (or append this resume)."""
        loc = self.location
        try:
            if not loc.remote:
                (loc.local() / PARTS).mkdir(parents=True, exist_ok=True)
                (loc.local() / TRACKS).mkdir(parents=True, exist_ok=True)
            clean(loc)
            written = (
                manifest if stored is None else stored.resumed(manifest.command, manifest.time)
            )
            store_file(loc, MANIFEST, json_text(written.to_dict()))
        except OSError as exc:
            raise RunDirUnwritable(self.run_dir, "run directory", str(exc)) from None

    def clean(self) -> None:
        """Delete what stopped writers left half-written (temporary files, tracks without
        their part): call it only once those writers are gone."""
        clean(self.location)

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
        return read_manifest(self.location)

    # ---- parts ---------------------------------------------------------------------------
    def part_files(self) -> list[Path]:
        """The part files of a local directory."""
        return part_files(self.location.local())

    def stored_parts(self) -> list[str]:
        """The names of the stored (committed) parts."""
        return stored_parts(self.location)

    def stored_indices(self) -> set[int]:
        """batch_index values of every stored encounter."""
        return stored_indices(self.location)

    def stored_nmac(self) -> dict[str, int]:
        """NMACs stored so far per equipage."""
        return stored_nmac(self.location)

    def write_part(self, indices: Iterable[int], rows: pd.DataFrame, tracks: pd.DataFrame) -> str:
        """Store one chunk: its tracks, then its rows (then its commit record, on an object
        store), committed only while this store holds the lock; the part's name."""
        return write_part(self.location, indices, rows, tracks, writer=self.token)

    def read_rows(self) -> pd.DataFrame:
        """Every stored row, sorted by (batch_index, equipage)."""
        return read_parts(self.location)

    def scan(self) -> PartScan:
        """The stored rows read a few columns at a time (`scan.PartScan`): the
        same committed parts as read_rows, never the whole table."""
        return PartScan(self.location)

    def read_tracks(self) -> pd.DataFrame:
        return read_tracks(self.location)
