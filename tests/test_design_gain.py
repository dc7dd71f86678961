"""benchmarks/design_gain.py: a later design's return split into the population's start and the gain."""

import importlib.util
from pathlib import Path

import pytest

from c2bench.leaderboard.reading import RunRecord

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "design_gain.py"
spec = importlib.util.spec_from_file_location("design_gain", SCRIPT)
design_gain = importlib.util.module_from_spec(spec)
spec.loader.exec_module(design_gain)


def record(designs, episodes):
    return RunRecord(Path("run"), "g", {"env_id": "E", "method": "c2"}, designs, episodes, None)


def test_start_is_the_population_episodes_and_gain_the_rest_per_set_of_designs():
    designs = [
        {"iteration": 0, "source": "initial", "eval_return": 900.0},
        {"iteration": 1, "source": "initial", "eval_return": 700.0},
        {"iteration": 2, "source": "optimized", "eval_return": 500.0},
        {"iteration": 3, "source": "random", "eval_return": 100.0},
    ]
    episodes = [
        {"iteration": 0, "collector": "population", "return": -5000.0},  # untrained: ignored
        {"iteration": 1, "collector": "population", "return": 600.0},  # initial design 1
        {"iteration": 2, "collector": "population", "return": 100.0},
        {"iteration": 2, "collector": "population", "return": 300.0},
        {"iteration": 2, "collector": "individual", "return": 9999.0},  # not the start
        {"iteration": 3, "collector": "population", "return": 150.0},
    ]
    run = record(designs, episodes)
    start, gain = design_gain.start_and_gain(run)
    # Design 2: start 200, gain 300; design 3: start 150, gain -50.
    assert start == pytest.approx(175.0)
    assert gain == pytest.approx(125.0)
    # The initial set: design 1 only (start 600, gain 100), never the untrained design 0.
    assert design_gain.start_and_gain(run, "initial") == pytest.approx((600.0, 100.0))


def test_a_run_without_population_episodes_has_no_split():
    designs = [{"iteration": 1, "source": "optimized", "eval_return": 500.0}]
    episodes = [{"iteration": 1, "collector": "individual", "return": 100.0}]
    assert design_gain.start_and_gain(record(designs, episodes)) is None


def test_the_script_reads_the_committed_sweep(capsys):
    design_gain.main([str(SCRIPT.parent / "results" / "tenth")])
    out = capsys.readouterr().out
    assert "| c2 | 5 |" in out and "c2 vs coadapt_tb: start p = " in out
    assert "C2HalfCheetah-v0: initial designs" in out and "C2HalfCheetah-v0: later designs" in out
