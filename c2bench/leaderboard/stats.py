"""Statistics of the leaderboard: mean/std, Welch's t-test, an exact Mann-Whitney test,
Spearman's rho, IQM with a CI, the probability of improvement with a CI, normalised scores.

The IQM (interquartile mean) follows rliable's definition, ``scipy.stats.trim_mean(x, 0.25)``
(``rliable.metrics.aggregate_iqm``): it drops ``int(0.25 * n)`` values at each end and averages
the rest. The confidence interval is rliable's percentile interval of a *stratified* bootstrap:
each replicate resamples the runs of every stratum (task) with replacement, keeping the strata
sizes, and recomputes the statistic on the pooled replicate. rliable's own bootstrap
(``rliable.library``) goes through ``arch``, which does not import with the pandas this project
pins, so the same procedure is implemented here in a few vectorised numpy lines.

The probability of improvement ``P(X > Y)`` of method X over Y is rliable's
(``rliable.metrics.probability_of_improvement``, Agarwal et al. 2021): the Mann-Whitney U of
the two samples over ``n_x n_y``, ties counting a half; its interval resamples each method's
runs independently (one stratum per method). Beside Welch's t-test, whose p-value at 3 vs 3
seeds can be tiny, the exact two-sided Mann-Whitney test (``scipy.stats.mannwhitneyu(method=
"exact")``) can go no lower than :func:`smallest_exact_p`, ``2 / C(n_x + n_y, n_x)``: 0.10 at
3 vs 3, 0.029 at 4 vs 4, 0.0079 at 5 vs 5. Where that floor is not below the threshold, no
test on so few seeds is evidence of a difference, and the report says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats


@dataclass(frozen=True)
class Interval:
    """A point estimate with a two-sided confidence interval."""

    point: float
    low: float
    high: float


def mean_std(values: ArrayLike) -> tuple[float, float | None]:
    """Mean and sample standard deviation (ddof=1); the std is ``None`` for fewer than 2 values."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("mean_std of an empty sample")
    return float(x.mean()), (float(x.std(ddof=1)) if x.size > 1 else None)


def welch_pvalue(a: ArrayLike, b: ArrayLike) -> float | None:
    """Two-sided p-value of Welch's t-test, ``scipy.stats.ttest_ind(equal_var=False)``.

    ``None`` where the test is undefined: fewer than two values in a sample, or both samples
    constant (zero variance, where scipy returns NaN).
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2 or (np.ptp(x) == 0 and np.ptp(y) == 0):
        return None
    return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def mannwhitney_pvalue(a: ArrayLike, b: ArrayLike) -> float | None:
    """Two-sided p-value of the exact Mann-Whitney U test,
    ``scipy.stats.mannwhitneyu(method="exact")``; ``None`` for an empty sample."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size == 0 or y.size == 0:
        return None
    return float(stats.mannwhitneyu(x, y, alternative="two-sided", method="exact").pvalue)


def smallest_exact_p(n_a: int, n_b: int) -> float:
    """The smallest two-sided p-value the exact Mann-Whitney test can give at ``n_a`` vs
    ``n_b`` values (every value of one sample above every value of the other)."""
    return min(1.0, 2.0 / math.comb(n_a + n_b, n_a)) if n_a and n_b else 1.0


def can_reach(n_a: int, n_b: int, threshold: float = 0.05) -> bool:
    """Whether ``n_a`` vs ``n_b`` values can give an exact rank-test p below ``threshold``."""
    return smallest_exact_p(n_a, n_b) < threshold


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 of each row of ``x`` ``[r, n]`` against that of ``y`` ``[r, m]``."""
    greater = (x[:, :, None] > y[:, None, :]).mean(axis=(1, 2))
    equal = (x[:, :, None] == y[:, None, :]).mean(axis=(1, 2))
    return greater + 0.5 * equal


def probability_of_improvement(
    a: ArrayLike, b: ArrayLike, *, confidence: float = 0.95, reps: int = 2_000, seed: int = 0
) -> Interval | None:
    """rliable's probability that a run of ``a`` beats a run of ``b``, with a percentile
    interval from a bootstrap that resamples each sample on its own; ``None`` for an empty
    sample. 0.5: no difference; 1: every run of ``a`` above every run of ``b``."""
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if x.size == 0 or y.size == 0:
        return None
    rng = np.random.default_rng(seed)
    bx = x[rng.integers(0, x.size, size=(reps, x.size))]
    by = y[rng.integers(0, y.size, size=(reps, y.size))]
    boot = _improvement(bx, by)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(boot, [tail, 100 - tail])
    return Interval(float(_improvement(x[None], y[None])[0]), float(low), float(high))


def normalised(values: ArrayLike, zero: float, one: float) -> np.ndarray | None:
    """``values`` on the scale where ``zero`` is 0 and ``one`` is 1 (random = 0, best method
    = 1); ``None`` where the two coincide."""
    if one == zero:
        return None
    return (np.asarray(values, dtype=float) - zero) / (one - zero)


def spearman(a: ArrayLike, b: ArrayLike) -> float | None:
    """Spearman's rank correlation, ``scipy.stats.spearmanr``; ``None`` where it is undefined
    (fewer than two pairs, or a constant sample)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    return float(stats.spearmanr(x, y).statistic)


def format_p(p: float | None) -> str:
    """A p-value for the report: 4 decimals, scientific below 1e-3, ``n/a`` when undefined."""
    if p is None:
        return "n/a"
    return f"{p:.4f}" if p >= 1e-3 else f"{p:.3e}"


def count(n: int, noun: str) -> str:
    """``n`` and ``noun`` for the report's text: "1 seed", "5 seeds"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def iqm(values: ArrayLike, axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean (rliable's): the 25 %-trimmed mean, over all values or along ``axis``."""
    return stats.trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)


def stratified_bootstrap_ci(
    strata: Sequence[ArrayLike],
    statistic: Callable[..., np.ndarray] = iqm,
    *,
    confidence: float = 0.95,
    reps: int = 10_000,
    seed: int = 0,
) -> Interval:
    """Statistic of the pooled strata with a percentile CI from a stratified bootstrap.

    ``strata`` holds one 1-D sample per stratum (e.g. the per-seed scores of each task);
    ``statistic(x, axis=1)`` must reduce each row of a ``(reps, n_total)`` array. A fixed
    ``seed`` makes the interval reproducible from one report to the next.
    """
    samples = [np.asarray(s, dtype=float).ravel() for s in strata]
    if not samples or any(s.size == 0 for s in samples):
        raise ValueError("every stratum needs at least one value")
    rng = np.random.default_rng(seed)
    replicates = np.concatenate(
        [s[rng.integers(0, s.size, size=(reps, s.size))] for s in samples], axis=1
    )
    boot = statistic(replicates, axis=1)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(boot, [tail, 100 - tail])
    point = float(statistic(np.concatenate(samples)[None, :], axis=1)[0])
    return Interval(point=point, low=float(low), high=float(high))
