"""The parts of a run directory: a chunk's rows and tracks written (tracks first, then rows,
then, on an object store, the commit record), read back, and what an interrupted write left
cleaned up."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow.parquet as pq

# moved (no pandas needed to clean a folder), re-exported
from reports.rundir.cleanup import clean as clean
from reports.rundir.cleanup import part_files as part_files
from reports.rundir.cleanup import track_files as track_files
from reports.rundir.commits import Commit, commit_name, commit_of, committed, valid_commits
from reports.rundir.errors import DuplicateRuns, PartError, StoreUnreachable
from reports.rundir.files import (
    COMMITS,
    PARTS,
    TRACKS,
    Location,
    Where,
    json_text,
    parquet_bytes,
    write_atomic,
)
from reports.rundir.locks import check_holder
from reports.rundir.schema import (
    REQUIRED_COLUMNS,
    RUN_KEYS,
    SORT_KEYS,
    TRACK_SORT_KEYS,
    empty_rows,
    empty_tracks,
    normalize_rows,
)


def part_name(indices: Iterable[int]) -> str:
    idx = sorted(indices)
    return f"part-{idx[0]:08d}-{idx[-1]:08d}.parquet"


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def nmac_by_equipage(rows: pd.DataFrame) -> dict[str, int]:
    """NMACs per equipage: the one count the commit records, the run store and the progress
    bar share. A failed run's flag is <NA> (not measured): it adds nothing, and is no "no NMAC"."""
    if rows.empty or "nmac" not in rows:
        return {}
    flags = rows["nmac"].astype("boolean").fillna(False).astype(bool)
    return {str(k): int(v) for k, v in flags.groupby(rows["equipage"].astype(str)).sum().items()}


def write_part(
    run_dir: Where,
    indices: Iterable[int],
    rows: pd.DataFrame,
    tracks: pd.DataFrame,
    writer: str | None = None,
) -> str:
    """Store one chunk: its tracks, then its rows, then (object store) its commit record.

    writer: the lock token of the batch this is part of; when given, the part is committed
    only while that batch still holds the lock (`LockLost` otherwise: a process whose driver
    was killed and replaced commits nothing). Returns the part's name."""
    loc = Location.of(run_dir)
    idx = sorted(indices)
    name = part_name(idx)
    if committed(loc, name):
        raise RuntimeError(
            f"{loc.child(PARTS, name)} exists: encounters {idx[0]}..{idx[-1]} stored twice"
        )
    rows = normalize_rows(rows)
    track_bytes, part_bytes = parquet_bytes(tracks), parquet_bytes(rows)
    record = json_text(
        Commit(
            name,
            tuple(idx),
            len(rows),
            nmac_by_equipage(rows),
            writer or "",
            sha256=sha256(part_bytes),
            tracks_sha256=sha256(track_bytes),
        ).to_dict()
    )
    if not loc.remote:
        # Tracks, record, part: a part stored has its record (one left without its part,
        # clean() removes).
        root = loc.local()
        write_atomic(root / TRACKS / name, track_bytes)
        if writer is not None:
            check_holder(loc, writer)
        (root / COMMITS).mkdir(exist_ok=True)
        write_atomic(root / COMMITS / commit_name(name), record)
        write_atomic(root / PARTS / name, part_bytes)
        return name
    # Checked before every object: a writer whose batch hung and lost its lock (or hung
    # long enough that it may) overwrites none of the next holder's objects.
    for data, folder in ((track_bytes, TRACKS), (part_bytes, PARTS)):
        if writer is not None:
            check_holder(loc, writer)
        loc.write(data, folder, name)
    if writer is not None:
        check_holder(loc, writer)
    try:
        loc.write(record, COMMITS, commit_name(name), create=True)
    except FileExistsError:
        found = loc.read(COMMITS, commit_name(name))
        if found == record.encode("utf-8"):
            # This very record: the create reached the store but its answer was lost (a reset
            # connection), and the retry met it. The part is committed, once.
            return name
        # A record this writer did not make: one left without its part (above), or one that a
        # worker of a killed batch made just now for the part this holder wrote. Either way
        # the part is this writer's: its record replaces the other.
        other = commit_of(loc, commit_name(name), found, 0.0)
        if writer is None or other.writer == writer:
            raise RuntimeError(
                f"{loc.child(COMMITS, commit_name(name))} exists: encounters "
                f"{idx[0]}..{idx[-1]} stored twice"
            ) from None
        loc.write(record, COMMITS, commit_name(name))
    return name


