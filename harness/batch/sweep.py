"""Sweeps: a grid of loop settings flown over one batch's encounters, a run directory a point.

A grid names config keys as `harness.flight.configfile` knows them (dotted: the table, then
the key, e.g. ``equipage.local-level.c_z``) and the values each takes; its points are every
combination (the first key varying slowest). Point k flies the batch the sweep asks for with
the loop config of the sweep's base config (the loop's default, or a config file) with the
point's settings: the same encounters and run seeds as every other point and as a plain batch
of that seed (common random numbers), so the points are compared on the same encounters.

The sweep directory:

    manifest.json        kind "sweep": the command, and the spec every point shares (the base
                         loop config)
    sweep.json           the grid, its points, and whether the unequipped runs are shared
    configs/pNNN.toml    point NNN's loop config file (the base config and the point's settings)
    baseline/            the unequipped runs, flown once, when every grid key is an equipped
                         equipage's setting (the unequipped flight reads none of them)
    pNNN/                point NNN: a batch run directory, what `wellclear batch` with the
                         point's config file writes (its unequipped rows those of baseline/)

`SweepDir.open` locks the sweep directory (`RunDirLock`) and refuses to continue a sweep that
asked for another grid or spec, naming the field (`SpecMismatch`); each point's run directory
has its own `RunStore`, so a point half flown when the sweep was killed resumes as a batch does.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Self

import pandas as pd

from encounters.errors import InputError
from harness.batch.runner import (
    BatchSpec,
    ChunkResult,
    chunked,
    fly_chunk,
    lost_chunk,
)
from harness.flight.configfile import config_path, loop_config_from_dict
from reports.rundir.errors import LockHolder, RunDirExists, RunDirUnwritable, SpecMismatch
from reports.rundir.files import MANIFEST, write_atomic, write_json
from reports.rundir.locks import Lock, claim
from reports.rundir.manifest import Manifest, read_manifest
from reports.rundir.parts import read_parts, read_tracks, stored_indices
from reports.rundir.schema import BASELINE
from reports.rundir.store import RunStore, _first_difference, _lookup
from reports.rundir.sweepdir import SWEEP, read_sweep

if TYPE_CHECKING:
    from encounters.types import JsonObject
    from harness.batch.executors import MapChunks

CONFIGS = "configs"
BASELINE_DIR = "baseline"
REPORT = "report.html"  # a point's report, written last: a point holding it is finished
SWEEP_SCHEMA = 1
MAX_POINTS = 1000

# What TOML holds: a value (a grid key's, a setting's) as tomllib gives it, a config document.
TomlValue = Any
TomlDocument = dict[str, TomlValue]
Grid = dict[str, tuple[TomlValue, ...]]


# ---- the grid --------------------------------------------------------------------------------


def grid_from_toml(path: str | Path) -> Grid:
    """The grid a TOML file holds: the config file's tables and keys, each key's value the list
    of the values it takes (``[equipage.local-level]`` then ``c_z = [50.0, 150.0]``)."""
    source = str(path)
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(source, "file", "no such file") from None
    except OSError as exc:
        raise InputError(source, "file", f"cannot read it: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(source, "file", f"not TOML: {exc}") from None
    grid: Grid = {}
    for key, values in _leaves(data, ""):
        if not isinstance(values, list):
            raise InputError(source, key, f"must be a list of the values to sweep, got {values!r}")
        grid[key] = tuple(values)
    if not grid:
        raise InputError(source, "file", "names no setting to sweep")
    return grid


def _leaves(table: Mapping[str, TomlValue], prefix: str) -> Iterator[tuple[str, TomlValue]]:
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from _leaves(value, name)
        else:
            yield name, value


def base_document(config: str | None) -> TomlDocument:
    """The base config file's TOML document ({} for the loop's default). The file has been
    read and checked already (`harness.flight.configfile.load_loop_config`)."""
    if config is None:
        return {}
    return tomllib.loads(config_path(config).read_text(encoding="utf-8"))


def with_settings(
    document: Mapping[str, TomlValue], settings: Mapping[str, TomlValue]
) -> TomlDocument:
    """A copy of a config document with each dotted key set to its value."""
    out = copy.deepcopy(dict(document))
    for key, value in settings.items():
        *tables, leaf = key.split(".")
        node = out
        for name in tables:
            child = node.get(name)
            if not isinstance(child, dict):
                child = node[name] = {}
            node = child
        node[leaf] = value
    return out


def check_grid(grid: Grid, sources: Mapping[str, str], document: Mapping[str, TomlValue]) -> None:
    """Every key and value of the grid, each on its own on the base config, as the config file
    checks it: InputError(source, key, problem), the source the file or the arguments that
    named the key."""
    for key, values in grid.items():
        source = sources[key]
        if not values:
            raise InputError(source, key, "needs at least one value")
        for i, value in enumerate(values):
            if any(_same(value, v) for v in values[:i]):
                raise InputError(source, key, f"the value {value!r} is given twice")
            loop_config_from_dict(with_settings(document, {key: value}), source)
    n = math.prod(len(v) for v in grid.values())
    if n > MAX_POINTS:
        raise InputError(
            ", ".join(sorted(set(sources.values()))), "grid", f"{n} points, at most {MAX_POINTS}"
        )


def _same(a: TomlValue, b: TomlValue) -> bool:
    return type(a) is type(b) and bool(a == b)


def grid_points(grid: Grid) -> list[dict[str, TomlValue]]:
    """Every combination of the grid's values, the first key varying slowest."""
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]


