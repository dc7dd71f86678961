"""Speed of the co-design loop's parts: updates, design search, Q-surrogate (issue 11's numbers).

    python benchmarks/loop_speed.py [--net 256 256] [--updates 250] [--quality-seeds 10]
    python benchmarks/loop_speed.py --parts surrogate        # tables 3 and 4 only

Prints five tables, all on one torch thread, in one process:

1. the trainer's update phase (TD3BC on D_pop, then AdaptiveBCTD3 on D_ind, ``--updates``
   gradient steps each, batch 256, policy delay 2) in gradient steps/s: bf16 and fp32 of c2algos
   against two stock SB3 ``TD3`` on SB3 ``ReplayBuffer``s holding the same transitions (the
   SB3-based path). Rounds alternate between the three, and each ratio is the median of the
   per-round ratios, so load from other processes hits all alike. Targets: bf16 / fp32 >= 1.5,
   fp32 / stock >= 1.1.
2. one design iteration's search: 30 random + 30 GP-UCB steps (``gp-ucb``) on the Q-surrogate
   (32 states from D_init) of a population network, on C2HalfCheetah-v0 (6 design dimensions)
   and C2Ant-v0 (8), then the study saved for optuna-dashboard to a journal file or to SQLite
   (one transaction per trial: slow on this disk); median seconds over
   ``--search-iterations`` iterations. Target <= 2 s.
3. the Q-surrogate's throughput at ``--net`` in (state, design) evaluations per second, bf16
   and fp32 (256 states x 512 designs). Target >= 1e6/s in bf16.
4. the Spearman rank correlation of the bf16 and fp32 surrogate scores of 60 candidate designs
   (32 states) on a population network trained offline (TD3BC, ``--pop-steps`` gradient steps
   on episodes of five designs). Target >= 0.99.
5. the search's quality: the best value of Hartmann-6 (maximum 3.32237) found by 30 + 30 steps
   of ``gp-ucb`` and of ``gp-ucb-botorch`` (the BoTorch path it replaces) over
   ``--quality-seeds`` seeds. Target: ``gp-ucb`` at least as good.
6. the ceiling of table 1's bf16 ratio: a plain-PyTorch TD3 gradient step of the same shapes
   (C2HalfCheetah-v0's observation and action sizes, ``--net`` MLPs, batch 256, policy delay 2,
   fused Adam, one foreach Polyak update) with every tensor in bf16 (weights, Adam state,
   batch: no fp32 master weights, no casts) against the same step in fp32. No scheme that keeps
   fp32 weights and losses can gain more than this at this size. Rounds alternate; the ratio is
   the median of the per-round ratios.
7. the rollout's action choice per env step (``--parts rollout``): SB3's ``model.predict`` (what
   the rollouts called before issue 45; it walks every module to set eval mode each call)
   against :func:`c2algos._sb3.predict_actions` (the same actions, bit for bit, with eval mode
   set once per episode), beside one ``env.step`` of C2HalfCheetah-v0, an AdaptiveBCTD3 actor
   at ``--net``; the three are timed in alternation over ``--rounds`` rounds and the ratio is
   the median of the per-round ratios.
8. replay sampling (``--parts sampling``): a batch of 256 from D_pop of 100k transitions and a
   D_ind batch mixed 90/10 with it, the NumPy gather the buffers did before issue 45 (five
   ``torch.as_tensor`` columns per sample, the terminal mask computed per batch) against the
   device-resident gather (indices to the device, ``index_select`` of precomputed columns),
   both on the CPU; rounds alternate, the ratio is the median of the per-round ratios. Then the
   sampling of a ``train()`` call pair (``--updates`` steps of the population on D_pop, then
   of the individual on the mixed D_ind), step by step with ``sample()`` (indices copied to
   the device per sample, as before the block sampling) against
   :func:`c2algos.batches.step_batches` (a call's indices drawn first, in the same order, and
   copied to the device once), the same rows; alternating rounds likewise.
9. stacked updates (``--parts stacked``): ``--updates`` shared gradient steps of the
   population (TD3BC on D_pop) and the individual (AdaptiveBCTD3), ``--net``, batch 256, as
   ``c2algos.stacked.stacked_train`` against the two ``train()`` calls one after the other (the
   default); rounds alternate, the ratio is the median of the per-round ratios.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import optuna
import torch as th
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend
from scipy.stats import spearmanr
from stable_baselines3 import TD3 as SB3TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.logger import configure
from torch.nn import functional as F

import c2envs  # noqa: F401  (registers the C2 envs)
from c2algos import TD3BC, AdaptiveBCTD3, copy_weights
from c2algos.codesign.buffers import GrowingReplayBuffer
from c2algos.codesign.search import optuna_search
from c2algos.codesign.surrogate import QSurrogate

# Hartmann-6 (Dixon & Szego), maximised here: its maximum is 3.32237.
_H_ALPHA = np.array([1.0, 1.2, 3.0, 3.2])
_H_A = np.array(
    [
        [10, 3, 17, 3.5, 1.7, 8],
        [0.05, 10, 17, 0.1, 8, 14],
        [3, 3.5, 1.7, 10, 17, 8],
        [17, 8, 0.05, 10, 0.1, 14],
    ]
)
_H_P = 1e-4 * np.array(
    [
        [1312, 1696, 5569, 124, 8283, 5886],
        [2329, 4135, 8307, 3736, 1004, 9991],
        [2348, 1451, 3522, 2883, 3047, 6650],
        [4047, 8828, 8732, 5743, 1091, 381],
    ]
)


PARTS = ("updates", "search", "surrogate", "quality", "ceiling", "rollout", "sampling", "stacked")


def hartmann6(x: np.ndarray) -> np.ndarray:
    x = np.atleast_2d(x)
    return (_H_ALPHA * np.exp(-(_H_A * (x[:, None, :] - _H_P) ** 2).sum(axis=-1))).sum(axis=-1)


def collect(env_id: str, n_designs: int, steps: int, seed: int) -> tuple[gym.Env, dict]:
    """Random-action episodes on the default design and ``n_designs - 1`` random ones."""
    env = gym.make(env_id, max_episode_steps=steps)
    rng = np.random.default_rng(seed)
    space = env.unwrapped.morph_space
    rows: dict[str, list] = {k: [] for k in ("obs", "next", "act", "rew", "done", "timeout")}
    first_states = []
    for i in range(n_designs):
        env.unwrapped.set_morph(
            env.unwrapped.default_morph if i == 0 else rng.uniform(space.low, space.high)
        )
        obs, _ = env.reset(seed=seed + i)
        first_states.append(obs)
        for _ in range(steps):
            action = rng.uniform(-1, 1, env.action_space.shape)
            low, high = env.action_space.low, env.action_space.high
            nxt, reward, terminated, truncated, _ = env.step(low + (action + 1) * (high - low) / 2)
            for key, value in zip(
                rows, (obs, nxt, action, reward, terminated or truncated, truncated), strict=True
            ):
                rows[key].append(value)
            obs = nxt
            if terminated or truncated:
                obs, _ = env.reset()
                first_states.append(obs)
    data = {k: np.asarray(v, np.float32) for k, v in rows.items()}
    data["first_states"] = np.asarray(first_states, np.float32)
    return env, data


def growing_buffer(env: gym.Env, data: dict) -> GrowingReplayBuffer:
    buffer = GrowingReplayBuffer(1_000_000, env.observation_space, env.action_space, "cpu")
    buffer.extend(
        data["obs"], data["next"], data["act"], data["rew"], data["done"], data["timeout"]
    )
    return buffer


def sb3_buffer(env: gym.Env, data: dict) -> ReplayBuffer:
    n = len(data["obs"])
    buffer = ReplayBuffer(n, env.observation_space, env.action_space, "cpu")
    for name, key in (
        ("observations", "obs"),
        ("next_observations", "next"),
        ("actions", "act"),
        ("rewards", "rew"),
        ("dones", "done"),
        ("timeouts", "timeout"),
    ):
        getattr(buffer, name)[:, 0] = data[key].reshape(getattr(buffer, name)[:, 0].shape)
    buffer.full = True
    return buffer


def learner_kwargs(net: list[int], precision: str | None) -> dict:
    kwargs = dict(
        learning_rate=3e-4,
        buffer_size=1,
        learning_starts=0,
        batch_size=256,
        policy_delay=2,
        policy_kwargs=dict(net_arch=list(net)),
        seed=0,
        device="cpu",
    )
    return kwargs if precision is None else {**kwargs, "precision": precision}


def update_throughput(net: list[int], updates: int, rounds: int) -> dict[str, list[float]]:
    env, data = collect("C2HalfCheetah-v0", n_designs=1, steps=1000, seed=0)
    pairs = {}
    for precision in ("bf16", "fp32"):
        population = TD3BC("MlpPolicy", env, **learner_kwargs(net, precision))
        individual = AdaptiveBCTD3("MlpPolicy", env, **learner_kwargs(net, precision))
        population.replay_buffer, individual.replay_buffer = (
            growing_buffer(env, data),
            growing_buffer(env, data),
        )
        pairs[precision] = (population, individual)
    pairs["stock"] = tuple(SB3TD3("MlpPolicy", env, **learner_kwargs(net, None)) for _ in range(2))
    for model in pairs["stock"]:
        model.replay_buffer = sb3_buffer(env, data)
    for models in pairs.values():
        for model in models:
            model.set_logger(configure(None, []))
            model.train(gradient_steps=20, batch_size=256)  # warm-up: allocations, first logs
    rates: dict[str, list[float]] = {name: [] for name in pairs}
    for round_idx in range(rounds):
        names = list(pairs)
        for name in names[round_idx % 3 :] + names[: round_idx % 3]:
            start = time.perf_counter()
            for model in pairs[name]:
                model.train(gradient_steps=updates, batch_size=256)
            rates[name].append(2 * updates / (time.perf_counter() - start))
    env.close()
    return rates


def plain_td3_rate(
    dtype: th.dtype, net: list[int], obs_dim: int, act_dim: int, steps: int
) -> float:
    """Gradient steps/s of a plain-PyTorch TD3 step (batch 256) with every tensor in ``dtype``."""

    def mlp(inputs: int, outputs: int, *tail: th.nn.Module) -> th.nn.Sequential:
        layers: list[th.nn.Module] = []
        for width in net:
            layers += [th.nn.Linear(inputs, width), th.nn.ReLU(inplace=True)]
            inputs = width
        return th.nn.Sequential(*layers, th.nn.Linear(inputs, outputs), *tail).to(dtype)

    actor, q1, q2 = mlp(obs_dim, act_dim, th.nn.Tanh()), *(mlp(obs_dim + act_dim, 1) for _ in "12")
    actor_t, q1_t, q2_t = (copy.deepcopy(m).requires_grad_(False) for m in (actor, q1, q2))
    actor_opt = th.optim.Adam(actor.parameters(), 3e-4, fused=True)
    critic_opt = th.optim.Adam([*q1.parameters(), *q2.parameters()], 3e-4, fused=True)
    actor_params = list(actor.parameters())
    online = [p for m in (actor, q1, q2) for p in m.parameters()]
    target = [p for m in (actor_t, q1_t, q2_t) for p in m.parameters()]
    obs, next_obs = th.randn(2, 256, obs_dim, dtype=dtype)
    actions, rewards = th.rand(256, act_dim, dtype=dtype) * 2 - 1, th.randn(256, 1, dtype=dtype)
    start = time.perf_counter()
    for step in range(steps):
        with th.no_grad():
            noise = (0.2 * th.randn_like(actions)).clamp_(-0.5, 0.5)
            next_sa = th.cat([next_obs, (actor_t(next_obs) + noise).clamp_(-1, 1)], dim=1)
            y = rewards + 0.99 * th.min(q1_t(next_sa), q2_t(next_sa))
        sa = th.cat([obs, actions], dim=1)
        critic_loss = F.mse_loss(q1(sa), y) + F.mse_loss(q2(sa), y)
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        if step % 2 == 0:
            actor_loss = -q1(th.cat([obs, actor(obs)], dim=1)).mean()
            actor_opt.zero_grad()
            actor_loss.backward(inputs=actor_params)
            actor_opt.step()
            th._foreach_lerp_(target, online, 0.005)
    return steps / (time.perf_counter() - start)


def population(
    env_id: str, net: list[int], steps: int, precision: str
) -> tuple[TD3BC, dict, gym.Env]:
    env, data = collect(env_id, n_designs=5, steps=1000, seed=1)
    model = TD3BC("MlpPolicy", env, **learner_kwargs(net, precision))
    model.set_logger(configure(None, []))
    model.learn_offline(growing_buffer(env, data), gradient_steps=steps)
    return model, data, env


def storages(folder: Path) -> dict[str, optuna.storages.BaseStorage]:
    """A journal file and an SQLite database in ``folder`` (optuna-dashboard reads both)."""
    return {
        "journal": JournalStorage(JournalFileBackend(str(folder / "optuna.journal"))),
        "sqlite": optuna.storages.RDBStorage(f"sqlite:///{folder / 'optuna.db'}"),
    }


def search_seconds(env_id: str, net: list[int], iterations: int, pop_steps: int) -> list[dict]:
    """Per iteration: surrogate + search seconds, and the study's save to each storage."""
    model, data, env = population(env_id, net, pop_steps, "bf16")
    space, names = env.unwrapped.morph_space, list(env.unwrapped.morph_names)
    obs_dim = env.observation_space.shape[0]
    rng = np.random.default_rng(0)
    timings = []
    with tempfile.TemporaryDirectory() as tmp:
        for it in range(iterations):
            timing = {}
            for name, storage in storages(Path(tmp)).items():
                start = time.perf_counter()
                states = data["first_states"][rng.integers(0, len(data["first_states"]), 32)]
                surrogate = QSurrogate(model, states, slice(obs_dim - len(names), obs_dim))
                result = optuna_search(
                    surrogate,
                    names,
                    space.low,
                    space.high,
                    sampler="gp-ucb",
                    seed=it,
                    n_random=30,
                    n_guided=30,
                    storage=storage,
                    study_name=f"iteration-{it:03d}",
                )
                timing[f"total {name}"] = time.perf_counter() - start
                timing[f"save {name}"] = result.timing_s["save"]
                timing["search"] = result.timing_s["search"]
            timings.append(timing)
    env.close()
    return timings


