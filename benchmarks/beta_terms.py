"""What moves beta: the proportional and derivative terms of a run's adaptive BC weight.

The individual's beta (Eq. 13, or a rule of :mod:`c2algos.beta`) is a function of the returns
of its training episodes on the current design. This script replays each design's returns from
its training-episode rows (``RunRecord.episodes``) through the run's own
:class:`~c2algos.beta.BetaController` (``RunConfig.beta_controller``) and splits beta into its
two terms, exactly: the same controller with ``kd = 0`` gives ``beta_init + P`` and with
``kp = 0`` gives ``beta_init + D`` (the reference and scale that a rule keeps do not depend on
the gains; "official" and "relative" add both terms to the fixed base, so
``beta = beta_init + P + D`` wherever no clip binds). It prints, per run and then over the
runs of each (group, method):

* replay: the largest difference between the replayed and the logged beta (0 up to rounding
  if the replay reads the run right);
* mean beta, mean P, mean D over the episodes (a run logs, for each episode, the beta
  that its return set);
* P > 0: the share of episodes whose proportional term is positive (the return above the
  rule's reference: the design's moving average for "relative", R_target otherwise).

    python benchmarks/beta_terms.py benchmarks/results/ablations benchmarks/results/tenth
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2algos.codesign import METHODS, RunConfig
from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs


def replay(run: RunRecord) -> dict[str, np.ndarray] | None:
    """Per individual episode: logged beta, replayed beta, P and D (None: no adaptive beta)."""
    if METHODS[run.method].individual != "adaptive_bc":
        return None  # no adaptive beta (a fixed term, or no BC term at all)
    config = RunConfig.from_dict(run.config)
    if config.beta_rule not in ("relative", "official"):
        return None  # the accumulating rules do not split into two additive terms
    by_design: dict[int, list[dict]] = defaultdict(list)
    for row in run.episodes:
        if row["collector"] == "individual" and row.get("beta") is not None:
            by_design[row["iteration"]].append(row)
    if not by_design:
        return None
    columns: dict[str, list[float]] = defaultdict(list)
    for rows in by_design.values():
        # A new design resets the controller (c2algos.codesign.trainer): fresh ones per design.
        both = config.beta_controller()
        p_only = dataclasses.replace(config, beta_kd=0.0).beta_controller()
        d_only = dataclasses.replace(config, beta_kp=0.0).beta_controller()
        for row in rows:  # a run logs the beta that the episode's return set
            for c in (both, p_only, d_only):
                c.update(float(row["return"]))
            columns["logged"].append(float(row["beta"]))
            columns["replayed"].append(both.beta)
            columns["p"].append(p_only.beta - both.beta_init)
            columns["d"].append(d_only.beta - both.beta_init)
    return {k: np.asarray(v) for k, v in columns.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("roots", nargs="+", type=Path, help="results folders (c2 bench --out)")
    args = parser.parse_args()
    header = f"{'run':58s} {'replay':>7s} {'beta':>6s} {'P':>7s} {'D':>6s} {'P > 0':>6s}"
    pooled: dict[tuple, list[dict]] = defaultdict(list)
    for root in args.roots:
        runs, _ = read_runs(root, read_experiment(root)[0])
        print(f"\n{root}\n{header}")
        for run in sorted(runs, key=lambda r: r.label):
            if not run.complete or (terms := replay(run)) is None:
                continue
            pooled[(root.name, run.group, run.env_id, run.method)].append(terms)
            print(_row(run.label, terms))
    print(f"\nper (folder, group, env, method), all episodes of its runs\n{header}")
    for key, parts in pooled.items():
        terms = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        print(_row("/".join(filter(None, key)) + f" ({len(parts)} runs)", terms))


def _row(label: str, t: dict[str, np.ndarray]) -> str:
    error = np.max(np.abs(t["replayed"] - t["logged"]))
    return (
        f"{label:58s} {error:7.1e} {t['logged'].mean():6.3f} {t['p'].mean():+7.3f} "
        f"{t['d'].mean():+6.3f} {np.mean(t['p'] > 0):6.0%}"
    )


if __name__ == "__main__":
    main()
