"""TD3 with an adaptive behaviour-cloning term: the individual network of C2 (Eqs. 12 and 13).

The actor loss is TD3+BC's (the same code, :func:`c2algos.td3bc.td3bc_actor_loss`) with the
weight ``beta`` of a :class:`~c2algos.beta.BetaController`, which moves once per finished
episode (by default with the ``"derived"`` rule: Eq. 13 with a target and a scale taken from the
run, see :mod:`c2algos.beta`), and, as Eq. 12 writes it and the official C2 code computes it,
the Q normaliser ``mean |Q1(s_i, a_i)|`` over the batch's data actions (``q_normaliser="data"``;
TD3+BC's population uses ``mean |Q1(s, pi(s))|``, Fujimoto's and the official population's).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.td3.policies import TD3Policy

from c2algos.beta import BetaController
from c2algos.td3bc import BCRegularisedTD3

__all__ = ["AdaptiveBCTD3"]


class AdaptiveBCTD3(BCRegularisedTD3):
    """TD3 whose actor loss carries ``beta * (pi(s) - a)^2`` on its own replay data (Eq. 12).

    ``beta`` is ``model.beta_controller.beta``. In ``learn()``, every finished episode of every
    sub-env updates it with that episode's return, summed here from the raw rewards (before any
    ``VecNormalize``) so no ``Monitor`` wrapper is needed; an episode ends on termination or
    truncation. Code that runs its own rollouts (the co-design loop) calls :meth:`on_episode_end`
    instead. Both log ``train/beta``.

    Args:
        policy: the policy model to use (``"MlpPolicy"``, ...).
        env: the env, or None (then pass ``observation_space`` and ``action_space``).
        beta_controller: a :class:`~c2algos.beta.BetaController` (held, not copied), or the
            keyword arguments to build one; None: ``BetaController()``, the default
            ``"derived"`` rule, which needs no target return. SB3's ``load()`` replaces it with
            the saved controller.
        q_normaliser: ``"data"`` (default, Eq. 12: ``mean |Q1(s_i, a_i)|``) or ``"policy"``
            (``mean |Q1(s, pi(s))|``), see :mod:`c2algos.td3bc`.
        kwargs: the arguments of :class:`~c2algos.td3bc.BCRegularisedTD3` (those of SB3's
            ``TD3``, plus ``precision``, ``observation_space``, ``action_space``).
    """

    _bc_weight_name = "beta"

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None = None,
        beta_controller: BetaController | dict[str, Any] | None = None,
        q_normaliser: str = "data",
        **kwargs: Any,
    ):
        if beta_controller is None:
            beta_controller = BetaController()
        elif isinstance(beta_controller, dict):
            beta_controller = BetaController(**beta_controller)
        self.beta_controller = beta_controller
        # Running return of each sub-env's current episode in learn().
        self._episode_returns: np.ndarray | None = None
        super().__init__(policy, env, q_normaliser=q_normaliser, **kwargs)

    @property
    def bc_weight(self) -> float:
        """``beta`` of Eq. 12."""
        return self.beta_controller.beta

    @property
    def beta(self) -> float:
        """The current behaviour-cloning weight."""
        return self.beta_controller.beta

    def on_episode_end(self, episode_return: float) -> float:
        """Update beta with a finished episode's return, log it and return it.

        Args:
            episode_return: the episode's return in the env's (raw) reward units.
        """
        beta = self.beta_controller.update(episode_return)
        self.logger.record("train/beta", beta)
        return beta

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        # SB3 resets the env exactly in this case; partial returns then belong to no episode.
        env_reset = reset_num_timesteps or not self.rollout_started
        result = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if env_reset or self._episode_returns is None:
            self._episode_returns = np.zeros(self.env.num_envs)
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
        # Eq. 13's R_target is in the env's return units: accumulate rewards before VecNormalize.
        raw_reward = (
            reward
            if self._vec_normalize_env is None
            else self._vec_normalize_env.get_original_reward()
        )
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        self._episode_returns += raw_reward
        for env_idx in np.flatnonzero(dones):
            self.on_episode_end(float(self._episode_returns[env_idx]))
            self._episode_returns[env_idx] = 0.0
