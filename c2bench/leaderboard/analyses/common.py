"""What several analyses share: control arms' method names, the pair check, small means."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from c2algos.codesign.records import RUN_KEYS
from c2bench.leaderboard.model import MethodStats, PairCheck
from c2bench.leaderboard.paper_table import PAPER_P_VALUES
from c2bench.leaderboard.stats import mannwhitney_pvalue, probability_of_improvement, welch_pvalue

# Settings that say which run it is, not how it ran (left out of the per-method differences).
_IDENTITY = (*RUN_KEYS, "device", "description")


def _paper_p_value(env_id: str, a: str, b: str) -> float | None:
    table = PAPER_P_VALUES.get(env_id, {})
    return table.get((a, b), table.get((b, a)))


def arm_of(method: str) -> tuple[str, str]:
    """``(ARM, METHOD)`` of a control arm's ``ARM/METHOD``; ``("", METHOD)`` of a group's own."""
    arm, _, base = method.rpartition("/")
    return arm, base


def pair_check(env_id: str, a: str, b: str, per_seed: dict[str, dict[int, float]]) -> PairCheck:
    """``a`` against ``b`` on their per-seed means ``per_seed[method]`` (both non-empty); the
    paper's p is that of the methods the names stand for (a control arm's ``ARM/c2``: c2)."""
    x, y = list(per_seed[a].values()), list(per_seed[b].values())
    return PairCheck(
        a,
        b,
        mean_a=float(np.mean(x)),
        mean_b=float(np.mean(y)),
        n_a=len(x),
        n_b=len(y),
        p=welch_pvalue(x, y),
        paper_p=_arm_paper_p(env_id, a, b),
        p_exact=mannwhitney_pvalue(x, y),
        poi=probability_of_improvement(x, y),
    )


def _arm_paper_p(env_id: str, a: str, b: str) -> float | None:
    """The paper's p of two methods of the same arm (or both the group's own)."""
    (arm_a, base_a), (arm_b, base_b) = arm_of(a), arm_of(b)
    return _paper_p_value(env_id, base_a, base_b) if arm_a == arm_b else None


def _later(methods: dict[str, MethodStats]) -> dict[str, dict[int, float]]:
    return {m: s.later_means for m, s in methods.items() if s.later_means}


def _arms(methods: dict[str, MethodStats]) -> list[str]:
    """The group's own methods (``""``) and each control arm, in the table's order."""
    return list(dict.fromkeys(arm_of(m)[0] for m in methods))


def _in_arm(arm: str, method: str) -> str:
    return f"{arm}/{method}" if arm else method


def _mean_or_none(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _welch(a: dict[int, float], b: dict[int, float]) -> float | None:
    return welch_pvalue(list(a.values()), list(b.values()))
