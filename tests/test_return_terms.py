"""What an evaluation return is made of: each evaluation episode's reward terms (the env's
``info["reward_*"]``) in ``designs.jsonl``, and the report's survival / forward shares."""

from __future__ import annotations

import json

import pytest
from budgets import tiny_config

import c2envs  # noqa: F401
from c2bench import run_codesign
from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.report import write_report


def test_evaluation_episodes_record_their_reward_terms_and_the_report_splits_them(tmp_path):
    config = tiny_config("C2Ant-v0", method="random", design_iterations=2, eval_episodes=2)
    run_dir = tmp_path / "runs" / "C2Ant-v0" / "random" / "seed0"
    run_codesign(config, run_dir, progress=False)
    designs = [json.loads(line) for line in (run_dir / "designs.jsonl").read_text().splitlines()]
    for d in designs:
        assert len(d["eval_reward_terms"]) == len(d["eval_returns"]) == 2
        for terms, ret in zip(d["eval_reward_terms"], d["eval_returns"], strict=True):
            # Ant-v5's terms, summing to the episode's return
            assert set(terms) == {
                "reward_forward",
                "reward_ctrl",
                "reward_contact",
                "reward_survive",
            }
            assert sum(terms.values()) == pytest.approx(ret)
            assert terms["reward_survive"] > 0 and terms["reward_ctrl"] <= 0
    (table,) = build_report(tmp_path).tables
    terms = table.return_terms["random"]
    (later,) = [d for d in designs if d["source"] != "initial"]
    survive = sum(t["reward_survive"] for t in later["eval_reward_terms"])
    assert terms.survival[0] == pytest.approx(survive / 2)  # per episode
    assert terms.share(terms.survival) == pytest.approx(survive / sum(later["eval_returns"]))
    write_report(tmp_path, plots=False)
    assert (
        "#### What a later design's evaluation return is made of"
        in (tmp_path / "LEADERBOARD.md").read_text()
    )
