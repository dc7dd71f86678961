"""Speed of the co-design loop: time split per design iteration, update and surrogate throughput.

    python benchmarks/loop_speed.py [--env C2HalfCheetah-v0] [--updates 500] [--net 256 256]

Prints three tables:

1. the time of each design iteration of a ``smoke`` run split into env steps, individual
   updates, population updates, surrogate + design search, checkpointing, evaluation;
2. the concurrent trainer's update phase (population then individual, ``--updates`` gradient
   steps each) against two SB3 ``TD3.train`` calls back to back with the same networks and
   batch (target: ratio >= 0.95, i.e. no overhead of its own);
3. the Q-surrogate's throughput in (state, design) evaluations per second (target >= 1e6/s).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.logger import configure

import c2envs  # noqa: F401
from c2algos.codesign import ConcurrentTrainer, QSurrogate, get_method, resolve_config, run_codesign


def time_split(env_id: str, profile: str) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        config = resolve_config(env_id, "c2", profile, seed=0, device="cpu")
        run_codesign(config, Path(tmp) / "run", progress=False)
        lines = (Path(tmp) / "run" / "designs.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines]


def update_throughput(
    env_id: str, updates: int, net: list[int], rounds: int = 5
) -> tuple[float, float, float]:
    """Gradient steps/s of the trainer's update phase and of two plain SB3 TD3s back to back.

    Rounds alternate between the two so that load from other processes hits both alike; the
    ratio is the median of the per-round ratios.
    """
    overrides = {
        "net_arch": net,
        "batch_size": 256,
        "ind_updates_per_episode": updates,
        "pop_updates_per_episode": updates,
        "policy_delay": 2,
    }
    config = resolve_config(env_id, "c2", "smoke", seed=0, device="cpu", overrides=overrides)
    env = gym.make(env_id, max_episode_steps=1000)
    trainer = ConcurrentTrainer(env, get_method("c2"), config, "cpu")
    trainer.add_chunk(trainer.rollout(seed=0))  # 1000 transitions in D_ind and D_pop
    stock = [
        TD3(
            "MlpPolicy",
            env,
            buffer_size=1,
            learning_starts=0,
            batch_size=256,
            policy_delay=2,
            policy_kwargs={"net_arch": net},
            device="cpu",
        )
        for _ in range(2)
    ]
    for model in stock:
        model.replay_buffer = trainer.d_pop
        model.set_logger(configure(None, []))

    def ours() -> None:
        trainer.end_episode(0.0)

    def reference() -> None:
        for model in stock:
            model.train(gradient_steps=updates, batch_size=256)

    ours(), reference()  # warm-up: allocations, first logger calls
    rates: dict[str, list[float]] = {"ours": [], "reference": []}
    for _ in range(rounds):
        for name, fn in (("ours", ours), ("reference", reference)):
            start = time.perf_counter()
            fn()
            rates[name].append(2 * updates / (time.perf_counter() - start))
    env.close()
    ratio = statistics.median(o / r for o, r in zip(rates["ours"], rates["reference"], strict=True))
    return statistics.median(rates["ours"]), statistics.median(rates["reference"]), ratio


def surrogate_throughput(
    env_id: str, net: list[int], n_states: int = 256, n_designs: int = 512
) -> float:
    config = resolve_config(
        env_id, "c2", "smoke", seed=0, device="cpu", overrides={"net_arch": net}
    )
    env = gym.make(env_id, max_episode_steps=100)
    trainer = ConcurrentTrainer(env, get_method("c2"), config, "cpu")
    trainer.add_chunk(trainer.rollout(seed=0))
    states = np.repeat(trainer.d_init.sample(1, np.random.default_rng(0)), n_states, axis=0)
    surrogate = QSurrogate(trainer.population, states, trainer.morph_slice)
    space = env.unwrapped.morph_space
    designs = np.random.default_rng(0).uniform(
        space.low, space.high, size=(n_designs, space.shape[0])
    )
    surrogate(designs[:8])
    start = time.perf_counter()
    surrogate(designs)
    elapsed = time.perf_counter() - start
    env.close()
    return n_states * n_designs / elapsed


def main(argv: list[str] | None = None) -> list[dict]:
    """Print the tables; return the summary rows for ``run_all.py``."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="C2HalfCheetah-v0")
    parser.add_argument("--profile", default="smoke")
    parser.add_argument("--updates", type=int, default=500)
    parser.add_argument("--net", type=int, nargs="+", default=[256, 256])
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    print(f"torch threads: {th.get_num_threads()}")

    print(f"\n1. time per design iteration ({args.profile} profile, {args.env}), seconds")
    parts = [
        "env_steps",
        "individual_updates",
        "population_updates",
        "surrogate_and_search",
        "checkpointing",
        "evaluation",
    ]
    print(
        f"{'iter':>4} {'source':>10} " + " ".join(f"{p[:12]:>12}" for p in parts) + f" {'wall':>8}"
    )
    for rec in time_split(args.env, args.profile):
        cells = " ".join(f"{rec['timing_s'][p]:12.3f}" for p in parts)
        print(f"{rec['iteration']:>4} {rec['source']:>10} {cells} {rec['wall_time_s']:8.2f}")

    ours, ref, ratio = update_throughput(args.env, args.updates, args.net)
    print(f"\n2. update throughput, net {args.net}, batch 256 (gradient steps/s)")
    print(f"   concurrent trainer (TD3BC + AdaptiveBCTD3): {ours:8.1f}")
    print(f"   two SB3 TD3 back to back:                   {ref:8.1f}")
    print(f"   ratio: {ratio:.3f} (median of per-round ratios; target >= 0.95)")
    rows = [
        {
            "benchmark": f"trainer updates/s vs 2x SB3 TD3, net {args.net}",
            "ours": ours,
            "stock": ref,
            "ratio": ratio,
            "target": "ratio >= 0.95",
        }
    ]

    print("\n3. Q-surrogate throughput ((state, design) evaluations/s, 256 states x 512 designs)")
    for net in (args.net, [200, 200, 200, 200], [64, 64]):
        rate = surrogate_throughput(args.env, net)
        print(f"   net {str(net):<22} {rate:12.3g}/s {'(target >= 1e6/s)' if rate < 1e6 else 'ok'}")
        rows.append(
            {
                "benchmark": f"surrogate evals/s, net {net}",
                "ours": rate,
                "stock": None,
                "ratio": None,
                "target": ">= 1e6/s",
            }
        )
    return rows


if __name__ == "__main__":
    main()
