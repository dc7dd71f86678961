"""Returns per method: the iteration cells, initial / later means, IQM, the comparisons between
methods, the settings that differ and the initial-design check (:attr:`Table.methods`,
``comparisons``, ``settings``, ``initial_matches``, ``columns``)."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from c2algos.codesign import METHODS
from c2algos.codesign.records import SOURCE_INITIAL
from c2bench.leaderboard.analyses.common import _IDENTITY, _arm_paper_p, _welch
from c2bench.leaderboard.model import Comparison, InitialMatch, MethodStats, cell
from c2bench.leaderboard.reading import RunRecord
from c2bench.leaderboard.stats import (
    iqm,
    mannwhitney_pvalue,
    probability_of_improvement,
    smallest_exact_p,
    stratified_bootstrap_ci,
)

ALL_COLUMNS = 10  # runs of up to this many design iterations show every one of them


# ----------------------------------------------------------------------------- per method
def table_columns(n_iterations: int) -> list[int]:
    """Every iteration up to :data:`ALL_COLUMNS` of them; else iterations 1, 3, ... (the
    paper's #2, #4, ...) below ``n_iterations``, plus the last."""
    if n_iterations <= ALL_COLUMNS:
        return list(range(n_iterations))
    return sorted(set(range(1, n_iterations, 2)) | {n_iterations - 1})


def _means(runs: list[RunRecord], keep) -> dict[int, float]:
    out = {}
    for run in runs:
        values = [float(d["eval_return"]) for d in run.designs if keep(d)]
        if values:
            out[run.seed] = float(np.mean(values))
    return out


def method_stats(method: str, runs: list[RunRecord]) -> MethodStats:
    """Aggregate the runs (seeds) of one method; every run has >= 1 design iteration."""
    longest = max(len(r.designs) for r in runs)
    cells = {k: cell([r.returns[k] for r in runs if len(r.designs) > k]) for k in range(longest)}
    seed_means = _means(runs, lambda d: True)
    initial = _means(runs, lambda d: d["source"] == SOURCE_INITIAL)
    later = _means(runs, lambda d: d["source"] != SOURCE_INITIAL)
    return MethodStats(
        method=method,
        runs=runs,
        cells=cells,
        seed_means=seed_means,
        initial_means=initial,
        later_means=later,
        best={r.seed: float(r.returns.max()) for r in runs},
        all=cell(list(seed_means.values())),
        initial=cell(list(initial.values())),
        later=cell(list(later.values())),
        iqm=stratified_bootstrap_ci([list(seed_means.values())], iqm),
        later_iqm=stratified_bootstrap_ci([list(later.values())], iqm) if later else None,
    )


def _later_ranks(a: dict[int, float], b: dict[int, float]) -> dict[str, Any]:
    """The rank statistics of a :class:`Comparison` on the later per-seed means."""
    x, y = list(a.values()), list(b.values())
    if not x or not y:
        return {}
    return {
        "p_later_exact": mannwhitney_pvalue(x, y),
        "p_later_floor": smallest_exact_p(len(x), len(y)),
        "poi_later": probability_of_improvement(x, y),
    }


# ----------------------------------------------------------------------------- tables
def method_settings(runs: list[RunRecord]) -> dict[str, dict[str, Any]]:
    """Config keys whose values differ between the methods of a table: key -> method -> value."""
    by_method: dict[str, dict[str, Any]] = {}
    for run in runs:
        by_method.setdefault(run.method, run.config)
    keys = sorted({k for c in by_method.values() for k in c} - set(_IDENTITY))
    return {
        key: {m: c.get(key) for m, c in by_method.items()}
        for key in keys
        if len({json.dumps(c.get(key)) for c in by_method.values()}) > 1
    }


def _networks(method: str) -> tuple | None:
    """What a method trains, from the registry (a control arm's ``ARM/METHOD`` as METHOD's);
    ``None`` for a method the registry lacks."""
    spec = METHODS.get(method.rpartition("/")[2])
    return None if spec is None else (spec.individual, spec.population, spec.copy_population)


def initial_matches(methods: dict[str, MethodStats]) -> list[InitialMatch]:
    """Methods that differ only in how they choose the later designs (same networks in the
    registry, same settings) share their initial designs and seeds, so their initial
    iterations should give identical returns: each against the first such method."""
    groups: dict[tuple, list[str]] = defaultdict(list)
    for m, s in methods.items():
        networks = _networks(m)
        if networks is not None:
            config = {k: v for k, v in s.runs[0].config.items() if k not in _IDENTITY}
            groups[(networks, json.dumps(config, sort_keys=True))].append(m)
    out = []
    for first, *others in groups.values():
        for other in others:
            a = {r.seed: r for r in methods[first].runs}
            b = {r.seed: r for r in methods[other].runs}
            same = []
            for seed in sorted(set(a) & set(b)):
                x = [d["eval_return"] for d in a[seed].designs if d["source"] == SOURCE_INITIAL]
                y = [d["eval_return"] for d in b[seed].designs if d["source"] == SOURCE_INITIAL]
                n = min(len(x), len(y))
                if n:
                    same.append(bool(np.allclose(x[:n], y[:n], rtol=1e-9, atol=0.0)))
            if same:
                out.append(InitialMatch(first, other, identical=sum(same), shared=len(same)))
    return out


def comparisons(
    env_id: str,
    methods: dict[str, MethodStats],
    pairs: Sequence[tuple[str, str]],
    *,
    paper: bool = True,
) -> list[Comparison]:
    """The :class:`Comparison` of each pair of ``pairs`` whose two methods the table has
    (``paper``: with the paper's p-value where it prints one; ``False`` for an ablation)."""
    return [
        Comparison(
            a,
            b,
            p_later=_welch(methods[a].later_means, methods[b].later_means),
            p_all=_welch(methods[a].seed_means, methods[b].seed_means),
            paper_p_value=_arm_paper_p(env_id, a, b) if paper else None,
            p_initial=_welch(methods[a].initial_means, methods[b].initial_means),
            **_later_ranks(methods[a].later_means, methods[b].later_means),
        )
        for a, b in pairs
        if a in methods and b in methods
    ]
