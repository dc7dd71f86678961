"""`c2 bench run --dry-run`: how far a sweep is and how long the rest takes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from c2algos.codesign.records import DesignRecord, SummaryRecord
from c2bench.leaderboard import cli as bench_cli
from c2bench.leaderboard.experiment import parse_experiment, run_dir_for
from c2bench.leaderboard.sweep_status import describe_status, seconds_left, sweep_status
from c2bench.rundir import RunDirectory, tree_snapshot

HC, ANT = "C2HalfCheetah-v0", "C2Ant-v0"
EXPERIMENT = {
    "name": "x",
    "profile": "smoke",
    "envs": [HC, ANT],
    "methods": ["c2", "random"],
    "seeds": 2,
}


def write_run(out: Path, env: str, method: str, seed: int, seconds: list[float], complete: bool):
    directory = RunDirectory(run_dir_for(out, "", env, method, seed))
    directory.root.mkdir(parents=True)
    directory.write_config({"env_id": env, "method": method, "seed": seed})
    for i, s in enumerate(seconds):
        directory.append_design(
            DesignRecord.from_row(
                {
                    "iteration": i,
                    "morph": {"a": 1.0},
                    "source": "x",
                    "eval_return": 0.0,
                    "wall_time_s": s,
                }
            )
        )
    if complete:
        directory.write_summary(SummaryRecord.from_row({"status": "complete"}))


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    out = tmp_path / "sweep"
    # Initial iterations cost more than later ones: the estimate must not average them.
    write_run(out, HC, "c2", 0, [300, 300, 60, 60], complete=True)
    write_run(out, HC, "c2", 1, [100, 500], complete=False)  # 2 of 4 iterations done
    write_run(out, HC, "random", 0, [200, 200, 40, 40], complete=True)
    return out


def test_a_run_left_at_an_iteration_needs_the_complete_runs_time_from_there(sweep: Path):
    exp = parse_experiment(EXPERIMENT, check_names=False)
    runs = sweep_status(exp, sweep)
    status = {r.spec.label: (r.status, r.done) for r in runs}
    assert status[f"{HC}/c2/seed1"] == ("partial", 2)
    assert status[f"{ANT}/c2/seed0"] == ("missing", 0)
    left = seconds_left(runs)
    assert left[f"{HC}/c2/seed0"] == 0.0
    assert left[f"{HC}/c2/seed1"] == 120.0  # c2 seed 0's iterations 2-3, not half its 720 s
    assert left[f"{HC}/random/seed1"] == 480.0  # its own method's pace
    # No complete run on the Ant: the complete runs of its profile (on the HalfCheetah) time it.
    assert left[f"{ANT}/c2/seed0"] == 600.0  # the mean of c2's 720 s and random's 480 s
    lines = describe_status(runs, workers=2)
    assert f"  {HC}/c2/seed1: partial, 2 iterations done; about 2 min left" in lines
    assert f"  {ANT}/random/seed1: not started; about 10 min left" in lines
    (RunDirectory(run_dir_for(sweep, "", HC, "random", 0)).designs).write_text("{not json\n")
    damaged = describe_status(sweep_status(exp, sweep))
    assert f"  {HC}/random/seed0: complete (designs.jsonl unreadable)" in damaged
    assert f"  {HC}/random/seed1: not started; about 12 min left" in damaged  # c2's pace now
    assert lines[-1] == (  # 120 + 480 + 4 x 600 s
        "8 runs: 2 complete, 1 partial, 5 not started; left: about 0.8 run-hours "
        "(about 0.4 h with 2 workers)"
    )


def test_runs_no_complete_run_can_time_are_unknown_never_zero(tmp_path: Path):
    out = tmp_path / "sweep"
    groups = {
        "a": {"profile": "smoke", "envs": [HC], "methods": ["c2"], "seeds": 1},
        "b": {"profile": "quick", "envs": [ANT], "methods": ["c2"], "seeds": 1},
    }
    exp = parse_experiment({"name": "x", "groups": groups}, check_names=False)
    # A fresh sweep: nothing to time anything by; the total says so instead of 0.0.
    lines = describe_status(sweep_status(exp, out), workers=2)
    assert lines[-1] == (
        "2 runs: 0 complete, 0 partial, 2 not started; left: unknown: no complete run of their "
        "env or profile times the 2 runs left yet (the estimate follows the first complete run; "
        "--timed-by DIR times them by another sweep's, e.g. a committed one)"
    )
    assert "0.0" not in "\n".join(lines)
    # One complete smoke run on the HalfCheetah: the quick run on the Ant is still untimed.
    directory = RunDirectory(run_dir_for(out, "a", HC, "c2", 0))
    directory.root.mkdir(parents=True)
    directory.write_config({"env_id": HC, "method": "c2", "seed": 0})
    directory.append_design(
        DesignRecord.from_row(
            {
                "iteration": 0,
                "morph": {"a": 1.0},
                "source": "x",
                "eval_return": 0.0,
                "wall_time_s": 1800,
            }
        )
    )
    directory.write_summary(SummaryRecord.from_row({"status": "complete"}))
    exp2 = parse_experiment(
        {"name": "x", "groups": {**groups, "c": {**groups["a"], "seeds": [1]}}}, check_names=False
    )
    lines = describe_status(sweep_status(exp2, out))
    assert f"  b/{ANT}/c2/seed0: not started; time unknown" in lines
    assert lines[-1] == (
        "3 runs: 1 complete, 0 partial, 2 not started; left: at least about 0.5 run-hours, "
        "and 1 runs not timed: no complete run of their env or profile"
    )


def test_a_method_without_complete_runs_takes_its_envs_pace(tmp_path: Path):
    out = tmp_path / "sweep"
    write_run(out, HC, "c2", 0, [300, 60], complete=True)
    write_run(out, HC, "random", 0, [100, 20], complete=True)
    exp = parse_experiment(
        {**EXPERIMENT, "envs": [HC], "methods": ["c2", "random", "coadapt_tb"]}, check_names=False
    )
    left = seconds_left(sweep_status(exp, out))
    assert left[f"{HC}/coadapt_tb/seed0"] == 240.0  # the mean of c2's 360 s and random's 120 s
    # A selection is timed by the whole sweep's complete runs.
    selected = sweep_status(exp, out, methods=["coadapt_tb"])
    assert seconds_left(selected)[f"{HC}/coadapt_tb/seed0"] is None
    assert seconds_left(selected, sweep_status(exp, out))[f"{HC}/coadapt_tb/seed0"] == 240.0


def test_dry_run_starts_nothing_and_writes_nothing(sweep: Path, tmp_path: Path, capsys):
    toml = tmp_path / "e.toml"
    toml.write_text(
        f'name = "x"\nprofile = "smoke"\nenvs = ["{HC}"]\nmethods = ["c2", "random"]\nseeds = 2\n'
    )
    before = tree_snapshot(sweep)
    argv = [
        "bench",
        "run",
        str(toml),
        "--out",
        str(sweep),
        "--dry-run",
        "--workers",
        "2",
        "--order",
        "seed",
    ]
    assert bench_cli.main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert tree_snapshot(sweep) == before  # no experiment.json, no run directory, no lock file
    assert out[1:4] == [
        f"  {HC}/c2/seed0: complete (4 iterations, 12 min)",
        f"  {HC}/random/seed0: complete (4 iterations, 8 min)",
        f"  {HC}/c2/seed1: partial, 2 iterations done; about 2 min left",
    ]
    assert math.isclose(float(out[-1].split("about ")[1].split(" ")[0]), 0.2)
    assert bench_cli.main([*argv, "--seed", "7"]) == 2  # a seed outside the sweep
    assert "seed(s) [7] not in the sweep" in capsys.readouterr().err


def test_one_finished_iteration_is_singular(sweep: Path):
    write_run(sweep, HC, "random", 1, [100], complete=False)
    lines = describe_status(sweep_status(parse_experiment(EXPERIMENT, check_names=False), sweep))
    assert (
        f"  {HC}/random/seed1: partial, 1 iteration done; about 5 min left" in lines
    )  # 200 + 40 + 40 s


def test_dry_run_timed_by_another_sweep(sweep: Path, tmp_path: Path, capsys):
    toml = tmp_path / "e.toml"
    toml.write_text(
        f'name = "x"\nprofile = "smoke"\nenvs = ["{HC}"]\nmethods = ["c2", "random"]\nseeds = 2\n'
    )
    fresh = tmp_path / "fresh"
    argv = ["bench", "run", str(toml), "--out", str(fresh), "--dry-run", "--workers", "1"]
    assert bench_cli.main(argv) == 0
    assert "left: unknown" in capsys.readouterr().out
    assert bench_cli.main([*argv, "--timed-by", str(sweep)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert f"  {HC}/c2/seed0: not started; about 12 min left" in out  # c2's 720 s there
    assert out[-1] == (  # 2 x 720 + 2 x 480 s
        "4 runs: 0 complete, 0 partial, 4 not started; left: about 0.7 run-hours"
    )
    assert not fresh.exists()
    assert bench_cli.main([*argv, "--timed-by", str(tmp_path / "nope")]) == 2
    assert "--timed-by" in capsys.readouterr().err
