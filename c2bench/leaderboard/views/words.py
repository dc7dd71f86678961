"""The report's words: the notes and every sentence (:func:`pair_verdict` is the one rule the
headlines are worded by), the Markdown view's (the JSON view writes none of them)."""

from __future__ import annotations

import json

from c2bench.leaderboard.model import (
    SIGNIFICANT,
    AblationStats,
    Budget,
    ClaimCheck,
    OrderingCheck,
    PairCheck,
    Table,
)
from c2bench.leaderboard.paper_table import PAPER_TABLE
from c2bench.leaderboard.stats import format_p, smallest_exact_p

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


# ----------------------------------------------------------------------------- sentences
def describe_budget(budget: Budget) -> str:
    """A table's budget (:attr:`Table.budget`): what its runs were set to do, and what they used."""
    c = budget.config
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
    if budget.env_steps is not None and budget.design_seconds is not None:
        steps, seconds = budget.env_steps, budget.design_seconds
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
