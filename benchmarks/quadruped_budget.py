"""How many episodes does C2's individual need on C2Quadruped-v0's default design to beat the
classic walk gait? (issue 12, part 4)

Usage: ``python benchmarks/quadruped_budget.py [--episodes 4 8 16] [--seeds 0 1 2 3 4 5]
[--method c2] [--override KEY=VALUE ...] [--env-kwargs KEY=VALUE ...] [--eval-episodes 10]
[--workdir DIR]``

Each run is ``c2 run --env C2Quadruped-v0 --profile quick`` cut to its first design iteration,
the default design, with ``--episodes`` training episodes on it (``initial_episodes``; the
first is collected by the population, as in every ``quick`` run, the rest by the individual
with its 1000 updates each). The individual's saved policy is then replayed on
``--eval-episodes`` episodes (``c2 eval``: the recorded evaluation seeds first), and the walk
gait of :data:`~c2envs.quadruped.GAITS` is held for episodes with the same seeds. A ``quick``
run spends 4 episodes on each design, so ``--episodes 4`` is exactly its iteration 0.
Runs go to ``--workdir`` (default: a temporary folder, removed at the end); a run already
complete there is read, not rerun, so an interrupted sweep continues.

Findings (default settings, seeds 0-5, walk 4039 on the same seeds; the output is in
``benchmarks/results/quadruped_fidelity/budget_output.txt``): the individual beats the walk on
1 of 6 seeds after 4 episodes (mean 2658), 2 of 6 after 8 (2946), 3 of 6 after 16 (3629); the
``tenth`` profile's 30 episodes beat it on every seed. With ``--override 'beta_rule="paper"'``
1 of 6 after 4 episodes (mean 2267), 2 of 6 after 8 (3358). With ``--env-kwargs
zero_action_gait='"walk"' --env-kwargs normalize_joint_velocities=true --override
actor_squash='"inward"'`` 3 of 6 after 4 episodes (mean 4154 against that env's walk, 4189)
and after 8 (4313), 6 of 6 after 16 (6100). Adding ``--override actor_output_init=3e-3
--override beta_init=4 --override beta_max=4`` (a new actor at the walk, and a BC weight that
holds the individual near it): 6 of 6 after 4 episodes on seeds 0-5 (mean 6694) and on seeds
6-11 (7098). ``benchmarks/results/quadruped_fidelity/README.md`` has the reading. Public API
only.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import c2envs  # noqa: F401  (registers the ids)
from c2bench import RunDirectory, resolve_config, run_codesign
from c2bench.evaluate import evaluate_run
from c2bench.profiles import parse_assignment

ENV_ID = "C2Quadruped-v0"


def walk_returns(seeds: list[int], env_kwargs: dict) -> list[float]:
    """Returns of the walk gait held for a whole episode, one per reset seed."""
    env = gym.make(ENV_ID, **env_kwargs)
    walk = env.unwrapped.gait_action("walk")  # the env's action parametrisation may shift it
    returns = []
    for seed in seeds:
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(walk)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    env.close()
    return returns


def trained_returns(
    out_dir: Path, episodes: int, seed: int, args: argparse.Namespace
) -> tuple[list[int], list[float]]:
    """Train (or read) one run and replay its individual on ``args.eval_episodes`` episodes."""
    if not RunDirectory(out_dir).summary.exists():
        overrides = dict(args.override)
        overrides.update(design_iterations=1, n_initial_designs=1, initial_episodes=episodes)
        config = resolve_config(
            ENV_ID,
            args.method,
            "quick",
            seed=seed,
            device="cpu",
            overrides=overrides,
            env_kwargs=dict(args.env_kwargs),
        )
        run_codesign(config, out_dir, progress=False)
    replay = evaluate_run(out_dir, design="0", episodes=args.eval_episodes)
    return replay["seeds"], replay["returns"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--method", default="c2")
    parser.add_argument(
        "--override", type=parse_assignment, action="append", default=[], metavar="KEY=VALUE"
    )
    parser.add_argument(
        "--env-kwargs",
        type=lambda item: parse_assignment(item, "env-kwargs"),
        action="append",
        default=[],
        metavar="KEY=VALUE",
    )
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)  # as `c2 run`'s default, so that a run here is its run exactly

    with tempfile.TemporaryDirectory(prefix="c2-budget-") as scratch:
        workdir = args.workdir or Path(scratch)
        print(
            f"# python benchmarks/quadruped_budget.py --episodes {' '.join(map(str, args.episodes))}"
            f" --seeds {' '.join(map(str, args.seeds))} --method {args.method}"
            f" overrides {json.dumps(dict(args.override))} env kwargs"
            f" {json.dumps(dict(args.env_kwargs))}"
        )
        walk_cache: dict[tuple[int, ...], float] = {}
        for episodes in args.episodes:
            rows, start = [], time.perf_counter()
            for seed in args.seeds:
                seeds, returns = trained_returns(
                    workdir / f"{args.method}_k{episodes}_s{seed}", episodes, seed, args
                )
                key = tuple(seeds)
                if key not in walk_cache:
                    walk_cache[key] = float(np.mean(walk_returns(seeds, dict(args.env_kwargs))))
                rows.append(
                    (seed, float(np.mean(returns)), float(np.min(returns)), walk_cache[key])
                )
            wins = sum(mean > walk for _, mean, _, walk in rows)
            print(
                f"{episodes:3d} episodes: individual beats the walk on {wins} of {len(rows)} seeds; "
                f"mean {np.mean([r[1] for r in rows]):.0f} against the walk's "
                f"{np.mean([r[3] for r in rows]):.0f} ({time.perf_counter() - start:.0f} s)"
            )
            for seed, mean, worst, walk in rows:
                print(
                    f"    seed {seed}: {mean:7.0f} (worst episode {worst:7.0f}; walk {walk:5.0f},"
                    f" {mean / walk:5.2f}x)"
                )


if __name__ == "__main__":
    main()
