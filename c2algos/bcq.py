"""Batch-Constrained deep Q-learning (BCQ) for continuous actions, SB3-style.

Fujimoto, Meger & Precup (2019), "Off-Policy Deep Reinforcement Learning without Exploration";
the population network of C2's "Population-BCQ" ablation. Per gradient step:

1. VAE ``G(a|s)``: reconstruction MSE + ``kl_weight`` * KL(N(mean, std) || N(0, 1)).
2. Critics: target ``r + gamma * max_j [lmbda * min_i Q'_i(s', a_j)
   + (1 - lmbda) * max_i Q'_i(s', a_j)]`` over ``n_action_samples`` actions
   ``a_j = xi'(s', G(s'))`` (soft clipped double Q).
3. Perturbation actor: maximise ``Q1(s, xi(s, G(s)))``; then Polyak updates of both targets.

Actions live in SB3's scaled ``[-1, 1]`` space, so ``phi`` is a fraction of the half-range.
BCQ has no target policy smoothing noise: the VAE samples play that role. As in Fujimoto's
reference code, the target takes the best of 10 samples per next state and acting the best of
100 (:mod:`c2algos.bcq_policies`); ``policy_value`` (the Q-surrogate) uses the deterministic
``mode_action``, the perturbed decoder action at ``z = 0``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch import nn
from torch.nn import functional as F

import c2algos._sb3 as _sb3
from c2algos._sb3 import saves_torch_state
from c2algos.batches import step_batches
from c2algos.bcq_policies import VAE, BCQPolicy, MlpPolicy, PerturbationActor
from c2algos.offline import OfflineMixin
from c2algos.precision import PrecisionMixin, mean_of

__all__ = ["BCQ"]


@saves_torch_state("policy", "actor.optimizer", "critic.optimizer", "vae.optimizer")
class BCQ(PrecisionMixin, OfflineMixin, _sb3.AlgorithmHooks, OffPolicyAlgorithm):
    """BCQ: Q-learning restricted to perturbed actions of a generative model of the data.

    Offline through ``learn_offline(data, gradient_steps)`` (the intended use), online through
    ``learn()`` like any SB3 off-policy algorithm; buildable without an env from the spaces.
    Logs ``train/vae_loss``, ``train/critic_loss`` and ``train/actor_loss``.

    Args:
        policy: the policy model to use (``"MlpPolicy"``).
        env: the env, or None (then pass ``observation_space`` and ``action_space``).
        learning_rate: Adam learning rate of VAE, actor and critics (Fujimoto: 1e-3).
        buffer_size: replay buffer capacity.
        learning_starts: env steps collected before the first gradient step in ``learn()``.
        batch_size: minibatch size (Fujimoto: 100).
        tau: Polyak coefficient of the target networks.
        gamma: discount factor.
        train_freq: update the model every ``train_freq`` steps.
        gradient_steps: gradient steps per update.
        action_noise: exploration noise of ``learn()``.
        replay_buffer_class: replay buffer class.
        replay_buffer_kwargs: its keyword arguments.
        optimize_memory_usage: SB3's memory-saving replay buffer variant.
        policy_delay: the actor and the targets are updated every ``policy_delay`` critic
            updates (Fujimoto: 1, every step).
        phi: ``Phi``, largest perturbation of a VAE action per dimension (0.05).
        lmbda: weight of the min in the soft clipped double-Q target (0.75).
        n_action_samples: VAE samples per next state in the critic's target (Fujimoto: 10).
        n_inference_samples: VAE samples per state when acting (Fujimoto: 100).
        kl_weight: weight of the KL term of the VAE loss (0.5).
        precision: ``"fp32"`` (default) or ``"bf16"``, see :mod:`c2algos.precision`.
        stats_window_size: episodes averaged in the rollout logs.
        tensorboard_log: TensorBoard folder, or None.
        policy_kwargs: keyword arguments of :class:`~c2algos.bcq_policies.BCQPolicy`.
        verbose: 0 silent, 1 info, 2 debug.
        seed: random seed.
        device: torch device.
        observation_space: observation space when ``env`` is None.
        action_space: action space when ``env`` is None.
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
        n_inference_samples: int = 100,
        kl_weight: float = 0.5,
        precision: str = "fp32",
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
        for name, value in (
            ("n_action_samples", n_action_samples),
            ("n_inference_samples", n_inference_samples),
            ("policy_delay", policy_delay),
        ):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        if not phi >= 0.0:
            raise ValueError(f"phi must be >= 0 (in [0, inf)), got {phi}")
        self._init_precision(precision)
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
                "n_inference_samples": n_inference_samples,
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
        self.n_inference_samples = n_inference_samples
        self.kl_weight = kl_weight
        self._set_spaces(env, observation_space, action_space, _init_setup_model)
        if _init_setup_model:
            self._build_model()

    def _build_model(self) -> None:
        super()._build_model()
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self.vae = self.policy.vae

    def _target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [
            (self.policy.critic, self.policy.critic_target),
            (self.policy.actor, self.policy.actor_target),
        ]

    def policy_action(self, observations: th.Tensor) -> th.Tensor:
        """The deterministic action: the perturbed decoder action at ``z = 0``."""
        return self.policy.mode_action(observations)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        _sb3.update_learning_rate(
            self, [self.actor.optimizer, self.critic.optimizer, self.vae.optimizer]
        )
        n = self.n_action_samples

        vae_losses, critic_losses, actor_losses = [], [], []
        for (data,) in step_batches([self], gradient_steps, batch_size):
            self.n_updates += 1
            discounts = data.discounts if data.discounts is not None else self.gamma
            obs, actions = data.observations, data.actions
            features = self.policy.features(obs)

            # The latent mean and std come from thin fp32 layers (c2algos.precision).
            with self.autocast():
                reconstruction, mean, std = self.vae(features, actions)
            kl = -0.5 * (1 + th.log(std.pow(2)) - mean.pow(2) - std.pow(2)).mean()
            vae_loss = F.mse_loss(reconstruction.float(), actions) + self.kl_weight * kl
            vae_losses.append(vae_loss.detach())
            self.vae.optimizer.zero_grad()
            vae_loss.backward()
            self.vae.optimizer.step()

            with th.no_grad():
                next_obs = data.next_observations.repeat_interleave(n, dim=0)
                next_features = self.policy.features(next_obs)
                with self.autocast():
                    next_actions = self.actor_target(next_features, self.vae.decode(next_features))
                    next_q = th.cat(self.critic_target(next_obs, next_actions), dim=1)
                next_q = next_q.float()
                # Soft clipped double Q: mostly the pessimistic min, some of the max.
                next_q = (
                    self.lmbda * next_q.min(dim=1).values
                    + (1 - self.lmbda) * next_q.max(dim=1).values
                )
                next_q = next_q.view(-1, n).max(dim=1, keepdim=True).values
                target_q = data.rewards + (1 - data.dones) * discounts * next_q

            with self.autocast():
                current_q = self.critic(obs, actions)
            critic_loss = sum(F.mse_loss(q.float(), target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.detach())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self.n_updates % self.policy_delay == 0:
                with self.autocast():
                    # The VAE is not trained by the actor loss: sample it without a graph.
                    with th.no_grad():
                        sampled_actions = self.vae.decode(features)
                    q_pi = self.critic.q1_forward(obs, self.actor(features, sampled_actions))
                actor_loss = -q_pi.float().mean()
                actor_losses.append(actor_loss.detach())
                self.actor.optimizer.zero_grad()
                # Gradients for the actor only: the critic's weight gradients would be discarded.
                actor_loss.backward(inputs=self._actor_params)
                self.actor.optimizer.step()
                self.update_targets()

        self.logger.record("train/n_updates", self.n_updates, exclude="tensorboard")
        self.logger.record("train/vae_loss", mean_of(vae_losses))
        self.logger.record("train/critic_loss", mean_of(critic_losses))
        if actor_losses:
            self.logger.record("train/actor_loss", mean_of(actor_losses))

    def _unsaved_attributes(self) -> list[str]:
        return [
            *super()._unsaved_attributes(),
            "actor",
            "critic",
            "actor_target",
            "critic_target",
            "vae",
        ]
