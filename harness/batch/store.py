"""The run directory of a batch: manifest.json, parts/*.parquet, tracks/*.parquet.

A part holds every equipage of its encounters, so a part is all-or-nothing: it is written to a
temporary name, fsynced and renamed (``os.replace``), and its tracks are written the same way
*before* it. An encounter is stored exactly when a part holding it exists; resuming reads the
stored ``batch_index`` values, deletes temporary files and tracks without a part, and flies the
rest. A resume into a directory whose manifest holds a different spec is refused.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow.parquet as pq

from encounters.errors import InputError

MANIFEST = "manifest.json"
FORMAT_VERSION = 1
TMP_PREFIX = ".tmp-"

# Result-row columns with a fixed dtype, so parts with and without failures concatenate alike.
# A failed run's nmac / lowc / n_nmac_intruders are <NA> (not measured), never False.
BOOL_COLUMNS = ("nmac", "lowc")
INT_COLUMNS = ("batch_index", "seed", "n_nmac_intruders", "planner_cycles", "n_intruders")
FLOAT_COLUMNS = (
    "min_horizontal_m", "vertical_at_min_m", "t_min_s", "path_length_m", "nominal_path_length_m",
    "path_ratio", "extra_path_m", "max_deviation_m", "time_lost_s", "avoid_time_s",
    "latency_p50_ms", "latency_p99_ms", "latency_max_ms", "wall_time_s", "sim_time_s",
    "geom_t_cpa_s", "geom_hmd_m", "geom_vmd_m", "geom_approach_deg", "weight",
)  # fmt: skip
STR_COLUMNS = (
    "encounter_id",
    "equipage",
    "status",
    "error",
    "worst_intruder",
    "intruder_class",
    "geom_vertical",
)
SORT_KEYS = ["batch_index", "equipage"]


def normalize_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """Every known column present with a fixed dtype (nullable bool/int, float, string), so a
    part of failure rows only and a part of ok rows have one schema; others left alone."""
    out = frame.copy()
    for col in (*BOOL_COLUMNS, *INT_COLUMNS, *FLOAT_COLUMNS, *STR_COLUMNS):
        if col not in out:
            out[col] = pd.NA
    for col in FLOAT_COLUMNS:
        out[col] = pd.to_numeric(out[col], errors="coerce").astype("float64")
    for col in BOOL_COLUMNS:
        out[col] = out[col].astype("boolean")
    for col in INT_COLUMNS:
        out[col] = pd.to_numeric(out[col], errors="coerce").astype("Int64")
    for col in STR_COLUMNS:
        out[col] = out[col].astype("string")
    return out


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Write bytes to path via a temporary name in the same folder, fsync, rename."""
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def write_parquet_atomic(path: Path, frame: pd.DataFrame) -> None:
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
    frame.to_parquet(tmp, index=False)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def json_bytes(value: Any) -> bytes:
    return (json.dumps(value, indent=2, allow_nan=False) + "\n").encode()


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


