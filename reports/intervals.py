"""The intervals and ratios of the batch statistics (`reports.stats`, whose docstring gives the
methods and their reasons): Wilson and Clopper-Pearson for a proportion, the weighted gamma
interval and the MOVER ratio, the paired cells and their bootstrap, the Poisson bootstrap.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats as sps  # type: ignore[import-untyped]

N_BOOT = 4000
BOOT_SEED = 20170101  # fixed: the same rows always give the same interval
WEIGHTED_RATIO_METHOD = "MOVER on the log scale from the two weighted gamma intervals"
Z95 = float(sps.norm.ppf(0.975))
# Below this many discordant encounters the bootstrap's interval is too short (it collapses to
# [1, 1] with none): the exact conditional interval instead (tests/reports/test_stats.py).
DISCORDANT_EXACT = 20
CONDITIONAL_METHOD = (
    "exact conditional: Clopper-Pearson on the encounters with the event "
    "under both and on the discordant ones, Bonferroni-combined"
)


def wilson_interval(successes: float, n: float, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (nan, nan) when n == 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    lo = 0.0 if successes <= 0 else max(0.0, centre - half)  # exact ends, not round-off
    hi = 1.0 if successes >= n else min(1.0, centre + half)
    return (lo, hi)


def clopper_pearson_interval(successes: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval for a binomial proportion; (nan, nan) when n == 0."""
    if n <= 0:
        return (math.nan, math.nan)
    ci = sps.binomtest(successes, n).proportion_ci(confidence_level=1.0 - alpha, method="exact")
    return (float(ci.low), float(ci.high))


def kish_effective_size(weights: np.ndarray) -> float:
    """Kish's effective sample size (sum w)^2 / sum w^2 (n when all weights are equal)."""
    w = np.asarray(weights, dtype=float)
    total_sq = float(np.sum(w * w))
    return float(w.sum() ** 2 / total_sq) if total_sq > 0 else 0.0


def weighted_proportion(y: np.ndarray, weights: np.ndarray) -> float:
    """The self-normalised estimate sum(w y) / sum(w); nan when there is no weight."""
    w = np.asarray(weights, dtype=float)
    total = float(w.sum())
    return float(np.sum(w * np.asarray(y, dtype=bool)) / total) if total > 0 else math.nan


def weighted_interval(
    y: np.ndarray, weights: np.ndarray, alpha: float = 0.05
) -> tuple[float, float]:
    """Gamma interval of the self-normalised weighted proportion (the module docstring):
    Fay & Feuer's largest-weight correction on the linearised variance; (nan, nan) when empty."""
    flags = np.asarray(y, dtype=bool)
    w = np.asarray(weights, dtype=float)
    n = flags.size
    total = float(w.sum())
    if n == 0 or total <= 0:
        return (math.nan, math.nan)
    u = w / total
    p = float(np.sum(u * flags))
    if p > 0.5:  # the rarer outcome's interval, reflected
        lo, hi = weighted_interval(~flags, w, alpha)
        return (1.0 - hi, 1.0 - lo)
    if n < 2:
        return (0.0, 1.0)
    var = float(np.sum(u * u * (flags - p) ** 2)) * n / (n - 1)
    heaviest = float(u.max())
    lo = 0.0 if p <= 0.0 else float(sps.gamma.ppf(alpha / 2, p * p / var, scale=var / p))
    mean_hi, var_hi = p + heaviest, var + heaviest * heaviest
    hi = float(sps.gamma.ppf(1 - alpha / 2, mean_hi * mean_hi / var_hi, scale=var_hi / mean_hi))
    return (lo, min(1.0, hi))