def equipages_set(grid: Grid) -> set[str]:
    """The equipages whose settings the grid changes."""
    return {key.split(".")[1] for key in grid if key.startswith("equipage.") and key.count(".") > 1}


def shares_baseline(grid: Grid) -> bool:
    """Whether every point's unequipped runs are the same: every key an equipped equipage's
    setting (the unequipped flight reads neither a planner's settings nor a resolver's)."""
    return all(key.startswith("equipage.") and key.split(".")[1] != BASELINE for key in grid)


# ---- the plan --------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: its name (pNNN), its settings, its config document and batch spec."""

    name: str
    settings: dict[str, TomlValue]
    document: TomlDocument
    spec: BatchSpec


@dataclass(frozen=True)
class SweepPlan:
    """What a sweep flies: the base batch (every equipage; the base loop config), the grid and
    its points, and whether the unequipped runs are flown once for all points."""

    base: BatchSpec
    grid: Grid
    points: tuple[SweepPoint, ...]
    shared_baseline: bool

    @classmethod
    def build(
        cls, base: BatchSpec, grid: Grid, document: Mapping[str, TomlValue], source: str
    ) -> SweepPlan:
        """The plan of a checked grid (`check_grid`) over the base batch; a combination the
        loop refuses is InputError(source, key, problem)."""
        width = max(3, len(str(math.prod(len(v) for v in grid.values()) - 1)))
        points = []
        for k, settings in enumerate(grid_points(grid)):
            doc = with_settings(document, settings)
            config = loop_config_from_dict(doc, source)
            if base.loop_config is not None and base.loop_config.aircraft is not None:
                config = config.flying(base.loop_config.aircraft)  # every point flies it
            points.append(
                SweepPoint(
                    f"p{k:0{width}d}", settings, doc, dataclasses.replace(base, loop_config=config)
                )
            )
        shared = shares_baseline(grid) and BASELINE in base.equipages
        return cls(base, dict(grid), tuple(points), shared)

    @property
    def baseline(self) -> BatchSpec:
        """The shared unequipped batch (the base loop config)."""
        return dataclasses.replace(self.base, equipages=(BASELINE,))

    def flown(self, point: SweepPoint) -> BatchSpec:
        """What a point's workers fly: every equipage, or the equipped ones when the
        unequipped runs are shared."""
        if not self.shared_baseline:
            return point.spec
        equipped = tuple(e for e in point.spec.equipages if e != BASELINE)
        return dataclasses.replace(point.spec, equipages=equipped)

    def config_text(self, point: SweepPoint) -> str:
        """The point's config file: the base config with the point's settings."""
        import tomli_w

        settings = ", ".join(f"{k} = {v!r}" for k, v in point.settings.items())
        head = (
            f"# Sweep point {point.name}: the sweep's base loop config with {settings}.\n"
            "# Flown with this file as its config, a batch of the sweep's encounters gives "
            "this point's rows.\n"
        )
        return head + tomli_w.dumps(point.document)

    def record(self) -> JsonObject:
        """sweep.json's content (JSON: a resume compares it with the stored one)."""
        record: JsonObject = _json(
            {
                "schema_version": SWEEP_SCHEMA,
                "grid": {k: list(v) for k, v in self.grid.items()},
                "shared_baseline": self.shared_baseline,
                "points": [
                    {
                        "name": p.name,
                        "settings": p.settings,
                        "run_dir": p.name,
                        "config": f"{CONFIGS}/{p.name}.toml",
                    }
                    for p in self.points
                ],
            }
        )
        return record


def _json(value: JsonObject) -> JsonObject:
    loaded: JsonObject = json.loads(json.dumps(value, allow_nan=False))
    return loaded


# ---- the sweep directory ---------------------------------------------------------------------


