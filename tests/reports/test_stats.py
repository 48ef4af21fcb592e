"""Batch statistics against hand-computed cases."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps  # type: ignore[import-untyped]

from reports.intervals import (
    CONDITIONAL_METHOD,
    DISCORDANT_EXACT,
    bootstrap_ratio_interval,
    clopper_pearson_interval,
    paired_ratio,
    paired_ratio_of_cells,
    wilson_interval,
)
from reports.stats import summarize, summary_table

Z95 = 1.959963984540054
Z2 = Z95**2


def rows(pairs: list[tuple[bool, bool]], weights: list[float] | None = None) -> pd.DataFrame:
    """One encounter a pair (nmac unequipped, nmac equipped); lowc = nmac."""
    out = []
    for i, (base, eq) in enumerate(pairs):
        w = 1.0 if weights is None else weights[i]
        for equipage, flag in (("none", base), ("local-level", eq)):
            out.append(
                {
                    "batch_index": i,
                    "encounter_id": f"e{i}",
                    "equipage": equipage,
                    "status": "ok",
                    "error": "",
                    "nmac": flag,
                    "lowc": flag,
                    "path_ratio": 1.0 if equipage == "none" else 1.0 + 0.01 * i,
                    "extra_path_m": 0.0 if equipage == "none" else 10.0 * i,
                    "latency_p50_ms": math.nan if equipage == "none" else 2.0 + i,
                    "latency_p99_ms": math.nan if equipage == "none" else 5.0 + i,
                    "latency_max_ms": math.nan if equipage == "none" else 9.0 + i,
                    "weight": w,
                    "wall_time_s": 1.0,
                }
            )
    return pd.DataFrame(out)


def test_wilson_hand_computed() -> None:
    # 3 of 10: the textbook Wilson interval (0.1078, 0.6032).
    lo, hi = wilson_interval(3, 10)
    assert lo == pytest.approx(0.10779, abs=1e-5)
    assert hi == pytest.approx(0.60323, abs=1e-5)
    # 0 of n: [0, z^2 / (n + z^2)]; n of n: [n / (n + z^2), 1].
    assert wilson_interval(0, 10) == pytest.approx((0.0, Z2 / (10 + Z2)))
    assert wilson_interval(10, 10) == pytest.approx((10 / (10 + Z2), 1.0))
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    for n in (1, 7, 300, 10**6):  # the ends are exact, not round-off
        assert wilson_interval(0, n)[0] == 0.0
        assert wilson_interval(n, n)[1] == 1.0


def test_clopper_pearson_zero_is_closed_form() -> None:
    assert clopper_pearson_interval(0, 5) == pytest.approx((0.0, 1 - 0.025 ** (1 / 5)))
    assert clopper_pearson_interval(5, 5) == pytest.approx((0.025 ** (1 / 5), 1.0))


def test_clopper_pearson_is_the_beta_quantile_interval() -> None:
    # The textbook interval for 3 of 10, and the beta quantiles of its definition (the values
    # before it came from scipy's binomtest) to the root finder's precision.
    assert clopper_pearson_interval(3, 10) == pytest.approx((0.066739, 0.652453), abs=1e-6)
    for n in (1, 2, 7, 40, 333, 10**5):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            lo = 0.0 if k == 0 else sps.beta.ppf(0.025, k, n - k + 1)
            hi = 1.0 if k == n else sps.beta.ppf(0.975, k + 1, n - k)
            assert clopper_pearson_interval(k, n) == pytest.approx((lo, hi), rel=1e-9, abs=1e-12)
    assert clopper_pearson_interval(2, 9, alpha=0.5) == pytest.approx(
        (sps.beta.ppf(0.25, 2, 8), sps.beta.ppf(0.75, 3, 7)), abs=1e-12
    )
    assert all(math.isnan(x) for x in clopper_pearson_interval(0, 0))


def test_zero_nmacs_everywhere() -> None:
    s = summarize(rows([(False, False)] * 8))
    assert s["n_encounters"] == 8
    for eq in ("none", "local-level"):
        assert s["equipages"][eq]["n_nmac"] == 0
        assert s["equipages"][eq]["p_nmac"] == 0.0
        assert s["equipages"][eq]["p_nmac_ci95"] == pytest.approx([0.0, Z2 / (8 + Z2)])
    assert s["risk_ratio"] is None and s["risk_ratio_ci95"] is None
    assert "undefined" in s["risk_ratio_note"]
    assert s["induced_nmac"] == 0 and s["resolved_nmac"] == 0
    json.dumps(s, allow_nan=False)


def test_all_nmacs() -> None:
    s = summarize(rows([(True, True)] * 6))
    assert s["equipages"]["none"]["p_nmac"] == 1.0
    assert s["equipages"]["local-level"]["p_nmac_ci95"] == pytest.approx([6 / (6 + Z2), 1.0])
    assert s["risk_ratio"] == 1.0
    # No discordant encounter: 6 of 6 with the event under both bound psi, phi is anything,
    # so the interval is [psi_lo, 1 / psi_lo] (it was [1, 1], the bootstrap's collapse).
    psi_lo = 0.0125 ** (1 / 6)
    assert s["risk_ratio_ci95"] == pytest.approx([psi_lo, 1 / psi_lo])
    assert s["risk_ratio_method"] == CONDITIONAL_METHOD
    assert s["induced_nmac"] == 0 and s["resolved_nmac"] == 0 and s["both_nmac"] == 6


def test_zero_equipped_nmacs_gives_ratio_zero_with_exact_upper_bound() -> None:
    # 5 resolved NMACs, none left: b = 0 of b + c = 5 discordant pairs.
    s = summarize(rows([(True, False)] * 5 + [(False, False)] * 15))
    phi = 1 - 0.025 ** (1 / 5)
    assert s["risk_ratio"] == 0.0
    assert s["risk_ratio_ci95"] == pytest.approx([0.0, phi / (1 - phi)])
    assert s["risk_ratio_ci95"][1] == pytest.approx(1.0912, abs=1e-4)
    assert s["resolved_nmac"] == 5 and s["induced_nmac"] == 0
    assert s["equipages"]["none"]["p_nmac"] == 0.25


def test_small_counts_ratio_and_induced() -> None:
    # 4 unequipped NMACs: 3 resolved, 1 kept; 1 induced. RR = 2 / 4.
    pairs = [(True, False)] * 3 + [(True, True)] + [(False, True)] + [(False, False)] * 15
    s = summarize(rows(pairs))
    assert s["equipages"]["none"]["n_nmac"] == 4
    assert s["equipages"]["local-level"]["n_nmac"] == 2
    assert s["risk_ratio"] == 0.5
    assert (s["induced_nmac"], s["resolved_nmac"], s["both_nmac"]) == (1, 3, 1)
    lo, hi = s["risk_ratio_ci95"]
    assert 0.0 <= lo < 0.5 < hi
    assert summarize(rows(pairs))["risk_ratio_ci95"] == [lo, hi]  # seeded: deterministic
    assert s["lowc_ratio"] == 0.5
    assert s["equipages"]["local-level"]["path_ratio"]["max"] == pytest.approx(1.19)
    assert s["equipages"]["local-level"]["latency_ms"]["max"] == pytest.approx(9.0 + 19)
    assert s["equipages"]["none"]["latency_ms"]["p50"] is None


def _simulated_misses(
    n: int, cells: tuple[float, float, float, float], runs: int
) -> tuple[int, int]:
    """In how many of `runs` paired batches of n encounters the risk-ratio interval lies above
    the true ratio, and in how many below. cells: P(NMAC both), P(equipped only),
    P(unequipped only), P(neither)."""
    p = np.asarray(cells)
    true_ratio = (p[0] + p[1]) / (p[0] + p[2])
    rng = np.random.default_rng(2024)
    above = below = 0
    for counts in rng.multinomial(n, p, size=runs):
        # The bootstrap's own coverage, in every draw (paired_ratio uses it from
        # DISCORDANT_EXACT discordant encounters on, the exact interval below).
        assert counts[0] + counts[1] > 0, counts  # the case under test, not the exact bound
        lo, hi = bootstrap_ratio_interval(tuple(int(c) for c in counts))  # type: ignore[arg-type]
        above += true_ratio < lo
        below += hi < true_ratio
    return above, below


@pytest.mark.parametrize(
    ("n", "cells", "runs"),
    [
        (2000, (0.06, 0.04, 0.14, 0.76), 2000),  # RR 0.5, ~400 unequipped NMACs
        (300, (0.03, 0.02, 0.07, 0.88), 800),  # RR 0.5, ~30 unequipped NMACs
    ],
)
def test_risk_ratio_interval_covers_the_true_ratio_95_percent_of_the_time(
    n: int, cells: tuple[float, float, float, float], runs: int
) -> None:
    # Paired batches drawn with a known true ratio: a two-sided 95 % interval misses it in 5 %
    # of them, 2.5 % on each side. Bands: the central 99.9 % of the binomial counts, so that a
    # 90 % interval, a 50 % one, a shifted one or a lopsided one fails (~3 s in all).
    above, below = _simulated_misses(n, cells, runs)
    lo, hi = sps.binom.ppf(0.0005, runs, 0.95), sps.binom.isf(0.0005, runs, 0.95)
    covered = runs - above - below
    assert lo <= covered <= hi, f"covered {covered} of {runs}, expected {lo:.0f}..{hi:.0f}"
    tail_lo, tail_hi = sps.binom.ppf(0.0005, runs, 0.025), sps.binom.isf(0.0005, runs, 0.025)
    for side, misses in (("above", above), ("below", below)):
        assert tail_lo <= misses <= tail_hi, f"{misses} of {runs} intervals {side} the ratio"


@pytest.mark.parametrize("discordant", [0, 1, 2, 5])
@pytest.mark.parametrize(("both", "phi"), [(0.6, 0.2), (0.6, 0.5), (0.03, 0.1)])
def test_ratio_interval_keeps_its_coverage_with_few_discordant_pairs(
    discordant: int, both: float, phi: float
) -> None:
    # Batches of 1000 encounters drawn with a known ratio and a few discordant encounters
    # expected (at least 1, so that the true ratio is not 1); of those drawn with exactly
    # `discordant` of them, a 95 % interval covers the true ratio at least 95 % of the time,
    # less three Monte Carlo standard errors. The bootstrap's [1, 1] at 0 covers none.
    n, runs, rate = 1000, 1500, max(discordant, 1) / 1000
    p = np.array([both, rate * phi, rate * (1 - phi), 1 - both - rate])
    true_ratio = (p[0] + p[1]) / (p[0] + p[2])
    rng = np.random.default_rng(1000 * discordant + int(100 * phi) + int(100 * both))
    seen: dict[tuple[int, ...], bool] = {}
    drawn = covered = 0
    for counts in rng.multinomial(n, p, size=runs):
        cells = tuple(int(c) for c in counts)
        if cells[1] + cells[2] != discordant or cells[0] + cells[1] == 0:
            continue
        if cells not in seen:
            r = paired_ratio_of_cells(cells)  # type: ignore[arg-type]
            assert r["method"] == CONDITIONAL_METHOD, r
            lo, hi = r["ci95"]
            seen[cells] = lo <= true_ratio <= (math.inf if hi is None else hi)
        drawn += 1
        covered += seen[cells]
    assert drawn >= 100, drawn  # enough batches with this many discordant pairs
    margin = 3 * math.sqrt(0.95 * 0.05 / drawn)
    assert covered / drawn >= 0.95 - margin, f"covered {covered} of {drawn}"


def test_few_discordant_pairs_switch_to_the_exact_interval_at_the_stated_count() -> None:
    # Below DISCORDANT_EXACT discordant encounters the exact conditional interval, from it on
    # the bootstrap (whose coverage the tests above measure at ~30 and ~400).
    few = paired_ratio_of_cells((600, 2, DISCORDANT_EXACT - 3, 380))
    many = paired_ratio_of_cells((600, 2, DISCORDANT_EXACT - 2, 380))
    assert few["method"] == CONDITIONAL_METHOD and many["method"] == "paired bootstrap"
    lo, hi = few["ci95"]
    assert lo < few["ratio"] < hi


def test_bootstrap_interval_on_a_large_sample_is_the_delta_method_one() -> None:
    # Many events: the bootstrap interval is the delta-method one on the log scale, whose
    # paired variance is (discordant pairs) / (n_equipped n_unequipped).
    rng = np.random.default_rng(3)
    base = rng.random(4000) < 0.2
    eq = np.where(base, rng.random(4000) < 0.3, rng.random(4000) < 0.02)
    r = paired_ratio(eq, base)
    k_eq, k_base = int(eq.sum()), int(base.sum())
    rr = k_eq / k_base
    assert r["ratio"] == pytest.approx(rr)
    se = math.sqrt(int(np.sum(eq != base)) / (k_eq * k_base))
    delta = [rr * math.exp(-Z95 * se), rr * math.exp(Z95 * se)]  # (0.3265, 0.3987)
    assert r["ci95"] == pytest.approx(delta, abs=0.004)  # width 0.072


def test_failures_are_counted_and_left_out_of_the_pairs() -> None:
    f = rows([(True, False)] * 2 + [(False, False)] * 4)
    f.loc[(f.batch_index == 0) & (f.equipage == "local-level"), "status"] = "error"
    f.loc[(f.batch_index == 0) & (f.equipage == "local-level"), "error"] = "RuntimeError: x"
    s = summarize(f)
    assert s["failed"] == 1 and s["failed_encounters"] == 1
    assert s["failed_by_status"] == {"error": 1}
    assert s["n_analysed"] == 5
    assert s["equipages"]["none"]["n_nmac"] == 1  # encounter 0 left out of both
    assert s["equipages"]["local-level"]["n_failed"] == 1


def test_importance_weights_give_weighted_estimates() -> None:
    pairs = [(True, False), (True, True), (False, False), (False, False)]
    s = summarize(rows(pairs, weights=[3.0, 1.0, 1.0, 1.0]))
    assert s["weighted"] is True
    assert s["equipages"]["none"]["p_nmac_weighted"] == pytest.approx(4 / 6)
    assert s["equipages"]["local-level"]["p_nmac_weighted"] == pytest.approx(1 / 6)
    assert s["equipages"]["none"]["n_effective"] == pytest.approx(36 / 12)
    assert s["risk_ratio_weighted"] == pytest.approx(1 / 4)
    assert s["risk_ratio"] == pytest.approx(1 / 2)
    assert summarize(rows(pairs))["weighted"] is False


def test_summary_table_one_row_per_equipage() -> None:
    s = summarize(rows([(True, False)] * 2 + [(False, False)] * 4))
    t = summary_table(s)
    assert list(t["equipage"]) == ["none", "local-level"]
    assert t.loc[1, "risk_ratio"] == 0.0 and pd.isna(t.loc[0, "risk_ratio"])


def test_failed_runs_with_missing_flags_give_the_counts_of_before() -> None:
    # A failed run's nmac / lowc are <NA> (not measured): the statistics, which use the paired
    # "ok" encounters only, are those of the same batch with the old False flags.
    f = rows([(True, False), (True, True), (False, True)] + [(False, False)] * 3)
    failed = (f.batch_index == 1) & (f.equipage == "local-level")
    f.loc[failed, "status"] = "diverged"
    before = summarize(f)
    na = f.astype({"nmac": "boolean", "lowc": "boolean"})
    na.loc[failed, ["nmac", "lowc"]] = pd.NA
    after = summarize(na)
    assert after == before
    assert after["equipages"]["none"]["n_nmac"] == 1  # encounter 1 left out of both
    assert after["equipages"]["local-level"]["n_nmac"] == 1
    assert after["failed_by_status"] == {"diverged": 1}
    assert (after["induced_nmac"], after["resolved_nmac"]) == (1, 1)


def test_an_analysed_run_without_its_flag_is_refused() -> None:
    f = rows([(True, False), (False, False)]).astype({"nmac": "boolean"})
    f.loc[0, "nmac"] = pd.NA  # an "ok" run always has its outcome
    with pytest.raises(ValueError, match="nmac"):
        summarize(f)


def test_the_planning_cycles_not_conflict_free_are_counted_per_equipage() -> None:
    """summary.json's planning: each equipage's planning cycles over its analysed runs, those
    not conflict-free and the runs with one; the report's latency table shows them."""
    import pandas as pd

    from reports.stats import summarize
    from reports.tables import latency_summary

    rows = pd.DataFrame(
        {
            "batch_index": [0, 0, 1, 1, 2, 2],
            "encounter_id": ["a", "a", "b", "b", "c", "c"],
            "equipage": ["none", "daidalus"] * 3,
            "status": ["ok"] * 6,
            "nmac": [True, False, False, False, True, False],
            "lowc": [True] * 6,
            "planner_cycles": [0, 7, 0, 3, 0, 5],
            "unresolved_cycles": [0, 2, 0, 0, 0, 4],
            "latency_p50_ms": [None, 0.5, None, 0.4, None, 0.6],
            "latency_p99_ms": [None, 0.9, None, 0.8, None, 1.0],
            "latency_max_ms": [None, 1.0, None, 0.9, None, 1.1],
        }
    )
    summary = summarize(rows)
    assert summary["equipages"]["daidalus"]["planning"] == {
        "cycles": 15,
        "unresolved_cycles": 6,
        "runs_unresolved": 2,
    }
    assert summary["equipages"]["none"]["planning"] == {
        "cycles": 0,
        "unresolved_cycles": 0,
        "runs_unresolved": 0,
    }
    table = latency_summary(summary).set_index("equipage")
    assert table.loc["daidalus", "not_conflict_free"] == 6
    assert table.loc["daidalus", "runs_not_conflict_free"] == 2
