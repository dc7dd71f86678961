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
``budget``                :class:`Budget`               :mod:`~.analyses.budget`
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

The tree of these dataclasses is the report: the JSON view is ``dataclasses.asdict`` of it
(:mod:`~c2bench.leaderboard.views.results_json`), so what the report derives from other fields
(a verdict, a count, a mean over seeds) is a field too, ``field(init=False)`` set in
``__post_init__``, and so written. The runs a :class:`MethodStats`, :class:`Table` or
:class:`Report` is made from are its ``runs`` attribute, an ``InitVar`` and no field: the JSON
has what the report reads of them (:attr:`MethodStats.returns`, :attr:`Report.run_summaries`),
not their records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.paper_table import (
    PAPER_BUDGET,
    PAPER_ITERATIONS,
    PAPER_P_VALUES,
    PAPER_TABLE,
    PaperAblation,
    PaperRow,
)
from c2bench.leaderboard.reading import BUDGET_KEYS, Problem, RunRecord
from c2bench.leaderboard.stats import Interval, can_reach, mean_std

SIGNIFICANT = 0.05  # the p-value below which a difference "appears"
# The config keys of Budget: the keys runs pooled into one table share, and the initial rule.
BUDGET_CONFIG = (*BUDGET_KEYS, "initial_design_rule")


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
    """Aggregates of one method in one table (``runs``: its runs, kept as an attribute, not a
    field: the JSON view has their returns, ``returns``)."""

    method: str
    runs: InitVar[list[RunRecord]]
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
    n_seeds: int = field(init=False)
    partial_seeds: list[int] = field(init=False)
    returns: dict[int, list[float]] = field(init=False)  # seed -> eval return per iteration

    def __post_init__(self, runs: list[RunRecord]) -> None:
        self.runs = runs
        self.n_seeds = len(self.seed_means)
        self.partial_seeds = sorted(r.seed for r in runs if not r.complete)
        self.returns = {r.seed: r.returns.tolist() for r in runs}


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
    # too few seeds for the exact test to reach p < SIGNIFICANT
    underpowered: bool = field(init=False)

    def __post_init__(self) -> None:
        self.underpowered = self.p_later_floor is not None and self.p_later_floor >= SIGNIFICANT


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
    # Ours puts a above b, as the paper does.
    same_order: bool = field(init=False)
    # So few seeds that the exact rank test cannot reach p < SIGNIFICANT (3 vs 3: 0.10 at
    # best), whatever Welch's p says.
    underpowered: bool = field(init=False)
    # Our difference is significant: Welch's p < SIGNIFICANT and the exact Mann-Whitney p too
    # (so never at an n where the exact test cannot reach it).
    significant: bool = field(init=False)
    # The paper's a > b appears: the same order and significant.
    appears: bool = field(init=False)
    # The paper's own test found a difference (None: it prints no p for the pair).
    paper_differs: bool | None = field(init=False)

    def __post_init__(self) -> None:
        self.same_order = self.mean_a > self.mean_b
        self.underpowered = not can_reach(self.n_a, self.n_b, SIGNIFICANT)
        exact = self.p_exact is None or self.p_exact < SIGNIFICANT
        self.significant = (
            self.p is not None and self.p < SIGNIFICANT and exact and not self.underpowered
        )
        self.appears = self.same_order and self.significant
        self.paper_differs = None if self.paper_p is None else self.paper_p < SIGNIFICANT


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
    # Every claimed pair in the paper's order, no other pair significantly reversed.
    same_order: bool = field(init=False)
    # The same order, and every claimed pair appears.
    appears: bool = field(init=False)

    def __post_init__(self) -> None:
        claimed = self.claimed
        self.same_order = all(
            pair.same_order if pair in claimed else pair.same_order or not pair.significant
            for pair in self.pairs
        )
        self.appears = self.same_order and all(pair.appears for pair in claimed)

    @property
    def claimed(self) -> list[PairCheck]:
        """The pairs whose order the paper claims (all but those it found no difference in)."""
        return [pair for pair in self.pairs if pair.paper_differs is not False]


@dataclass
class InitialMatch:
    """Two methods that train the same networks with the same settings and start from the same
    initial designs and seeds: how many of their shared seeds got identical initial returns."""

    a: str
    b: str
    identical: int
    shared: int


@dataclass
class Budget:
    """What each run of a table was set to do and what it used: ``config``, the first run's
    value of each of :data:`BUDGET_CONFIG` it has (a key its config predates is absent);
    ``env_steps`` and ``design_seconds``, means over the complete runs (``None``: none)."""

    config: dict[str, Any]
    env_steps: float | None  # env steps of a complete run
    design_seconds: float | None  # wall time of its design iterations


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
    # over seeds, of the per-seed means above
    mean_rho: Cell | None = field(init=False)
    mean_overestimation: Cell | None = field(init=False)
    mean_size_rho: Cell | None = field(init=False)

    def __post_init__(self) -> None:
        self.mean_rho = cell(list(self.seed_rho.values()))
        self.mean_overestimation = cell(list(self.seed_overestimation.values()))
        self.mean_size_rho = cell(list(self.seed_size_rho.values()))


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
    holds: bool | None = field(init=False)  # a's mean above b's (None: one has none)

    def __post_init__(self) -> None:
        missing = self.mean_a is None or self.mean_b is None
        self.holds = None if missing else self.mean_a > self.mean_b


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
    survival_share: float | None = field(init=False)  # share(survival)
    forward_share: float | None = field(init=False)  # share(forward)

    def __post_init__(self) -> None:
        self.survival_share = self.share(self.survival)
        self.forward_share = self.share(self.forward)

    def share(self, part: dict[int, float]) -> float | None:
        """``part``'s share of the return, over every seed's episodes (None: no return)."""
        total = sum(self.total.values())
        return None if total == 0 else sum(part.values()) / total


