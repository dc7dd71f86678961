"""The concurrent-network trainer: the inner loop of Algorithm 1 for one design at a time.

Per training episode: the individual policy (with exploration) collects one episode; its
transitions go to D_ind and D_pop and its first state to D_init; beta is updated from the
episode return (Eq. 13); then the population network takes ``pop_updates_per_episode``
gradient steps on D_pop (Eq. 9) and the individual ``ind_updates_per_episode`` on D_ind
(Eq. 12). Both networks see the design through the observation (its last entries).

The trainer talks to the env only through Gymnasium and the design-space contract
(``env.unwrapped.set_morph``, ``morph_names``): any env that follows it plugs in.
"""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger, configure

from c2algos._sb3 import predict_actions
from c2algos.codesign.buffers import (
    TRANSITION_KEYS,
    GrowingReplayBuffer,
    MixedSampler,
    StateBuffer,
)
from c2algos.codesign.config import RunConfig
from c2algos.codesign.methods import LEARNERS, MethodSpec
from c2algos.codesign.surrogate import QSurrogate
from c2algos.stacked import stacked_train, stacking_problem
from c2algos.weights import copy_weights

Chunk = dict[str, np.ndarray]


def make_logger(folder: Path | None) -> Logger:
    """SB3 logger writing CSV (and TensorBoard when installed) to ``folder`` (``None``: one
    that writes nothing and makes no folder, where SB3's ``configure`` makes a temporary one)."""
    if folder is None:
        return Logger(folder=None, output_formats=[])
    formats = ["csv"]
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        pass
    return configure(str(folder), formats)


def rollout(
    env: gym.Env,
    model: BaseAlgorithm,
    seed: int,
    noise: tuple[np.random.Generator, float] | None = None,
    timing: dict[str, float] | None = None,
) -> Chunk:
    """One episode of ``model`` on ``env`` from ``reset(seed=seed)``; returns its transitions.

    Actions are chosen in SB3's scaled units ([-1, 1]): deterministic without ``noise``; with
    ``noise = (rng, std)`` the TD3 family adds N(0, std) and SAC samples its own policy. A
    transition whose step reported ``info["physics_error"]`` is dropped: its next state is not
    a real state of the robot. ``c2 eval`` replays an evaluation through this same function.
    A deterministic episode (no ``noise``: an evaluation) also sums each reward term the env
    reports in ``info`` (the finite numbers under keys ``reward_*``: Gymnasium's
    ``reward_forward``, ``reward_ctrl``, ``reward_survive``, ...) into ``chunk["reward_terms"]``
    (a dict, not an array: training episodes, whose transitions are stored, have none).

    The policy acts through :func:`c2algos._sb3.predict_actions` (SB3's ``predict`` without its
    per-step eval-mode walk; the policy is put in eval mode once per episode), so the actions
    are those of ``model.predict``, bit for bit. With ``timing``, the seconds spent choosing
    actions (the actor's forward pass, scaling, noise) and stepping the env (``env.step``:
    physics, reward, observation) are added to its ``"inference_s"`` and ``"physics_s"``.
    """
    policy = model.policy
    stochastic = noise is not None and isinstance(model, SAC)
    deterministic = not stochastic
    policy.set_training_mode(False)
    clock = time.perf_counter
    inference_s = physics_s = 0.0
    obs, _ = env.reset(seed=seed)
    rows: dict[str, list] = defaultdict(list)
    ret, length = 0.0, 0
    terms: dict[str, float] = defaultdict(float)
    while True:
        start = clock()
        action = predict_actions(policy, obs, deterministic)
        scaled = policy.scale_action(action)
        if noise is not None and not stochastic:
            rng, std = noise
            scaled = scaled + rng.normal(0.0, std, scaled.shape)
        scaled = np.clip(scaled, -1.0, 1.0)
        env_action = policy.unscale_action(scaled)
        stepped = clock()
        next_obs, reward, terminated, truncated, info = env.step(env_action)
        physics_s += clock() - stepped
        inference_s += stepped - start
        ret += float(reward)
        length += 1
        if noise is None and "physics_error" not in info:
            for key, value in info.items():
                if key.startswith("reward_") and isinstance(value, int | float | np.floating):
                    terms[key] += float(value)
        if "physics_error" not in info:
            rows["observations"].append(obs)
            rows["next_observations"].append(next_obs)
            rows["actions"].append(scaled)
            rows["rewards"].append(reward)
            rows["dones"].append(terminated or truncated)
            rows["timeouts"].append(truncated and not terminated)
        if terminated or truncated:
            break
        obs = next_obs
    chunk = {k: np.asarray(v, dtype=np.float32) for k, v in rows.items()}
    chunk["episode_return"] = np.float64(ret)
    chunk["episode_length"] = np.int64(length)
    if noise is None:
        chunk["reward_terms"] = dict(terms)  # type: ignore[assignment]
    if timing is not None:
        timing["inference_s"] = timing.get("inference_s", 0.0) + inference_s
        timing["physics_s"] = timing.get("physics_s", 0.0) + physics_s
    return chunk


