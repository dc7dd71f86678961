"""TD3+BC (Fujimoto & Gu, 2021) for SB3: the population network of C2 (Eq. 9).

Actor loss, in the paper's convention::

    J(phi) = -Q(s, pi(s)) / mean|Q| + alpha * mean((pi(s) - a)^2),      alpha = 0.4

Fujimoto's reference writes ``-(2.5 / mean|Q|) * Q + MSE``: the same objective multiplied by
2.5 = 1 / 0.4, hence the same minimiser (and, as Adam's steps are nearly invariant to a constant
loss scale, practically the same training). ``alpha`` here is the paper's: 0.4 is Fujimoto's 2.5.

The MSE averages over batch and action dimensions and is computed on actions in SB3's scaled
``[-1, 1]`` space (what the tanh actor outputs and the replay buffer stores). ``mean|Q|`` is a
constant (no gradient flows through it), chosen by ``q_normaliser``:

* ``"policy"`` (default, Fujimoto): ``mean|Q1(s, pi(s))|`` -- the very values of the RL term.
* ``"data"`` (the official C2 code, Eq. 9's denominator as printed): ``mean|Q1(s, a_data)|``,
  reusing the critic's pre-update output of the same gradient step.

Neither choice costs a forward pass.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from c2algos.offline import OfflineMixin

__all__ = ["Q_NORMALISERS", "ActorLoss", "BCRegularisedTD3", "TD3BC", "td3bc_actor_loss"]

Q_NORMALISERS = ("policy", "data")


class ActorLoss(NamedTuple):
    loss: th.Tensor
    bc_loss: th.Tensor
    q_normaliser: th.Tensor


def td3bc_actor_loss(
    q_pi: th.Tensor,
    pi_actions: th.Tensor,
    data_actions: th.Tensor,
    bc_weight: float,
    q_reference: th.Tensor | None = None,
) -> ActorLoss:
    """Eqs. 9 and 12: ``-Q(s, pi(s)) / mean|Q| + w * mean((pi(s) - a)^2)``.

    :param q_pi: ``Q1(s, pi(s))``, shape ``(batch, 1)``.
    :param pi_actions: ``pi(s)`` in ``[-1, 1]``.
    :param data_actions: the dataset's actions ``a`` in ``[-1, 1]``.
    :param bc_weight: ``alpha`` (Eq. 9) or ``beta`` (Eq. 12).
    :param q_reference: values whose mean magnitude normalises Q; ``q_pi`` if None.
    """
    # Detached: the normaliser only rescales the RL term, it is not something to optimise.
    q_normaliser = (q_pi if q_reference is None else q_reference).abs().mean().detach()
    bc_loss = F.mse_loss(pi_actions, data_actions)
    return ActorLoss(-q_pi.mean() / q_normaliser + bc_weight * bc_loss, bc_loss, q_normaliser)


class BCRegularisedTD3(OfflineMixin, TD3):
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

    :param q_normaliser: ``"policy"`` (Fujimoto, default) or ``"data"`` (official C2 code), see
        the module docstring.
    :param observation_space: observation space when ``env`` is None.
    :param action_space: action space when ``env`` is None.

    Other parameters are those of ``stable_baselines3.TD3``.
    """

    policy: TD3Policy
    # Log key of the weight: train/<name>.
    _bc_weight_name: ClassVar[str]

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None = None,
        q_normaliser: str = "policy",
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        observation_space: spaces.Space | None = None,
        action_space: spaces.Box | None = None,
        _init_setup_model: bool = True,
    ):
        if q_normaliser not in Q_NORMALISERS:
            raise ValueError(f"q_normaliser must be one of {Q_NORMALISERS}, got {q_normaliser!r}")
        super().__init__(
            policy,
            env,  # type: ignore[arg-type]
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self.q_normaliser = q_normaliser
        self._set_spaces(env, observation_space, action_space, _init_setup_model)
        if _init_setup_model:
            self._setup_model()

    @property
    @abstractmethod
    def bc_weight(self) -> float:
        """Weight of the behaviour-cloning term in the actor loss."""

    def actor_loss(
        self, observations: th.Tensor, actions: th.Tensor, q_data: th.Tensor | None = None
    ) -> ActorLoss:
        """Actor loss (Eq. 9/12) of a batch; ``actions`` in ``[-1, 1]``.

        :param q_data: ``Q1(s, a)`` of the batch for the ``"data"`` normaliser; computed here if
            None (``train`` passes the critic's output it already has).
        """
        pi_actions = self.actor(observations)
        q_pi = self.critic.q1_forward(observations, pi_actions)
        if self.q_normaliser == "data" and q_data is None:
            with th.no_grad():
                q_data = self.critic.q1_forward(observations, actions)
        q_reference = q_data if self.q_normaliser == "data" else None
        return td3bc_actor_loss(q_pi, pi_actions, actions, self.bc_weight, q_reference)

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])

        actor_losses, bc_losses, q_normalisers, critic_losses = [], [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma

            # Critic: TD3's clipped double-Q target with target policy smoothing (appendix Eq. 15).
            with th.no_grad():
                noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(replay_data.next_observations) + noise).clamp(
                    -1, 1
                )
                next_q_values = th.cat(
                    self.critic_target(replay_data.next_observations, next_actions), dim=1
                )
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                target_q_values = (
                    replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values
                )

            current_q_values = self.critic(replay_data.observations, replay_data.actions)
            critic_loss = sum(
                F.mse_loss(current_q, target_q_values) for current_q in current_q_values
            )
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            # Actor: Eq. 9 (alpha) / Eq. 12 (beta), delayed as in TD3.
            if self._n_updates % self.policy_delay == 0:
                loss = self.actor_loss(
                    replay_data.observations, replay_data.actions, current_q_values[0].detach()
                )
                actor_losses.append(loss.loss.item())
                bc_losses.append(loss.bc_loss.item())
                q_normalisers.append(loss.q_normaliser.item())
                self.actor.optimizer.zero_grad()
                loss.loss.backward()
                self.actor.optimizer.step()

                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                # Copy running stats, see SB3 GH issue #996
                polyak_update(
                    self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0
                )
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record(f"train/{self._bc_weight_name}", self.bc_weight)
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
            self.logger.record("train/bc_loss", np.mean(bc_losses))
            self.logger.record("train/q_normaliser", np.mean(q_normalisers))
        self.logger.record("train/critic_loss", np.mean(critic_losses))


class TD3BC(BCRegularisedTD3):
    """TD3+BC: TD3 with the fixed-weight behaviour-cloning actor loss of Eq. 9.

    :param policy: the policy model to use (``"MlpPolicy"``, ...).
    :param env: the env, or None for offline use (then pass ``observation_space`` and
        ``action_space``).
    :param alpha: weight of the behaviour-cloning term in the paper's convention (>= 0); Fujimoto's
        2.5 is 0.4 here. 0 gives TD3's actor update on a normalised Q.
    :param kwargs: the arguments of :class:`BCRegularisedTD3` (those of SB3's ``TD3``, plus
        ``q_normaliser``, ``observation_space``, ``action_space``).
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
