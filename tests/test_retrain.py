"""``c2 bench retrain``: each run's chosen design retrained from scratch on one schedule, the
robot's references beside it, resumable, the run's own records untouched, and its report table."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from tiny_run import make_tiny_sweep

from c2bench.cli import main as c2_main
from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.report import write_report
from c2bench.leaderboard.retrain import (
    RETRAIN_JSON,
    reference_file,
    retrain_config,
    retrain_results,
)
from c2bench.rundir import tree_snapshot

HC = "C2HalfCheetah-v0"
# A tiny schedule in place of the profile's: a few hundred steps per design.
TINY = {
    "episode_length": 30,
    "initial_episodes": 2,
    "ind_updates_per_episode": 5,
    "batch_size": 16,
    "net_arch": [16, 16],
    "eval_episodes": 2,
}
FLAGS = [f"--override={k}={json.dumps(v)}" for k, v in TINY.items()]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_tiny_sweep(tmp_path_factory.mktemp("retrain") / "sweep")


def test_one_schedule_for_every_method_plain_td3_from_scratch():
    official = retrain_config(HC, "tenth", [1.0] * 6, 0)
    assert official.method == "c2_no_copy"  # a TD3 individual from random weights
    assert (official.pop_updates_per_episode, official.pop_warmup_episodes) == (0, 0)
    assert official.ind_pop_mix == 0.0 and official.design_iterations == 1
    # the profile's initial-design budget and networks, not the run's method's settings
    assert (official.initial_episodes, official.net_arch) == (30, [128, 128])
    assert (official.policy_delay, official.grad_clamp) == (1, None)
    assert official.initial_designs == [[1.0] * 6]


def test_retrain_records_the_chosen_design_and_references_and_resumes(tiny: Path, tmp_path):
    root = tmp_path / "sweep"
    shutil.copytree(tiny.parents[3], root)
    run_dir = root / tiny.relative_to(tiny.parents[3])
    before = tree_snapshot(run_dir)
    assert c2_main(["bench", "retrain", str(root), "--random-designs", "2", *FLAGS]) == 0
    after = tree_snapshot(run_dir)
    assert set(after) - set(before) == {RETRAIN_JSON}  # nothing else written there
    assert all(after[k] == v for k, v in before.items())  # the run's own records untouched
    designs = [json.loads(line) for line in (run_dir / "designs.jsonl").read_text().splitlines()]
    later = [d for d in designs if d["source"] != "initial"]
    best = max(later, key=lambda d: d["eval_return"])
    (entry,) = json.loads((run_dir / RETRAIN_JSON).read_text())["entries"]
    assert entry["design"] == "chosen" and entry["iteration"] == best["iteration"]
    assert entry["morph"] == best["morph"] and entry["run_eval_return"] == best["eval_return"]
    assert entry["train_seed"] == 0 and len(entry["eval_returns"]) == 2
    assert entry["schedule"]["initial_episodes"] == 2 and entry["env_steps"] == 60
    assert entry["eval_return"] == pytest.approx(np.mean(entry["eval_returns"]))
    refs = json.loads(reference_file(root, HC).read_text())["entries"]
    assert [e["design"] for e in refs] == ["default", "random-0", "random-1"]
    assert list(refs[0]["morph"].values()) == [1.0] * 6  # the stock HalfCheetah
    for e in refs[1:]:
        assert all(0.5 <= v <= 1.5 for v in e["morph"].values())
    assert refs[1]["morph"] != refs[2]["morph"]
    # Resumable: nothing left to do, nothing rewritten; a lost entry is all that reruns.
    snapshot = tree_snapshot(root)
    assert retrain_results(root, n_random=2, overrides=TINY, log=lambda s: None) == 0
    assert tree_snapshot(root) == snapshot
    path = reference_file(root, HC)
    path.write_text(json.dumps({"entries": refs[:2]}))
    assert retrain_results(root, n_random=2, overrides=TINY, log=lambda s: None) == 1
    again = json.loads(path.read_text())["entries"]
    assert again[2]["morph"] == refs[2]["morph"]  # the same seeded random design
    # Another schedule is refused, not mixed in.
    with pytest.raises(ValueError, match="another schedule"):
        retrain_results(root, overrides={**TINY, "initial_episodes": 3}, log=lambda s: None)
    # The report's table: the run's method beside the references.
    report = build_report(root)
    (table,) = report.tables
    view = table.retrain
    assert view.methods == {"c2": {0: entry["eval_return"]}}
    assert view.default == [refs[0]["eval_return"]]
    assert set(view.random) == {"random-0", "random-1"}
    above = float(entry["eval_return"] > refs[0]["eval_return"])
    assert view.vs_default["c2"].point == above
    write_report(root, plots=False)
    text = (root / "LEADERBOARD.md").read_text()
    assert "#### Design quality by retraining" in text
    assert "| default design (reference) | – |" in text
    assert "| 2 uniform random designs (reference) | – |" in text
    results = json.loads((root / "results.json").read_text())
    assert results["tables"][0]["retrain"]["default"] == view.default


def test_a_bad_retrain_directory_is_one_line(tmp_path, capsys):
    assert c2_main(["bench", "retrain", str(tmp_path / "nowhere")]) == 2
    assert "is not a directory" in capsys.readouterr().err


def test_workers_train_the_same_entries_as_one(tiny: Path, tmp_path, capsys):
    """Designs trained in two processes at once: every entry as one process makes it, timings
    aside (a file's entries in the order they finished); a resume then has nothing to do."""
    roots = {}
    for workers in (1, 2):
        root = roots[workers] = tmp_path / f"workers{workers}"
        shutil.copytree(tiny.parents[3], root)
        n = retrain_results(root, n_random=2, overrides=TINY, log=lambda s: None, workers=workers)
        assert n == 4  # the run's chosen design, the default and two random designs

    def entries(root: Path) -> list[str]:
        found = []
        for path in sorted(root.rglob("retrain*.json")):
            for entry in json.loads(path.read_text())["entries"]:
                entry.pop("wall_time_s")
                found.append(f"{path.relative_to(root)} {json.dumps(entry, sort_keys=True)}")
        return sorted(found)

    assert entries(roots[2]) == entries(roots[1]) and len(entries(roots[1])) == 4
    assert retrain_results(roots[2], n_random=2, overrides=TINY, log=print, workers=2) == 0
    assert capsys.readouterr().out == ""  # nothing to train: no pool, no log
    with pytest.raises(ValueError, match="workers = 0 must be >= 1"):
        retrain_results(roots[2], workers=0)
    assert c2_main(["bench", "retrain", str(roots[2]), "--workers", "0"]) == 2
    assert "--workers 0 must be >= 1" in capsys.readouterr().err
