"""The one place where c2algos relies on Stable-Baselines3 internals that are not public API.

Checked against Stable-Baselines3 2.9.2 (``pyproject.toml`` requires
``stable-baselines3>=2.4,<3``; these names are unchanged from 2.0 to 2.9). If SB3 renames
one, only this module changes, and ``tests/test_architecture.py`` (each access on stock SB3
TD3), ``tests/test_offline.py`` and ``tests/test_bcq.py`` (save/load, ``learn_offline``) fail
first. Each access says why c2algos needs it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.utils import configure_logger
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
