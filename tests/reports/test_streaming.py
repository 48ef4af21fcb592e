"""The report reads the parts a few columns at a time (reports.rundir.scan.PartScan), and its
numbers are those of the whole table; the Poisson bootstrap's state does not grow with N."""

from __future__ import annotations

import json
import math
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps  # type: ignore[import-untyped]

from reports import build
from reports.intervals import PoissonBootstrap, paired_ratio
from reports.rundir import scan as scan_module
from reports.rundir.manifest import read_manifest
from reports.rundir.parts import read_parts, read_tracks
from reports.rundir.scan import CSV_ROWS, KEY_COLUMNS, PartScan
from reports.rundir.store import RunStore
from reports.stats import summarize

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

# The real batch re-stored in parts whose index ranges overlap (a resumed batch's can), with
# one run failed, so that pairing, sorting and grouping all have work to do.
PIECES = ([0, 2], [1, 3])
FAILED = (1, "local-level")


@pytest.fixture(scope="module")
def restored(batch_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    rows = read_parts(batch_dir)
    tracks = read_tracks(batch_dir)
    failed = (rows["batch_index"] == FAILED[0]) & (rows["equipage"] == FAILED[1])
    rows.loc[failed, ["status", "error"]] = ["error", "RuntimeError: made to fail"]
    rows.loc[failed, ["nmac", "lowc"]] = pd.NA
    out = tmp_path_factory.mktemp("restored") / "run"
    with RunStore.open(out, read_manifest(batch_dir), resume=False) as store:
        for piece in PIECES:
            store.write_part(
                piece,
                rows[rows["batch_index"].isin(piece)],
                tracks[tracks["batch_index"].isin(piece)],
            )
    return out


def test_a_scan_reads_the_columns_read_parts_reads(restored: Path) -> None:
    whole = read_parts(restored)
    scan = PartScan(restored)
    assert scan.names == ["part-00000000-00000002.parquet", "part-00000001-00000003.parquet"]
    pd.testing.assert_frame_equal(scan.keys, whole[list(KEY_COLUMNS)])
    for columns in (
        ["nmac"],
        ["path_ratio", "latency_p99_ms"],
        ["geom_vertical", "seed"],
        [c for c in whole.columns if c not in KEY_COLUMNS],
    ):
        got = scan.frame(columns)
        pd.testing.assert_frame_equal(got, whole[[*KEY_COLUMNS, *columns]], obj=str(columns))
    # A part at a time for the writers: overlapping ranges read together, sorted.
    groups = list(scan.batches(["path_ratio"]))
    assert len(groups) == 1  # [0, 2] and [1, 3] overlap
    pd.testing.assert_frame_equal(groups[0], whole[[*KEY_COLUMNS, "path_ratio"]])


def _percentiles(values: pd.Series, qs: tuple[int, ...]) -> list[float]:
    v = pd.to_numeric(values, errors="coerce").dropna().to_numpy(float)
    return [float(x) for x in np.percentile(v, qs)] + [float(v.mean()), float(v.max())]


def test_streamed_statistics_are_those_of_the_whole_table(restored: Path) -> None:
    whole = read_parts(restored)
    got = summarize(PartScan(restored))
    assert got == summarize(whole)
    # And by hand from the whole table: encounter 1 failed under local-level, so encounters
    # 0, 2 and 3 are analysed under both equipages.
    ok = whole[whole["batch_index"] != FAILED[0]]
    assert got["n_encounters"] == 4 and got["n_analysed"] == 3
    assert got["failed"] == 1 and got["failed_by_status"] == {"error": 1}
    for eq, rows in ok.groupby("equipage"):
        s = got["equipages"][eq]
        k = int(rows["nmac"].astype(bool).sum())
        assert (s["n_runs"], s["n_analysed"], s["n_nmac"]) == (4, 3, k)
        assert s["p_nmac"] == k / 3
        assert s["n_lowc"] == int(rows["lowc"].astype(bool).sum())
        for col in ("path_ratio", "extra_path_m"):
            stats = s[col]
            want = _percentiles(rows[col], (5, 50, 95))
            assert [stats[k] for k in ("p5", "p50", "p95", "mean", "max")] == pytest.approx(want)
    lat = got["equipages"]["local-level"]["latency_ms"]
    planned = ok[ok["equipage"] == "local-level"]
    assert lat["p50"] == pytest.approx(float(np.median(planned["latency_p50_ms"])))
    assert lat["max"] == pytest.approx(float(planned["latency_max_ms"].max()))
    wall = whole["wall_time_s"].to_numpy(float)
    assert got["wall_time_s"]["p50"] == pytest.approx(float(np.median(wall)))


def test_encounters_csv_written_a_part_at_a_time_is_the_whole_table(
    restored: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Parts not merged up to CSV_ROWS: the overlapping ones must still be read together.
    monkeypatch.setattr(scan_module, "CSV_ROWS", 1)
    want = build.sort_rows(read_parts(restored)).to_csv(index=False, lineterminator="\n")
    assert "".join(build.encounters_csv(PartScan(restored))) == want
    # Parts that do not overlap are written one after the other, each on its own.
    scan = PartScan(restored)
    scan.names = scan.names[:1]  # the first part alone: its rows, sorted
    scan._paths = scan._paths[:1]
    scan._schemas = scan._schemas[:1]
    scan._rows = scan._rows[:1]
    first = list(scan.batches(None))
    assert [list(f["batch_index"]) for f in first] == [[0, 0, 2, 2]]


def test_the_report_never_reads_the_whole_table(
    run_copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every read of the rows is counted: projections (frame) take the keys and at most the
    # widest of the report's READS; only encounters.csv reads every column, a part at a time.
    reads: list[tuple[str, int, int]] = []
    table, batches = PartScan._table, PartScan.batches

    def counted_table(self: PartScan, k: int, columns: list[str], dataset: Any = None) -> Any:
        got = table(self, k, columns, dataset)
        reads.append(("part", len(columns), got.num_rows))
        return got

    def counted_batches(self: PartScan, columns: Any = None) -> Any:
        for rows in batches(self, columns):
            reads.append(("csv", len(rows.columns), len(rows)))
            yield rows

    monkeypatch.setattr(PartScan, "_table", counted_table)
    monkeypatch.setattr(PartScan, "batches", counted_batches)
    build.build_report(run_copy)
    scan = PartScan(run_copy)
    widest = max(len(c) for c in build.READS.values())
    largest = max(CSV_ROWS, *(len(f) for f in scan._raw(["seed"])))
    csv = [r for r in reads if r[0] == "csv"]
    assert csv and all(n <= largest for _, _, n in csv), csv
    projections = [c for kind, c, _ in reads if kind == "part"]
    n_all = len(scan.columns)
    wide = [c for c in projections if c > widest + len(KEY_COLUMNS)]
    assert len(wide) == len(scan.names), (projections, widest)  # encounters.csv's reads
    assert all(c == n_all for c in wide)
    stored = json.loads((run_copy / "summary.json").read_text())
    assert stored == json.loads(json.dumps(summarize(read_parts(run_copy))))


# -- the Poisson bootstrap --------------------------------------------------------------------


def test_poisson_bootstrap_ignores_the_order_and_grouping_of_encounters() -> None:
    rng = np.random.default_rng(5)
    n = 700
    index = np.arange(1000, 1000 + n)
    num = rng.integers(0, 3, n).astype(float)  # whole numbers: the sums are exact
    den = rng.integers(0, 3, n).astype(float)
    one = PoissonBootstrap(replicates=500)
    one.add(index, num, den)
    other = PoissonBootstrap(replicates=500)
    order = rng.permutation(n)
    cuts = np.sort(rng.choice(np.arange(1, n), size=9, replace=False))
    for piece in np.split(order, cuts):  # shuffled, in pieces of uneven sizes
        other.add(index[piece], num[piece], den[piece])
    np.testing.assert_array_equal(one.nums, other.nums)
    np.testing.assert_array_equal(one.dens, other.dens)
    # Each encounter's counts are Poisson(1): mean and variance 1 over many draws.
    counts = one.counts(index)
    assert counts.mean() == pytest.approx(1.0, abs=0.01)
    assert counts.var() == pytest.approx(1.0, abs=0.02)
    freq = np.bincount(counts.ravel(), minlength=6)[:6] / counts.size
    assert freq == pytest.approx(sps.poisson.pmf(np.arange(6), 1.0), abs=0.003)
    # paired_ratio given weights is this bootstrap, seeded by the batch indices given.
    y_eq, y_base = num > 1, den > 0
    r = paired_ratio(y_eq, y_base, weights=np.ones(n), indices=index)
    boot = PoissonBootstrap()
    boot.add(index, y_eq, y_base)
    assert r["method"] == "paired Poisson bootstrap" and r["ci95"] == list(boot.interval())
    # Another seed, other draws.
    assert not np.array_equal(PoissonBootstrap(500, seed=1).counts(index), counts)


def test_poisson_bootstrap_memory_does_not_grow_with_n() -> None:
    def peak(n: int) -> tuple[int, int]:
        num = np.ones(n)
        boot = PoissonBootstrap(replicates=400)
        tracemalloc.start()
        tracemalloc.reset_peak()
        boot.add(np.arange(n), num, num)
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top, boot.nums.nbytes + boot.dens.nbytes

    small, state_small = peak(1_000)
    large, state_large = peak(30_000)
    assert state_small == state_large == 2 * 8 * 400
    assert large < 1.2 * small, (small, large)  # 30 times the encounters, the same memory


def test_poisson_bootstrap_interval_covers_the_true_ratio_95_percent_of_the_time() -> None:
    # Paired batches drawn with a known ratio, their Poisson bootstrap (1,000 resamples, a
    # quarter of paired_ratio's, to keep it short): two-sided 95 %, 2.5 % missed on each side.
    # Bands: the central 99.9 % of the binomial counts.
    n, runs = 300, 300
    cells = np.array([0.03, 0.02, 0.07, 0.88])  # RR 0.5, ~30 unequipped NMACs
    truth = (cells[0] + cells[1]) / (cells[0] + cells[2])
    eq_of = np.array([True, True, False, False])
    base_of = np.array([True, False, True, False])
    rng = np.random.default_rng(2025)
    above = below = skipped = 0
    for run in range(runs):
        cell = rng.choice(4, size=n, p=cells)
        if not eq_of[cell].any():
            skipped += 1
            continue  # no equipped NMAC: paired_ratio's exact bound, not the bootstrap
        boot = PoissonBootstrap(replicates=1000)
        boot.add(np.arange(n) + run * n, eq_of[cell], base_of[cell])
        lo, hi = boot.interval()
        above += truth < lo
        below += hi < truth
    assert skipped < runs / 100
    covered = runs - skipped - above - below
    used = runs - skipped
    lo_band, hi_band = sps.binom.ppf(0.0005, used, 0.95), sps.binom.isf(0.0005, used, 0.95)
    assert lo_band <= covered <= hi_band, (covered, used)
    tail = sps.binom.isf(0.0005, used, 0.025)
    assert above <= tail and below <= tail, (above, below, tail)


def test_the_unweighted_interval_is_the_bootstrap_of_the_four_cells() -> None:
    # The cells are all the resampling sees: any encounters with the same cell counts, in
    # any order and any number of repeats of a pattern, give the same interval.
    rng = np.random.default_rng(9)
    base = rng.random(500) < 0.3
    eq = np.where(base, rng.random(500) < 0.4, rng.random(500) < 0.05)
    r = paired_ratio(eq, base)
    order = rng.permutation(500)
    assert paired_ratio(eq[order], base[order]) == r
    assert r["ci95"][0] < r["ratio"] < r["ci95"][1]
    assert not math.isclose(*r["ci95"])


@pytest.mark.parametrize("case", ["index twice", "id under two indices", "no key column"])
def test_a_scan_refuses_what_read_parts_refuses(tmp_path: Path, case: str) -> None:
    from reports.rundir.errors import RunDirError
    from tests.harness.test_store import manifest, ok_rows, tracks

    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0, 1], ok_rows([0, 1]), tracks([0, 1]))
        if case == "id under two indices":
            store.write_part([2], ok_rows([2]).assign(encounter_id="e-0"), tracks([2]))
        else:
            store.write_part([2], ok_rows([2]), tracks([2]))
    if case == "index twice":  # what two writers at once left before the lock
        ok_rows([1]).to_parquet(store.parts_dir / "part-00000001-00000001.parquet")
    if case == "no key column":
        ok_rows([3]).drop(columns="status").to_parquet(
            store.parts_dir / "part-00000003-00000003.parquet"
        )
    with pytest.raises(RunDirError) as want:
        read_parts(tmp_path)
    with pytest.raises(RunDirError) as got:
        PartScan(tmp_path)
    assert type(got.value) is type(want.value)
    assert str(got.value) == str(want.value)


def test_the_store_scans_the_parts_it_reads(restored: Path) -> None:
    store = RunStore(restored)
    scan = store.scan()
    assert scan.names == store.stored_parts()
    pd.testing.assert_frame_equal(scan.frame(["nmac"]), store.read_rows()[[*KEY_COLUMNS, "nmac"]])
