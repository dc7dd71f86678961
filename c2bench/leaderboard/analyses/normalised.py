"""Later-iteration scores normalised per robot and pooled across robots
(:attr:`Report.normalised`)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from c2bench.leaderboard.analyses.common import arm_of
from c2bench.leaderboard.model import NormalisedScores, Scale, Table, cell
from c2bench.leaderboard.stats import iqm, normalised, stratified_bootstrap_ci


def normalised_scores(tables: list[Table]) -> NormalisedScores | None:
    """The per-robot normalised scores of every table of the paper's protocol (no ablation)
    whose ``random`` method has later iterations; ``None`` where there is none. The best
    method (score 1) is the best of the group's own methods, not of its control arms."""
    out = NormalisedScores({}, {}, {}, {}, {})
    pooled: dict[str, list[np.ndarray]] = defaultdict(list)
    for table in tables:
        later = {m: s for m, s in table.methods.items() if s.later is not None}
        if table.ablation is not None or "random" not in later or len(later) < 2:
            continue
        own = [m for m in later if not arm_of(m)[0]]
        best = max(own, key=lambda m: later[m].later.mean)
        zero, one = later["random"].later.mean, later[best].later.mean
        if normalised([0.0], zero, one) is None:
            continue
        if one - zero < (later["random"].later.std or 0.0):
            out.ill_conditioned.add(table.slug)
        out.tables[table.slug], out.scale[table.slug] = table.title, Scale(zero, one, best)
        out.per_table[table.slug] = {}
        for m, s in later.items():
            scores = normalised(list(s.later_means.values()), zero, one)
            out.per_table[table.slug][m] = cell(list(scores))
            if not arm_of(m)[0]:
                pooled[m].append(scores)
    if not out.tables:
        return None
    for m, strata in pooled.items():
        out.aggregate[m] = stratified_bootstrap_ci(strata, iqm)
        out.robots[m] = len(strata)
    return out
