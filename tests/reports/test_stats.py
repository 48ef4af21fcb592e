"""Batch statistics against hand-computed cases."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from reports.stats import (
    clopper_pearson_interval,
    paired_ratio,
    summarize,
    summary_table,
    wilson_interval,
)

Z2 = 1.959963984540054**2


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
    assert s["risk_ratio_ci95"] == [1.0, 1.0]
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


def test_bootstrap_interval_covers_like_its_level() -> None:
    # Large paired sample: the bootstrap interval matches the delta-method interval roughly.
    rng = np.random.default_rng(3)
    base = rng.random(4000) < 0.2
    eq = np.where(base, rng.random(4000) < 0.3, rng.random(4000) < 0.02)
    r = paired_ratio(eq, base)
    rr = eq.sum() / base.sum()
    assert r["ratio"] == pytest.approx(rr)
    lo, hi = r["ci95"]
    assert lo < rr < hi
    assert 0.05 < hi - lo < 0.3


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
