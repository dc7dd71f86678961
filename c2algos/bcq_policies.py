"""Policy of BCQ (Fujimoto, Meger & Precup, 2019, continuous actions): VAE, perturbation actor,
twin critics.

Two actions per state:

* the acting policy (``predict``): the best, by ``Q1``, of ``n_inference_samples`` VAE samples
  each moved by the perturbation actor -- 100 samples, as Fujimoto's ``select_action``
  (github.com/sfujim/BCQ, ``continuous_BCQ/BCQ.py``); stochastic through the samples.
* the deterministic action of :meth:`BCQPolicy.mode_action`: the perturbation of the decoder's
  action at the latent's mean ``z = 0`` (the VAE's most likely action, moved by ``xi``). The
  Q-surrogate scores designs with it, so a design's score does not depend on random draws.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import create_mlp, get_actor_critic_arch
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

import c2algos._sb3 as _sb3

__all__ = ["BCQPolicy", "MlpPolicy", "PerturbationActor", "VAE"]


class VAE(nn.Module):
    """Conditional VAE ``G(a | s)``: a generative model of the dataset's actions given the state.

    Args:
        features_dim: size of the state features.
        action_dim: size of the action.
        latent_dim: size of the latent code.
        net_arch: hidden layers of the encoder and of the decoder.
        activation_fn: activation function.
        latent_clip: prior samples are clipped to ``[-latent_clip, latent_clip]`` (0.5).
    """

    def __init__(
        self,
        features_dim: int,
        action_dim: int,
        latent_dim: int,
        net_arch: list[int],
        activation_fn: type[nn.Module],
        latent_clip: float = 0.5,
    ):
        super().__init__()
        self.latent_dim = latent_dim
        self.latent_clip = latent_clip
        self.encoder = nn.Sequential(
            *create_mlp(features_dim + action_dim, -1, net_arch, activation_fn)
        )
        hidden_dim = net_arch[-1] if net_arch else features_dim + action_dim
        self.mean = nn.Linear(hidden_dim, latent_dim)
        self.log_std = nn.Linear(hidden_dim, latent_dim)
        self.decoder = nn.Sequential(
            *create_mlp(
                features_dim + latent_dim, action_dim, net_arch, activation_fn, squash_output=True
            )
        )

    def forward(
        self, features: th.Tensor, actions: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Reconstruct ``actions``; returns the reconstruction and the latent mean and std.

        Args:
            features: state features.
            actions: the data's actions in ``[-1, 1]``.
        """
        hidden = self.encoder(th.cat([features, actions], dim=1))
        mean = self.mean(hidden)
        # Fujimoto's bounds keep exp() finite and the KL term well-conditioned.
        std = self.log_std(hidden).clamp(-4, 15).exp()
        latent = mean + std * th.randn_like(std)
        return self.decode(features, latent), mean, std

    def decode(self, features: th.Tensor, latent: th.Tensor | None = None) -> th.Tensor:
        """Actions in ``[-1, 1]`` decoded from ``latent`` (default: drawn from the clipped prior).

        Args:
            features: state features.
            latent: latent codes, one row per state; None: ``N(0, 1)`` draws clipped to
                ``[-latent_clip, latent_clip]``.
        """
        if latent is None:
            # Clipping the prior (BCQ: to [-0.5, 0.5]) keeps samples near the data's modes.
            latent = th.randn(features.shape[0], self.latent_dim, device=features.device)
            latent = latent.clamp(-self.latent_clip, self.latent_clip)
        return self.decoder(th.cat([features, latent], dim=1))


