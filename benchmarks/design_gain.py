"""Where a design's return comes from: the population's start and the individual's gain.

On every design the first ``pop_warmup_episodes`` training episodes (3 by default) are collected
by the population network's policy, before any update on that design; the individual then starts
from that network (C2 copies it with its BC term, ``c2_direct_copy`` into a plain TD3, coadapt
into its TD3 or SAC individual) and trains on the design. So a design's evaluation return splits
into

* start: the mean return of its population episodes (the population's zero-shot level on the new
  design, with the exploration noise of a training episode);
* gain: the design's ``eval_return`` minus its start (what the individual adds on the design).

Two sets of designs, each a table:

* initial: the fixed initial designs after the first (the first has an untrained population).
  Every method's population has learnt from the same kind of schedule on them, so their starts
  show whether the individuals' data already differ, and their gains how fast each individual
  improves over the long initial training (``initial_episodes`` per design);
* later: the designs the method chose (``episodes_per_design`` each).

Per run: the mean of each over the set; per (group, env, method): mean ± std over seeds, then
Welch's t-test over seeds for every pair of methods of one table. Methods without population
episodes (a single network) are left out.

    python benchmarks/design_gain.py benchmarks/results/tenth
"""

from __future__ import annotations

import argparse
import itertools
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2algos.codesign.records import SOURCE_INITIAL
from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs
from c2bench.leaderboard.stats import format_p, mean_std, welch_pvalue

DESIGN_SETS = ("initial", "later")


def start_and_gain(run: RunRecord, designs: str = "later") -> tuple[float, float] | None:
    """Mean start and mean gain over one set of the run's designs (a key of
    :data:`DESIGN_SETS`; None: no such designs, or no population episodes on them)."""
    warmup: dict[int, list[float]] = defaultdict(list)
    for e in run.episodes:
        if e["collector"] == "population":
            warmup[e["iteration"]].append(float(e["return"]))
    if designs == "initial":
        chosen = [d for d in run.designs if d["source"] == SOURCE_INITIAL and d["iteration"] > 0]
    else:
        chosen = [d for d in run.designs if d["source"] != SOURCE_INITIAL]
    if not chosen or any(d["iteration"] not in warmup for d in chosen):
        return None
    starts = np.array([np.mean(warmup[d["iteration"]]) for d in chosen])
    gains = np.array([float(d["eval_return"]) for d in chosen]) - starts
    return float(starts.mean()), float(gains.mean())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("root", type=Path, help="a results folder (c2 bench run --out)")
    args = parser.parse_args(argv)
    runs, _ = read_runs(args.root, read_experiment(args.root)[0])
    for designs in DESIGN_SETS:
        print_tables(runs, designs)


def print_tables(runs: list[RunRecord], designs: str) -> None:
    """One table per (group, env) of start, gain and their sum over one set of designs."""
    tables: dict[tuple[str, str], dict[str, list[tuple[float, float]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for run in runs:
        if run.complete and (split := start_and_gain(run, designs)) is not None:
            tables[(run.group, run.env_id)][run.method].append(split)
    for (group, env_id), methods in sorted(tables.items()):
        print(f"\n{group or '(no group)'} / {env_id}: {designs} designs")
        print(f"| method | seeds | start | gain | eval return ({designs}) |")
        print("|---|---|---|---|---|")
        for method, splits in methods.items():
            start, gain = np.asarray(splits).T
            print(
                f"| {method} | {len(splits)} | {_spread(start)} | {_spread(gain)} "
                f"| {_spread(start + gain)} |"
            )
        for a, b in itertools.combinations(methods, 2):
            (start_a, gain_a), (start_b, gain_b) = (
                np.asarray(methods[a]).T,
                np.asarray(methods[b]).T,
            )
            print(
                f"{a} vs {b}: start p = {format_p(welch_pvalue(start_a, start_b))}, "
                f"gain p = {format_p(welch_pvalue(gain_a, gain_b))}"
            )


def _spread(values: np.ndarray) -> str:
    mean, std = mean_std(values)
    return f"{mean:.0f}" if std is None else f"{mean:.0f} ± {std:.0f}"


if __name__ == "__main__":
    main()