class RunStore:
    """A batch's run directory (see the module docstring for the layout and guarantees)."""

    def __init__(self, run_dir: Path | str) -> None:
        self.run_dir = Path(run_dir)
        self.parts_dir = self.run_dir / "parts"
        self.tracks_dir = self.run_dir / "tracks"
        self.manifest_path = self.run_dir / MANIFEST

    # ---- opening -------------------------------------------------------------------------
    @classmethod
    def open(cls, run_dir: Path | str, manifest: Mapping[str, Any], resume: bool) -> RunStore:
        """Create the run dir (or, with resume, reopen one holding the same spec).

        manifest must hold a JSON-able "spec"; it is written as manifest.json on creation.
        """
        store = cls(run_dir)
        manifest = json.loads(json.dumps(manifest, allow_nan=False))  # tuples -> lists
        if store.manifest_path.exists():
            if not resume:
                raise InputError(
                    str(store.manifest_path),
                    "--out",
                    "the directory already holds a batch; pass --resume to continue it, "
                    "or choose another --out",
                )
            stored = store.read_manifest()
            diff = _first_difference(stored.get("spec"), manifest["spec"])
            if diff:
                raise InputError(
                    str(store.manifest_path),
                    diff,
                    f"stored {_lookup(stored.get('spec'), diff)!r}, this command "
                    f"{_lookup(manifest['spec'], diff)!r}: resume needs the same spec",
                )
            store._clean()
            resumes = list(stored.get("resumes", []))
            resumes.append({"command": manifest.get("command"), "time": manifest.get("time")})
            stored["resumes"] = resumes
            write_atomic(store.manifest_path, json_bytes(stored))
            return store
        if store.parts_dir.exists() and any(store.parts_dir.glob("*.parquet")):
            raise InputError(str(store.run_dir), "--out", "holds parts but no manifest.json")
        store.parts_dir.mkdir(parents=True, exist_ok=True)
        store.tracks_dir.mkdir(parents=True, exist_ok=True)
        store._clean()
        write_atomic(store.manifest_path, json_bytes(manifest))
        return store

    def read_manifest(self) -> dict[str, Any]:
        try:
            value = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(str(self.manifest_path), "manifest", f"unreadable: {exc}") from None
        if not isinstance(value, dict) or "spec" not in value:
            raise InputError(str(self.manifest_path), "spec", "missing")
        return value

    def _clean(self) -> None:
        """Delete temporary files of an interrupted write and tracks without their part."""
        for folder in (self.parts_dir, self.tracks_dir):
            folder.mkdir(parents=True, exist_ok=True)
            for tmp in folder.glob(f"{TMP_PREFIX}*"):
                tmp.unlink()
        parts = {p.name for p in self.part_files()}
        for track in self.tracks_dir.glob("*.parquet"):
            if track.name not in parts:
                track.unlink()

    # ---- parts ---------------------------------------------------------------------------
    def part_files(self) -> list[Path]:
        return sorted(p for p in self.parts_dir.glob("part-*.parquet"))

    def stored_indices(self) -> set[int]:
        """batch_index values of every stored encounter."""
        done: set[int] = set()
        for part in self.part_files():
            col = pq.read_table(part, columns=["batch_index"]).column("batch_index")
            done.update(int(i) for i in col.to_pylist())
        return done

    def write_part(self, indices: Iterable[int], rows: pd.DataFrame, tracks: pd.DataFrame) -> Path:
        """Store one chunk: its tracks, then its rows (the part is the commit)."""
        idx = sorted(indices)
        name = f"part-{idx[0]:08d}-{idx[-1]:08d}.parquet"
        path = self.parts_dir / name
        if path.exists():
            raise RuntimeError(f"{path} exists: encounters {idx[0]}..{idx[-1]} stored twice")
        write_parquet_atomic(self.tracks_dir / name, tracks)
        write_parquet_atomic(path, normalize_rows(rows))
        return path

    def read_rows(self) -> pd.DataFrame:
        """Every stored row, sorted by (batch_index, equipage)."""
        frames = [pd.read_parquet(p) for p in self.part_files()]
        frames = [f for f in frames if not f.empty]
        if not frames:
            return pd.DataFrame(columns=[*SORT_KEYS, "encounter_id", "status", "nmac"])
        rows = normalize_rows(pd.concat(frames, ignore_index=True))
        return rows.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)

    def read_tracks(self) -> pd.DataFrame:
        frames = [pd.read_parquet(p) for p in sorted(self.tracks_dir.glob("part-*.parquet"))]
        frames = [f for f in frames if not f.empty]
        if not frames:
            return pd.DataFrame()
        tracks = pd.concat(frames, ignore_index=True)
        keys = [k for k in ("batch_index", "equipage", "object", "t_s") if k in tracks]
        return tracks.sort_values(keys, kind="stable").reset_index(drop=True)
