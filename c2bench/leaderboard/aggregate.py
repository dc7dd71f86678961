"""Aggregating checked runs into the leaderboard's tables: no file I/O, no drawing.

A *table* holds the runs of one group and env at one budget (runs at different budgets are
never pooled: :mod:`~c2bench.leaderboard.reading` flags them). A group with a
``reference_group`` is a control arm of that group: its runs join that group's tables as
methods ``GROUP/METHOD`` (:func:`control_arms`). Design iterations are 0-based, as in
``designs.jsonl``; the paper's ``#k`` is our iteration ``k - 1``.

Statistics (see :mod:`~c2bench.leaderboard.stats`):

* iteration ``k``: mean +- std (ddof=1) over seeds of the ``eval_return`` of the design
  chosen at design iteration k, with the number of seeds that reached it. Columns are
  iterations 1, 3, ..., 19 (the paper's #2, #4, ..., #20) up to the last one present, plus
  that last one when it is even.
* initial / later: each seed's mean over its initial-design iterations (``source`` initial,
  the same designs for every method and seed) and over the later ones (chosen by the method:
  optimized, random or from a sequence); then mean +- std over seeds. The comparison between
  methods is on the later iterations: the initial ones are identical between ``c2`` and
  ``random``.
* IQM: interquartile mean of the per-seed means, with a 95 % percentile CI from a stratified
  bootstrap (10,000 replicates, seed 0).
* p-values: Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``) on per-seed means, so
  seeds are the independent samples. The paper's p-values instead treat its ten column means
  as samples (a Student t-test, see :mod:`~c2bench.leaderboard.paper_table`).
* budget-matched: each seed's best eval return so far against the env steps it has used
  (``env_steps`` of each design record, cumulative), mean over the seeds that got that far.
* beta: the individual's BC weight per training episode (``episodes.csv``) and the share of
  episodes with beta strictly inside (0, 1).
* ablations: the paper's reading of its ablation figure checked on per-seed means (the
  population policy's evaluation return, or the individual's training-episode returns, over
  the designs the paper reads), with Welch p-values.
"""

from __future__ import annotations

import hashlib
import json
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.experiment import Group, default_compare, plan_runs
from c2bench.leaderboard.paper_table import (
    PAPER_ABLATIONS,
    PAPER_METHOD_NAMES,
    PAPER_P_VALUES,
    PAPER_TABLE,
    PaperAblation,
    paper_ordering,
)
from c2bench.leaderboard.reading import (
    Problem,
    RunRecord,
    differing_keys,
    read_experiment,
    read_runs,
)
from c2bench.leaderboard.stats import (
    Interval,
    format_p,
    iqm,
    mean_std,
    stratified_bootstrap_ci,
    welch_pvalue,
)

# Settings that say which run it is, not how it ran (left out of the per-method differences).
_IDENTITY = ("env_id", "method", "seed", "device", "description")
FIRST_EPISODES = 3  # "initial rewards" of the initialisation ablation: the first 3 per design
BUDGET_POINTS = (0.25, 0.5, 1.0)  # budget-matched cells, as shares of the common budget


@dataclass
class Cell:
    """Mean and std over the seeds that have a value."""

    mean: float
    std: float | None
    n: int


def cell(values: Sequence[float]) -> Cell | None:
    """The :class:`Cell` of ``values``; ``None`` for no value."""
    if not len(values):
        return None
    mean, std = mean_std(values)
    return Cell(mean, std, len(values))


@dataclass
class MethodStats:
    """Aggregates of one method in one table."""

    method: str
    runs: list[RunRecord]
    cells: dict[int, Cell]  # design iteration -> over seeds
    seed_means: dict[int, float]  # seed -> mean over all its design iterations
    initial_means: dict[int, float]  # seed -> mean over its initial-design iterations
    later_means: dict[int, float]  # seed -> mean over its later iterations
    best: dict[int, float]  # seed -> best eval return
    all: Cell
    initial: Cell | None
    later: Cell | None
    iqm: Interval
    later_iqm: Interval | None

    @property
    def n_seeds(self) -> int:
        return len(self.seed_means)

    @property
    def partial_seeds(self) -> list[int]:
        return sorted(r.seed for r in self.runs if not r.complete)


