"""Where the design search goes: bound-sitting and surrogate-vs-return rank, per method.

Issue 13 found, with two initial designs, that 84 % (HalfCheetah) and 99 % (quadruped) of the
optimised design coordinates sat exactly on a bound of the design box, and that the surrogate's
score ranked the designs' evaluation returns no better than chance. This script measures both
on the complete runs of a results folder, per group (an arm of a question, such as a design
guard, is a group of its own) and method that records a surrogate score:

* on bound: the share of the optimised designs' coordinates within ``--tol`` of the low or high
  bound of the env's ``morph_space``, per seed, then mean and range over seeds;
* at a corner: the share of the optimised designs with every coordinate on a bound (issue 47:
  GP-UCB on the TD3+BC surrogate put 74 of 75 of c2's later Ant designs at the all-max corner),
  per seed, then mean and range;
* Spearman: per seed, the rank correlation between each optimised design's ``surrogate`` score
  and its ``eval_return``, then mean and range over seeds. Scores and returns both rise as the
  policy trains, so a positive value mixes "ranks designs" with "both grow over iterations".

    python benchmarks/design_search_diagnostics.py benchmarks/results/tenth
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.stats import spearmanr

import c2envs  # noqa: F401  (registers the C2 envs)
from c2algos.codesign.records import SOURCE_OPTIMIZED
from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs


def optimised_designs(run: RunRecord) -> list[dict]:
    return [d for d in run.designs if d["source"] == SOURCE_OPTIMIZED]


def run_diagnostics(run: RunRecord, low: np.ndarray, high: np.ndarray, tol: float) -> tuple:
    """(share of optimised coordinates on a bound, share of optimised designs at a corner of
    the box, Spearman of surrogate vs eval return)."""
    optimised = optimised_designs(run)
    designs = np.array([list(d["morph"].values()) for d in optimised])
    on_bound = (np.abs(designs - low) <= tol) | (np.abs(designs - high) <= tol)
    scores = [d["surrogate"] for d in optimised]
    returns = [d["eval_return"] for d in optimised]
    rho = float(spearmanr(scores, returns).statistic) if len(set(scores)) > 1 else float("nan")
    return float(on_bound.mean()), float(on_bound.all(axis=1).mean()), rho


def spread(values: list[float]) -> str:
    return f"{np.mean(values):.2f} [{min(values):.2f}, {max(values):.2f}]"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("root", type=Path, help="a results folder (c2 bench run --out)")
    parser.add_argument("--tol", type=float, default=1e-3, help="distance that counts as on it")
    args = parser.parse_args(argv)
    experiment, _ = read_experiment(args.root)  # the groups (else one group's runs are duplicates)
    runs, _ = read_runs(args.root, experiment)
    by_table: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for run in runs:
        optimised = optimised_designs(run)
        if run.complete and optimised and all(d["surrogate"] is not None for d in optimised):
            by_table[(run.group, run.env_id, run.method)].append(run)
    print(
        "| group | env | method | seeds | optimised coordinates on a bound "
        "| optimised designs at a corner | Spearman(surrogate, return) |"
    )
    print("|---|---|---|---|---|---|---|")
    boxes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for (group, env_id, method), table_runs in sorted(by_table.items()):
        if env_id not in boxes:
            env = gym.make(env_id, **table_runs[0].config.get("env_kwargs", {}))
            space = env.unwrapped.morph_space
            boxes[env_id] = (space.low, space.high)
            env.close()
        shares, corners, rhos = zip(
            *(run_diagnostics(run, *boxes[env_id], args.tol) for run in table_runs), strict=True
        )
        print(
            f"| {group or '-'} | {env_id} | {method} | {len(table_runs)} | {spread(list(shares))} "
            f"| {spread(list(corners))} | {spread(list(rhos))} |"
        )


if __name__ == "__main__":
    main()
