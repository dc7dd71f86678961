"""The one place where c2algos relies on Stable-Baselines3 internals that are not public API.

Checked against Stable-Baselines3 2.9.2 (``pyproject.toml`` requires
``stable-baselines3>=2.4,<3``; these names are unchanged from 2.0 to 2.9). If SB3 renames
one, only this module changes, and ``tests/test_architecture.py`` (each access on stock SB3
TD3), ``tests/test_offline.py`` and ``tests/test_bcq.py`` (save/load, ``learn_offline``) fail
first. Each access says why c2algos needs it.

Two kinds: functions that read or set a private field or call a private method of a model,
policy or buffer; and the classes at the end (:class:`AlgorithmHooks`, :class:`EpisodeEnds`,
:class:`PolicyHooks`, :class:`BufferHooks`), for the private hooks that SB3 itself calls and
an algorithm of c2algos overrides: the class answers SB3's call with a method of c2algos' own
name, which the algorithm defines. ``tests/test_architecture.py`` checks that no other module
touches a private name of SB3 (read from SB3's own classes).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import BaseBuffer, ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import MaybeCallback, PyTorchObs, Schedule
from stable_baselines3.common.utils import configure_logger
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.td3.policies import Actor as TD3Actor
from stable_baselines3.td3.policies import TD3Policy

Algorithm = TypeVar("Algorithm", bound=type[BaseAlgorithm])


def n_updates(model: BaseAlgorithm) -> int:
    """SB3's count of gradient steps (``_n_updates``), saved and restored by ``save``/``load``.

    The TD3 family delays the actor update by it (``policy_delay``), as SB3's TD3 does, and
    code that calls ``train()`` directly (the co-design loop) reads and sets it.
    """
    return model._n_updates


def set_n_updates(model: BaseAlgorithm, value: int) -> None:
    """Set SB3's gradient-step count (see :func:`n_updates`)."""
    model._n_updates = int(value)


def last_obs(model: BaseAlgorithm) -> np.ndarray | dict[str, np.ndarray] | None:
    """The observation SB3's rollout continues from (``_last_obs``), ``None`` before the first
    reset: ``learn()`` resets the env exactly when it is ``None`` or the count restarts."""
    return model._last_obs


def logger(model: BaseAlgorithm) -> Logger:
    """The model's logger (``_logger``), configured as ``learn()`` would if it is not yet.

    SB3 configures it only inside ``learn()``; a model trained by calling ``train()`` or
    ``learn_offline`` directly would fail on its first ``logger.record``.
    """
    if not hasattr(model, "_logger"):
        model._logger = configure_logger(model.verbose, model.tensorboard_log, type(model).__name__)
    return model._logger


def set_progress_remaining(model: BaseAlgorithm, remaining: float) -> None:
    """Set SB3's ``_current_progress_remaining`` (1 -> 0), which learning-rate schedules read:
    ``learn_offline`` has no env steps for SB3 to count it by."""
    model._current_progress_remaining = float(remaining)


def saves_torch_state(*names: str) -> Callable[[Algorithm], Algorithm]:
    """Class decorator: SB3's ``save``/``load`` keep the ``state_dict`` of ``names``.

    SB3 asks an algorithm which torch objects to save through the private hook
    ``_get_torch_save_params`` (``(state_dicts, other_tensors)``); an algorithm with more
    networks or optimizers than SB3's own (BCQ's VAE) lists them here.
    """

    def decorate(cls: Algorithm) -> Algorithm:
        def _get_torch_save_params(self: BaseAlgorithm) -> tuple[list[str], list[str]]:
            return list(names), []

        cls._get_torch_save_params = _get_torch_save_params  # type: ignore[method-assign]
        return cls

    return decorate


# ------------------------------------------------------------------ private calls and fields
def vec_normalize_env(model: BaseAlgorithm) -> VecNormalize | None:
    """The model's ``VecNormalize`` wrapper, if its env has one (``_vec_normalize_env``): replay
    samples are normalised with it, and raw rewards read from it."""
    return model._vec_normalize_env


