"""Monte Carlo batches: sampling encounters from one seed, the worker, the driver loop.

Encounter i of a batch with seed S comes from ``ss = SeedSequence(S, spawn_key=(i,))`` (the
i-th child of ``SeedSequence(S).spawn``): ``default_rng(ss)`` samples the encounter (id
"rnd-S-i", as ``encounters.random_model.sample(S, i)``), and ss's first child
(spawn_key (i, 0)) gives the run seed (turbulence, sensor noise). Every equipage flies the
encounter with that same run seed (common random numbers), so comparisons are paired, and
``--first i --n 1`` re-runs encounter i alone. Files (--encounters) are flown in turn, encounter
i being file i mod the number of files, with id "<file's id>-i".
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from harness.equipages import DEFAULT_EQUIPAGES
from reports.rundir.commits import committed
from reports.rundir.files import Location
from reports.rundir.manifest import Source, Spec
from reports.rundir.parts import nmac_by_equipage, part_name, write_part
from reports.rundir.schema import WAYPOINT_OBJECT, normalize_rows
from reports.rundir.store import RunStore

if TYPE_CHECKING:
    from encounters.random_model import EncounterModel
    from encounters.types import Encounter, JsonObject
    from harness.batch.executors import MapChunks
    from harness.flight.config import LoopConfig

TRACK_RATE_HZ = 1.0
PART_SIZE = 250  # encounters a part holds at most (a million encounters: 4,000 parts)


@dataclass(frozen=True)
class BatchSpec:
    """What a batch flies: encounters [first, first + n) of a model or of a list of files.

    model: an encounter model (encounters.EncounterModel); or
    encounters: encounters flown in turn (encounter i is ``encounters[i % len]``), from
    ``sources`` (their files, for the manifest).
    loop_config: the closed loop's config (None: the loop's default).
    """

    seed: int
    n: int
    first: int = 0
    equipages: tuple[str, ...] = DEFAULT_EQUIPAGES
    model: EncounterModel | None = None
    encounters: tuple[Encounter, ...] = ()
    sources: tuple[str, ...] = ()
    loop_config: LoopConfig | None = None

    def __post_init__(self) -> None:
        if (self.model is None) == (not self.encounters):
            raise ValueError("BatchSpec: give a model or encounters, not both or neither")

    @property
    def indices(self) -> range:
        return range(self.first, self.first + self.n)

    def record(self) -> Spec:
        """The spec as the run directory records it (manifest.json's "spec"; a resume must
        ask for the same)."""
        from encounters import encounter_to_dict

        if self.model is not None:
            source = Source("model", model=self.model.to_dict())
        else:
            source = Source(
                "files",
                files=tuple(self.sources),
                sha256=tuple(_sha256(Path(p)) for p in self.sources),
                encounters=tuple(encounter_to_dict(e) for e in self.encounters),
            )
        config = self._flown_config()
        return Spec(
            seed=int(self.seed),
            n=int(self.n),
            first=int(self.first),
            equipages=tuple(self.equipages),
            source=source,
            loop={**config.to_dict(), "equipages": flown_equipages(self.equipages, config)},
            seeding=SEEDING,
        )

    def _flown_config(self) -> LoopConfig:
        """The loop config, flying the files' aircraft when it names none (the commands
        always name one: one batch, one aircraft)."""
        from encounters.validation import aircraft_of

        config = _loop_config(self.loop_config)
        if config.aircraft is None and self.encounters:
            config = config.flying(aircraft_of(self.encounters[0]))
        return config

    def to_dict(self) -> JsonObject:
        """`record()` as JSON."""
        return self.record().to_dict()


def flown_equipages(equipages: Sequence[str], config: LoopConfig) -> dict[str, JsonObject]:
    """What the manifest records of each flown equipage (harness.equipages.equipage_record:
    label and source; a plugin's distribution, version and files' sha256), under the loop's
    "equipages", so that --resume refuses a changed plugin naming the field."""
    from harness.equipages import equipage_record

    return {eq: equipage_record(config.spec(eq), config.settings(eq), config) for eq in equipages}


SEEDING = (
    "sampling: default_rng(SeedSequence(seed, spawn_key=(i,))); "
    "run seed: SeedSequence(seed, spawn_key=(i, 0)).generate_state(1)"
)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _loop_config(config: LoopConfig | None) -> LoopConfig:
    from harness.flight.config import LoopConfig

    return config if config is not None else LoopConfig()


def encounter_seeds(seed: int, index: int) -> tuple[np.random.Generator, int]:
    """(sampling generator, run seed) of encounter `index` of a batch with `seed`."""
    child = np.random.SeedSequence(seed, spawn_key=(index,))
    run = np.random.SeedSequence(seed, spawn_key=(index, 0))  # == child.spawn(1)[0]
    run_seed = int(run.generate_state(1, dtype=np.uint32)[0]) & 0x7FFFFFFF
    return np.random.default_rng(child), run_seed


def sample_encounter(spec: BatchSpec, index: int) -> tuple[Encounter, int]:
    """Encounter `index` of the batch (sampled from the model, or its file), with its id made
    unique by the index, and its run seed."""
    rng, run_seed = encounter_seeds(spec.seed, index)
    if spec.encounters:
        encounter = spec.encounters[index % len(spec.encounters)]
        return dataclasses.replace(encounter, id=encounter_id_of(spec, index)), run_seed
    assert spec.model is not None  # a spec holds a model or encounters (__post_init__)
    return spec.model.sample(rng, encounter_id=encounter_id_of(spec, index)), run_seed


def encounter_id_of(spec: BatchSpec, index: int) -> str:
    """Encounter `index`'s id: "rnd-<seed>-<index>", or "<file's id>-<index>"."""
    if spec.encounters:
        return f"{spec.encounters[index % len(spec.encounters)].id}-{index}"
    return f"rnd-{spec.seed}-{index}"


