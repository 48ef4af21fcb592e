"""The rows the statistics read, a few columns at a time: a DataFrame or a run directory's parts.

`rows_of(x)` gives a `Rows`: `keys` (encounter_id, equipage, batch_index, status: whichever the
rows have) and `frame(columns)`, the keys with these columns (those the rows have) in one fixed
row order. A DataFrame is its own rows, in its order; a run directory's parts are read through
`reports.rundir.scan.PartScan`, a projection at a time, never the whole table. Every call of
`frame` on one `Rows` gives the rows in the same order, so a mask over `keys` selects the same
rows of every later projection.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import pandas as pd

from reports.rundir.scan import KEY_COLUMNS, PartScan


class Rows(Protocol):
    """What `reports.stats` and `reports.tables` read (the module docstring)."""

    @property
    def keys(self) -> pd.DataFrame: ...

    def frame(self, columns: Sequence[str] = ()) -> pd.DataFrame: ...


class FrameRows:
    """A DataFrame of rows as `Rows`: projections of it, in its own order and index."""

    def __init__(self, frame: pd.DataFrame) -> None:
        self._frame = frame
        self.keys = frame[[c for c in KEY_COLUMNS if c in frame]]

    def frame(self, columns: Sequence[str] = ()) -> pd.DataFrame:
        picked = list(dict.fromkeys([*self.keys.columns, *columns]))
        return self._frame[[c for c in picked if c in self._frame]]


def rows_of(rows: pd.DataFrame | Rows) -> Rows:
    """The rows of a DataFrame, or the given Rows (a PartScan) themselves."""
    return FrameRows(rows) if isinstance(rows, pd.DataFrame) else rows


__all__ = ["FrameRows", "PartScan", "Rows", "rows_of"]
