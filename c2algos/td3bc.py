"""TD3+BC (Fujimoto & Gu, 2021) for SB3: the population network of C2 (Eq. 9).

Actor loss, in the paper's convention::

    J(phi) = -Q(s, pi(s)) / mean|Q| + alpha * mean((pi(s) - a)^2),      alpha = 0.4

Fujimoto's reference writes ``-(2.5 / mean|Q|) * Q + MSE``: the same objective multiplied by
2.5 = 1 / 0.4, hence the same minimiser (and, as Adam's steps are nearly invariant to a constant
loss scale, practically the same training). ``alpha`` here is the paper's: 0.4 is Fujimoto's 2.5.

The MSE averages over batch and action dimensions and is computed on actions in SB3's scaled
``[-1, 1]`` space (what the tanh actor outputs and the replay buffer stores). ``mean|Q|`` is a
constant (no gradient flows through it), chosen by ``q_normaliser``:

* ``"policy"`` (:class:`TD3BC`'s default: Fujimoto's, and the official C2 code's population):
  ``mean|Q1(s, pi(s))|`` -- the very values of the RL term.
* ``"data"`` (:class:`~c2algos.adaptive_bc.AdaptiveBCTD3`'s default: Eqs. 9 and 12's
  denominator as printed, and the official C2 code's individual): ``mean|Q1(s_i, a_i)|`` over
  the batch's data actions, reusing the critic's pre-update output of the same gradient step.

Neither choice costs a forward pass. Everything else (critic, targets, ``precision``) is
:class:`c2algos.td3.TD3`'s.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from c2algos.td3 import TD3, ActorLoss

__all__ = ["Q_NORMALISERS", "ActorLoss", "BCRegularisedTD3", "TD3BC", "td3bc_actor_loss"]

Q_NORMALISERS = ("policy", "data")


def td3bc_actor_loss(
    q_pi: th.Tensor,
    pi_actions: th.Tensor,
    data_actions: th.Tensor,
    bc_weight: float,
    q_reference: th.Tensor | None = None,
) -> ActorLoss:
    """Eqs. 9 and 12: ``-Q(s, pi(s)) / mean|Q| + w * mean((pi(s) - a)^2)``.

    Args:
        q_pi: ``Q1(s, pi(s))``, shape ``(batch, 1)``.
        pi_actions: ``pi(s)`` in ``[-1, 1]``.
        data_actions: the dataset's actions ``a`` in ``[-1, 1]``.
        bc_weight: ``alpha`` (Eq. 9) or ``beta`` (Eq. 12).
        q_reference: values whose mean magnitude normalises Q; ``q_pi`` if None.
    """
    # Detached: the normaliser only rescales the RL term, it is not something to optimise.
    q_normaliser = (q_pi if q_reference is None else q_reference).abs().mean().detach()
    bc_loss = F.mse_loss(pi_actions, data_actions)
    return ActorLoss(-q_pi.mean() / q_normaliser + bc_weight * bc_loss, bc_loss, q_normaliser)


class BCRegularisedTD3(TD3):
    """TD3 whose actor loss carries a behaviour-cloning term (Eqs. 9 and 12), online or offline.

    The common base of :class:`TD3BC` (fixed weight ``alpha``) and
    :class:`~c2algos.adaptive_bc.AdaptiveBCTD3` (adaptive weight ``beta``); subclasses define
    :attr:`bc_weight`. Online, ``learn()`` works as for SB3's ``TD3``. Offline,
    ``learn_offline(data, gradient_steps)`` trains on a ``ReplayBuffer`` or a dict of arrays with
    no env interaction; the model may be built without an env (``env=None`` with
    ``observation_space`` and ``action_space``, or ``from_spaces(observation_space,
    action_space)``). Logs ``train/actor_loss``, ``train/critic_loss``, ``train/bc_loss``,
    ``train/q_normaliser`` and the weight (``train/alpha`` or ``train/beta``).

    Defaults follow the paper's table: Adam 3e-4, tau 5e-3, batch 256, target noise 0.2 clipped at
    0.5. ``policy_delay`` keeps TD3/Fujimoto's 2 (the paper's table lists 1).

    Args:
        policy: the policy model to use (``"MlpPolicy"``, ...).
        env: the env, or None for offline use (then pass ``observation_space`` and
            ``action_space``).
        q_normaliser: ``"policy"`` (Fujimoto, default here) or ``"data"`` (Eq. 12, the
            default of ``AdaptiveBCTD3``), see the module docstring.
        learning_rate: Adam's learning rate (the paper's 3e-4), or a schedule.
        kwargs: the other arguments of :class:`c2algos.td3.TD3` (those of SB3's ``TD3``, plus
            ``precision``, ``observation_space``, ``action_space``).
    """

    # Log key of the weight: train/<name>.
    _bc_weight_name: ClassVar[str]

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None = None,
        q_normaliser: str = "policy",
        learning_rate: float | Schedule = 3e-4,
        **kwargs: Any,
    ):
        if q_normaliser not in Q_NORMALISERS:
            raise ValueError(f"q_normaliser must be one of {Q_NORMALISERS}, got {q_normaliser!r}")
        self.q_normaliser = q_normaliser
        super().__init__(policy, env, learning_rate=learning_rate, **kwargs)

    @property
    @abstractmethod
    def bc_weight(self) -> float:
        """Weight of the behaviour-cloning term in the actor loss."""

    def actor_loss(
        self, observations: th.Tensor, actions: th.Tensor, q_data: th.Tensor | None = None
    ) -> ActorLoss:
        """Actor loss (Eq. 9/12) of a batch.

        Args:
            observations: the batch's states.
            actions: the batch's actions in ``[-1, 1]``.
            q_data: ``Q1(s, a)`` of the batch for the ``"data"`` normaliser; computed here if
                None (``train`` passes the critic's output it already has).
        """
        pi_actions = self.actor(observations)
        q_pi = self.critic.q1_forward(observations, pi_actions).float()
        if self.q_normaliser == "data" and q_data is None:
            with th.no_grad():
                q_data = self.critic.q1_forward(observations, actions).float()
        q_reference = q_data if self.q_normaliser == "data" else None
        return td3bc_actor_loss(q_pi, pi_actions.float(), actions, self.bc_weight, q_reference)

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        super().train(gradient_steps, batch_size)
        self.logger.record(f"train/{self._bc_weight_name}", self.bc_weight)


class TD3BC(BCRegularisedTD3):
    """TD3+BC: TD3 with the fixed-weight behaviour-cloning actor loss of Eq. 9.

    Args:
        policy: the policy model to use (``"MlpPolicy"``, ...).
        env: the env, or None for offline use (then pass ``observation_space`` and
            ``action_space``).
        alpha: weight of the behaviour-cloning term in the paper's convention (>= 0);
            Fujimoto's 2.5 is 0.4 here. 0 gives TD3's actor update on a normalised Q.
        kwargs: the arguments of :class:`BCRegularisedTD3` (those of SB3's ``TD3``, plus
            ``q_normaliser``, ``precision``, ``observation_space``, ``action_space``).
    """

    _bc_weight_name = "alpha"

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None = None,
        alpha: float = 0.4,
        **kwargs: Any,
    ):
        if not alpha >= 0.0:
            raise ValueError(f"alpha must be >= 0 (in [0, inf)), got {alpha}")
        self.alpha = float(alpha)
        super().__init__(policy, env, **kwargs)

    @property
    def bc_weight(self) -> float:
        """``alpha`` of Eq. 9."""
        return self.alpha
