"""Weighted statistics: intervals that hold their coverage on importance-weighted batches."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps  # type: ignore[import-untyped]

from reports.intervals import (
    kish_effective_size,
    paired_ratio,
    weighted_interval,
    weighted_proportion,
    weighted_ratio,
    wilson_interval,
)
from reports.stats import summarize, summary_table

GOLDEN = Path(__file__).parents[1] / "data" / "summaries" / "unweighted.json"


def batch_rows(
    nmac_base: np.ndarray,
    nmac_eq: np.ndarray,
    lowc_base: np.ndarray,
    lowc_eq: np.ndarray,
    weights: np.ndarray | None = None,
    status_eq: list[str] | None = None,
) -> pd.DataFrame:
    """Rows of a paired batch (one per encounter and equipage), as the runner writes them."""
    n = len(nmac_base)
    w = np.ones(n) if weights is None else weights
    out = []
    for i in range(n):
        for equipage, nmac, lowc in (
            ("none", nmac_base, lowc_base),
            ("local-level", nmac_eq, lowc_eq),
        ):
            status = "ok" if equipage == "none" or status_eq is None else status_eq[i]
            out.append(
                {
                    "batch_index": i,
                    "encounter_id": f"rnd-1-{i}",
                    "equipage": equipage,
                    "status": status,
                    "error": "" if status == "ok" else "RuntimeError: x",
                    "nmac": bool(nmac[i]),
                    "lowc": bool(lowc[i]),
                    "path_ratio": 1.0 if equipage == "none" else 1.0 + 0.001 * (i % 17),
                    "extra_path_m": 0.0 if equipage == "none" else float(i % 23),
                    "latency_p50_ms": math.nan if equipage == "none" else 0.3 + 0.01 * (i % 5),
                    "latency_p99_ms": math.nan if equipage == "none" else 0.7 + 0.01 * (i % 7),
                    "latency_max_ms": math.nan if equipage == "none" else 0.9 + 0.01 * (i % 11),
                    "weight": float(w[i]),
                    "wall_time_s": 1.0 + 0.01 * (i % 13),
                }
            )
    return pd.DataFrame(out)


def unweighted_cases() -> dict[str, pd.DataFrame]:
    """Unweighted batches of several shapes, fixed by their seeds (the golden summaries)."""
    cases = {}
    for name, n, p_base, keep, induce, seed in (
        ("n300-many", 300, 0.29, 0.0, 0.0, 1),
        ("n300-some-left", 300, 0.3, 0.1, 0.01, 2),
        ("n50-few", 50, 0.1, 0.3, 0.02, 3),
        ("n2000", 2000, 0.2, 0.3, 0.02, 4),
    ):
        rng = np.random.default_rng(seed)
        base = rng.random(n) < p_base
        eq = (base & (rng.random(n) < keep)) | (rng.random(n) < induce)
        lowc_base = base | (rng.random(n) < 0.6)
        lowc_eq = lowc_base & (rng.random(n) < 0.95)
        status = ["ok" if u > 0.02 else "diverged" for u in rng.random(n)]
        cases[name] = batch_rows(base, eq, lowc_base, lowc_eq, status_eq=status)
    return cases


def test_unweighted_batches_give_the_numbers_of_before() -> None:
    # Summaries written by reports.stats before the weighted statistics were added (commit
    # e8ead40): an unweighted batch keeps every figure, value for value.
    # Added since: Kish's effective size (the analysed count here), reports.compare's
    # comparison of the equipages, and each equipage's count of runs stopped at the time limit
    # (n_path_censored: none here, the rows having no mission_complete); every other figure is
    # as it was, but for the intervals of the ratios with fewer than 20 discordant encounters
    # (regenerated deliberately: the bootstrap had given n50-few's LoWC ratio [1, 1], now the
    # exact conditional interval).
    want = json.loads(GOLDEN.read_text())
    for name, frame in unweighted_cases().items():
        got = summarize(frame)
        assert got.pop("n_effective") == got["n_analysed"], name
        assert isinstance(got.pop("comparison"), dict), name
        for eq in got["equipages"].values():
            assert eq.pop("n_path_censored") == 0, name
            assert eq.pop("planning") is None, name  # these rows hold no planner_cycles
        # added since too: whether the encounters are a sample, the geometry drawn (none here)
        assert got.pop("sampled") is True and got.pop("drawn_geometry") == {}, name
        assert got == want[name], name


# -- coverage by simulation: batches drawn with known weights --------------------------------

# The target: an encounter's (hmd, vmd) uniform in a box of H x 2V, as the MIT LL model's;
# the proposal a defensive mixture putting a fraction f of draws in the NMAC box.
H_M, V_M, CORE_H_M, CORE_V_M = 1219.2, 152.4, 152.4, 30.48
P_IN_CORE = (CORE_H_M * CORE_V_M) / (H_M * V_M)


@dataclass(frozen=True)
class Scenario:
    """How events fall: unequipped NMAC with p_core inside the NMAC box and p_out outside;
    equipped NMAC where the unequipped one is kept (keep) or induced anywhere (induce), or
    (independent) with keep times the unequipped probabilities, independently of it.
    misaimed: the proposal's core lies outside the NMAC box (weights heavy on the events)."""

    f: float = 0.5
    p_core: float = 0.95
    p_out: float = 0.0
    keep: float = 0.1
    induce: float = 0.0
    misaimed: bool = False
    independent: bool = False  # equipped NMAC drawn apart from the unequipped one, as likely

    def p_base(self) -> float:
        return P_IN_CORE * self.p_core + (1 - P_IN_CORE) * self.p_out

    def p_eq(self) -> float:
        kept = self.p_base() * self.keep
        return kept + self.induce * (1 - kept)

    def draw(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(unequipped NMAC, equipped NMAC, weight) of n encounters from the proposal."""
        core = rng.random(n) < self.f
        h_core = (H_M - CORE_H_M, H_M) if self.misaimed else (0.0, CORE_H_M)
        h = np.where(core, rng.uniform(*h_core, n), rng.uniform(0.0, H_M, n))
        v = np.where(core, rng.uniform(-CORE_V_M, CORE_V_M, n), rng.uniform(-V_M, V_M, n))
        in_box = (h >= h_core[0]) & (h < h_core[1]) & (np.abs(v) < CORE_V_M)
        p = 1.0 / (H_M * 2 * V_M)
        q = (1 - self.f) * p + self.f * in_box / ((h_core[1] - h_core[0]) * 2 * CORE_V_M)
        nmac_box = (h < CORE_H_M) & (np.abs(v) < CORE_V_M)
        base = np.where(nmac_box, rng.random(n) < self.p_core, rng.random(n) < self.p_out)
        if self.independent:
            p_eq = self.keep * np.where(nmac_box, self.p_core, self.p_out)
            base_eq = rng.random(n) < p_eq
        else:
            base_eq = base & (rng.random(n) < self.keep)
        eq = base_eq | (rng.random(n) < self.induce)
        return base, eq, p / q


SCENARIOS = {
    # events where the proposal concentrates them (what importance sampling is for)
    "core": Scenario(f=0.5),
    "thin-core": Scenario(f=0.2, keep=0.3),
    # a few events where the proposal is thin, each weighing ~40 core events
    "heavy-rare": Scenario(f=0.5, p_out=0.01, induce=0.002),
    # the proposal aimed away from the events: every event heavy
    "misaimed": Scenario(f=0.9, p_out=0.02, keep=0.5, misaimed=True),
    # the other outcome rare: P near 1, a few heavy encounters without the event
    "mostly": Scenario(f=0.5, p_core=0.05, p_out=0.99, keep=0.98),
    # weights close to 1 and common events: the interval is nearly exact on both sides, so
    # more batches tell a 2.5 % tail from a 5 % one
    "nearly-plain": Scenario(f=0.05, p_out=0.2, keep=0.5),
}
SCENARIO_RUNS = {"nearly-plain": 4000}
N, RUNS = 300, 1000

Interval = Callable[[np.ndarray, np.ndarray], tuple[float, float]]


def _misses(
    interval: Interval, scenario: Scenario, runs: int = RUNS, seed: int = 11
) -> tuple[int, int, tuple[float, float]]:
    """Over runs batches of N: intervals above the true P(NMAC) (unequipped and equipped
    together, so 2 runs a batch), intervals below it, and the mean widths (unequipped,
    equipped)."""
    rng = np.random.default_rng(seed)
    above = below = 0
    width = np.zeros(2)
    truths = (scenario.p_base(), scenario.p_eq())
    for _ in range(runs // 2):
        base, eq, w = scenario.draw(rng, N)
        for k, (y, truth) in enumerate(zip((base, eq), truths, strict=True)):
            lo, hi = interval(y, w)
            above += truth < lo
            below += hi < truth
            width[k] += hi - lo
    mean = width / (runs // 2)
    return above, below, (float(mean[0]), float(mean[1]))


def _tail_limit(runs: int) -> float:
    """The most misses on one side a 95 % interval can have in runs trials (99.9 % band)."""
    return float(sps.binom.isf(0.0005, runs, 0.025))


def _valid(misses: tuple[int, int, float], runs: int = RUNS) -> bool:
    return max(misses[0], misses[1]) <= _tail_limit(runs)


def _plain_wilson_width(p: float, runs: int = RUNS, seed: int = 12) -> float:
    """Mean width of the Wilson interval on N plain (unweighted) draws from the target."""
    k = np.random.default_rng(seed).binomial(N, p, size=runs)
    return float(np.mean([np.subtract(*wilson_interval(x, N)[::-1]) for x in k]))


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_weighted_interval_holds_its_coverage(name: str) -> None:
    # One-sided: a 95 % interval may miss the truth in at most 2.5 % of batches on each side
    # (band: 99.9 % of the binomial). Conservative is allowed, but not by width: where the
    # proposal does its job the interval is narrower than plain sampling's, and never
    # wider elsewhere than the draws it has there allow.
    scenario, runs = SCENARIOS[name], SCENARIO_RUNS.get(name, RUNS)
    above, below, widths = _misses(weighted_interval, scenario, runs)
    limit = _tail_limit(runs)
    assert above <= limit and below <= limit, (name, above, below, limit)
    for width, p in zip(widths, (scenario.p_base(), scenario.p_eq()), strict=True):
        # no wider than plain sampling would be with the draws the proposal leaves outside
        # its core, n (1 - f)
        assert width < _plain_wilson_width(p) / (1 - scenario.f), (name, p, width)
    if name in ("core", "thin-core"):  # importance sampling pays where the events are
        assert widths[0] < 0.8 * _plain_wilson_width(scenario.p_base()), (name, widths)


def _kish_wilson(y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    n_eff = kish_effective_size(w)
    return wilson_interval(weighted_proportion(y, w) * n_eff, n_eff)


def _delta_wilson(y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Wilson on the outcome's own effective size p(1-p)/V (Korn-Graubard style)."""
    p = weighted_proportion(y, w)
    u = w / w.sum()
    var = float(np.sum(u * u * (y - p) ** 2)) * len(y) / (len(y) - 1)
    if var <= 0:
        return _kish_wilson(y, w)
    n_star = p * (1 - p) / var
    return wilson_interval(p * n_star, n_star)


def _raw_wilson(y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    return wilson_interval(int(np.sum(y)), len(y))


def _bootstrap(y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    idx = np.random.default_rng(0).integers(0, len(y), size=(400, len(y)))
    p = np.sum((w * y)[idx], axis=1) / np.sum(w[idx], axis=1)
    lo, hi = np.percentile(p, [2.5, 97.5])
    return float(lo), float(hi)


@pytest.mark.parametrize(
    ("interval", "fails_in"),
    [
        (_raw_wilson, "core"),  # the proposal's P(NMAC), not the target's
        (_kish_wilson, "misaimed"),  # today's approximation before: too short when events weigh
        (_delta_wilson, "heavy-rare"),  # the sample's variance misses the heavy events
        (_bootstrap, "heavy-rare"),
    ],
    ids=["raw-wilson", "kish-wilson", "delta-wilson", "bootstrap"],
)
def test_wrong_intervals_fail_the_coverage_check(interval: Interval, fails_in: str) -> None:
    # The check above has the power to refuse an interval that is not valid for weights.
    runs = 400 if interval is _bootstrap else RUNS
    assert not _valid(_misses(interval, SCENARIOS[fails_in], runs), runs)


RATIO_SCENARIOS = {
    "core": Scenario(f=0.5),
    "thin-core": Scenario(f=0.2, keep=0.3),
    "heavy-rare": Scenario(f=0.5, p_out=0.01, induce=0.002),
    "few-equipped": Scenario(f=0.5, keep=0.003),  # mostly no equipped event: the zero bound
    "common": Scenario(f=0.3, p_out=0.4, keep=0.9),  # loss of well clear: most pairs agree
    "independent": Scenario(f=0.3, p_out=0.4, keep=0.9, independent=True),  # the tightest
}
RATIO_RUNS = 800

Ratio = Callable[[np.ndarray, np.ndarray, np.ndarray], dict[str, Any]]


def _ratio_misses(ratio: Ratio, scenario: Scenario, runs: int = RATIO_RUNS) -> tuple[int, int, int]:
    """Intervals above and below the true ratio over the batches with an unequipped event,
    and how many of them had no equipped event."""
    rng = np.random.default_rng(13)
    truth = scenario.p_eq() / scenario.p_base()
    above = below = zeros = 0
    for _ in range(runs):
        base, eq, w = scenario.draw(rng, N)
        r = ratio(eq, base, w)
        assert r["ci95"] is not None, r  # every batch has unequipped events here
        lo, hi = r["ci95"]
        above += truth < lo
        below += hi < truth
        zeros += not eq.any()
    return above, below, zeros


@pytest.mark.parametrize("name", sorted(RATIO_SCENARIOS))
def test_weighted_ratio_interval_holds_its_coverage(name: str) -> None:
    above, below, zeros = _ratio_misses(weighted_ratio, RATIO_SCENARIOS[name])
    limit = _tail_limit(RATIO_RUNS)
    assert above <= limit and below <= limit, (name, above, below, limit)
    if name == "few-equipped":
        assert zeros > RATIO_RUNS / 2  # the case under test is the bound with no event


def test_the_weighted_bootstrap_fails_the_ratio_check() -> None:
    # The paired bootstrap of before, on weights: blind to the heavy events it did not draw.
    runs = 300
    above, below, _ = _ratio_misses(paired_ratio, RATIO_SCENARIOS["heavy-rare"], runs)
    assert max(above, below) > _tail_limit(runs)


# -- the weighted figures in the summary -------------------------------------------------


def test_weighted_interval_by_hand() -> None:
    # Weights 3, 1, 1, 1 (u = 1/2, 1/6, 1/6, 1/6); NMAC in the first two: p = 2/3 > 1/2, so
    # the interval is that of the other outcome (q = 1/3) reflected.
    y = np.array([True, True, False, False])
    w = np.array([3.0, 1.0, 1.0, 1.0])
    u = w / 6
    q = 1 / 3
    var = float(np.sum(u * u * ((~y) - q) ** 2)) * 4 / 3  # (4/9 + 1/36 ... ) n/(n-1)
    assert var == pytest.approx((0.25 * q**2 + 1 / 36 * q**2 + 2 / 36 * (1 - q) ** 2) * 4 / 3)
    lo_q = sps.gamma.ppf(0.025, q * q / var, scale=var / q)
    m, v = q + 0.5, var + 0.25
    hi_q = min(1.0, sps.gamma.ppf(0.975, m * m / v, scale=v / m))
    assert weighted_interval(y, w) == pytest.approx((1 - hi_q, 1 - lo_q))
    assert weighted_proportion(y, w) == pytest.approx(2 / 3)
    # No event: 0 and Fay-Feuer's bound for one event of the largest weight (exponential).
    w40 = np.array([3.0] + [1.0] * 39)
    none = np.zeros(40, dtype=bool)
    assert weighted_interval(none, w40) == pytest.approx((0.0, -3 / 42 * math.log(0.025)))
    assert weighted_interval(none[:4], w) == (0.0, 1.0)  # capped
    assert all(math.isnan(x) for x in weighted_interval(none[:0], w[:0]))


def test_summary_of_a_weighted_batch() -> None:
    rng = np.random.default_rng(8)
    base, eq, w = SCENARIOS["thin-core"].draw(rng, 300)
    lowc_base = base | (rng.random(300) < 0.3)
    lowc_eq = lowc_base & (rng.random(300) < 0.9)
    frame = batch_rows(base, eq, lowc_base, lowc_eq, weights=w)
    s = summarize(frame)
    assert s["weighted"] is True
    assert s["n_effective"] == pytest.approx(w.sum() ** 2 / np.sum(w * w))
    assert s["n_effective"] < 300
    for equipage, nmac, lowc in (("none", base, lowc_base), ("local-level", eq, lowc_eq)):
        e = s["equipages"][equipage]
        assert e["n_nmac"] == int(nmac.sum())  # the sample's counts stay
        assert e["p_nmac_weighted"] == pytest.approx(np.sum(w * nmac) / w.sum())
        assert e["p_nmac_weighted_ci95"] == pytest.approx(list(weighted_interval(nmac, w)))
        assert e["p_lowc_weighted"] == pytest.approx(np.sum(w * lowc) / w.sum())
        assert e["p_lowc_weighted_ci95"] == pytest.approx(list(weighted_interval(lowc, w)))
        assert e["n_effective"] == pytest.approx(s["n_effective"])
    # The proposal over-samples NMACs: the sample's P(NMAC) is far above the weighted one.
    assert s["equipages"]["none"]["p_nmac"] > 4 * s["equipages"]["none"]["p_nmac_weighted"]
    rr = weighted_ratio(eq, base, w)
    assert s["risk_ratio_weighted"] == pytest.approx(np.sum(w * eq) / np.sum(w * base))
    assert s["risk_ratio_weighted_ci95"] == pytest.approx(rr["ci95"])
    lr = weighted_ratio(lowc_eq, lowc_base, w)
    assert s["lowc_ratio_weighted"] == pytest.approx(lr["ratio"])
    assert s["lowc_ratio_weighted_ci95"] == pytest.approx(lr["ci95"])
    assert "gamma" in s["methods"]["p_nmac_weighted_ci95"]
    json.dumps(s, allow_nan=False)
    table = summary_table(s).set_index("equipage")
    assert table.loc["none", "p_nmac_weighted"] == pytest.approx(
        s["equipages"]["none"]["p_nmac_weighted"]
    )
    assert table.loc["local-level", "risk_ratio_weighted_hi95"] == pytest.approx(rr["ci95"][1])
    assert pd.isna(table.loc["none", "risk_ratio_weighted"])
    assert "p_nmac_weighted" not in summary_table(summarize(unweighted_cases()["n50-few"]))


def test_weighted_ratio_with_no_equipped_event_is_the_bonferroni_bound() -> None:
    rng = np.random.default_rng(9)
    base, _, w = SCENARIOS["core"].draw(rng, 300)
    eq = np.zeros(300, dtype=bool)
    r = weighted_ratio(eq, base, w)
    hi_eq = weighted_interval(eq, w, 0.025)[1]
    lo_base = weighted_interval(base, w, 0.025)[0]
    assert r["ratio"] == 0.0 and r["ci95"] == pytest.approx([0.0, hi_eq / lo_base])
    undefined = weighted_ratio(eq, eq, w)
    assert undefined["ratio"] is None and "undefined" in undefined["note"]