def _read(path: Path | str, loc: Location | None = None, **kwargs: Any) -> pd.DataFrame:
    shown = loc.child(*str(path).rsplit("/", 2)[-2:]) if loc is not None else str(path)
    try:
        if loc is not None:
            loc.fs.invalidate_cache(str(path))
            return pd.read_parquet(path, filesystem=loc.fs, **kwargs)
        return pd.read_parquet(path, **kwargs)
    except StoreUnreachable:
        raise
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise PartError(shown, "parquet", f"unreadable: {exc}") from None


def _refuse_duplicates(run_dir: Path | str, frames: Sequence[tuple[str, pd.DataFrame]]) -> None:
    """DuplicateRuns naming the first run two parts (or one part) hold twice."""
    for key in RUN_KEYS:
        keyed = [f[list(key)].assign(_part=p) for p, f in frames if set(key) <= set(f)]
        if not keyed:
            continue
        keys = pd.concat(keyed, ignore_index=True)
        twice = keys[keys.duplicated(list(key), keep=False)]
        if twice.empty:
            continue
        first = twice.sort_values([*key, "_part"], kind="stable")
        value = first.iloc[0]
        same = (first[key[0]] == value[key[0]]) & (first[key[1]] == value[key[1]])
        where = sorted(set(first.loc[same, "_part"]))
        label = " ".join(f"{k} {value[k]}" for k in key)
        raise DuplicateRuns(
            run_dir, ", ".join(key), f"{label} is stored twice (in {', '.join(where)})"
        )


def stored_parts(where: Where) -> list[str]:
    """The names of the stored parts (on an object store: the committed ones), sorted."""
    loc = Location.of(where)
    if loc.remote:
        return [c.part for c in valid_commits(loc)]
    return [p.name for p in part_files(loc.local())]


def _part_frame(loc: Location, folder: str, name: str, **kwargs: Any) -> pd.DataFrame:
    if loc.remote:
        return _read(loc.key(folder, name), loc, **kwargs)
    return _read(loc.local() / folder / name, **kwargs)


