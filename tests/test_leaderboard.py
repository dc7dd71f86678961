"""Tests of the benchmark leaderboard (c2algos.leaderboard).

Statistics and aggregation run on synthetic run directories with hand-computed answers; the
runner's skip/resume logic runs a fake ``c2`` script; the ``slow`` tests run the real smoke
sweep through ``python -m c2algos.cli bench``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from c2algos.leaderboard import cli as bench_cli
from c2algos.leaderboard.experiment import (
    Experiment,
    default_compare,
    load_experiment,
    parse_experiment,
    toml_literal,
)
from c2algos.leaderboard.paper_table import (
    PAPER_COMPARISONS,
    PAPER_ITERATIONS,
    PAPER_METHOD_NAMES,
    PAPER_P_VALUES,
    PAPER_TABLE,
    paper_ordering,
)
from c2algos.leaderboard.report import (
    build_report,
    load_run,
    ordering_sentence,
    table_columns,
    write_report,
)
from c2algos.leaderboard.runner import (
    EXPERIMENT_JSON,
    LOG_NAME,
    RunSpec,
    plan_runs,
    run_dir_for,
    run_experiment,
    run_ray,
    run_status,
)
from c2algos.leaderboard.stats import iqm, mean_std, stratified_bootstrap_ci, welch_pvalue

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "benchmarks" / "experiments"
PAPER_TEX = REPO.parent / "shared" / "paper" / "c2-paper.tex"
HC = "C2HalfCheetah-v0"
QUAD = "C2Quadruped-v0"


# ----------------------------------------------------------------------------- helpers
def write_run(
    root: Path,
    env_id: str,
    method: str,
    seed: int,
    returns: list[float],
    *,
    complete: bool = True,
    names: tuple[str, ...] = ("bthigh", "bshin"),
    profile: str = "smoke",
) -> Path:
    """A run directory in the format ``c2 run`` writes (only the files the report reads)."""
    run_dir = run_dir_for(root, env_id, method, seed)
    run_dir.mkdir(parents=True)
    config = {
        "env_id": env_id,
        "method": method,
        "seed": seed,
        "profile": profile,
        "device": "cpu",
        "design_iterations": 4,
        "n_initial_designs": 2,
        "initial_episodes": 3,
        "episodes_per_design": 2,
        "episode_length": 100,
        "eval_episodes": 1,
    }
    (run_dir / "config.json").write_text(json.dumps(config))
    rng = np.random.default_rng(seed)
    designs, episodes = [], ["iteration,episode,return,length,beta"]
    for i, ret in enumerate(returns):
        morph = dict(zip(names, rng.uniform(0.5, 1.5, len(names)).tolist(), strict=True))
        designs.append(
            {
                "iteration": i,
                "morph": morph,
                "source": "initial" if i < 2 else "optimized",
                "surrogate": None if i < 2 else 1.0,
                "eval_return": ret,
                "eval_returns": [ret],
                "wall_time_s": 1.5,
                "episodes": 2,
                "env_steps": 200 * (i + 1),
            }
        )
        episodes += [f"{i},{e},{ret - 1 + e},100,0.4" for e in range(2)]
    (run_dir / "designs.jsonl").write_text("".join(json.dumps(d) + "\n" for d in designs))
    (run_dir / "episodes.csv").write_text("\n".join(episodes) + "\n")
    if complete:
        best = int(np.argmax(returns))
        summary = {
            "status": "complete",
            "env_id": env_id,
            "method": method,
            "seed": seed,
            "best": {
                "iteration": best,
                "morph": designs[best]["morph"],
                "eval_return": returns[best],
            },
            "individual_class": "TD3",
            "best_policy": "best_individual.zip",
        }
        (run_dir / "summary.json").write_text(json.dumps(summary))
    return run_dir


C2_RETURNS = {0: [1.0, 2.0, 3.0, 4.0], 1: [2.0, 3.0, 4.0, 5.0], 2: [3.0, 4.0, 5.0, 9.0]}
RANDOM_RETURNS = {0: [0.0, 1.0, 0.0, 1.0], 1: [1.0, 1.0, 1.0, 1.0]}


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    """c2 x 3 seeds, random x 2 seeds + 1 partial seed, one run with no iteration yet."""
    experiment = Experiment(
        name="synthetic",
        profile="smoke",
        envs=(HC,),
        methods=("c2", "random"),
        seeds=(0, 1, 2, 3),
        compare=default_compare(("c2", "random")),
    )
    (tmp_path / EXPERIMENT_JSON).write_text(json.dumps(experiment.to_dict()))
    for seed, returns in C2_RETURNS.items():
        write_run(tmp_path, HC, "c2", seed, returns)
    for seed, returns in RANDOM_RETURNS.items():
        write_run(tmp_path, HC, "random", seed, returns)
    partial = write_run(tmp_path, HC, "random", 2, [5.0], complete=False)
    with open(partial / "designs.jsonl", "a") as f:
        f.write('{"iteration": 1, "eval_ret')  # killed while writing the line
    write_run(tmp_path, HC, "random", 3, [], complete=False)
    return tmp_path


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
        ({"compare": [["c2"]]}, "compare"),
        ({"compare": [["c2", "coadapt_tb"]]}, "compare"),
        ({"compare": []}, "compare"),
    ],
)
def test_experiment_validation_errors_name_the_key(change: dict, key: str) -> None:
    with pytest.raises(ValueError, match=re.escape(key)):
        parse_experiment({**VALID, **change}, check_names=False)


def test_experiment_missing_key_and_non_table() -> None:
    with pytest.raises(ValueError, match="seeds"):
        parse_experiment({k: v for k, v in VALID.items() if k != "seeds"}, check_names=False)
    with pytest.raises(ValueError, match="top level"):
        parse_experiment([1, 2], check_names=False)


def test_experiment_defaults_and_round_trip() -> None:
    exp = parse_experiment(
        {**VALID, "methods": ["random", "c2", "coadapt_tb"], "seeds": [3, 7]}, check_names=False
    )
    assert exp.seeds == (3, 7)
    assert exp.compare == (("coadapt_tb", "c2"), ("c2", "random"))  # the paper's pairs present
    assert parse_experiment(VALID, check_names=False).seeds == (0, 1, 2)
    assert Experiment.from_dict(json.loads(json.dumps(exp.to_dict()))) == exp
    alone = parse_experiment({**VALID, "methods": ["c2"]}, check_names=False)
    assert alone.compare == () and Experiment.from_dict(alone.to_dict()) == alone


def test_yaml_experiment_and_bad_suffix(tmp_path: Path) -> None:
    path = tmp_path / "e.yaml"
    path.write_text(
        "name: y\nprofile: smoke\nenvs: [C2HalfCheetah-v0]\nmethods: [c2]\nseeds: [0]\n"
    )
    assert load_experiment(path).methods == ("c2",)
    (tmp_path / "e.json").write_text("{}")
    with pytest.raises(ValueError, match=r"\.toml"):
        load_experiment(tmp_path / "e.json")


def test_shipped_experiments_validate_against_the_registries() -> None:
    smoke = load_experiment(EXPERIMENTS / "smoke.toml")
    assert (smoke.profile, smoke.envs, smoke.methods, smoke.seeds) == (
        "smoke",
        (HC,),
        ("c2", "random"),
        (0, 1),
    )
    quick = load_experiment(EXPERIMENTS / "quick.toml")
    assert (quick.profile, quick.methods, quick.seeds) == (
        "quick",
        ("c2", "coadapt_tb", "random"),
        (0, 1, 2),
    )
    paper = load_experiment(EXPERIMENTS / "paper.toml")
    assert paper.profile == "paper" and len(paper.envs) == 3 and len(paper.seeds) == 5
    assert set(PAPER_METHOD_NAMES) <= set(paper.methods) and len(paper.methods) == 11
    for path in EXPERIMENTS.glob("*.toml"):
        assert path.read_text().startswith("# Experiment file"), path  # schema comment on top
    try:
        from c2algos.codesign import METHODS
    except ImportError:
        pytest.skip("the co-design registry does not import")
    with pytest.raises(ValueError, match="methods"):
        parse_experiment({**VALID, "methods": ["c2", "no_such_method"]})
    assert "c2" in METHODS


@pytest.mark.parametrize(
    "value",
    [3, -2.5, 1e-8, True, "gp-ucb", "true", 'a "q"', [64, 64], {"C2Ant-v0": 3.0}, [[1.0, 0.5]]],
)
def test_override_literals_parse_back_as_toml(value) -> None:
    assert tomllib.loads(f"v = {toml_literal(value)}")["v"] == value


# ----------------------------------------------------------------------------- runner
def test_run_spec_command_and_plan(tmp_path: Path) -> None:
    exp = Experiment(
        name="x",
        profile="quick",
        envs=(HC, "C2Ant-v0"),
        methods=("c2", "random"),
        seeds=(0, 4),
        overrides={"episode_length": 50, "search_sampler": "tpe"},
    )
    specs = plan_runs(exp, tmp_path)
    assert [s.label for s in specs[:3]] == [
        f"{HC}/c2/seed0",
        f"{HC}/c2/seed4",
        f"{HC}/random/seed0",
    ]
    assert len(specs) == 8
    spec = specs[1]
    assert spec.run_dir == tmp_path / "runs" / HC / "c2" / "seed4"
    assert spec.command(["c2"]) == [
        "c2", "run", "--env", HC, "--method", "c2", "--profile", "quick", "--seed", "4",
        "--out", str(spec.run_dir), "--resume", "--no-progress",
        "--override", "episode_length=50", "--override", 'search_sampler="tpe"',
    ]  # fmt: skip
    assert spec.command()[:3] == [sys.executable, "-m", "c2algos.cli"]


def test_run_status(tmp_path: Path) -> None:
    run_dir = tmp_path / "r"
    assert run_status(run_dir) == "missing"
    run_dir.mkdir()
    assert run_status(run_dir) == "partial"
    (run_dir / "summary.json").write_text('{"status": "compl')  # being written
    assert run_status(run_dir) == "partial"
    (run_dir / "summary.json").write_text('{"status": "complete"}')
    assert run_status(run_dir) == "complete"


FAKE_C2 = textwrap.dedent(
    """
    import argparse, json, os, sys
    from pathlib import Path

    parser = argparse.ArgumentParser()
    run = parser.add_subparsers(dest="command").add_parser("run")
    for flag in ("--env", "--method", "--profile", "--out"):
        run.add_argument(flag)
    run.add_argument("--seed", type=int)
    run.add_argument("--resume", action="store_true")
    run.add_argument("--no-progress", action="store_true")
    run.add_argument("--override", action="append", default=[])
    args = parser.parse_args()
    out = Path(args.out)
    with open(out / "attempts.jsonl", "a") as f:
        threads = [os.environ.get("OMP_NUM_THREADS"), os.environ.get("MKL_NUM_THREADS")]
        f.write(json.dumps({"argv": sys.argv[1:], "threads": threads}) + "\\n")
    if args.method == os.environ.get("FAKE_FAIL"):
        print("exploding on purpose", file=sys.stderr)
        sys.exit(3)
    config = {"env_id": args.env, "method": args.method, "seed": args.seed, "profile": args.profile}
    (out / "config.json").write_text(json.dumps(config))
    line = {"iteration": 0, "morph": {"a": 1.0}, "eval_return": 1.0 + args.seed, "env_steps": 10}
    (out / "designs.jsonl").write_text(json.dumps(line) + "\\n")
    (out / "summary.json").write_text(json.dumps({"status": "complete"}))
    print("fake run done")
    """
)


def _attempts(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "attempts.jsonl").read_text().splitlines()]


def test_runner_skips_complete_resumes_partial_and_reports_failures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fake = tmp_path / "fake_c2.py"
    fake.write_text(FAKE_C2)
    monkeypatch.setenv("FAKE_FAIL", "boom")
    monkeypatch.setenv("OMP_NUM_THREADS", "8")
    exp = Experiment(
        name="fake", profile="smoke", envs=(HC,), methods=("c2", "boom"), seeds=(0, 1),
        overrides={"episode_length": 50},
    )  # fmt: skip
    out = tmp_path / "sweep"
    base = [sys.executable, str(fake)]
    messages: list[str] = []
    results = run_experiment(exp, out, workers=2, base_command=base, echo=messages.append)
    assert sorted((r.spec.label, r.returncode) for r in results) == [
        (f"{HC}/boom/seed0", 3), (f"{HC}/boom/seed1", 3), (f"{HC}/c2/seed0", 0), (f"{HC}/c2/seed1", 0),
    ]  # fmt: skip
    assert "0 complete (skipped), 0 to resume, 4 to start" in messages[0]
    assert any("FAILED (exit 3" in m for m in messages)
    c2_dir = run_dir_for(out, HC, "c2", 0)
    (attempt,) = _attempts(c2_dir)
    assert attempt["threads"] == ["1", "1"]
    assert attempt["argv"][-4:] == ["--resume", "--no-progress", "--override", "episode_length=50"]
    boom_log = (run_dir_for(out, HC, "boom", 1) / LOG_NAME).read_text()
    assert "exploding on purpose" in boom_log and "exit status 3" in boom_log
    assert json.loads((out / EXPERIMENT_JSON).read_text())["methods"] == ["c2", "boom"]

    # Rerun: complete runs are skipped, failed (partial) ones are tried again.
    (c2_dir / "summary.json").unlink()  # c2/seed0 now looks interrupted
    results = run_experiment(exp, out, workers=2, base_command=base, echo=messages.append)
    assert sorted(r.spec.label for r in results) == [
        f"{HC}/boom/seed0",
        f"{HC}/boom/seed1",
        f"{HC}/c2/seed0",
    ]
    assert len(_attempts(run_dir_for(out, HC, "c2", 1))) == 1
    assert len(_attempts(c2_dir)) == 2 and run_status(c2_dir) == "complete"
    assert (c2_dir / LOG_NAME).read_text().count("=== exit status 0") == 2


def test_cli_run_exit_status(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = tmp_path / "fake_c2.py"
    fake.write_text(FAKE_C2)
    monkeypatch.setattr(
        "c2algos.leaderboard.runner.default_base_command", lambda: [sys.executable, str(fake)]
    )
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


def test_ray_launcher_needs_ray() -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        with pytest.raises(RuntimeError, match="ray"):
            run_ray([RunSpec(HC, "c2", 0, "smoke", Path("x"))])
    else:
        pytest.skip("ray is installed: covered by test_ray_launcher_runs_the_sweep")


def test_ray_launcher_runs_the_sweep(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ray = pytest.importorskip("ray")
    fake = tmp_path / "fake_c2.py"
    fake.write_text(FAKE_C2)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        exp = Experiment(name="r", profile="smoke", envs=(HC,), methods=("c2",), seeds=(0, 1))
        results = run_experiment(
            exp, tmp_path / "sweep", launcher="ray", base_command=[sys.executable, str(fake)]
        )
    finally:
        ray.shutdown()
    assert sorted(r.returncode for r in results) == [0, 0]


def test_bench_parser_plugs_into_a_parent_cli() -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="c2")
    bench_cli.add_bench_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["bench", "run", "e.toml", "--out", "o", "--launcher", "ray"])
    assert (args.func, args.launcher, args.workers) == (bench_cli._cmd_run, "ray", None)
    args = parser.parse_args(["bench", "report", "o", "--gait-episodes", "0"])
    assert (args.func, args.gait_episodes) == (bench_cli._cmd_report, 0)


# ----------------------------------------------------------------------------- report
def test_table_columns() -> None:
    assert table_columns(0) == []
    assert table_columns(1) == [1]
    assert table_columns(3) == [2, 3]
    assert table_columns(20) == list(PAPER_ITERATIONS)


def test_load_run_stops_at_a_truncated_line(sweep: Path) -> None:
    run = load_run(run_dir_for(sweep, HC, "random", 2))
    assert run is not None and run.returns.tolist() == [5.0] and not run.complete
    assert load_run(sweep / "runs") is None  # no config.json


def test_report_statistics(sweep: Path) -> None:
    report = build_report(sweep)
    env = report.envs[HC]
    assert env.columns == [2, 4]
    c2, rnd = env.methods["c2"], env.methods["random"]
    assert (c2.cells[2].mean, c2.cells[2].std, c2.cells[2].n) == (3.0, 1.0, 3)
    assert c2.cells[4].mean == 6.0 and c2.cells[4].std == pytest.approx(math.sqrt(7.0))
    assert c2.seed_means == {0: 2.5, 1: 3.5, 2: 5.25}
    assert c2.mean == pytest.approx(3.75)
    assert c2.std == pytest.approx(statistics.stdev([2.5, 3.5, 5.25]))
    assert c2.iqm.point == pytest.approx(3.75)  # 3 seeds: int(0.25 * 3) = 0 cut, IQM = mean
    assert rnd.partial_seeds == [2] and rnd.n_seeds == 3  # seed 3 has no iteration yet
    assert rnd.seed_means == {0: 0.5, 1: 1.0, 2: 5.0}
    assert (rnd.cells[1].n, rnd.cells[2].n) == (3, 2)
    (comparison,) = env.comparisons
    expected = sps.ttest_ind([2.5, 3.5, 5.25], [0.5, 1.0, 5.0], equal_var=False).pvalue
    assert (comparison.a, comparison.b) == ("c2", "random")
    assert comparison.p_value == pytest.approx(expected)
    assert comparison.paper_p_value == PAPER_P_VALUES[HC][("c2", "random")]
    assert env.ordering == ["c2", "random"]
    assert "appears at our budget" in env.ordering_sentence
    assert [r.seed for r in env.empty_runs] == [3]
    assert report.missing == [f"{HC}/c2/seed3"]


def test_ordering_sentence() -> None:
    assert "does **not** appear" in ordering_sentence(
        HC, {"c2": 1.0, "random": 2.0, "c2_single": 9.0}
    )
    assert "random (2.00) > c2 (1.00)" in ordering_sentence(HC, {"c2": 1.0, "random": 2.0})
    assert "appears" in ordering_sentence(HC, {"c2": 3.0, "coadapt_tb": 2.0, "random": 1.0})
    assert "no ordering" in ordering_sentence(HC, {"c2": 3.0, "c2_single": 2.0})
    assert "no results" in ordering_sentence("Other-v0", {"c2": 3.0, "random": 2.0})


def test_report_files_and_plots(sweep: Path) -> None:
    for seed in (0, 1):
        write_run(sweep, HC, "c2_single", seed, [0.5, 0.7, 0.9])
        names = ("body_length", "front_leg_length", "rear_leg_length")
        write_run(sweep, QUAD, "c2", seed, [1.0, 2.0, 2.5], names=names)
    write_report(sweep, gait_episodes=1)
    md = (sweep / "LEADERBOARD.md").read_text()
    assert "# Leaderboard: synthetic" in md
    assert "random (partial: seeds [2])" in md
    assert "Started, no design iteration yet: random/seed3" in md
    assert "3.00 ± 1.00" in md and "6.00 ± 2.65" in md  # c2 #2 and #4
    assert "0.50 ± 0.00 (n=2)" not in md and "(n=2)" in md  # random #2 reached by 2 of 3 seeds
    assert "Welch" in md and "per-seed means" in md
    assert "The paper's table" in md and "7144.15 ± 227.66" in md and "300" in md
    assert "profile `smoke`: 4 design iterations" in md
    assert "per complete run 743 env steps and 0.1 min" in md  # (5 x 800 + 2 x 600) / 7 steps
    assert f"failed at start-up: see its bench.log): {HC}/c2/seed3." in md
    results = json.loads((sweep / "results.json").read_text())
    assert results["envs"][HC]["methods"]["c2"]["mean"] == pytest.approx(3.75)
    assert results["envs"][HC]["comparisons"][0]["a"] == "c2"
    statuses = {(r["method"], r["seed"]): r["status"] for r in results["runs"] if r["env_id"] == HC}
    assert statuses[("random", 2)] == "partial" and statuses[("c2", 0)] == "complete"
    with open(sweep / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    cell = next(
        r for r in rows if r["source"] == "ours" and r["method"] == "c2" and r["statistic"] == "#4"
    )
    assert float(cell["value"]) == 6.0 and int(cell["n_seeds"]) == 3
    assert any(r["source"] == "paper" and r["env_id"] == QUAD for r in rows)
    plots = {p.name for p in (sweep / "plots").iterdir()}
    assert {f"returns_{HC}.png", f"designs_{HC}.png", f"ablation_networks_{HC}.png"} <= plots
    assert f"designs_{QUAD}.png" in plots and f"ablation_population_{HC}.png" not in plots
    assert not any(p.startswith("gaits") for p in plots)  # no best_individual.zip
    assert f"(plots/returns_{HC}.png)" in md


def test_gait_comparison_with_a_saved_policy(tmp_path: Path) -> None:
    gymnasium = pytest.importorskip("gymnasium")
    pytest.importorskip("c2envs.quadruped")
    from stable_baselines3 import TD3

    from c2algos.leaderboard.plots import plot_gaits

    run_dir = write_run(
        tmp_path, QUAD, "c2", 0, [1.0, 2.0], names=("front_leg_length", "rear_leg_length")
    )
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["best"]["morph"] = {"front_leg_length": 0.8, "rear_leg_length": 1.2}
    (run_dir / "summary.json").write_text(json.dumps(summary))
    env = gymnasium.make(QUAD)
    TD3("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, device="cpu").save(
        run_dir / "best_individual.zip"
    )
    env.close()
    path = plot_gaits([load_run(run_dir)], episodes=1, path=tmp_path / "gaits.png", max_steps=15)
    numbers = json.loads(path.with_suffix(".json").read_text())["c2"]
    assert set(numbers) == {"default", "optimised"}
    assert {"trained", "walk", "trot", "pace", "bound"} <= set(numbers["default"])
    assert all(len(v) == 1 and len(v[0]) == 2 for v in numbers["optimised"].values())
    assert path.is_file()


# ----------------------------------------------------------------------------- end to end
def _c2(out: Path, *args: str) -> subprocess.CompletedProcess:
    """``python -m c2algos.cli ARGS`` run in ``out`` (stray files such as MUJOCO_LOG.TXT land
    there, not in the repository), the repository on the path for the uninstalled package."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    }
    cmd = [sys.executable, "-m", "c2algos.cli", *args]
    return subprocess.run(cmd, cwd=out, env=env, capture_output=True, text=True, timeout=1800)


