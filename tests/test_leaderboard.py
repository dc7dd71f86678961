"""Tests of the benchmark sweep (c2bench.leaderboard): the paper's table, statistics, experiment
files and the runner. The report's tests are in test_report.py.

The runner runs a fake ``c2`` program that writes its run directory through
:class:`c2bench.rundir.RunDirectory` like the real one; the ``slow`` test runs the real smoke
sweep through ``python -m c2bench.cli bench``.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from c2algos.codesign.records import SummaryRecord
from c2bench.leaderboard import cli as bench_cli
from c2bench.leaderboard.experiment import (
    EXPERIMENT_JSON,
    Experiment,
    encode_value,
    load_experiment,
    parse_experiment,
    plan_runs,
    run_dir_for,
)
from c2bench.leaderboard.paper_table import (
    PAPER_ABLATIONS,
    PAPER_COMPARISONS,
    PAPER_ITERATIONS,
    PAPER_METHOD_NAMES,
    PAPER_P_VALUES,
    PAPER_TABLE,
    paper_ordering,
)
from c2bench.leaderboard.runner import LOG_NAME, run_experiment, run_status
from c2bench.leaderboard.stats import iqm, mean_std, stratified_bootstrap_ci, welch_pvalue
from c2bench.profiles import parse_value
from c2bench.rundir import RunDirectory

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "benchmarks" / "experiments"
PAPER_TEX = REPO.parent / "shared" / "paper" / "c2-paper.tex"
HC = "C2HalfCheetah-v0"
QUAD = "C2Quadruped-v0"


# ----------------------------------------------------------------------------- paper table
def test_paper_p_values_are_student_t_on_the_column_means() -> None:
    for env_id, p_values in PAPER_P_VALUES.items():
        for a, b in PAPER_COMPARISONS:
            ours = sps.ttest_ind(PAPER_TABLE[env_id][a].means, PAPER_TABLE[env_id][b].means).pvalue
            assert ours == pytest.approx(p_values[(a, b)], rel=1e-3), (env_id, a, b)


def test_paper_table_is_consistent() -> None:
    for rows in PAPER_TABLE.values():
        assert set(rows) == set(PAPER_METHOD_NAMES)
        for row in rows.values():
            assert len(row.means) == len(row.stds) == len(PAPER_ITERATIONS)
            assert row.mean == pytest.approx(np.mean(row.means), abs=0.011)
    # The paper's claimed ordering holds in all three envs.
    for env_id in PAPER_TABLE:
        assert paper_ordering(env_id) == ["c2", "coadapt_tb", "coadapt_tp", "coadapt_sp", "random"]
    for ablation in PAPER_ABLATIONS.values():  # every claim names a method of the figure
        assert {m for pair in ablation.claims for m in pair} <= set(ablation.labels)


@pytest.mark.skipif(not PAPER_TEX.is_file(), reason="the paper's LaTeX is not beside the repo")
def test_paper_table_matches_the_latex() -> None:
    tex = PAPER_TEX.read_text()
    body = tex[
        tex.index(r"\caption{Morphology optimization results}") : tex.index(r"\label{mor_res}")
    ]
    labels = {v: k for k, v in PAPER_METHOD_NAMES.items()} | {"Random sampling": "random"}
    env_ids = iter(PAPER_TABLE)
    env_id, rows, p_values, last = None, 0, [], None
    for chunk in re.split(r"\\\\\s*\n", body):
        if re.search(r"\\textbf\{(HalfCheetah|Ant|\\shortstack\{Four-legged)", chunk):
            env_id = next(env_ids)
        method = re.search(
            r"\\textbf\{(" + "|".join(map(re.escape, labels)).replace("_", r"\\_") + r")\}", chunk
        )
        if method:
            last = labels[method.group(1).replace("\\_", "_")]
            cells = re.findall(
                r"\\shortstack\{\s*([0-9.]+)\s*\\\\\s*\$\\pm\$\s*([0-9.]+)\s*\}", chunk
            )
            mean = re.findall(r"\\multirow\{2\}\[2\]\{\*\}\{(?:\\textbf\{)?([0-9.]+)\s*\}", chunk)[
                -1
            ]
            row = PAPER_TABLE[env_id][last]
            assert [float(m) for m, _ in cells] == list(row.means)
            assert [float(s) for _, s in cells] == list(row.stds)
            assert float(mean) == row.mean
            rows += 1
            continue
        p = re.search(r"\{\$?([0-9.]+)\s*(?:\\times\s*10\^\{(-?\d+)\})?\$?\}\}", chunk)
        if p and last:
            p_values.append(float(p.group(1)) * 10 ** int(p.group(2) or 0))
    assert rows == 15
    expected = [PAPER_P_VALUES[e][pair] for e in PAPER_TABLE for pair in PAPER_COMPARISONS]
    assert p_values == pytest.approx(expected, rel=1e-9)
    for ablation in PAPER_ABLATIONS.values():  # the figures the ablations redraw exist
        assert f"\\label{{{ablation.figure}}}" in tex


# ----------------------------------------------------------------------------- statistics
def test_iqm_on_known_samples() -> None:
    assert iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([1.0, 2.0, 3.0, 4.0, 100.0]) == pytest.approx(3.0)  # one value cut at each end
    assert iqm([7.0]) == 7.0
    metrics = pytest.importorskip("rliable.metrics")
    x = np.random.default_rng(0).normal(size=(10, 3))
    assert iqm(x) == pytest.approx(metrics.aggregate_iqm(x))


def test_mean_std_and_welch_against_hand_computation() -> None:
    assert mean_std([1.0, 2.0, 6.0]) == pytest.approx((3.0, math.sqrt(7.0)))
    assert mean_std([4.0]) == (4.0, None)
    a, b = [2.5, 3.5, 5.25], [0.5, 1.0, 5.0, 2.0]
    va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
    t = (statistics.mean(a) - statistics.mean(b)) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    assert welch_pvalue(a, b) == pytest.approx(2 * sps.t.sf(abs(t), df))
    assert welch_pvalue([1.0], [2.0, 3.0]) is None
    assert welch_pvalue([1.0, 1.0], [1.0, 1.0]) is None


def test_bootstrap_ci() -> None:
    x = np.random.default_rng(1).normal(10.0, 2.0, size=40)
    ci = stratified_bootstrap_ci([x], np.mean, reps=4000, seed=3)
    assert ci.point == pytest.approx(x.mean())
    assert ci.low < ci.point < ci.high
    assert ci == stratified_bootstrap_ci([x], np.mean, reps=4000, seed=3)  # reproducible
    ref = sps.bootstrap((x,), np.mean, n_resamples=4000, method="percentile", rng=0)
    ci_ref = ref.confidence_interval
    assert ci.low == pytest.approx(ci_ref.low, abs=0.15)
    assert ci.high == pytest.approx(ci_ref.high, abs=0.15)
    constant = stratified_bootstrap_ci([[5.0, 5.0, 5.0]])
    assert (constant.point, constant.low, constant.high) == (5.0, 5.0, 5.0)
    # Stratified: each replicate keeps 2 zeros and 6 ones, so the mean never moves.
    strata = stratified_bootstrap_ci([[0.0, 0.0], [1.0] * 6], np.mean, reps=500)
    assert strata.low == strata.high == pytest.approx(0.75)


# ----------------------------------------------------------------------------- experiment files
VALID = {"name": "x", "profile": "smoke", "envs": [HC], "methods": ["c2", "random"], "seeds": 3}


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"colour": "red"}, "colour"),
        ({"envs": []}, "envs"),
        ({"methods": []}, "methods"),
        ({"methods": ["c2", "c2"]}, "methods"),
        ({"methods": "c2"}, "methods"),
        ({"seeds": 0}, "seeds"),
        ({"seeds": []}, "seeds"),
        ({"seeds": [0, "1"]}, "seeds"),
        ({"seeds": True}, "seeds"),
        ({"seeds": [1, 1]}, "seeds"),
        ({"name": ""}, "name"),
        ({"profile": 3}, "profile"),
        ({"overrides": [1]}, "overrides"),
        ({"overrides": {"x": None}}, "overrides"),
        ({"overrides": {"a=b": 1}}, "overrides"),
        ({"overrides": {"x": float("nan")}}, "overrides"),
        ({"overrides": {"x": {"inline": 1}}}, "overrides"),
        ({"overrides": {"seed": 3}}, "overrides"),  # an identity key: the experiment sets it
        ({"overrides": {"env_kwargs": [1]}}, "overrides"),
        ({"env_kwargs": {"mass_model": None}}, "env_kwargs"),
        ({"method_overrides": {"coadapt_tb": {"x": 1}}}, "method_overrides"),  # not listed
        ({"method_overrides": {"c2": 3}}, "method_overrides"),
        ({"compare": [["c2"]]}, "compare"),
        ({"compare": [["c2", "coadapt_tb"]]}, "compare"),
        ({"ablation": "colour"}, "ablation"),
        ({"groups": {}}, "groups"),
        ({"groups": {"a b": {}}}, "group"),
        ({"groups": {"g": {"name": "x"}}}, "name"),
    ],
)
def test_experiment_validation_errors_name_the_key(change: dict, key: str) -> None:
    with pytest.raises(ValueError, match=re.escape(key)):
        parse_experiment({**VALID, **change}, check_names=False)


def test_experiment_missing_key_and_non_table() -> None:
    with pytest.raises(ValueError, match="seeds"):
        parse_experiment({k: v for k, v in VALID.items() if k != "seeds"}, check_names=False)
    with pytest.raises(ValueError, match="group 'g': missing key"):
        parse_experiment(
            {"name": "x", "profile": "smoke", "groups": {"g": {"envs": [HC]}}}, check_names=False
        )
    with pytest.raises(ValueError, match="top level"):
        parse_experiment([1, 2], check_names=False)


def test_experiment_defaults_and_round_trip() -> None:
    exp = parse_experiment(
        {**VALID, "methods": ["random", "c2", "coadapt_tb"], "seeds": [3, 7]}, check_names=False
    )
    (group,) = exp.groups
    assert group.name == "" and not exp.grouped and group.seeds == (3, 7)
    assert group.compare == (("coadapt_tb", "c2"), ("c2", "random"))  # the paper's pairs present
    assert parse_experiment(VALID, check_names=False).groups[0].seeds == (0, 1, 2)
    assert Experiment.from_dict(json.loads(json.dumps(exp.to_dict()))) == exp
    alone = parse_experiment({**VALID, "methods": ["c2"]}, check_names=False)
    assert alone.groups[0].compare == () and Experiment.from_dict(alone.to_dict()) == alone
    ablation = parse_experiment(
        {**VALID, "methods": ["c2", "c2_single"], "ablation": "networks"}, check_names=False
    )
    assert ablation.groups[0].compare == (("c2", "c2_single"),)  # the ablation's own claim


def test_groups_merge_the_top_level_defaults() -> None:
    exp = parse_experiment(
        {
            "name": "g",
            "profile": "tenth",
            "methods": ["c2", "coadapt_tb"],
            "seeds": 3,
            "overrides": {"eval_episodes": 2, "ind_pop_mix": 0.1},
            "env_kwargs": {"a": 1},
            "method_overrides": {"coadapt_tb": {"pop_warmup_episodes": 0}},
            "groups": {
                "cheetah": {
                    "envs": [HC],
                    "seeds": 5,
                    "env_kwargs": {"mass_model": "fixed_total"},
                    "overrides": {"ind_pop_mix": 0.0},
                    "method_overrides": {"coadapt_tb": {"eval_episodes": 1}},
                },
                "quad": {"envs": [QUAD], "profile": "quick", "description": "the robot"},
            },
        },
        check_names=False,
    )
    cheetah, quad = exp.groups
    assert exp.grouped and (cheetah.name, quad.name) == ("cheetah", "quad")
    assert cheetah.seeds == (0, 1, 2, 3, 4) and quad.seeds == (0, 1, 2)
    assert (cheetah.profile, quad.profile, quad.description) == ("tenth", "quick", "the robot")
    assert cheetah.env_kwargs == {"a": 1, "mass_model": "fixed_total"}
    assert cheetah.config_overrides("c2") == {"eval_episodes": 2, "ind_pop_mix": 0.0}
    assert cheetah.config_overrides("coadapt_tb") == {
        "eval_episodes": 1,
        "ind_pop_mix": 0.0,
        "pop_warmup_episodes": 0,
    }
    assert quad.config_overrides("coadapt_tb") == {
        "eval_episodes": 2,
        "ind_pop_mix": 0.1,
        "pop_warmup_episodes": 0,
    }
    assert Experiment.from_dict(json.loads(json.dumps(exp.to_dict()))) == exp


def test_reference_group() -> None:
    base = {"name": "r", "profile": "smoke", "envs": [HC], "seeds": 2}
    groups = {"base": {"methods": ["c2", "random"]}, "change": {"methods": ["c2"]}}
    exp = parse_experiment(
        {**base, "groups": {**groups, "change": {"methods": ["c2"], "reference_group": "base"}}},
        check_names=False,
    )
    own, change = exp.groups
    assert own.reference_group is None and change.reference_group == "base"
    assert change.compare == (("c2", "base/c2"), ("c2", "base/random"))  # each against each
    assert Experiment.from_dict(json.loads(json.dumps(exp.to_dict()))) == exp
    picked = parse_experiment(
        {**base, "groups": {**groups, "change": {"methods": ["c2"], "reference_group": "base",
                                                 "compare": [["c2", "base/random"]]}}},
        check_names=False,
    )  # fmt: skip
    assert picked.groups[1].compare == (("c2", "base/random"),)
    chained = {**groups, "base": {"methods": ["c2"], "reference_group": "change"}}
    with pytest.raises(ValueError, match="is itself a control arm"):
        parse_experiment(
            {
                **base,
                "groups": {**chained, "change": {"methods": ["c2"], "reference_group": "base"}},
            },
            check_names=False,
        )
    for bad, match in [
        ({"reference_group": "change"}, "must name another group: one of \\['base'\\]"),
        ({"reference_group": "nowhere"}, "reference_group"),
        ({"reference_group": 3}, "reference_group"),
        ({"reference_group": "base", "compare": [["c2", "base/c2_single"]]}, "compare"),
    ]:
        with pytest.raises(ValueError, match=match):
            parse_experiment(
                {**base, "groups": {**groups, "change": {"methods": ["c2"], **bad}}},
                check_names=False,
            )
    with pytest.raises(ValueError, match="unknown key.*reference_group"):  # groups only
        parse_experiment({**VALID, "reference_group": "base"}, check_names=False)


def test_yaml_experiment_and_bad_suffix(tmp_path: Path) -> None:
    path = tmp_path / "e.yaml"
    path.write_text(
        "name: y\nprofile: smoke\nenvs: [C2HalfCheetah-v0]\nmethods: [c2]\nseeds: [0]\n"
    )
    assert load_experiment(path).groups[0].methods == ("c2",)
    (tmp_path / "e.json").write_text("{}")
    with pytest.raises(ValueError, match=r"\.toml"):
        load_experiment(tmp_path / "e.json")
    (tmp_path / "bad.toml").write_text("name = ")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_experiment(tmp_path / "bad.toml")


def test_shipped_experiments_validate_against_the_registries() -> None:
    smoke = load_experiment(EXPERIMENTS / "smoke.toml").groups[0]
    assert (smoke.profile, smoke.envs, smoke.methods, smoke.seeds) == (
        "smoke",
        (HC,),
        ("c2", "random"),
        (0, 1),
    )
    quick = load_experiment(EXPERIMENTS / "quick.toml").groups[0]
    assert (quick.profile, quick.methods, quick.seeds) == (
        "quick",
        ("c2", "coadapt_tb", "random"),
        (0, 1, 2),
    )
    tenth = {g.name: g for g in load_experiment(EXPERIMENTS / "tenth.toml").groups}
    assert tenth["halfcheetah"].envs == (HC,) and len(tenth["halfcheetah"].seeds) == 5
    assert tenth["halfcheetah"].env_kwargs == {"mass_model": "fixed_total"}
    assert tenth["quadruped"].envs == (QUAD,) and len(tenth["quadruped"].seeds) == 3
    five = {"c2", "coadapt_tb", "coadapt_tp", "coadapt_sp", "random"}  # the paper's table
    assert set(tenth["halfcheetah"].methods) == five | {"c2_direct_copy", "c2_official"}
    assert set(tenth["quadruped"].methods) == set(tenth["ant"].methods) == five
    old = {"beta_rule": "relative", "q_normaliser": "policy"}  # 0.2.0's defaults
    for name, group in tenth.items():
        assert group.profile == "tenth"
        if group.reference_group is None:  # new runs: the new defaults and the probe
            assert group.config_overrides("c2") == {"probe_designs": 16}, name
        else:  # the control arms hold 0.2.0's runs, pinned to what they did
            assert group.config_overrides("c2") == old, name
            assert group.methods == ("c2", "coadapt_tb", "random")
    groups = {g.name: g for g in load_experiment(EXPERIMENTS / "ablations.toml").groups}
    # The beta-rule controls repeat the initialisation protocol with only the rule changed.
    official, relative = groups.pop("beta_official"), groups.pop("beta_relative")
    adaptive = groups["initialisation"].config_overrides("c2")
    assert (adaptive["beta_rule"], adaptive["q_normaliser"]) == ("derived", "data")
    assert relative.config_overrides("c2") == {**adaptive, **old}
    assert official.config_overrides("c2") == {
        **relative.config_overrides("c2"),
        "beta_rule": "official",
        "beta_target_return": 10000.0,
    }
    for control in (official, relative):
        assert control.ablation is None and control.methods == ("c2",)
        assert control.seeds == groups["initialisation"].seeds == (0, 1, 2, 3, 4)
        assert control.env_kwargs == groups["initialisation"].env_kwargs
        assert control.reference_group == "initialisation"  # the report sets them side by side
        assert ("c2", "initialisation/c2_direct_copy") in control.compare
    ablations = groups
    assert {g.ablation for g in ablations.values()} == set(PAPER_ABLATIONS)
    for group in ablations.values():
        spec = PAPER_ABLATIONS[group.ablation]
        assert set(group.methods) == set(spec.labels) and len(group.seeds) >= 3
        for method in group.methods:
            overrides = group.config_overrides(method)
            assert overrides["n_initial_designs"] == 0 and overrides["eval_population"] is True
            assert len(overrides["design_sequence"]) == overrides["design_iterations"]
            # at most ~200 episodes of 1000 steps (~5 s each at "tenth"): under 30 min a run
            assert overrides["design_iterations"] * overrides["episodes_per_design"] <= 250
    assert len(ablations["population"].config_overrides("c2")["design_sequence"]) == 4
    assert len(ablations["initialisation"].config_overrides("c2")["design_sequence"]) == 5
    assert ablations["networks"].envs == (QUAD,)
    paper = load_experiment(EXPERIMENTS / "paper.toml")
    assert {g.profile for g in paper.groups} == {"paper"}
    table = [m for g in paper.groups if not g.ablation for m in g.methods]
    assert set(PAPER_METHOD_NAMES) <= set(table)
    for path in EXPERIMENTS.glob("*.toml"):
        assert path.read_text().startswith("# Experiment file"), path  # schema comment on top
    with pytest.raises(ValueError, match="methods"):
        parse_experiment({**VALID, "methods": ["c2", "no_such_method"]})
    with pytest.raises(ValueError, match="overrides.*episode_length"):  # resolved before a run
        parse_experiment({**VALID, "overrides": {"episode_length": -5}})
    with pytest.raises(ValueError, match="no_such_key"):
        parse_experiment({**VALID, "overrides": {"no_such_key": 1}})


@pytest.mark.parametrize(
    "value", [3, -2.5, 1e-8, 1e20, True, "gp-ucb", "true", 'a "q"', "é", [64, 64], [[1.0, 0.5]]]
)
def test_override_values_reach_c2_run_unchanged(value) -> None:
    assert parse_value(encode_value(value)) == value


# ----------------------------------------------------------------------------- runner
def test_plan_and_commands(tmp_path: Path) -> None:
    exp = parse_experiment(
        {
            "name": "x",
            "profile": "quick",
            "methods": ["c2", "coadapt_tb"],
            "seeds": [4],
            "overrides": {"episode_length": 50, "search_sampler": "tpe"},
            "method_overrides": {"coadapt_tb": {"pop_warmup_episodes": 0}},
            "groups": {
                "a": {"envs": [HC, "C2Ant-v0"], "env_kwargs": {"mass_model": "fixed_total"}},
                "b": {"envs": [QUAD], "overrides": {"design_sequence": [[1.0, 0.5]]}},
            },
        },
        check_names=False,
    )
    specs = plan_runs(exp, tmp_path)
    assert [s.label for s in specs] == [
        f"a/{HC}/c2/seed4", f"a/{HC}/coadapt_tb/seed4", "a/C2Ant-v0/c2/seed4",
        "a/C2Ant-v0/coadapt_tb/seed4", f"b/{QUAD}/c2/seed4", f"b/{QUAD}/coadapt_tb/seed4",
    ]  # fmt: skip
    assert specs[0].run_dir == tmp_path / "runs" / "a" / HC / "c2" / "seed4"
    assert run_dir_for(tmp_path, "", HC, "c2", 1) == tmp_path / "runs" / HC / "c2" / "seed1"
    assert specs[0].command(["c2"], resume=False) == [
        "c2", "run", "--env", HC, "--method", "c2", "--profile", "quick", "--seed", "4",
        "--out", str(specs[0].run_dir), "--no-progress",
        "--override", "episode_length=50", "--override", 'search_sampler="tpe"',
        "--env-kwargs", 'mass_model="fixed_total"',
    ]  # fmt: skip
    tb = specs[1].command(["c2"], resume=True)
    assert tb[tb.index("--resume") + 1] == "--no-progress"
    assert tb[-4:] == [
        "--override",
        "pop_warmup_episodes=0",
        "--env-kwargs",
        'mass_model="fixed_total"',
    ]
    assert "design_sequence=[[1.0, 0.5]]" in specs[4].command(["c2"], resume=False)
    assert not any("mass_model" in arg for arg in specs[4].command(["c2"], resume=False))


def write_complete_run(run_dir: Path, env_id: str, method: str, seed: int) -> None:
    directory = RunDirectory(run_dir)
    directory.root.mkdir(parents=True)
    directory.write_config({"env_id": env_id, "method": method, "seed": seed, "profile": "smoke"})
    directory.write_summary(SummaryRecord.from_row({"status": "complete"}))


def test_run_status(tmp_path: Path) -> None:
    run_dir = tmp_path / "r"
    assert run_status(run_dir) == "missing"
    run_dir.mkdir()
    (run_dir / LOG_NAME).write_text("failed at start-up")
    assert run_status(run_dir) == "missing"  # no config.json: c2 run would refuse --resume
    directory = RunDirectory(run_dir)
    directory.write_config({"env_id": HC, "method": "c2", "seed": 0})
    assert run_status(run_dir) == "partial"
    directory.write_summary(SummaryRecord.from_row({"status": "running"}))
    assert run_status(run_dir) == "partial"
    directory.write_summary(SummaryRecord.from_row({"status": "complete"}))
    assert run_status(run_dir) == "complete"


# A stand-in for `python -m c2bench.cli`: the real command line, the real run-directory writers
# and lock, exit codes 0 / 2 (FAKE_FAIL names the method) / 3 (locked) / 130 (SIGINT or
# SIGTERM); FAKE_SLEEP seconds per design iteration, FAKE_ITERATIONS of them.
FAKE_C2 = textwrap.dedent(
    """
    import argparse, json, os, signal, sys, time
    from pathlib import Path
    from c2algos.codesign.records import DesignRecord, SummaryRecord
    from c2bench.rundir import RunDirectory, RunLockedError

    parser = argparse.ArgumentParser()
    run = parser.add_subparsers(dest="command").add_parser("run")
    for flag in ("--env", "--method", "--profile", "--out"):
        run.add_argument(flag)
    run.add_argument("--seed", type=int)
    run.add_argument("--resume", action="store_true")
    run.add_argument("--no-progress", action="store_true")
    run.add_argument("--override", action="append", default=[])
    run.add_argument("--env-kwargs", action="append", default=[])
    args = parser.parse_args()
    out = Path(args.out)
    d = RunDirectory(out)
    stopped = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, frame: stopped.append(signum))
    with open(out / "attempts.jsonl", "a") as f:
        threads = [os.environ.get("OMP_NUM_THREADS"), os.environ.get("MKL_NUM_THREADS")]
        f.write(json.dumps({"argv": sys.argv[1:], "threads": threads}) + "\\n")
    if args.method == os.environ.get("FAKE_FAIL"):
        print("exploding on purpose", file=sys.stderr)
        sys.exit(2)
    if args.resume != d.exists():
        print("c2: error: --resume needs a run, a run needs --resume", file=sys.stderr)
        sys.exit(2)
    try:
        with d.lock():
            if not args.resume:
                d.write_config({"env_id": args.env, "method": args.method, "seed": args.seed,
                                "profile": args.profile, "design_iterations": 3})
            for i in range(len(d.read_designs()), int(os.environ.get("FAKE_ITERATIONS", 1))):
                time.sleep(float(os.environ.get("FAKE_SLEEP", 0)))
                if stopped:
                    (out / "stopped").write_text(signal.Signals(stopped[0]).name)
                    sys.exit(130)
                d.append_design(DesignRecord.from_row({"iteration": i, "morph": {"a": 1.0},
                    "source": "initial", "eval_return": 1.0 + args.seed, "env_steps": 10 * (i + 1)}))
            d.write_summary(SummaryRecord.from_row({"status": "complete"}))
    except RunLockedError as err:
        print(err, file=sys.stderr)
        sys.exit(3)
    print("fake run done")
    """
)


@pytest.fixture
def fake_c2(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    fake = tmp_path / "fake_c2.py"
    fake.write_text(FAKE_C2)
    base = [sys.executable, str(fake)]
    monkeypatch.setattr("c2bench.leaderboard.runner.default_base_command", lambda: base)
    return base


def _attempts(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "attempts.jsonl").read_text().splitlines()]


def test_runner_skips_complete_resumes_partial_and_reports_failures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fake_c2: list[str]
) -> None:
    monkeypatch.setenv("FAKE_FAIL", "boom")
    monkeypatch.setenv("OMP_NUM_THREADS", "8")
    monkeypatch.setenv("FAKE_ITERATIONS", "2")
    exp = parse_experiment(
        {**VALID, "methods": ["c2", "boom"], "seeds": 2, "overrides": {"episode_length": 50}},
        check_names=False,
    )
    out = tmp_path / "sweep"
    messages: list[str] = []
    results = run_experiment(exp, out, workers=2, echo=messages.append)
    assert sorted((r.spec.label, r.returncode) for r in results) == [
        (f"{HC}/boom/seed0", 2), (f"{HC}/boom/seed1", 2), (f"{HC}/c2/seed0", 0), (f"{HC}/c2/seed1", 0),
    ]  # fmt: skip
    assert "0 complete (skipped), 0 to resume, 4 to start" in messages[0]
    assert any("FAILED (exit 2" in m for m in messages)
    # progress: a line per finished design iteration, 0-based, as the data is
    assert any(f"{HC}/c2/seed1: iteration 1 done (initial)" in m for m in messages)
    c2_dir = run_dir_for(out, "", HC, "c2", 0)
    (attempt,) = _attempts(c2_dir)
    assert attempt["threads"] == ["1", "1"]
    assert "--resume" not in attempt["argv"]  # a fresh directory is started, not resumed
    assert attempt["argv"][-3:] == ["--no-progress", "--override", "episode_length=50"]
    boom_log = (run_dir_for(out, "", HC, "boom", 1) / LOG_NAME).read_text()
    assert "exploding on purpose" in boom_log and "exit status 2" in boom_log
    assert Experiment.from_dict(json.loads((out / EXPERIMENT_JSON).read_text())) == exp

    # Rerun: complete runs are skipped, the failed and the interrupted ones are tried again.
    RunDirectory(c2_dir).summary.unlink()  # c2/seed0 now looks interrupted
    results = run_experiment(exp, out, workers=2, echo=messages.append)
    assert sorted(r.spec.label for r in results) == [
        f"{HC}/boom/seed0",
        f"{HC}/boom/seed1",
        f"{HC}/c2/seed0",
    ]
    assert len(_attempts(run_dir_for(out, "", HC, "c2", 1))) == 1
    assert len(_attempts(c2_dir)) == 2 and run_status(c2_dir) == "complete"
    assert "--resume" in _attempts(c2_dir)[1]["argv"]  # it holds a config.json now
    assert (c2_dir / LOG_NAME).read_text().count("=== exit status 0") == 2
    # --group selects; an unknown one is an error
    with pytest.raises(ValueError, match="unknown group"):
        run_experiment(exp, out, groups=["nope"], echo=messages.append)


def test_seed_selects_runs_and_an_unplanned_seed_is_an_error(tmp_path: Path, fake_c2) -> None:
    exp = parse_experiment({**VALID, "methods": ["c2", "random"], "seeds": 3}, check_names=False)
    out = tmp_path / "sweep"
    results = run_experiment(exp, out, workers=2, seeds=[1], echo=lambda _: None)
    assert sorted(r.spec.label for r in results) == [f"{HC}/c2/seed1", f"{HC}/random/seed1"]
    assert not run_dir_for(out, "", HC, "c2", 0).exists()
    with pytest.raises(
        ValueError, match=r"seed\(s\) \[7\] not in the sweep; its seeds are \[0, 1, 2\]"
    ):
        run_experiment(exp, out, seeds=[1, 7], echo=lambda _: None)
    assert not run_dir_for(out, "", HC, "c2", 2).exists()


def test_method_selects_runs_and_an_unswept_method_is_an_error(tmp_path: Path, fake_c2) -> None:
    exp = parse_experiment({**VALID, "methods": ["c2", "random"], "seeds": 2}, check_names=False)
    out = tmp_path / "sweep"
    results = run_experiment(exp, out, workers=2, methods=["random"], echo=lambda _: None)
    assert sorted(r.spec.label for r in results) == [f"{HC}/random/seed0", f"{HC}/random/seed1"]
    assert not run_dir_for(out, "", HC, "c2", 0).exists()
    with pytest.raises(
        ValueError, match=r"method\(s\) \['coadapt_sp'\] not in the sweep; its methods are"
    ):
        run_experiment(exp, out, methods=["coadapt_sp"], echo=lambda _: None)


def test_order_seed_runs_every_seed_0_before_any_seed_1(tmp_path: Path, fake_c2) -> None:
    exp = parse_experiment({**VALID, "methods": ["c2", "random"], "seeds": 2}, check_names=False)
    labels = {
        order: [r.spec.label for r in run_experiment(
            exp, tmp_path / order, workers=1, order=order, echo=lambda _: None)]
        for order in ("plan", "seed")
    }  # fmt: skip
    assert labels["plan"] == [f"{HC}/c2/seed0", f"{HC}/c2/seed1", f"{HC}/random/seed0",
                              f"{HC}/random/seed1"]  # fmt: skip
    assert labels["seed"] == [f"{HC}/c2/seed0", f"{HC}/random/seed0", f"{HC}/c2/seed1",
                              f"{HC}/random/seed1"]  # fmt: skip
    with pytest.raises(ValueError, match="order 'method' must be one of"):
        run_experiment(exp, tmp_path / "bad", order="method", echo=lambda _: None)


def test_cli_run_exit_status(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fake_c2) -> None:
    exp = tmp_path / "e.toml"
    exp.write_text(
        f'name = "e"\nprofile = "smoke"\nenvs = ["{HC}"]\nmethods = ["c2", "random"]\nseeds = 1\n'
    )
    out = tmp_path / "sweep"
    monkeypatch.setenv("FAKE_FAIL", "random")
    assert bench_cli.main(["bench", "run", str(exp), "--out", str(out), "--workers", "2"]) == 1
    monkeypatch.setenv("FAKE_FAIL", "")
    assert bench_cli.main(["bench", "run", str(exp), "--out", str(out)]) == 0
    assert bench_cli.main(["bench", "report", str(out), "--no-plots"]) == 0
    assert (out / "LEADERBOARD.md").is_file()
    exp.write_text('name = "e"\nprofile = "smoke"\n')
    assert bench_cli.main(["bench", "run", str(exp), "--out", str(out)]) == 2


def test_a_second_sweep_on_the_same_directory_stops_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture, fake_c2
) -> None:
    exp = tmp_path / "e.toml"
    exp.write_text(f'name = "e"\nprofile = "smoke"\nenvs = ["{HC}"]\nmethods = ["c2"]\nseeds = 1\n')
    out = tmp_path / "sweep"
    with RunDirectory(out).lock():  # a sweep is running in `out`
        assert bench_cli.main(["bench", "run", str(exp), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert f"PID {os.getpid()}" in err and str(out) in err
    assert not (out / "runs").exists()  # nothing was launched


DRIVER = textwrap.dedent(
    """
    import sys
    from c2bench.leaderboard import cli, runner
    fake = sys.argv.pop(1)
    runner.default_base_command = lambda: [sys.executable, fake]
    sys.exit(cli.main(sys.argv[1:]))
    """
)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_sweep_stops_its_runs_and_launches_no_more(
    tmp_path: Path, fake_c2: list[str], signum: int
) -> None:
    exp = tmp_path / "e.toml"
    exp.write_text(f'name = "e"\nprofile = "smoke"\nenvs = ["{HC}"]\nmethods = ["c2"]\nseeds = 3\n')
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    out = tmp_path / "sweep"
    env = {**os.environ, "FAKE_ITERATIONS": "50", "FAKE_SLEEP": "0.2"}
    cmd = [sys.executable, str(driver), fake_c2[1], "bench", "run", str(exp), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    first = RunDirectory(run_dir_for(out, "", HC, "c2", 0))
    deadline = time.monotonic() + 60
    while not first.designs.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.6)  # a poll of the sweep has seen the first iterations
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    assert (first.root / "stopped").read_text() == "SIGINT"  # the child was told, once, to stop
    assert not run_dir_for(out, "", HC, "c2", 1).exists()  # the queued runs never started
    assert "1 running run(s) stopped at a checkpoint, 2 not started" in stderr
    assert f"resume with: c2 bench run {exp} --out {out}" in stderr
    assert f"{HC}/c2/seed0: iteration 0 done" in stdout  # progress while the run was running
    assert not first.is_complete() and len(first.read_designs()) < 50


def test_ray_launcher_needs_ray(tmp_path: Path, fake_c2) -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        exp = parse_experiment(VALID, check_names=False)
        with pytest.raises(RuntimeError, match="needs Ray"):
            run_experiment(exp, tmp_path / "sweep", launcher="ray", echo=lambda _: None)
    else:
        pytest.skip("ray is installed")


def test_bench_parser_plugs_into_a_parent_cli() -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="c2")
    bench_cli.add_bench_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        [
            "bench",
            "run",
            "e.toml",
            "--out",
            "o",
            "--launcher",
            "ray",
            "--group",
            "a",
            "--group",
            "b",
            "--order",
            "seed",
        ]
    )
    assert (args.func, args.launcher, args.workers, args.groups, args.order) == (
        bench_cli._cmd_run, "ray", None, ["a", "b"], "seed",
    )  # fmt: skip
    assert bench_cli._resume_hint(args).endswith("--group a --group b --order seed")
    with pytest.raises(SystemExit):
        parser.parse_args(["bench", "run", "e.toml", "--out", "o", "--order", "method"])
    args = parser.parse_args(["bench", "report", "o", "--strict"])
    assert (args.func, args.strict, args.no_plots) == (bench_cli._cmd_report, True, False)


# ----------------------------------------------------------------------------- end to end
def _c2(out: Path, *args: str) -> subprocess.CompletedProcess:
    """``python -m c2bench.cli ARGS`` run in ``out`` (stray files such as MUJOCO_LOG.TXT land
    there, not in the repository), the repository on the path for the uninstalled package."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    }
    cmd = [sys.executable, "-m", "c2bench.cli", *args]
    return subprocess.run(cmd, cwd=out, env=env, capture_output=True, text=True, timeout=1800)


