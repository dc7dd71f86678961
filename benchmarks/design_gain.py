"""Where a later design's return comes from: the population's start and the individual's gain.

On every design the first ``pop_warmup_episodes`` training episodes (3 by default) are collected
by the population network's policy, before any update on that design; the individual then starts
from that network (C2 copies it with its BC term, ``c2_direct_copy`` into a plain TD3, coadapt
into its TD3 or SAC individual) and trains on the design. So a design's evaluation return splits
into

* start: the mean return of its population episodes (the population's zero-shot level on the new
  design, with the exploration noise of a training episode);
* gain: the design's ``eval_return`` minus its start (what the individual adds on the design).

Per run: the mean of each over its later (chosen) design iterations; per (group, env, method):
mean ± std over seeds, then Welch's t-test over seeds for every pair of methods of one table.
Methods without population episodes (a single network) are left out.

    python benchmarks/design_gain.py benchmarks/results/tenth
"""

from __future__ import annotations

import argparse
import itertools
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import ttest_ind

from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs


def start_and_gain(run: RunRecord) -> tuple[float, float] | None:
    """Mean start and mean gain over the run's later designs (None: no population episodes)."""
    starts, gains = [], []
    for design in run.designs:
        if design["source"] == "initial":
            continue
        warmup = [
            float(e["return"])
            for e in run.episodes
            if e["iteration"] == design["iteration"] and e["collector"] == "population"
        ]
        if not warmup:
            return None
        starts.append(np.mean(warmup))
        gains.append(float(design["eval_return"]) - starts[-1])
    return (float(np.mean(starts)), float(np.mean(gains))) if starts else None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("root", type=Path, help="a results folder (c2 bench run --out)")
    args = parser.parse_args(argv)
    runs, _ = read_runs(args.root, read_experiment(args.root)[0])
    tables: dict[tuple[str, str], dict[str, list[tuple[float, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for run in runs:
        if run.complete and (split := start_and_gain(run)) is not None:
            tables[(run.group, run.env_id)][run.method].append(split)
    for (group, env_id), methods in sorted(tables.items()):
        print(f"\n{group or '(no group)'} / {env_id}")
        print("| method | seeds | start | gain | eval return (later) |\n|---|---|---|---|---|")
        for method, splits in methods.items():
            start, gain = np.asarray(splits).T
            print(
                f"| {method} | {len(splits)} | {_spread(start)} | {_spread(gain)} "
                f"| {_spread(start + gain)} |"
            )
        for a, b in itertools.combinations(methods, 2):
            if min(len(methods[a]), len(methods[b])) > 1:
                p_start, p_gain = (
                    ttest_ind(x, y, equal_var=False).pvalue
                    for x, y in zip(np.asarray(methods[a]).T, np.asarray(methods[b]).T, strict=True)
                )
                print(f"{a} vs {b}: start p = {p_start:.3g}, gain p = {p_gain:.3g}")


def _spread(values: np.ndarray) -> str:
    return (
        f"{values.mean():.0f} ± {values.std(ddof=1):.0f}" if len(values) > 1 else f"{values[0]:.0f}"
    )


if __name__ == "__main__":
    main()