def update_learning_rate(model: BaseAlgorithm, optimizers: Iterable[th.optim.Optimizer]) -> None:
    """Set the optimisers' learning rate from the schedule (``_update_learning_rate``), as SB3's
    own ``train()`` does first."""
    model._update_learning_rate(list(optimizers))


def init_callback(model: BaseAlgorithm, callback: MaybeCallback) -> BaseCallback:
    """SB3's callback(s) made one callback bound to the model (``_init_callback``), as
    ``learn()`` does: ``learn_offline`` runs callbacks without ``learn()``."""
    return model._init_callback(callback)


def dummy_schedule(policy: BasePolicy) -> Schedule:
    """The placeholder learning-rate schedule SB3 saves with a policy's constructor arguments
    (``_dummy_schedule``: the optimisers are rebuilt from the algorithm's schedule on load)."""
    return policy._dummy_schedule


def normalize_obs(buffer: BaseBuffer, obs: np.ndarray, env: VecNormalize | None) -> np.ndarray:
    """A buffer's observations normalised by ``env`` if it is given (``_normalize_obs``)."""
    return buffer._normalize_obs(obs, env)


def normalize_reward(
    buffer: BaseBuffer, reward: np.ndarray, env: VecNormalize | None
) -> np.ndarray:
    """A buffer's rewards normalised by ``env`` if it is given (``_normalize_reward``)."""
    return buffer._normalize_reward(reward, env)


# ------------------------------------------------------------------ private hooks SB3 calls
# An algorithm, policy or buffer of c2algos lists one of these classes among its bases, right
# before SB3's class: SB3's calls to its private hook land here and go on to this package's name
# for it, which the class overrides (its super() call reaches SB3's own hook).


class AlgorithmHooks:
    """An algorithm's private SB3 hooks under c2algos' names.

    ===============================  ===========================  =============================
    SB3 calls                        the algorithm overrides      when
    ===============================  ===========================  =============================
    ``_setup_model()``               ``_build_model()``           construction, ``load()``
    ``_excluded_save_params()``      ``_unsaved_attributes()``    ``save()``
    ===============================  ===========================  =============================
    """

    def _setup_model(self) -> None:
        self._build_model()

    def _build_model(self) -> None:
        """Build networks and optimisers (SB3's own by default)."""
        super()._setup_model()  # type: ignore[misc]

    def _excluded_save_params(self) -> list[str]:
        return self._unsaved_attributes()

    def _unsaved_attributes(self) -> list[str]:
        """The attributes ``save()`` leaves out of the pickled data (SB3's list by default)."""
        return super()._excluded_save_params()  # type: ignore[misc]


