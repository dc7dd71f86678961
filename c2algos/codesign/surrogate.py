"""The Q-surrogate of a design's fitness (paper Eq. 10).

``F(pi_pop, xi) = E_{s0 ~ D_init} [ Q_pop(s0 with xi, pi_pop(s0 with xi)) ]``

Every candidate design is scored on the *same* sample of initial states (common random
numbers: candidates differ only by their design, not by the states drawn), in one batched
forward pass of the population actor and critic. We use the first critic head Q1, as TD3's
actor update and Luck et al.'s Coadaptation do; the score is maximised (the official C2 code
maximised -Q, i.e. searched for the worst design).
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm


def policy_value(model: BaseAlgorithm, observations: th.Tensor) -> th.Tensor:
    """``Q1(s, pi(s))`` for a batch of observations, shape ``[N]``.

    c2algos' algorithms provide ``policy_value`` themselves; SB3's TD3 and SAC (the Coadapt
    baselines) are handled here, SAC with its deterministic (mean) action.
    """
    if hasattr(model, "policy_value"):
        return model.policy_value(observations).reshape(-1)
    if isinstance(model, SAC):
        actions = model.actor(observations, deterministic=True)
    elif isinstance(model, TD3):
        actions = model.actor(observations)
    else:
        raise TypeError(f"no Q-surrogate for {type(model).__name__}")
    return model.critic.q1_forward(observations, actions).reshape(-1)


class QSurrogate:
    """Batched design scorer built on a population model and a fixed set of initial states.

    Args:
        model: the population network (an SB3 off-policy model).
        initial_states: ``[S, obs_dim]`` observations sampled from D_init.
        morph_slice: where the design sits in the observation (the last entries).
        chunk_rows: maximum rows (candidates x states) per forward pass, to bound memory.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        initial_states: np.ndarray,
        morph_slice: slice,
        chunk_rows: int = 1 << 16,
    ) -> None:
        self.model = model
        self.states = th.as_tensor(np.asarray(initial_states, np.float32), device=model.device)
        self.morph_slice = morph_slice
        self.chunk_rows = chunk_rows
        self.n_evaluations = 0

    @th.inference_mode()
    def __call__(self, designs: np.ndarray) -> np.ndarray:
        designs = np.atleast_2d(np.asarray(designs, np.float32))
        n_states = self.states.shape[0]
        per_chunk = max(1, self.chunk_rows // n_states)
        scores = []
        for start in range(0, len(designs), per_chunk):
            block = th.as_tensor(designs[start : start + per_chunk], device=self.model.device)
            obs = self.states.unsqueeze(0).repeat(len(block), 1, 1)
            obs[:, :, self.morph_slice] = block.unsqueeze(1)
            q = policy_value(self.model, obs.reshape(-1, obs.shape[-1]))
            scores.append(q.reshape(len(block), n_states).mean(dim=1))
        self.n_evaluations += len(designs) * n_states
        return th.cat(scores).cpu().numpy().astype(np.float64)