@dataclass
class Comparison:
    """Welch p-values between two methods (later and all iterations), and the paper's."""

    a: str
    b: str
    p_later: float | None
    p_all: float | None
    paper_p_value: float | None


@dataclass
class BudgetCurve:
    """Mean (and std) over seeds of the best eval return so far, on a grid of env steps
    (where every seed of the method has a value)."""

    steps: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    n: np.ndarray


@dataclass
class BudgetMatched:
    """Best eval return so far at shares of the budget that every run of the table reached."""

    budget: int
    points: list[int]
    cells: dict[str, list[Cell | None]]
    curves: dict[str, BudgetCurve]


@dataclass
class BetaStats:
    """The individual's BC weight over the training episodes of one method."""

    method: str
    series: dict[int, list[float]]  # seed -> beta after each episode that has one
    n: int
    inside: float  # share strictly inside (0, 1)
    mean: float


@dataclass
class ClaimCheck:
    """One "a beats b" of the paper's reading, on per-seed means."""

    a: str
    b: str
    mean_a: float | None
    mean_b: float | None
    p_value: float | None

    @property
    def holds(self) -> bool | None:
        if self.mean_a is None or self.mean_b is None:
            return None
        return self.mean_a > self.mean_b


@dataclass
class AblationMethod:
    """One method of an ablation: its returns per design iteration, over seeds."""

    method: str
    label: str
    train: dict[int, list[list[float]]]  # iteration -> per seed, the episodes' returns
    population_collected: dict[int, list[bool]]  # iteration -> per episode, collected by pi_pop
    eval_individual: dict[int, list[float]]  # iteration -> per seed
    eval_population: dict[int, list[float]]  # iteration -> per seed that evaluated it
    score: dict[int, float]  # seed -> the paper's quantity over the read designs
    first: dict[int, float]  # seed -> mean return of the first episodes of the read designs


@dataclass
class AblationStats:
    """One of the paper's ablation figures, checked."""

    kind: str
    spec: PaperAblation
    iterations: list[int]  # one panel each
    read: list[int]  # the iterations the paper's reading covers
    designs: dict[int, dict[str, float]]  # iteration -> the design (of the first run)
    methods: dict[str, AblationMethod]
    claims: list[ClaimCheck]
    sentence: str


@dataclass
class Table:
    """Everything the leaderboard says about the runs of one group and env at one budget."""

    group: str
    env_id: str
    slug: str
    budget: str
    settings: list[str]
    runs: list[RunRecord]
    empty_runs: list[RunRecord]
    columns: list[int]
    methods: dict[str, MethodStats]
    comparisons: list[Comparison]
    ordering: list[str]
    ordering_sentence: str
    initial_note: str | None
    budget_matched: BudgetMatched | None
    betas: dict[str, BetaStats]
    ablation: AblationStats | None
    variant: str = ""  # what sets it apart from the other budgets of its group and env

    @property
    def title(self) -> str:
        return f"{self.env_id} ({self.variant})" if self.variant else self.env_id


@dataclass
class Report:
    """The whole leaderboard."""

    root: Path
    name: str
    description: str
    generated: str
    runs: list[RunRecord]
    problems: list[Problem]
    tables: list[Table]
    missing: list[str]  # labels of planned runs with no usable run directory
    groups: dict[str, str] = field(default_factory=dict)  # group -> description


# ----------------------------------------------------------------------------- per method
def table_columns(n_iterations: int) -> list[int]:
    """Iterations 1, 3, ... (the paper's #2, #4, ...) below ``n_iterations``, plus the last."""
    if not n_iterations:
        return []
    return sorted(set(range(1, n_iterations, 2)) | {n_iterations - 1})