class PerturbationActor(nn.Module):
    """``xi_phi(s, a)``: moves a generated action by at most ``max_perturbation`` per dimension.

    Args:
        features_dim: size of the state features.
        action_dim: size of the action.
        net_arch: hidden layers.
        activation_fn: activation function.
        max_perturbation: ``Phi``, in units of the scaled ``[-1, 1]`` action.
    """

    def __init__(
        self,
        features_dim: int,
        action_dim: int,
        net_arch: list[int],
        activation_fn: type[nn.Module],
        max_perturbation: float,
    ):
        super().__init__()
        self.max_perturbation = max_perturbation
        self.mu = nn.Sequential(
            *create_mlp(
                features_dim + action_dim, action_dim, net_arch, activation_fn, squash_output=True
            )
        )

    def forward(self, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
        perturbation = self.max_perturbation * self.mu(th.cat([features, actions], dim=1))
        return (actions + perturbation).clamp(-1, 1)


class BCQPolicy(_sb3.PolicyHooks, BasePolicy):
    """BCQ's networks: VAE, perturbation actor and twin critics, each actor/critic with a target.

    The acting policy is the best, by ``Q1``, of ``n_inference_samples`` VAE samples each moved
    by the perturbation actor; :meth:`mode_action` is its deterministic counterpart (see the
    module docstring). Flat ``Box`` observations only (``MlpPolicy``).

    Args:
        observation_space: observation space.
        action_space: action space.
        lr_schedule: learning-rate schedule (its value at 1 initialises the optimisers).
        net_arch: hidden layers of actor and critics: a list, or a dict with ``pi`` and ``qf``
            (default ``[400, 300]``, Fujimoto's).
        vae_arch: hidden layers of the VAE encoder and decoder (default ``[750, 750]``).
        latent_dim: VAE latent size (default twice the action size).
        latent_clip: the VAE's prior samples are clipped to ``[-latent_clip, latent_clip]``
            (Fujimoto: 0.5, which keeps the central 38 % of each latent dimension's mass: on
            data uniform in an interval, the generated actions span its central 38 %).
        activation_fn: activation function.
        max_perturbation: ``Phi``, the largest change of a VAE action per dimension (0.05).
        n_inference_samples: VAE samples per state for action selection (Fujimoto: 100).
        n_critics: number of critics.
        optimizer_class: optimiser of each of actor, critic and VAE.
        optimizer_kwargs: its arguments other than the learning rate.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        vae_arch: list[int] | None = None,
        latent_dim: int | None = None,
        latent_clip: float = 0.5,
        activation_fn: type[nn.Module] = nn.ReLU,
        max_perturbation: float = 0.05,
        n_inference_samples: int = 100,
        n_critics: int = 2,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        if not isinstance(observation_space, spaces.Box):
            # Continuous BCQ: states are vectors (Fujimoto's algorithm, this policy's MLPs).
            raise ValueError(
                f"observation_space must be a Box for BCQ's MlpPolicy, got {observation_space}"
            )
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
        )
        action_dim = get_action_dim(action_space)
        self.net_arch = [400, 300] if net_arch is None else net_arch
        self.vae_arch = [750, 750] if vae_arch is None else vae_arch
        self.latent_dim = 2 * action_dim if latent_dim is None else latent_dim
        self.latent_clip = latent_clip
        self.activation_fn = activation_fn
        self.max_perturbation = max_perturbation
        self.n_inference_samples = n_inference_samples
        self.n_critics = n_critics
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        actor_arch, critic_arch = get_actor_critic_arch(self.net_arch)
        action_dim = get_action_dim(self.action_space)
        # The flatten extractor has no parameters, so actor and VAE can share it.
        self.features_extractor = self.make_features_extractor()
        features_dim = self.features_extractor.features_dim

        def make_actor() -> PerturbationActor:
            return PerturbationActor(
                features_dim, action_dim, actor_arch, self.activation_fn, self.max_perturbation
            )

        def make_critic() -> ContinuousCritic:
            return ContinuousCritic(
                self.observation_space,
                self.action_space,
                critic_arch,
                self.make_features_extractor(),
                features_dim,
                self.activation_fn,
                n_critics=self.n_critics,
                share_features_extractor=False,
            )

        self.actor, self.actor_target = make_actor(), make_actor()
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic, self.critic_target = make_critic(), make_critic()
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.vae = VAE(
            features_dim,
            action_dim,
            self.latent_dim,
            self.vae_arch,
            self.activation_fn,
            self.latent_clip,
        )
        for net in (self.actor, self.critic, self.vae):
            net.optimizer = self.optimizer_class(
                net.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
            )
        # Target networks are only ever evaluated.
        self.actor_target.train(False)
        self.critic_target.train(False)

    def _constructor_parameters(self) -> dict[str, Any]:
        data = super()._constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            vae_arch=self.vae_arch,
            latent_dim=self.latent_dim,
            latent_clip=self.latent_clip,
            activation_fn=self.activation_fn,
            max_perturbation=self.max_perturbation,
            n_inference_samples=self.n_inference_samples,
            n_critics=self.n_critics,
            lr_schedule=_sb3.dummy_schedule(self),
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    def features(self, obs: PyTorchObs) -> th.Tensor:
        """Preprocessed, flattened observations: the input of actor and VAE."""
        return self.extract_features(obs, self.features_extractor)

    def forward(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict_action(observation, deterministic=deterministic)

    def mode_action(self, observation: th.Tensor) -> th.Tensor:
        """The deterministic action ``xi(s, D(s, z = 0))`` in ``[-1, 1]``, one per observation.

        Args:
            observation: a batch of observations.
        """
        features = self.features(observation)
        latent = th.zeros(features.shape[0], self.vae.latent_dim, device=features.device)
        return self.actor(features, self.vae.decode(features, latent))

    def _predict_action(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        # BCQ's action is stochastic through the VAE samples; ``deterministic`` cannot change that.
        n = self.n_inference_samples
        obs = observation.repeat_interleave(n, dim=0)
        features = self.features(obs)
        actions = self.actor(features, self.vae.decode(features))
        best = self.critic.q1_forward(obs, actions).view(-1, n).argmax(dim=1)
        return actions.view(-1, n, actions.shape[-1])[th.arange(best.shape[0]), best]

    def set_training_mode(self, mode: bool) -> None:
        self.actor.train(mode)
        self.critic.train(mode)
        self.vae.train(mode)
        self.training = mode


MlpPolicy = BCQPolicy
