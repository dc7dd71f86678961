"""Stacked updates: the gradient steps of several TD3-family models as one batched computation.

The co-design loop's population (TD3BC) and individual (AdaptiveBCTD3) take gradient steps of
the same shapes every episode. :func:`stacked_train` runs them together: each layer's weights
of the models are stacked (``torch.stack``, in the graph) and applied with one batched matrix
product (``torch.baddbmm``), for the critics' TD step and the actors' delayed step, so a step
pair is one forward and one backward pass instead of two. Each model keeps its own optimisers,
gradient clamps, Polyak updates, counters and logs. The result is the same algorithm as the
models' ``train`` calls one after the other, but not the same bits (batched products round
differently; batches and target noises are drawn in another order), so the co-design loop
uses it only when asked (``ConcurrentTrainer(stacked_updates=True)``).
"""

from __future__ import annotations

import torch as th
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn
from torch.nn import functional as F

import c2algos._sb3 as _sb3
from c2algos.batches import step_batches
from c2algos.precision import LinearReLU, mean_of
from c2algos.td3 import TD3, ActorLoss
from c2algos.td3bc import BCRegularisedTD3, td3bc_actor_loss

__all__ = ["stacked_train", "stacking_problem"]


def _stacked_forward(networks: list[nn.Sequential], inputs: th.Tensor) -> th.Tensor:
    """``networks[k](inputs[k])`` for every ``k`` as batched matrix products.

    ``inputs`` is ``(K, batch, in)``; the networks are ``nn.Sequential`` MLPs of one
    structure (``nn.Linear`` / :class:`~c2algos.precision.LinearReLU` layers and element-wise
    modules). The weights are stacked in the graph (``torch.stack``), so each network's own
    parameters receive their gradients and their own optimisers step them.
    """
    x = inputs
    for layers in zip(*networks, strict=True):
        first = layers[0]
        if isinstance(first, nn.Linear):
            weight = th.stack([m.weight for m in layers]).transpose(1, 2)
            if first.bias is None:
                x = th.bmm(x, weight)
            else:
                x = th.baddbmm(th.stack([m.bias for m in layers]).unsqueeze(1), x, weight)
            if isinstance(first, LinearReLU):
                x = F.relu(x)
        elif not isinstance(first, nn.Identity):
            x = first(x)  # element-wise (ReLU, Tanh, InwardTanh): the same for every network
    return x


def stacking_problem(models: list[TD3]) -> str | None:
    """Why ``models`` cannot take :func:`stacked_train` steps together, or ``None``."""
    if len(models) < 2:
        return "stacking needs two models or more"
    for model in models:
        if not isinstance(model, TD3):
            return f"{type(model).__name__} is not a c2algos TD3 (SAC and BCQ do not stack)"
        if model.compute_precision != "fp32":
            return f"{type(model).__name__} computes in {model.compute_precision}, not fp32"
        if type(model).actor_loss not in (TD3.actor_loss, BCRegularisedTD3.actor_loss):
            return f"{type(model).__name__} has its own actor_loss"
        for extractor in (model.actor.features_extractor, model.critic.features_extractor):
            if type(extractor) is not FlattenExtractor:
                return f"{type(model).__name__} has a {type(extractor).__name__}"
        if model.device != models[0].device:
            return "the models are on different devices"
    shapes = [
        [
            (type(m).__name__, tuple(p.shape))
            for m in model.policy.modules()
            for p in m.parameters(False)
        ]
        for model in models
    ]
    if any(s != shapes[0] for s in shapes[1:]):
        return "the models' policies differ in architecture"
    return None


def _actor_loss_of(
    model: TD3, q_pi: th.Tensor, pi: th.Tensor, actions: th.Tensor, q_data: th.Tensor
) -> ActorLoss:
    """``model.actor_loss`` from the stacked forward passes' slices of this model."""
    if not hasattr(model, "bc_weight"):
        return ActorLoss(-q_pi.mean())
    q_reference = q_data if model.q_normaliser == "data" else None
    return td3bc_actor_loss(q_pi.float(), pi.float(), actions, model.bc_weight, q_reference)