class SweepDir:
    """A sweep directory opened by its one writer (the module docstring): it holds the lock
    of the sweep directory until `close`."""

    def __init__(self, out: Path, lock: Lock) -> None:
        self.out = out
        self._lock: Lock | None = lock

    @classmethod
    def open(cls, out: str | Path, plan: SweepPlan, manifest: Manifest, resume: bool) -> SweepDir:
        """Lock OUT and create the sweep (or, with resume, reopen one of the same grid and
        spec), writing each point's config file to configs/."""
        root = Path(out)
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirUnwritable(root, "run directory", str(exc)) from None
        lock = claim(root, manifest.kind, manifest.command)
        try:
            stored = _check(root, plan, manifest, resume)
            try:
                (root / CONFIGS).mkdir(exist_ok=True)
                for point in plan.points:
                    text = plan.config_text(point)
                    path = root / CONFIGS / f"{point.name}.toml"
                    if not path.is_file() or path.read_text(encoding="utf-8") != text:
                        write_atomic(path, text)
                # sweep.json first: a manifest.json is never without its grid
                write_json(root / SWEEP, plan.record())
                written = (
                    manifest if stored is None else stored.resumed(manifest.command, manifest.time)
                )
                write_json(root / MANIFEST, written.to_dict())
            except OSError as exc:
                raise RunDirUnwritable(root, "run directory", str(exc)) from None
        except BaseException:
            lock.release()
            raise
        return cls(root, lock)

    @property
    def took_over(self) -> LockHolder | None:
        """The holder a killed process left in the lock file, taken over on opening."""
        return self._lock.stale if self._lock is not None else None

    def point_dir(self, point: SweepPoint) -> Path:
        return self.out / point.name

    def config_file(self, point: SweepPoint) -> Path:
        return self.out / CONFIGS / f"{point.name}.toml"

    @property
    def baseline_dir(self) -> Path:
        return self.out / BASELINE_DIR

    def close(self) -> None:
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


def _check(root: Path, plan: SweepPlan, manifest: Manifest, resume: bool) -> Manifest | None:
    """Under the lock: the stored manifest of a sweep to continue, None for a new one."""
    path = root / MANIFEST
    if not path.exists():
        return None
    if not resume:
        raise RunDirExists(path, "manifest", "holds a sweep already")
    stored = read_manifest(root)
    have, want = _json(stored.spec.to_dict()), _json(manifest.spec.to_dict())
    diff = _first_difference(have, want)
    if diff:
        raise SpecMismatch(path, diff, _lookup(have, diff), _lookup(want, diff))
    grid_diff = _grid_difference(read_sweep(root).get("grid"), plan.record()["grid"])
    if grid_diff:
        raise SpecMismatch(root / SWEEP, *grid_diff)
    return stored


def _grid_difference(stored: object, wanted: JsonObject) -> tuple[str, object, object] | None:
    """(field, stored, wanted) where two grids first differ, in key order (the points'
    order); None when they are the same."""
    if not isinstance(stored, dict):
        return ("grid", stored, wanted)
    for (a, va), (b, vb) in itertools.zip_longest(
        stored.items(), wanted.items(), fillvalue=(None, None)
    ):
        if a != b:
            key = str(b if b is not None else a)
            return (f"grid.{key}", stored.get(key), wanted.get(key))
        if va != vb:
            return (f"grid.{a}", va, vb)
    return None


# ---- flying a point --------------------------------------------------------------------------


def is_finished(run_dir: Path, spec: BatchSpec) -> bool:
    """Whether a point's run directory holds every encounter and its report."""
    if not (run_dir / MANIFEST).is_file() or not (run_dir / REPORT).is_file():
        return False
    stored = stored_indices(run_dir)
    return all(i in stored for i in spec.indices)


@dataclass
class Baseline:
    """The shared unequipped runs, read once: rows and tracks by batch_index."""

    rows: pd.DataFrame
    tracks: pd.DataFrame

    @classmethod
    def read(cls, run_dir: Path) -> Baseline:
        return cls(read_parts(run_dir), read_tracks(run_dir))

    def add_to(self, result: ChunkResult) -> ChunkResult:
        """The chunk with the unequipped rows and tracks of its encounters."""
        keep = set(result.indices)
        rows = self.rows[self.rows["batch_index"].isin(keep)]
        frames = [f for f in (rows, result.rows) if not f.empty]
        # Both in the row schema already (read_parts, fly_chunk): concat keeps the dtypes.
        merged = pd.concat(frames, ignore_index=True)
        tracks = result.tracks
        if not self.tracks.empty:
            mine = self.tracks[self.tracks["batch_index"].isin(keep)]
            tracks = pd.concat([f for f in (mine, tracks) if not f.empty], ignore_index=True)
        return ChunkResult(result.indices, merged, tracks)


def fly_point(
    plan: SweepPlan,
    point: SweepPoint,
    store: RunStore,
    map_chunks: MapChunks,
    chunk: int,
    baseline: Baseline | None,
    on_chunk: Callable[[ChunkResult], None] | None = None,
) -> int:
    """Fly what the point's store lacks (the runner's `fly_chunk` on the executor); with a
    shared baseline the workers fly the equipped equipages and the driver adds the unequipped
    rows. Returns the number of encounters flown."""
    spec = plan.flown(point)
    done = store.stored_indices()
    todo = [i for i in spec.indices if i not in done]
    flown = 0

    def lost(indices: list[int], reason: str) -> ChunkResult:
        return lost_chunk(spec, indices, reason)

    for result in map_chunks(fly_chunk, spec, chunked(todo, chunk), lost=lost):
        stored = baseline.add_to(result) if baseline is not None else result
        store.write_part(stored.indices, stored.rows, stored.tracks)
        flown += len(stored.indices)
        if on_chunk is not None:
            on_chunk(stored)
    return flown


def in_spec(indices: Sequence[int] | set[int], spec: BatchSpec) -> int:
    """How many of the stored indices belong to spec."""
    return sum(1 for i in indices if spec.first <= i < spec.first + spec.n)
