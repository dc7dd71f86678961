"""Aggregating checked runs into the leaderboard's tables: numbers only, no sentences.

This module groups the runs into tables (:func:`build_report`, :func:`build_table`); the
dataclasses are :mod:`~c2bench.leaderboard.model`'s and each statistic below is computed by
one module of :mod:`~c2bench.leaderboard.analyses` (every name they define is re-exported
here, so ``from c2bench.leaderboard.aggregate import PairCheck`` keeps working).

A *table* holds the runs of one group and *task* at one budget (runs at different budgets are
never pooled: :mod:`~c2bench.leaderboard.reading` flags them). The task is the env id with its
env arguments (``env_kwargs``: the ground of :mod:`c2envs.terrain`, a mass model, ...): runs of
one group and env with different env arguments are different tasks, in tables of their own,
titled and named by their arguments (``C2HalfCheetah-v0 (terrain=rough)``, slug
``..._terrain-rough``) when a group and env has more than one. A group with a
``reference_group`` is a control arm of that group: its runs join that group's tables as
methods ``GROUP/METHOD`` (:func:`control_arms`). Design iterations are 0-based, as in
``designs.jsonl``; the paper's ``#k`` is our iteration ``k - 1``. Method names come from the
experiment file, the runs and the method registry (:data:`c2algos.codesign.METHODS`), never
from a list here; the paper's names are the paper's table's
(:mod:`~c2bench.leaderboard.paper_table`). The words are :mod:`~c2bench.leaderboard.render`'s.

Statistics (see :mod:`~c2bench.leaderboard.stats`):

* iteration ``k``: mean +- std (ddof=1) over seeds of the ``eval_return`` of the design
  chosen at design iteration k, with the number of seeds that reached it. Columns are every
  iteration for runs of up to :data:`ALL_COLUMNS` iterations, else iterations 1, 3, ..., 19
  (the paper's #2, #4, ..., #20) up to the last one present, plus that last one when it is
  even; the mean and IQM are over every iteration either way.
* initial / later: each seed's mean over its initial-design iterations (``source`` initial,
  the same designs for every method and seed) and over the later ones (chosen by the method:
  optimized, random or from a sequence); then mean +- std over seeds. The comparison between
  methods is on the later iterations: the initial ones are identical between methods that
  train the same networks (``c2`` and ``random``).
* the paper's layout: per seed, the mean over the paper's columns (our iterations 1, 3, ...,
  19), as the paper's "Mean" is the mean of its ten columns.
* IQM: interquartile mean of the per-seed means, with a 95 % percentile CI from a stratified
  bootstrap (10,000 replicates, seed 0).
* p-values: Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``) on per-seed means, so
  seeds are the independent samples. The paper's p-values instead treat its ten column means
  as samples (a Student t-test, see :mod:`~c2bench.leaderboard.paper_table`). A pair of the
  paper's ordering "appears" only where it differs at p < 0.05 in the paper's direction
  (:class:`PairCheck`).
* budget-matched: each seed's best eval return so far against the env steps it has used
  (``env_steps`` of each design record, cumulative), mean over the seeds that got that far.
* beta: the individual's BC weight per training episode (``episodes.csv``), the share of
  episodes with beta strictly inside (0, 1), and its mean over the episodes of the initial
  and of the later designs.
* surrogate fidelity (``probe.jsonl``, where a run has one): per design iteration, the
  Spearman correlation between the surrogate's scores of the held-out probe designs and the
  population policy's zero-shot returns on them, and the overestimation, the mean of score
  minus realised discounted return; per seed, their means over its iterations; Welch's test
  on those per-seed means between methods.
* ablations: the paper's reading of its ablation figure checked on per-seed means (the
  population policy's evaluation return, or the individual's training-episode returns, over
  the designs the paper reads), with Welch p-values.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from c2algos.codesign import METHODS
from c2bench.leaderboard.analyses.ablations import (
    FIRST_EPISODES,
    _ablation_label,
    _ablation_method,
    ablation_stats,
)
from c2bench.leaderboard.analyses.beta import beta_stats
from c2bench.leaderboard.analyses.budget import (
    BUDGET_POINTS,
    best_so_far,
    budget_matched,
    table_budget,
)
from c2bench.leaderboard.analyses.common import (
    _IDENTITY,
    _arms,
    _in_arm,
    _later,
    _mean_or_none,
    _paper_p_value,
    arm_of,
    pair_check,
)
from c2bench.leaderboard.analyses.cross_ground import cross_ground
from c2bench.leaderboard.analyses.normalised import normalised_scores
from c2bench.leaderboard.analyses.paper import ordering_checks, paper_means, paper_pairs
from c2bench.leaderboard.analyses.probe import (
    _mean_scale,
    _probe_iteration,
    probe_comparisons,
    probe_stats,
    read_probes,
)
from c2bench.leaderboard.analyses.registry import compute_extras
from c2bench.leaderboard.analyses.retrain import retrain_stats
from c2bench.leaderboard.analyses.return_terms import FORWARD_TERMS, SURVIVAL_TERMS, return_terms
from c2bench.leaderboard.analyses.returns import (
    ALL_COLUMNS,
    _later_ranks,
    _means,
    _networks,
    comparisons,
    initial_matches,
    method_settings,
    method_stats,
    table_columns,
)
from c2bench.leaderboard.experiment import Group, default_compare, plan_runs
from c2bench.leaderboard.model import (
    SIGNIFICANT,
    AblationMethod,
    AblationStats,
    BetaStats,
    Budget,
    BudgetCurve,
    BudgetMatched,
    Cell,
    ClaimCheck,
    Comparison,
    InitialMatch,
    MethodStats,
    NormalisedScores,
    OrderingCheck,
    PairCheck,
    PaperPValue,
    PaperReference,
    ProbeStats,
    Report,
    RetrainStats,
    ReturnTerms,
    RunSummary,
    Scale,
    Table,
    cell,
    relative,
)
from c2bench.leaderboard.paper_table import PAPER_TABLE
from c2bench.leaderboard.reading import (
    Problem,
    RunRecord,
    differing_keys,
    read_experiment,
    read_runs,
)
from c2bench.leaderboard.retrain import read_retrains

__all__ = [
    # the model (c2bench.leaderboard.model)
    "SIGNIFICANT", "AblationMethod", "AblationStats", "BetaStats", "Budget", "BudgetCurve",
    "BudgetMatched", "Cell", "ClaimCheck", "Comparison", "InitialMatch", "MethodStats",
    "NormalisedScores", "OrderingCheck", "PairCheck", "PaperPValue", "PaperReference",
    "ProbeStats", "Report", "RetrainStats", "ReturnTerms", "RunSummary", "Scale", "Table", "cell",
    "relative",
    # the analyses (c2bench.leaderboard.analyses.*)
    "ALL_COLUMNS", "BUDGET_POINTS", "FIRST_EPISODES", "FORWARD_TERMS", "SURVIVAL_TERMS",
    "ablation_stats", "arm_of", "comparisons", "best_so_far", "beta_stats", "budget_matched",
    "initial_matches", "method_settings", "method_stats", "normalised_scores",
    "ordering_checks", "pair_check", "paper_means", "paper_pairs", "probe_comparisons",
    "probe_stats", "read_probes", "retrain_stats", "return_terms", "table_budget",
    "table_columns",
    # read by this module, importable from here as before
    "Problem", "RunRecord",
    # this module's
    "arm_method", "build_report", "build_table", "control_arms",
]  # fmt: skip
# The private helpers stay importable from here as before (their homes: analyses.common etc.).
_PRIVATE = (
    _ablation_label, _ablation_method, _arms, _in_arm, _later, _later_ranks, _mean_or_none,
    _mean_scale, _means, _networks, _paper_p_value, _probe_iteration, _IDENTITY,
)  # fmt: skip


def _method_order(methods: set[str], preferred: Sequence[str]) -> list[str]:
    """The experiment's order, else the registry's; other methods sorted after."""
    return [m for m in preferred if m in methods] + sorted(methods - set(preferred))


def _variants(budget_keys: Sequence[str]) -> dict[str, str]:
    """Budget key -> the values that set it apart from the others ("" when alone)."""
    if len(budget_keys) < 2:
        return dict.fromkeys(budget_keys, "")
    configs = {key: json.loads(key) for key in budget_keys}
    differ = differing_keys(list(budget_keys))

    def show(key: str, value: Any) -> str:
        text = value if key == "profile" else json.dumps(value)
        return f"{key} {text if len(text) <= 40 else text[:37] + '...'}"

    return {key: ", ".join(show(k, c[k]) for k in differ) for key, c in configs.items()}


def task_key(run: RunRecord) -> str:
    """The env arguments of ``run``'s task, as one comparable string (:meth:`RunRecord.task_key`)."""
    return run.task_key()


