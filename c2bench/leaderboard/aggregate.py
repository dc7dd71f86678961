"""Aggregating checked runs into the leaderboard's tables: numbers only, no sentences.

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
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from c2algos.codesign import METHODS
from c2bench.leaderboard.experiment import Group, default_compare, plan_runs
from c2bench.leaderboard.paper_table import (
    PAPER_ABLATIONS,
    PAPER_COMPARISONS,
    PAPER_ITERATIONS,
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
from c2bench.leaderboard.retrain import read_retrains
from c2bench.leaderboard.stats import (
    Interval,
    can_reach,
    iqm,
    mannwhitney_pvalue,
    mean_std,
    normalised,
    probability_of_improvement,
    smallest_exact_p,
    spearman,
    stratified_bootstrap_ci,
    welch_pvalue,
)
from c2bench.rundir import RunDataError, RunDirectory, finite

# Settings that say which run it is, not how it ran (left out of the per-method differences).
_IDENTITY = ("env_id", "method", "seed", "device", "description")
FIRST_EPISODES = 3  # "initial rewards" of the initialisation ablation: the first 3 per design
BUDGET_POINTS = (0.25, 0.5, 1.0)  # budget-matched cells, as shares of the common budget
ALL_COLUMNS = 10  # runs of up to this many design iterations show every one of them
SIGNIFICANT = 0.05  # the p-value below which a difference "appears"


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
    """Welch p-values between two methods (later, all and initial iterations), and the paper's;
    on the later iterations also the exact Mann-Whitney p, the smallest p that test can give
    at these seeds, and the probability of improvement P(a > b) with its interval."""

    a: str
    b: str
    p_later: float | None
    p_all: float | None
    paper_p_value: float | None
    p_initial: float | None = None
    p_later_exact: float | None = None
    p_later_floor: float | None = None
    poi_later: Interval | None = None

    @property
    def underpowered(self) -> bool:
        """Too few seeds for the exact test to reach p < :data:`SIGNIFICANT`."""
        return self.p_later_floor is not None and self.p_later_floor >= SIGNIFICANT


@dataclass
class PairCheck:
    """Two methods' per-seed means compared: ``a`` is the one the paper puts first (for a pair
    of the paper's), ``p`` Welch's over seeds, ``paper_p`` the paper's own p-value (if it
    prints one for the pair)."""

    a: str
    b: str
    mean_a: float
    mean_b: float
    n_a: int
    n_b: int
    p: float | None
    paper_p: float | None = None
    p_exact: float | None = None  # the exact Mann-Whitney test's
    poi: Interval | None = None  # P(a > b), with its bootstrap interval

    @property
    def same_order(self) -> bool:
        """Ours puts ``a`` above ``b``, as the paper does."""
        return self.mean_a > self.mean_b

    @property
    def underpowered(self) -> bool:
        """So few seeds that the exact rank test cannot reach p < :data:`SIGNIFICANT`
        (3 vs 3: 0.10 at best), whatever Welch's p says."""
        return not can_reach(self.n_a, self.n_b, SIGNIFICANT)

    @property
    def significant(self) -> bool:
        """Our difference is significant: Welch's p < :data:`SIGNIFICANT` and the exact
        Mann-Whitney p too (so never at an n where the exact test cannot reach it)."""
        exact = self.p_exact is None or self.p_exact < SIGNIFICANT
        return self.p is not None and self.p < SIGNIFICANT and exact and not self.underpowered

    @property
    def appears(self) -> bool:
        """The paper's ``a > b`` appears: the same order and significant."""
        return self.same_order and self.significant

    @property
    def paper_differs(self) -> bool | None:
        """The paper's own test found a difference (``None``: it prints no p for the pair)."""
        return None if self.paper_p is None else self.paper_p < SIGNIFICANT


@dataclass
class OrderingCheck:
    """The paper's ordering of its table's methods (best first, those we have) against ours
    on the later iterations; ``pairs``: each consecutive pair of the paper's ordering.

    A pair the paper's own test found no difference in (Coadapt_SP vs Coadapt_TP: "the
    results are independent of the algorithm choice") claims no order: it keeps the ordering
    unless we find it significantly reversed. Every other pair must appear (the paper's order
    at p < 0.05) for the ordering to appear."""

    paper: list[str]
    ours: list[str]
    means: dict[str, float]
    pairs: list[PairCheck]
    arm: str = ""  # the control arm whose methods these are ("": the group's own)

    @property
    def claimed(self) -> list[PairCheck]:
        """The pairs whose order the paper claims (all but those it found no difference in)."""
        return [pair for pair in self.pairs if pair.paper_differs is not False]

    @property
    def same_order(self) -> bool:
        """Every claimed pair in the paper's order, no other pair significantly reversed."""
        return all(
            pair.same_order if pair in self.claimed else pair.same_order or not pair.significant
            for pair in self.pairs
        )

    @property
    def appears(self) -> bool:
        return self.same_order and all(pair.appears for pair in self.claimed)