@dataclass(frozen=True)
class ChunkResult:
    """What a worker returns for a chunk: rows (one per encounter and equipage), 1 Hz tracks."""

    indices: tuple[int, ...]
    rows: pd.DataFrame
    tracks: pd.DataFrame = field(default_factory=pd.DataFrame)


def decimate(trajectory: pd.DataFrame, rate_hz: float = TRACK_RATE_HZ) -> pd.DataFrame:
    """The first sample of every 1/rate_hz interval, per object."""
    if trajectory is None or trajectory.empty:
        return pd.DataFrame(columns=["t_s", "object", "north_m", "east_m", "down_m"])
    bucket = np.floor(trajectory["t_s"].to_numpy(dtype=float) * rate_hz + 1e-6)
    keep = ~pd.DataFrame({"o": trajectory["object"].to_numpy(), "b": bucket}).duplicated()
    return trajectory.loc[keep.to_numpy()].reset_index(drop=True)


def _failure_row(
    spec: BatchSpec,
    index: int,
    equipage: str,
    seed: int,
    exc: BaseException,
    encounter: Encounter | None,
) -> pd.DataFrame:
    row: dict[str, object] = {
        "encounter_id": encounter_id_of(spec, index),
        "equipage": equipage,
        "seed": seed,
        "status": "error",
        "error": f"{type(exc).__name__}: {exc}".strip(),
        "nmac": pd.NA,
        "lowc": pd.NA,
    }
    if encounter is not None:
        try:
            row.update(encounter.geometry_columns())
        except Exception:  # noqa: BLE001 - the row must still be written
            pass
    return pd.DataFrame([row])


def fly_encounter(spec: BatchSpec, index: int) -> tuple[list[pd.DataFrame], list[pd.DataFrame]]:
    """Fly encounter `index` once per equipage; any exception becomes a failure row."""
    from harness.flight.loop import run_encounter

    rows: list[pd.DataFrame] = []
    tracks: list[pd.DataFrame] = []
    encounter: Encounter | None = None
    seed = -1
    try:
        encounter, seed = sample_encounter(spec, index)
    except Exception as exc:  # noqa: BLE001 - a failure row, and the batch goes on
        rows = [_failure_row(spec, index, eq, seed, exc, None) for eq in spec.equipages]
    if encounter is not None:
        for equipage in spec.equipages:
            start = time.perf_counter()
            try:
                result = run_encounter(encounter, equipage, spec.loop_config, seed=seed)
                row = result.to_frame()
                track = decimate(result.trajectory)
                waypoints = [(p.time_s, *w) for p in result.plans for w in p.waypoints_ned]
                if waypoints:  # the report draws them on the worst encounters
                    planned = pd.DataFrame(
                        waypoints, columns=["t_s", "north_m", "east_m", "down_m"]
                    )
                    track = pd.concat([track, planned.assign(object=WAYPOINT_OBJECT)])
                track = track.assign(encounter_id=encounter.id, equipage=equipage)
                tracks.append(track.assign(batch_index=index))
            except Exception as exc:  # noqa: BLE001 - a failure row, and the batch goes on
                row = _failure_row(spec, index, equipage, seed, exc, encounter)
                row["wall_time_s"] = time.perf_counter() - start
                traceback.clear_frames(exc.__traceback__)
            rows.append(row)
    for row in rows:
        row["batch_index"] = index
    return rows, tracks


def fly_chunk(spec: BatchSpec, indices: Sequence[int]) -> ChunkResult:
    """The worker function: fly encounters `indices` of the batch."""
    rows: list[pd.DataFrame] = []
    tracks: list[pd.DataFrame] = []
    for index in indices:
        r, t = fly_encounter(spec, index)
        rows.extend(r)
        tracks.extend(t)
    frame = normalize_rows(pd.concat(rows, ignore_index=True))
    track_frame = pd.concat(tracks, ignore_index=True) if tracks else pd.DataFrame()
    return ChunkResult(tuple(int(i) for i in indices), frame, track_frame)


def chunked(indices: Sequence[int], size: int) -> list[list[int]]:
    return [list(indices[k : k + size]) for k in range(0, len(indices), size)]