def read_parts(run_dir: Where, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """Every stored row, normalized, sorted by (batch_index, equipage); refuses a run stored
    twice and a part without the columns every row has. columns: read only these (and the
    keys), for readers that need a few."""
    loc = Location.of(run_dir)
    wanted = None
    if columns is not None:
        wanted = list(dict.fromkeys([*REQUIRED_COLUMNS, "batch_index", *columns]))
    frames = []

    def read(name: str) -> pd.DataFrame:
        return _part_frame(loc, PARTS, name, columns=_present(loc, PARTS, name, wanted))

    names = stored_parts(loc)
    for name, frame in zip(names, _each(loc, read, names), strict=True):
        for col in REQUIRED_COLUMNS:
            if col not in frame:
                raise PartError(loc.child(PARTS, name), col, "column missing from the part")
        frames.append((name, frame))
    frames = [(p, f) for p, f in frames if not f.empty]
    if not frames:
        empty = empty_rows()
        return empty if wanted is None else empty[[c for c in empty if c in wanted]]
    _refuse_duplicates(loc.child(PARTS), frames)
    rows = normalize_rows(pd.concat([f for _, f in frames], ignore_index=True))
    if wanted is not None:
        rows = rows[[c for c in rows if c in wanted]]
    return rows.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


def _present(loc: Location, folder: str, name: str, wanted: list[str] | None) -> list[str] | None:
    """Of the wanted columns, those the part has (all of them: None)."""
    if wanted is None:
        return None
    path: Any = loc.key(folder, name) if loc.remote else loc.local() / folder / name
    if loc.remote:
        loc.fs.invalidate_cache(path)
    try:
        names = pq.read_schema(path, filesystem=loc.fs).names
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise PartError(loc.child(folder, name), "parquet", f"unreadable: {exc}") from None
    return [c for c in wanted if c in names]


def _indices(part: Path) -> set[int]:
    try:
        col = pq.read_table(part, columns=["batch_index"]).column("batch_index")
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise PartError(part, "batch_index", f"unreadable: {exc}") from None
    return {int(i) for i in col.to_pylist()}


def stored_indices(run_dir: Where) -> set[int]:
    """batch_index values of every stored encounter (refuses one stored in two parts)."""
    loc = Location.of(run_dir)
    if loc.remote:
        held = [(c.part, set(c.indices)) for c in valid_commits(loc)]
    else:
        held = [(p.name, _indices(p)) for p in part_files(loc.local())]
    done: set[int] = set()
    for k, (name, here) in enumerate(held):
        again = here & done
        if again:
            index = min(again)
            earlier = next(p for p, i in held[:k] if index in i)
            raise DuplicateRuns(
                loc.child(PARTS),
                "batch_index",
                f"encounter {index} is stored twice (in {earlier}, {name})",
            )
        done |= here
    return done


def stored_nmac(run_dir: Where) -> dict[str, int]:
    """NMACs stored so far per equipage (an object store's from its commit records)."""
    loc = Location.of(run_dir)
    counts: dict[str, int] = {}
    if loc.remote:
        for c in valid_commits(loc):
            for eq, k in c.nmac.items():
                counts[eq] = counts.get(eq, 0) + k
        return counts
    return nmac_by_equipage(read_parts(loc, columns=["nmac"]))


def last_commit_time(run_dir: Where) -> float | None:
    """When the last part was stored (s since the epoch), None when none is."""
    loc = Location.of(run_dir)
    if loc.remote:
        times = [c.mtime for c in valid_commits(loc)]
    else:
        times = [p.stat().st_mtime for p in part_files(loc.local())]
    return max(times) if times else None


READ_THREADS = 8  # parts of an object store read at once (each read waits on the network)


def _each(loc: Location, read: Any, names: list[str]) -> list[pd.DataFrame]:
    """read(name) of every part, in order; an object store's several at a time."""
    if not loc.remote or len(names) < 2:
        return [read(n) for n in names]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(min(READ_THREADS, len(names))) as pool:
        return list(pool.map(read, names))


def span(part: str) -> tuple[int, int] | None:
    """The first and last batch_index a part's name gives (part-I-J.parquet)."""
    pieces = part.removesuffix(".parquet").split("-")
    if len(pieces) != 3 or not (pieces[1].isdigit() and pieces[2].isdigit()):
        return None
    return int(pieces[1]), int(pieces[2])


def _may_hold(part: str, indices: Sequence[int] | None) -> bool:
    held = span(part)
    return indices is None or held is None or any(held[0] <= i <= held[1] for i in indices)


def read_tracks(
    run_dir: Where,
    encounter_ids: Sequence[str] | None = None,
    indices: Iterable[int] | None = None,
) -> pd.DataFrame:
    """The stored 1 Hz tracks (of these encounters only, if given), long format, sorted.

    indices: the batch_index values of those encounters, when known: only the parts whose
    range (part-I-J) holds one of them are opened, not every part of the batch."""
    if encounter_ids is not None and not encounter_ids:
        return empty_tracks()
    loc = Location.of(run_dir)
    wanted = None if indices is None else [int(i) for i in indices]
    frames = []

    def read(name: str) -> pd.DataFrame:
        if encounter_ids is None:
            return _part_frame(loc, TRACKS, name)
        if "encounter_id" not in (_present(loc, TRACKS, name, ["encounter_id"]) or ()):
            return empty_tracks()  # a chunk of failures only has no tracks
        return _part_frame(loc, TRACKS, name, filters=[("encounter_id", "in", list(encounter_ids))])

    frames = _each(loc, read, [n for n in stored_parts(loc) if _may_hold(n, wanted)])
    frames = [f for f in frames if not f.empty]
    if not frames:
        return empty_tracks()
    tracks = pd.concat(frames, ignore_index=True)
    keys = [k for k in TRACK_SORT_KEYS if k in tracks]
    return tracks.sort_values(keys, kind="stable").reset_index(drop=True)
