"""The co-design loop's speed on a chosen device: the numbers to take the day a GPU is lent.

    python benchmarks/gpu_speed.py --device cuda      # on a machine with a GPU
    python benchmarks/gpu_speed.py --device cpu       # the CPU numbers (about 1-3 min)

For C2HalfCheetah-v0 / ``c2`` at the ``tenth`` profile (networks [128, 128], batch 256, 250
population and 1000 individual updates per episode, 1000-step episodes, 16 probe designs) on
``--device``, it records:

* gradient steps per second of the population network (TD3BC on D_pop) and of the individual
  (AdaptiveBCTD3 on D_ind with 10 % of each batch from D_pop), ``--steps`` steps each after a
  warm-up, with the buffers holding ``--fill`` training episodes (device-resident replay: a
  step moves only its batch's indices to the device);
* env steps per second of a training rollout (the actor on the device, MuJoCo on the CPU) and
  its split into the action choice (``rollout_inference``) and ``env.step``
  (``rollout_physics``), as ``timing_s`` names them;
* one ``tenth`` design iteration's time, **estimated from a fraction of it**: the median of
  ``--episodes`` timed training episodes (collection and both networks' updates) times the
  profile's ``episodes_per_design`` (10), plus one design search on the Q-surrogate (30 random +
  30 GP-UCB steps), the evaluation (3 episodes) and the surrogate probe, each timed once.
  Timing all 10 episodes would take about 1.5 min per iteration on one CPU core; the
  episodes are alike (same updates, same episode length), so their median stands for them.

The result is printed and written as JSON to ``--out`` (default
``benchmarks/results/gpu_speed/DEVICE.json``) with the device, the CPU, torch's version and
thread count. CUDA timings synchronise the device before reading the clock.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch as th

import c2envs  # noqa: F401  (registers the envs)
from c2algos.codesign import CoDesign, derive_seed
from c2bench import resolve_config

RESULTS = Path(__file__).parent / "results" / "gpu_speed"


def cpu_name() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "?"


def device_name(device: str) -> str:
    if device.startswith("cuda"):
        return th.cuda.get_device_name(th.device(device))
    return cpu_name()


def synchronised(device: str):
    """A clock that waits for the device's queued work before reading the time."""

    def clock() -> float:
        if device.startswith("cuda"):
            th.cuda.synchronize(th.device(device))
        return time.perf_counter()

    return clock


def measure(args: argparse.Namespace) -> dict:
    config = resolve_config(
        "C2HalfCheetah-v0", "c2", "tenth", 0, args.device, {"probe_designs": args.probe_designs}
    )
    loop = CoDesign(config)
    trainer, cfg = loop.trainer, loop.config
    clock = synchronised(args.device)
    result: dict = {}
    try:
        trainer.start_design(loop.choose_design(0)["morph"])
        for episode in range(args.fill):  # fill D_pop and D_ind without updates
            trainer.train_episode(derive_seed(cfg.seed, 0, episode), update=False)

        # Gradient steps per second of each network.
        for role, model in (("population", trainer.population), ("individual", trainer.individual)):
            model.train(gradient_steps=10, batch_size=cfg.batch_size)  # warm-up
            start = clock()
            model.train(gradient_steps=args.steps, batch_size=cfg.batch_size)
            result[f"{role}_gradient_steps_per_s"] = args.steps / (clock() - start)

        # Env steps per second of a training rollout, and its parts.
        trainer.timing.clear()
        start = clock()
        chunk = trainer.rollout(derive_seed(cfg.seed, 0, args.fill))
        seconds = clock() - start
        steps = int(chunk["episode_length"])
        result["env_steps_per_s"] = steps / seconds
        result["rollout_inference_us_per_step"] = trainer.timing["inference_s"] / steps * 1e6
        result["rollout_physics_us_per_step"] = trainer.timing["physics_s"] / steps * 1e6

        # One tenth design iteration, from a fraction of it.
        episode_s = []
        for k in range(args.episodes):
            start = clock()
            trainer.train_episode(derive_seed(cfg.seed, 0, args.fill + 1 + k))
            episode_s.append(clock() - start)
        start = clock()
        loop.choose_design(cfg.n_initial_designs)  # a searched iteration: BO on the surrogate
        search_s = clock() - start
        start = clock()
        trainer.evaluate([derive_seed(cfg.seed, 1, k) for k in range(cfg.eval_episodes)])
        eval_s = clock() - start
        start = clock()
        loop.probe.measure(
            trainer.surrogate_model, trainer.d_init.sample_tensor, trainer.morph_slice, 0
        )
        probe_s = clock() - start
    finally:
        loop.close()
    episode = statistics.median(episode_s)
    result.update(
        {
            "training_episode_s": episode,
            "training_episodes_timed": args.episodes,
            "search_s": search_s,
            "evaluation_s": eval_s,
            "probe_s": probe_s,
            "tenth_iteration_s_estimated": cfg.episodes_per_design * episode
            + search_s
            + eval_s
            + probe_s,
            "episodes_per_design": cfg.episodes_per_design,
        }
    )
    return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    parser.add_argument("--steps", type=int, default=200, help="timed gradient steps per network")
    parser.add_argument("--fill", type=int, default=2, help="episodes stored before timing")
    parser.add_argument("--episodes", type=int, default=1, help="timed training episodes")
    parser.add_argument("--probe-designs", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--out", type=Path, default=None, help="JSON file of the result")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not th.cuda.is_available():
        parser.error(f"--device {args.device}: CUDA is not available on this machine")
    th.set_num_threads(args.threads)
    started = time.perf_counter()
    result = {
        "device": args.device,
        "device_name": device_name(args.device),
        "cpu": cpu_name(),
        "torch": th.__version__,
        "torch_threads": th.get_num_threads(),
        "load_average_1min_before": os.getloadavg()[0],  # other processes on a shared machine
        "profile": "tenth",
        "env_id": "C2HalfCheetah-v0",
        "method": "c2",
        **measure(args),
    }
    result["benchmark_wall_s"] = time.perf_counter() - started
    width = max(map(len, result))
    for key, value in result.items():
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {text}")
    out = args.out or RESULTS / f"{args.device.replace(':', '')}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"written to {out}")
    return result


if __name__ == "__main__":
    main()