@dataclass
class InitialMatch:
    """Two methods that train the same networks with the same settings and start from the same
    initial designs and seeds: how many of their shared seeds got identical initial returns."""

    a: str
    b: str
    identical: int
    shared: int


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
    initial_mean: float | None = None  # over the episodes of the initial designs
    later_mean: float | None = None  # over the episodes of the later designs


@dataclass
class ProbeStats:
    """The surrogate probe of one method: how its Q-surrogate ranks held-out designs."""

    method: str
    rho: dict[int, dict[int, float]]  # iteration -> seed -> Spearman(score, zero-shot return)
    overestimation: dict[int, dict[int, float]]  # iteration -> seed -> mean(score - disc. return)
    seed_rho: dict[int, float]  # seed -> mean rho over its iterations
    seed_overestimation: dict[int, float]  # seed -> mean overestimation over its iterations
    positive: float | None  # share of (seed, iteration) with rho > 0
    n_designs: int  # probe designs per iteration (the largest)
    seconds: float | None = None  # mean wall time of the probe per iteration, where recorded
    # seed -> mean over its iterations of Spearman(mean design scale, zero-shot return): what
    # ranking the probe designs by overall size alone gives, the baseline of the surrogate's
    seed_size_rho: dict[int, float] = field(default_factory=dict)

    @property
    def mean_size_rho(self) -> Cell | None:
        return cell(list(self.seed_size_rho.values()))

    @property
    def mean_rho(self) -> Cell | None:
        return cell(list(self.seed_rho.values()))

    @property
    def mean_overestimation(self) -> Cell | None:
        return cell(list(self.seed_overestimation.values()))


@dataclass
class ClaimCheck:
    """One "a beats b" of the paper's reading, on per-seed means (``arm``: a control arm's
    check, its method in place of the group's, ``""``: the group's own)."""

    a: str
    b: str
    mean_a: float | None
    mean_b: float | None
    p_value: float | None
    arm: str = ""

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


@dataclass
class RetrainStats:
    """Design quality by retraining (:mod:`~c2bench.leaderboard.retrain`): per method, each
    run's chosen design trained from scratch on one schedule (the mean over its training
    seeds), and the robot's references on the same schedule."""

    methods: dict[str, dict[int, float]]  # method -> seed -> retrained return of its choice
    run_returns: dict[str, dict[int, float]]  # method -> seed -> the run's own eval of it
    default: list[float]  # the default design, one per training seed
    random: dict[str, float]  # "random-K" -> mean over training seeds
    schedule: dict[str, Any] | None  # the schedule the entries share (None: they differ)
    vs_default: dict[str, Interval | None] = field(default_factory=dict)  # P(choice > default)
    vs_random: dict[str, Interval | None] = field(default_factory=dict)  # P(choice > random)


SURVIVAL_TERMS = ("reward_survive", "reward_healthy", "reward_constant")  # per step alive
FORWARD_TERMS = ("reward_forward",)


@dataclass
class ReturnTerms:
    """What the later designs' evaluation returns of one method are made of (from the
    ``eval_reward_terms`` of ``designs.jsonl``): per seed, the mean per evaluation episode of
    the forward-progress term, the survival term (healthy / constant reward) and the rest."""

    forward: dict[int, float]
    survival: dict[int, float]
    other: dict[int, float]
    total: dict[int, float]

    def share(self, part: dict[int, float]) -> float | None:
        """``part``'s share of the return, over every seed's episodes (None: no return)."""
        total = sum(self.total.values())
        return None if total == 0 else sum(part.values()) / total