def default_chunk(n_todo: int, workers: int, part_size: int = 25) -> int:
    """About 8 chunks a worker (smooth progress, balanced ends), 1..part_size encounters each."""
    return max(1, min(part_size, -(-n_todo // max(1, 8 * workers))))


@dataclass(frozen=True)
class StoredChunk:
    """What a worker that stores its own parts returns: a few bytes, whatever the chunk's size.

    indices: the encounters now stored; parts: the names of the parts holding them; nmac:
    their NMACs per equipage (the progress bar's)."""

    indices: tuple[int, ...]
    parts: tuple[str, ...]
    nmac: dict[str, int]


@dataclass(frozen=True)
class FlyAndStore:
    """The worker function of a batch whose workers write: fly a chunk, storing a part every
    part_size encounters straight into the run directory at `where` under the lock's `token`.

    A part already stored under its name (the same chunk run again, as Dask does when a worker
    is lost) is not flown again: running a chunk twice stores it once."""

    where: Location
    token: str | None
    part_size: int = PART_SIZE

    def __call__(self, spec: BatchSpec, indices: Sequence[int]) -> StoredChunk:
        parts: list[str] = []
        nmac: dict[str, int] = {}
        for piece in chunked(list(indices), self.part_size):
            name = part_name(piece)
            if committed(self.where, name):
                parts.append(name)
                continue
            result = fly_chunk(spec, piece)
            parts.append(
                write_part(self.where, piece, result.rows, result.tracks, writer=self.token)
            )
            for eq, k in nmac_by_equipage(result.rows).items():
                nmac[eq] = nmac.get(eq, 0) + k
        return StoredChunk(tuple(int(i) for i in indices), tuple(parts), nmac)


class WorkerLost(RuntimeError):
    """The process flying an encounter died (and did again when it was flown alone)."""


def lost_chunk(spec: BatchSpec, indices: Sequence[int], reason: str) -> ChunkResult:
    """Failure rows for encounters whose worker died: status "error", the reason."""
    rows = []
    for index in indices:
        try:
            encounter, seed = sample_encounter(spec, index)
        except Exception:  # noqa: BLE001 - the rows must still be written
            encounter, seed = None, -1
        for equipage in spec.equipages:
            row = _failure_row(spec, index, equipage, seed, WorkerLost(reason), encounter)
            rows.append(row.assign(batch_index=index))
    frame = normalize_rows(pd.concat(rows, ignore_index=True))
    return ChunkResult(tuple(int(i) for i in indices), frame, pd.DataFrame())


def run_batch(
    spec: BatchSpec,
    store: RunStore,
    map_chunks: MapChunks,
    chunk: int,
    on_chunk: Callable[[StoredChunk], None] | None = None,
    workers_write: bool = True,
    part_size: int = PART_SIZE,
) -> int:
    """Fly every encounter of spec not yet in store; each chunk is stored as it is flown.

    workers_write: the workers store their own parts (`FlyAndStore`) and return a
    `StoredChunk`; otherwise they return rows and tracks (`ChunkResult`), stored here (a
    local directory flown by a cluster whose workers cannot reach it). Either way a part holds
    at most part_size encounters, and on_chunk gets a StoredChunk.

    map_chunks(fn, spec, chunks, lost=..., unstored=...) yields the results in any order (an
    executor's method; lost(indices, reason) gives the failure rows of encounters whose worker
    died, stored here; unstored(indices) keeps those not stored yet, so that what a dying
    worker committed is not flown again). Returns the number of encounters stored by this call.
    """
    done = store.stored_indices()
    todo = [i for i in spec.indices if i not in done]
    flown = 0
    size = chunk if workers_write else min(chunk, part_size)
    fn: Callable[[BatchSpec, list[int]], ChunkResult | StoredChunk] = (
        FlyAndStore(store.location, store.token, part_size) if workers_write else fly_chunk
    )

    def lost(indices: list[int], reason: str) -> ChunkResult:
        return lost_chunk(spec, indices, reason)

    def unstored(indices: list[int]) -> list[int]:
        stored = store.stored_indices()
        return [i for i in indices if i not in stored]

    for result in map_chunks(fn, spec, chunked(todo, size), lost=lost, unstored=unstored):
        if isinstance(result, ChunkResult):  # flown here or lost: stored by the driver
            parts = tuple(
                store.write_part(
                    piece,
                    result.rows[result.rows["batch_index"].isin(piece)],
                    _tracks_of(result.tracks, piece),
                )
                for piece in chunked(list(result.indices), part_size)
            )
            result = StoredChunk(result.indices, parts, nmac_by_equipage(result.rows))
        flown += len(result.indices)
        if on_chunk is not None:
            on_chunk(result)
    return flown


def _tracks_of(tracks: pd.DataFrame, indices: list[int]) -> pd.DataFrame:
    if tracks.empty or "batch_index" not in tracks:
        return tracks
    return tracks[tracks["batch_index"].isin(indices)].reset_index(drop=True)