def stacked_train(models: list[TD3], gradient_steps: int, batch_size: int) -> None:
    """``model.train(gradient_steps, batch_size)`` for every model, as one batched computation.

    Each step samples every model's batch from its own replay buffer, then runs the models'
    critic steps as batched matrix products over stacked weights (one forward and backward
    pass for all), then the actor steps of the models due one (``policy_delay``) likewise; each
    model's own optimisers, gradient clamps and Polyak updates apply, and each logs what its
    ``train`` logs. The same algorithm as the models' ``train`` calls one after the other, but
    not the same bits: batched products round differently, and the batches and target noises
    are drawn in another order. fp32 TD3-family models of one architecture only
    (:func:`stacking_problem`).

    Raises:
        ValueError: when the models cannot be stacked (the reason).
    """
    problem = stacking_problem(models)
    if problem is not None:
        raise ValueError(f"stacked_train: {problem}")
    k = len(models)
    first = models[0]
    for model in models:
        model.policy.set_training_mode(True)
        _sb3.update_learning_rate(model, [model.actor.optimizer, model.critic.optimizer])

    def per_model(values: list[float]) -> th.Tensor:
        return th.tensor(values, dtype=th.float32, device=first.device).view(k, 1, 1)

    gamma = per_model([m.gamma for m in models])
    noise_std = per_model([m.target_policy_noise for m in models])
    noise_clip = per_model([m.target_noise_clip for m in models])
    n_critics = first.critic.n_critics
    critics = [[m.critic.q_networks[j] for m in models] for j in range(n_critics)]
    critic_targets = [[m.critic_target.q_networks[j] for m in models] for j in range(n_critics)]
    actor_targets = [m.actor_target.mu for m in models]
    critic_losses: list[list[th.Tensor]] = [[] for _ in models]
    actor_losses: list[list[ActorLoss]] = [[] for _ in models]
    for batches in step_batches(models, gradient_steps, batch_size):
        for model in models:
            model.n_updates += 1
        obs, actions, next_obs, dones, rewards = (
            th.stack([getattr(b, name) for b in batches])
            for name in ("observations", "actions", "next_observations", "dones", "rewards")
        )
        discounts = gamma
        if batches[0].discounts is not None:
            discounts = th.stack([b.discounts for b in batches])

        with th.no_grad():
            noise = th.randn_like(actions).mul_(noise_std)
            noise = th.maximum(th.minimum(noise, noise_clip), -noise_clip)
            next_actions = (_stacked_forward(actor_targets, next_obs) + noise).clamp(-1, 1)
            target_in = th.cat([next_obs, next_actions], dim=-1)
            next_q = th.cat([_stacked_forward(q, target_in) for q in critic_targets], dim=-1)
            next_q = next_q.min(dim=-1, keepdim=True).values
            target_q = rewards + (1 - dones) * discounts * next_q

        critic_in = th.cat([obs, actions], dim=-1)
        current_q = [_stacked_forward(q, critic_in) for q in critics]
        losses = [sum(F.mse_loss(q[i], target_q[i]) for q in current_q) for i in range(k)]
        for model in models:
            model.critic.optimizer.zero_grad()
        th.stack(losses).sum().backward()  # type: ignore[arg-type]
        for i, model in enumerate(models):
            critic_losses[i].append(losses[i].detach())  # type: ignore[union-attr]
            model.critic.optimizer.step()

        due = [i for i, m in enumerate(models) if m.n_updates % m.policy_delay == 0]
        if not due:
            continue
        index = th.as_tensor(due, device=first.device)
        sub = [models[i] for i in due]
        sub_obs = obs.index_select(0, index)
        pi = _stacked_forward([m.actor.mu for m in sub], sub_obs)
        q_pi = _stacked_forward([m.critic.q_networks[0] for m in sub], th.cat([sub_obs, pi], -1))
        step_losses = [
            _actor_loss_of(m, q_pi[j], pi[j], actions[i], current_q[0][i].detach())
            for j, (i, m) in enumerate(zip(due, sub, strict=True))
        ]
        for model in sub:
            model.actor.optimizer.zero_grad()
        params = [p for m in sub for p in m._actor_params]
        th.stack([loss.loss for loss in step_losses]).sum().backward(inputs=params)
        for i, model, loss in zip(due, sub, step_losses, strict=True):
            actor_losses[i].append(ActorLoss(*(x if x is None else x.detach() for x in loss)))
            model.actor.optimizer.step()
            model.update_targets()

    for model, critic, actor in zip(models, critic_losses, actor_losses, strict=True):
        model.logger.record("train/n_updates", model.n_updates, exclude="tensorboard")
        model.logger.record("train/critic_loss", mean_of(critic))
        if actor:
            model.logger.record("train/actor_loss", mean_of(a.loss for a in actor))
            if actor[0].bc_loss is not None:
                model.logger.record("train/bc_loss", mean_of(a.bc_loss for a in actor))
                model.logger.record("train/q_normaliser", mean_of(a.q_normaliser for a in actor))
        if hasattr(model, "bc_weight"):
            model.logger.record(f"train/{model._bc_weight_name}", model.bc_weight)
