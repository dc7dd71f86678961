"""The budget of a table's runs (:attr:`Table.budget`) and the budget-matched returns: the best
evaluation return so far against env steps (:attr:`Table.budget_matched`)."""

from __future__ import annotations

import numpy as np

from c2bench.leaderboard.model import (
    BUDGET_CONFIG,
    Budget,
    BudgetCurve,
    BudgetMatched,
    MethodStats,
    cell,
)
from c2bench.leaderboard.reading import RunRecord

BUDGET_POINTS = (0.25, 0.5, 1.0)  # budget-matched cells, as shares of the common budget


def table_budget(runs: list[RunRecord]) -> Budget:
    """The budget of ``runs`` (one table's, which share it): the first run's config and the
    mean env steps and design-iteration wall time of the complete runs."""
    config = runs[0].config
    done = [r for r in runs if r.complete and r.designs]
    steps = [int(r.designs[-1]["env_steps"]) for r in done]
    seconds = [sum(float(d.get("wall_time_s", 0.0)) for d in r.designs) for r in done]
    return Budget(
        config={k: config[k] for k in BUDGET_CONFIG if k in config},
        env_steps=float(np.mean(steps)) if done else None,
        design_seconds=float(np.mean(seconds)) if done else None,
    )


def best_so_far(run: RunRecord, steps: float) -> float | None:
    """The best eval return among the run's design records within ``steps`` env steps;
    ``None`` before its first record or past its last (it did not spend that budget)."""
    records = [d for d in run.designs if d["env_steps"] <= steps]
    if not records or steps > run.designs[-1]["env_steps"]:
        return None
    return max(float(d["eval_return"]) for d in records)


def budget_matched(methods: dict[str, MethodStats], n_grid: int = 100) -> BudgetMatched | None:
    runs = [r for s in methods.values() for r in s.runs]
    if not runs:
        return None
    budget = int(min(r.designs[-1]["env_steps"] for r in runs))
    points = [int(round(budget * share)) for share in BUDGET_POINTS]
    cells = {
        m: [cell([v for r in s.runs if (v := best_so_far(r, p)) is not None]) for p in points]
        for m, s in methods.items()
    }
    top = max(r.designs[-1]["env_steps"] for r in runs)
    grid = np.linspace(0, top, n_grid)
    curves = {}
    for m, s in methods.items():
        stats = [cell([v for r in s.runs if (v := best_so_far(r, x)) is not None]) for x in grid]
        # Only where every seed has a value: a mean over changing seeds would jump.
        keep = [i for i, c in enumerate(stats) if c is not None and c.n == len(s.runs)]
        curves[m] = BudgetCurve(
            steps=grid[keep],
            mean=np.array([stats[i].mean for i in keep]),
            std=np.array([stats[i].std or 0.0 for i in keep]),
            n=np.array([stats[i].n for i in keep]),
        )
    return BudgetMatched(budget=budget, points=points, cells=cells, curves=curves)
