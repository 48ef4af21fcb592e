"""Cleaning a run directory of what an interrupted write leaves, without pandas or pyarrow (so
that a command can clean its folder before it starts flying); reports.rundir.parts re-exports
these."""

from __future__ import annotations

import os
from pathlib import Path

from reports.rundir.commits import commit_name, commits
from reports.rundir.files import COMMITS, PARTS, TMP_PREFIX, TRACKS, Location, Where


def part_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / PARTS).glob("part-*.parquet"))


def track_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / TRACKS).glob("part-*.parquet"))


def clean(run_dir: Where) -> None:
    """Delete what an interrupted write leaves: temporary files, tracks without their part
    (object store: parts and tracks without their commit record). Only the lock holder may
    call it."""
    loc = Location.of(run_dir)
    if loc.remote:
        records = {c.part for c in commits(loc)}
        parts = set(loc.listing(PARTS))
        for name in sorted(records - parts):  # a record without its part
            loc.delete(COMMITS, commit_name(name))
        for kind in (PARTS, TRACKS):
            for name in loc.listing(kind):
                if name not in records or name not in parts:
                    loc.delete(kind, name)
        return
    root = loc.local()
    for folder in (root, root / PARTS, root / TRACKS, root / COMMITS):
        if folder.is_dir():
            for tmp in folder.glob(f"{TMP_PREFIX}*"):
                tmp.unlink()
    parts = {p.name for p in part_files(root)}
    for track in track_files(root):
        if track.name not in parts:
            track.unlink()
    if (root / COMMITS).is_dir():
        for record in (root / COMMITS).glob("part-*.json"):
            if record.name.removesuffix(".json") + ".parquet" not in parts:
                record.unlink()
