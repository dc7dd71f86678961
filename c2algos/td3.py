"""TD3 (Fujimoto et al., 2018) for SB3 with a ``precision`` setting and a lean gradient step.

The same algorithm and defaults as ``stable_baselines3.TD3``, and a drop-in replacement for it
(same policies, save files and ``learn()``), plus:

* ``precision="bf16"``: bf16 autocast for the hidden layers, fp32 weights, losses and TD
  targets (see :mod:`c2algos.precision`);
* a fused Adam, the Polyak update of both targets in one foreach call, losses read back once
  per ``train()`` call;
* what :class:`~c2algos.offline.OfflineMixin` adds: construction without an env,
  ``learn_offline``, ``policy_value`` (the Q-surrogate's ``Q1(s, pi(s))``).

``train()`` follows SB3's, one gradient step per iteration::

    critic:  y = r + gamma * (1 - d) * min_i Q'_i(s', clip(pi'(s') + clip(eps, -c, c), -1, 1))
             minimise sum_i (Q_i(s, a) - y)^2
    actor (every policy_delay steps):  minimise actor_loss(s, a)  (TD3: -Q1(s, pi(s)))
    targets: theta' <- (1 - tau) theta' + tau theta

Subclasses change the actor's objective only, through :meth:`TD3.actor_loss`
(:class:`~c2algos.td3bc.TD3BC`, :class:`~c2algos.adaptive_bc.AdaptiveBCTD3`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3 as SB3TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.td3.policies import TD3Policy
from torch import nn
from torch.nn import functional as F

import c2algos._sb3 as _sb3
from c2algos.batches import step_batches
from c2algos.offline import OfflineMixin
from c2algos.precision import PrecisionMixin, mean_of
from c2algos.squash import ACTOR_SQUASHES, InwardTanh

__all__ = ["TD3", "ActorLoss"]


class ActorLoss(NamedTuple):
    """The actor's loss of one batch and, for the BC variants, its parts (for the logs)."""

    loss: th.Tensor
    bc_loss: th.Tensor | None = None
    q_normaliser: th.Tensor | None = None