class ConcurrentTrainer:
    """Individual + population networks and the buffers D_ind, D_pop, D_init.

    Args:
        env: a c2envs-contract env (wrapped by ``gymnasium.make``; episodes end by TimeLimit).
        method: which learners, initialisation and batch mixing to use.
        config: the run's hyperparameters.
        device: torch device for both networks.
        log_dir: where the SB3 loggers write (``None``: no files).
        stacked_updates: run the gradient steps the two networks share in an episode
            (``min(pop_updates_per_episode, ind_updates_per_episode)``) as one batched
            computation (:func:`c2algos.stacked.stacked_train`), then the rest of the one with more
            alone. Off by default: the same algorithm, but not the same bits or draw order as
            the population's steps followed by the individual's, so records change. Only for
            two fp32 TD3-family networks of one architecture (``c2``, ``random``, the TD3
            baselines); other pairs (SAC, BCQ) keep the one-by-one updates. The stacked steps'
            time is split evenly between ``population_updates`` and ``individual_updates``.
    """

    def __init__(
        self,
        env: gym.Env,
        method: MethodSpec,
        config: RunConfig,
        device: str = "cpu",
        log_dir: Path | None = None,
        stacked_updates: bool = False,
    ) -> None:
        self.env, self.method, self.config, self.device = env, method, config, device
        self.stacked_updates = stacked_updates
        obs_dim = env.observation_space.shape[0]
        self.morph_slice = slice(obs_dim - len(env.unwrapped.morph_names), obs_dim)
        self.d_pop = GrowingReplayBuffer(
            config.pop_buffer_size, env.observation_space, env.action_space, device
        )
        self.d_init = StateBuffer(config.init_buffer_size, obs_dim, device)
        if method.population is None:  # single network: it trains on D_pop
            self.population = None
            self.d_ind = self.d_pop
        else:
            self.population = LEARNERS[method.population](env, config, device)
            self.population.replay_buffer = self.d_pop
            self.d_ind = GrowingReplayBuffer(
                config.ind_buffer_size, env.observation_space, env.action_space, device
            )
        self.individual_logger: Logger | None = None
        self.individual = self._new_individual()
        self.set_log_dir(log_dir)
        self.rng = np.random.default_rng(config.seed)  # exploration noise
        self.timing: dict[str, float] = defaultdict(float)

    def set_log_dir(self, log_dir: Path | None) -> None:
        """Send the SB3 loggers' output to ``log_dir`` (``None``: nowhere), closing the files
        of the ones before (an application builds the trainer first and gives it its folder
        once the run directory is ready)."""
        self.close()
        # One log for every individual of the run: a fresh individual per design (no copy)
        # continues it instead of reopening, and so truncating, its progress.csv.
        self.individual_logger = make_logger(log_dir and log_dir / "individual")
        self.individual.set_logger(self.individual_logger)
        if self.population is not None:
            self.population.set_logger(make_logger(log_dir and log_dir / "population"))

    # ------------------------------------------------------------------ setup
    def _new_individual(self) -> BaseAlgorithm:
        model = LEARNERS[self.method.individual](self.env, self.config, self.device)
        mix = self.config.ind_pop_mix if self.d_ind is not self.d_pop else 0.0
        model.replay_buffer = MixedSampler(self.d_ind, self.d_pop, mix) if mix > 0 else self.d_ind
        if self.individual_logger is not None:
            model.set_logger(self.individual_logger)
        return model

    def close(self) -> None:
        """Closes the files of the SB3 loggers (progress.csv, TensorBoard events)."""
        if self.individual_logger is None:
            return
        self.individual_logger.close()
        if self.population is not None:
            self.population.logger.close()

    @property
    def surrogate_model(self) -> BaseAlgorithm:
        """The network whose Q-function scores designs (the individual for a single network)."""
        return self.population if self.population is not None else self.individual

    @property
    def beta(self) -> float | None:
        controller = getattr(self.individual, "beta_controller", None)
        return None if controller is None else float(controller.beta)

    def start_design(self, morph: np.ndarray) -> None:
        """Switch to a new design: empty D_ind (unless ``clear_ind_buffer`` is off), initialise
        the individual, start beta's design (:meth:`~c2algos.beta.BetaController.start_design`:
        what a rule keeps of the run stays, also with a fresh individual)."""
        self.env.unwrapped.set_morph(morph)
        if self.population is None:
            return
        if self.config.clear_ind_buffer:
            self.d_ind.reset()
        controller = getattr(self.individual, "beta_controller", None)
        if self.method.copy_population:
            copy_weights(self.population, self.individual)
        else:
            self.individual = self._new_individual()
            if controller is not None:
                self.individual.beta_controller = controller
        if controller is not None:
            controller.start_design()

    # ------------------------------------------------------------------ acting
    def rollout(self, seed: int, model: BaseAlgorithm | None = None, explore: bool = True) -> Chunk:
        """One episode with ``model`` (default: the individual), exploring with the config's
        Gaussian noise (SAC: its own sampling) when ``explore``; returns its transitions."""
        start = time.perf_counter()
        noise = (self.rng, self.config.exploration_noise) if explore else None
        chunk = rollout(self.env, model or self.individual, seed, noise=noise, timing=self.timing)
        self.timing["env_s"] += time.perf_counter() - start
        return chunk

    def add_chunk(self, chunk: Chunk, current_design: bool = True) -> None:
        """Store an episode in D_pop, in D_ind if it is the current design's, and its s0 in D_init.

        Resuming replays every saved chunk through here, which rebuilds the three buffers.
        """
        if len(chunk.get("observations", ())) == 0:
            return
        columns = [chunk[k] for k in TRANSITION_KEYS]
        self.d_pop.extend(*columns)
        if current_design and self.d_ind is not self.d_pop:
            self.d_ind.extend(*columns)
        self.d_init.add(chunk["observations"][0])

    # ------------------------------------------------------------------ learning
    def end_episode(self, episode_return: float) -> None:
        """Eq. 13 once per episode, then the population and the individual updates."""
        if hasattr(self.individual, "on_episode_end"):
            self.individual.on_episode_end(episode_return)
        self.individual.logger.record("rollout/episode_return", episode_return)
        cfg = self.config
        pop_steps, ind_steps = cfg.pop_updates_per_episode, cfg.ind_updates_per_episode
        if self._can_stack():
            shared = min(pop_steps, ind_steps)
            start = time.perf_counter()
            stacked_train([self.population, self.individual], shared, cfg.batch_size)
            half = (time.perf_counter() - start) / 2
            self.timing["pop_update_s"] += half
            self.timing["ind_update_s"] += half
            pop_steps, ind_steps = pop_steps - shared, ind_steps - shared
        for model, buffer, steps, clock in (
            (self.population, self.d_pop, pop_steps, "pop_update_s"),
            (self.individual, self.d_ind, ind_steps, "ind_update_s"),
        ):
            if model is None:
                continue
            if steps and buffer.size() >= cfg.batch_size:
                start = time.perf_counter()
                model.train(gradient_steps=steps, batch_size=cfg.batch_size)
                self.timing[clock] += time.perf_counter() - start
            # One row per episode in each SB3 log (progress.csv), indexed by gradient steps.
            model.logger.dump(step=model.n_updates)

    def _can_stack(self) -> bool:
        """Whether this episode's shared gradient steps run stacked (``stacked_updates``)."""
        cfg = self.config
        return (
            self.stacked_updates
            and self.population is not None
            and min(cfg.pop_updates_per_episode, cfg.ind_updates_per_episode) > 0
            and self.d_pop.size() >= cfg.batch_size
            and self.d_ind.size() >= cfg.batch_size
            and stacking_problem([self.population, self.individual]) is None
        )

    def train_episode(self, seed: int, collector: str = "individual", update: bool = True) -> Chunk:
        """Collect one episode with ``collector``'s policy, store it, and (``update``) learn."""
        model = self.population if collector == "population" else self.individual
        chunk = self.rollout(seed, model=model, explore=True)
        self.add_chunk(chunk)
        if update:
            self.end_episode(float(chunk["episode_return"]))
        return chunk

    def evaluate(self, seeds: list[int], model: BaseAlgorithm | None = None) -> list[float]:
        """Deterministic returns of ``model`` (default: the individual) on the current design."""
        return [float(r["episode_return"]) for r in self.evaluate_episodes(seeds, model)]

    def evaluate_episodes(
        self, seeds: list[int], model: BaseAlgorithm | None = None
    ) -> list[Chunk]:
        """The deterministic episodes of :meth:`evaluate`, with their ``reward_terms``."""
        return [self.rollout(s, model=model, explore=False) for s in seeds]

    def surrogate(self, n_states: int, rng: np.random.Generator) -> QSurrogate:
        """The Q-surrogate on ``n_states`` initial states drawn from D_init."""
        return QSurrogate(
            self.surrogate_model, self.d_init.sample_tensor(n_states, rng), self.morph_slice
        )

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict[str, Any]:
        """Networks, optimisers, update counters, beta controller and exploration RNG."""
        state: dict[str, Any] = {"rng": self.rng.bit_generator.state, "timing": dict(self.timing)}
        for role in ("individual", "population"):
            model = getattr(self, role)
            if model is None:
                continue
            state[role] = {"params": model.get_parameters(), "n_updates": model.n_updates}
            if hasattr(model, "beta_controller"):
                state[role]["beta"] = model.beta_controller.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.timing = defaultdict(float, state["timing"])
        for role in ("individual", "population"):
            model = getattr(self, role)
            if model is None:
                continue
            model.set_parameters(state[role]["params"], exact_match=True, device=self.device)
            model.n_updates = state[role]["n_updates"]
            if "beta" in state[role]:
                model.beta_controller.load_state_dict(state[role]["beta"])
