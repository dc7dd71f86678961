"""Tests of ``c2 bench report`` (c2bench.leaderboard: reading, aggregate, plots, render).

Every run directory is written through :class:`c2bench.rundir.RunDirectory` (the format's one
owner); the damaged ones are damaged afterwards, as a crash or a user would. The answers are
computed by hand.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import shutil
import statistics
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats as sps

import c2envs  # noqa: F401  (registers the env ids the runs name)
from c2algos.codesign import RunConfig
from c2algos.codesign.loop import eval_seeds
from c2algos.codesign.records import DesignRecord, EpisodeRecord, ProbeRecord, SummaryRecord
from c2bench.leaderboard import cli as bench_cli
from c2bench.leaderboard.aggregate import (
    PairCheck,
    Scale,
    best_so_far,
    build_report,
    table_columns,
)
from c2bench.leaderboard.experiment import EXPERIMENT_JSON, parse_experiment, run_dir_for
from c2bench.leaderboard.paper_table import PAPER_COMPARISONS, PAPER_METHOD_NAMES, PAPER_P_VALUES
from c2bench.leaderboard.reading import read_runs
from c2bench.leaderboard.render import (
    ablation_sentence,
    csv_text,
    initial_note,
    ordering_sentence,
    pair_verdict,
    render_markdown,
    report_to_dict,
    settings_lines,
)
from c2bench.leaderboard.report import ReportProblems, write_report
from c2bench.rundir import RunDirectory

HC = "C2HalfCheetah-v0"
QUAD = "C2Quadruped-v0"
OTHER = "C2Hopper-v0"  # an env of ours the paper's table lacks


@functools.cache
def morph_names(env_id: str) -> tuple[str, ...]:
    """The env's design coordinates (a run's designs name exactly these)."""
    env = gym.make(env_id)
    try:
        return tuple(env.unwrapped.morph_names)
    finally:
        env.close()


def write_run(
    run_dir: Path,
    env_id: str,
    method: str,
    seed: int,
    returns: list[float],
    *,
    complete: bool = True,
    n_initial: int = 2,
    episodes: int = 2,
    profile: str = "smoke",
    config: dict | None = None,
    episode_returns=None,
    betas=None,
    population=None,
    source: str = "optimized",
) -> RunDirectory:
    """A run directory as ``c2 run`` writes it, through RunDirectory's writers, consistent in
    itself (a complete run has ``design_iterations`` records, the env's design coordinates,
    the loop's evaluation seeds, ``env_steps`` that sum the episode lengths).

    Design iteration i has ``episodes`` training episodes of 100 steps; their returns are
    ``episode_returns(i, e)`` (default ``returns[i] - 1 + e``), their beta ``betas(i, e)``
    (default 0.4); ``population[i]`` is the population's eval return of iteration i.
    """
    directory = RunDirectory(run_dir)
    directory.root.mkdir(parents=True)
    directory.write_config(
        {
            "env_id": env_id,
            "method": method,
            "seed": seed,
            "profile": profile,
            "device": "cpu",
            "design_iterations": len(returns) if complete else max(4, len(returns)),
            "n_initial_designs": n_initial,
            "initial_episodes": episodes,
            "episodes_per_design": episodes,
            "episode_length": 100,
            "eval_episodes": 1,
            "env_kwargs": {},
            "design_sequence": [],
            **(config or {}),
        }
    )
    rng = np.random.default_rng(seed)
    names = morph_names(env_id)
    for i, ret in enumerate(returns):
        morph = dict(zip(names, rng.uniform(0.5, 1.5, len(names)).tolist(), strict=True))
        for e in range(episodes):
            directory.append_episode(
                EpisodeRecord.from_row(
                    {
                        "iteration": i,
                        "episode": e,
                        "return": episode_returns(i, e) if episode_returns else ret - 1 + e,
                        "length": 100,
                        "beta": betas(i, e) if betas else 0.4,
                        "collector": "individual",
                    }
                )
            )
        directory.append_design(
            DesignRecord.from_row(
                {
                    "iteration": i,
                    "morph": morph,
                    "source": "initial" if i < n_initial else source,
                    "surrogate": None if i < n_initial else 1.0,
                    "eval_return": ret,
                    "eval_returns": [ret],
                    "eval_seeds": eval_seeds(RunConfig(seed=seed, eval_episodes=1), i),
                    "eval_return_population": None if population is None else population[i],
                    "episodes": episodes,
                    "env_steps": 100 * episodes * (i + 1),
                    "wall_time_s": 1.5,
                    "timing_s": {},
                }
            )
        )
    if complete:
        best = int(np.argmax(returns))
        directory.write_summary(
            SummaryRecord.from_row(
                {"status": "complete", "best": {"iteration": best, "eval_return": returns[best]}}
            )
        )
    return directory


def write_experiment(root: Path, data: dict) -> None:
    experiment = parse_experiment(data, check_names=False)
    (root / EXPERIMENT_JSON).write_text(json.dumps(experiment.to_dict()))


C2_RETURNS = {0: [1.0, 2.0, 3.0, 4.0], 1: [2.0, 3.0, 4.0, 5.0], 2: [3.0, 4.0, 5.0, 9.0]}
# The same initial iterations (0, 1) as c2's for seeds 0 and 1, as the loop makes them.
RANDOM_RETURNS = {0: [1.0, 2.0, 0.0, 1.0], 1: [2.0, 3.0, 1.0, 1.0]}


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    """c2 x 3 seeds, random x 2 seeds + 1 partial seed, one run with no iteration yet."""
    write_experiment(
        tmp_path,
        {"name": "synthetic", "profile": "smoke", "envs": [HC], "methods": ["c2", "random"],
         "seeds": [0, 1, 2, 3]},
    )  # fmt: skip
    for seed, returns in C2_RETURNS.items():
        write_run(run_dir_for(tmp_path, "", HC, "c2", seed), HC, "c2", seed, returns)
    for seed, returns in RANDOM_RETURNS.items():
        write_run(run_dir_for(tmp_path, "", HC, "random", seed), HC, "random", seed, returns)
    write_run(run_dir_for(tmp_path, "", HC, "random", 2), HC, "random", 2, [5.0], complete=False)
    write_run(run_dir_for(tmp_path, "", HC, "random", 3), HC, "random", 3, [], complete=False)
    return tmp_path


# ----------------------------------------------------------------------------- aggregation
def test_table_columns_are_0_based() -> None:
    assert table_columns(0) == []
    assert table_columns(1) == [0]
    assert table_columns(3) == [0, 1, 2]  # a short run shows every iteration its mean uses
    assert table_columns(10) == list(range(10))
    assert table_columns(20) == list(range(1, 20, 2))  # the paper's #2 .. #20
    assert table_columns(12) == [1, 3, 5, 7, 9, 11]
    assert table_columns(13) == [1, 3, 5, 7, 9, 11, 12]  # and the last one


def test_report_statistics(sweep: Path) -> None:
    report = build_report(sweep)
    assert report.problems == []
    (table,) = report.tables
    assert table.columns == [0, 1, 2, 3]
    c2, rnd = table.methods["c2"], table.methods["random"]
    assert (c2.cells[1].mean, c2.cells[1].std, c2.cells[1].n) == (3.0, 1.0, 3)
    assert c2.cells[3].mean == 6.0 and c2.cells[3].std == pytest.approx(math.sqrt(7.0))
    assert c2.seed_means == {0: 2.5, 1: 3.5, 2: 5.25}
    assert c2.all.mean == pytest.approx(3.75)
    assert c2.all.std == pytest.approx(statistics.stdev([2.5, 3.5, 5.25]))
    assert c2.iqm.point == pytest.approx(3.75)  # 3 seeds: int(0.25 * 3) = 0 cut, IQM = mean
    # initial (iterations 0, 1) and later (2, 3) apart
    assert c2.initial_means == {0: 1.5, 1: 2.5, 2: 3.5}
    assert c2.later_means == {0: 3.5, 1: 4.5, 2: 7.0}
    assert rnd.later_means == {0: 0.5, 1: 1.0}  # the partial seed 2 has no later iteration
    assert rnd.partial_seeds == [2] and rnd.n_seeds == 3  # seed 3 has no iteration yet
    assert rnd.seed_means == {0: 1.0, 1: 1.75, 2: 5.0}
    assert (rnd.cells[0].n, rnd.cells[1].n) == (3, 2)
    (comparison,) = table.comparisons
    assert (comparison.a, comparison.b) == ("c2", "random")
    later = sps.ttest_ind([3.5, 4.5, 7.0], [0.5, 1.0], equal_var=False).pvalue
    assert comparison.p_later == pytest.approx(later)
    every = sps.ttest_ind([2.5, 3.5, 5.25], [1.0, 1.75, 5.0], equal_var=False).pvalue
    assert comparison.p_all == pytest.approx(every)
    assert comparison.paper_p_value == PAPER_P_VALUES[HC][("c2", "random")]
    assert table.ordering == ["c2", "random"]
    assert later < 0.05  # Welch's p at 3 and 2 seeds, far apart, but no exact rank test on
    # 3 vs 2 seeds can go below 2 / C(5, 2) = 0.2: no "appears", and the sentence says why
    exact = sps.mannwhitneyu([3.5, 4.5, 7.0], [0.5, 1.0], method="exact").pvalue
    assert comparison.p_later_exact == pytest.approx(exact) == pytest.approx(0.2)
    assert comparison.p_later_floor == pytest.approx(0.2) and comparison.underpowered
    assert comparison.poi_later.point == 1.0  # every c2 seed above every random seed
    sentence = ordering_sentence(table)
    assert "**The paper's ordering c2 > random: same order, not significant**" in sentence
    assert (
        "c2 vs random: c2 > random on the means, too few seeds to test (3 vs 2: the exact "
        "rank test cannot go below p = 0.2000)" in sentence
    )
    assert f"{later:.4f}" not in sentence  # Welch's p is not cited as evidence
    # seed 2 of random (partial) got 5.0 on its first design, c2 3.0: said, not hidden
    note = initial_note(table)
    assert "c2 and random start from the same initial designs" in note
    assert "identical eval returns in 2 of 3 shared seeds" in note
    assert "differ before their searches chose any design" in note
    assert [r.seed for r in table.empty_runs] == [3]
    assert report.missing == [f"{HC}/c2/seed3"]


def test_ordering_sentence_says_when_the_paper_ordering_does_not_appear(tmp_path: Path) -> None:
    later = {  # five seeds a side: the exact test can reach 0.0079
        "c2": [1.0, 1.1, 1.2, 1.3, 1.65],
        "coadapt_tb": [3.0, 3.1, 3.2, 3.3, 3.65],
        "random": [0.5, 1.0, 2.0, 3.5, 4.25],
    }
    for method, values in later.items():
        for seed, value in enumerate(values):
            write_run(
                run_dir_for(tmp_path, "", HC, method, seed), HC, method, seed,
                [10.0, 10.0, value, value],
            )  # fmt: skip
    (table,) = build_report(tmp_path).tables
    sentence = ordering_sentence(table)
    assert "**The paper's ordering c2 > coadapt_tb > random does not appear**" in sentence
    assert "coadapt_tb (3.25) > random (2.25) > c2 (1.25)" in sentence
    p = sps.ttest_ind(later["c2"], later["coadapt_tb"], equal_var=False).pvalue
    assert p < 0.05  # every coadapt_tb seed above every c2 seed: exact p = 2 / 252
    assert (
        f"c2 vs coadapt_tb: reversed: coadapt_tb > c2, significant (p = {p:.3e}, exact 0.0079)"
        in sentence
    )
    p = sps.ttest_ind(later["coadapt_tb"], later["random"], equal_var=False).pvalue
    exact = sps.mannwhitneyu(later["coadapt_tb"], later["random"], method="exact").pvalue
    assert (
        f"coadapt_tb vs random: same order, not significant (p = {p:.4f}, exact {exact:.4f})"
        in sentence
    )


def test_no_paper_ordering_for_an_env_the_paper_lacks(tmp_path: Path) -> None:
    for method in ("c2", "random"):
        write_run(tmp_path / method, OTHER, method, 0, [1.0, 2.0, 3.0])
    (table,) = build_report(tmp_path).tables
    assert ordering_sentence(table) == "The paper reports no results for this env."
    write_report(tmp_path, plots=False)
    assert "The paper's table" not in (tmp_path / "LEADERBOARD.md").read_text()


def test_budget_matched_view(tmp_path: Path) -> None:
    # env_steps 200, 400, 600, 800 (2 episodes of 100 steps per iteration)
    a = write_run(tmp_path / "a", HC, "c2", 0, [1.0, 5.0, 2.0, 3.0])
    b = write_run(tmp_path / "b", HC, "c2", 1, [4.0, 1.0, 6.0], complete=False)
    runs, _ = read_runs(tmp_path)
    run_a, run_b = runs
    assert best_so_far(run_a, 100) is None  # nothing evaluated yet
    assert best_so_far(run_a, 399) == 1.0 and best_so_far(run_a, 400) == 5.0
    assert best_so_far(run_a, 800) == 5.0
    assert best_so_far(run_b, 700) is None  # it has used only 600 steps
    (table,) = build_report(tmp_path).tables
    view = table.budget_matched
    assert view.budget == 600 and view.points == [150, 300, 600]
    (cells,) = view.cells.values()
    assert cells[0] is None  # no run had finished a design after 150 steps
    assert (cells[1].mean, cells[1].n) == (2.5, 2)  # best so far 1.0 and 4.0 after 300 steps
    assert (cells[2].mean, cells[2].n) == (5.5, 2)  # 5.0 and 6.0 after 600 steps
    curve = view.curves["c2"]
    # drawn where both seeds have a value: from their first evaluation to the shorter's end
    assert curve.steps.min() >= 200 and curve.steps.max() <= 600 and set(curve.n) == {2}
    assert np.all(np.diff(curve.mean) >= 0)  # the best so far never falls
    assert a.exists() and b.exists()


def test_beta_statistics(tmp_path: Path) -> None:
    betas = {0: 0.0, 1: 0.3, 2: 1.0, 3: 0.5}  # by episode; two of four inside (0, 1)
    write_run(tmp_path / "c2", HC, "c2", 0, [1.0, 2.0], betas=lambda i, e: betas[2 * i + e])
    write_run(tmp_path / "tb", HC, "coadapt_tb", 0, [1.0, 2.0], betas=lambda i, e: None)
    (table,) = build_report(tmp_path).tables
    assert set(table.betas) == {"c2"}  # no beta: no entry
    beta = table.betas["c2"]
    assert beta.n == 4 and beta.inside == 0.5 and beta.mean == pytest.approx(0.45)
    assert beta.series == {0: [0.0, 0.3, 1.0, 0.5]}


def _ablation_runs(root: Path, scores: dict[str, list[float]]) -> None:
    """A population ablation: 3 designs from a sequence, the population evaluated on each."""
    write_experiment(
        root,
        {"name": "ablations", "profile": "smoke", "seeds": 2,
         "groups": {"population": {"ablation": "population", "envs": [HC],
                                   "methods": list(scores)}}},
    )  # fmt: skip
    for method, per_seed in scores.items():
        for seed, score in enumerate(per_seed):
            write_run(
                run_dir_for(root, "population", HC, method, seed), HC, method, seed,
                [10.0, 11.0, 12.0], n_initial=0, episodes=4, source="sequence",
                population=[99.0, score, score + 2.0],
                episode_returns=lambda i, e: 10.0 * i + e,
                config={"design_iterations": 3, "design_sequence": [[1, 1], [1, 0.5], [0.5, 1]]},
            )  # fmt: skip


def test_population_ablation_checks_the_paper_claim(tmp_path: Path) -> None:
    _ablation_runs(tmp_path, {"c2_no_copy": [5.0, 7.0], "c2_pop_bcq": [1.0, 2.0],
                              "c2_pop_td3": [3.0, 4.0]})  # fmt: skip
    report = build_report(tmp_path)
    (table,) = report.tables
    assert table.group == "population" and table.slug == f"population_{HC}"
    ab = table.ablation
    assert ab.iterations == [0, 1, 2] and ab.read == [1, 2]  # the paper reads designs 2-4
    td3bc = ab.methods["c2_no_copy"]
    assert td3bc.label == "Population-TD3BC"
    assert td3bc.score == {0: 6.0, 1: 8.0}  # mean of (s, s + 2) over the read designs
    assert td3bc.train[1] == [[10.0, 11.0, 12.0, 13.0]] * 2
    assert td3bc.first == {0: pytest.approx(16.0), 1: pytest.approx(16.0)}  # (11 + 21) / 2
    claims = {(c.a, c.b): c for c in ab.claims}
    assert claims[("c2_no_copy", "c2_pop_td3")].holds
    assert claims[("c2_pop_td3", "c2_pop_bcq")].holds
    assert claims[("c2_no_copy", "c2_pop_bcq")].p_value == pytest.approx(
        sps.ttest_ind([6.0, 8.0], [2.0, 3.0], equal_var=False).pvalue
    )
    # every claim holds; c2_no_copy vs c2_pop_td3 (6, 8 vs 4, 5) is not significant
    assert claims[("c2_no_copy", "c2_pop_td3")].p_value > 0.05
    assert "**the paper's claim appears**" not in ablation_sentence(ab)
    assert "**the paper's claim: same order, not significant** (" in ablation_sentence(ab)
    assert ordering_sentence(table) == ""  # not the paper's table protocol
    md_path = tmp_path / "LEADERBOARD.md"
    write_report(tmp_path)
    md = md_path.read_text()
    assert "## Group `population`" in md and "The paper's ablation: Policy-constraint" in md
    assert "Population-TD3BC (`c2_no_copy`)" in md
    assert (tmp_path / "plots" / f"ablation_population_{HC}.png").is_file()
    assert "The paper's table" not in md


def test_ablation_claim_that_does_not_appear(tmp_path: Path) -> None:
    _ablation_runs(tmp_path, {"c2_no_copy": [1.0, 2.0], "c2_pop_td3": [3.0, 4.0]})
    (table,) = build_report(tmp_path).tables
    assert "**the paper's claim does not appear** (0 of 3" in ablation_sentence(table.ablation)


def test_an_ablation_with_one_method_so_far_says_so(tmp_path: Path) -> None:
    # A sweep in progress: only one population type has runs, each with population evaluations.
    _ablation_runs(tmp_path, {"c2_no_copy": [1.0, 2.0]})
    (table,) = build_report(tmp_path).tables
    assert table.ablation.methods["c2_no_copy"].score == {0: 2.0, 1: 3.0}
    assert ablation_sentence(table.ablation).endswith("too few methods or iterations to compare.")


def test_a_control_arm_joins_the_tables_of_the_group_it_repeats(tmp_path: Path) -> None:
    # `change` repeats `base`'s ablation with one setting changed (reference_group): its runs
    # join base's table as change/METHOD, with p-values against base's methods.
    write_experiment(
        tmp_path,
        {"name": "r", "profile": "smoke", "envs": [HC], "seeds": 2,
         "groups": {"base": {"methods": ["c2_no_copy", "c2"], "ablation": "initialisation"},
                    "change": {"methods": ["c2"], "reference_group": "base"}}},
    )  # fmt: skip
    scores = {("base", "c2_no_copy"): [1.0, 2.0], ("base", "c2"): [5.0, 6.0],
              ("change", "c2"): [7.0, 9.0]}  # fmt: skip
    for (group, method), per_seed in scores.items():
        for seed, score in enumerate(per_seed):
            write_run(
                run_dir_for(tmp_path, group, HC, method, seed), HC, method, seed,
                [0.0, score, score], n_initial=0, episodes=2, source="sequence",
                episode_returns=lambda i, e, score=score: score if i else 0.0,
                config={"design_iterations": 3, "design_sequence": [[1, 1], [1, 0.5], [0.5, 1]],
                        **({"beta_rule": "official"} if group == "change" else {})},
            )  # fmt: skip
    report = build_report(tmp_path)
    (table,) = report.tables  # no table of its own
    assert table.group == "base" and list(table.methods) == ["c2_no_copy", "c2", "change/c2"]
    assert table.methods["change/c2"].later.mean == pytest.approx((7.0 + 9.0) * 2 / 3 / 2)
    p = {(c.a, c.b): c.p_later for c in table.comparisons}
    assert set(p) == {("c2", "c2_no_copy"), ("change/c2", "c2_no_copy"), ("change/c2", "c2")}
    assert p[("change/c2", "c2")] == pytest.approx(
        sps.ttest_ind([14 / 3, 6.0], [10 / 3, 4.0], equal_var=False).pvalue
    )  # each seed's mean eval return over its 3 designs, (0 + 2 score) / 3
    assert '`beta_rule`: c2 "paper", c2_no_copy "paper", change/c2 "official"' in (
        settings_lines(table)
    )  # what sets the arm apart (a key a run predates counts as what its run did: Eq. 13)
    arm = table.ablation.methods["change/c2"]
    assert arm.label == "Adaptive Term [change]" and arm.score == {0: 7.0, 1: 9.0}  # designs 1-2
    # base's own claim, and the arm's with its c2 in base's place
    claims = [(c.arm, c.a, c.b) for c in table.ablation.claims]
    assert claims == [("", "c2", "c2_no_copy"), ("change", "change/c2", "c2_no_copy")]
    sentence = ablation_sentence(table.ablation)
    assert "Control arm `change`: Adaptive Term [change] (8.00) > No Copy (1.50)" in sentence
    assert sentence.count("**the paper's claim does not appear**") == 2  # 1 of 3 each
    assert len(report.runs) == 6 and {r.method for r in report.runs} == {"c2", "c2_no_copy"}


# ----------------------------------------------------------------------------- problems
def _problems_md(root: Path) -> str:
    md = (root / "LEADERBOARD.md").read_text()
    return md[md.index("## Problems") : md.index("**Statistics.**")]


def _report_cli(root: Path, capsys: pytest.CaptureFixture, *flags: str) -> tuple[int, str]:
    code = bench_cli.main(["bench", "report", str(root), "--no-plots", *flags])
    return code, capsys.readouterr().err


def test_a_malformed_middle_line_is_a_problem_not_a_shorter_run(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    write_run(tmp_path / "good", HC, "c2", 0, [1.0, 2.0, 3.0])
    bad = write_run(tmp_path / "bad", HC, "c2", 1, [100.0, 2.0, 3.0])
    lines = bad.designs.read_text().splitlines(keepends=True)
    bad.designs.write_text(lines[0] + lines[1][:40] + "\n" + lines[2])  # a torn middle line
    code, err = _report_cli(tmp_path, capsys)
    assert code == 0
    assert "[malformed] bad/designs.jsonl: line 2: malformed line" in err
    assert "[malformed] bad/designs.jsonl: line 2" in _problems_md(tmp_path)
    (table,) = build_report(tmp_path).tables
    assert table.methods["c2"].n_seeds == 1  # not pooled as a 1-iteration run of mean 100
    assert table.methods["c2"].all.mean == 2.0
    code, err = _report_cli(tmp_path, capsys, "--strict")
    assert code == 1 and "error: [malformed] bad/designs.jsonl: line 2" in err


def test_duplicate_runs_are_flagged_and_never_pooled(tmp_path: Path) -> None:
    write_experiment(tmp_path, {"name": "d", "profile": "smoke", "envs": [HC], "methods": ["c2"],
                                "seeds": 1})  # fmt: skip
    write_run(run_dir_for(tmp_path, "", HC, "c2", 0), HC, "c2", 0, [1.0, 2.0])
    write_run(tmp_path / "copied" / "c2-seed0", HC, "c2", 0, [50.0, 60.0])
    report = build_report(tmp_path)
    (problem,) = report.problems
    assert problem.kind == "duplicate" and problem.path == tmp_path / "copied" / "c2-seed0"
    assert "2 run directories for C2HalfCheetah-v0/c2/seed0" in problem.message
    assert f"the sweep's own is `runs/{HC}/c2/seed0`" in problem.message
    (table,) = report.tables
    assert table.methods["c2"].n_seeds == 1 and table.methods["c2"].all.mean == 1.5
    # Without the experiment neither copy is the sweep's own: both are left out.
    (tmp_path / EXPERIMENT_JSON).unlink()
    report = build_report(tmp_path)
    assert [p.kind for p in report.problems] == ["duplicate", "duplicate"]
    assert report.runs == [] and all(not t.methods for t in report.tables)


def test_one_seed_on_two_grounds_is_two_tasks_not_a_duplicate(tmp_path: Path) -> None:
    """Runs of one env, method and seed with other env arguments (``c2 run --env-kwargs``
    into folders of one root) are runs of other tasks: both kept, in tables of their own."""
    rough = {"env_kwargs": {"terrain": "rough"}}
    write_run(tmp_path / "flat" / "c2-seed0", HC, "c2", 0, [1.0, 2.0])
    write_run(tmp_path / "rough" / "c2-seed0", HC, "c2", 0, [5.0, 6.0], config=rough)
    write_run(tmp_path / "rough" / "c2-seed0-copy", HC, "c2", 0, [7.0, 8.0], config=rough)
    report = build_report(tmp_path)
    assert [(p.kind, p.path.parent.name) for p in report.problems] == [
        ("duplicate", "rough"),
        ("duplicate", "rough"),
    ]  # the copy of the rough run, not the flat one
    means = {t.title: t.methods["c2"].all.mean for t in report.tables if t.methods}
    assert means == {HC: 1.5}
    shutil.rmtree(tmp_path / "rough" / "c2-seed0-copy")
    report = build_report(tmp_path)
    means = {t.title: t.methods["c2"].all.mean for t in report.tables if t.methods}
    assert report.problems == [] and means == {
        f"{HC} (default env)": 1.5,
        f"{HC} (terrain=rough)": 5.5,
    }


def test_mixed_profiles_get_their_own_tables(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_run(tmp_path / f"smoke{seed}", HC, "c2", seed, [1.0, 2.0])
    write_run(tmp_path / "quick2", HC, "c2", 2, [30.0, 40.0], profile="quick")
    report = build_report(tmp_path)
    (problem,) = report.problems
    assert problem.kind == "mixed-budget" and "differ in ['profile']" in problem.message
    assert "profile 'smoke': 2 run(s)" in problem.message
    assert "profile 'quick': 1 run(s)" in problem.message
    assert sorted(t.methods["c2"].n_seeds for t in report.tables) == [1, 2]
    assert {t.title for t in report.tables} == {f"{HC} (profile smoke)", f"{HC} (profile quick)"}
    assert len({t.slug for t in report.tables}) == 2
    write_report(tmp_path)
    assert "[mixed-budget]" in _problems_md(tmp_path)


def test_a_budget_difference_under_one_profile_is_flagged(tmp_path: Path) -> None:
    write_run(tmp_path / "a", HC, "c2", 0, [1.0, 2.0])
    write_run(tmp_path / "b", HC, "c2", 1, [1.0, 2.0], config={"episodes_per_design": 100})
    report = build_report(tmp_path)
    (problem,) = report.problems
    assert "differ in ['episodes_per_design']" in problem.message
    titles = {t.title for t in report.tables}
    assert titles == {f"{HC} (episodes_per_design 2)", f"{HC} (episodes_per_design 100)"}


def test_a_key_a_run_predates_counts_as_what_that_run_did(tmp_path: Path) -> None:
    # c2 was saved before actor_squash and beta_rule existed; random has both, at what c2's
    # age did (actor_squash: its default; beta_rule: its legacy value, Eq. 13 as written), and
    # a genuinely different ind_pop_mix.
    default = RunConfig()
    for seed in (0, 1):
        write_run(tmp_path / f"c2{seed}", HC, "c2", seed, [1.0, 2.0, 3.0, 4.0])
        write_run(
            tmp_path / f"random{seed}", HC, "random", seed, [1.0, 2.0, 3.0, 4.0],
            config={"actor_squash": default.actor_squash, "beta_rule": "paper",
                    "ind_pop_mix": 0.2},
        )  # fmt: skip
    report = build_report(tmp_path)
    assert report.problems == []
    (table,) = report.tables
    assert settings_lines(table) == ["`ind_pop_mix`: c2 0.1, random 0.2"]


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: d.config.write_text('{"env_id": "C2Half'), "not valid JSON"),
        (lambda d: d.config.unlink(), "missing"),
        (lambda d: d.write_config({"env_id": HC, "method": "c2"}), "seed = None"),
        (lambda d: d.write_config({"env_id": HC, "method": "c2", "seed": True}), "seed = True"),
        (lambda d: d.config.write_text("[1, 2]"), "expected a JSON object"),
    ],
)
def test_a_bad_config_is_a_problem_not_a_silent_drop(
    tmp_path: Path, capsys: pytest.CaptureFixture, damage, message: str
) -> None:
    write_run(tmp_path / "ok", HC, "c2", 0, [1.0, 2.0])
    damage(write_run(tmp_path / "broken", HC, "c2", 1, [1.0, 2.0]))
    code, err = _report_cli(tmp_path, capsys)
    assert code == 0 and "[bad-config] broken/config.json" in err and message in err
    assert "[bad-config] broken/config.json" in _problems_md(tmp_path)
    assert "1 usable run directories" in (tmp_path / "LEADERBOARD.md").read_text()
    assert _report_cli(tmp_path, capsys, "--strict")[0] == 1


def test_non_finite_returns_are_problems_not_nan_means(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    write_run(tmp_path / "ok", HC, "c2", 0, [1.0, 2.0])
    write_run(tmp_path / "nan", HC, "c2", 1, [1.0, float("nan")])
    write_run(tmp_path / "inf", HC, "c2", 2, [1.0, 2.0], episode_returns=lambda i, e: -math.inf)
    report = build_report(tmp_path)
    kinds = {(p.kind, p.path.name) for p in report.problems}
    assert kinds == {("non-finite", "designs.jsonl"), ("non-finite", "episodes.csv")}
    assert any("line 2: eval_return = nan" in p.message for p in report.problems)
    (table,) = report.tables
    assert table.methods["c2"].n_seeds == 1 and math.isfinite(table.methods["c2"].all.mean)
    code, err = _report_cli(tmp_path, capsys)
    assert "[non-finite] nan/designs.jsonl: line 2: eval_return = nan; left out" in err
    code, err = _report_cli(tmp_path, capsys, "--strict")
    assert code == 1


def test_strict_writes_nothing(tmp_path: Path) -> None:
    write_run(tmp_path / "nan", HC, "c2", 1, [float("inf")])
    with pytest.raises(ReportProblems):
        write_report(tmp_path, strict=True)
    assert not (tmp_path / "LEADERBOARD.md").exists()
    write_report(tmp_path)  # without --strict the report is written, the problem listed
    assert "## Problems" in (tmp_path / "LEADERBOARD.md").read_text()


def test_a_bad_experiment_json_is_a_problem(tmp_path: Path) -> None:
    write_run(tmp_path / "r", HC, "c2", 0, [1.0])
    (tmp_path / EXPERIMENT_JSON).write_text('{"name": 3}')
    report = build_report(tmp_path)
    assert [p.kind for p in report.problems] == ["bad-experiment"]
    assert report.tables[0].methods["c2"].n_seeds == 1  # the runs are still read


def test_complete_only_leaves_out_the_runs_in_progress(sweep: Path) -> None:
    (table,) = build_report(sweep, complete_only=True).tables
    rnd = table.methods["random"]
    assert rnd.partial_seeds == [] and rnd.seed_means == {0: 1.0, 1: 1.75}
    assert table.methods["c2"].seed_means == {0: 2.5, 1: 3.5, 2: 5.25}


# ----------------------------------------------------------------------------- files, plots
def test_report_files_and_plots(sweep: Path) -> None:
    write_experiment(
        sweep,
        {"name": "synthetic", "profile": "smoke", "envs": [HC, QUAD],
         "methods": ["c2", "random", "c2_single"], "seeds": [0, 1, 2, 3]},
    )  # fmt: skip
    for seed in (0, 1):
        write_run(run_dir_for(sweep, "", HC, "c2_single", seed), HC, "c2_single", seed,
                  [0.5, 0.7, 0.9, 1.0])  # fmt: skip
        write_run(run_dir_for(sweep, "", QUAD, "c2", seed), QUAD, "c2", seed, [1.0, 2.0, 2.5])  # fmt: skip
    write_report(sweep)
    md = (sweep / "LEADERBOARD.md").read_text()
    assert "# Leaderboard: synthetic" in md and "## Problems" not in md
    assert "random (partial: seeds [2])" in md
    assert "Started, no design iteration yet: random/seed3" in md
    assert "| it 0 | it 1 | it 2 | it 3 | Mean (it 0–3) |" in md  # 0-based, every one
    assert "3.00 ± 1.00" in md and "6.00 ± 2.65" in md  # c2 it 1 and it 3
    assert "(n=2)" in md  # random it 1 reached by 2 of 3 seeds
    assert "initial (it 0–1)" in md and "later (it 2–3)" in md
    assert "Welch" in md and "per-seed means" in md
    assert "The paper's table" in md and "7144.15 ± 227.66" in md and "our iteration k-1" in md
    assert "profile `smoke`: 4 design iterations" in md
    assert "per complete run 800 env steps and 0.1 min" in md  # 4 iterations of 200 steps
    assert "Budget-matched" in md and "beta in (0, 1)" in md
    assert (
        "no usable run directory (not started, failed at start-up: see its bench.log, or left "
        f"out above): {HC}/c2/seed3, {HC}/c2_single/seed2," in md
    )
    results = json.loads((sweep / "results.json").read_text())
    hc = next(t for t in results["tables"] if t["env_id"] == HC)
    assert hc["methods"]["c2"]["all"]["mean"] == pytest.approx(3.75)
    assert hc["methods"]["c2"]["later"]["mean"] == pytest.approx(5.0)
    assert hc["comparisons"][0]["a"] == "c2"
    statuses = {
        (r["method"], r["seed"]): r["status"] for r in results["run_summaries"] if r["env_id"] == HC
    }
    assert statuses[("random", 2)] == "partial" and statuses[("c2", 0)] == "complete"
    with open(sweep / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    cell = next(
        r for r in rows
        if r["source"] == "ours" and r["method"] == "c2" and r["statistic"] == "iteration_3"
    )  # fmt: skip
    assert float(cell["value"]) == 6.0 and int(cell["n_seeds"]) == 3
    assert any(r["statistic"] == "mean_later" for r in rows)
    assert any(r["source"] == "paper" and r["env_id"] == QUAD for r in rows)
    plots = {p.name for p in (sweep / "plots").iterdir()}
    for kind in ("returns", "designs", "budget", "beta"):
        assert f"{kind}_{HC}.png" in plots and f"{kind}_{QUAD}.png" in plots
    assert not any(p.startswith(("gaits", "ablation")) for p in plots)  # no ablation group
    assert f"(plots/returns_{HC}.png)" in md and f"(plots/budget_{QUAD}.png)" in md


def test_few_and_partial_runs(tmp_path: Path) -> None:
    """One seed of one method, one iteration, not complete: still a report, p-values n/a."""
    write_run(tmp_path / "r", QUAD, "c2", 0, [3.0], complete=False)
    write_report(tmp_path)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "0 complete, 1 partial" in md and "c2 (partial: seeds [0])" in md
    assert "Fewer than two of the paper's table methods" in md
    assert (tmp_path / "plots" / f"returns_{QUAD}.png").is_file()


def test_gait_plot_is_gone(sweep: Path) -> None:
    """The report no longer rolls out policies (no run saves gait data, and loading SB3 zips
    from a run directory unpickles code): `--gait-episodes` is not an option any more."""
    with pytest.raises(SystemExit):
        bench_cli.main(["bench", "report", str(sweep), "--gait-episodes", "1"])


# ----------------------------------------------------------------------------- honest headlines
def test_the_headline_says_appears_only_at_p_below_0_05(tmp_path: Path) -> None:
    # Two seeds each, c2 above random on the later iterations but far from significant.
    later = {"c2": [5.0, 2.0], "random": [3.0, 3.5]}
    for method, values in later.items():
        for seed, value in enumerate(values):
            write_run(run_dir_for(tmp_path, "", HC, method, seed), HC, method, seed,
                      [1.0, 1.0, value, value])  # fmt: skip
    (table,) = build_report(tmp_path).tables
    p = sps.ttest_ind(later["c2"], later["random"], equal_var=False).pvalue
    assert p > 0.05
    sentence = ordering_sentence(table)
    assert "appears" not in sentence
    assert sentence.startswith("**The paper's ordering c2 > random: same order, not significant**")
    assert "c2 vs random: c2 > random on the means, too few seeds to test (2 vs 2" in sentence
    write_report(tmp_path, plots=False)
    assert sentence in (tmp_path / "LEADERBOARD.md").read_text()
    # The reverse order, not significant either, is said as such.
    for seed in (0, 1):
        write_run(run_dir_for(tmp_path, "", HC, "random", seed + 2), HC, "random", seed + 2,
                  [1.0, 1.0, 6.0, 6.0])  # fmt: skip
    (table,) = build_report(tmp_path).tables
    sentence = ordering_sentence(table)
    assert "**The paper's ordering c2 > random does not appear**" in sentence
    assert "c2 vs random: random > c2 on the means, too few seeds to test (2 vs 4" in sentence


def test_appears_needs_the_exact_test_too(tmp_path: Path) -> None:
    # Five seeds a side: the exact test can reach 0.0079. c2 far above random on four seeds,
    # below it on one: Welch's p < 0.05, the exact Mann-Whitney p (U = 20 of 25) is not.
    later = {"c2": [10.0, 11.0, 12.0, 13.0, 2.9], "random": [3.0, 3.1, 3.2, 3.3, 3.4]}
    for method, values in later.items():
        for seed, value in enumerate(values):
            write_run(run_dir_for(tmp_path, "", HC, method, seed), HC, method, seed,
                      [1.0, 1.0, value, value])  # fmt: skip
    (table,) = build_report(tmp_path).tables
    welch = sps.ttest_ind(later["c2"], later["random"], equal_var=False).pvalue
    exact = sps.mannwhitneyu(later["c2"], later["random"], method="exact").pvalue
    assert welch < 0.05 < exact
    (pair,) = table.ordering_checks[0].pairs
    assert pair.p_exact == pytest.approx(exact) and not pair.significant
    sentence = ordering_sentence(table)
    assert "**The paper's ordering c2 > random: same order, not significant**" in sentence
    assert f"(p = {welch:.4f}, exact {exact:.4f})" in sentence
    assert pair.poi.point == pytest.approx(20 / 25) and pair.poi.low < 0.8 < pair.poi.high
    # All five above: both tests below 0.05, the ordering appears.
    import shutil

    shutil.rmtree(run_dir_for(tmp_path, "", HC, "c2", 4))
    write_run(run_dir_for(tmp_path, "", HC, "c2", 4), HC, "c2", 4, [1.0, 1.0, 9.0, 9.0])
    (table,) = build_report(tmp_path).tables
    assert "**The paper's ordering c2 > random appears**" in ordering_sentence(table)
    (comparison,) = table.comparisons
    assert comparison.p_later_exact == pytest.approx(2 / 252) and not comparison.underpowered


def test_normalised_scores_random_zero_best_one(tmp_path: Path) -> None:
    # Two robots; on each random = 0 and the best method = 1, whatever the reward scale.
    ant = "C2Ant-v0"
    later = {
        (HC, "c2"): [4.0, 6.0],
        (HC, "random"): [1.0, 1.0],
        (HC, "coadapt_tb"): [2.0, 3.0],
        (ant, "c2"): [100.0, 100.0],
        (ant, "random"): [200.0, 300.0],
        (ant, "coadapt_tb"): [1000.0, 1100.0],
    }
    for (env_id, method), values in later.items():
        for seed, value in enumerate(values):
            write_run(run_dir_for(tmp_path, "", env_id, method, seed), env_id, method, seed,
                      [1.0, 1.0, value, value])  # fmt: skip
    report = build_report(tmp_path)
    view = report.normalised
    hc, an = (next(t.slug for t in report.tables if t.env_id == e) for e in (HC, ant))
    assert view.scale[hc] == Scale(1.0, 5.0, "c2")
    assert view.scale[an] == Scale(250.0, 1050.0, "coadapt_tb")
    assert view.per_table[hc]["c2"].mean == pytest.approx(1.0)
    assert view.per_table[hc]["random"].mean == pytest.approx(0.0)
    assert view.per_table[hc]["coadapt_tb"].mean == pytest.approx(1.5 / 4)
    assert view.per_table[an]["c2"].mean == pytest.approx(-150 / 800)
    assert view.robots["c2"] == 2 and not view.ill_conditioned
    pooled = [0.75, 1.25, -150 / 800, -150 / 800]  # c2's four normalised seed scores
    assert view.aggregate["c2"].point == pytest.approx(sps.trim_mean(pooled, 0.25))
    write_report(tmp_path, plots=False)
    text = (tmp_path / "LEADERBOARD.md").read_text()
    assert "## Normalised scores across robots" in text
    assert f"| {HC} (1 = c2) |" in text and f"| {ant} (1 = coadapt_tb) |" in text


def test_the_iteration_table_shows_every_iteration_its_mean_uses(tmp_path: Path) -> None:
    # A smoke run has 3 design iterations: all three are shown, and the mean names them.
    for seed in (0, 1):
        write_run(tmp_path / f"short{seed}", HC, "c2", seed, [1.0, 2.0, 3.0 + seed])
    write_report(tmp_path, plots=False)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "| Method | n seeds | it 0 | it 1 | it 2 | Mean (it 0–2) | IQM (it 0–2) [95% CI] |" in md
    assert "| c2 | 2 | 1.00 ± 0.00 | 2.00 ± 0.00 | 3.50 ± 0.71 | 2.17 ± 0.24 |" in md
    # 20 iterations show the paper's columns, and say the mean is over all 20.
    long = tmp_path / "long"
    for seed in (0, 1):
        write_run(long / f"r{seed}", HC, "c2", seed, [float(i) for i in range(20)])
    write_report(long, plots=False)
    md = (long / "LEADERBOARD.md").read_text()
    assert "| it 1 | it 3 |" in md and "| it 0 |" not in md and "| Mean (it 0–19) |" in md
    assert "Mean and IQM are over every iteration, it 0–19, of each seed." in md
    assert "| 9.50 ± 0.00 |" in md  # the mean of 0..19, not of the columns shown (10.0)


def test_methods_that_share_networks_come_from_the_registry(tmp_path: Path) -> None:
    # coadapt_tp and coadapt_tb train the same TD3 networks and differ only in their search:
    # their initial iterations must match (as c2's and random's), and the report checks it.
    for seed in (0, 1):
        for method, later in (("coadapt_tb", 5.0), ("coadapt_tp", 4.0), ("my_plugin", 3.0)):
            write_run(tmp_path / f"{method}{seed}", HC, method, seed, [1.0 + seed, 2.0, later])
        write_run(tmp_path / f"mix{seed}", HC, "coadapt_sp", seed, [1.0 + seed, 2.0, 1.0],
                  config={"ind_pop_mix": 0.3})  # fmt: skip
    (table,) = build_report(tmp_path).tables
    # the registry's order where no experiment gives one; a plug-in the registry lacks after
    assert list(table.methods) == ["coadapt_sp", "coadapt_tp", "coadapt_tb", "my_plugin"]
    assert [(m.a, m.b, m.identical, m.shared) for m in table.initial_matches] == [
        ("coadapt_tp", "coadapt_tb", 2, 2)
    ]  # not coadapt_sp (SAC networks), not the unregistered plug-in
    assert initial_note(table) == (
        "coadapt_tp and coadapt_tb start from the same initial designs with the same seeds: "
        "their initial iterations have identical eval returns in 2 of 2 shared seeds, so only "
        "the later iterations tell them apart."
    )


# ----------------------------------------------------------------------------- the paper's table
FIVE = {"coadapt_sp": 100.0, "coadapt_tp": 101.0, "coadapt_tb": 200.0, "c2": 150.0, "random": 50.0}


def test_all_five_methods_beside_the_paper(tmp_path: Path) -> None:
    # 20 iterations, 2 initial; return = level + 10 seed + iteration, so each seed's mean over
    # the paper's columns (it 1, 3, ..., 19) is level + 10 seed + 10, over its later ones
    # (it 2..19) level + 10 seed + 10.5.
    for method, level in FIVE.items():
        for seed in range(3):
            write_run(tmp_path / f"{method}{seed}", HC, method, seed,
                      [level + 10 * seed + i for i in range(20)])  # fmt: skip
    write_report(tmp_path, plots=False)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    (table,) = build_report(tmp_path).tables
    assert {m: c.mean for m, c in table.paper_means.items()} == {
        m: level + 20.0 for m, level in FIVE.items()
    }
    for method, level in FIVE.items():  # each method's row beside the paper's
        name = PAPER_METHOD_NAMES[method]
        assert f"| {name} (`{method}`), paper |" in md
        assert f"| {name} (`{method}`), ours (n=3) | {level + 11:.2f} ± 10.00 |" in md  # #2
        assert f"| {level + 20:.2f} ± 10.00 |\n" in md  # the Mean over #2..#20
    few = "too few seeds to test (3 vs 3: the exact rank test cannot go below p = 0.1000)"
    pairs = [(c.a, c.b) for c in table.paper_pairs]  # the paper's better one first
    assert pairs == [("coadapt_tp", "coadapt_sp"), ("coadapt_tb", "coadapt_tp"),
                     ("c2", "coadapt_tb"), ("c2", "random")]  # fmt: skip
    # Three seeds a side: whatever Welch's p, no exact rank test can reach 0.05 (issue 46).
    assert (
        "- Coadapt_SP vs Coadapt_TP: the paper finds no significant difference (p = 0.1968); "
        "ours on the later iterations coadapt_tp 121.50 (3 seeds) vs coadapt_sp 120.50 (3 "
        f"seeds): coadapt_tp > coadapt_sp on the means, {few}."
    ) in md
    assert (
        "- Coadapt_TP vs Coadapt_TB: the paper finds coadapt_tb > coadapt_tp (p = 6.140e-04); "
        "ours on the later iterations coadapt_tb 220.50 (3 seeds) vs coadapt_tp 121.50 (3 "
        f"seeds): coadapt_tb > coadapt_tp on the means, {few}."
    ) in md
    assert "- Coadapt_TB vs Proposed method: the paper finds c2 > coadapt_tb (p = 0.0021);" in md
    assert f"coadapt_tb > c2 on the means, {few}" in md
    assert "significant (p = " not in md
    # The ordering headline: the whole chain, each pair in the paper's words.
    sentence = ordering_sentence(table)
    assert sentence.startswith(
        "**The paper's ordering c2 > coadapt_tb > coadapt_tp > coadapt_sp > random does not "
        "appear**"
    )
    assert f"coadapt_tp vs coadapt_sp: coadapt_tp > coadapt_sp on the means, {few}" in sentence
    # The comparison table has the paper's four pairs, with the initial iterations' p too.
    assert [(c.a, c.b) for c in table.comparisons] == list(PAPER_COMPARISONS)
    initial = {m: [level + 10 * s + 0.5 for s in range(3)] for m, level in FIVE.items()}
    sp_tp = table.comparisons[0]
    assert sp_tp.p_initial == pytest.approx(
        sps.ttest_ind(initial["coadapt_sp"], initial["coadapt_tp"], equal_var=False).pvalue
    )
    results = json.loads((tmp_path / "results.json").read_text())
    assert len(results["tables"][0]["paper_pairs"]) == 4


def test_a_short_run_says_its_paper_mean_covers_fewer_columns(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_run(tmp_path / f"c2{seed}", HC, "c2", seed, [float(i) for i in range(10)])
    write_report(tmp_path, plots=False)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "Our runs reach only #10: our Mean is over #2–#10" in md
    assert "| Proposed method (`c2`), ours (n=2) | 1.00 ± 0.00 |" in md
    assert "| – | 5.00 ± 0.00 |\n" in md  # #12..#20 missing; the mean of it 1, 3, 5, 7, 9


# ----------------------------------------------------------------------------- surrogate probe
def _probe_records(rng: np.random.Generator, n_iterations: int, sign: float) -> list[dict]:
    """Probe records whose scores follow the returns (``sign`` 1) or run against them (-1)."""
    records = []
    for i in range(n_iterations):
        returns = rng.uniform(0.0, 100.0, 6)
        scores = sign * returns + rng.normal(0.0, 30.0, 6)
        designs = [
            {"morph": [0.5 + k / 10], "score": float(s), "return": float(r),
             "discounted_return": float(0.5 * r)}
            for k, (s, r) in enumerate(zip(scores, returns, strict=True))
        ]  # fmt: skip
        records.append({"iteration": i, "designs": designs, "seconds": 2.0 + i})
    return records


def test_surrogate_fidelity_table(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    probes = {}
    for method, sign in (("c2", 1.0), ("coadapt_tb", -1.0), ("random", None)):
        for seed in range(3):
            run = write_run(tmp_path / f"{method}{seed}", HC, method, seed, [1.0, 2.0, 3.0])
            if sign is not None:  # random has no surrogate: no probe.jsonl
                probes[(method, seed)] = _probe_records(rng, 3, sign)
                for record in probes[(method, seed)]:
                    run.append_probe(ProbeRecord.from_row(record))
    # One design with a non-finite score (NaN, as json writes it) is left out of its iteration,
    # not the whole run.
    broken = probes[("c2", 0)][2]["designs"]
    (tmp_path / "c20" / "probe.jsonl").write_text(
        "\n".join(json.dumps(r) for r in probes[("c2", 0)][:2])
        + "\n" + json.dumps({"iteration": 2, "designs": [{**broken[0], "score": float("nan")},
                                                         *broken[1:]]}) + "\n"
    )  # fmt: skip
    broken_rows = broken[1:]
    report = build_report(tmp_path)
    assert report.problems == []
    (table,) = report.tables
    assert set(table.probes) == {"c2", "coadapt_tb"}  # runs without probe.jsonl are absent

    def expected(designs: list[dict]) -> tuple[float, float]:
        scores = [d["score"] for d in designs]
        returns = [d["return"] for d in designs]
        over = np.mean([d["score"] - d["discounted_return"] for d in designs])
        return sps.spearmanr(scores, returns).statistic, over

    c2 = table.probes["c2"]
    rho, over = expected(probes[("c2", 1)][1]["designs"])
    assert c2.rho[1][1] == pytest.approx(rho) and c2.overestimation[1][1] == pytest.approx(over)
    rho, over = expected(broken_rows)
    assert c2.rho[2][0] == pytest.approx(rho) and c2.overestimation[2][0] == pytest.approx(over)
    assert c2.n_designs == 6
    per_seed = {}
    for method in ("c2", "coadapt_tb"):
        per_seed[method] = []
        for seed in range(3):
            records = probes[(method, seed)]
            rows = [broken_rows if (method, seed, i) == ("c2", 0, 2) else r["designs"]
                    for i, r in enumerate(records)]  # fmt: skip
            per_seed[method].append(np.mean([expected(d)[0] for d in rows]))
        probe = table.probes[method]
        assert list(probe.seed_rho.values()) == pytest.approx(per_seed[method])
        assert probe.mean_rho.mean == pytest.approx(np.mean(per_seed[method]))
        every = [probe.rho[i][s] for i in range(3) for s in range(3)]
        assert probe.positive == pytest.approx(np.mean(np.array(every) > 0))
    assert table.probes["c2"].mean_rho.mean > 0.5 > -0.5 > table.probes["coadapt_tb"].mean_rho.mean
    (test,) = table.probe_comparisons
    assert (test.a, test.b) == ("c2", "coadapt_tb")
    assert test.p == pytest.approx(
        sps.ttest_ind(per_seed["c2"], per_seed["coadapt_tb"], equal_var=False).pvalue
    )
    write_report(tmp_path)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "#### Surrogate fidelity: held-out probe designs" in md
    section = md[md.index("#### Surrogate fidelity") :]
    assert "| random |" not in section[: section.index("####", 5)]
    assert f"| c2 | 3 | 6 | {table.probes['c2'].mean_rho.mean:.2f} ± " in md
    assert f"p = {test.p:.4f}" in md or f"p = {test.p:.3e}" in md
    assert (tmp_path / "plots" / f"probe_{HC}.png").is_file()
    assert f"![probe_{HC}](plots/probe_{HC}.png)" in md
    # the probe's cost: c2 seed 0's rewritten last record has no "seconds"
    assert table.probes["coadapt_tb"].seconds == pytest.approx(3.0)
    assert table.probes["c2"].seconds == pytest.approx(23 / 8)
    assert "| probe s / iteration |" in md and "| 3.0 |\n" in md
    with open(tmp_path / "results.csv", newline="") as f:
        rows = {(r["method"], r["statistic"]): r for r in csv.DictReader(f)}
    assert float(rows[("c2", "probe_spearman")]["value"]) == pytest.approx(np.mean(per_seed["c2"]))
    assert ("random", "probe_spearman") not in rows
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["tables"][0]["probes"]["c2"]["seed_rho"]["1"] == pytest.approx(per_seed["c2"][1])


def test_a_malformed_probe_is_a_problem_and_its_run_leaves_the_probe_table(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        run = write_run(tmp_path / f"c2{seed}", HC, "c2", seed, [1.0, 2.0])
        for record in _probe_records(rng, 2, 1.0):
            run.append_probe(ProbeRecord.from_row(record))
    with (tmp_path / "c21" / "probe.jsonl").open("a") as f:
        f.write('{"iteration": 2, "desi\n')  # a torn line
    report = build_report(tmp_path)
    (problem,) = report.problems
    assert problem.kind == "malformed" and problem.path == tmp_path / "c21" / "probe.jsonl"
    assert problem.message.startswith("line 3: malformed line")
    (table,) = report.tables
    assert table.methods["c2"].n_seeds == 2  # still in the returns tables
    assert list(table.probes["c2"].seed_rho) == [0]


# ----------------------------------------------------------------------------- beta per arm
def test_beta_over_initial_and_later_designs_per_arm(tmp_path: Path) -> None:
    write_experiment(
        tmp_path,
        {"name": "arms", "profile": "smoke", "envs": [HC], "seeds": 4,
         "groups": {"base": {"methods": ["c2"]},
                    "official": {"methods": ["c2"], "reference_group": "base",
                                 "overrides": {"beta_rule": "official"}}}},
    )  # fmt: skip
    levels = {"base": (0.2, 0.6), "official": (0.1, 0.05)}  # beta on initial / later designs
    for group, (first, then) in levels.items():
        for seed in (0, 1):
            write_run(
                run_dir_for(tmp_path, group, HC, "c2", seed), HC, "c2", seed,
                [1.0 + seed, 2.0, 3.0 + group.startswith("o"), 4.0],
                betas=lambda i, e, first=first, then=then: first if i < 2 else then,
                config={"beta_rule": "official"} if group == "official" else None,
            )  # fmt: skip
    report = build_report(tmp_path)
    assert report.problems == []
    (table,) = report.tables
    assert list(table.betas) == ["c2", "official/c2"]
    for method, (first, then) in zip(table.betas, levels.values(), strict=True):
        beta = table.betas[method]
        assert (beta.initial_mean, beta.later_mean) == (pytest.approx(first), pytest.approx(then))
    (comparison,) = table.comparisons
    assert (comparison.a, comparison.b) == ("official/c2", "c2")
    assert comparison.p_initial == pytest.approx(1.0)  # the same initial returns
    write_report(tmp_path)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "| mean, initial designs | mean, later designs |" in md
    assert "| official/c2 | 2 | 16 | 100 % | 0.075 | 0.100 | 0.050 |" in md  # 2 x 4 x 2
    assert "| p initial (Welch) |" in md


def test_a_control_arm_is_checked_against_the_paper_among_its_own_methods(
    tmp_path: Path,
) -> None:
    # The committed `tenth` runs of version 0.2.0 live in a control arm: its c2 and random are
    # compared with the paper as `old/c2` vs `old/random`, beside the group's own pair.
    write_experiment(
        tmp_path,
        {"name": "arms", "profile": "smoke", "envs": [HC], "seeds": 4,
         "groups": {"new": {"methods": ["c2", "random"]},
                    "old": {"methods": ["c2", "random"], "reference_group": "new"}}},
    )  # fmt: skip
    later = {("new", "c2"): [9.0, 10.0, 9.5, 10.5], ("new", "random"): [1.0, 2.0, 1.5, 2.5],
             ("old", "c2"): [3.0, 5.0, 3.5, 4.5],
             ("old", "random"): [4.0, 4.5, 4.2, 4.3]}  # fmt: skip
    for (group, method), values in later.items():
        for seed, value in enumerate(values):
            write_run(run_dir_for(tmp_path, group, HC, method, seed), HC, method, seed,
                      [1.0 + seed, 2.0, value, value])  # fmt: skip
    report = build_report(tmp_path)
    assert report.problems == []
    (table,) = report.tables
    assert [c.arm for c in table.ordering_checks] == ["", "old"]
    assert [(c.a, c.b) for c in table.paper_pairs] == [("c2", "random"), ("old/c2", "old/random")]
    assert all(c.paper_p == PAPER_P_VALUES[HC][("c2", "random")] for c in table.paper_pairs)
    p_new = sps.ttest_ind(later[("new", "c2")], later[("new", "random")], equal_var=False).pvalue
    p_old = sps.ttest_ind(later[("old", "c2")], later[("old", "random")], equal_var=False).pvalue
    sentence = ordering_sentence(table)
    assert "**The paper's ordering c2 > random appears** " in sentence
    assert f"c2 vs random: c2 > random appears (p = {p_new:.3e}, exact 0.0286)" in sentence
    assert (
        "Control arm `old`: **The paper's ordering old/c2 > old/random does not appear**"
        in sentence
    )
    assert (
        f"reversed order (old/random > old/c2), not significant (p = {p_old:.4f}, exact "
        in sentence
    )
    comparisons = {(c.a, c.b): c.paper_p_value for c in table.comparisons}
    assert comparisons[("c2", "random")] == comparisons[("old/c2", "old/random")] is not None
    assert comparisons[("old/c2", "c2")] is None  # across arms the paper's p does not apply
    write_report(tmp_path, plots=False)
    md = (tmp_path / "LEADERBOARD.md").read_text()
    assert "| Proposed method (`c2`), ours (n=4) |" in md
    assert "| Proposed method (`old/c2`), ours (n=4) |" in md
    assert "old/c2 4.00 (4 seeds) vs old/random 4.25 (4 seeds): reversed order" in md


# ----------------------------------------------------------------------------- committed reports
REPO = Path(__file__).resolve().parents[1]
COMMITTED = sorted(p.parent.name for p in (REPO / "benchmarks/results").glob("*/LEADERBOARD.md"))


@pytest.mark.parametrize("name", COMMITTED)
def test_the_committed_reports_regenerate(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each committed LEADERBOARD.md, results.json and results.csv is what `c2 bench report
    benchmarks/results/NAME --complete-only` writes today, but for the time it was generated
    (so a change of the report's code regenerates them, and a clone reproduces them)."""
    monkeypatch.chdir(REPO)
    root = Path("benchmarks/results") / name
    report = build_report(root, complete_only=True)
    images = {
        t.slug: [p for p in (root / "plots").glob("*.png") if p.stem.split("_", 1)[1] == t.slug]
        for t in report.tables
    }
    committed = (root / "LEADERBOARD.md").read_text()
    report.generated = committed.split("Generated ", 1)[1].split(" ", 1)[0]
    assert render_markdown(report, images) == committed
    data = report_to_dict(report)
    assert data == json.loads((root / "results.json").read_text())
    assert csv_text(data) == (root / "results.csv").read_text()


def test_a_pair_the_paper_found_no_difference_in_claims_no_order(tmp_path: Path) -> None:
    # Ours: c2 > coadapt_tb > coadapt_sp ~ coadapt_tp > random, every claimed step far apart;
    # coadapt_sp a little above coadapt_tp, which the paper found no different (p = 0.1968).
    levels = {"coadapt_sp": 101.0, "coadapt_tp": 100.0, "coadapt_tb": 300.0, "c2": 400.0,
              "random": 0.0}  # fmt: skip
    for method, level in levels.items():
        for seed in range(5):  # 5 a side: the exact test can reach 0.0079
            write_run(tmp_path / f"{method}{seed}", HC, method, seed,
                      [level + 10 * seed + i for i in range(6)])  # fmt: skip
    (table,) = build_report(tmp_path).tables
    (check,) = table.ordering_checks
    assert check.ours != check.paper  # sp above tp, the paper's means the other way round
    assert [(c.a, c.b) for c in check.claimed] == [
        ("c2", "coadapt_tb"), ("coadapt_tb", "coadapt_tp"), ("coadapt_sp", "random")
    ]  # fmt: skip
    assert check.appears
    sentence = ordering_sentence(table)
    assert sentence.startswith(
        "**The paper's ordering c2 > coadapt_tb > coadapt_tp > coadapt_sp > random appears**"
    )
    assert "coadapt_tp vs coadapt_sp: no significant difference, as in the paper" in sentence


def test_a_pair_with_one_seed_a_side_gets_no_verdict():
    # Welch's p needs two seeds a side; "no difference, as in the paper" would claim a result.
    one = PairCheck("coadapt_sp", "coadapt_tp", 3530.4, 3926.8, 1, 1, None, paper_p=0.1968)
    assert pair_verdict(one) == "not tested yet (coadapt_tp > coadapt_sp on the means; p = n/a)"
    two = dataclasses.replace(one, n_a=2, n_b=2, p=0.4)
    assert pair_verdict(two) == (
        "coadapt_tp > coadapt_sp on the means, too few seeds to test (2 vs 2: the exact rank "
        "test cannot go below p = 0.3333)"
    )
    five = dataclasses.replace(one, n_a=5, n_b=5, p=0.4)
    assert pair_verdict(five) == "no significant difference, as in the paper (p = 0.4000)"
