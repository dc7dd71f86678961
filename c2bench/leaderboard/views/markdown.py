"""The Markdown view: ``LEADERBOARD.md`` (:func:`render_markdown`), its tables and sections;
the sentences are :mod:`~c2bench.leaderboard.views.words`'s."""

from __future__ import annotations

import json
from pathlib import Path

from c2bench.leaderboard.analyses.common import arm_of
from c2bench.leaderboard.analyses.cross_ground import markdown as cross_ground_markdown
from c2bench.leaderboard.analyses.registry import markdown_sections
from c2bench.leaderboard.model import SIGNIFICANT, Cell, MethodStats, Report, Table, cell, relative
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
from c2bench.leaderboard.stats import Interval, count, format_p
from c2bench.leaderboard.views.words import (
    NORMALISED_NOTE,
    PROBE_NOTE,
    RETRAIN_NOTE,
    STATISTICS_NOTE,
    TERMS_NOTE,
    ablation_quantity,
    ablation_sentence,
    describe_budget,
    initial_note,
    ordering_sentence,
    pair_verdict,
    settings_lines,
)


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
    lines += [f"Budget: {describe_budget(table.budget)}.", ""]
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
    return lines + markdown_sections(table.extras)  # the registered analyses' sections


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
    for part in report.cross_ground:  # designs for terrain: each robot retrained on its grounds
        lines += cross_ground_markdown(part)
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
        return f"{view.tables[slug]} (1 = {view.scale[slug].best}{flag})"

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
