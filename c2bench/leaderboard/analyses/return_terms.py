"""What the later designs' evaluation returns are made of (:attr:`Table.return_terms`)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from c2algos.codesign.records import SOURCE_INITIAL
from c2bench.leaderboard.model import MethodStats, ReturnTerms
from c2bench.rundir import finite

SURVIVAL_TERMS = ("reward_survive", "reward_healthy", "reward_constant")  # per step alive
FORWARD_TERMS = ("reward_forward",)


def return_terms(methods: dict[str, MethodStats]) -> dict[str, ReturnTerms]:
    """The :class:`ReturnTerms` of every method whose later designs recorded reward terms."""
    out = {}
    for m, s in methods.items():
        sums: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
        for run in s.runs:
            for d in run.designs:
                if d.get("source") == SOURCE_INITIAL or not isinstance(
                    d.get("eval_reward_terms"), list
                ):
                    continue
                for terms in d["eval_reward_terms"]:
                    if not isinstance(terms, dict) or not all(finite(v) for v in terms.values()):
                        continue
                    fwd = sum(v for k, v in terms.items() if k in FORWARD_TERMS)
                    alive = sum(v for k, v in terms.items() if k in SURVIVAL_TERMS)
                    total = sum(terms.values())
                    for part, v in (("f", fwd), ("s", alive), ("o", total - fwd - alive)):
                        sums[part][run.seed].append(v)
                    sums["t"][run.seed].append(total)
        if sums:
            mean = {p: {k: float(np.mean(v)) for k, v in sums[p].items()} for p in "fsot"}
            out[m] = ReturnTerms(mean["f"], mean["s"], mean["o"], mean["t"])
    return out
