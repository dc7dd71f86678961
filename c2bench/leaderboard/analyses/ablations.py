"""The paper's ablation figures, checked on per-seed means (:attr:`Table.ablation`)."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from c2bench.leaderboard.analyses.common import _arms, _in_arm, arm_of
from c2bench.leaderboard.model import AblationMethod, AblationStats, ClaimCheck, MethodStats
from c2bench.leaderboard.paper_table import PAPER_ABLATIONS, PaperAblation
from c2bench.leaderboard.stats import welch_pvalue

FIRST_EPISODES = 3  # "initial rewards" of the initialisation ablation: the first 3 per design


# ----------------------------------------------------------------------------- ablations
def ablation_stats(kind: str, methods: dict[str, MethodStats]) -> AblationStats:
    """The paper's ablation ``kind`` on the runs of a table."""
    spec = PAPER_ABLATIONS[kind]
    runs = [r for s in methods.values() for r in s.runs]
    iterations = sorted({d["iteration"] for r in runs for d in r.designs})
    read = iterations[1:] if spec.skip_first_design else iterations
    designs = {}
    for r in runs:
        for d in r.designs:
            designs.setdefault(d["iteration"], d["morph"])
    order = [m for m in spec.labels if m in methods] + [m for m in methods if m not in spec.labels]
    stats = {m: _ablation_method(methods[m], spec, read) for m in order}
    claims = []
    for arm in _arms(methods):
        for a, b in spec.claims:
            # A control arm repeats the group with one change: its method stands in for the
            # group's where it has one, and a claim is the arm's if it involves one of them.
            ma, mb = (_in_arm(arm, m) if _in_arm(arm, m) in stats else m for m in (a, b))
            if ma in stats and mb in stats and (not arm or arm in (arm_of(ma)[0], arm_of(mb)[0])):
                sa, sb = stats[ma].score, stats[mb].score
                claims.append(
                    ClaimCheck(
                        ma,
                        mb,
                        float(np.mean(list(sa.values()))) if sa else None,
                        float(np.mean(list(sb.values()))) if sb else None,
                        welch_pvalue(list(sa.values()), list(sb.values())),
                        arm=arm,
                    )
                )
    return AblationStats(kind, spec, iterations, read, designs, stats, claims)


def _ablation_method(s: MethodStats, spec: PaperAblation, read: list[int]) -> AblationMethod:
    train: dict[int, list[list[float]]] = defaultdict(list)
    collected: dict[int, list[bool]] = {}
    eval_ind: dict[int, list[float]] = defaultdict(list)
    eval_pop: dict[int, list[float]] = defaultdict(list)
    score, first = {}, {}
    for run in s.runs:
        by_iteration: dict[int, list[dict[str, Any]]] = defaultdict(list)
        for row in run.episodes:
            by_iteration[row["iteration"]].append(row)
        for i, rows in by_iteration.items():
            train[i].append([row["return"] for row in rows])
            collected.setdefault(i, [row["collector"] == "population" for row in rows])
        for d in run.designs:
            eval_ind[d["iteration"]].append(float(d["eval_return"]))
            if d.get("eval_return_population") is not None:
                eval_pop[d["iteration"]].append(float(d["eval_return_population"]))
        own = [
            [row["return"] for row in by_iteration[i] if row["collector"] != "population"]
            for i in read
        ]
        own = [v for v in own if v]
        if spec.quantity == "population":
            values = [
                d["eval_return_population"]
                for d in run.designs
                if d["iteration"] in read and d.get("eval_return_population") is not None
            ]
            if values:
                score[run.seed] = float(np.mean(values))
        elif own:
            score[run.seed] = float(np.mean(np.concatenate(own)))
        if own:
            first[run.seed] = float(np.mean([np.mean(v[:FIRST_EPISODES]) for v in own]))
    return AblationMethod(
        method=s.method,
        label=_ablation_label(s.method, spec),
        train=dict(train),
        population_collected=collected,
        eval_individual=dict(eval_ind),
        eval_population=dict(eval_pop),
        score=score,
        first=first,
    )


def _ablation_label(method: str, spec: PaperAblation) -> str:
    """The paper's name of ``method``; a control arm's ``ARM/METHOD`` as ``NAME [ARM]``."""
    arm, _, own = method.rpartition("/")
    label = spec.labels.get(own, own)
    return f"{label} [{arm}]" if arm else label
