"""Statistics of the leaderboard: mean/std, Welch's t-test, Spearman's rho, IQM with a CI.

The IQM (interquartile mean) follows rliable's definition, ``scipy.stats.trim_mean(x, 0.25)``
(``rliable.metrics.aggregate_iqm``): it drops ``int(0.25 * n)`` values at each end and averages
the rest. The confidence interval is rliable's percentile interval of a *stratified* bootstrap:
each replicate resamples the runs of every stratum (task) with replacement, keeping the strata
sizes, and recomputes the statistic on the pooled replicate. rliable's own bootstrap
(``rliable.library``) goes through ``arch``, which does not import with the pandas this project
pins, so the same procedure is implemented here in a few vectorised numpy lines.
"""

from __future__ import annotations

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
