"""Does a short TD3 run on C2Quadruped-v0 beat the best constant gait? (issue 12, part 4)

Usage: ``python benchmarks/quadruped_td3.py [--steps 15000] [--seeds 0 1 2] [--morph ...]
[--env-kwargs '{"normalize_joint_velocities": true}'] [--actor-squash inward]
[--noise normal|ou --noise-sigma 0.1 --noise-hold 20] [--eval-at 15000 ...] [--reference RETURN] [--save-dir DIR]``, or
``--neighbourhood '[[a0, a1, a2, a3], ...]'``

Trains stable-baselines3 TD3 (one torch thread, [256, 256] nets, 1000 random warm-up steps,
by default stock: Gaussian exploration noise 0.1, ``tanh`` actor) on one design (default: the
default robot) and evaluates the deterministic policy on 3 episodes of 1000 steps. The
reference is the best constant phase action found by a search over the classic gaits and 64
seeded random actions (one full episode each), refined by 32 Gaussian perturbations of the
best (``--reference`` skips the search and compares with a given return); the classic walk
gait is shown too. Returns use the env's default reward; x is the distance walked in 10 s
(m). For the policies it prints how constant their actions are (a good gait is a constant
action; TD3's actor tends to jitter or saturate).

Options for the diagnosis: ``--noise ou`` (exploration noise correlated over
``--noise-hold`` steps, stationary std ``--noise-sigma``); ``--actor-squash inward`` (the
actor's ``tanh`` passes gradients that pull a saturated output back into the box
unattenuated: :class:`c2algos.squash.InwardTanh`, the ``actor_squash`` option of
c2algos' TD3 family, swapped into stock TD3 here); ``--neighbourhood`` (no training: how sharp the return's peak is around each given constant
action; held perturbations of sd 0.1, each for one episode); ``--eval-at`` (also evaluate
after these step counts of the same run); the env's observation options through
``--env-kwargs``.

Findings (default design, 15k steps, best constant action 7950, walk 4026): stock TD3 returns
5898 / 4274 / 3808 (seeds 0-2) with a saturated actor (``tanh``'s derivative at the policy's
actions is 0 at the median step, so the actor stops following the critic; 84 % of its input
sensitivity comes from the unscaled hip velocities). ``--env-kwargs
'{"normalize_joint_velocities": true}' --actor-squash inward`` is the best setting found:
7246 / 6341 / 6841, still below the best constant action, which is a narrow peak
(``--neighbourhood``: held perturbations of sd 0.1 keep 47 % of its return, 66-70 % of the TD3
gaits'). The numbers and what did not help are in
``benchmarks/results/quadruped_fidelity/README.md``. The CAPS smoothness term (``--smoothness``)
and the held exploration noise (``--noise held``) measured there were removed from the script
(they are in its version of commit 81d1247).
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import TD3 as SB3TD3
from stable_baselines3.common.noise import (
    ActionNoise,
    NormalActionNoise,
    OrnsteinUhlenbeckActionNoise,
)

import c2envs  # noqa: F401  (registers the ids)
from c2algos.squash import InwardTanh
from c2envs.quadruped import GAITS

ENV_ID = "C2Quadruped-v0"


def make_noise(kind: str, sigma: float, hold: int) -> ActionNoise:
    """``normal``: white Gaussian (SB3's default choice); ``ou``: Ornstein-Uhlenbeck with
    correlation time ``hold`` steps and stationary std ``sigma``."""
    if kind == "normal":
        return NormalActionNoise(np.zeros(4), np.full(4, sigma))
    if kind == "ou":
        theta = 1.0 / hold  # per step (dt = 1)
        return OrnsteinUhlenbeckActionNoise(
            np.zeros(4), np.full(4, sigma * np.sqrt(2.0 * theta)), theta=theta, dt=1.0
        )
    raise ValueError(f"unknown noise {kind!r}")


def episode(env: gym.Env, policy, seed: int, trace: dict | None = None) -> tuple[float, float]:
    """Return and final x of one episode of ``policy(obs) -> action``; appends the actions and
    rewards to ``trace["actions"]`` and ``trace["rewards"]`` if given."""
    obs, _ = env.reset(seed=seed)
    ret, done = 0.0, False
    while not done:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        done = terminated or truncated
        if trace is not None:
            trace.setdefault("actions", []).append(action)
            trace.setdefault("rewards", []).append(reward)
    return ret, float(info["x_position"])


def best_constant_action(
    env: gym.Env, budget_episodes: int, seed: int = 0
) -> tuple[np.ndarray, float, float]:
    """Best constant action by one-episode return: gaits and random candidates, then local
    perturbations of the best. Also prints the best of the first ``budget_episodes``
    candidates, a search as long as the TD3 run."""
    rng = np.random.default_rng(seed)
    candidates = [*GAITS.values(), *rng.uniform(-1, 1, (64, 4))]
    scored = [(episode(env, lambda o, a=a: a, seed=0)[0], a) for a in candidates]
    budget = max(1, budget_episodes)
    print(
        f"best of the first {budget} candidates (TD3's budget in episodes): return "
        f"{max(r for r, _ in scored[:budget]):.0f}"
    )
    best_ret, best = max(scored, key=lambda s: s[0])
    for a in np.clip(best + rng.normal(0, 0.1, (32, 4)), -1, 1):
        ret = episode(env, lambda o, a=a: a, seed=0)[0]
        if ret > best_ret:
            best_ret, best = ret, a
    # Judge it on the same evaluation episodes as the policies.
    trace: dict = {}
    results = [episode(env, lambda o: best, seed=100 + k, trace=trace) for k in range(3)]
    rewards = np.array(trace["rewards"])
    print(
        f"reward per step under it: mean {rewards.mean():.2f}, std {rewards.std():.2f} (the "
        "noise a critic sees)"
    )
    return best, float(np.mean([r for r, _ in results])), float(np.mean([x for _, x in results]))


def neighbourhood(env: gym.Env, action: np.ndarray, n: int = 48, sd: float = 0.1) -> str:
    """The return of a constant ``action`` and of ``n`` Gaussian perturbations of it, each held
    for one episode: a narrow peak loses much of its return under small perturbations."""
    ret = float(np.mean([episode(env, lambda o: action, seed=100 + k)[0] for k in range(3)]))
    rng = np.random.default_rng(0)
    perturbed = np.clip(action + rng.normal(0.0, sd, (n, 4)), -1, 1)
    rets = np.array([episode(env, lambda o, a=a: a, seed=0)[0] for a in perturbed])
    return (
        f"{np.round(action, 2)}: return {ret:.0f}; {n} held perturbations (sd {sd}): mean "
        f"{rets.mean():.0f} ({rets.mean() / ret:.0%}), median {np.median(rets):.0f}, best "
        f"{rets.max():.0f} at {np.round(perturbed[rets.argmax()], 2)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=15_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--morph", type=float, nargs=6, default=None)
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="JSON object")
    parser.add_argument("--noise", choices=["normal", "ou"], default="normal")
    parser.add_argument("--noise-sigma", type=float, default=0.1)
    parser.add_argument("--noise-hold", type=int, default=20, help="steps (ou)")
    parser.add_argument(
        "--actor-squash",
        choices=["tanh", "inward"],
        default="tanh",
        help="inward: tanh forward, unattenuated gradient towards the inside of the box",
    )
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    parser.add_argument(
        "--reference",
        type=float,
        default=None,
        help="skip the constant-action search and compare with this return",
    )
    parser.add_argument(
        "--eval-at", type=int, nargs="*", default=[], help="also evaluate after these steps"
    )
    parser.add_argument("--save-dir", default=None, help="save each seed's model here")
    parser.add_argument(
        "--neighbourhood",
        type=json.loads,
        default=None,
        help="JSON list of constant actions: print the return around each, train nothing",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    env_kwargs = {"morph": args.morph, **args.env_kwargs}
    env = gym.make(ENV_ID, **env_kwargs)
    if args.neighbourhood is not None:
        for action in args.neighbourhood:
            print(neighbourhood(env, np.asarray(action, dtype=np.float64)), flush=True)
        return

    if args.reference is None:
        start = time.perf_counter()
        action, const_ret, const_x = best_constant_action(env, args.steps // 1000)
        print(
            f"best constant action {np.round(action, 2)}: return {const_ret:.0f}, x "
            f"{const_x:.2f} m (search {time.perf_counter() - start:.0f} s)"
        )
    else:
        const_ret = args.reference
        print(f"reference return {const_ret:.0f} (given, no search)")
    walk = [episode(env, lambda o: GAITS["walk"], seed=100 + k) for k in range(3)]
    walk_ret = float(np.mean([r for r, _ in walk]))
    print(f"walk gait: return {walk_ret:.0f}, x {np.mean([x for _, x in walk]):.2f} m")
    print(
        f"TD3: noise {args.noise} sigma {args.noise_sigma}"
        + (f" hold {args.noise_hold}" if args.noise != "normal" else "")
        + f", actor squash {args.actor_squash}, gamma {args.gamma}, lr {args.learning_rate}, "
        f"env kwargs {args.env_kwargs}",
        flush=True,
    )
    returns = []
    for seed in args.seeds:
        start = time.perf_counter()
        common = dict(
            learning_rate=args.learning_rate,
            gamma=args.gamma,
            learning_starts=1000,
            action_noise=make_noise(args.noise, args.noise_sigma, args.noise_hold),
            policy_kwargs={"net_arch": [256, 256]},
            seed=seed,
        )
        env_train = gym.make(ENV_ID, **env_kwargs)
        model = SB3TD3("MlpPolicy", env_train, **common)
        if args.actor_squash == "inward":
            model.actor.mu[-1] = InwardTanh()
            model.actor_target.mu[-1] = InwardTanh()
        checkpoints = sorted({*(n for n in args.eval_at if n < args.steps), args.steps})
        done_steps = 0
        for n in checkpoints:
            model.learn(n - done_steps, reset_num_timesteps=done_steps == 0)
            done_steps = n

            def policy(obs: np.ndarray, model: SB3TD3 = model) -> np.ndarray:
                return model.predict(obs, deterministic=True)[0]

            trace: dict = {}
            results = [episode(env, policy, seed=100 + k, trace=trace) for k in range(3)]
            ret = float(np.mean([r for r, _ in results]))
            x = float(np.mean([x for _, x in results]))
            actions = np.array(trace["actions"])
            print(
                f"TD3 seed {seed}, {n} steps: return {ret:.0f} ({ret / const_ret:.2f}x the "
                f"best constant action, {ret / walk_ret:.2f}x walk), x {x:.2f} m; actions: std "
                f"within the episodes {actions.std(axis=0).mean():.2f}, mean |change| per "
                f"step {np.abs(np.diff(actions, axis=0)).mean():.2f}, "
                f"{np.mean(np.abs(actions) > 0.95):.0%} within 0.05 of +-1, mean action "
                f"{np.round(actions.mean(axis=0), 2)} (train {time.perf_counter() - start:.0f} s)",
                flush=True,
            )
            if args.save_dir is not None:
                model.save(f"{args.save_dir}/td3_seed{seed}_{n}")
        returns.append(ret)
    print(
        f"TD3 mean over seeds {args.seeds}: return {np.mean(returns):.0f} "
        f"({np.mean(returns) / const_ret:.2f}x the best constant action)"
    )


if __name__ == "__main__":
    main()
