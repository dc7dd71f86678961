"""Seconds per design search on a mixed space, for each mixed search, at the ``tenth`` settings.

The issue asks that the design search stay under 3 s per design iteration at ``tenth``. This
times one proposal (``SEARCHES[name].propose``) per seed on C2HalfCheetahMixed-v0 with the
real Q-surrogate (Eq. 10): a TD3+BC population network of the profile's ``net_arch`` scoring
designs on ``surrogate_states`` initial states, with the profile's ``search_random_steps``,
``search_bo_steps``, PSO settings and ``ucb_kappa``. The network is untrained: the cost of a
search does not depend on its weights. Prints a Markdown table, the CPU and the load average,
and writes them to ``--out`` (JSON).

    python benchmarks/mixed_search_speed.py --out benchmarks/results/mixed_search_speed.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import c2envs  # noqa: F401  (registers the C2 envs)
from c2algos.codesign.config import RunConfig
from c2algos.codesign.search import SEARCHES, SearchRequest
from c2algos.codesign.surrogate import QSurrogate
from c2algos.td3bc import TD3BC
from c2bench.profiles import load_profile

# The mixed searches, and "bo" and "pso" (the loop rounds their design) as the baselines.
SEARCH_NAMES = ("bo", "bo-rounded", "tpe-mixed", "rf-bo", "random-grid", "pso", "pso-rounded")


def cpu_name() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if "model name" in line:
            return line.split(":", 1)[1].strip()
    return platform.processor() or "?"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="C2HalfCheetahMixed-v0")
    parser.add_argument("--profile", default="tenth")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--searches", nargs="*", default=list(SEARCH_NAMES))
    parser.add_argument("--out", type=Path, help="write the numbers here (JSON)")
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    _, values = load_profile(args.profile)
    values = {k: v for k, v in values.items() if k != "description"}
    config = RunConfig.from_dict({**values, "env_id": args.env, "method": "c2"})
    env = gym.make(args.env)
    model = TD3BC("MlpPolicy", env, policy_kwargs={"net_arch": list(config.net_arch)}, seed=0)
    states = np.stack([env.reset(seed=s)[0] for s in range(config.surrogate_states)])
    d = len(env.unwrapped.morph_names)
    obs_dim = env.observation_space.shape[0]
    surrogate = QSurrogate(model, states, slice(obs_dim - d, obs_dim))
    space = env.unwrapped.morph_space
    rows = []
    for name in args.searches:
        times, valid = [], True
        for seed in range(args.seeds):
            request = SearchRequest(
                config=config,
                iteration=config.n_initial_designs,
                low=space.low,
                high=space.high,
                names=env.unwrapped.morph_names,
                rng=np.random.default_rng(seed),
                seed=seed,
                surrogate=surrogate,
                sampler=config.search_sampler,
            )
            start = time.perf_counter()
            design = SEARCHES[name].propose(request)
            times.append(time.perf_counter() - start)
            if name not in ("bo", "pso"):  # these two leave the rounding to the loop
                valid &= bool(space.contains(design))
        rows.append(
            {
                "search": name,
                "mean_s": float(np.mean(times)),
                "max_s": float(np.max(times)),
                "valid": valid,
            }
        )
    facts = {
        "env": args.env,
        "profile": args.profile,
        "seeds": args.seeds,
        "search_random_steps": config.search_random_steps,
        "search_bo_steps": config.search_bo_steps,
        "pso": [config.pso_particles, config.pso_iterations],
        "surrogate_states": config.surrogate_states,
        "net_arch": list(config.net_arch),
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "torch_threads": th.get_num_threads(),
    }
    print(
        f"{args.env}, profile {args.profile}, {args.seeds} seeds; CPU: {facts['cpu']} "
        f"({facts['cores']} cores, load {facts['load_average'][0]:.1f})"
    )
    print("| search | mean s per search | max s | valid designs |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['search']} | {r['mean_s']:.2f} | {r['max_s']:.2f} | {r['valid']} |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({**facts, "rows": rows}, indent=2) + "\n")
    env.close()
    return 0 if all(r["valid"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