def return_terms(methods: dict[str, MethodStats]) -> dict[str, ReturnTerms]:
    """The :class:`ReturnTerms` of every method whose later designs recorded reward terms."""
    out = {}
    for m, s in methods.items():
        sums: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
        for run in s.runs:
            for d in run.designs:
                if d.get("source") == "initial" or not isinstance(d.get("eval_reward_terms"), list):
                    continue
                for terms in d["eval_reward_terms"]:
                    if not isinstance(terms, dict) or not all(finite(v) for v in terms.values()):
                        continue
                    fwd = sum(v for k, v in terms.items() if k in FORWARD_TERMS)
                    alive = sum(v for k, v in terms.items() if k in SURVIVAL_TERMS)
                    total = sum(terms.values())
                    for part, v in (("f", fwd), ("s", alive), ("o", total - fwd - alive)):
                        sums[part][run.seed].append(v)
                    sums["t"][run.seed].append(total)
        if sums:
            mean = {p: {k: float(np.mean(v)) for k, v in sums[p].items()} for p in "fsot"}
            out[m] = ReturnTerms(mean["f"], mean["s"], mean["o"], mean["t"])
    return out


@dataclass
class Table:
    """Everything the leaderboard says about the runs of one group and env at one budget."""

    group: str
    env_id: str
    slug: str
    settings: dict[str, dict[str, Any]]  # config key -> method -> value, where methods differ
    runs: list[RunRecord]
    empty_runs: list[RunRecord]
    columns: list[int]
    methods: dict[str, MethodStats]
    comparisons: list[Comparison]
    ordering: list[str]
    ordering_checks: list[OrderingCheck]  # the group's and each arm's; none for an ablation
    initial_matches: list[InitialMatch]
    budget_matched: BudgetMatched | None
    betas: dict[str, BetaStats]
    ablation: AblationStats | None
    paper_means: dict[str, Cell] = field(default_factory=dict)  # over the paper's columns
    paper_pairs: list[PairCheck] = field(default_factory=list)  # the paper's tested pairs
    probes: dict[str, ProbeStats] = field(default_factory=dict)
    probe_comparisons: list[PairCheck] = field(default_factory=list)
    variant: str = ""  # what sets it apart from the other budgets of its group and task
    retrain: RetrainStats | None = None
    return_terms: dict[str, ReturnTerms] = field(default_factory=dict)
    task: str = ""  # its env arguments, where its group and env has tasks of several

    @property
    def title(self) -> str:
        label = ", ".join(filter(None, [self.task, self.variant]))
        return f"{self.env_id} ({label})" if label else self.env_id


@dataclass
class NormalisedScores:
    """Later-iteration scores normalised per robot (one table each): 0 is the mean of the
    table's ``random`` method, 1 the mean of its best method; per method one aggregate over
    robots, the IQM of the pooled per-seed scores with a bootstrap stratified by robot."""

    tables: dict[str, str]  # slug -> title of each table normalised
    scale: dict[str, tuple[float, float, str]]  # slug -> (zero, one, best method)
    per_table: dict[str, dict[str, Cell]]  # slug -> method -> over seeds
    aggregate: dict[str, Interval]  # method (the groups' own) -> IQM [CI] over robots
    robots: dict[str, int]  # method -> how many tables the aggregate pools
    # slugs where best - random is below the std of random's per-seed means: a scale that
    # seed noise alone could set, so the normalised numbers there are not to be read
    ill_conditioned: set[str] = field(default_factory=set)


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
    normalised: NormalisedScores | None = None


# ----------------------------------------------------------------------------- per method
def table_columns(n_iterations: int) -> list[int]:
    """Every iteration up to :data:`ALL_COLUMNS` of them; else iterations 1, 3, ... (the
    paper's #2, #4, ...) below ``n_iterations``, plus the last."""
    if n_iterations <= ALL_COLUMNS:
        return list(range(n_iterations))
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


def ordering_checks(env_id: str, methods: dict[str, MethodStats]) -> list[OrderingCheck]:
    """The paper's ordering of the methods we have (with later iterations) against ours, with
    each consecutive pair tested: one check for the group's own methods and one for each
    control arm (its ``ARM/METHOD`` among themselves) with at least two of them."""
    later = _later(methods)
    checks = []
    for arm in _arms(methods):
        paper = [_in_arm(arm, m) for m in paper_ordering(env_id) if _in_arm(arm, m) in later]
        if len(paper) < 2:
            continue
        means = {m: float(np.mean(list(later[m].values()))) for m in paper}
        pairs = zip(paper, paper[1:], strict=False)
        checks.append(
            OrderingCheck(
                paper=paper,
                ours=sorted(paper, key=means.__getitem__, reverse=True),
                means=means,
                pairs=[pair_check(env_id, a, b, later) for a, b in pairs],
                arm=arm,
            )
        )
    return checks


