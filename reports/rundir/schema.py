"""The rows and tracks of a run directory: their columns, in order, each row column with its
dtype, and the one conversion to them (`as_dtype`), which every writer and reader applies."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

# The result row of one encounter under one equipage, in order, with its dtype. A failed
# run's nmac / lowc / n_nmac_intruders are <NA> (not measured), never False.
ROW_COLUMNS: dict[str, str] = {
    "encounter_id": "string",
    "equipage": "string",
    "batch_index": "Int64",
    "seed": "Int64",
    "status": "string",
    "error": "string",
    "nmac": "boolean",
    "lowc": "boolean",
    "n_nmac_intruders": "Int64",
    "min_horizontal_m": "float64",
    "vertical_at_min_m": "float64",
    "t_min_s": "float64",
    "worst_intruder": "string",
    "path_length_m": "float64",
    "nominal_path_length_m": "float64",
    "path_ratio": "float64",
    "extra_path_m": "float64",
    "max_deviation_m": "float64",
    "time_lost_s": "float64",
    "mission_complete": "boolean",
    "planner_cycles": "Int64",
    "unresolved_cycles": "Int64",
    "avoid_time_s": "float64",
    "latency_p50_ms": "float64",
    "latency_p99_ms": "float64",
    "latency_max_ms": "float64",
    "wall_time_s": "float64",
    "sim_time_s": "float64",
    "geom_t_cpa_s": "float64",
    "geom_hmd_m": "float64",
    "geom_vmd_m": "float64",
    "geom_approach_deg": "float64",
    "intruder_class": "string",
    "geom_vertical": "string",
    "n_intruders": "Int64",
    "weight": "float64",
}
REQUIRED_COLUMNS = ("encounter_id", "equipage", "status")
# The rows' equipage of the unequipped runs: what every ratio and paired cost is against.
BASELINE = "none"
# One run: an encounter (by its index, and by its id) under one equipage.
RUN_KEYS = (("batch_index", "equipage"), ("encounter_id", "equipage"))
SORT_KEYS = ["batch_index", "equipage"]
TRACK_COLUMNS = (
    "batch_index",
    "encounter_id",
    "equipage",
    "t_s",
    "object",
    "north_m",
    "east_m",
    "down_m",
)
TRACK_SORT_KEYS = ("batch_index", "equipage", "object", "t_s")
# The object of track rows that hold avoidance waypoints (t_s: the planning cycle's time).
WAYPOINT_OBJECT = "avoidance waypoint"
DTYPE_ORDER = ("boolean", "Int64", "float64", "string")


def as_dtype(values: pd.Series, dtype: str) -> pd.Series:
    """A column converted to a row column's dtype: numbers coerced (not a number: <NA>),
    nullable bool and int, strings."""
    if dtype == "float64":
        return pd.Series(pd.to_numeric(values, errors="coerce")).astype("float64")
    if dtype == "Int64":
        return pd.Series(pd.to_numeric(values, errors="coerce")).astype("Int64")
    if dtype == "boolean":
        return pd.Series(values).astype("boolean")
    return pd.Series(values).astype("string")


def normalize_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """Every row column present with its dtype (nullable bool/int, float, string), so a part of
    failure rows only and a part of ok rows have one schema; other columns left alone.

    Applied where rows are made (the runner's chunks), where they are stored (`write_part`,
    for any caller) and where they are read (`read_parts`: a part written before a column
    existed reads with it, <NA>); idempotent."""
    out = frame.copy()
    for dtype in DTYPE_ORDER:  # missing columns are added dtype by dtype, in ROW_COLUMNS order
        for col in (c for c, d in ROW_COLUMNS.items() if d == dtype):
            if col not in out:
                out[col] = pd.NA
            out[col] = as_dtype(out[col], dtype)
    return out


def typed_frame(frame: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """These columns of a frame of rows, each in its ROW_COLUMNS dtype (missing: <NA>), as
    `normalize_rows` converts them; a column of its dtype already is kept as it is."""
    n = len(frame)
    out = {}
    for col in columns:
        given = frame[col].reset_index(drop=True) if col in frame else None
        dtype = ROW_COLUMNS.get(col)
        if given is None:
            given = pd.Series([pd.NA] * n, dtype=object)
            out[col] = as_dtype(given, dtype) if dtype else given
        elif dtype is None or str(given.dtype) == dtype:
            out[col] = given
        else:
            out[col] = as_dtype(given, dtype)
    return pd.DataFrame(out, index=pd.RangeIndex(n))


def empty_rows() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=d) for c, d in ROW_COLUMNS.items()})


def empty_tracks() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=object) for c in TRACK_COLUMNS})
