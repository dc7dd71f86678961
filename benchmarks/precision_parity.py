"""Learning parity of bf16 and fp32 (issue 11, item 5): same learning curve, faster updates.

TD3 and AdaptiveBCTD3 (c2algos, default beta rule) learn online on C2HalfCheetah-v0 at its
default design for ``--steps`` env steps (one gradient step per env step after
``--learning-starts``), [256, 256] networks, batch 256, Adam 3e-4, exploration N(0, 0.1), one
torch thread. Each run ends with ``--eval-episodes`` deterministic episodes. Runs alternate
precisions seed by seed, and each finished run is appended to ``--out`` (JSON lines), so an
interrupted sweep keeps what it did and a rerun skips it. The table says whether every bf16
final return lies within the fp32 seeds' range [min, max], and gives Welch's p-value of the
difference of the means over seeds.

    nice -n 10 python benchmarks/precision_parity.py                     # 50k steps, 5 seeds
    python benchmarks/precision_parity.py --algos TD3 --seeds 0 1 --steps 20000
    python benchmarks/precision_parity.py --report                       # table only
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from scipy.stats import ttest_ind
from stable_baselines3.common.noise import NormalActionNoise

import c2envs  # noqa: F401  (registers C2HalfCheetah-v0)
from c2algos import TD3, AdaptiveBCTD3

ALGOS = {"TD3": TD3, "AdaptiveBCTD3": AdaptiveBCTD3}
DEFAULT_OUT = Path(__file__).parent / "results" / "precision_parity.jsonl"


def evaluate(model, env_id: str, episodes: int, seed: int) -> list[float]:
    env, returns = gym.make(env_id), []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(model.predict(obs)[0])
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    env.close()
    return returns


def run_one(args: argparse.Namespace, algo: str, precision: str, seed: int) -> dict:
    env = gym.make(args.env)
    action_dim = env.action_space.shape[0]
    model = ALGOS[algo](
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        batch_size=256,
        learning_starts=args.learning_starts,
        action_noise=NormalActionNoise(np.zeros(action_dim), 0.1 * np.ones(action_dim)),
        policy_kwargs=dict(net_arch=[256, 256]),
        precision=precision,
        seed=seed,
        device="cpu",
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    learn_s = time.perf_counter() - start
    returns = evaluate(model, args.env, args.eval_episodes, seed=10_000 + 100 * seed)
    env.close()
    return {
        "algo": algo,
        "precision": precision,
        "seed": seed,
        "steps": args.steps,
        "env": args.env,
        "eval_return": float(np.mean(returns)),
        "eval_returns": returns,
        "learn_s": learn_s,
        "beta": getattr(model, "beta", None),
    }


def report(rows: list[dict]) -> None:
    columns = f"{'algo':<15}{'precision':<10}{'final eval returns (per seed)':<42}"
    print(f"{columns}{'mean':>9}{'learn s':>10}")
    for algo in ALGOS:
        by_precision = {
            p: sorted(
                (r for r in rows if r["algo"] == algo and r["precision"] == p),
                key=lambda r: r["seed"],
            )
            for p in ("fp32", "bf16")
        }
        for precision, runs in by_precision.items():
            if not runs:
                continue
            cells = ", ".join(f"s{r['seed']}: {r['eval_return']:.0f}" for r in runs)
            mean = np.mean([r["eval_return"] for r in runs])
            seconds = np.mean([r["learn_s"] for r in runs])
            print(f"{algo:<15}{precision:<10}{cells:<42}{mean:>9.0f}{seconds:>10.0f}")
        fp32 = [r["eval_return"] for r in by_precision["fp32"]]
        bf16 = [r["eval_return"] for r in by_precision["bf16"]]
        if fp32 and bf16:
            low, high = min(fp32), max(fp32)
            inside = all(low <= b <= high for b in bf16)
            print(
                f"{'':<15}bf16 within the fp32 range [{low:.0f}, {high:.0f}]: "
                f"{'yes' if inside else 'no'} ({len(fp32)} fp32, {len(bf16)} bf16 seeds)"
            )
            if min(len(fp32), len(bf16)) >= 2:
                p_value = ttest_ind(bf16, fp32, equal_var=False).pvalue
                print(f"{'':<15}bf16 vs fp32 means, Welch's t-test over seeds: p = {p_value:.2f}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="C2HalfCheetah-v0")
    parser.add_argument("--algos", nargs="+", default=list(ALGOS), choices=list(ALGOS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--learning-starts", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--report", action="store_true", help="print the table of --out only")
    args = parser.parse_args(argv)
    th.set_num_threads(1)

    rows = []
    if args.out.exists():
        rows = [json.loads(line) for line in args.out.read_text().splitlines() if line.strip()]
    if not args.report:
        done = {(r["algo"], r["precision"], r["seed"], r["steps"], r["env"]) for r in rows}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        for algo in args.algos:
            for seed in args.seeds:
                for precision in ("fp32", "bf16"):
                    if (algo, precision, seed, args.steps, args.env) in done:
                        continue
                    row = run_one(args, algo, precision, seed)
                    print(json.dumps(row), flush=True)
                    with args.out.open("a") as out:
                        out.write(json.dumps(row) + "\n")
                    rows.append(row)
    report([r for r in rows if r["steps"] == args.steps and r["env"] == args.env])


if __name__ == "__main__":
    main()
