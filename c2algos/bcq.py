"""Batch-Constrained deep Q-learning (BCQ) for continuous actions, SB3-style.

Fujimoto, Meger & Precup (2019), "Off-Policy Deep Reinforcement Learning without Exploration";
the population network of C2's "Population-BCQ" ablation. Per gradient step:

1. VAE ``G(a|s)``: reconstruction MSE + ``kl_weight`` * KL(N(mean, std) || N(0, 1)).
2. Critics: target ``r + gamma * max_j [lmbda * min_i Q'_i(s', a_j) + (1 - lmbda) * max_i Q'_i(s', a_j)]``
   over ``n_action_samples`` actions ``a_j = xi'(s', G(s'))`` (soft clipped double Q).
3. Perturbation actor: maximise ``Q1(s, xi(s, G(s)))``; then Polyak updates of both targets.

Actions live in SB3's scaled ``[-1, 1]`` space, so ``phi`` is a fraction of the half-range.
BCQ has no target policy smoothing noise: the VAE samples play that role.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from c2algos.bcq_policies import VAE, BCQPolicy, MlpPolicy, PerturbationActor
from c2algos.offline import OfflineMixin

__all__ = ["BCQ"]


class BCQ(OfflineMixin, OffPolicyAlgorithm):
    """BCQ: Q-learning restricted to perturbed actions of a generative model of the data.

    Offline through ``learn_offline(data, gradient_steps)`` (the intended use), online through
    ``learn()`` like any SB3 off-policy algorithm; buildable without an env from the spaces.
    Logs ``train/vae_loss``, ``train/critic_loss`` and ``train/actor_loss``.

    :param policy: the policy model to use (``"MlpPolicy"``).
    :param env: the env, or None (then pass ``observation_space`` and ``action_space``).
    :param learning_rate: Adam learning rate of VAE, actor and critics (Fujimoto: 1e-3).
    :param batch_size: minibatch size (Fujimoto: 100).
    :param policy_delay: the actor and the targets are updated every ``policy_delay`` critic
        updates (Fujimoto: 1, every step).
    :param phi: ``Phi``, largest perturbation of a VAE action per dimension (0.05).
    :param lmbda: weight of the min in the soft clipped double-Q target (0.75).
    :param n_action_samples: VAE samples per state, for the target and for action selection (10).
    :param kl_weight: weight of the KL term of the VAE loss (0.5).
    :param observation_space: observation space when ``env`` is None.
    :param action_space: action space when ``env`` is None.

    Other parameters are those of SB3's off-policy algorithms (see ``stable_baselines3.TD3``).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: BCQPolicy
    actor: PerturbationActor
    actor_target: PerturbationActor
    critic: ContinuousCritic
    critic_target: ContinuousCritic
    vae: VAE

    def __init__(
        self,
        policy: str | type[BCQPolicy],
        env: GymEnv | str | None = None,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 100,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        policy_delay: int = 1,
        phi: float = 0.05,
        lmbda: float = 0.75,
        n_action_samples: int = 10,
        kl_weight: float = 0.5,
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
        if not 0.0 <= lmbda <= 1.0:
            raise ValueError(f"lmbda must be in [0, 1], got {lmbda}")
        if not phi >= 0.0 or n_action_samples < 1 or policy_delay < 1:
            raise ValueError(
                f"need phi >= 0, n_action_samples >= 1, policy_delay >= 1, got {phi}, {n_action_samples}, {policy_delay}"
            )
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
            # phi and the sample count shape the policy's action selection, so the policy owns them.
            policy_kwargs={
                **(policy_kwargs or {}),
                "max_perturbation": phi,
                "n_action_samples": n_action_samples,
            },
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.policy_delay = policy_delay
        self.phi = phi
        self.lmbda = lmbda
        self.n_action_samples = n_action_samples
        self.kl_weight = kl_weight
        self._set_spaces(env, observation_space, action_space, _init_setup_model)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self.vae = self.policy.vae

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(
            [self.actor.optimizer, self.critic.optimizer, self.vae.optimizer]
        )
        n = self.n_action_samples

        vae_losses, critic_losses, actor_losses = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
            obs, actions = replay_data.observations, replay_data.actions
            features = self.policy.features(obs)

            reconstruction, mean, std = self.vae(features, actions)
            kl = -0.5 * (1 + th.log(std.pow(2)) - mean.pow(2) - std.pow(2)).mean()
            vae_loss = F.mse_loss(reconstruction, actions) + self.kl_weight * kl
            vae_losses.append(vae_loss.item())
            self.vae.optimizer.zero_grad()
            vae_loss.backward()
            self.vae.optimizer.step()

            with th.no_grad():
                next_obs = replay_data.next_observations.repeat_interleave(n, dim=0)
                next_features = self.policy.features(next_obs)
                next_actions = self.actor_target(next_features, self.vae.decode(next_features))
                next_q = th.cat(self.critic_target(next_obs, next_actions), dim=1)
                # Soft clipped double Q: mostly the pessimistic min, some of the max.
                next_q = (
                    self.lmbda * next_q.min(dim=1).values
                    + (1 - self.lmbda) * next_q.max(dim=1).values
                )
                next_q = next_q.view(-1, n).max(dim=1, keepdim=True).values
                target_q = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q

            current_q = self.critic(obs, actions)
            critic_loss = sum(F.mse_loss(q, target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self._n_updates % self.policy_delay == 0:
                # The VAE is not trained by the actor loss: sample it without a graph.
                with th.no_grad():
                    sampled_actions = self.vae.decode(features)
                actor_loss = -self.critic.q1_forward(
                    obs, self.actor(features, sampled_actions)
                ).mean()
                actor_losses.append(actor_loss.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()

                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/vae_loss", np.mean(vae_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "actor_target",
            "critic_target",
            "vae",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer", "critic.optimizer", "vae.optimizer"], []