def _means(runs: list[RunRecord], keep) -> dict[int, float]:
    out = {}
    for run in runs:
        values = [float(d["eval_return"]) for d in run.designs if keep(d)]
        if values:
            out[run.seed] = float(np.mean(values))
    return out


def method_stats(method: str, runs: list[RunRecord]) -> MethodStats:
    """Aggregate the runs (seeds) of one method; every run has >= 1 design iteration."""
    longest = max(len(r.designs) for r in runs)
    cells = {k: cell([r.returns[k] for r in runs if len(r.designs) > k]) for k in range(longest)}
    seed_means = _means(runs, lambda d: True)
    initial = _means(runs, lambda d: d["source"] == "initial")
    later = _means(runs, lambda d: d["source"] != "initial")
    return MethodStats(
        method=method,
        runs=runs,
        cells=cells,
        seed_means=seed_means,
        initial_means=initial,
        later_means=later,
        best={r.seed: float(r.returns.max()) for r in runs},
        all=cell(list(seed_means.values())),
        initial=cell(list(initial.values())),
        later=cell(list(later.values())),
        iqm=stratified_bootstrap_ci([list(seed_means.values())], iqm),
        later_iqm=stratified_bootstrap_ci([list(later.values())], iqm) if later else None,
    )


def _paper_p_value(env_id: str, a: str, b: str) -> float | None:
    table = PAPER_P_VALUES.get(env_id, {})
    return table.get((a, b), table.get((b, a)))


def ordering_sentence(env_id: str, methods: dict[str, MethodStats]) -> str:
    """Whether the paper's ordering of its table's methods appears on our later iterations,
    with Welch p-values of each consecutive pair."""
    if env_id not in PAPER_TABLE:
        return "The paper reports no results for this env."
    means = {m: s.later.mean for m, s in methods.items() if s.later is not None}
    paper = [m for m in paper_ordering(env_id) if m in means]
    if len(paper) < 2:
        return (
            "Fewer than two of the paper's table methods have later (optimized) design "
            "iterations here, so there is no ordering to compare with the paper's."
        )
    ours = sorted(paper, key=means.__getitem__, reverse=True)
    observed = " > ".join(f"{m} ({means[m]:.2f})" for m in ours)
    claim = " > ".join(paper)
    pairs = list(zip(paper, paper[1:], strict=False))
    p_values = [
        (
            a,
            b,
            welch_pvalue(
                list(methods[a].later_means.values()), list(methods[b].later_means.values())
            ),
        )
        for a, b in pairs
    ]
    p_text = "; ".join(f"{a} vs {b}: p = {format_p(p)}" for a, b, p in p_values)
    significant = sum(p is not None and p < 0.05 for _, _, p in p_values)
    seeds = ", ".join(f"{m} {methods[m].n_seeds}" for m in paper)
    evidence = (
        f"Welch's t-test over seeds ({seeds}) on the later iterations: {p_text}; "
        f"{significant} of {len(pairs)} pairs differ at p < 0.05."
    )
    if ours == paper:
        verdict = (
            f"**The paper's ordering {claim} appears** on the later (optimized) design "
            f"iterations: {observed}."
        )
        if significant < len(pairs):
            verdict += " Not every step of it is significant."
    else:
        verdict = (
            f"**The paper's ordering {claim} does not appear** on the later (optimized) "
            f"design iterations: by the mean over them we get {observed}."
        )
    return f"{verdict} {evidence}"


def _initial_note(methods: dict[str, MethodStats]) -> str | None:
    """Whether c2 and random, which share their initial designs and seeds, got the same
    returns on them (they should: same networks, same data)."""
    if "c2" not in methods or "random" not in methods:
        return None
    c2 = {r.seed: r for r in methods["c2"].runs}
    rnd = {r.seed: r for r in methods["random"].runs}
    seeds = sorted(set(c2) & set(rnd))
    same = []
    for seed in seeds:
        a = [d["eval_return"] for d in c2[seed].designs if d["source"] == "initial"]
        b = [d["eval_return"] for d in rnd[seed].designs if d["source"] == "initial"]
        n = min(len(a), len(b))
        if n:
            same.append(bool(np.allclose(a[:n], b[:n], rtol=1e-9, atol=0.0)))
    if not same:
        return None
    return (
        f"c2 and random start from the same initial designs with the same seeds: their initial "
        f"iterations have identical eval returns in {sum(same)} of {len(same)} shared seeds, so "
        "only the later iterations tell them apart."
    )


