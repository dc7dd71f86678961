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

``--rule NAME`` replays the same returns through another rule (the run's other settings kept),
e.g. the default ``"derived"`` on runs made with ``"relative"``: a counterfactual, since the
returns were produced under the run's own beta. Rules are looked up by name in
:data:`c2algos.beta.RULE_CLASSES`; those that are not ``additive`` (the accumulating
``"derived"``, ``"paper"``, ``"zhao"``) do not split into two terms: P and D are left blank, and
the replay column compares with the log only for the run's own rule.

    python benchmarks/beta_terms.py benchmarks/results/ablations benchmarks/results/tenth
    python benchmarks/beta_terms.py benchmarks/results/tenth --rule derived
    python benchmarks/beta_terms.py benchmarks/results/tenth --rule official --target-return 10000
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2algos.beta import RULE_CLASSES, RULES
from c2algos.codesign import METHODS
from c2bench import RunSettings
from c2bench.leaderboard.reading import RunRecord, read_experiment, read_runs


def replay(
    run: RunRecord, rule: str | None = None, target_return: float | None = None
) -> dict[str, np.ndarray] | None:
    """Per individual episode: logged beta, replayed beta, P and D (None: no adaptive beta).

    Args:
        run: a complete run.
        rule: replay through this rule instead of the run's own (None: the run's).
        target_return: ``R_target`` of the target rules instead of the run's.
    """
    if METHODS[run.method].individual != "adaptive_bc":
        return None  # no adaptive beta (a fixed term, or no BC term at all)
    config = RunSettings.from_saved(run.config).config
    config = dataclasses.replace(
        config,
        beta_rule=rule or config.beta_rule,
        beta_target_return=config.beta_target_return if target_return is None else target_return,
    )
    additive = RULE_CLASSES[config.beta_rule].additive  # beta = beta_init + P + D
    rows = [r for r in run.episodes if r["collector"] == "individual" and r.get("beta") is not None]
    if not rows:
        return None
    # One controller per run, told of each new design as the trainer tells it
    # (BetaController.start_design); kd = 0 and kp = 0 give the two terms of additive rules.
    both = config.beta_controller()
    p_only = dataclasses.replace(config, beta_kd=0.0).beta_controller()
    d_only = dataclasses.replace(config, beta_kp=0.0).beta_controller()
    columns: dict[str, list[float]] = defaultdict(list)
    design = None
    for row in rows:  # a run logs the beta that the episode's return set
        for c in (both, p_only, d_only):
            if row["iteration"] != design:
                c.start_design()
            c.update(float(row["return"]))
        design = row["iteration"]
        counterfactual = rule is not None or target_return is not None
        columns["logged"].append(np.nan if counterfactual else float(row["beta"]))
        columns["replayed"].append(both.beta)
        columns["p"].append(p_only.beta - both.beta_init if additive else np.nan)
        columns["d"].append(d_only.beta - both.beta_init if additive else np.nan)
    return {k: np.asarray(v) for k, v in columns.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("roots", nargs="+", type=Path, help="results folders (c2 bench --out)")
    parser.add_argument(
        "--rule", choices=sorted(RULES), help="replay through this rule instead of the run's own"
    )
    parser.add_argument(
        "--target-return", type=float, help="R_target of the target rules instead of the run's"
    )
    args = parser.parse_args()
    header = f"{'run':58s} {'replay':>7s} {'beta':>6s} {'P':>7s} {'D':>6s} {'P > 0':>6s}"
    pooled: dict[tuple, list[dict]] = defaultdict(list)
    for root in args.roots:
        runs, _ = read_runs(root, read_experiment(root)[0])
        print(f"\n{root}\n{header}")
        for run in sorted(runs, key=lambda r: r.label):
            if not run.complete or (terms := replay(run, args.rule, args.target_return)) is None:
                continue
            pooled[(root.name, run.group, run.env_id, run.method)].append(terms)
            print(_row(run.label, terms))
    print(f"\nper (folder, group, env, method), all episodes of its runs\n{header}")
    for key, parts in pooled.items():
        terms = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        print(_row("/".join(filter(None, key)) + f" ({len(parts)} runs)", terms))


def _row(label: str, t: dict[str, np.ndarray]) -> str:
    """One table row; blank where a counterfactual or accumulating rule has no such column."""
    error = np.max(np.abs(t["replayed"] - t["logged"]))
    split = not np.isnan(t["p"]).any()
    cells = [
        f"{error:7.1e}" if np.isfinite(error) else " " * 7,
        f"{t['replayed'].mean():6.3f}",
        f"{t['p'].mean():+7.3f}" if split else " " * 7,
        f"{t['d'].mean():+6.3f}" if split else " " * 6,
        f"{np.mean(t['p'] > 0):6.0%}" if split else " " * 6,
    ]
    return f"{label:58s} " + " ".join(cells)


if __name__ == "__main__":
    main()
