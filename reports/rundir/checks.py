"""Damaged parts: a stored part (or its tracks) whose bytes are not those its commit record's
sha256 names (truncated, bytes flipped), or whose tracks are missing. `--resume` and `report`
refuse a run directory holding one (`DamagedPart`, naming it); `wellclear repair` moves such
parts aside (`set_aside`: never deleted) so that a resume flies their encounters again.

A run directory written before records carried checksums reads as before: a part whose record
has none (object store), or that has no record (a local folder), is not checked."""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

from reports.rundir.commits import Commit, commit_name, commit_of, valid_commits
from reports.rundir.errors import PartError
from reports.rundir.files import COMMITS, PARTS, TRACKS, Location, Where
from reports.rundir.parts import part_files

DAMAGED = "damaged"  # the folder `set_aside` moves bad parts into


class DamagedPart(PartError):
    """A stored part, or its tracks, is not what its commit record says was stored."""


@dataclass(frozen=True)
class Damage:
    part: str
    problem: str


def _records(loc: Location) -> dict[str, Commit] | None:
    """The commit records by part name; None for a local folder written before them."""
    if loc.remote:
        return {c.part: c for c in valid_commits(loc)}
    folder = loc.local() / COMMITS
    if not folder.is_dir():
        return None
    records = {}
    for part in part_files(loc.local()):
        path = folder / commit_name(part.name)
        if path.is_file():
            records[part.name] = commit_of(loc, path.name, path.read_bytes(), 0.0)
    return records


def _bytes(loc: Location, folder: str, name: str) -> bytes | None:
    if loc.remote:
        return loc.read(folder, name) if loc.exists(folder, name) else None
    path = loc.local() / folder / name
    return path.read_bytes() if path.is_file() else None


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def damaged_parts(where: Where) -> list[Damage]:
    """Every stored part that is not as its commit record says, by name."""
    loc = Location.of(where)
    records = _records(loc)
    if records is None:
        return []
    names = [c for c in records] if loc.remote else [p.name for p in part_files(loc.local())]
    found = []
    for name in sorted(names):
        record = records.get(name)
        if record is None or not record.sha256:
            continue  # written before records carried checksums
        part = _bytes(loc, PARTS, name)
        if part is None or _digest(part) != record.sha256:
            size = "missing" if part is None else f"{len(part)} bytes"
            found.append(
                Damage(
                    name, f"truncated or altered ({size}; sha256 differs from its commit record's)"
                )
            )
            continue
        tracks = _bytes(loc, TRACKS, name)
        if tracks is None:
            found.append(Damage(name, f"its tracks ({TRACKS}/{name}) are missing"))
        elif _digest(tracks) != record.tracks_sha256:
            found.append(
                Damage(
                    name,
                    f"its tracks ({TRACKS}/{name}) are truncated or altered "
                    "(sha256 differs from its commit record's)",
                )
            )
    return found


def check_parts(where: Where) -> None:
    """DamagedPart naming the first damaged part, and how to repair it."""
    loc = Location.of(where)
    found = damaged_parts(loc)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise DamagedPart(
            loc.child(PARTS, found[0].part),
            "sha256",
            f"{found[0].problem}{more}; not read: `wellclear repair {loc.url}` "
            "moves it aside and flies its encounters again",
        )


def set_aside(where: Where, damage: list[Damage]) -> str:
    """Move the damaged parts, their tracks and records into damaged/<UTC time>/ (kept, not
    deleted); returns that folder. Only the lock holder may call it."""
    loc = Location.of(where)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    aside = f"{DAMAGED}/{stamp}"
    for d in damage:
        for folder, name in ((PARTS, d.part), (TRACKS, d.part), (COMMITS, commit_name(d.part))):
            if loc.remote:
                if loc.exists(folder, name):
                    loc.write(loc.read(folder, name), aside, folder, name)
                    loc.delete(folder, name)  # the copy above is kept
            else:
                source = loc.local() / folder / name
                if source.exists():
                    target = loc.local() / aside / folder / name
                    target.parent.mkdir(parents=True, exist_ok=True)
                    source.replace(target)
    return loc.child(*aside.split("/"))
