"""reports.compare: every equipped equipage against none, and McNemar's exact test between
each pair, on the same encounters."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps  # type: ignore[import-untyped]

from reports.compare import compare_equipages, mcnemar
from reports.intervals import DIFFERENCE_METHOD, paired_ratio, wilson_interval
from reports.stats import summarize


def _rows(outcomes: dict[str, list[tuple[bool, bool]]]) -> pd.DataFrame:
    rows = []
    for eq, flags in outcomes.items():
        for i, (nmac, lowc) in enumerate(flags):
            rows.append(
                {
                    "batch_index": i,
                    "equipage": eq,
                    "status": "ok",
                    "nmac": nmac,
                    "lowc": lowc,
                    "path_length_m": 1000.0 + (0 if eq == "none" else 10 * i),
                    "nominal_path_length_m": 1000.0,
                    "time_lost_s": 0.0,
                    "latency_p50_ms": np.nan if eq == "none" else 1.0 + i,
                    "latency_p99_ms": np.nan if eq == "none" else 2.0 + i,
                }
            )
    return pd.DataFrame(rows)


def test_mcnemar_counts_the_discordant_and_tests_them_exactly() -> None:
    a = np.array([1] * 9 + [0] * 2 + [1] * 5 + [0] * 4, dtype=bool)
    b = np.array([0] * 9 + [1] * 2 + [1] * 5 + [0] * 4, dtype=bool)
    r = mcnemar(a, b)
    assert (r["a_only"], r["b_only"], r["n_a"], r["n_b"]) == (9, 2, 14, 7)
    assert r["difference"] == pytest.approx(7 / 20)
    assert r["p_value"] == pytest.approx(sps.binomtest(9, 11, 0.5).pvalue)
    assert r["p_value"] == pytest.approx(2 * sum(sps.binom.pmf(k, 11, 0.5) for k in range(9, 12)))
    lo, hi = r["difference_ci95"]
    assert lo < 7 / 20 < hi and -1.0 <= lo and hi <= 1.0
    # The box's corners: Clopper-Pearson (97.5 %) on 11 discordant of 20 and on 9 of the 11.
    pi = sps.binomtest(11, 20).proportion_ci(0.975, method="exact")
    phi = sps.binomtest(9, 11).proportion_ci(0.975, method="exact")
    assert lo == pytest.approx(min(pi.low * (2 * phi.low - 1), pi.high * (2 * phi.low - 1)))
    assert hi == pytest.approx(pi.high * (2 * phi.high - 1))
    assert r["difference_method"] == DIFFERENCE_METHOD
    same = mcnemar(a, a)
    assert same["p_value"] == 1.0 and same["difference"] == 0.0


def test_no_discordant_pair_gives_an_interval_of_width_not_zero() -> None:
    # 0 of 20 discordant: the difference is anything in [-pi_hi, pi_hi], not [0, 0].
    a = np.array([1] * 5 + [0] * 15, dtype=bool)
    lo, hi = mcnemar(a, a)["difference_ci95"]
    pi_hi = 1 - 0.0125 ** (1 / 20)
    assert (lo, hi) == pytest.approx((-pi_hi, pi_hi))


@pytest.mark.parametrize("discordant", [0, 1, 2, 5])
@pytest.mark.parametrize("phi", [0.1, 0.5, 0.9])
def test_difference_interval_keeps_its_coverage_with_few_discordant_pairs(
    discordant: int, phi: float
) -> None:
    # Paired batches of 400 encounters drawn with a known difference pi (2 phi - 1) and a few
    # discordant encounters expected (at least 1, so that the difference is not 0 unless
    # phi = 1/2); of those drawn with exactly `discordant` of them, the 95 % interval covers
    # the true difference at least 95 % of the time, less three Monte Carlo standard errors.
    # [0, 0] at 0 discordant pairs covers none where phi != 1/2.
    n, runs, both = 400, 3000, 0.1
    rate = max(discordant, 1) / n
    p = np.array([both, rate * phi, rate * (1 - phi), 1 - both - rate])
    true = p[1] - p[2]
    rng = np.random.default_rng(100 * discordant + int(10 * phi))
    seen: dict[tuple[int, int], bool] = {}
    drawn = covered = 0
    for counts in rng.multinomial(n, p, size=runs):
        b, c = int(counts[1]), int(counts[2])
        if b + c != discordant:
            continue
        if (b, c) not in seen:
            y_a = np.array([1] * int(counts[0]) + [1] * b + [0] * c + [0] * int(counts[3]), bool)
            y_b = np.array([1] * int(counts[0]) + [0] * b + [1] * c + [0] * int(counts[3]), bool)
            lo, hi = mcnemar(y_a, y_b)["difference_ci95"]
            seen[(b, c)] = lo <= true <= hi
        drawn += 1
        covered += seen[(b, c)]
    assert drawn >= 200, drawn  # enough batches with this many discordant pairs
    margin = 3 * math.sqrt(0.95 * 0.05 / drawn)
    assert covered / drawn >= 0.95 - margin, f"covered {covered} of {drawn}"


def test_summary_compares_every_equipped_equipage() -> None:
    n = 40
    none = [(True, True)] * 20 + [(False, True)] * 20
    frame = _rows(
        {
            "none": none,
            "alpha": [(False, False)] * 40,  # resolves everything
            "beta": [(True, True)] * 10 + [(False, True)] * 30,  # keeps 10 NMACs, every LoWC
        }
    )
    s = summarize(frame)
    comp = s["comparison"]
    assert set(comp["against_none"]) == {"alpha", "beta"}
    beta = comp["against_none"]["beta"]
    assert beta["n_nmac"] == 10 and beta["nmac_ratio"] == pytest.approx(0.5)
    assert (
        beta["nmac_ratio_ci95"]
        == paired_ratio(np.array([1] * 10 + [0] * 30, bool), np.array([1] * 20 + [0] * 20, bool))[
            "ci95"
        ]
    )
    assert beta["p_nmac_ci95"] == pytest.approx(list(wilson_interval(10, n)))
    assert beta["lowc_ratio"] == 1.0 and beta["resolved_nmac"] == 10
    assert beta["induced_nmac"] == 0
    assert beta["paired_extra_path_m"]["p50"] == pytest.approx(195.0)
    assert beta["paired_extra_path_pct"]["p50"] == pytest.approx(19.5)
    assert beta["latency_ms"]["p50"] == pytest.approx(20.5)
    alpha = comp["against_none"]["alpha"]
    assert alpha["nmac_ratio"] == 0.0 and alpha["lowc_ratio"] == 0.0
    (pair,) = comp["pairwise"]
    assert (pair["a"], pair["b"], pair["n"]) == ("alpha", "beta", n)
    assert pair["nmac"]["b_only"] == 10 and pair["nmac"]["a_only"] == 0
    assert pair["nmac"]["p_value"] == pytest.approx(2 * 0.5**10)
    assert pair["lowc"]["b_only"] == 40 and pair["lowc"]["difference"] == -1.0


def test_pairs_of_three_and_no_baseline() -> None:
    flags = [(False, False), (True, True)]
    comp = compare_equipages(
        _rows({"a": flags, "b": flags, "c": flags}), "batch_index", paired_ratio, wilson_interval
    )
    assert [(p["a"], p["b"]) for p in comp["pairwise"]] == [("a", "b"), ("a", "c"), ("b", "c")]
    assert "nmac_ratio" not in comp["against_none"]["a"]  # no "none": no ratio


def test_a_weighted_batch_compares_every_equipage_weighted_too() -> None:
    """Importance weights (the MIT LL proposal's): each equipage against none carries the
    weighted P and ratio beside the sample's; for the batch's equipped equipage they are
    summary.json's own weighted figures, for another its own; unweighted, there are none."""
    from tests.reports.test_stats_weighted import batch_rows

    rng = np.random.default_rng(3)
    n = 200
    base = rng.random(n) < 0.3
    eq = base & (rng.random(n) < 0.4)
    weights = np.where(rng.random(n) < 0.5, 0.4, 1.6)
    frame = batch_rows(base, eq, base | (rng.random(n) < 0.5), eq, weights)
    other = frame[frame.equipage == "local-level"].copy()
    other["equipage"] = "other"
    other["nmac"] = other["nmac"].to_numpy() | (rng.random(n) < 0.1) & base
    s = summarize(pd.concat([frame, other], ignore_index=True), equipped="local-level")
    against = s["comparison"]["against_none"]
    ll = against["local-level"]
    assert ll["nmac_ratio_weighted"] == pytest.approx(s["risk_ratio_weighted"])
    assert ll["nmac_ratio_weighted_ci95"] == pytest.approx(s["risk_ratio_weighted_ci95"])
    assert ll["p_nmac_weighted"] == pytest.approx(s["equipages"]["local-level"]["p_nmac_weighted"])
    y_other = other["nmac"].to_numpy(dtype=bool)
    want = np.sum(weights * y_other) / np.sum(weights * base)
    assert against["other"]["nmac_ratio_weighted"] == pytest.approx(want)
    assert against["other"]["nmac_ratio_weighted"] != pytest.approx(against["other"]["nmac_ratio"])
    lo, hi = against["other"]["nmac_ratio_weighted_ci95"]
    assert lo < want < hi
    plain = summarize(
        pd.concat([batch_rows(base, eq, base, eq), other.assign(weight=1.0)], ignore_index=True),
        equipped="local-level",
    )
    assert not [k for k in plain["comparison"]["against_none"]["other"] if "weighted" in k]
