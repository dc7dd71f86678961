"""Design quality by retraining the chosen designs from scratch (:attr:`Table.retrain`; the
files are read by :mod:`~c2bench.leaderboard.retrain`)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.model import MethodStats, RetrainStats
from c2bench.leaderboard.stats import probability_of_improvement
from c2bench.rundir import finite


def retrain_stats(
    methods: dict[str, MethodStats],
    per_run: dict[Path, list[dict[str, Any]]],
    references: dict[str, list[dict[str, Any]]],
    env_id: str,
) -> RetrainStats | None:
    """The retrain table of one table's methods (``None`` where none of its runs has one)."""
    chosen: dict[str, dict[int, float]] = defaultdict(dict)
    own: dict[str, dict[int, float]] = defaultdict(dict)
    schedules = []
    for m, s in methods.items():
        for run in s.runs:
            entries = [e for e in per_run.get(run.run_dir, []) if e.get("design") == "chosen"]
            values = [float(e["eval_return"]) for e in entries if finite(e.get("eval_return"))]
            if values:
                chosen[m][run.seed] = float(np.mean(values))
                own[m][run.seed] = float(entries[0]["run_eval_return"])
                schedules += [json.dumps(e["schedule"], sort_keys=True) for e in entries]
    if not chosen:
        return None
    shared = set(schedules)
    schedule = json.loads(shared.pop()) if len(shared) == 1 else None
    refs = [
        e
        for e in references.get(env_id.rsplit(":", 1)[-1], [])
        if json.dumps(e.get("schedule"), sort_keys=True) in set(schedules)
        and finite(e.get("eval_return"))
    ]
    default = [float(e["eval_return"]) for e in refs if e["design"] == "default"]
    by_random: dict[str, list[float]] = defaultdict(list)
    for e in refs:
        if str(e["design"]).startswith("random-"):
            by_random[e["design"]].append(float(e["eval_return"]))
    random = {k: float(np.mean(v)) for k, v in sorted(by_random.items())}
    out = RetrainStats(dict(chosen), dict(own), default, random, schedule)
    for m, values in chosen.items():
        x = list(values.values())
        out.vs_default[m] = probability_of_improvement(x, default) if default else None
        out.vs_random[m] = probability_of_improvement(x, list(random.values())) if random else None
    return out
