"""The sweep report's statistics: the median's order-statistic interval (its ranks, and its
coverage by simulation) and the Pareto front."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps  # type: ignore[import-untyped]

from reports.sweep import median_interval, pareto_front


def test_the_ranks_are_the_binomial_ones() -> None:
    x = np.arange(1.0, 11.0)  # n = 10: P(B <= 1) = 11/1024 <= 0.025 < P(B <= 2) = 56/1024
    assert median_interval(x[::-1]) == (2.0, 9.0)
    x = np.arange(1.0, 101.0)  # n = 100: the textbook ranks 40 and 61
    assert median_interval(x) == (40.0, 61.0)
    x = np.arange(1.0, 7.0)  # n = 6: [x_1, x_6] covers with 1 - 2/64 = 0.969
    assert median_interval(x) == (1.0, 6.0)
    assert all(math.isnan(v) for v in median_interval(np.arange(1.0, 6.0)))  # 0.9375 < 0.95
    assert all(math.isnan(v) for v in median_interval([]))
    assert median_interval([3.0, math.nan, 1.0, 2.0, 5.0, 4.0, 6.0]) == (1.0, 6.0)


@pytest.mark.parametrize("n", [8, 40, 300])
def test_the_interval_covers_the_median_at_least_95_percent(n: int) -> None:
    rng = np.random.default_rng(20261215)
    reps = 3000
    truth = math.log(2.0)  # the median of the exponential: skewed, as extra paths are
    covered = 0
    for _ in range(reps):
        lo, hi = median_interval(rng.exponential(size=n))
        covered += int(lo <= truth <= hi)
    # The exact coverage of the ranks, from the binomial; the simulation must agree with it
    # (99.9 % band) and it must be at least 95 %.
    x = np.arange(1.0, n + 1.0)
    lo_rank = int(median_interval(x)[0])
    exact = sps.binom.cdf(n - lo_rank, n, 0.5) - sps.binom.cdf(lo_rank - 1, n, 0.5)
    assert exact >= 0.95
    band = sps.binom.interval(0.999, reps, exact)
    assert band[0] <= covered <= band[1], (covered / reps, exact)
    assert exact < 0.995 or n < 10  # not needlessly wide


def test_the_pareto_front() -> None:
    rows = np.array(
        [
            [0.5, 0.0, 5.0],  # front: the lowest LoWC ratio at this cost
            [0.9, 0.0, 1.0],  # front: the cheapest
            [0.9, 0.0, 2.0],  # beaten by row 1
            [0.5, 0.1, 5.0],  # beaten by row 0 (higher NMAC ratio, the rest equal)
            [0.5, 0.0, 5.0],  # equal to row 0: neither beats the other
            [0.2, math.nan, 9.0],  # an undefined ratio: on no front, beats none
            [0.3, 0.2, 7.0],  # front: the lowest LoWC ratio of the defined rows
        ]
    )
    assert pareto_front(rows).tolist() == [True, True, False, False, True, False, True]
    assert pareto_front(np.empty((0, 3))).tolist() == []