class EpisodeEnds:
    """``learn()`` calls ``self.on_episode_end(episode_return)`` for every finished episode.

    Every episode of every sub-env that ends (terminated or truncated) in SB3's rollout counts;
    its return is summed from the raw rewards (before any ``VecNormalize``), so no ``Monitor`` is
    needed. SB3's private ``_setup_learn`` says where the env is reset (then partial returns
    belong to no episode) and ``_store_transition`` sees each step's rewards and dones.
    """

    # Running return of each sub-env's current episode in learn().
    _episode_returns: np.ndarray | None = None

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        # SB3 resets the env exactly in this case; partial returns then belong to no episode.
        env_reset = reset_num_timesteps or self._last_obs is None  # type: ignore[attr-defined]
        result = super()._setup_learn(  # type: ignore[misc]
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if env_reset or self._episode_returns is None:
            self._episode_returns = np.zeros(self.env.num_envs)  # type: ignore[attr-defined]
        return result

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        normalizer = self._vec_normalize_env  # type: ignore[attr-defined]
        raw_reward = reward if normalizer is None else normalizer.get_original_reward()
        super()._store_transition(  # type: ignore[misc]
            replay_buffer, buffer_action, new_obs, reward, dones, infos
        )
        self._episode_returns += raw_reward
        for env_idx in np.flatnonzero(dones):
            self.on_episode_end(float(self._episode_returns[env_idx]))  # type: ignore[attr-defined]
            self._episode_returns[env_idx] = 0.0


class PolicyHooks:
    """A policy's private SB3 hooks under c2algos' names.

    ===================================  ==============================  ======================
    SB3 calls                            the policy defines              when
    ===================================  ==============================  ======================
    ``_predict(obs, deterministic)``     ``_predict_action(...)``        ``predict()``
    ``_get_constructor_parameters()``    ``_constructor_parameters()``   ``save()``, ``load()``
    ===================================  ==============================  ======================
    """

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict_action(observation, deterministic)  # type: ignore[attr-defined]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return self._constructor_parameters()

    def _constructor_parameters(self) -> dict[str, Any]:
        """The arguments that rebuild the policy (SB3's by default)."""
        return super()._get_constructor_parameters()  # type: ignore[misc]


class BufferHooks:
    """A replay buffer's private SB3 hook: ``sample()`` calls ``_get_samples(batch_inds, env)``,
    which lands on the buffer's ``_samples(batch_inds, env)`` (SB3's by default)."""

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> Any:
        return self._samples(batch_inds, env)

    def _samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> Any:
        return super()._get_samples(batch_inds, env)  # type: ignore[misc]


def _direct_actor(policy: BasePolicy) -> th.nn.Module | None:
    """The TD3 actor's output network ``mu`` when ``_predict`` is exactly ``mu`` of the float32
    observation: SB3's ``TD3Policy`` (not a subclass with its own ``_predict``) and ``Actor`` on a
    flat Box with the ``FlattenExtractor`` (its preprocessing is a float32 cast, its flattening of
    a ``(batch, n)`` tensor a view). ``None`` for any other policy."""
    actor = getattr(policy, "actor", None)
    if (
        type(policy)._predict is not TD3Policy._predict
        or type(actor).forward is not TD3Actor.forward
        or type(actor.features_extractor) is not FlattenExtractor
        or not isinstance(policy.observation_space, spaces.Box)
        or len(policy.observation_space.shape) != 1
    ):
        return None
    return actor.mu


def predict_actions(
    policy: BasePolicy, observation: np.ndarray, deterministic: bool = True
) -> np.ndarray:
    """SB3's ``policy.predict(observation, deterministic=...)[0]`` for a Box observation and
    action space, without its per-call ``set_training_mode(False)`` walk of every module.

    The caller puts the policy in eval mode once (``policy.set_training_mode(False)``) before a
    run of calls, e.g. once per episode. Everything else is SB3's ``predict`` step by step, so
    the actions are bit-identical to it: the observation as a tensor on the policy's device,
    cast to float32, the private ``_predict`` (deterministic or sampled: SAC and BCQ draw from
    torch's generator exactly as ``predict`` does; for SB3's TD3 policy its actor's ``mu``
    directly, what ``_predict`` computes) under ``torch.inference_mode``, then
    ``unscale_action`` for a squashing policy (clip to the bounds otherwise) and the batch
    dimension removed for a single observation.
    """
    obs = np.asarray(observation)
    shape = policy.observation_space.shape
    vectorized = obs.shape != shape  # SB3's is_vectorized_observation for a Box
    obs_tensor = th.as_tensor(obs.reshape((-1, *shape)), device=policy.device)
    mu = _direct_actor(policy)
    with th.inference_mode():
        if mu is not None:
            actions = mu(obs_tensor.float())
        else:
            actions = policy._predict(obs_tensor, deterministic=deterministic)
    actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
    if policy.squash_output:
        actions = policy.unscale_action(actions)
    else:
        actions = np.clip(actions, policy.action_space.low, policy.action_space.high)
    return actions if vectorized else actions.squeeze(axis=0)