def paper_pairs(env_id: str, methods: dict[str, MethodStats]) -> list[PairCheck]:
    """The pairs the paper tests (:data:`PAPER_COMPARISONS`) of which we have both methods'
    later iterations, the paper's better one first; within the group and within each arm."""
    later = _later(methods)
    rank = {m: i for i, m in enumerate(paper_ordering(env_id))}
    pairs = [sorted(pair, key=rank.__getitem__) for pair in PAPER_COMPARISONS]
    return [
        pair_check(env_id, _in_arm(arm, a), _in_arm(arm, b), later)
        for a, b in pairs
        for arm in _arms(methods)
        if _in_arm(arm, a) in later and _in_arm(arm, b) in later
    ]


def paper_means(methods: dict[str, MethodStats]) -> dict[str, Cell]:
    """Per method, mean +- std over seeds of each seed's mean over the paper's columns (our
    iterations #k - 1) that it reached, as the paper's "Mean" averages its columns."""
    columns = [k - 1 for k in PAPER_ITERATIONS]
    out = {}
    for m, s in methods.items():
        per_seed = [r.returns[[k for k in columns if k < len(r.returns)]] for r in s.runs]
        if c := cell([float(np.mean(v)) for v in per_seed if len(v)]):
            out[m] = c
    return out


def _networks(method: str) -> tuple | None:
    """What a method trains, from the registry (a control arm's ``ARM/METHOD`` as METHOD's);
    ``None`` for a method the registry lacks."""
    spec = METHODS.get(method.rpartition("/")[2])
    return None if spec is None else (spec.individual, spec.population, spec.copy_population)


def initial_matches(methods: dict[str, MethodStats]) -> list[InitialMatch]:
    """Methods that differ only in how they choose the later designs (same networks in the
    registry, same settings) share their initial designs and seeds, so their initial
    iterations should give identical returns: each against the first such method."""
    groups: dict[tuple, list[str]] = defaultdict(list)
    for m, s in methods.items():
        networks = _networks(m)
        if networks is not None:
            config = {k: v for k, v in s.runs[0].config.items() if k not in _IDENTITY}
            groups[(networks, json.dumps(config, sort_keys=True))].append(m)
    out = []
    for first, *others in groups.values():
        for other in others:
            a = {r.seed: r for r in methods[first].runs}
            b = {r.seed: r for r in methods[other].runs}
            same = []
            for seed in sorted(set(a) & set(b)):
                x = [d["eval_return"] for d in a[seed].designs if d["source"] == "initial"]
                y = [d["eval_return"] for d in b[seed].designs if d["source"] == "initial"]
                n = min(len(x), len(y))
                if n:
                    same.append(bool(np.allclose(x[:n], y[:n], rtol=1e-9, atol=0.0)))
            if same:
                out.append(InitialMatch(first, other, identical=sum(same), shared=len(same)))
    return out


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