# ----------------------------------------------------------------------------- budget, beta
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


def beta_stats(methods: dict[str, MethodStats]) -> dict[str, BetaStats]:
    out = {}
    for m, s in methods.items():
        series = {r.seed: [e["beta"] for e in r.episodes if e["beta"] is not None] for r in s.runs}
        series = {seed: v for seed, v in series.items() if v}
        values = np.concatenate([np.asarray(v) for v in series.values()]) if series else []
        if len(values):
            out[m] = BetaStats(
                method=m,
                series=series,
                n=len(values),
                inside=float(np.mean((values > 0.0) & (values < 1.0))),
                mean=float(np.mean(values)),
            )
    return out


# ----------------------------------------------------------------------------- ablations
def ablation_stats(kind: str, methods: dict[str, MethodStats]) -> AblationStats:
    """The paper's ablation ``kind`` on the runs of a table."""
    spec = PAPER_ABLATIONS[kind]
    runs = [r for s in methods.values() for r in s.runs]
    iterations = sorted({d["iteration"] for r in runs for d in r.designs})
    read = iterations[1:] if spec.skip_first_design else iterations
    designs = {}
    for r in runs:
        for d in r.designs:
            designs.setdefault(d["iteration"], d["morph"])
    order = [m for m in spec.labels if m in methods] + [m for m in methods if m not in spec.labels]
    stats = {m: _ablation_method(methods[m], spec, read) for m in order}
    claims = []
    for a, b in spec.claims:
        if a in stats and b in stats:
            sa, sb = stats[a].score, stats[b].score
            claims.append(
                ClaimCheck(
                    a,
                    b,
                    float(np.mean(list(sa.values()))) if sa else None,
                    float(np.mean(list(sb.values()))) if sb else None,
                    welch_pvalue(list(sa.values()), list(sb.values())),
                )
            )
    ablation = AblationStats(kind, spec, iterations, read, designs, stats, claims, "")
    ablation.sentence = ablation_sentence(ablation)
    return ablation


def _ablation_method(s: MethodStats, spec: PaperAblation, read: list[int]) -> AblationMethod:
    train: dict[int, list[list[float]]] = defaultdict(list)
    collected: dict[int, list[bool]] = {}
    eval_ind: dict[int, list[float]] = defaultdict(list)
    eval_pop: dict[int, list[float]] = defaultdict(list)
    score, first = {}, {}
    for run in s.runs:
        by_iteration: dict[int, list[dict[str, Any]]] = defaultdict(list)
        for row in run.episodes:
            by_iteration[row["iteration"]].append(row)
        for i, rows in by_iteration.items():
            train[i].append([row["return"] for row in rows])
            collected.setdefault(i, [row["collector"] == "population" for row in rows])
        for d in run.designs:
            eval_ind[d["iteration"]].append(float(d["eval_return"]))
            if d.get("eval_return_population") is not None:
                eval_pop[d["iteration"]].append(float(d["eval_return_population"]))
        own = [
            [row["return"] for row in by_iteration[i] if row["collector"] != "population"]
            for i in read
        ]
        own = [v for v in own if v]
        if spec.quantity == "population":
            values = [
                d["eval_return_population"]
                for d in run.designs
                if d["iteration"] in read and d.get("eval_return_population") is not None
            ]
            if values:
                score[run.seed] = float(np.mean(values))
        elif own:
            score[run.seed] = float(np.mean(np.concatenate(own)))
        if own:
            first[run.seed] = float(np.mean([np.mean(v[:FIRST_EPISODES]) for v in own]))
    return AblationMethod(
        method=s.method,
        label=_ablation_label(s.method, spec),
        train=dict(train),
        population_collected=collected,
        eval_individual=dict(eval_ind),
        eval_population=dict(eval_pop),
        score=score,
        first=first,
    )


