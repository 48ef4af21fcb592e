"""Commit records (commits/part-I-J.json): on an object store a part counts only once its
record exists, and the part too (the package's docstring). A record carries the sha256 of the
part's bytes and of its tracks', which `reports.rundir.checks` compares with what is stored; a
local folder has them too (written before the part, so that every part has one), except one
written before records carried checksums, which reads as before, unchecked."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from reports.rundir.errors import PartError
from reports.rundir.files import COMMITS, PARTS, Location, Where


def commit_name(part: str) -> str:
    return part.removesuffix(".parquet") + ".json"


@dataclass(frozen=True)
class Commit:
    """An object store's commit record of one part: the part counts once this exists.

    indices: the batch_index values it holds; rows: its row count; nmac: NMACs per equipage
    (the progress of a resumed batch, without reading the parts); writer: the lock token of
    the batch that wrote it; mtime: when the record was stored (s since the epoch); sha256,
    tracks_sha256: the hex digests of the part's and its tracks' bytes ("": a record written
    before records carried them)."""

    part: str
    indices: tuple[int, ...]
    rows: int
    nmac: dict[str, int]
    writer: str
    mtime: float = 0.0
    sha256: str = ""
    tracks_sha256: str = ""

    def to_dict(self) -> dict[str, Any]:
        value: dict[str, Any] = {
            "part": self.part,
            "indices": list(self.indices),
            "rows": self.rows,
            "nmac": dict(self.nmac),
            "writer": self.writer,
        }
        if self.sha256:
            value |= {"sha256": self.sha256, "tracks_sha256": self.tracks_sha256}
        return value


def commit_of(loc: Location, name: str, raw: bytes, mtime: float) -> Commit:
    where = loc.child(COMMITS, name)
    try:
        value = json.loads(raw.decode("utf-8"))
        commit = Commit(
            str(value["part"]),
            tuple(int(i) for i in value["indices"]),
            int(value["rows"]),
            {str(k): int(v) for k, v in value["nmac"].items()},
            str(value["writer"]),
            mtime,
            str(value.get("sha256", "")),
            str(value.get("tracks_sha256", "")),
        )
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise PartError(where, "commit record", f"unreadable: {exc!r}") from None
    if commit_name(commit.part) != name or not commit.indices:
        raise PartError(where, "part", f"names {commit.part!r}, not this record's part")
    return commit


def commits(where: Where) -> list[Commit]:
    """The commit records of an object store's run directory, by part name."""
    loc = Location.of(where)
    listed = {n: i for n, i in loc.listing(COMMITS).items() if n.startswith("part-")}
    if not listed:
        return []
    names = sorted(listed)
    raw = loc._call(COMMITS, loc.fs.cat, [loc.key(COMMITS, n) for n in names])
    out = []
    for name in names:
        modified: Any = listed[name].get("LastModified") or listed[name].get("mtime") or 0
        mtime = modified.timestamp() if hasattr(modified, "timestamp") else float(modified)
        out.append(commit_of(loc, name, raw[loc.key(COMMITS, name)], mtime))
    return out


def valid_commits(where: Where) -> list[Commit]:
    """The commit records whose part exists. A record without its part is what a worker of a
    killed batch leaves when it commits after the next lock holder cleaned up: it counts not."""
    loc = Location.of(where)
    records = commits(loc)
    if not records:
        return []
    parts = loc.listing(PARTS)
    return [c for c in records if c.part in parts]


def committed(where: Where, part: str) -> bool:
    """Whether a part of this name is stored (on an object store: its commit record and the
    part exist)."""
    loc = Location.of(where)
    if loc.remote:
        return loc.exists(COMMITS, commit_name(part)) and loc.exists(PARTS, part)
    return (loc.local() / PARTS / part).exists()