class TD3(PrecisionMixin, OfflineMixin, _sb3.AlgorithmHooks, SB3TD3):
    """SB3's TD3 with ``precision``, a fused Adam and one foreach Polyak update per step.

    Args:
        policy: the policy model to use (``"MlpPolicy"``, ...).
        env: the env, or None for offline use (then pass ``observation_space`` and
            ``action_space``).
        learning_rate: Adam's learning rate (SB3's default 1e-3), or a schedule.
        buffer_size: replay buffer capacity.
        learning_starts: env steps collected before the first gradient step in ``learn()``.
        batch_size: minibatch size.
        tau: Polyak coefficient of the target networks, in (0, 1].
        gamma: discount factor.
        train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
        gradient_steps: gradient steps per update (-1: as many as env steps collected).
        action_noise: exploration noise of ``learn()``.
        replay_buffer_class: replay buffer class (SB3's ``ReplayBuffer`` by default).
        replay_buffer_kwargs: its keyword arguments.
        optimize_memory_usage: SB3's memory-saving replay buffer variant.
        n_steps: n-step returns of the replay buffer.
        policy_delay: critic updates per actor and target update.
        target_policy_noise: std of the target policy smoothing noise (scaled actions).
        target_noise_clip: clip of that noise.
        precision: ``"fp32"`` (default) or ``"bf16"``, see :mod:`c2algos.precision`.
        actor_squash: the actor's output squashing, ``"tanh"`` (default) or ``"inward"``
            (``tanh`` whose gradients towards the inside of the box are not damped, for actors
            that saturate), see :mod:`c2algos.squash`.
        actor_output_init: half-width ``w`` of a uniform ``U(-w, w)`` init of the actor's output
            layer, weights and bias (Lillicrap et al., 2016, DDPG: 3e-3), so that a new actor's
            actions are near 0; None (default) keeps SB3's init.
        grad_clamp: clamp every element of the actor's and the critics' gradients to
            ``[-grad_clamp, grad_clamp]`` before the optimiser step (the official C2 code: 1.0);
            None (default): no clamp.
        stats_window_size: episodes averaged in the rollout logs.
        tensorboard_log: TensorBoard folder, or None.
        policy_kwargs: keyword arguments of the policy (``net_arch``, ...).
        verbose: 0 silent, 1 info, 2 debug.
        seed: random seed.
        device: torch device (``"auto"``: CUDA when available).
        observation_space: observation space when ``env`` is None.
        action_space: action space when ``env`` is None.
    """

    policy: TD3Policy

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str | None = None,
        learning_rate: float | Schedule = 1e-3,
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
        precision: str = "fp32",
        actor_squash: str = "tanh",
        actor_output_init: float | None = None,
        grad_clamp: float | None = None,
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
        self._init_precision(precision)
        if actor_squash not in ACTOR_SQUASHES:
            raise ValueError(
                f"actor_squash must be one of {sorted(ACTOR_SQUASHES)}, got {actor_squash!r}"
            )
        self.actor_squash = actor_squash
        if actor_output_init is not None and not actor_output_init > 0:
            raise ValueError(f"actor_output_init must be > 0 or None, got {actor_output_init!r}")
        self.actor_output_init = actor_output_init
        if grad_clamp is not None and not grad_clamp > 0:
            raise ValueError(f"grad_clamp must be > 0 or None, got {grad_clamp!r}")
        self.grad_clamp = grad_clamp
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
        self._set_spaces(env, observation_space, action_space, _init_setup_model)
        if _init_setup_model:
            self._build_model()

    def _build_model(self) -> None:
        super()._build_model()
        if self.actor_squash == "inward":
            for actor in (self.actor, self.actor_target):
                if not isinstance(actor.mu[-1], nn.Tanh):
                    raise ValueError("actor_squash='inward' needs an actor ending in nn.Tanh")
                actor.mu[-1] = InwardTanh()
        if self.actor_output_init is not None:
            output = next(m for m in reversed(self.actor.mu) if isinstance(m, nn.Linear))
            for tensor in (output.weight, output.bias):
                nn.init.uniform_(tensor, -self.actor_output_init, self.actor_output_init)
            self.actor_target.load_state_dict(self.actor.state_dict())
        if self.grad_clamp is not None:
            # Hooks on the parameters clamp each gradient as backward() writes it, so every
            # update path (critic, actor, a subclass's loss) is covered.
            bound = self.grad_clamp
            for module in (self.actor, self.critic):
                for param in module.parameters():
                    param.register_hook(lambda grad: grad.clamp(-bound, bound))

    def _target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [(self.critic, self.critic_target), (self.actor, self.actor_target)]

    def policy_action(self, observations: th.Tensor) -> th.Tensor:
        """The deterministic action ``pi(s)`` in ``[-1, 1]``."""
        return self.actor(observations)

    def actor_loss(
        self, observations: th.Tensor, actions: th.Tensor, q_data: th.Tensor | None = None
    ) -> ActorLoss:
        """TD3's actor loss ``-mean Q1(s, pi(s))`` of a batch (``actions`` unused here).

        Args:
            observations: the batch's states.
            actions: the batch's actions in ``[-1, 1]`` (for the BC variants).
            q_data: ``Q1(s, a)`` of the batch, as the critic step computed it (for the
                ``"data"`` normaliser of the BC variants).
        """
        return ActorLoss(-self.critic.q1_forward(observations, self.actor(observations)).mean())

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        _sb3.update_learning_rate(self, [self.actor.optimizer, self.critic.optimizer])

        critic_losses: list[th.Tensor] = []
        actor_losses: list[ActorLoss] = []
        for (data,) in step_batches([self], gradient_steps, batch_size):
            self.n_updates += 1
            discounts = data.discounts if data.discounts is not None else self.gamma

            # Critic: clipped double-Q target with target policy smoothing; target in fp32.
            with th.no_grad():
                noise = th.randn_like(data.actions).mul_(self.target_policy_noise)
                noise = noise.clamp_(-self.target_noise_clip, self.target_noise_clip)
                with self.autocast():
                    next_actions = (self.actor_target(data.next_observations) + noise).clamp(-1, 1)
                    next_q = th.cat(self.critic_target(data.next_observations, next_actions), dim=1)
                next_q = next_q.float().min(dim=1, keepdim=True).values
                target_q = data.rewards + (1 - data.dones) * discounts * next_q

            with self.autocast():
                current_q = self.critic(data.observations, data.actions)
            critic_loss = sum(F.mse_loss(q.float(), target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.detach())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            # Actor and targets, delayed.
            if self.n_updates % self.policy_delay == 0:
                with self.autocast():
                    loss = self.actor_loss(
                        data.observations, data.actions, current_q[0].detach().float()
                    )
                actor_losses.append(ActorLoss(*(x if x is None else x.detach() for x in loss)))
                self.actor.optimizer.zero_grad()
                # Gradients for the actor only: the critic's weight gradients would be discarded.
                loss.loss.backward(inputs=self._actor_params)
                self.actor.optimizer.step()
                self.update_targets()
                # Copy running stats, see SB3 GH issue #996 (empty lists for MLPs).
                polyak_update(
                    self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0
                )
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self.n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", mean_of(critic_losses))
        if actor_losses:
            self.logger.record("train/actor_loss", mean_of(a.loss for a in actor_losses))
            if actor_losses[0].bc_loss is not None:
                self.logger.record("train/bc_loss", mean_of(a.bc_loss for a in actor_losses))
            if actor_losses[0].q_normaliser is not None:
                self.logger.record(
                    "train/q_normaliser", mean_of(a.q_normaliser for a in actor_losses)
                )
