"""Rendering a :class:`~c2bench.leaderboard.aggregate.Report`: ``LEADERBOARD.md``,
``results.json`` and ``results.csv``. Every sentence the report says is built here, from the
numbers :mod:`~c2bench.leaderboard.aggregate` computed (the figures are
:mod:`~c2bench.leaderboard.plots`'s, passed in as paths).

The headlines are worded by one rule (:func:`pair_verdict`): a pair of the paper's ordering
"appears" only where our seeds put it in the paper's order and both Welch's test and the exact
Mann-Whitney test give p < 0.05; otherwise it is "same order, not significant" or "reversed",
with its p-values, and where so few seeds ran that the exact test cannot go below 0.05 the
verdict says that instead of reading anything into the p-values.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from c2bench.leaderboard.aggregate import (
    SIGNIFICANT,
    AblationStats,
    Cell,
    ClaimCheck,
    MethodStats,
    OrderingCheck,
    PairCheck,
    Report,
    RunRecord,
    Table,
    arm_of,
    cell,
    relative,
)
from c2bench.leaderboard.paper_table import (
    PAPER_BUDGET,
    PAPER_COMPARISONS,
    PAPER_ENV_NAMES,
    PAPER_ITERATIONS,
    PAPER_METHOD_NAMES,
    PAPER_P_VALUES,
    PAPER_TABLE,
    paper_ordering,
)
from c2bench.leaderboard.stats import Interval, count, format_p, smallest_exact_p

STATISTICS_NOTE = (
    "Design iterations are 0-based, as in `designs.jsonl`; the paper's `#k` is our iteration "
    "k-1. `it k`: evaluation return of the design chosen at design iteration k, mean ± std "
    "(ddof=1) over seeds; `(n=…)` marks cells that fewer seeds reached. `initial` / `later`: "
    "each seed's mean over its initial-design iterations (the same fixed designs for every "
    "method and seed) and over its later ones (chosen by the method: optimized by its search, "
    "random for `random`, or a fixed sequence), then mean ± std over seeds; methods are "
    "compared on the later ones. `IQM [95% CI]`: interquartile mean of the per-seed means "
    "(rliable's definition, 25 % trimmed mean) with a percentile CI from a stratified "
    "bootstrap over seeds (10,000 replicates). p-values: Welch's t-test "
    "(`scipy.stats.ttest_ind(equal_var=False)`) on the per-seed means, so the seeds are the "
    "independent samples (undefined with fewer than 2 seeds). The paper's p-values are "
    "reproduced exactly by a Student t-test on the ten column means of its table, i.e. it "
    "treats design iterations as independent samples; they are not comparable to ours. "
    "Budget-matched: each seed's best evaluation return so far once it has used that many env "
    "steps, mean over the seeds that got that far. Beside Welch's p: the exact two-sided "
    'Mann-Whitney test on the same per-seed means (`scipy.stats.mannwhitneyu(method="exact")`'
    "), which at n vs m seeds cannot go below 2 / C(n + m, n) (0.10 at 3 vs 3, 0.029 at 4 vs 4, "
    "0.0079 at 5 vs 5), and the probability of improvement `P(a > b)` (rliable's: the share of "
    "seed pairs where a's later mean beats b's, ties a half) with a 95 % percentile interval "
    "from a bootstrap over each method's seeds (2,000 replicates). A pair of the paper's "
    "ordering *appears* only where our seeds put it in the paper's order with both Welch's and "
    "the exact test at p < 0.05; otherwise it is said to be in the same order but not "
    "significant, or reversed; where the exact test cannot reach 0.05 at that many seeds, the "
    "verdict says so instead of citing the p-value as evidence."
)

NORMALISED_NOTE = (
    "Each seed's mean over its later design iterations, normalised per robot (per table): 0 is "
    "the mean of the table's `random` method (the same initial designs, then uniformly random "
    "designs), 1 the mean of the table's best method (of the group's own; named in the "
    "header). *ill-conditioned*: the best method's mean is less than one std of random's "
    "per-seed means above random's, so seed noise sets the scale and those numbers (and the "
    "aggregate over them) say little. Per robot: mean ± "
    "std over seeds; across robots: the IQM of every seed's normalised score of the method over "
    "the robots it ran on, with a 95 % percentile CI from a bootstrap stratified by robot "
    "(10,000 replicates); control arms (`ARM/METHOD`) are normalised but not pooled."
)

PROBE_NOTE = (
    "From each run's `probe.jsonl`: at the end of every design iteration the run's own "
    "Q-surrogate scores a fixed set of held-out probe designs and the population policy runs "
    "one zero-shot episode on each. `Spearman`: rank correlation between the scores and the "
    "zero-shot returns over the probe designs (1: the surrogate ranks them as they turn out), "
    "mean over seeds. `overestimation`: mean over the probe designs of the score minus the "
    "realised discounted return from the episode's start. Summary: each seed's mean over its "
    "iterations, then mean ± std over seeds; `rho > 0`: the share of (seed, iteration) pairs "
    "with a positive correlation. Runs without `probe.jsonl` are not in these tables."
)


# ----------------------------------------------------------------------------- sentences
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
    rule = c.get("initial_design_rule", "default_then_uniform")  # what the runs before it did
    listed = len(c.get("initial_designs") or [])
    text += f"; initial designs: rule `{rule}`" + (f" ({listed} listed first)" if listed else "")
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


def settings_lines(table: Table) -> list[str]:
    """Each config key that differs between the methods: ``KEY: METHOD VALUE, ...``."""
    return [
        f"`{key}`: " + ", ".join(f"{m} {json.dumps(v)}" for m, v in values.items())
        for key, values in table.settings.items()
    ]


def _p_text(c: PairCheck) -> str:
    """Welch's p and, where computed, the exact test's: ``"0.0125, exact 0.0079"``."""
    return format_p(c.p) + ("" if c.p_exact is None else f", exact {format_p(c.p_exact)}")


def underpowered_text(n_a: int, n_b: int) -> str:
    """What a comparison of so few seeds can say."""
    return (
        f"too few seeds to test ({n_a} vs {n_b}: the exact rank test cannot go below "
        f"p = {format_p(smallest_exact_p(n_a, n_b))})"
    )


def pair_verdict(c: PairCheck) -> str:
    """Our result on one pair, worded against the paper's (``c.a`` is the paper's better)."""
    p = _p_text(c)
    order = f"{c.a} > {c.b}" if c.same_order else f"{c.b} > {c.a}"
    if c.p is None:  # Welch's test needs two seeds a side: no verdict either way yet
        return f"not tested yet ({order} on the means; p = n/a)"
    if c.underpowered:
        return f"{order} on the means, {underpowered_text(c.n_a, c.n_b)}"
    if c.paper_differs is False:  # the paper's own test found no difference
        if c.significant:
            high, low = (c.a, c.b) if c.same_order else (c.b, c.a)
            return f"a difference the paper did not find: {high} > {low} (p = {p})"
        return f"no significant difference, as in the paper (p = {p})"
    if c.appears:
        return f"{c.a} > {c.b} appears (p = {p})"
    if c.same_order:
        return f"same order, not significant (p = {p})"
    if c.significant:
        return f"reversed: {c.b} > {c.a}, significant (p = {p})"
    return f"reversed order ({c.b} > {c.a}), not significant (p = {p})"


def ordering_sentence(table: Table) -> str:
    """Whether the paper's ordering of its table's methods appears on our later iterations,
    pair by pair, for the group's methods and each control arm's (empty for an ablation,
    which is not the table's protocol)."""
    if table.ablation is not None:
        return ""
    if table.env_id not in PAPER_TABLE:
        return "The paper reports no results for this env."
    if not table.ordering_checks:
        return (
            "Fewer than two of the paper's table methods have later (optimized) design "
            "iterations here, so there is no ordering to compare with the paper's."
        )
    return " ".join(_ordering_check_sentence(table, check) for check in table.ordering_checks)


def _ordering_check_sentence(table: Table, check: OrderingCheck) -> str:
    claim = " > ".join(check.paper)
    observed = " > ".join(f"{m} ({check.means[m]:.2f})" for m in check.ours)
    if check.appears:
        head = f"**The paper's ordering {claim} appears**"
    elif check.same_order:
        head = f"**The paper's ordering {claim}: same order, not significant**"
    else:
        head = f"**The paper's ordering {claim} does not appear**"
    if check.arm:
        head = f"Control arm `{check.arm}`: {head}"
    seeds = ", ".join(f"{m} {table.methods[m].n_seeds}" for m in check.paper)
    pairs = "; ".join(f"{c.a} vs {c.b}: {pair_verdict(c)}" for c in check.pairs)
    significant = sum(c.significant for c in check.pairs)
    return (
        f"{head} on the later (optimized) design iterations: we get {observed}. Pair by pair "
        f"(Welch's t-test and the exact Mann-Whitney test over seeds: {seeds}): {pairs}; "
        f"{significant} of {len(check.pairs)} pairs differ at p < {SIGNIFICANT}."
    )


def initial_note(table: Table) -> str | None:
    """Whether methods that share networks, settings, initial designs and seeds got the same
    returns on their initial designs (they should: same networks, same data)."""
    notes = []
    for match in table.initial_matches:
        text = (
            f"{match.a} and {match.b} start from the same initial designs with the same seeds: "
            f"their initial iterations have identical eval returns in {match.identical} of "
            f"{match.shared} shared seeds"
        )
        if match.identical == match.shared:
            text += ", so only the later iterations tell them apart."
        else:
            text += "; in the others they differ before their searches chose any design."
        notes.append(text)
    return " ".join(notes) or None


def ablation_quantity(ablation: AblationStats) -> str:
    """What the ablation's per-seed score is, in words."""
    which = ", ".join(str(i) for i in ablation.read)
    if ablation.spec.quantity == "population":
        return f"the population policy's evaluation return, mean over design iterations {which}"
    return f"the individual's training-episode return, mean over design iterations {which}"


def ablation_sentence(ablation: AblationStats) -> str:
    """The paper's reading of its figure, and whether our runs show it (for the group's
    methods and, where it has control arms, for each arm's methods in their place)."""
    spec = ablation.spec
    head = f"The paper: {spec.text}. Checked on {ablation_quantity(ablation)} (per seed):"
    checks = [c for c in ablation.claims if c.holds is not None]
    if not checks:
        scored = any(s.score for s in ablation.methods.values())
        missing = (
            " no population evaluation is recorded (run with `eval_population = true`)"
            if spec.quantity == "population" and not scored
            else " too few methods or iterations to compare"
        )
        return f"{head}{missing}."
    arms = list(dict.fromkeys(c.arm for c in checks))
    verdicts = [_claims_verdict(ablation, [c for c in checks if c.arm == arm]) for arm in arms]
    return f"{head} {' '.join(verdicts)}"


def _claims_verdict(ablation: AblationStats, checks: list[ClaimCheck]) -> str:
    spec = ablation.spec
    label = {m: s.label for m, s in ablation.methods.items()}
    parts = [
        f"{label[c.a]} ({c.mean_a:.2f}) {'>' if c.holds else '<='} {label[c.b]} "
        f"({c.mean_b:.2f}), Welch p = {format_p(c.p_value)}"
        for c in checks
    ]
    held = sum(bool(c.holds) for c in checks)
    significant = sum(
        bool(c.holds) and c.p_value is not None and c.p_value < SIGNIFICANT for c in checks
    )
    if held == len(spec.claims) == significant:
        verdict = f"**the paper's claim appears** (all {held} comparisons at p < {SIGNIFICANT})"
    elif held == len(spec.claims):
        verdict = (
            f"**the paper's claim: same order, not significant** ({significant} of {held} "
            f"comparisons at p < {SIGNIFICANT})"
        )
    else:
        missing = "" if len(checks) == len(spec.claims) else ", some methods missing"
        verdict = (
            f"**the paper's claim does not appear** ({held} of {len(spec.claims)} of its "
            f"comparisons hold{missing})"
        )
    arm = f"Control arm `{checks[0].arm}`: " if checks[0].arm else ""
    return f"{arm}{'; '.join(parts)}: {verdict}."


def _fmt(c: Cell | None, n_seeds: int | None = None) -> str:
    if c is None:
        return "–"
    text = f"{c.mean:.2f} ± {c.std:.2f}" if c.std is not None else f"{c.mean:.2f}"
    return text + (f" (n={c.n})" if n_seeds is not None and c.n < n_seeds else "")


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _method_label(s: MethodStats) -> str:
    return s.method + (f" (partial: seeds {s.partial_seeds})" if s.partial_seeds else "")


def _span(first: int, last: int) -> str:
    return f"it {first}" if first == last else f"it {first}–{last}"


def _iteration_table(table: Table) -> list[str]:
    """Every design iteration, or the paper's columns, with the mean over every iteration
    (the header says which)."""
    rows = []
    for s in table.methods.values():
        cells = [_fmt(s.cells.get(k), s.n_seeds) for k in table.columns]
        iqm_text = f"{s.iqm.point:.2f} [{s.iqm.low:.2f}, {s.iqm.high:.2f}]"
        rows.append([_method_label(s), str(s.n_seeds), *cells, _fmt(s.all), iqm_text])
    longest = max(len(s.cells) for s in table.methods.values())
    span = _span(0, longest - 1)
    header = [
        "Method",
        "n seeds",
        *(f"it {k}" for k in table.columns),
        f"Mean ({span})",
        f"IQM ({span}) [95% CI]",
    ]
    lines = _table(header, rows)
    if len(table.columns) < longest:
        lines += [
            "",
            f"Columns: the paper's #2, #4, ... (our iterations 1, 3, ...); Mean and IQM are "
            f"over every iteration, {span}, of each seed.",
        ]
    return lines


def _split_table(table: Table) -> list[str]:
    config = table.runs[0].config
    n_initial = int(config.get("n_initial_designs", 0))
    total = int(config.get("design_iterations", 0))
    initial = _span(0, n_initial - 1) if n_initial else "none"
    later = _span(n_initial, total - 1) if total > n_initial else "none"
    rows = []
    for s in table.methods.values():
        later_iqm = (
            f"{s.later_iqm.point:.2f} [{s.later_iqm.low:.2f}, {s.later_iqm.high:.2f}]"
            if s.later_iqm
            else "–"
        )
        best = cell(list(s.best.values()))
        rows.append(
            [
                _method_label(s),
                str(s.n_seeds),
                _fmt(s.initial, s.n_seeds),
                _fmt(s.later, s.n_seeds),
                later_iqm,
                _fmt(best),
            ]
        )
    header = [
        "Method",
        "n seeds",
        f"initial ({initial})",
        f"later ({later})",
        "IQM later [95% CI]",
        "best eval return",
    ]
    return _table(header, rows)


def _drop_empty(header: list[str], rows: list[list[str]], optional: str) -> list[str]:
    """The table without its column ``optional`` where no row has a value in it."""
    k = header.index(optional)
    if all(row[k] in ("–", "n/a") for row in rows):
        header = header[:k] + header[k + 1 :]
        rows = [row[:k] + row[k + 1 :] for row in rows]
    return _table(header, rows)


def _interval(i: Interval | None, digits: int = 2) -> str:
    return "–" if i is None else f"{i.point:.{digits}f} [{i.low:.{digits}f}, {i.high:.{digits}f}]"


def _exact(p: float | None, floor: float | None) -> str:
    """The exact test's p, or that it cannot reach 0.05 at these seeds."""
    if floor is not None and floor >= SIGNIFICANT:
        return f"n too small (≥ {format_p(floor)})"
    return format_p(p)


def _comparison_table(table: Table) -> list[str]:
    rows = [
        [
            f"{c.a} vs {c.b}",
            _fmt(table.methods[c.a].later),
            _fmt(table.methods[c.b].later),
            format_p(c.p_later),
            _exact(c.p_later_exact, c.p_later_floor),
            _interval(c.poi_later),
            format_p(c.p_initial),
            format_p(c.p_all),
            format_p(c.paper_p_value),
        ]
        for c in table.comparisons
    ]
    header = ["Pair", "later a", "later b", "p later (Welch)", "p later (exact MW)",
              "P(a > b) later [95% CI]", "p initial (Welch)", "p all (Welch)",
              "p (paper)"]  # fmt: skip
    return _drop_empty(header, rows, "p initial (Welch)")


def _budget_table(table: Table) -> list[str]:
    view = table.budget_matched
    header = ["Method", *(f"at {p:,} env steps" for p in view.points)]
    rows = [[m, *(_fmt(c, table.methods[m].n_seeds) for c in view.cells[m])] for m in table.methods]
    return _table(header, rows)


def _number(value: float | None, digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _beta_table(table: Table) -> list[str]:
    rows = [
        [
            m,
            str(len(b.series)),
            str(b.n),
            f"{100 * b.inside:.0f} %",
            f"{b.mean:.3f}",
            _number(b.initial_mean),
            _number(b.later_mean),
        ]
        for m, b in table.betas.items()
    ]
    header = ["Method", "seeds", "episodes with a beta", "beta in (0, 1)", "mean beta",
              "mean, initial designs", "mean, later designs"]  # fmt: skip
    return _drop_empty(header, rows, "mean, initial designs")


def _probe_section(table: Table) -> list[str]:
    """The surrogate-fidelity tables: per iteration, then per method, then the tests."""
    probes = table.probes
    iterations = sorted({i for p in probes.values() for i in (*p.rho, *p.overestimation)})
    n_seeds = {m: len(p.seed_rho | p.seed_overestimation) for m, p in probes.items()}

    def per_iteration(values: dict[int, dict[int, float]], m: str) -> list[str]:
        out = []
        for i in iterations:
            c = cell(list(values.get(i, {}).values()))
            n = "" if c is None or c.n == n_seeds[m] else f" (n={c.n})"
            out.append("–" if c is None else f"{c.mean:.2f}{n}")
        return out

    header = ["Method", "seeds", *(f"it {i}" for i in iterations)]
    lines = ["#### Surrogate fidelity: held-out probe designs", "", PROBE_NOTE, ""]
    lines += ["Spearman correlation, score vs zero-shot return (mean over seeds):", ""]
    lines += _table(
        header, [[m, str(n_seeds[m]), *per_iteration(p.rho, m)] for m, p in probes.items()]
    )
    lines += ["", "Overestimation, score minus realised discounted return (mean over seeds):", ""]
    lines += _table(
        header,
        [[m, str(n_seeds[m]), *per_iteration(p.overestimation, m)] for m, p in probes.items()],
    )
    rows = [
        [
            m,
            str(n_seeds[m]),
            str(p.n_designs),
            _fmt(p.mean_rho),
            _fmt(p.mean_size_rho),
            "–" if p.positive is None else f"{100 * p.positive:.0f} %",
            _fmt(p.mean_overestimation),
            _number(p.seconds, 1),
        ]
        for m, p in probes.items()
    ]
    summary = ["Method", "seeds", "probe designs", "mean Spearman", "size alone: Spearman",
               "rho > 0", "mean overestimation", "probe s / iteration"]  # fmt: skip
    lines += ["", *_drop_empty(summary, rows, "probe s / iteration"), ""]
    lines += [
        "`size alone`: the Spearman correlation of ranking the same probe designs by their "
        "mean scale (the mean of the design's coordinates) alone against the same zero-shot "
        "returns, per seed mean over iterations: what the surrogate adds is its Spearman "
        "beyond this one.",
        "",
    ]
    if table.probe_comparisons:
        tests = "; ".join(
            f"{c.a} ({c.mean_a:.2f}, {count(c.n_a, 'seed')}) vs "
            f"{c.b} ({c.mean_b:.2f}, {count(c.n_b, 'seed')}): p = {format_p(c.p)}"
            for c in table.probe_comparisons
        )
        lines += [f"Welch's t-test on the per-seed mean Spearman: {tests}.", ""]
    return lines


def _ablation_section(table: Table) -> list[str]:
    ab = table.ablation
    lines = [f"#### The paper's ablation: {ab.spec.title}", ""]
    designs = "; ".join(
        f"it {i}: [{', '.join(f'{v:.2f}' for v in ab.designs[i].values())}]" for i in ab.iterations
    )
    lines += [f"Designs ({', '.join(next(iter(ab.designs.values())))}): {designs}.", ""]
    score_name = "population eval" if ab.spec.quantity == "population" else "training return"
    rows = []
    for m, s in ab.methods.items():
        n = len(table.methods[m].seed_means)
        evals = [v for i in ab.read for v in s.eval_individual.get(i, [])]
        pops = [v for i in ab.read for v in s.eval_population.get(i, [])]
        rows.append(
            [
                f"{s.label} (`{m}`)",
                str(n),
                _fmt(cell(list(s.score.values()))),
                _fmt(cell(list(s.first.values()))),
                _fmt(cell(evals)),
                _fmt(cell(pops)),
            ]
        )
    read = ", ".join(str(i) for i in ab.read)
    header = [
        "Method",
        "n seeds",
        f"{score_name} (its per-seed mean)",
        "first 3 episodes",
        "eval individual",
        "eval population",
    ]
    lines += _table(header, rows) + [""]
    lines += [
        f"Over design iterations {read}. Score: {ablation_quantity(ab)}. `first 3 episodes`: "
        "the mean return of the individual's first three training episodes of each design "
        "(the paper's 'initial rewards'); `eval`: the deterministic evaluation after each "
        "design's training, pooled over seeds and designs.",
        "",
        ablation_sentence(ab),
        "",
    ]
    return lines


def _paper_section(table: Table) -> list[str]:
    """The paper's table with our numbers beside it (its layout: #2, #4, ..., #20 and the mean
    of those columns), then each pair the paper tests, its verdict and ours."""
    env_id = table.env_id
    columns = [k - 1 for k in PAPER_ITERATIONS]
    rows = []
    for m, r in PAPER_TABLE[env_id].items():
        name = f"{PAPER_METHOD_NAMES[m]} (`{m}`)"
        cells = (_fmt(Cell(a, b, 0)) for a, b in zip(r.means, r.stds, strict=True))  # n unstated
        rows.append([f"{name}, paper", *cells, f"{r.mean:.2f}"])
        for method, s in table.methods.items():  # ours, and each control arm's
            if arm_of(method)[1] == m:
                label = f"{PAPER_METHOD_NAMES[m]} (`{method}`), ours (n={s.n_seeds})"
                ours = [_fmt(s.cells.get(k), s.n_seeds) for k in columns]
                rows.append([label, *ours, _fmt(table.paper_means.get(method))])
    ours_last = max(len(s.cells) for s in table.methods.values()) - 1
    reach = [k + 1 for k in columns if k <= ours_last]
    short = (
        f" Our runs reach only #{reach[-1]}: our Mean is over #2–#{reach[-1]}, the paper's over "
        "#2–#20, so they are not the same quantity."
        if reach and reach[-1] < PAPER_ITERATIONS[-1]
        else ""
    )
    lines = [
        '#### The paper\'s table (Table "Morphology optimization results") and ours beside it',
        "",
        f"The paper's budget: {PAPER_BUDGET} Its `#k` is our iteration k-1. Our rows: mean ± std "
        "over seeds of the evaluation return at each column; Mean: each seed's mean over these "
        f"columns, then mean ± std over seeds (our budget is above, not the paper's).{short}",
        "",
        *_table(["Method", *(f"#{k}" for k in PAPER_ITERATIONS), "Mean"], rows),
        "",
    ]
    bullets = []
    for a, b in PAPER_COMPARISONS:
        paper_p = format_p(PAPER_P_VALUES[env_id][(a, b)])
        ours = [c for c in table.paper_pairs if {arm_of(c.a)[1], arm_of(c.b)[1]} == {a, b}]
        first, second = sorted((a, b), key=paper_ordering(env_id).index)
        said = (
            f"{first} > {second} (p = {paper_p})"
            if PAPER_P_VALUES[env_id][(a, b)] < SIGNIFICANT
            else f"no significant difference (p = {paper_p})"
        )
        text = f"- {PAPER_METHOD_NAMES[a]} vs {PAPER_METHOD_NAMES[b]}: the paper finds {said}; "
        if not ours:
            text += "we have no later iterations of both methods here."
        else:
            text += (
                "; ".join(
                    f"ours on the later iterations {c.a} {c.mean_a:.2f} ({count(c.n_a, 'seed')}) vs "
                    f"{c.b} {c.mean_b:.2f} ({count(c.n_b, 'seed')}): {pair_verdict(c)}"
                    for c in ours
                )
                + "."
            )
        bullets.append(text)
    lines += [
        "The paper's pairs (its p: a Student t-test over its ten columns; ours: Welch's over "
        "seeds on each seed's mean over its later iterations):",
        "",
        *bullets,
        "",
    ]
    return lines


def _links(report: Report, paths: list[Path]) -> list[str]:
    return [f"![{p.stem}]({relative(report, p)})" for p in paths]


def _table_section(report: Report, table: Table, images: list[Path], level: str) -> list[str]:
    paper_name = PAPER_ENV_NAMES.get(table.env_id)
    lines = [f"{level} {table.title}" + (f" (the paper's {paper_name})" if paper_name else ""), ""]
    lines += [f"Budget: {describe_budget(table.runs)}.", ""]
    if table.settings:
        settings = "; ".join(settings_lines(table))
        lines += [f"Settings that differ between methods: {settings}.", ""]
    if table.empty_runs:
        labels = ", ".join(f"{r.method}/seed{r.seed}" for r in table.empty_runs)
        lines += [f"Started, no design iteration yet: {labels}.", ""]
    if not table.methods:
        return lines + ["No run has finished a design iteration yet.", ""]
    by_name = {p.stem.split("_", 1)[0]: p for p in images}
    lines += ["#### Every design iteration", "", *_iteration_table(table), ""]
    lines += _links(report, [by_name[k] for k in ("returns", "designs") if k in by_name])
    lines += [""]
    if table.ablation is None:  # an ablation's designs are a fixed sequence: none is initial
        lines += ["#### Initial and later (optimized) design iterations", ""]
        lines += [*_split_table(table), ""]
        if note := initial_note(table):
            lines += [note, ""]
        if sentence := ordering_sentence(table):
            lines += [sentence, ""]
        ordering = " > ".join(table.ordering)
        lines += [f"All methods by mean return on the later iterations: {ordering}.", ""]
    if table.comparisons:
        lines += [*_comparison_table(table), ""]
    if table.retrain is not None:
        lines += _retrain_section(table)
    if table.return_terms:
        lines += _terms_section(table)
    if table.budget_matched is not None:
        lines += ["#### Budget-matched: best evaluation return so far against env steps", ""]
        lines += [
            f"Every run of this table reached {table.budget_matched.budget:,} env steps.",
            "",
            *_budget_table(table),
            "",
        ]
        lines += _links(report, [by_name["budget"]] if "budget" in by_name else [])
        lines += [""]
    if table.betas:
        lines += ["#### The individual's BC weight beta per training episode", ""]
        lines += [*_beta_table(table), ""]
        lines += _links(report, [by_name["beta"]] if "beta" in by_name else [])
        lines += [""]
    if table.probes:
        lines += _probe_section(table)
        lines += [*_links(report, [by_name["probe"]] if "probe" in by_name else []), ""]
    if table.ablation is not None:
        lines += _ablation_section(table)
        lines += _links(report, [by_name["ablation"]] if "ablation" in by_name else [])
        lines += [""]
    elif table.env_id in PAPER_TABLE:
        lines += _paper_section(table)
    return lines


def render_markdown(report: Report, images: dict[str, list[Path]] | None = None) -> str:
    """The text of ``LEADERBOARD.md`` (``images``: table slug -> its figures)."""
    images = images or {}
    n_complete = sum(r.complete for r in report.runs)
    lines = [f"# Leaderboard: {report.name}", ""]
    if report.description:
        lines += [report.description, ""]
    lines += [
        f"Generated {report.generated} from {len(report.runs)} usable run directories under "
        f"`{report.root}`: {n_complete} complete, {len(report.runs) - n_complete} partial"
        + (f"; {len(report.problems)} problem(s), see below" if report.problems else "")
        + (f"; {len(report.missing)} planned runs not started" if report.missing else "")
        + ".",
        "",
    ]
    if report.problems:
        lines += [
            "## Problems",
            "",
            "Runs with these problems are left out of the tables or kept apart, as each line "
            "says (`c2 bench report --strict` makes them errors).",
            "",
            *(f"- {p.text(report.root)}" for p in report.problems),
            "",
        ]
    lines += ["**Statistics.** " + STATISTICS_NOTE, ""]
    current_group = None
    for table in report.tables:
        level = "##"
        if table.group:
            if table.group != current_group:
                current_group = table.group
                about = report.groups.get(table.group, "")
                lines += [f"## Group `{table.group}`" + (f": {about}" if about else ""), ""]
            level = "###"
        lines += _table_section(report, table, images.get(table.slug, []), level)
    if report.normalised is not None:
        lines += _normalised_section(report)
    lines += ["## Runs", ""]
    rows = [
        [
            r.group or "–",
            r.env_id,
            r.method,
            str(r.seed),
            r.profile,
            "complete" if r.complete else "partial",
            str(len(r.designs)),
            f"{r.returns.max():.2f}" if r.designs else "–",
            f"`{relative(report, r.run_dir)}`",
        ]
        for r in report.runs
    ]
    header = ["Group", "Env", "Method", "Seed", "Profile", "Status", "Design iterations"]
    lines += _table([*header, "Best eval return", "Directory"], rows)
    if report.missing:
        lines += [
            "",
            "Planned in experiment.json, no usable run directory (not started, failed at "
            "start-up: see its bench.log, or left out above): " + ", ".join(report.missing) + ".",
        ]
    return "\n".join(lines) + "\n"


RETRAIN_NOTE = (
    "From `c2 bench retrain` (`c2bench.leaderboard.retrain`): each complete run's chosen "
    "design (its later design with the best evaluation return) gets a fresh TD3 controller "
    "trained from scratch on one schedule, the same for every method (the profile's "
    "initial-design episodes, networks and gradient steps; no population), and is evaluated; "
    "the robot's default design and uniform random designs get the same schedule and training "
    "seeds as references. `retrained`: mean ± std over runs (seeds) of the chosen design's "
    "retrained return; `in the run`: that design's evaluation return inside the co-design run "
    "(the run's controller after its whole history); `P(> default)` / `P(> random designs)`: "
    "the probability that a run's retrained choice beats the default design's / a random "
    "design's retrained return, with a 95 % bootstrap interval."
)


TERMS_NOTE = (
    "From the `eval_reward_terms` of `designs.jsonl` (runs made before the field existed have "
    "none): the evaluation episodes of the later designs, each return split into the terms the "
    "env reports in `info`: `forward` (`reward_forward`, forward progress), `survival` (the "
    "per-step reward for staying alive: `reward_survive`, or the quadruped's "
    "`reward_constant`) and `other` (control and contact costs). Per episode, mean ± std over "
    "seeds; `survival share` / `forward share`: that term's sum over the shown episodes over "
    "the sum of their returns."
)


def _terms_section(table: Table) -> list[str]:
    def share(v: float | None) -> str:
        return "–" if v is None else f"{100 * v:.0f} %"

    rows = [
        [
            m,
            str(len(t.total)),
            _fmt(cell(list(t.total.values()))),
            _fmt(cell(list(t.forward.values()))),
            _fmt(cell(list(t.survival.values()))),
            _fmt(cell(list(t.other.values()))),
            share(t.share(t.survival)),
            share(t.share(t.forward)),
        ]
        for m, t in table.return_terms.items()
    ]
    header = ["Method", "seeds", "return", "forward", "survival", "other", "survival share",
              "forward share"]  # fmt: skip
    lines = ["#### What a later design's evaluation return is made of", "", TERMS_NOTE, ""]
    return lines + [*_table(header, rows), ""]


def _retrain_section(table: Table) -> list[str]:
    view = table.retrain
    rows = [
        [
            m,
            str(len(values)),
            _fmt(cell(list(values.values()))),
            _fmt(cell(list(view.run_returns[m].values()))),
            _interval(view.vs_default.get(m)),
            _interval(view.vs_random.get(m)),
        ]
        for m, values in view.methods.items()
    ]
    if view.default:
        rows.append(["default design (reference)", "–", _fmt(cell(view.default)), "–", "–", "–"])
    if view.random:
        values = list(view.random.values())
        label = f"{count(len(values), 'uniform random design')} (reference)"
        rows.append([label, "–", _fmt(cell(values)), "–", "–", "–"])
    header = ["Design", "runs", "retrained", "in the run", "P(> default) [95% CI]",
              "P(> random designs) [95% CI]"]  # fmt: skip
    schedule = (
        "the schedule differs between entries"
        if view.schedule is None
        else "schedule " + json.dumps(view.schedule, sort_keys=True)
    )
    lines = ["#### Design quality by retraining", "", RETRAIN_NOTE, ""]
    return lines + [*_table(header, rows), "", f"Retrained with {schedule}.", ""]


def _normalised_section(report: Report) -> list[str]:
    view = report.normalised
    slugs = list(view.tables)
    methods = list(dict.fromkeys(m for slug in slugs for m in view.per_table[slug]))

    def title(slug: str) -> str:
        flag = "; ill-conditioned" if slug in view.ill_conditioned else ""
        return f"{view.tables[slug]} (1 = {view.scale[slug][2]}{flag})"

    header = ["Method", *(title(s) for s in slugs)]
    header += ["robots", "IQM across robots [95% CI]"]
    rows = [
        [
            m,
            *(_fmt(view.per_table[s].get(m)) for s in slugs),
            str(view.robots.get(m, "–")),
            _interval(view.aggregate.get(m)),
        ]
        for m in methods
    ]
    return [
        "## Normalised scores across robots",
        "",
        NORMALISED_NOTE,
        "",
        *_table(header, rows),
        "",
    ]


# ----------------------------------------------------------------------------- machine-readable
def _cell_dict(c: Cell | None) -> dict[str, Any] | None:
    return None if c is None else vars(c)


def _seeds(values: dict[int, float]) -> dict[str, float]:
    return {str(k): v for k, v in values.items()}


def _pair_dict(c: PairCheck) -> dict[str, Any]:
    extra = {"underpowered": c.underpowered}
    return {**dataclasses.asdict(c), "same_order": c.same_order, "appears": c.appears, **extra}


def report_to_dict(report: Report) -> dict[str, Any]:
    """The content of ``results.json``."""

    def stats_dict(s: MethodStats) -> dict[str, Any]:
        return {
            "n_seeds": s.n_seeds,
            "partial_seeds": s.partial_seeds,
            "cells": {str(k): vars(c) for k, c in s.cells.items()},
            "seed_means": _seeds(s.seed_means),
            "initial_means": _seeds(s.initial_means),
            "later_means": _seeds(s.later_means),
            "all": _cell_dict(s.all),
            "initial": _cell_dict(s.initial),
            "later": _cell_dict(s.later),
            "iqm": vars(s.iqm),
            "later_iqm": None if s.later_iqm is None else vars(s.later_iqm),
            "best": _seeds(s.best),
            "returns": {str(r.seed): r.returns.tolist() for r in s.runs},
        }

    tables = []
    for t in report.tables:
        entry: dict[str, Any] = {
            "group": t.group,
            "env_id": t.env_id,
            "slug": t.slug,
            "budget": describe_budget(t.runs),
            "columns": t.columns,
            "methods": {m: stats_dict(s) for m, s in t.methods.items()},
            "comparisons": [
                {**dataclasses.asdict(c), "underpowered": c.underpowered} for c in t.comparisons
            ],
            "ordering": t.ordering,
            "paper_ordering": paper_ordering(t.env_id),
            "ordering_sentence": ordering_sentence(t),
            "paper_pairs": [_pair_dict(c) for c in t.paper_pairs],
            "paper_layout_means": {m: _cell_dict(c) for m, c in t.paper_means.items()},
        }
        if t.budget_matched is not None:
            entry["budget_matched"] = {
                "budget": t.budget_matched.budget,
                "points": t.budget_matched.points,
                "cells": {
                    m: [_cell_dict(c) for c in cells] for m, cells in t.budget_matched.cells.items()
                },
            }
        entry["beta"] = {
            m: {
                "episodes": b.n,
                "inside_0_1": b.inside,
                "mean": b.mean,
                "mean_initial": b.initial_mean,
                "mean_later": b.later_mean,
            }
            for m, b in t.betas.items()
        }
        if t.return_terms:
            entry["return_terms"] = {
                m: {
                    "forward": _seeds(r.forward),
                    "survival": _seeds(r.survival),
                    "other": _seeds(r.other),
                    "return": _seeds(r.total),
                    "survival_share": r.share(r.survival),
                    "forward_share": r.share(r.forward),
                }
                for m, r in t.return_terms.items()
            }
        if t.retrain is not None:
            entry["retrain"] = {
                "chosen": {m: _seeds(v) for m, v in t.retrain.methods.items()},
                "in_the_run": {m: _seeds(v) for m, v in t.retrain.run_returns.items()},
                "default": t.retrain.default,
                "random": t.retrain.random,
                "schedule": t.retrain.schedule,
                "p_above_default": {
                    m: None if i is None else vars(i) for m, i in t.retrain.vs_default.items()
                },
                "p_above_random": {
                    m: None if i is None else vars(i) for m, i in t.retrain.vs_random.items()
                },
            }
        if t.probes:
            entry["probe"] = {
                "methods": {
                    m: {
                        "n_designs": p.n_designs,
                        "spearman": {str(i): _seeds(v) for i, v in p.rho.items()},
                        "overestimation": {str(i): _seeds(v) for i, v in p.overestimation.items()},
                        "seed_spearman": _seeds(p.seed_rho),
                        "seed_size_spearman": _seeds(p.seed_size_rho),
                        "seed_overestimation": _seeds(p.seed_overestimation),
                        "share_positive": p.positive,
                        "seconds_per_iteration": p.seconds,
                    }
                    for m, p in t.probes.items()
                },
                "comparisons": [_pair_dict(c) for c in t.probe_comparisons],
            }
        if t.ablation is not None:
            ab = t.ablation
            entry["ablation"] = {
                "kind": ab.kind,
                "read_iterations": ab.read,
                "scores": {
                    m: {str(k): v for k, v in s.score.items()} for m, s in ab.methods.items()
                },
                "claims": [
                    {
                        "a": c.a,
                        "b": c.b,
                        "mean_a": c.mean_a,
                        "mean_b": c.mean_b,
                        "holds": c.holds,
                        "p_value": c.p_value,
                    }
                    for c in ab.claims
                ],  # fmt: skip
                "sentence": ablation_sentence(ab),
            }
        tables.append(entry)
    return {
        "name": report.name,
        "root": str(report.root),
        "generated_utc": report.generated,
        "statistics": STATISTICS_NOTE,
        "problems": [
            {"kind": p.kind, "path": relative(report, p.path), "message": p.message}
            for p in report.problems
        ],
        "tables": tables,
        "runs": [
            {
                "group": r.group,
                "env_id": r.env_id,
                "method": r.method,
                "seed": r.seed,
                "profile": r.profile,
                "status": "complete" if r.complete else "partial",
                "design_iterations": len(r.designs),
                "eval_returns": r.returns.tolist(),
                "run_dir": relative(report, r.run_dir),
            }
            for r in report.runs
        ],
        "missing_runs": report.missing,
        "normalised": None
        if report.normalised is None
        else {
            "note": NORMALISED_NOTE,
            "tables": report.normalised.tables,
            "scale": {
                slug: {"zero": z, "one": o, "best": b}
                for slug, (z, o, b) in report.normalised.scale.items()
            },
            "per_table": {
                slug: {m: _cell_dict(c) for m, c in cells.items()}
                for slug, cells in report.normalised.per_table.items()
            },
            "aggregate": {m: vars(i) for m, i in report.normalised.aggregate.items()},
            "robots": report.normalised.robots,
            "ill_conditioned": sorted(report.normalised.ill_conditioned),
        },
        "paper": {
            "budget": PAPER_BUDGET,
            "iterations": list(PAPER_ITERATIONS),
            "table": {
                env_id: {m: vars(row) for m, row in rows.items()}
                for env_id, rows in PAPER_TABLE.items()
            },
            "p_values": {
                env_id: [{"a": a, "b": b, "p_value": p} for (a, b), p in pv.items()]
                for env_id, pv in PAPER_P_VALUES.items()
            },
        },
    }


CSV_FIELDS = (
    "source",
    "group",
    "env_id",
    "method",
    "statistic",
    "n_seeds",
    "value",
    "std",
    "ci_low",
    "ci_high",
)


def csv_rows(report: Report) -> list[dict[str, Any]]:
    """Long-format rows of ``results.csv``: ours and the paper's, one statistic per row.

    Our statistics: ``iteration_K`` (0-based), ``mean``, ``mean_initial``, ``mean_later``,
    ``iqm``, ``iqm_later``, ``probe_spearman`` and ``probe_overestimation`` (over seeds of
    each seed's mean over its iterations, where runs have a probe), ``best_so_far_at_N`` (env
    steps); the paper's: ``#K`` as it prints them (1-based) and ``mean``.
    """
    rows = []
    for t in report.tables:
        for m, s in t.methods.items():
            base = {"source": "ours", "group": t.group, "env_id": t.env_id, "method": m}

            def add(statistic: str, c: Cell | None, base=base) -> None:
                if c is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": statistic,
                            "n_seeds": c.n,
                            "value": c.mean,
                            "std": c.std,
                        }
                    )

            for k in t.columns:
                add(f"iteration_{k}", s.cells.get(k))
            add("mean", s.all)
            add("mean_initial", s.initial)
            add("mean_later", s.later)
            for name, interval in (("iqm", s.iqm), ("iqm_later", s.later_iqm)):
                if interval is not None:
                    rows.append(
                        {
                            **base,
                            "statistic": name,
                            "n_seeds": s.n_seeds,
                            "value": interval.point,
                            "ci_low": interval.low,
                            "ci_high": interval.high,
                        }
                    )
            if m in t.probes:
                add("probe_spearman", t.probes[m].mean_rho)
                add("probe_overestimation", t.probes[m].mean_overestimation)
            if t.budget_matched is not None:
                for point, c in zip(
                    t.budget_matched.points, t.budget_matched.cells[m], strict=True
                ):
                    add(f"best_so_far_at_{point}", c)
    for env_id, table in PAPER_TABLE.items():
        for m, r in table.items():
            base = {"source": "paper", "group": "", "env_id": env_id, "method": m}
            for k, mean, std in zip(PAPER_ITERATIONS, r.means, r.stds, strict=True):
                rows.append({**base, "statistic": f"#{k}", "value": mean, "std": std})
            rows.append({**base, "statistic": "mean", "value": r.mean})
    return rows
