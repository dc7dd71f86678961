"""``c2 bench report`` counts only consistent runs: each test damages a copy of one real run
(a ``c2 run`` in its sweep, :mod:`tiny_run`) so that its files read but disagree, and the
report must list that kind of problem with the run's path, leave the run out of every
statistic, and fail under ``--strict``."""

from __future__ import annotations

import csv
import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from tiny_run import make_tiny_sweep

from c2bench.leaderboard import cli as bench_cli
from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.consistency import KINDS
from c2bench.leaderboard.experiment import EXPERIMENT_JSON
from c2bench.rundir import RunDirectory


@pytest.fixture(scope="module")
def made_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("consistency")
    make_tiny_sweep(root)
    return root


@pytest.fixture
def sweep(made_sweep: Path, tmp_path: Path) -> tuple[Path, RunDirectory]:
    """A copy of the made sweep, to damage, and its one run."""
    root = shutil.copytree(made_sweep, tmp_path / "sweep")
    (run_dir,) = (root / "runs").glob("*/*/seed*")
    return root, RunDirectory(run_dir)


# ----------------------------------------------------------------------------- damage
def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _write_lines(path: Path, records: list[dict]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def _edit_record(index: int, edit: Callable[[dict], None]) -> Callable[[RunDirectory], None]:
    def damage(run: RunDirectory) -> None:
        records = _lines(run.designs)
        edit(records[index])
        _write_lines(run.designs, records)

    return damage


def _edit_json(name: str, edit: Callable[[dict], None]) -> Callable[[RunDirectory], None]:
    def damage(run: RunDirectory) -> None:
        path = run.root / name
        values = json.loads(path.read_text())
        edit(values)
        path.write_text(json.dumps(values))

    return damage


def _edit_rows(edit: Callable[[list[list[str]]], list[list[str]]]) -> Callable:
    def damage(run: RunDirectory) -> None:
        with run.episodes.open(newline="") as f:
            header, *rows = list(csv.reader(f))
        with run.episodes.open("w", newline="") as f:
            csv.writer(f).writerows([header, *edit(rows)])

    return damage


def _edit_experiment(edit: Callable[[dict], None]) -> Callable[[RunDirectory], None]:
    def damage(run: RunDirectory) -> None:
        path = run.root.parents[3] / EXPERIMENT_JSON  # ROOT/runs/ENV/METHOD/seedS
        values = json.loads(path.read_text())
        edit(values)
        path.write_text(json.dumps(values))

    return damage


def _drop_last_design(run: RunDirectory) -> None:
    _write_lines(run.designs, _lines(run.designs)[:-1])


def _extra_design(run: RunDirectory) -> None:
    records = _lines(run.designs)
    _write_lines(run.designs, [*records, {**records[-1], "iteration": len(records)}])


def _set(key: str, value) -> Callable[[dict], None]:
    return lambda values: values.update({key: value})


def _rename_coordinate(record: dict) -> None:
    first = next(iter(record["morph"]))
    record["morph"]["thigh_of_another_robot"] = record["morph"].pop(first)


def _worse_best(summary: dict) -> None:
    summary["best"]["iteration"] = (summary["best"]["iteration"] + 1) % 3


def _first_value(value: float) -> Callable[[dict], None]:
    return lambda record: record["morph"].update({next(iter(record["morph"])): value})


def _nudge_return(rows: list[list[str]]) -> list[list[str]]:
    first = list(rows[0])
    first[2] = repr(float(first[2]) + 1.0)  # the "return" column
    return [first, *rows[1:]]


def _nudge_design(record: dict) -> None:
    name, value = next(iter(record["morph"].items()))
    record["morph"][name] = 1.0 if value != 1.0 else 1.01  # inside every env's bounds


def _replace_policy(run: RunDirectory) -> None:
    (run.policies / "iteration-001.zip").write_bytes(
        (run.policies / "iteration-000.zip").read_bytes()
    )


# (kind, damage, the file the problem names): each a run whose files all still parse.
CASES = {
    "complete, last iteration missing": ("truncated-designs", _drop_last_design, "designs.jsonl"),
    "episodes.csv cut short": ("truncated-episodes", _edit_rows(lambda r: r[:-1]), "episodes.csv"),
    "an iteration's episode missing": (
        "truncated-episodes", _edit_rows(lambda r: r[:1] + r[2:]), "episodes.csv",
    ),
    "a record's episode count": (
        "truncated-episodes", _edit_record(1, _set("episodes", 7)), "episodes.csv",
    ),
    "an episode repeated": ("episode-order", _edit_rows(lambda r: [r[0], *r]), "episodes.csv"),
    "config names another env": (
        "misplaced", _edit_json("config.json", _set("env_id", "C2Ant-v0")), "config.json",
    ),
    "config names another method": (
        "misplaced", _edit_json("config.json", _set("method", "random")), "config.json",
    ),
    "config names another seed": (
        "misplaced", _edit_json("config.json", _set("seed", 1)), "config.json",
    ),
    "design beyond design_iterations": ("extra-iteration", _extra_design, "designs.jsonl"),
    "episode row beyond design_iterations": (
        "extra-iteration",
        _edit_rows(lambda r: [*r, ["3", *r[-1][1:]]]),
        "episodes.csv",
    ),
    "unknown coordinate names": (
        "unknown-coordinates", _edit_record(1, _rename_coordinate), "designs.jsonl",
    ),
    "a design outside the bounds": (
        "out-of-bounds", _edit_record(0, _first_value(7.5)), "designs.jsonl",
    ),
    "summary names another env": (
        "summary-differs", _edit_json("summary.json", _set("env_id", "C2Ant-v0")), "summary.json",
    ),
    "summary's best is not the best": (
        "best-differs", _edit_json("summary.json", _worse_best), "summary.json",
    ),
    "env_steps off by one": (
        "steps-differ", _edit_record(1, lambda r: r.update(env_steps=r["env_steps"] + 1)),
        "designs.jsonl",
    ),
    "eval_return not the mean": (
        "eval-differs",
        _edit_record(0, lambda r: r.update(eval_returns=[x - 1.0 for x in r["eval_returns"]])),
        "designs.jsonl",
    ),
    "eval seeds of another seed": (
        "eval-differs", _edit_record(2, lambda r: r.update(eval_seeds=[1, 2])), "designs.jsonl",
    ),
    "a seed the experiment does not plan": (
        "not-in-experiment", _edit_experiment(_set("seeds", [1, 2])), "config.json",
    ),
    "a method the experiment does not plan": (
        "not-in-experiment", _edit_experiment(_set("methods", ["random"])), "config.json",
    ),
    "another episode_length than the experiment's": (
        "settings-differ",
        _edit_experiment(lambda e: e["overrides"].update(episode_length=31)),
        "config.json",
    ),
    "another profile than the experiment's": (
        "settings-differ", _edit_experiment(_set("profile", "quick")), "config.json",
    ),
    "a return in episodes.csv": ("tampered", _edit_rows(_nudge_return), "episodes.csv"),
    "an in-bounds design value": ("tampered", _edit_record(0, _nudge_design), "designs.jsonl"),
    "a surrogate value": (
        "tampered", _edit_record(1, lambda r: r.update(surrogate=r["surrogate"] + 1.0)),
        "designs.jsonl",
    ),
    "a policy replaced": ("tampered", _replace_policy, "policies/iteration-001.zip"),
    "an env id that is not registered": (
        "unknown-env", _edit_json("config.json", _set("env_id", "Nonesuch-v0")), "config.json",
    ),
}  # fmt: skip


def test_the_real_run_is_consistent(sweep: tuple[Path, RunDirectory], capsys) -> None:
    root, run = sweep
    report = build_report(root)
    assert report.problems == [] and [r.run_dir for r in report.runs] == [run.root]
    assert bench_cli.main(["bench", "report", str(root), "--no-plots", "--strict"]) == 0
    assert "1 runs (0 partial), 0 problem(s)" in capsys.readouterr().out


def test_every_kind_has_a_case() -> None:
    assert {kind for kind, _, _ in CASES.values()} == set(KINDS)


@pytest.mark.parametrize("case", list(CASES))
def test_an_inconsistent_run_is_a_problem_and_counts_nowhere(
    case: str, sweep: tuple[Path, RunDirectory], capsys: pytest.CaptureFixture
) -> None:
    root, run = sweep
    kind, damage, file_name = CASES[case]
    damage(run)
    report = build_report(root)
    found = [p for p in report.problems if p.kind == kind]
    assert found, [p.text(root) for p in report.problems]
    assert found[0].path == run.root / file_name  # the run's path, the file that shows it
    assert report.runs == []  # left out of every statistic
    assert all(not table.methods for table in report.tables)
    code = bench_cli.main(["bench", "report", str(root), "--no-plots", "--strict"])
    err = capsys.readouterr().err
    assert code == 1
    assert f"error: [{kind}] {run.root.relative_to(root).as_posix()}/{file_name}" in err
    assert not (root / "LEADERBOARD.md").exists()
    assert bench_cli.main(["bench", "report", str(root), "--no-plots"]) == 0
    md = (root / "LEADERBOARD.md").read_text()
    assert "## Problems" in md and f"[{kind}] {run.root.relative_to(root).as_posix()}" in md


def test_a_crafted_env_id_is_not_imported_by_the_report(
    sweep: tuple[Path, RunDirectory], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root, run = sweep
    marker = tmp_path / "pwned"
    (tmp_path / "c2_crafted_board.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "c2_crafted_board", raising=False)
    _edit_json("config.json", _set("env_id", "c2_crafted_board:C2HalfCheetah-v0"))(run)
    report = build_report(root)
    kinds = {p.kind for p in report.problems}
    assert "unknown-env" in kinds and report.runs == []
    assert not marker.exists() and "c2_crafted_board" not in sys.modules


def test_a_partial_run_is_consistent_so_far(sweep: tuple[Path, RunDirectory]) -> None:
    # Killed during iteration 2: its design record not yet written, its episode row written.
    root, run = sweep
    run.summary.unlink()
    _drop_last_design(run)
    report = build_report(root)
    assert report.problems == [] and len(report.runs) == 1 and not report.runs[0].complete


def test_outside_a_sweep_only_the_folder_parts_laid_out_as_env_method_seed_count(
    made_sweep: Path, tmp_path: Path
) -> None:
    (run_dir,) = (made_sweep / "runs").glob("*/*/seed*")
    for place in ("mine/seed0", "C2HalfCheetah-v0/c2/seed0", "any/c2/seed0", "hc-c2-0"):
        shutil.copytree(run_dir, tmp_path / "ok" / place)
    report = build_report(tmp_path / "ok")
    assert [p.kind for p in report.problems] == ["duplicate"] * 4  # the same run four times
    for place in ("C2Ant-v0/c2/seed0", "C2HalfCheetah-v0/random/seed0", "mine/seed1"):
        shutil.copytree(run_dir, tmp_path / "bad" / place)
    report = build_report(tmp_path / "bad")
    assert sorted(p.path.parent.relative_to(tmp_path / "bad").as_posix()
                  for p in report.problems if p.kind == "misplaced") == [
        "C2Ant-v0/c2/seed0", "C2HalfCheetah-v0/random/seed0", "mine/seed1"
    ]  # fmt: skip


def test_a_key_the_run_predates_is_not_held_against_it(sweep: tuple[Path, RunDirectory]) -> None:
    # An experiment file updated after the run may set a key that the run's code lacked: the
    # run's config.json says nothing of it, so nothing disagrees (a legacy value would).
    root, run = sweep
    _edit_json("config.json", lambda c: c.pop("beta_rule"))(run)
    _edit_experiment(lambda e: e["overrides"].update(beta_rule="paper"))(run)
    report = build_report(root)
    assert report.problems == [] and len(report.runs) == 1


def test_a_run_without_integrity_hashes_is_read_as_before(sweep: tuple[Path, RunDirectory]) -> None:
    root, run = sweep
    _edit_json("summary.json", lambda summary: summary.pop("integrity"))(run)
    _edit_rows(_nudge_return)(run)  # undetectable without the hashes, as before they existed
    report = build_report(root)
    assert report.problems == [] and len(report.runs) == 1
