"""Offline training for SB3 off-policy algorithms: the machinery TD3BC, AdaptiveBCTD3 and BCQ share.

:class:`OfflineMixin` goes *before* the SB3 algorithm in the bases (``class TD3BC(OfflineMixin,
TD3)``) and adds:

* building without an env from the spaces (``env=None, observation_space=..., action_space=...``
  or :meth:`OfflineMixin.from_spaces`). SB3's ``BaseAlgorithm`` accepts ``env=None`` only to load
  a saved model (it then takes the spaces from the file); the mixin sets the spaces and
  ``n_envs = 1`` itself. Such a model predicts, trains offline, saves and loads; for ``learn()``
  give it an env with ``set_env`` (one sub-env, SB3 requires ``n_envs`` to match).
* :meth:`OfflineMixin.learn_offline`: gradient steps on a fixed dataset, no env interaction.
* a logger configured on first use, so ``train()`` may be called directly outside ``learn()``
  (the co-design loop fills ``replay_buffer`` itself and calls ``train``).
* :meth:`OfflineMixin.policy_value`: ``Q1(s, pi(s))``, the surrogate fitness of Eq. 10 -- the
  one implementation of it, for every algorithm (each defines its deterministic
  ``policy_action``).
* :attr:`OfflineMixin.n_updates`: the gradient steps taken, for code that drives ``train()``;
  :attr:`OfflineMixin.rollout_started`: whether SB3 has reset the env for a rollout.

SB3 internals are reached only through :mod:`c2algos._sb3`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.type_aliases import MaybeCallback

import c2algos._sb3 as _sb3

__all__ = ["DATASET_KEYS", "OfflineMixin", "replay_buffer_from_dataset"]

# The arrays of a dataset of transitions, named and ordered as SB3's ReplayBuffer stores them.
DATASET_KEYS = ("observations", "next_observations", "actions", "rewards", "dones")

SelfOffline = TypeVar("SelfOffline", bound="OfflineMixin")

# Rows checked at a time for non-finite values (bounds the check's temporary memory).
_CHECK_ROWS = 1 << 16


def transitions_from_episodes(episodes: Iterable[Any]) -> dict[str, np.ndarray]:
    """A dict of :data:`DATASET_KEYS` arrays from Minari-style episodes.

    Each episode has ``observations`` (``T + 1`` rows), ``actions``, ``rewards`` and
    ``terminations`` (``T`` rows); ``dones`` is the termination only, as SB3 wants with a time
    limit.
    """
    columns: dict[str, list[np.ndarray]] = {key: [] for key in DATASET_KEYS}
    for episode in episodes:
        obs = np.asarray(episode.observations)
        columns["observations"].append(obs[:-1])
        columns["next_observations"].append(obs[1:])
        columns["actions"].append(np.asarray(episode.actions))
        columns["rewards"].append(np.asarray(episode.rewards))
        columns["dones"].append(np.asarray(episode.terminations, dtype=np.float32))
    if not columns["observations"]:
        raise ValueError("the dataset holds no episode")
    return {key: np.concatenate(parts) for key, parts in columns.items()}


def replay_buffer_from_dataset(
    data: Mapping[str, np.ndarray],
    observation_space: spaces.Box,
    action_space: spaces.Box,
    device: th.device | str = "auto",
) -> ReplayBuffer:
    """Copy a dataset of transitions into a full SB3 ``ReplayBuffer`` of exactly its size.

    Args:
        data: arrays with the keys of :data:`DATASET_KEYS`, one row per transition.
            ``actions`` are in the env's units and are scaled to SB3's ``[-1, 1]`` (and clipped
            there, since the tanh actor cannot output beyond it). ``dones`` means
            *termination*: a time-limit truncation must not be marked done, or the value target
            is cut at the truncation.
        observation_space: the model's observation space.
        action_space: the model's (finite) ``Box`` action space.
        device: device of the sampled tensors.

    Raises:
        ValueError: when a key is missing, the arrays are empty, of different lengths or hold a
            NaN or an infinity, or ``action_space`` is not a ``Box`` with finite bounds (nothing
            to scale the actions between).
    """
    _check_action_space(action_space)
    missing = [key for key in DATASET_KEYS if key not in data]
    if missing:
        raise ValueError(f"dataset lacks the keys {missing}; it needs {list(DATASET_KEYS)}")
    n = len(data["observations"])
    lengths = {key: len(data[key]) for key in DATASET_KEYS}
    if n == 0 or len(set(lengths.values())) != 1:
        raise ValueError(
            f"dataset arrays must be non-empty and of one length, got lengths {lengths}"
        )
    obs_shape, action_dim = observation_space.shape, get_action_dim(action_space)
    observations = np.asarray(data["observations"]).reshape(n, *obs_shape)
    next_observations = np.asarray(data["next_observations"]).reshape(n, *obs_shape)
    actions = np.asarray(data["actions"], dtype=np.float64).reshape(n, action_dim)
    rewards = np.asarray(data["rewards"]).reshape(n)
    dones = np.asarray(data["dones"]).reshape(n)
    for key, array in zip(
        DATASET_KEYS, (observations, next_observations, actions, rewards, dones), strict=True
    ):
        _check_finite(f"dataset {key!r}", array, n)
    low, high = action_space.low, action_space.high
    scaled_actions = np.clip(2.0 * (actions - low) / (high - low) - 1.0, -1.0, 1.0)

    # timeouts stay 0: ``dones`` already excludes truncations, so nothing must be masked.
    buffer = ReplayBuffer(
        n,
        observation_space,
        action_space,
        device=device,
        n_envs=1,
        handle_timeout_termination=False,
    )
    buffer.observations[:, 0] = observations
    buffer.next_observations[:, 0] = next_observations
    buffer.actions[:, 0] = scaled_actions
    buffer.rewards[:, 0] = rewards
    buffer.dones[:, 0] = dones
    buffer.full, buffer.pos = True, 0
    return buffer


def _check_action_space(action_space: Any) -> None:
    """Refuse anything but a ``Box`` with finite bounds: SB3 scales actions to ``[-1, 1]``
    between them, and an infinite bound makes every scaled action NaN."""
    if not isinstance(action_space, spaces.Box) or not np.all(
        np.isfinite([action_space.low, action_space.high])
    ):
        raise ValueError(f"action_space must be a Box with finite bounds, got {action_space}")


def _check_finite(what: str, array: np.ndarray, rows: int) -> None:
    """Raise ``ValueError`` naming ``what`` and its first row with a NaN or an infinity.

    Args:
        what: the array's name in the message (``"dataset 'rewards'"``).
        array: rows along the first axis.
        rows: how many leading rows to check.
    """
    bad_rows = 0
    first = None
    for start in range(0, rows, _CHECK_ROWS):
        block = np.asarray(array[start : min(rows, start + _CHECK_ROWS)], dtype=np.float64)
        bad = ~np.isfinite(block).reshape(len(block), -1).all(axis=1)
        if bad.any():
            bad_rows += int(bad.sum())
            if first is None:
                first = start + int(np.flatnonzero(bad)[0])
    if first is not None:
        value = np.asarray(array[first], dtype=np.float64).ravel()
        shown = value[~np.isfinite(value)][0]
        raise ValueError(
            f"{what} holds NaN or infinite values in {bad_rows} of {rows} rows (first: row "
            f"{first}, {shown}); every value must be finite"
        )


class OfflineMixin:
    """Offline training, env-less construction and ``policy_value`` for SB3 off-policy algorithms.

    The host class must be an SB3 ``OffPolicyAlgorithm`` whose ``train`` samples
    ``self.replay_buffer``, with a ``critic`` (SB3's ``ContinuousCritic``), a deterministic
    ``policy_action(observations)`` (TD3: the actor; SAC: the mean action; BCQ: the perturbed
    decoder action at the latent's mean) and an ``autocast()`` context
    (:class:`~c2algos.precision.PrecisionMixin`). Its ``__init__`` calls :meth:`_set_spaces`
    after SB3's ``__init__`` and before ``_setup_model``.
    """

    @classmethod
    def from_spaces(
        cls: type[SelfOffline],
        observation_space: spaces.Space,
        action_space: spaces.Box,
        policy: Any = "MlpPolicy",
        **kwargs: Any,
    ) -> SelfOffline:
        """Build a model without an env, e.g. for offline training on a dataset.

        Args:
            observation_space: the observation space.
            action_space: the (finite) ``Box`` action space.
            policy: the policy model to use.
            kwargs: the other arguments of the algorithm.
        """
        return cls(
            policy,
            env=None,
            observation_space=observation_space,
            action_space=action_space,
            **kwargs,
        )

    def _set_spaces(
        self,
        env: Any,
        observation_space: spaces.Space | None,
        action_space: spaces.Space | None,
        setup_model: bool,
    ) -> None:
        """Take the spaces from the arguments when there is no env (SB3 reads them off the env)."""
        if env is not None:
            for name, given in (
                ("observation_space", observation_space),
                ("action_space", action_space),
            ):
                if given is not None and given != getattr(self, name):
                    raise ValueError(f"{name}={given} differs from the env's {getattr(self, name)}")
            return
        if observation_space is None or action_space is None:
            # SB3's load() builds with env=None and no spaces, then restores them from the file.
            if setup_model:
                raise ValueError("without an env, pass both observation_space and action_space")
            return
        _check_action_space(action_space)
        self.observation_space, self.action_space, self.n_envs = observation_space, action_space, 1

    @property
    def logger(self) -> Logger:
        # SB3 configures the logger only inside learn(); train() called directly would fail.
        return _sb3.logger(self)

    def _as_replay_buffer(self, data: ReplayBuffer | Mapping[str, np.ndarray]) -> ReplayBuffer:
        if hasattr(data, "iterate_episodes"):  # a Minari dataset (duck-typed: Minari optional)
            data = transitions_from_episodes(data.iterate_episodes())
        if not isinstance(data, ReplayBuffer):
            return replay_buffer_from_dataset(
                data, self.observation_space, self.action_space, self.device
            )
        if data.size() == 0:
            raise ValueError("the replay buffer is empty")
        if data.obs_shape != self.observation_space.shape or data.action_dim != get_action_dim(
            self.action_space
        ):
            raise ValueError(
                f"replay buffer holds observations {data.obs_shape} and {data.action_dim}-d "
                f"actions, the model expects {self.observation_space.shape} and "
                f"{get_action_dim(self.action_space)}-d"
            )
        # What train() samples: the filled rows (a NaN there makes every weight NaN).
        rows = data.size()
        stored = {
            "observations": data.observations,
            "next_observations": data.next_observations,  # None: optimize_memory_usage
            "actions": data.actions,
            "rewards": data.rewards,
            "dones": data.dones,
        }
        for key, array in stored.items():
            if array is not None:
                _check_finite(f"replay buffer's {key!r}", array, rows)
        return data

    def learn(
        self, total_timesteps: int, *args: Any, tb_log_name: str | None = None, **kwargs: Any
    ):
        """SB3's ``learn``; TensorBoard runs are named after the class (``AdaptiveBCTD3_1``)."""
        return super().learn(
            total_timesteps, *args, tb_log_name=tb_log_name or type(self).__name__, **kwargs
        )

    def learn_offline(
        self: SelfOffline,
        data: ReplayBuffer | Mapping[str, np.ndarray],
        gradient_steps: int,
        batch_size: int | None = None,
        callback: MaybeCallback = None,
        progress_bar: bool = False,
        chunk_size: int = 1000,
    ) -> SelfOffline:
        """Train for ``gradient_steps`` gradient steps on ``data`` without touching an env.

        Args:
            data: an SB3 ``ReplayBuffer`` (actions already in ``[-1, 1]``, as SB3 stores them),
                sampled in place, never copied; a Minari dataset (``c2 export-dataset`` writes
                one), converted by :func:`transitions_from_episodes`; or a dict of arrays, by
                :func:`replay_buffer_from_dataset` at every call (convert once yourself to avoid
                it). The model's own ``replay_buffer`` is left as it was.
            gradient_steps: number of gradient steps (``train`` iterations).
            batch_size: minibatch size; the model's ``batch_size`` by default.
            callback: SB3 callback(s). Offline, there are no env steps: ``on_step`` is called
                once per chunk of ``chunk_size`` gradient steps (returning False stops
                training), and ``num_timesteps`` counts gradient steps, so
                ``CheckpointCallback``/``EvalCallback`` frequencies are in chunks and their logs
                advance. Callbacks that read ``training_env`` (``EvalCallback`` does) need a
                model built with an env.
            progress_bar: show a tqdm progress bar over the gradient steps.
            chunk_size: gradient steps per ``train`` call; the logger dumps, the callbacks run
                and the progress bar moves once per chunk.

        Raises:
            ValueError: a bad dataset (see :func:`replay_buffer_from_dataset`; a
                ``ReplayBuffer`` whose filled rows hold a NaN or an infinity too), before any
                gradient step: the model is unchanged.
        """
        if gradient_steps < 0 or chunk_size < 1:
            raise ValueError(
                f"need gradient_steps >= 0 and chunk_size >= 1, got {gradient_steps}, {chunk_size}"
            )
        buffer = self._as_replay_buffer(data)
        batch_size = self.batch_size if batch_size is None else batch_size
        callback = _sb3.init_callback(self, callback)
        pbar = None
        if progress_bar:
            from tqdm import TqdmExperimentalWarning
            from tqdm.rich import tqdm

            # As SB3's ProgressBarCallback does, silence tqdm's "rich is experimental" warning.
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", TqdmExperimentalWarning)
                pbar = tqdm(total=gradient_steps)

        own_buffer, self.replay_buffer = self.replay_buffer, buffer
        done = 0
        callback.on_training_start(locals(), globals())
        try:
            while done < gradient_steps:
                steps = min(chunk_size, gradient_steps - done)
                # Learning-rate schedules run over this call's gradient steps.
                _sb3.set_progress_remaining(self, 1.0 - done / gradient_steps)
                self.train(gradient_steps=steps, batch_size=batch_size)
                done += steps
                self.num_timesteps += steps
                self.logger.dump(step=self.num_timesteps)
                if pbar is not None:
                    pbar.update(steps)
                callback.update_locals(locals())
                if not callback.on_step():
                    break
        finally:
            self.replay_buffer = own_buffer
            if pbar is not None:
                pbar.close()
        callback.on_training_end()
        return self

    @property
    def rollout_started(self) -> bool:
        """Whether SB3 has reset the env for a rollout: ``learn()`` resets it when not, or when
        it restarts the timestep count."""
        return _sb3.last_obs(self) is not None

    @property
    def n_updates(self) -> int:
        """Gradient steps taken so far (SB3's update counter, restored by ``load``)."""
        return _sb3.n_updates(self)

    @n_updates.setter
    def n_updates(self, value: int) -> None:
        _sb3.set_n_updates(self, value)

    def policy_value(self, observations: th.Tensor | np.ndarray) -> th.Tensor:
        """``Q1(s, pi(s))`` for a batch of observations, shape ``(batch,)``, float32, no gradients.

        ``pi`` is the algorithm's deterministic ``policy_action``; the forward passes run in the
        model's ``precision``. The surrogate fitness of a design (Eq. 10) is its mean over
        initial states.

        Args:
            observations: ``(batch, obs_dim)`` observations.
        """
        observations = th.as_tensor(observations, dtype=th.float32, device=self.device)
        self.policy.set_training_mode(False)
        with th.no_grad(), self.autocast():
            actions = self.policy_action(observations)
            return self.critic.q1_forward(observations, actions).float().flatten()
