"""The leaderboard's data model: every dataclass a report is made of, numbers only.

A :class:`Report` holds one :class:`Table` per group, env and budget; each field of a table is
filled by one analysis of :mod:`~c2bench.leaderboard.analyses` (the table below) and worded by
the views of :mod:`~c2bench.leaderboard.views`. Nothing here computes more than a property.

========================  ============================  ==========================================
field of :class:`Table`   dataclass                     filled by
========================  ============================  ==========================================
``methods``               :class:`MethodStats`          :mod:`~.analyses.returns`
``comparisons``           :class:`Comparison`           :mod:`~.analyses.returns`
``initial_matches``       :class:`InitialMatch`         :mod:`~.analyses.returns`
``ordering_checks``       :class:`OrderingCheck`        :mod:`~.analyses.paper`
``paper_means``           :class:`Cell`                 :mod:`~.analyses.paper`
``paper_pairs``           :class:`PairCheck`            :mod:`~.analyses.paper`
``budget_matched``        :class:`BudgetMatched`        :mod:`~.analyses.budget`
``betas``                 :class:`BetaStats`            :mod:`~.analyses.beta`
``probes``                :class:`ProbeStats`           :mod:`~.analyses.probe`
``ablation``              :class:`AblationStats`        :mod:`~.analyses.ablations`
``retrain``               :class:`RetrainStats`         :mod:`~.analyses.retrain`
``return_terms``          :class:`ReturnTerms`          :mod:`~.analyses.return_terms`
``extras``                each analysis's own           :mod:`~.analyses.registry`
========================  ============================  ==========================================

:attr:`Report.normalised` (:class:`NormalisedScores`) is :mod:`~.analyses.normalised`'s,
:attr:`Report.cross_ground` (:class:`CrossGround`) :mod:`~.analyses.cross_ground`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.paper_table import PaperAblation
from c2bench.leaderboard.reading import Problem, RunRecord
from c2bench.leaderboard.stats import Interval, can_reach, mean_std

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


@dataclass
class CrossGround:
    """Designs for terrain (:mod:`~.analyses.cross_ground`): one robot's runs (one env id and
    the same env arguments besides the ground), each run's chosen design retrained from
    scratch on its own ground and on the others (``c2 bench retrain --env-kwargs``), beside the
    references retrained on each ground on the same schedule."""

    env_id: str
    task: str  # the env arguments other than the ground's, as people read them ("" for none)
    grounds: list[str]  # the grounds retrained on ("flat", "terrain=rough, terrain_height=0.1")
    designed_on: dict[str, str]  # row ("GROUP/METHOD, designed on G") -> its runs' ground G
    methods: dict[str, str]  # row -> its method
    returns: dict[str, dict[str, dict[int, float]]]  # row -> ground -> seed -> retrained return
    default: dict[str, list[float]]  # ground -> the default design's, one per training seed
    random: dict[str, list[float]]  # ground -> each random design's mean over training seeds
    schedule: dict[str, Any] | None  # the schedule besides the ground (None: entries differ)
    # (ground, row designed on it, row of the same method designed on another, P(own > other))
    own_vs_other: list[tuple[str, str, str, Interval | None]] = field(default_factory=list)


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
    # name -> part of each analysis registered in c2bench.leaderboard.analyses.registry
    extras: dict[str, Any] = field(default_factory=dict)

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
    cross_ground: list[CrossGround] = field(default_factory=list)  # one per robot retrained


def relative(report: Report, path: Path) -> str:
    """``path`` relative to the report's root where it is inside it."""
    path = Path(path)
    return (path.relative_to(report.root) if path.is_relative_to(report.root) else path).as_posix()