@pytest.mark.slow
def test_smoke_sweep_end_to_end(tmp_path: Path) -> None:
    """The real smoke sweep (2 methods x 2 seeds), its report, and a rerun that skips it all."""
    out = tmp_path / "sweep"
    experiment = str(EXPERIMENTS / "smoke.toml")
    proc = _c2(tmp_path, "bench", "run", experiment, "--out", str(out), "--workers", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "iteration 0 done (initial)" in proc.stdout
    proc = _c2(tmp_path, "bench", "report", str(out), "--strict")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    md = (out / "LEADERBOARD.md").read_text()
    assert f"## {HC}" in md and "4 complete, 0 partial" in md and "## Problems" not in md
    results = json.loads((out / "results.json").read_text())
    assert [(r["method"], r["seed"], r["status"]) for r in results["run_summaries"]] == [
        ("c2", 0, "complete"), ("c2", 1, "complete"), ("random", 0, "complete"), ("random", 1, "complete"),
    ]  # fmt: skip
    (table,) = results["tables"]
    assert table["methods"]["c2"]["n_seeds"] == table["methods"]["random"]["n_seeds"] == 2
    assert table["comparisons"][0]["p_all"] is not None
    assert (out / "plots" / f"returns_{HC}.png").is_file()
    mtimes = {r["run_dir"]: RunDirectory(out / r["run_dir"]).summary.stat().st_mtime_ns
              for r in results["run_summaries"]}  # fmt: skip
    proc = _c2(tmp_path, "bench", "run", experiment, "--out", str(out))
    assert proc.returncode == 0 and "4 complete (skipped)" in proc.stdout
    for run_dir, mtime in mtimes.items():
        assert RunDirectory(out / run_dir).summary.stat().st_mtime_ns == mtime


def test_plugin_modules_reach_the_child_command_and_the_resume_hint() -> None:
    from c2bench.cli import build_parser
    from c2bench.leaderboard.runner import child_base_command

    assert child_base_command(["c2"], ["a", "b.c"]) == ["c2", "--import=a", "--import=b.c"]
    args = build_parser().parse_args(["--import", "m", "bench", "run", "e.toml", "--out", "o"])
    assert bench_cli._resume_hint(args) == "c2 --import=m bench run e.toml --out o"
