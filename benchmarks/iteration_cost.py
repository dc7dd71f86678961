"""What a co-design run costs, part by part, and the core-hours of a whole run from that.

For each (env, method) it builds the run's :class:`~c2algos.codesign.CoDesign` at a profile
(``tenth`` by default) with the surrogate probe on, and times on one torch thread:

* a training episode (collection, beta, population and individual updates): the median of
  ``--episodes`` episodes on the first initial design, after one warm-up episode;
* the method's design search on the surrogate (30 + 30 GP-UCB steps, or PSO's 700 particles x
  250 iterations at the paper's settings), with the networks as those episodes left them;
* the deterministic evaluation of a design (``eval_episodes`` episodes);
* the surrogate probe (``probe_designs`` held-out designs scored and tried zero-shot).

Then a run's estimate: episodes x episode + later iterations x search + iterations x
(evaluation + probe), and the search's share of a later design iteration (``episodes_per_design``
episodes, its search, evaluation and probe). The training episode is the same for every method
of the TD3 family; SAC's costs differ.

    python benchmarks/iteration_cost.py --envs C2HalfCheetah-v0 C2Ant-v0 C2Quadruped-v0 \\
        --methods c2 coadapt_tb coadapt_tp coadapt_sp random
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch as th

import c2envs  # noqa: F401  (registers the envs)
from c2algos.codesign import CoDesign, derive_seed
from c2bench import resolve_config


def measure(env_id: str, method: str, profile: str, episodes: int) -> dict[str, float]:
    config = resolve_config(env_id, method, profile, 0, "cpu", {"probe_designs": 16})
    loop = CoDesign(config)
    trainer, cfg = loop.trainer, loop.config
    try:
        trainer.start_design(loop.choose_design(0)["morph"])
        times = []
        for episode in range(episodes + 1):
            start = time.perf_counter()
            trainer.train_episode(derive_seed(cfg.seed, 0, episode))
            times.append(time.perf_counter() - start)
        episode_s = statistics.median(times[1:])  # the first episode builds buffers and caches
        start = time.perf_counter()
        design = loop.choose_design(cfg.n_initial_designs)  # the first searched iteration
        search_s = time.perf_counter() - start
        start = time.perf_counter()
        trainer.evaluate([derive_seed(cfg.seed, 1, k) for k in range(cfg.eval_episodes)])
        eval_s = time.perf_counter() - start
        start = time.perf_counter()
        loop.probe.measure(
            trainer.surrogate_model, trainer.d_init.sample_tensor, trainer.morph_slice, 0
        )
        probe_s = time.perf_counter() - start
    finally:
        loop.close()
    later = cfg.design_iterations - cfg.n_initial_designs
    run_s = (
        loop.total_episodes * episode_s
        + later * search_s
        + cfg.design_iterations * (eval_s + probe_s)
    )
    iteration_s = cfg.episodes_per_design * episode_s + search_s + eval_s + probe_s
    return {
        "episode_s": episode_s,
        "search_s": search_s,
        "source": design["source"],
        "eval_s": eval_s,
        "probe_s": probe_s,
        "run_h": run_s / 3600,
        "search_share": search_s / iteration_s,
        "probe_share": cfg.design_iterations * probe_s / run_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", nargs="+", default=["C2HalfCheetah-v0"])
    parser.add_argument("--methods", nargs="+", default=["c2", "coadapt_tp", "coadapt_sp"])
    parser.add_argument("--profile", default="tenth")
    parser.add_argument("--episodes", type=int, default=3, help="timed training episodes")
    args = parser.parse_args()
    th.set_num_threads(1)
    print(
        f"{'env':18s} {'method':12s} {'episode s':>9s} {'search s':>8s} {'eval s':>6s} "
        f"{'probe s':>7s} {'run h':>6s} {'search/iter':>11s} {'probe/run':>9s}"
    )
    for env_id in args.envs:
        for method in args.methods:
            r = measure(env_id, method, args.profile, args.episodes)
            print(
                f"{env_id:18s} {method:12s} {r['episode_s']:9.2f} {r['search_s']:8.2f} "
                f"{r['eval_s']:6.2f} {r['probe_s']:7.2f} {r['run_h']:6.2f} "
                f"{r['search_share']:11.0%} {r['probe_share']:9.1%}",
                flush=True,
            )


if __name__ == "__main__":
    main()