def fp32_copy(model: TD3BC) -> TD3BC:
    """The same networks in an fp32 model."""
    fp32 = TD3BC.from_spaces(
        model.observation_space,
        model.action_space,
        **learner_kwargs(model.policy.net_arch, "fp32"),
    )
    copy_weights(model, fp32)
    return fp32


def surrogate_rates(model: TD3BC, obs_dim: int, n_morph: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    states = rng.normal(size=(256, obs_dim)).astype(np.float32)
    designs = rng.uniform(0.5, 1.5, size=(512, n_morph))
    fp32 = fp32_copy(model)
    rates: dict[str, list[float]] = {"bf16": [], "fp32": []}
    surrogates = {
        name: QSurrogate(m, states, slice(obs_dim - n_morph, obs_dim))
        for name, m in (("bf16", model), ("fp32", fp32))
    }
    for surrogate in surrogates.values():
        surrogate(designs[:16])
    for _ in range(5):  # the best of 5 rounds: the one least disturbed by other processes
        for name, surrogate in surrogates.items():
            start = time.perf_counter()
            surrogate(designs)
            rates[name].append(len(states) * len(designs) / (time.perf_counter() - start))
    return {name: max(values) for name, values in rates.items()}


def spearman_bf16_fp32(model: TD3BC, data: dict, env: gym.Env) -> float:
    obs_dim, n_morph = env.observation_space.shape[0], len(env.unwrapped.morph_names)
    space = env.unwrapped.morph_space
    rng = np.random.default_rng(2)
    states = data["first_states"][rng.integers(0, len(data["first_states"]), 32)]
    candidates = rng.uniform(space.low, space.high, size=(60, n_morph))
    fp32 = fp32_copy(model)
    morph = slice(obs_dim - n_morph, obs_dim)
    scores = [QSurrogate(m, states, morph)(candidates) for m in (model, fp32)]
    return float(spearmanr(scores[0], scores[1]).statistic)


def search_quality(seeds: int) -> dict[str, list[float]]:
    best: dict[str, list[float]] = {"gp-ucb": [], "gp-ucb-botorch": []}
    names = [f"x{i}" for i in range(6)]
    for seed in range(seeds):
        for sampler in best:
            result = optuna_search(
                hartmann6,
                names,
                np.zeros(6),
                np.ones(6),
                sampler=sampler,
                seed=seed,
                n_random=30,
                n_guided=30,
                storage=None,
                study_name="hartmann",
            )
            best[sampler].append(result.best_value)
    return best


def row(benchmark: str, ours: float, stock=None, ratio=None, target: str = "") -> dict:
    """A summary row for ``run_all.py``."""
    return {"benchmark": benchmark, "ours": ours, "stock": stock, "ratio": ratio, "target": target}


def main(argv: list[str] | None = None) -> list[dict]:
    """Print the tables; return the summary rows for ``run_all.py``."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--net", type=int, nargs="+", default=[256, 256])
    parser.add_argument("--updates", type=int, default=250, help="gradient steps per learner")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--search-iterations", type=int, default=5)
    parser.add_argument("--pop-steps", type=int, default=2000, help="TD3BC offline steps")
    parser.add_argument("--quality-seeds", type=int, default=10)
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=PARTS,
        default=list(PARTS),
        help="which tables: updates (1), search (2), surrogate (3, 4), quality (5), ceiling (6), "
        "rollout (7), sampling (8), stacked (9)",
    )
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    print(f"torch {th.__version__}, threads: {th.get_num_threads()}, net {args.net}")
    rows = []

    if "updates" in args.parts:
        rows += updates_table(args)
    if "search" in args.parts:
        rows += search_table(args)
    if "surrogate" in args.parts:
        rows += surrogate_table(args)
    if "quality" in args.parts and args.quality_seeds:
        rows += quality_table(args)
    if "ceiling" in args.parts:
        rows += ceiling_table(args)
    if "rollout" in args.parts:
        rows += rollout_table(args)
    if "sampling" in args.parts:
        rows += sampling_table(args)
    if "stacked" in args.parts:
        rows += stacked_table(args)
    return rows


def rollout_rates(net: list[int], steps: int, rounds: int) -> dict[str, list[float]]:
    """Microseconds per step of SB3's predict, of predict_actions and of env.step, per round."""
    from c2algos._sb3 import predict_actions

    env = gym.make("C2HalfCheetah-v0")
    model = AdaptiveBCTD3("MlpPolicy", env, policy_kwargs={"net_arch": net}, device="cpu")
    policy = model.policy
    obs, _ = env.reset(seed=0)
    states = [obs]
    for _ in range(steps - 1):
        obs, *_ = env.step(env.action_space.sample())
        states.append(obs)

    def sb3(state):
        action, _ = model.predict(state, deterministic=True)
        return policy.scale_action(action)

    def lean(state):
        return policy.scale_action(predict_actions(policy, state, True))

    actions = [np.clip(sb3(s), -1, 1) for s in states]
    assert all(
        np.array_equal(a, np.clip(lean(s), -1, 1)) for a, s in zip(actions, states, strict=True)
    )

    def timed(name: str) -> float:
        env.reset(seed=0)
        policy.set_training_mode(False)
        start = time.perf_counter()
        if name == "env.step":
            for action in actions:
                env.step(action)
        else:
            act = sb3 if name == "predict" else lean
            for state in states:
                act(state)
        return (time.perf_counter() - start) / steps * 1e6

    names = ["predict", "predict_actions", "env.step"]
    times: dict[str, list[float]] = {name: [] for name in names}
    for round_idx in range(rounds):
        for name in names[round_idx % 3 :] + names[: round_idx % 3]:
            times[name].append(timed(name))
    env.close()
    return times


def rollout_table(args: argparse.Namespace) -> list[dict]:
    times = rollout_rates(args.net, 1000, args.rounds)
    ratio = statistics.median(
        p / q for p, q in zip(times["predict"], times["predict_actions"], strict=True)
    )
    medians = {name: statistics.median(values) for name, values in times.items()}
    print(f"\n7. rollout action choice per step, AdaptiveBCTD3 actor {args.net}, microseconds")
    for name, value in medians.items():
        print(f"   {name:<16} {value:8.1f}")
    print(f"   predict / predict_actions: {ratio:.2f}x")
    print(
        "   action choice / env.step: "
        f"{medians['predict'] / medians['env.step']:.2f} before, "
        f"{medians['predict_actions'] / medians['env.step']:.2f} after"
    )
    return [row(f"rollout action choice us/step, predict_actions vs SB3 predict, net {args.net}",
                medians["predict_actions"], medians["predict"], ratio)]  # fmt: skip


def updates_table(args: argparse.Namespace) -> list[dict]:
    rows = []
    rates = update_throughput(args.net, args.updates, args.rounds)
    bf16_ratio = statistics.median(b / f for b, f in zip(rates["bf16"], rates["fp32"], strict=True))
    fp32_ratio = statistics.median(
        f / s for f, s in zip(rates["fp32"], rates["stock"], strict=True)
    )
    print(f"\n1. trainer update phase (TD3BC + AdaptiveBCTD3), net {args.net}, batch 256, steps/s")
    for name, label in (
        ("bf16", "c2algos bf16"),
        ("fp32", "c2algos fp32"),
        ("stock", "2x SB3 TD3"),
    ):
        print(f"   {label:<14} {statistics.median(rates[name]):8.1f}")
    print(f"   bf16 / fp32:  {bf16_ratio:.2f}x (target >= 1.5)")
    print(f"   fp32 / stock: {fp32_ratio:.2f}x (target >= 1.1)")
    medians = {name: statistics.median(values) for name, values in rates.items()}
    rows.append(row(f"trainer updates/s bf16 vs fp32, net {args.net}", medians["bf16"],
                    medians["fp32"], bf16_ratio, "ratio >= 1.5"))  # fmt: skip
    rows.append(row(f"trainer updates/s fp32 vs SB3 TD3, net {args.net}", medians["fp32"],
                    medians["stock"], fp32_ratio, "ratio >= 1.1"))  # fmt: skip
    return rows


def ceiling_table(args: argparse.Namespace) -> list[dict]:
    env = gym.make("C2HalfCheetah-v0")
    dims = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    rates: dict[th.dtype, list[float]] = {th.bfloat16: [], th.float32: []}
    for round_idx in range(args.rounds):
        for dtype in list(rates)[round_idx % 2 :] + list(rates)[: round_idx % 2]:
            rates[dtype].append(plain_td3_rate(dtype, args.net, *dims, 2 * args.updates))
    pairs = zip(rates[th.bfloat16], rates[th.float32], strict=True)
    ratio = statistics.median(b / f for b, f in pairs)
    bf16, fp32 = (statistics.median(rates[d]) for d in (th.bfloat16, th.float32))
    print(f"\n6. ceiling: plain-PyTorch TD3 step, all bf16 vs all fp32, net {args.net}, batch 256")
    print(f"   all bf16 {bf16:8.1f} steps/s, all fp32 {fp32:8.1f} steps/s: {ratio:.2f}x")
    return [row(f"plain TD3 step all-bf16 vs fp32 (ceiling), net {args.net}", bf16, fp32, ratio)]


def search_table(args: argparse.Namespace) -> list[dict]:
    rows = []
    print("\n2. design search, 30 random + 30 GP-UCB on the Q-surrogate (32 states), seconds")
    print("   (median per iteration: surrogate + search, then the study saved to a journal file")
    print("   or to SQLite; target <= 2 s)")
    for env_id in ("C2HalfCheetah-v0", "C2Ant-v0"):
        timings = search_seconds(env_id, args.net, args.search_iterations, pop_steps=200)
        median = {key: statistics.median(t[key] for t in timings) for key in timings[0]}
        print(
            f"   {env_id:<18} search {median['search']:.2f}; total with journal "
            f"{median['total journal']:.2f} (save {median['save journal']:.2f}), with SQLite "
            f"{median['total sqlite']:.2f} (save {median['save sqlite']:.2f})"
        )
        for name in ("journal", "sqlite"):
            rows.append(
                row(
                    f"design search s/iteration, {env_id}, {name}",
                    median[f"total {name}"],
                    target="<= 2 s",
                )  # fmt: skip
            )
    return rows


def surrogate_table(args: argparse.Namespace) -> list[dict]:
    rows = []
    model, data, env = population("C2HalfCheetah-v0", args.net, args.pop_steps, "bf16")
    obs_dim, n_morph = env.observation_space.shape[0], len(env.unwrapped.morph_names)
    print(f"\n3. Q-surrogate throughput, net {args.net}, (state, design) evaluations/s")
    surrogate = surrogate_rates(model, obs_dim, n_morph)
    for name, rate in surrogate.items():
        print(f"   {name}: {rate:10.3g}/s" + (" (target >= 1e6/s)" if name == "bf16" else ""))
    bf16, fp32 = surrogate["bf16"], surrogate["fp32"]
    rows.append(row(f"surrogate evals/s bf16, net {args.net}", bf16, fp32, bf16 / fp32, ">= 1e6/s"))

    rho = spearman_bf16_fp32(model, data, env)
    env.close()
    print(
        f"\n4. Spearman of bf16 vs fp32 surrogate scores, 60 candidates: {rho:.4f} (target >= 0.99)"
    )
    rows.append(row("surrogate ranking bf16 vs fp32 (Spearman, 60 designs)", rho, target=">= 0.99"))
    return rows


def quality_table(args: argparse.Namespace) -> list[dict]:
    rows = []
    best = search_quality(args.quality_seeds)
    print(f"\n5. Hartmann-6 best value (max 3.32237), 30 + 30 steps, {args.quality_seeds} seeds")
    for sampler, values in best.items():
        stats = f"mean {np.mean(values):.4f}  median {np.median(values):.4f}"
        print(f"   {sampler:<15} {stats}  min {np.min(values):.4f}")
    wins = sum(a >= b for a, b in zip(best["gp-ucb"], best["gp-ucb-botorch"], strict=True))
    print(f"   gp-ucb >= gp-ucb-botorch on {wins} of {args.quality_seeds} seeds")
    ours, stock = float(np.mean(best["gp-ucb"])), float(np.mean(best["gp-ucb-botorch"]))
    rows.append(row("Hartmann-6 best value, gp-ucb vs BoTorch (mean)", ours, stock,
                    target="ours >= stock"))  # fmt: skip
    return rows


def numpy_samples(buffer: GrowingReplayBuffer, batch_inds: np.ndarray) -> tuple[th.Tensor, ...]:
    """The gather of the buffers before issue 45 (NumPy rows, then one tensor per column)."""
    terminal = buffer.dones[batch_inds] * (1.0 - buffer.timeouts[batch_inds])
    columns = (
        buffer.observations[batch_inds, 0],
        buffer.actions[batch_inds, 0],
        buffer.next_observations[batch_inds, 0],
        terminal,
        buffer.rewards[batch_inds],
    )
    return tuple(buffer.to_torch(column, copy=False) for column in columns)


def sampling_table(args: argparse.Namespace) -> list[dict]:
    from c2algos.batches import step_batches
    from c2algos.codesign.buffers import MixedSampler

    env = gym.make("C2HalfCheetah-v0")
    rng = np.random.default_rng(0)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]

    def filled(n: int) -> GrowingReplayBuffer:
        buffer = GrowingReplayBuffer(n, env.observation_space, env.action_space, "cpu")
        obs = rng.normal(size=(n, obs_dim))
        buffer.extend(obs, obs, rng.uniform(-1, 1, (n, act_dim)), rng.normal(size=n),
                      rng.random(n) < 0.01, np.zeros(n))  # fmt: skip
        return buffer

    d_pop, d_ind = filled(100_000), filled(20_000)
    mixed = MixedSampler(d_ind, d_pop, 0.1)
    batches = 2000

    def timed(lean: bool) -> float:
        np.random.seed(0)
        start = time.perf_counter()
        for _ in range(batches):
            for buffer, n in ((d_pop, 256), (d_ind, 230), (d_pop, 26)):
                inds = np.random.randint(0, buffer.size(), size=n)
                parts = (
                    buffer.gather(th.as_tensor(inds, device=buffer.device))
                    if lean
                    else numpy_samples(buffer, inds)
                )
            del parts
        return (time.perf_counter() - start) / batches * 1e6

    np.random.seed(0)
    mixed.sample(256)  # the sampler itself runs (same rows either way: test_buffers.py)
    times: dict[bool, list[float]] = {False: [], True: []}
    for round_idx in range(args.rounds):
        for lean in (False, True) if round_idx % 2 else (True, False):
            times[lean].append(timed(lean))
    ratio = statistics.median(b / a for a, b in zip(times[True], times[False], strict=True))
    before, after = statistics.median(times[False]), statistics.median(times[True])
    print("\n8. replay sampling per gradient-step pair (D_pop 256 + D_ind 230/26), microseconds")
    print(f"   NumPy gather (before) {before:8.1f}, device gather (after) {after:8.1f}")
    print(f"   before / after: {ratio:.2f}x")
    rows = [row("replay sampling us per step pair, device gather vs NumPy gather (CPU)",
                after, before, ratio)]  # fmt: skip

    kwargs = {"buffer_size": 1, "policy_kwargs": {"net_arch": [8]}, "device": "cpu"}
    population = TD3BC.from_spaces(env.observation_space, env.action_space, **kwargs)
    individual = AdaptiveBCTD3.from_spaces(env.observation_space, env.action_space, **kwargs)
    population.replay_buffer, individual.replay_buffer = d_pop, mixed
    env.close()
    steps = args.updates

    def timed_calls(blockwise: bool) -> float:
        np.random.seed(0)
        start = time.perf_counter()
        for model in (population, individual):
            if blockwise:
                for (batch,) in step_batches([model], steps, 256):
                    del batch
            else:
                for _ in range(steps):
                    batch = model.replay_buffer.sample(256)
        return (time.perf_counter() - start) / steps * 1e6

    calls: dict[bool, list[float]] = {False: [], True: []}
    for round_idx in range(args.rounds):
        for blockwise in (False, True) if round_idx % 2 else (True, False):
            calls[blockwise].append(timed_calls(blockwise))
    ratio = statistics.median(b / a for a, b in zip(calls[True], calls[False], strict=True))
    before, after = statistics.median(calls[False]), statistics.median(calls[True])
    print(f"   a train() call pair ({steps} + {steps} steps), us per step pair:")
    print(f"   sample() per step (before) {before:8.1f}, step_batches (after) {after:8.1f}")
    print(f"   before / after: {ratio:.2f}x")
    rows.append(row("replay sampling us per step pair in train(), block vs per step (CPU)",
                    after, before, ratio))  # fmt: skip
    return rows


