"""The paper's table: its ordering checked pair by pair, the pairs it tests, its layout's means
(:attr:`Table.ordering_checks`, ``paper_pairs``, ``paper_means``)."""

from __future__ import annotations

import numpy as np

from c2bench.leaderboard.analyses.common import _arms, _in_arm, _later, pair_check
from c2bench.leaderboard.model import Cell, MethodStats, OrderingCheck, PairCheck, cell
from c2bench.leaderboard.paper_table import PAPER_COMPARISONS, PAPER_ITERATIONS, paper_ordering


def ordering_checks(env_id: str, methods: dict[str, MethodStats]) -> list[OrderingCheck]:
    """The paper's ordering of the methods we have (with later iterations) against ours, with
    each consecutive pair tested: one check for the group's own methods and one for each
    control arm (its ``ARM/METHOD`` among themselves) with at least two of them."""
    later = _later(methods)
    checks = []
    for arm in _arms(methods):
        paper = [_in_arm(arm, m) for m in paper_ordering(env_id) if _in_arm(arm, m) in later]
        if len(paper) < 2:
            continue
        means = {m: float(np.mean(list(later[m].values()))) for m in paper}
        pairs = zip(paper, paper[1:], strict=False)
        checks.append(
            OrderingCheck(
                paper=paper,
                ours=sorted(paper, key=means.__getitem__, reverse=True),
                means=means,
                pairs=[pair_check(env_id, a, b, later) for a, b in pairs],
                arm=arm,
            )
        )
    return checks


def paper_pairs(env_id: str, methods: dict[str, MethodStats]) -> list[PairCheck]:
    """The pairs the paper tests (:data:`PAPER_COMPARISONS`) of which we have both methods'
    later iterations, the paper's better one first; within the group and within each arm."""
    later = _later(methods)
    rank = {m: i for i, m in enumerate(paper_ordering(env_id))}
    pairs = [sorted(pair, key=rank.__getitem__) for pair in PAPER_COMPARISONS]
    return [
        pair_check(env_id, _in_arm(arm, a), _in_arm(arm, b), later)
        for a, b in pairs
        for arm in _arms(methods)
        if _in_arm(arm, a) in later and _in_arm(arm, b) in later
    ]


def paper_means(methods: dict[str, MethodStats]) -> dict[str, Cell]:
    """Per method, mean +- std over seeds of each seed's mean over the paper's columns (our
    iterations #k - 1) that it reached, as the paper's "Mean" averages its columns."""
    columns = [k - 1 for k in PAPER_ITERATIONS]
    out = {}
    for m, s in methods.items():
        per_seed = [r.returns[[k for k in columns if k < len(r.returns)]] for r in s.runs]
        if c := cell([float(np.mean(v)) for v in per_seed if len(v)]):
            out[m] = c
    return out
