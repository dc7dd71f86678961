"""How the initial designs of a co-design run are drawn (``RunConfig.initial_design_rule``).

The first ``n_initial_designs`` iterations train on initial designs; the designs listed in
``RunConfig.initial_designs`` come first, whatever the rule, and the rule draws the rest:

| rule | the designs it draws |
|---|---|
| ``default_then_uniform`` | the env's default design (iteration 0, where nothing is listed), then independent uniform draws from the iteration's design stream (the paper's rule; the default) |
| ``size_stratified`` | designs whose overall size (the mean of the coordinates in the unit box) spans the box: one level per design, drawn inside its stratum of ``[0, 1]``, each design's coordinates spread uniformly around its level |
| ``sobol`` | a scrambled Sobol sequence over the box (``scipy.stats.qmc.Sobol``) |
| ``lhs`` | a Latin hypercube over the box (``scipy.stats.qmc.LatinHypercube``) |

Uniform draws of many coordinates all have a mean near the box's centre (on the Ant's
``[0.5, 1.5]^8`` the committed initial designs have mean scale 1.00-1.05), so a surrogate fit
on them has never seen a small or a large robot and extrapolates along overall size;
``size_stratified`` gives it that direction. The three drawn rules draw the whole set at once
from one seed of the run (:func:`drawn_initial_designs`), so design ``i`` of the set is the
same whichever iteration asks, and a resumed run repeats it.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["INITIAL_DESIGN_RULES", "DEFAULT_RULE", "drawn_initial_designs"]

DEFAULT_RULE = "default_then_uniform"

#: rule name -> one line (config validation and help texts read the names).
INITIAL_DESIGN_RULES: dict[str, str] = {
    DEFAULT_RULE: "the env's default design, then uniform draws (the paper's)",
    "size_stratified": "designs whose mean scale spans the box, one stratum of size each",
    "sobol": "a scrambled Sobol sequence over the box (scipy.stats.qmc)",
    "lhs": "a Latin hypercube over the box (scipy.stats.qmc)",
}


def _size_stratified(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of the unit box whose means are one level per stratum of ``[0, 1]``.

    Level ``m_k`` is uniform in ``[k / n, (k + 1) / n]``; the coordinates are
    ``m_k + s_k e_j`` with ``e`` uniform in ``[-1, 1]^d``, centred (so the mean is exactly
    ``m_k``) and scaled to stay inside ``[-1, 1]``, and ``s_k = min(m_k, 1 - m_k)`` (so every
    coordinate stays in the box). The designs come in a random order of levels.
    """
    levels = (np.arange(n) + rng.uniform(size=n)) / n
    spread = np.minimum(levels, 1.0 - levels)
    e = rng.uniform(-1.0, 1.0, size=(n, d))
    e -= e.mean(axis=1, keepdims=True)
    e /= np.maximum(1.0, np.abs(e).max(axis=1, keepdims=True))
    unit = levels[:, None] + spread[:, None] * e
    return np.clip(unit[rng.permutation(n)], 0.0, 1.0)


def drawn_initial_designs(
    rule: str, n: int, low: np.ndarray, high: np.ndarray, seed: int
) -> np.ndarray:
    """The ``[n, d]`` initial designs of one of the drawn rules (not ``default_then_uniform``,
    whose draws come from each iteration's own stream), inside ``[low, high]``.

    Raises ``ValueError`` naming the allowed rules for an unknown ``rule``.
    """
    if rule not in INITIAL_DESIGN_RULES or rule == DEFAULT_RULE:
        allowed = [r for r in INITIAL_DESIGN_RULES if r != DEFAULT_RULE]
        raise ValueError(f"initial design rule {rule!r} is not a drawn rule; one of {allowed}")
    low, high = np.asarray(low, float), np.asarray(high, float)
    d = len(low)
    rng = np.random.default_rng(seed)
    if n == 0:
        return np.empty((0, d))
    if rule == "size_stratified":
        unit = _size_stratified(n, d, rng)
    else:
        from scipy.stats import qmc

        if rule == "sobol":
            with warnings.catch_warnings():  # "balance properties" for n not a power of 2
                warnings.simplefilter("ignore", UserWarning)
                unit = qmc.Sobol(d, scramble=True, seed=rng).random(n)
        else:
            unit = qmc.LatinHypercube(d, seed=rng).random(n)
    return low + unit * (high - low)
