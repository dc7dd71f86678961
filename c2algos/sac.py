"""SAC (Haarnoja et al., 2018) for SB3 with a ``precision`` setting and a lean gradient step.

The same algorithm, defaults, policies and save files as ``stable_baselines3.SAC`` (the Coadapt
baselines' learner), plus what :class:`c2algos.td3.TD3` adds to TD3: ``precision="bf16"``
autocast with fp32 weights, losses, log-probabilities and targets, a fused Adam, one foreach
Polyak update, construction without an env, ``learn_offline`` and ``policy_value`` (with the
mean action, SAC's deterministic policy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC as SB3SAC
from stable_baselines3.common.type_aliases import GymEnv
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import SACPolicy
from torch import nn
from torch.nn import functional as F

import c2algos._sb3 as _sb3
from c2algos.batches import step_batches
from c2algos.offline import OfflineMixin
from c2algos.precision import PrecisionMixin, mean_of

__all__ = ["SAC"]


class SAC(PrecisionMixin, OfflineMixin, _sb3.AlgorithmHooks, SB3SAC):
    """SB3's SAC with ``precision``, a fused Adam and one foreach Polyak update per step.

    Args:
        policy: the policy model to use (``"MlpPolicy"``, ...).
        env: the env, or None for offline use (then pass ``observation_space`` and
            ``action_space``).
        precision: ``"fp32"`` (default) or ``"bf16"``, see :mod:`c2algos.precision`.
        observation_space: observation space when ``env`` is None.
        action_space: action space when ``env`` is None.
        kwargs: the arguments of ``stable_baselines3.SAC`` (``learning_rate``, ``ent_coef``,
            ``policy_kwargs``, ...), with its defaults.
    """

    policy: SACPolicy

    def __init__(
        self,
        policy: str | type[SACPolicy],
        env: GymEnv | str | None = None,
        precision: str = "fp32",
        observation_space: spaces.Space | None = None,
        action_space: spaces.Box | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        self._init_precision(precision)
        super().__init__(policy, env, _init_setup_model=False, **kwargs)  # type: ignore[arg-type]
        self._set_spaces(env, observation_space, action_space, _init_setup_model)
        if _init_setup_model:
            self._build_model()

    def _build_model(self) -> None:
        if self.target_entropy == "auto" and self.action_space is not None:
            # SB3 reads it from self.env, which an env-less model lacks: -dim(A), as SB3 does.
            self.target_entropy = float(-np.prod(self.action_space.shape).astype(np.float32))
        super()._build_model()

    def _target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [(self.critic, self.critic_target)]

    def policy_action(self, observations: th.Tensor) -> th.Tensor:
        """The deterministic (mean) action in ``[-1, 1]``."""
        return self.actor(observations, deterministic=True)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        _sb3.update_learning_rate(self, optimizers)

        ent_coef_losses, ent_coefs, actor_losses, critic_losses = [], [], [], []
        for gradient_step, (data,) in enumerate(step_batches([self], gradient_steps, batch_size)):
            discounts = data.discounts if data.discounts is not None else self.gamma
            if self.use_sde:
                self.actor.reset_noise()

            # The actor's output layers run in fp32 (c2algos.precision): log-probs are fp32.
            with self.autocast():
                actions_pi, log_prob = self.actor.action_log_prob(data.observations)
            log_prob = log_prob.float().reshape(-1, 1)

            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                # Detached: the entropy loss must not move the actor (softlearning issue 60).
                ent_coef = th.exp(self.log_ent_coef.detach())
                ent_coef_loss = -(
                    self.log_ent_coef * (log_prob + self.target_entropy).detach()
                ).mean()
                ent_coef_losses.append(ent_coef_loss.detach())
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.detach().reshape(()))

            with th.no_grad():
                with self.autocast():
                    next_actions, next_log_prob = self.actor.action_log_prob(data.next_observations)
                    next_q = th.cat(self.critic_target(data.next_observations, next_actions), dim=1)
                next_q = next_q.float().min(dim=1, keepdim=True).values
                next_q = next_q - ent_coef * next_log_prob.float().reshape(-1, 1)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q

            with self.autocast():
                current_q = self.critic(data.observations, data.actions)
            critic_loss = 0.5 * sum(F.mse_loss(q.float(), target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.detach())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            with self.autocast():
                q_pi = th.cat(self.critic(data.observations, actions_pi), dim=1)
            min_q_pi = q_pi.float().min(dim=1, keepdim=True).values
            actor_loss = (ent_coef * log_prob - min_q_pi).mean()
            actor_losses.append(actor_loss.detach())
            self.actor.optimizer.zero_grad()
            # Gradients for the actor only: the critic's weight gradients would be discarded.
            actor_loss.backward(inputs=self._actor_params)
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                self.update_targets()
                # Copy running stats, see SB3 GH issue #996 (empty lists for MLPs).
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self.n_updates += gradient_steps
        self.logger.record("train/n_updates", self.n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", mean_of(ent_coefs))
        self.logger.record("train/actor_loss", mean_of(actor_losses))
        self.logger.record("train/critic_loss", mean_of(critic_losses))
        if ent_coef_losses:
            self.logger.record("train/ent_coef_loss", mean_of(ent_coef_losses))
