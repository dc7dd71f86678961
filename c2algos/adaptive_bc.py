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

from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.td3.policies import TD3Policy

import c2algos._sb3 as _sb3
from c2algos.beta import BetaController
from c2algos.td3bc import BCRegularisedTD3

__all__ = ["AdaptiveBCTD3"]


class AdaptiveBCTD3(_sb3.EpisodeEnds, BCRegularisedTD3):
    """TD3 whose actor loss carries ``beta * (pi(s) - a)^2`` on its own replay data (Eq. 12).

    ``beta`` is ``model.beta_controller.beta``. In ``learn()``, every finished episode of every
    sub-env updates it with that episode's return, summed from the raw rewards (before any
    ``VecNormalize``, :class:`c2algos._sb3.EpisodeEnds`) so no ``Monitor`` wrapper is needed; an
    episode ends on termination or truncation. Code that runs its own rollouts (the co-design
    loop) calls :meth:`on_episode_end` instead. Both log ``train/beta``.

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