def _ablation_label(method: str, spec: PaperAblation) -> str:
    """The paper's name of ``method``; a control arm's ``ARM/METHOD`` as ``NAME [ARM]``."""
    arm, _, own = method.rpartition("/")
    label = spec.labels.get(own, own)
    return f"{label} [{arm}]" if arm else label


def ablation_quantity(ablation: AblationStats) -> str:
    """What the ablation's per-seed score is, in words."""
    which = ", ".join(str(i) for i in ablation.read)
    if ablation.spec.quantity == "population":
        return f"the population policy's evaluation return, mean over design iterations {which}"
    return f"the individual's training-episode return, mean over design iterations {which}"


def ablation_sentence(ablation: AblationStats) -> str:
    """The paper's reading of its figure, and whether our runs show it."""
    spec = ablation.spec
    label = {m: s.label for m, s in ablation.methods.items()}
    checks = [c for c in ablation.claims if c.holds is not None]
    head = f"The paper: {spec.text}. Checked on {ablation_quantity(ablation)} (per seed):"
    if not checks:
        scored = any(s.score for s in ablation.methods.values())
        missing = (
            " no population evaluation is recorded (run with `eval_population = true`)"
            if spec.quantity == "population" and not scored
            else " too few methods or iterations to compare"
        )
        return f"{head}{missing}."
    parts = [
        f"{label[c.a]} ({c.mean_a:.2f}) {'>' if c.holds else '<='} {label[c.b]} "
        f"({c.mean_b:.2f}), Welch p = {format_p(c.p_value)}"
        for c in checks
    ]
    held = sum(bool(c.holds) for c in checks)
    significant = sum(bool(c.holds) and c.p_value is not None and c.p_value < 0.05 for c in checks)
    if held == len(spec.claims):
        verdict = f"**the paper's claim appears** ({significant} of {held} steps at p < 0.05)"
    else:
        missing = "" if len(checks) == len(spec.claims) else ", some methods missing"
        verdict = (
            f"**the paper's claim does not appear** ({held} of {len(spec.claims)} of its "
            f"comparisons hold{missing})"
        )
    return f"{head} {'; '.join(parts)}: {verdict}."


# ----------------------------------------------------------------------------- tables
def describe_budget(runs: list[RunRecord]) -> str:
    """The budget of runs that share one (from ``config.json``), and what they used."""
    c = runs[0].config
    text = (
        f"profile `{c.get('profile', '?')}`: {c.get('design_iterations', '?')} design "
        f"iterations ({c.get('n_initial_designs', '?')} initial designs x "
        f"{c.get('initial_episodes', '?')} training episodes, then "
        f"{c.get('episodes_per_design', '?')} episodes per design), episodes of "
        f"{c.get('episode_length', '?')} steps, {c.get('ind_updates_per_episode', '?')} "
        f"individual + {c.get('pop_updates_per_episode', '?')} population updates per episode, "
        f"{c.get('eval_episodes', '?')} evaluation episode(s) per design"
    )
    if c.get("design_sequence"):
        text += f"; the later designs from a fixed sequence of {len(c['design_sequence'])}"
    if c.get("env_kwargs"):
        text += f"; env arguments {json.dumps(c['env_kwargs'], sort_keys=True)}"
    done = [r for r in runs if r.complete and r.designs]
    if done:
        steps = np.mean([int(r.designs[-1]["env_steps"]) for r in done])
        seconds = np.mean([sum(float(d.get("wall_time_s", 0.0)) for d in r.designs) for r in done])
        took = f"{seconds / 60:.1f} min" if seconds < 3600 else f"{seconds / 3600:.2f} h"
        text += f"; per complete run {steps:,.0f} env steps and {took} of design iterations"
    return text


