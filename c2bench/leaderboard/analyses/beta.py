"""The individual's BC weight beta over the training episodes (:attr:`Table.betas`)."""

from __future__ import annotations

import numpy as np

from c2bench.leaderboard.analyses.common import _mean_or_none
from c2bench.leaderboard.model import BetaStats, MethodStats


def beta_stats(methods: dict[str, MethodStats]) -> dict[str, BetaStats]:
    out = {}
    for m, s in methods.items():
        series, initial, later = {}, [], []
        for r in s.runs:
            n_initial = int(r.config.get("n_initial_designs", 0))
            rows = [e for e in r.episodes if e["beta"] is not None]
            if rows:
                series[r.seed] = [e["beta"] for e in rows]
                initial += [e["beta"] for e in rows if e["iteration"] < n_initial]
                later += [e["beta"] for e in rows if e["iteration"] >= n_initial]
        if series:
            values = np.concatenate([np.asarray(v) for v in series.values()])
            out[m] = BetaStats(
                method=m,
                series=series,
                n=len(values),
                inside=float(np.mean((values > 0.0) & (values < 1.0))),
                mean=float(np.mean(values)),
                initial_mean=_mean_or_none(initial),
                later_mean=_mean_or_none(later),
            )
    return out