@pytest.fixture(scope="module")
def smoke_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("smoke_sweep")
    proc = _c2(
        out, "bench", "run", str(EXPERIMENTS / "smoke.toml"), "--out", str(out), "--workers", "2"
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.mark.slow
def test_smoke_sweep_end_to_end(smoke_sweep: Path) -> None:
    proc = _c2(smoke_sweep, "bench", "report", str(smoke_sweep))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    md = (smoke_sweep / "LEADERBOARD.md").read_text()
    assert f"## {HC}" in md and "4 complete, 0 partial" in md
    results = json.loads((smoke_sweep / "results.json").read_text())
    assert [(r["method"], r["seed"], r["status"]) for r in results["runs"]] == [
        ("c2", 0, "complete"), ("c2", 1, "complete"), ("random", 0, "complete"), ("random", 1, "complete"),
    ]  # fmt: skip
    methods = results["envs"][HC]["methods"]
    assert methods["c2"]["n_seeds"] == methods["random"]["n_seeds"] == 2
    iterations = {r["design_iterations"] for r in results["runs"]}
    assert len(iterations) == 1 and results["envs"][HC]["columns"] == table_columns(
        iterations.pop()
    )
    assert results["envs"][HC]["comparisons"][0]["p_value"] is not None
    assert (smoke_sweep / "plots" / f"returns_{HC}.png").is_file()


@pytest.mark.slow
def test_interrupted_sweep_redoes_only_the_missing_run(smoke_sweep: Path) -> None:
    import shutil

    runs = {(m, s): run_dir_for(smoke_sweep, HC, m, s) for m in ("c2", "random") for s in (0, 1)}
    mtimes = {key: (d / "summary.json").stat().st_mtime_ns for key, d in runs.items()}
    shutil.rmtree(runs[("random", 1)])
    proc = _c2(
        smoke_sweep, "bench", "run", str(EXPERIMENTS / "smoke.toml"), "--out", str(smoke_sweep)
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "3 complete (skipped), 0 to resume, 1 to start" in proc.stdout
    assert run_status(runs[("random", 1)]) == "complete"
    for key, run_dir in runs.items():
        if key != ("random", 1):
            assert (run_dir / "summary.json").stat().st_mtime_ns == mtimes[key]
            assert (run_dir / LOG_NAME).read_text().count("=== exit status") == 1
