"""CPU time of a ``tenth`` training episode of ``c2``: the end-to-end check of a speed-up.

    python benchmarks/episode_speed.py [--episodes 2] [--device cpu]

Builds the run of C2HalfCheetah-v0 / ``c2`` / seed 0 at the ``tenth`` profile, starts its first
design, runs one warm-up training episode (it fills the buffers and the caches), then times
``--episodes`` training episodes (1000 env steps, 250 population and 1000 individual gradient
steps each) and one evaluation (3 episodes), on one torch thread, and prints one JSON line:
this process's CPU time per episode (robust to other processes on a shared machine, unlike
the wall time, also given) and the trainer's ``timing`` (wall seconds per part).

To compare two versions of the code, run it from each checkout in turn, alternating, e.g.::

    for i in 1 2; do for tree in /tmp/before /tmp/after; do
        (cd $tree && PYTHONPATH=$tree python benchmarks/episode_speed.py); done; done

(issue 45's before/after in ``docs/guides/performance.md`` was measured so).
"""

from __future__ import annotations

import argparse
import json
import time

import torch as th

import c2envs  # noqa: F401  (registers the envs)
from c2algos.codesign import CoDesign, derive_seed
from c2bench import resolve_config


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2, help="timed training episodes")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    config = resolve_config("C2HalfCheetah-v0", "c2", "tenth", 0, args.device, {})
    loop = CoDesign(config)
    trainer, cfg = loop.trainer, loop.config
    out: dict = {"episode_cpu_s": [], "episode_wall_s": []}
    try:
        trainer.start_design(loop.choose_design(0)["morph"])
        trainer.train_episode(derive_seed(cfg.seed, 0, 0))  # warm-up
        for episode in range(1, args.episodes + 1):
            cpu, wall = time.process_time(), time.perf_counter()
            trainer.train_episode(derive_seed(cfg.seed, 0, episode))
            out["episode_cpu_s"].append(time.process_time() - cpu)
            out["episode_wall_s"].append(time.perf_counter() - wall)
        cpu = time.process_time()
        trainer.evaluate([derive_seed(cfg.seed, 1, k) for k in range(cfg.eval_episodes)])
        out["eval_cpu_s"] = time.process_time() - cpu
        out["timing"] = {key: round(value, 3) for key, value in trainer.timing.items()}
    finally:
        loop.close()
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
