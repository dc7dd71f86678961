"""The report's extension point: an analysis registered in
``c2bench.leaderboard.analyses.registry`` reaches the table, results.json and LEADERBOARD.md."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from test_report import HC, write_experiment, write_run

from c2bench.leaderboard.analyses.registry import Analysis, analyses, register, unregister
from c2bench.leaderboard.experiment import run_dir_for
from c2bench.leaderboard.report import write_report


@dataclasses.dataclass
class BestSeed:
    """Per method, the seed whose run reached the highest evaluation return."""

    best: dict[str, int]
    value: dict[str, float]


def best_seed(table) -> BestSeed | None:
    if not table.methods:
        return None
    best = {m: max(s.best, key=s.best.__getitem__) for m, s in table.methods.items()}
    return BestSeed(best, {m: table.methods[m].best[seed] for m, seed in best.items()})


def best_seed_markdown(part: BestSeed) -> list[str]:
    return ["#### Best seed", "", *(f"- {m}: seed {s}" for m, s in part.best.items()), ""]


@pytest.fixture
def registered():
    analysis = register(Analysis("best_seed", best_seed, best_seed_markdown))
    yield analysis
    unregister("best_seed")


def test_a_registered_analysis_is_in_every_view(tmp_path: Path, registered) -> None:
    write_experiment(
        tmp_path,
        {"name": "x", "profile": "smoke", "envs": [HC], "methods": ["c2", "random"],
         "seeds": [0, 1]},
    )  # fmt: skip
    returns = {
        ("c2", 0): [1.0, 2.0, 7.0],
        ("c2", 1): [1.0, 9.0, 3.0],
        ("random", 0): [1.0, 0.0, 2.0],
    }
    returns[("random", 1)] = [4.0, 0.5, 1.0]
    for (method, seed), values in returns.items():
        write_run(run_dir_for(tmp_path, "", HC, method, seed), HC, method, seed, values)
    report = write_report(tmp_path, plots=False)
    (table,) = report.tables
    assert table.extras["best_seed"] == BestSeed({"c2": 1, "random": 1}, {"c2": 9.0, "random": 4.0})
    (entry,) = json.loads((tmp_path / "results.json").read_text())["tables"]
    assert entry["extras"]["best_seed"] == {
        "best": {"c2": 1, "random": 1},
        "value": {"c2": 9.0, "random": 4.0},
    }
    text = (tmp_path / "LEADERBOARD.md").read_text()
    assert "#### Best seed\n\n- c2: seed 1\n- random: seed 1\n" in text
    unregister("best_seed")  # gone from the next report
    report = write_report(tmp_path, plots=False)
    assert report.tables[0].extras == {}
    assert (
        "best_seed"
        not in json.loads((tmp_path / "results.json").read_text())["tables"][0]["extras"]
    )
    assert "#### Best seed" not in (tmp_path / "LEADERBOARD.md").read_text()


def test_register_refuses_taken_or_bad_names(registered) -> None:
    for name, why in (("best_seed", "registered already"), ("probes", "a built-in key"),
                      ("best seed", "not an identifier")):  # fmt: skip
        with pytest.raises(ValueError, match=f"analysis name '{name}': {why}"):
            register(Analysis(name, best_seed))
    assert [a.name for a in analyses()] == ["best_seed"]  # the registry is unchanged