def weighted_ratio(
    y_eq: np.ndarray, y_base: np.ndarray, weights: np.ndarray, alpha: float = 0.05
) -> dict[str, Any]:
    """Ratio sum(w y_eq) / sum(w y_base) with the MOVER interval of the module docstring.

    Returns {"ratio", "ci95", "method", "note"} as paired_ratio does; None where undefined.
    """
    eq = np.asarray(y_eq, dtype=bool)
    base = np.asarray(y_base, dtype=bool)
    w = np.asarray(weights, dtype=float)
    out: dict[str, Any] = {"ratio": None, "ci95": None, "method": WEIGHTED_RATIO_METHOD, "note": ""}
    if eq.size == 0:
        out["note"] = "no paired encounters"
        return out
    p_eq, p_base = weighted_proportion(eq, w), weighted_proportion(base, w)
    if not p_base > 0.0:
        out["note"] = "no unequipped events: the ratio is undefined"
        return out
    ratio = p_eq / p_base
    out["ratio"] = ratio
    if p_eq <= 0.0:
        # Bonferroni: each bound at 1 - alpha/2 holds with 1 - alpha/4 on its side.
        _, hi_eq = weighted_interval(eq, w, alpha / 2)
        lo_base, _ = weighted_interval(base, w, alpha / 2)
        out["ci95"] = [0.0, hi_eq / lo_base if lo_base > 0 else math.inf]
        out["method"] = "Bonferroni bound from the gamma intervals at 97.5 %"
        out["note"] = "no equipped events: ratio 0 with an upper bound"
        return out
    lo_eq, hi_eq = weighted_interval(eq, w, alpha)
    lo_base, hi_base = weighted_interval(base, w, alpha)
    log_ratio = math.log(ratio)
    lo = -math.inf
    if lo_eq > 0:
        lo = log_ratio - math.hypot(math.log(p_eq / lo_eq), math.log(hi_base / p_base))
    hi = math.inf
    if lo_base > 0:
        hi = log_ratio + math.hypot(math.log(hi_eq / p_eq), math.log(p_base / lo_base))
    out["ci95"] = [math.exp(lo) if lo > -math.inf else 0.0, math.exp(hi)]
    return out


def paired_cells(y_eq: np.ndarray, y_base: np.ndarray) -> tuple[int, int, int, int]:
    """The paired outcomes' four cells: (event under both, equipped only, unequipped only,
    neither), the sufficient statistics of the unweighted paired ratio and its bootstrap."""
    eq, base = np.asarray(y_eq, dtype=bool), np.asarray(y_base, dtype=bool)
    return (
        int(np.sum(eq & base)),
        int(np.sum(eq & ~base)),
        int(np.sum(~eq & base)),
        int(np.sum(~eq & ~base)),
    )


# Poisson(1) by the inverse transform of a 32-bit uniform u: k = the number of thresholds
# floor(2^32 CDF(j)), j = 0, 1, ..., that u reaches. Each P(k) is exact to 2^-32; k stops at
# 12 (P(k > 12) < 1e-10).
_POISSON1_THRESHOLDS = np.array(
    [
        math.floor(2.0**32 * sum(math.exp(-1.0) / math.factorial(i) for i in range(j + 1)))
        for j in range(12)
    ],
    dtype=np.uint32,
)
_U64 = np.uint64


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64's output function (Steele, Lea & Flood 2014): a well-mixed 64-bit hash."""
    z: np.ndarray = x + _U64(0x9E3779B97F4A7C15)
    z ^= z >> _U64(30)
    z *= _U64(0xBF58476D1CE4E5B9)
    z ^= z >> _U64(27)
    z *= _U64(0x94D049BB133111EB)
    z ^= z >> _U64(31)
    return z