def task_label(key: str) -> str:
    """A :func:`task_key` as people read it: ``terrain=rough, slope=5`` (``default env``)."""
    kwargs = json.loads(key)
    shown = (f"{k}={v if isinstance(v, str) else json.dumps(v)}" for k, v in kwargs.items())
    return ", ".join(shown) or "default env"


def _task_slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "-", label.replace(", ", "_").replace("=", "-")).strip("-")


def _slug(group: str, env_id: str, budget_key: str, split: bool, task: str = "") -> str:
    parts = [*filter(None, [group]), env_id.replace(":", "_")]
    if task:
        parts.append(_task_slug(task))
    if split:
        parts.append(hashlib.sha256(budget_key.encode()).hexdigest()[:6])
    return "_".join(parts)


def build_table(
    group: str,
    env_id: str,
    runs: list[RunRecord],
    *,
    budget_key: str,
    variant: str,
    task: str = "",
    preferred: Sequence[str],
    compare: Sequence[tuple[str, str]] | None,
    ablation: str | None,
    probes: dict[Path, list[dict[str, Any]]] | None = None,
    retrains: tuple[dict[Path, list[dict[str, Any]]], dict[str, list[dict[str, Any]]]]
    | None = None,
) -> Table:
    """The table of ``runs`` (one group, env and budget); ``probes``: run directory -> its
    ``probe.jsonl`` records (:func:`read_probes`); ``retrains``: what
    :func:`~c2bench.leaderboard.retrain.read_retrains` read."""
    with_data = [r for r in runs if r.designs]
    order = _method_order({r.method for r in with_data}, preferred)
    methods = {m: method_stats(m, [r for r in with_data if r.method == m]) for m in order}
    pairs = compare if compare is not None else default_compare(tuple(order), ablation)
    rank = {m: (s.later or s.all).mean for m, s in methods.items()}
    probe = probe_stats(methods, probes or {})
    paper = not ablation and env_id in PAPER_TABLE  # the protocol of the paper's table
    table = Table(
        group=group,
        env_id=env_id,
        slug=_slug(group, env_id, budget_key, bool(variant), task),
        settings=method_settings(runs),
        runs=runs,
        budget=table_budget(runs),
        columns=table_columns(max((len(r.designs) for r in with_data), default=0)),
        methods=methods,
        comparisons=comparisons(env_id, methods, pairs, paper=not ablation),
        ordering=sorted(rank, key=rank.__getitem__, reverse=True),
        ordering_checks=ordering_checks(env_id, methods) if paper else [],
        initial_matches=[] if ablation else initial_matches(methods),
        # With a fixed design sequence no method chooses designs: nothing to budget-match.
        budget_matched=None if ablation else budget_matched(methods),
        betas=beta_stats(methods),
        ablation=ablation_stats(ablation, methods) if ablation and methods else None,
        paper_means=paper_means(methods) if paper else {},
        paper_pairs=paper_pairs(env_id, methods) if paper else [],
        probes=probe,
        probe_comparisons=probe_comparisons(env_id, probe),
        variant=variant,
        task=task,
        retrain=None if ablation or not retrains else retrain_stats(methods, *retrains, env_id),
        return_terms=return_terms(methods),
    )
    table.extras = compute_extras(table)
    return table


