"""A small real sweep for the tests that replay, export or damage a run directory.

One ``c2 run`` of C2HalfCheetah-v0 / c2 / seed 0 at the smoke profile with a budget of four
30-step training episodes over three designs, made by the real command line at the place
``c2 bench run`` gives it (``ROOT/runs/ENV/METHOD/seedS``), beside the ``experiment.json``
that plans it. The tests copy it before damaging it.
"""

from __future__ import annotations

import json
from pathlib import Path

from c2bench.cli import main as c2_main
from c2bench.leaderboard.experiment import EXPERIMENT_JSON, load_experiment, plan_runs

EXPERIMENT_TOML = """
name = "tiny"
profile = "smoke"
envs = ["C2HalfCheetah-v0"]
methods = ["c2"]
seeds = [0]

[overrides]
episode_length = 30
design_iterations = 3
n_initial_designs = 1
initial_episodes = 2
episodes_per_design = 1
net_arch = [16, 16]
batch_size = 16
ind_updates_per_episode = 5
pop_updates_per_episode = 5
search_random_steps = 3
search_bo_steps = 1
surrogate_states = 4
eval_episodes = 2
"""


def make_tiny_sweep(root: Path) -> Path:
    """Write the experiment into ``root``, run its one run; returns the run directory."""
    root.mkdir(parents=True, exist_ok=True)
    source = root / "tiny.toml"
    source.write_text(EXPERIMENT_TOML)
    experiment = load_experiment(source)
    source.unlink()  # a sweep directory holds the resolved experiment.json only
    (root / EXPERIMENT_JSON).write_text(json.dumps(experiment.to_dict(), indent=2) + "\n")
    (spec,) = plan_runs(experiment, root)
    assert c2_main(spec.command([], resume=False)) == 0
    return spec.run_dir