class PoissonBootstrap:
    """A streaming bootstrap of a ratio sum(num) / sum(den) over encounters.

    Each encounter (by its batch index) enters resample r k times, k ~ Poisson(1) drawn from
    a hash of (seed, index, r) alone, so the resampled sums do not depend on the order or the
    grouping in which the encounters are added. The state is the resamples' two sums:
    memory O(replicates), not O(encounters)."""

    BLOCK = 256  # encounters hashed at once: BLOCK x replicates draws in memory

    def __init__(self, replicates: int = N_BOOT, seed: int = BOOT_SEED) -> None:
        self.replicates = replicates
        self.seed = seed
        self.nums = np.zeros(replicates)
        self.dens = np.zeros(replicates)

    def counts(self, indices: np.ndarray) -> np.ndarray:
        """(len(indices), replicates) Poisson(1) counts of these encounters: two 32-bit
        uniforms from each 64-bit hash of (seed, index, pair of replicates)."""
        idx = np.asarray(indices, dtype=np.int64).astype(_U64)
        pairs = np.arange((self.replicates + 1) // 2, dtype=_U64)
        with np.errstate(over="ignore"):
            key = _splitmix64(_splitmix64(idx ^ _U64(self.seed)))
            bits = _splitmix64(key[:, None] + pairs[None, :] * _U64(0xD1B54A32D192ED03))
        low = (bits & _U64(0xFFFFFFFF)).astype(np.uint32)
        high = (bits >> _U64(32)).astype(np.uint32)
        uniform = np.concatenate([low, high], axis=1)[:, : self.replicates]
        counts = np.zeros(uniform.shape, dtype=np.uint8)
        for threshold in _POISSON1_THRESHOLDS:
            counts += uniform >= threshold
        return counts

    def add(self, indices: np.ndarray, num: np.ndarray, den: np.ndarray) -> None:
        """Add encounters: their batch indices and their terms of the numerator and the
        denominator (w y_equipped, w y_unequipped)."""
        idx = np.asarray(indices)
        num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
        for start in range(0, idx.size, self.BLOCK):
            k = self.counts(idx[start : start + self.BLOCK]).astype(float)  # exact small ints
            self.nums += num[start : start + self.BLOCK] @ k
            self.dens += den[start : start + self.BLOCK] @ k

    def interval(self) -> tuple[float, float]:
        """The percentile interval (95 %) of the resampled ratios, as paired_ratio's."""
        return _percentile_interval(self.nums, self.dens)


def _percentile_interval(nums: np.ndarray, dens: np.ndarray) -> tuple[float, float]:
    """2.5 and 97.5 % of the resampled ratios; 0/0 dropped, x/0 counted as +inf."""
    keep = (nums > 0) | (dens > 0)
    with np.errstate(divide="ignore"):
        ratios = np.where(dens > 0, nums / np.where(dens > 0, dens, 1.0), math.inf)[keep]
    lo, hi = np.percentile(ratios, [2.5, 97.5], method="inverted_cdf")
    return (float(lo), float(hi))


def paired_ratio_of_cells(cells: tuple[int, int, int, int]) -> dict[str, Any]:
    """paired_ratio of unweighted outcomes from their cells (`paired_cells`) alone."""
    both, eq_only, base_only, neither = (int(c) for c in cells)
    n = both + eq_only + base_only + neither
    out: dict[str, Any] = {"ratio": None, "ci95": None, "method": "paired bootstrap", "note": ""}
    if n == 0:
        out["note"] = "no paired encounters"
        return out
    num, den = float(both + eq_only), float(both + base_only)
    if den == 0.0:
        out["note"] = "no unequipped events: the ratio is undefined"
        return out
    out["ratio"] = num / den
    if num == 0.0:
        return _zero_equipped(out, base_only)
    if eq_only + base_only < DISCORDANT_EXACT:
        out["ci95"] = list(conditional_ratio_interval(cells))
        out["method"] = CONDITIONAL_METHOD
        return out
    out["ci95"] = list(bootstrap_ratio_interval(cells))
    return out


def bootstrap_ratio_interval(cells: tuple[int, int, int, int]) -> tuple[float, float]:
    """The paired bootstrap's percentile interval of the ratio: resampling encounters is a
    multinomial over the four paired cells."""
    counts = np.array([int(c) for c in cells], dtype=float)
    n = int(counts.sum())
    rng = np.random.default_rng(BOOT_SEED)
    draws = rng.multinomial(n, counts / n, size=N_BOOT)
    return _percentile_interval(
        (draws[:, 0] + draws[:, 1]).astype(float), (draws[:, 0] + draws[:, 2]).astype(float)
    )


def _ratio_of(psi: float, phi: float) -> float:
    """RR = (p11 + p10) / (p11 + p01) from psi = p11 / (p11 + p10 + p01), the share of the
    encounters with an event that have it under both, and phi = p10 / (p10 + p01), the
    equipped share of the discordant ones."""
    num, den = psi + (1.0 - psi) * phi, psi + (1.0 - psi) * (1.0 - phi)
    return math.inf if den <= 0.0 else num / den


def conditional_ratio_interval(
    cells: tuple[int, int, int, int], alpha: float = 0.05
) -> tuple[float, float]:
    """The exact conditional interval of the paired ratio (module docstring): given the m
    encounters with an event, both ~ Binomial(m, psi); given also the d discordant ones,
    equipped-only ~ Binomial(d, phi); Clopper-Pearson for each at 1 - alpha/2 (Bonferroni),
    and RR(psi, phi), increasing in phi and monotone in psi, at the box's corners."""
    both, eq_only, base_only, _ = (int(c) for c in cells)
    discordant = eq_only + base_only
    psi_lo, psi_hi = clopper_pearson_interval(both, both + discordant, alpha / 2)
    phi_lo, phi_hi = (
        (0.0, 1.0) if discordant == 0 else clopper_pearson_interval(eq_only, discordant, alpha / 2)
    )
    low = min(_ratio_of(psi_lo, phi_lo), _ratio_of(psi_hi, phi_lo))
    high = max(_ratio_of(psi_lo, phi_hi), _ratio_of(psi_hi, phi_hi))
    return (low, high)


DIFFERENCE_METHOD = (
    "exact conditional: Clopper-Pearson on the discordant share of the "
    "encounters and on their split, Bonferroni-combined"
)


def paired_difference_interval(
    a_only: int, b_only: int, n: int, alpha: float = 0.05
) -> tuple[float, float]:
    """An interval of P(A) - P(B) = p10 - p01 = pi (2 phi - 1) from n paired 0/1 outcomes,
    a_only (p10) and b_only (p01) of them discordant: pi, the discordant share, from
    d = a_only + b_only ~ Binomial(n, pi); phi, A's share of the discordant, from
    a_only ~ Binomial(d, phi) given d. Clopper-Pearson for each at 1 - alpha/2 (Bonferroni:
    the box covers (pi, phi) with probability >= 1 - alpha), and the difference, increasing in
    phi and monotone in pi, at the box's corners. With no discordant pair phi is anything, so
    the interval is [-pi_hi, pi_hi]: not [0, 0], which would cover only a difference of 0."""
    discordant = a_only + b_only
    if n <= 0:
        return (math.nan, math.nan)
    pi_lo, pi_hi = clopper_pearson_interval(discordant, n, alpha / 2)
    phi_lo, phi_hi = (
        (0.0, 1.0) if discordant == 0 else clopper_pearson_interval(a_only, discordant, alpha / 2)
    )
    low = min(pi_lo * (2 * phi_lo - 1), pi_hi * (2 * phi_lo - 1))
    high = max(pi_lo * (2 * phi_hi - 1), pi_hi * (2 * phi_hi - 1))
    return (low, high)


def _zero_equipped(out: dict[str, Any], discordant: int) -> dict[str, Any]:
    """No equipped event: the bootstrap cannot move off zero; the exact conditional bound on
    the discordant pairs."""
    _, phi_hi = clopper_pearson_interval(0, discordant)
    upper = math.inf if phi_hi >= 1.0 else phi_hi / (1.0 - phi_hi)
    out["ci95"] = [0.0, upper]
    out["method"] = "exact conditional (Clopper-Pearson on discordant pairs)"
    out["note"] = "no equipped events: ratio 0 with an exact upper bound"
    return out


def paired_ratio(
    y_eq: np.ndarray,
    y_base: np.ndarray,
    weights: np.ndarray | None = None,
    indices: np.ndarray | None = None,
) -> dict[str, Any]:
    """Ratio sum(w y_eq) / sum(w y_base) over paired encounters with a 95 % interval.

    y_eq, y_base: 0/1 outcomes of the same encounters equipped and unequipped; without
    weights, the bootstrap of their cells (`paired_ratio_of_cells`); with weights, the Poisson
    bootstrap (indices: the encounters' batch indices that seed it; default their positions).
    Returns {"ratio", "ci95", "method", "note"}; None where undefined.
    """
    y_eq = np.asarray(y_eq, dtype=bool)
    y_base = np.asarray(y_base, dtype=bool)
    if weights is None:
        return paired_ratio_of_cells(paired_cells(y_eq, y_base))
    n = y_eq.size
    w = np.asarray(weights, dtype=float)
    out: dict[str, Any] = {
        "ratio": None,
        "ci95": None,
        "method": "paired Poisson bootstrap",
        "note": "",
    }
    if n == 0:
        out["note"] = "no paired encounters"
        return out
    num = float(np.sum(w * y_eq))
    den = float(np.sum(w * y_base))
    if den == 0.0:
        out["note"] = "no unequipped events: the ratio is undefined"
        return out
    out["ratio"] = num / den
    if num == 0.0:
        return _zero_equipped(out, int(np.sum(y_base & ~y_eq)))
    boot = PoissonBootstrap()
    boot.add(np.arange(n) if indices is None else np.asarray(indices), w * y_eq, w * y_base)
    out["ci95"] = list(boot.interval())
    return out