def control_arms(groups: dict[str, Group]) -> dict[str, list[Group]]:
    """Group name -> the groups that name it as their ``reference_group`` (its control arms)."""
    arms: dict[str, list[Group]] = defaultdict(list)
    for group in groups.values():
        if group.reference_group:
            arms[group.reference_group].append(group)
    return arms


def arm_method(arm: Group, name: str) -> str:
    """A name of ``arm``'s ``compare`` as the reference group's table knows it.

    The arm's own methods become ``ARM/METHOD``; ``REFERENCE/METHOD`` becomes ``METHOD``.
    """
    prefix = f"{arm.reference_group}/"
    return name.removeprefix(prefix) if name.startswith(prefix) else f"{arm.name}/{name}"


def build_report(root: Path, complete_only: bool = False) -> Report:
    """Read and check every run under ``root`` and compute the leaderboard.

    Args:
        root: the sweep directory.
        complete_only: leave out the runs still in progress (for a report committed beside
            the complete runs only, which a clone then reproduces).
    """
    root = Path(root)
    experiment, problems = read_experiment(root)
    runs, run_problems = read_runs(root, experiment)
    problems += run_problems
    if complete_only:
        runs = [run for run in runs if run.complete]
    probes, probe_problems = read_probes(runs)
    problems += probe_problems
    try:
        retrains = read_retrains(root, runs)
        grounds = cross_ground(root, runs)
    except (OSError, ValueError, KeyError) as err:  # a damaged retrain file: said, not fatal
        problems.append(Problem("malformed", root, f"retrain results unreadable: {err}"))
        retrains, grounds = None, []
    groups = {g.name: g for g in experiment.groups} if experiment else {}
    # (group, env) -> task (env arguments) -> budget -> runs: a task's budgets never pool.
    table_keys: dict[tuple[str, str], dict[str, dict[str, list[RunRecord]]]] = defaultdict(dict)
    arms = control_arms(groups)
    for group in groups.values():  # the experiment's order first
        for env_id in group.envs:
            if not group.reference_group:
                table_keys[(group.name, env_id)] = {}
    for run in runs:
        group = groups.get(run.group)
        if group and group.reference_group:  # a control arm, set beside the group it repeats
            table_group = group.reference_group
            run = replace(run, config={**run.config, "method": arm_method(group, run.method)})
        else:
            table_group = run.group
        tasks = table_keys[(table_group, run.env_id)]
        tasks.setdefault(task_key(run), {}).setdefault(run.budget_key(), []).append(run)
    tables = []
    for (group_name, env_id), tasks in table_keys.items():
        group = groups.get(group_name)
        preferred = list(group.methods) if group else list(METHODS)
        compare = group.compare if group else None
        for arm in arms.get(group_name, []):
            preferred += [arm_method(arm, m) for m in arm.methods]
            compare = (
                *compare,
                *((arm_method(arm, a), arm_method(arm, b)) for a, b in arm.compare),
            )
        for key, budgets in tasks.items():
            task = task_label(key) if len(tasks) > 1 else ""
            variants = _variants(list(budgets))
            for budget_key, table_runs in budgets.items():
                tables.append(
                    build_table(
                        group_name,
                        env_id,
                        table_runs,
                        budget_key=budget_key,
                        variant=variants[budget_key],
                        task=task,
                        preferred=preferred,
                        compare=compare,
                        ablation=group.ablation if group else None,
                        probes=probes,
                        retrains=retrains,
                    )
                )
    found = {r.run_dir.resolve() for r in runs}
    missing = [
        spec.label
        for spec in (plan_runs(experiment, root) if experiment else [])
        if spec.run_dir.resolve() not in found
    ]
    return Report(
        root=root,
        name=experiment.name if experiment else root.resolve().name,
        description=experiment.description if experiment else "",
        generated=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        runs=runs,
        problems=problems,
        tables=tables,
        missing=missing,
        groups={g.name: g.description for g in groups.values() if g.name},
        normalised=normalised_scores(tables),
        cross_ground=grounds,
    )
