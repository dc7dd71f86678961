"""Time per design search of the guarded searches against plain GP-UCB (issue 47: at most 2x).

One design iteration's search as the loop runs it (``SEARCHES["bo"]``: GP-UCB, the config's
30 random + 30 guided trials; ``SEARCHES["pso"]``: 700 particles x 250 iterations) on a real
Q-surrogate: a TD3+BC population of the ``tenth`` profile's net_arch on C2Ant-v0 (untrained: the
cost does not depend on the weights), 32 initial states. Each round times every variant once,
in rotating order, on the same surrogate; the ratio to the plain search of the same round is
the paired measurement, and its median over rounds is reported (robust to other load).

    python benchmarks/guard_speed.py               # GP-UCB, 5 rounds
    python benchmarks/guard_speed.py --pso --rounds 3
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
import torch as th

import c2envs  # noqa: F401
from c2algos import TD3BC
from c2algos.codesign import QSurrogate, RunConfig
from c2algos.codesign.guard import TrustRegion, guarded_search
from c2algos.codesign.search import SEARCHES, SearchRequest

GUARDS = ("none", "twin-lcb", "trust-region", "twin-lcb+trust-region")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="C2Ant-v0")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--pso", action="store_true", help="time the pso search, not GP-UCB")
    args = parser.parse_args()
    th.set_num_threads(1)
    config = RunConfig(env_id=args.env, net_arch=[128, 128])  # the tenth profile's networks
    env = gym.make(args.env)
    space, names = env.unwrapped.morph_space, env.unwrapped.morph_names
    model = TD3BC("MlpPolicy", env, policy_kwargs={"net_arch": config.net_arch}, device="cpu")
    obs_dim, n = env.observation_space.shape[0], len(names)
    states = np.random.default_rng(0).normal(size=(config.surrogate_states, obs_dim))
    surrogate = QSurrogate(model, states.astype(np.float32), slice(obs_dim - n, obs_dim))
    incumbent = np.asarray(env.unwrapped.default_morph, np.float64)
    search = SEARCHES["pso" if args.pso else "bo"]

    def once(guard: str, seed: int) -> float:
        region = TrustRegion.from_config(config)
        objective, low, high = guarded_search(
            guard, surrogate, space.low, space.high, k=1.0, region=region, incumbent=incumbent
        )
        request = SearchRequest(
            config=config,
            iteration=5,
            low=low,
            high=high,
            names=names,
            rng=np.random.default_rng(seed),
            seed=seed,
            surrogate=objective,
            study_name="speed",
            sampler="gp-ucb",
        )
        start = time.perf_counter()
        search.propose(request)
        return time.perf_counter() - start

    once("none", 0)  # warm-up (imports, first forward passes)
    times: dict[str, list[float]] = {g: [] for g in GUARDS}
    for r in range(args.rounds):
        order = GUARDS[r % len(GUARDS) :] + GUARDS[: r % len(GUARDS)]
        for guard in order:
            times[guard].append(once(guard, seed=r))
    kind = "pso (700 x 250)" if args.pso else "GP-UCB (30 random + 30 guided)"
    print(f"{args.env}, {kind}, {args.rounds} rounds, 1 torch thread")
    print(f"{'guard':<24} {'median s':>9} {'ratio to none (median of rounds)':>34}")
    for guard in GUARDS:
        ratios = [t / p for t, p in zip(times[guard], times["none"], strict=True)]
        median = statistics.median(times[guard])
        print(f"{guard:<24} {median:>9.3f} {statistics.median(ratios):>34.2f}")
    env.close()


if __name__ == "__main__":
    main()