def stacked_table(args: argparse.Namespace) -> list[dict]:
    from c2algos.stacked import stacked_train

    env, data = collect("C2HalfCheetah-v0", 3, 2000, 0)
    kwargs = learner_kwargs(args.net, None)
    population = TD3BC("MlpPolicy", env, **kwargs)
    individual = AdaptiveBCTD3("MlpPolicy", env, **kwargs)
    for model in (population, individual):
        model.replay_buffer = growing_buffer(env, data)
        model.set_logger(configure(None, []))
    models = [population, individual]

    def timed(stacked: bool) -> float:
        start = time.perf_counter()
        if stacked:
            stacked_train(models, args.updates, 256)
        else:
            for model in models:
                model.train(gradient_steps=args.updates, batch_size=256)
        return args.updates / (time.perf_counter() - start)

    timed(True), timed(False)  # warm-up
    rates: dict[bool, list[float]] = {False: [], True: []}
    for round_idx in range(args.rounds):
        for stacked in (False, True) if round_idx % 2 else (True, False):
            rates[stacked].append(timed(stacked))
    env.close()
    ratio = statistics.median(s / o for s, o in zip(rates[True], rates[False], strict=True))
    stacked, alone = statistics.median(rates[True]), statistics.median(rates[False])
    print(f"\n9. stacked updates (TD3BC + AdaptiveBCTD3), net {args.net}, batch 256, step pairs/s")
    print(f"   one by one {alone:8.1f}, stacked {stacked:8.1f}: {ratio:.2f}x")
    return [row(f"step pairs/s stacked vs one by one, net {args.net}", stacked, alone, ratio)]


if __name__ == "__main__":
    main()
