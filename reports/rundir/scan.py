"""A batch's rows read a few columns at a time from the committed parts' Parquet files.

`PartScan(run_dir)` lists the parts that count (`stored_parts`: on an object store, those
with their commit record) and reads each through a `pyarrow.parquet.ParquetFile` of its own,
only the columns asked (a pyarrow dataset of one file cost three times as much a read, in its
discovery and scanner; an object store's parts are first copied, once, into a temporary folder:
the many projections then read local files, not the network again). Nothing holds the whole
table: opening reads the keys of every row once (`keys`: encounter_id, equipage, batch_index,
status), refusing a part without them and a run stored twice, as `parts.read_parts` does;
`frame(columns)` then reads only the columns asked for, part by part, in the keys' order
(batch_index, then equipage, as `read_parts` sorts); `batches(columns)` yields them a few parts
at a time for writers that stream. Each column has the dtype `schema.ROW_COLUMNS` gives it, so a
column read here equals the same column of `read_parts`. `system_memory()`: Arrow allocating
from the C allocator meanwhile (why: its docstring).
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from reports.rundir.errors import DuplicateRuns, PartError, StoreUnreachable
from reports.rundir.files import PARTS, Location, Where
from reports.rundir.parts import READ_THREADS, span, stored_parts
from reports.rundir.schema import REQUIRED_COLUMNS, RUN_KEYS, SORT_KEYS, typed_frame

KEY_COLUMNS = ("encounter_id", "equipage", "batch_index", "status")
CSV_ROWS = 1_024  # encounters.csv is written this many rows (or one part) at a time
# Arrow's types as the row columns' pandas dtypes (then typed_frame has nothing to convert).
_ARROW_DTYPES = {
    pa.large_string(): pd.StringDtype(),
    pa.string(): pd.StringDtype(),
    pa.bool_(): pd.BooleanDtype(),
    pa.int64(): pd.Int64Dtype(),
}


@contextlib.contextmanager
def system_memory() -> Iterator[None]:
    """Arrow's allocations from the C allocator (its system pool) while the block runs: the
    reads here and every arrow-backed pandas string column. Arrow's default pool (mimalloc)
    keeps what it frees for Arrow alone, so each projection's transient arrays stayed in the
    report's RSS (about 25 MB more at 10,000 encounters than at 1,000); what glibc keeps, the
    figures drawn next reuse."""
    previous = pa.default_memory_pool()
    pa.set_memory_pool(pa.system_memory_pool())
    try:
        yield
    finally:
        pa.set_memory_pool(previous)


class PartScan:
    """The committed parts of a run directory, read column by column (the module docstring).

    Raises reports.rundir.errors' PartError (a damaged part, one without a key column),
    DuplicateRuns (a run stored twice) and StoreUnreachable."""

    def __init__(self, run_dir: Where) -> None:
        loc = Location.of(run_dir)
        self.location = loc
        self.names = stored_parts(loc)
        if loc.remote:
            self._paths = self._spool()
        else:
            self._paths = [str(loc.local() / PARTS / n) for n in self.names]
        # Each part's column names (parts written alike share one tuple). No part's metadata
        # is kept open: a part's file is opened for each read and dropped after it.
        shared: dict[tuple[str, ...], tuple[str, ...]] = {}
        self._schemas = []
        tables = []
        for k in range(len(self.names)):  # one read a part: its column names and its keys
            dataset = self._dataset(k)
            names = tuple(dataset.schema_arrow.names)
            self._schemas.append(shared.setdefault(names, names))
            for col in REQUIRED_COLUMNS:
                if col not in names:
                    raise PartError(
                        loc.child(PARTS, self.names[k]), col, "column missing from the part"
                    )
            tables.append(self._table(k, list(KEY_COLUMNS), dataset))
        keys = self._frame_of(tables, list(KEY_COLUMNS))
        self._rows = [t.num_rows for t in tables]  # each part's
        part_of = np.repeat(np.arange(len(tables)), self._rows)
        self._refuse_duplicates(keys, part_of)
        # The order read_parts gives: the parts in name order, then sorted stably by the keys.
        self._order = np.asarray(
            keys.sort_values(SORT_KEYS, kind="stable").index.to_numpy(), dtype=np.int64
        )
        self.keys = keys.take(self._order).reset_index(drop=True)

    def _spool(self) -> list[str]:
        """An object store's committed parts copied once into a temporary folder (removed
        with the scan), each as it is read, several at a time: every projection after that
        reads a local file, not the network again. Memory holds one part's bytes a thread."""
        loc = self.location
        folder = Path(tempfile.mkdtemp(prefix="wellclear-scan-"))
        weakref.finalize(self, shutil.rmtree, folder, ignore_errors=True)

        def fetch(name: str) -> str:
            path = folder / name
            try:
                path.write_bytes(loc.read(PARTS, name))
            except FileNotFoundError:
                raise PartError(loc.child(PARTS, name), "part", "listed but gone") from None
            return str(path)

        if len(self.names) < 2:
            return [fetch(n) for n in self.names]
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(min(READ_THREADS, len(self.names))) as pool:
            return list(pool.map(fetch, self.names))

    def _refuse_duplicates(self, keys: pd.DataFrame, part_of: np.ndarray) -> None:
        """DuplicateRuns naming the first run stored twice (in one part or two), as
        parts.read_parts names it."""
        for key in RUN_KEYS:
            cols = list(key)
            twice = keys.duplicated(cols, keep=False).to_numpy(dtype=bool)
            if not twice.any():
                continue
            first = keys[twice].assign(_part=[self.names[k] for k in part_of[twice]])
            first = first.sort_values([*cols, "_part"], kind="stable")
            value = first.iloc[0]
            same = (first[cols[0]] == value[cols[0]]) & (first[cols[1]] == value[cols[1]])
            where = sorted(set(first.loc[same, "_part"]))
            label = " ".join(f"{k} {value[k]}" for k in cols)
            raise DuplicateRuns(
                self.location.child(PARTS),
                ", ".join(cols),
                f"{label} is stored twice (in {', '.join(where)})",
            )

    def _dataset(self, k: int) -> pq.ParquetFile:
        """Part k's Parquet file, opened (PartError when it cannot be read)."""
        try:
            return pq.ParquetFile(self._paths[k])
        except StoreUnreachable:
            raise
        except (OSError, pa.ArrowException) as exc:
            raise PartError(
                self.location.child(PARTS, self.names[k]), "parquet", f"unreadable: {exc}"
            ) from None

    @property
    def columns(self) -> list[str]:
        """Every column some part holds, in the order of their first appearance."""
        return list(dict.fromkeys(c for names in self._schemas for c in names))

    def __len__(self) -> int:
        return len(self.keys)

    def _table(self, k: int, columns: list[str], dataset: pq.ParquetFile | None = None) -> pa.Table:
        """Part k's rows, only these columns (those it holds), as stored."""
        present = [c for c in columns if c in self._schemas[k]]
        try:
            return (dataset or self._dataset(k)).read(columns=present, use_threads=False)
        except StoreUnreachable:
            raise
        except (OSError, pa.ArrowException) as exc:
            raise PartError(
                self.location.child(PARTS, self.names[k]), "parquet", f"unreadable: {exc}"
            ) from None

    def _part(self, k: int, columns: list[str]) -> pd.DataFrame:
        """Part k's rows, only these columns (typed), in its stored order."""
        return self._frame_of([self._table(k, columns)], columns)

    def _frame_of(self, tables: list[pa.Table], columns: list[str]) -> pd.DataFrame:
        """Parts' tables as one frame of these columns, each in its ROW_COLUMNS dtype: one
        conversion for them all, not one a part."""
        tables = [t for t in tables if t.num_rows] or tables[:1]
        if not tables:
            return typed_frame(pd.DataFrame(), columns)
        table = pa.concat_tables(tables, promote_options="permissive")
        return typed_frame(table.to_pandas(types_mapper=_ARROW_DTYPES.get), columns)

    def _tables(self, columns: list[str]) -> list[pa.Table]:
        """Each part's table of these columns, in part order."""
        return [self._table(k, columns) for k in range(len(self.names))]

    def _raw(self, columns: list[str]) -> Iterator[pd.DataFrame]:
        """Each part's rows of these columns, in part order."""
        for k in range(len(self.names)):
            yield self._part(k, columns)

    def frame(self, columns: Sequence[str] = ()) -> pd.DataFrame:
        """The keys and these columns of every row, in the keys' order."""
        wanted = [c for c in dict.fromkeys(columns) if c not in KEY_COLUMNS]
        if not wanted:
            return self.keys.copy()
        values = self._frame_of(self._tables(wanted), wanted)
        values = values.take(self._order).reset_index(drop=True)
        return pd.concat([self.keys, values], axis=1)

    def column(self, name: str) -> pd.Series:
        """One column of every row, in the keys' order."""
        return self.frame([name])[name]

    def batches(self, columns: Sequence[str] | None = None) -> Iterator[pd.DataFrame]:
        """The keys and these columns (all: None) of the rows, in groups sorted by
        (batch_index, equipage) that follow each other in that order: the parts whose index
        ranges overlap together, and consecutive parts together up to CSV_ROWS rows."""
        wanted = list(
            dict.fromkeys([*KEY_COLUMNS, *(self.columns if columns is None else columns)])
        )
        spans = [span(n) for n in self.names]
        if any(s is None for s in spans):
            groups = [list(range(len(self.names)))]  # names without ranges: one group
        else:
            groups = []
            end = -1
            for k in sorted(range(len(spans)), key=lambda j: (spans[j] or (0, 0))[0]):
                first, last = spans[k] or (0, 0)
                if groups and first <= end:
                    groups[-1].append(k)
                else:
                    groups.append([k])
                end = max(end, last)
        merged: list[list[int]] = []
        for group in groups:  # groups that follow each other, up to CSV_ROWS rows together
            if merged and sum(self._rows[k] for k in merged[-1] + group) <= CSV_ROWS:
                merged[-1] += group
            else:
                merged.append(list(group))
        for group in merged:
            rows = self._frame_of([self._table(k, wanted) for k in sorted(group)], wanted)
            if len(rows):
                yield rows.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)