def _mean_or_none(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def beta_stats(methods: dict[str, MethodStats]) -> dict[str, BetaStats]:
    out = {}
    for m, s in methods.items():
        series, initial, later = {}, [], []
        for r in s.runs:
            n_initial = int(r.config.get("n_initial_designs", 0))
            rows = [e for e in r.episodes if e["beta"] is not None]
            if rows:
                series[r.seed] = [e["beta"] for e in rows]
                initial += [e["beta"] for e in rows if e["iteration"] < n_initial]
                later += [e["beta"] for e in rows if e["iteration"] >= n_initial]
        if series:
            values = np.concatenate([np.asarray(v) for v in series.values()])
            out[m] = BetaStats(
                method=m,
                series=series,
                n=len(values),
                inside=float(np.mean((values > 0.0) & (values < 1.0))),
                mean=float(np.mean(values)),
                initial_mean=_mean_or_none(initial),
                later_mean=_mean_or_none(later),
            )
    return out


# ----------------------------------------------------------------------------- surrogate probe
def _mean_scale(design: dict[str, Any]) -> float | None:
    """The mean of a probe design's coordinates (its overall size); ``None`` without one."""
    morph = design.get("morph")
    if not isinstance(morph, list) or not morph or not all(finite(v) for v in morph):
        return None
    return float(np.mean(morph))


def _probe_iteration(
    designs: list[dict[str, Any]],
) -> tuple[float | None, float | None, float | None]:
    """Spearman(score, zero-shot return), mean(score - discounted return) and
    Spearman(mean design scale, zero-shot return) of one record's probe designs (those with
    finite values)."""
    keys = ("score", "return", "discounted_return")
    rows = [
        [float(d[k]) for k in keys]
        for d in designs
        if isinstance(d, dict) and all(finite(d.get(k)) for k in keys)
    ]
    sized = [
        (_mean_scale(d), float(d["return"]))
        for d in designs
        if isinstance(d, dict) and finite(d.get("return")) and _mean_scale(d) is not None
    ]
    size_rho = spearman(*np.array(sized).T) if len(sized) > 1 else None
    if not rows:
        return None, None, size_rho
    score, ret, discounted = np.array(rows).T
    return spearman(score, ret), float(np.mean(score - discounted)), size_rho


def probe_stats(
    methods: dict[str, MethodStats], probes: dict[Path, list[dict[str, Any]]]
) -> dict[str, ProbeStats]:
    """The surrogate probe of every method with at least one run that has ``probe.jsonl``
    (``probes``: run directory -> its records); runs without one are left out."""
    out = {}
    for m, s in methods.items():
        rho: dict[int, dict[int, float]] = defaultdict(dict)
        over: dict[int, dict[int, float]] = defaultdict(dict)
        size: dict[int, dict[int, float]] = defaultdict(dict)
        n_designs, seconds = 0, []
        for run in s.runs:
            for record in probes.get(run.run_dir, []):
                iteration = record.get("iteration")
                if not isinstance(iteration, int) or isinstance(iteration, bool):
                    continue  # read_probe vouches for "designs" only
                r, o, z = _probe_iteration(record["designs"])
                n_designs = max(n_designs, len(record["designs"]))
                if finite(record.get("seconds")):
                    seconds.append(float(record["seconds"]))
                if r is not None:
                    rho[iteration][run.seed] = r
                if o is not None:
                    over[iteration][run.seed] = o
                if z is not None:
                    size[iteration][run.seed] = z
        if not rho and not over:
            continue

        def by_seed(table: dict[int, dict[int, float]]) -> dict[int, float]:
            seeds: dict[int, list[float]] = defaultdict(list)
            for values in table.values():
                for seed, v in values.items():
                    seeds[seed].append(v)
            return {seed: float(np.mean(v)) for seed, v in sorted(seeds.items())}

        every = [v for values in rho.values() for v in values.values()]
        out[m] = ProbeStats(
            method=m,
            rho=dict(sorted(rho.items())),
            overestimation=dict(sorted(over.items())),
            seed_rho=by_seed(rho),
            seed_overestimation=by_seed(over),
            positive=float(np.mean(np.array(every) > 0)) if every else None,
            n_designs=n_designs,
            seconds=_mean_or_none(seconds),
            seed_size_rho=by_seed(size),
        )
    return out


def probe_comparisons(env_id: str, probes: dict[str, ProbeStats]) -> list[PairCheck]:
    """Welch's test on the per-seed mean Spearman between every two methods with a probe."""
    per_seed = {m: p.seed_rho for m, p in probes.items() if p.seed_rho}
    names = list(per_seed)
    return [
        replace(pair_check(env_id, a, b, per_seed), paper_p=None)
        for i, a in enumerate(names)
        for b in names[i + 1 :]
    ]


def read_probes(runs: list[RunRecord]) -> tuple[dict[Path, list[dict[str, Any]]], list[Problem]]:
    """Each run's ``probe.jsonl`` records (through :meth:`RunDirectory.read_probe`); a malformed
    file is a problem and its run is left out of the probe tables."""
    probes, problems = {}, []
    for run in runs:
        try:
            records = RunDirectory(run.run_dir).read_probe()
        except RunDataError as err:
            path = RunDirectory(run.run_dir).probe
            message = str(err).removeprefix(f"{path}:")
            problems.append(Problem("malformed", path, f"line {message}; left out of the probe"))
            continue
        if records:
            probes[run.run_dir] = records
    return probes, problems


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
    for arm in _arms(methods):
        for a, b in spec.claims:
            # A control arm repeats the group with one change: its method stands in for the
            # group's where it has one, and a claim is the arm's if it involves one of them.
            ma, mb = (_in_arm(arm, m) if _in_arm(arm, m) in stats else m for m in (a, b))
            if ma in stats and mb in stats and (not arm or arm in (arm_of(ma)[0], arm_of(mb)[0])):
                sa, sb = stats[ma].score, stats[mb].score
                claims.append(
                    ClaimCheck(
                        ma,
                        mb,
                        float(np.mean(list(sa.values()))) if sa else None,
                        float(np.mean(list(sb.values()))) if sb else None,
                        welch_pvalue(list(sa.values()), list(sb.values())),
                        arm=arm,
                    )
                )
    return AblationStats(kind, spec, iterations, read, designs, stats, claims)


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


# ----------------------------------------------------------------------------- tables
def method_settings(runs: list[RunRecord]) -> dict[str, dict[str, Any]]:
    """Config keys whose values differ between the methods of a table: key -> method -> value."""
    by_method: dict[str, dict[str, Any]] = {}
    for run in runs:
        by_method.setdefault(run.method, run.config)
    keys = sorted({k for c in by_method.values() for k in c} - set(_IDENTITY))
    return {
        key: {m: c.get(key) for m, c in by_method.items()}
        for key in keys
        if len({json.dumps(c.get(key)) for c in by_method.values()}) > 1
    }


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
    """The env arguments of ``run``'s task, as one comparable string (JSON, sorted keys)."""
    return json.dumps(run.config.get("env_kwargs") or {}, sort_keys=True)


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


def _welch(a: dict[int, float], b: dict[int, float]) -> float | None:
    return welch_pvalue(list(a.values()), list(b.values()))


def _later_ranks(a: dict[int, float], b: dict[int, float]) -> dict[str, Any]:
    """The rank statistics of a :class:`Comparison` on the later per-seed means."""
    x, y = list(a.values()), list(b.values())
    if not x or not y:
        return {}
    return {
        "p_later_exact": mannwhitney_pvalue(x, y),
        "p_later_floor": smallest_exact_p(len(x), len(y)),
        "poi_later": probability_of_improvement(x, y),
    }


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
    comparisons = [
        Comparison(
            a,
            b,
            p_later=_welch(methods[a].later_means, methods[b].later_means),
            p_all=_welch(methods[a].seed_means, methods[b].seed_means),
            paper_p_value=None if ablation else _arm_paper_p(env_id, a, b),
            p_initial=_welch(methods[a].initial_means, methods[b].initial_means),
            **_later_ranks(methods[a].later_means, methods[b].later_means),
        )
        for a, b in pairs
        if a in methods and b in methods
    ]
    rank = {m: (s.later or s.all).mean for m, s in methods.items()}
    probe = probe_stats(methods, probes or {})
    paper = not ablation and env_id in PAPER_TABLE  # the protocol of the paper's table
    return Table(
        group=group,
        env_id=env_id,
        slug=_slug(group, env_id, budget_key, bool(variant), task),
        settings=method_settings(runs),
        runs=runs,
        empty_runs=[r for r in runs if not r.designs],
        columns=table_columns(max((len(r.designs) for r in with_data), default=0)),
        methods=methods,
        comparisons=comparisons,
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


def normalised_scores(tables: list[Table]) -> NormalisedScores | None:
    """The per-robot normalised scores of every table of the paper's protocol (no ablation)
    whose ``random`` method has later iterations; ``None`` where there is none. The best
    method (score 1) is the best of the group's own methods, not of its control arms."""
    out = NormalisedScores({}, {}, {}, {}, {})
    pooled: dict[str, list[np.ndarray]] = defaultdict(list)
    for table in tables:
        later = {m: s for m, s in table.methods.items() if s.later is not None}
        if table.ablation is not None or "random" not in later or len(later) < 2:
            continue
        own = [m for m in later if not arm_of(m)[0]]
        best = max(own, key=lambda m: later[m].later.mean)
        zero, one = later["random"].later.mean, later[best].later.mean
        if normalised([0.0], zero, one) is None:
            continue
        if one - zero < (later["random"].later.std or 0.0):
            out.ill_conditioned.add(table.slug)
        out.tables[table.slug], out.scale[table.slug] = table.title, (zero, one, best)
        out.per_table[table.slug] = {}
        for m, s in later.items():
            scores = normalised(list(s.later_means.values()), zero, one)
            out.per_table[table.slug][m] = cell(list(scores))
            if not arm_of(m)[0]:
                pooled[m].append(scores)
    if not out.tables:
        return None
    for m, strata in pooled.items():
        out.aggregate[m] = stratified_bootstrap_ci(strata, iqm)
        out.robots[m] = len(strata)
    return out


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
    except (OSError, ValueError, KeyError) as err:  # a damaged retrain file: said, not fatal
        problems.append(Problem("malformed", root, f"retrain results unreadable: {err}"))
        retrains = None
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
    )


def relative(report: Report, path: Path) -> str:
    """``path`` relative to the report's root where it is inside it."""
    path = Path(path)
    return (path.relative_to(report.root) if path.is_relative_to(report.root) else path).as_posix()