def method_settings(runs: list[RunRecord]) -> list[str]:
    """Config keys whose values differ between the methods of a table, per method."""
    by_method: dict[str, dict[str, Any]] = {}
    for run in runs:
        by_method.setdefault(run.method, run.config)
    keys = sorted({k for c in by_method.values() for k in c} - set(_IDENTITY))
    lines = []
    for key in keys:
        values = {m: json.dumps(c.get(key)) for m, c in by_method.items()}
        if len(set(values.values())) > 1:
            lines.append(f"`{key}`: " + ", ".join(f"{m} {v}" for m, v in values.items()))
    return lines


def _method_order(methods: set[str], preferred: Sequence[str]) -> list[str]:
    """The experiment's order, else the paper's table order; other methods sorted after."""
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


def _slug(group: str, env_id: str, budget_key: str, split: bool) -> str:
    parts = [*filter(None, [group]), env_id.replace(":", "_")]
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
    preferred: Sequence[str],
    compare: Sequence[tuple[str, str]] | None,
    ablation: str | None,
) -> Table:
    with_data = [r for r in runs if r.designs]
    order = _method_order({r.method for r in with_data}, preferred)
    methods = {m: method_stats(m, [r for r in with_data if r.method == m]) for m in order}
    pairs = compare if compare is not None else default_compare(tuple(order), ablation)
    comparisons = [
        Comparison(
            a,
            b,
            p_later=welch_pvalue(
                list(methods[a].later_means.values()), list(methods[b].later_means.values())
            ),
            p_all=welch_pvalue(
                list(methods[a].seed_means.values()), list(methods[b].seed_means.values())
            ),
            paper_p_value=None if ablation else _paper_p_value(env_id, a, b),
        )
        for a, b in pairs
        if a in methods and b in methods
    ]
    rank = {m: (s.later or s.all).mean for m, s in methods.items()}
    return Table(
        group=group,
        env_id=env_id,
        slug=_slug(group, env_id, budget_key, bool(variant)),
        budget=describe_budget(runs),
        settings=method_settings(runs),
        runs=runs,
        empty_runs=[r for r in runs if not r.designs],
        columns=table_columns(max((len(r.designs) for r in with_data), default=0)),
        methods=methods,
        comparisons=comparisons,
        ordering=sorted(rank, key=rank.__getitem__, reverse=True),
        ordering_sentence="" if ablation else ordering_sentence(env_id, methods),
        initial_note=None if ablation else _initial_note(methods),
        # With a fixed design sequence no method chooses designs: nothing to budget-match.
        budget_matched=None if ablation else budget_matched(methods),
        betas=beta_stats(methods),
        ablation=ablation_stats(ablation, methods) if ablation and methods else None,
        variant=variant,
    )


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
    groups = {g.name: g for g in experiment.groups} if experiment else {}
    table_keys: dict[tuple[str, str], dict[str, list[RunRecord]]] = defaultdict(dict)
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
        table_keys[(table_group, run.env_id)].setdefault(run.budget_key(), []).append(run)
    tables = []
    for (group_name, env_id), budgets in table_keys.items():
        group = groups.get(group_name)
        preferred = list(group.methods) if group else list(PAPER_METHOD_NAMES)
        compare = group.compare if group else None
        for arm in arms.get(group_name, []):
            preferred += [arm_method(arm, m) for m in arm.methods]
            compare = (
                *compare,
                *((arm_method(arm, a), arm_method(arm, b)) for a, b in arm.compare),
            )
        variants = _variants(list(budgets))
        for budget_key, table_runs in budgets.items():
            tables.append(
                build_table(
                    group_name,
                    env_id,
                    table_runs,
                    budget_key=budget_key,
                    variant=variants[budget_key],
                    preferred=preferred,
                    compare=compare,
                    ablation=group.ablation if group else None,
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
    )


def relative(report: Report, path: Path) -> str:
    """``path`` relative to the report's root where it is inside it."""
    path = Path(path)
    return (path.relative_to(report.root) if path.is_relative_to(report.root) else path).as_posix()
