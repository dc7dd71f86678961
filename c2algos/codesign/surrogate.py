"""The Q-surrogate of a design's fitness (paper Eq. 10).

``F(pi_pop, xi) = E_{s0 ~ D_init} [ Q_pop(s0 with xi, pi_pop(s0 with xi)) ]``

Every candidate design is scored on the *same* sample of initial states (common random
numbers: candidates differ only by their design, not by the states drawn), in batched forward
passes of the population actor and critic: the model's ``policy_value`` (``Q1(s, pi(s))`` with
its deterministic action, in its ``precision``), the one implementation of it in c2algos. We use
the first critic head Q1, as TD3's actor update and Luck et al.'s Coadaptation do; the score is
maximised (the official C2 code maximised -Q, i.e. searched for the worst design).

:meth:`QSurrogate.heads` gives every critic head's score (TD3's and SAC's twin critics), what the
design guard ``twin-lcb`` of :mod:`c2algos.codesign.guard` takes a lower bound over.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["QSurrogate"]


class QSurrogate:
    """Batched design scorer built on a population model and a fixed set of initial states.

    Args:
        model: the population network: a c2algos algorithm (``TD3BC``, ``TD3``, ``SAC``,
            ``BCQ``, ...), which provides ``policy_value(observations)``.
        initial_states: ``[S, obs_dim]`` observations sampled from D_init (an array or a
            tensor; ``StateBuffer.sample_tensor`` gives them on the model's device).
        morph_slice: where the design sits in the observation (the last entries).
        chunk_rows: maximum rows (candidates x states) per forward pass; a few thousand keep
            the activations in the CPU's caches.

    Raises:
        TypeError: when ``model`` has no ``policy_value``.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        initial_states: np.ndarray,
        morph_slice: slice,
        chunk_rows: int = 4096,
    ) -> None:
        if not callable(getattr(model, "policy_value", None)):
            raise TypeError(
                f"{type(model).__name__} has no policy_value(observations); use the c2algos "
                "algorithms (c2algos.TD3, c2algos.SAC, TD3BC, AdaptiveBCTD3, BCQ)"
            )
        self.model = model
        self.states = th.as_tensor(initial_states, dtype=th.float32, device=model.device)
        self.morph_slice = morph_slice
        self.chunk_rows = chunk_rows
        self.n_evaluations = 0

    @th.inference_mode()
    def __call__(self, designs: np.ndarray) -> np.ndarray:
        """Scores of ``designs`` (``[K, d]``, or one design), float64, shape ``[K]``."""
        designs = np.atleast_2d(np.asarray(designs, np.float32))
        n_states = self.states.shape[0]
        per_chunk = max(1, self.chunk_rows // n_states)
        scores = []
        for start in range(0, len(designs), per_chunk):
            block = th.as_tensor(designs[start : start + per_chunk], device=self.model.device)
            obs = self.states.unsqueeze(0).repeat(len(block), 1, 1)
            obs[:, :, self.morph_slice] = block.unsqueeze(1)
            q = self.model.policy_value(obs.reshape(-1, obs.shape[-1]))
            scores.append(q.reshape(len(block), n_states).mean(dim=1))
        self.n_evaluations += len(designs) * n_states
        return th.cat(scores).cpu().numpy().astype(np.float64)

    @th.inference_mode()
    def heads(self, designs: np.ndarray) -> np.ndarray:
        """Every critic head's score of ``designs``: float64, shape ``[K, n_critics]``.

        ``Q_j(s, pi(s))`` of each head ``j`` of the model's critic (SB3's ``ContinuousCritic``,
        whose forward returns one tensor per head), with the action of ``policy_value``,
        averaged over the same initial states; column 0 is what :meth:`__call__` returns.
        """
        designs = np.atleast_2d(np.asarray(designs, np.float32))
        model, n_states = self.model, self.states.shape[0]
        per_chunk = max(1, self.chunk_rows // n_states)
        model.policy.set_training_mode(False)
        scores = []
        for start in range(0, len(designs), per_chunk):
            block = th.as_tensor(designs[start : start + per_chunk], device=model.device)
            obs = self.states.unsqueeze(0).repeat(len(block), 1, 1)
            obs[:, :, self.morph_slice] = block.unsqueeze(1)
            obs = obs.reshape(-1, obs.shape[-1])
            with model.autocast():
                q = th.cat(model.critic(obs, model.policy_action(obs)), dim=1).float()
            scores.append(q.reshape(len(block), n_states, -1).mean(dim=1))
        self.n_evaluations += len(designs) * n_states
        return th.cat(scores).cpu().numpy().astype(np.float64)