@dataclass
class Table:
    """Everything the leaderboard says about the runs of one group and env at one budget
    (``runs``, and ``empty_runs``, those without a design record, are attributes, not fields:
    the JSON view has each method's returns and :attr:`Report.run_summaries`)."""

    group: str
    env_id: str
    slug: str
    settings: dict[str, dict[str, Any]]  # config key -> method -> value, where methods differ
    runs: InitVar[list[RunRecord]]
    budget: Budget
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

    def __post_init__(self, runs: list[RunRecord]) -> None:
        self.runs = runs
        self.empty_runs = [r for r in runs if not r.designs]

    @property
    def title(self) -> str:
        label = ", ".join(filter(None, [self.task, self.variant]))
        return f"{self.env_id} ({label})" if label else self.env_id


@dataclass
class Scale:
    """What a table's normalised scores are relative to: the means that score 0 and 1."""

    zero: float  # the mean of the table's random method
    one: float  # the mean of its best method
    best: str


@dataclass
class NormalisedScores:
    """Later-iteration scores normalised per robot (one table each): 0 is the mean of the
    table's ``random`` method, 1 the mean of its best method; per method one aggregate over
    robots, the IQM of the pooled per-seed scores with a bootstrap stratified by robot."""

    tables: dict[str, str]  # slug -> title of each table normalised
    scale: dict[str, Scale]  # slug -> its scale
    per_table: dict[str, dict[str, Cell]]  # slug -> method -> over seeds
    aggregate: dict[str, Interval]  # method (the groups' own) -> IQM [CI] over robots
    robots: dict[str, int]  # method -> how many tables the aggregate pools
    # slugs where best - random is below the std of random's per-seed means: a scale that
    # seed noise alone could set, so the normalised numbers there are not to be read
    ill_conditioned: set[str] = field(default_factory=set)


@dataclass
class RunSummary:
    """One usable run directory, as the report lists it."""

    group: str
    env_id: str
    method: str
    seed: int
    profile: str
    status: str  # "complete" or "partial"
    design_iterations: int
    eval_returns: list[float]
    run_dir: Path

    @classmethod
    def of(cls, run: RunRecord) -> RunSummary:
        return cls(
            group=run.group,
            env_id=run.env_id,
            method=run.method,
            seed=run.seed,
            profile=run.profile,
            status="complete" if run.complete else "partial",
            design_iterations=len(run.designs),
            eval_returns=run.returns.tolist(),
            run_dir=run.run_dir,
        )


@dataclass
class PaperPValue:
    """One p-value the paper prints, between methods ``a`` and ``b``."""

    a: str
    b: str
    p_value: float


@dataclass
class PaperReference:
    """The paper's numbers the report compares against (:mod:`~c2bench.leaderboard.paper_table`):
    its budget, its table's columns (1-based design iterations), its table and its p-values."""

    budget: str = PAPER_BUDGET
    iterations: list[int] = field(default_factory=lambda: list(PAPER_ITERATIONS))
    table: dict[str, dict[str, PaperRow]] = field(
        default_factory=lambda: {env_id: dict(rows) for env_id, rows in PAPER_TABLE.items()}
    )
    p_values: dict[str, list[PaperPValue]] = field(
        default_factory=lambda: {
            env_id: [PaperPValue(a, b, p) for (a, b), p in pv.items()]
            for env_id, pv in PAPER_P_VALUES.items()
        }
    )


@dataclass
class Report:
    """The whole leaderboard (``runs``: the usable runs, an attribute, not a field; the JSON
    view lists them as ``run_summaries``)."""

    root: Path
    name: str
    description: str
    generated: str  # UTC, ISO 8601
    runs: InitVar[list[RunRecord]]
    problems: list[Problem]
    tables: list[Table]
    missing: list[str]  # labels of planned runs with no usable run directory
    groups: dict[str, str] = field(default_factory=dict)  # group -> description
    normalised: NormalisedScores | None = None
    cross_ground: list[CrossGround] = field(default_factory=list)  # one per robot retrained
    paper: PaperReference = field(default_factory=PaperReference)
    run_summaries: list[RunSummary] = field(init=False)

    def __post_init__(self, runs: list[RunRecord]) -> None:
        self.runs = runs
        self.run_summaries = [RunSummary.of(run) for run in runs]


def relative(report: Report, path: Path) -> str:
    """``path`` relative to the report's root where it is inside it."""
    path = Path(path)
    return (path.relative_to(report.root) if path.is_relative_to(report.root) else path).as_posix()
