"""Replay storage for the co-design loop: float32, growing with what is filled.

The paper's capacities (D_pop 1e7, D_ind 1e6, D_init 1e6) would cost tens of GB if allocated
up front as SB3's :class:`~stable_baselines3.common.buffers.ReplayBuffer` does (in the
observation space's dtype, float64 for MuJoCo). :class:`GrowingReplayBuffer` keeps SB3's
layout and sampling, so any SB3 off-policy algorithm trains from it unchanged, but stores
float32 and doubles its arrays only as transitions arrive.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


class GrowingReplayBuffer(ReplayBuffer):
    """An SB3 ``ReplayBuffer`` (one env) whose float32 arrays grow up to ``buffer_size``.

    Once full it overwrites the oldest transitions, as SB3's buffer does.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        device: th.device | str = "auto",
        initial_capacity: int = 4096,
    ) -> None:
        BaseBuffer.__init__(self, buffer_size, observation_space, action_space, device, n_envs=1)
        self.optimize_memory_usage = False
        self.handle_timeout_termination = True
        cap = max(1, min(int(initial_capacity), self.buffer_size))
        self.observations = np.zeros((cap, 1, *self.obs_shape), dtype=np.float32)
        self.next_observations = np.zeros((cap, 1, *self.obs_shape), dtype=np.float32)
        self.actions = np.zeros((cap, 1, self.action_dim), dtype=np.float32)
        self.rewards = np.zeros((cap, 1), dtype=np.float32)
        self.dones = np.zeros((cap, 1), dtype=np.float32)
        self.timeouts = np.zeros((cap, 1), dtype=np.float32)

    @property
    def capacity_allocated(self) -> int:
        return self.observations.shape[0]

    def _grow_to(self, needed: int) -> None:
        cap = self.capacity_allocated
        if needed <= cap or cap == self.buffer_size:
            return
        new_cap = min(self.buffer_size, max(needed, 2 * cap))
        for name in _FIELDS:
            old = getattr(self, name)
            new = np.zeros((new_cap, *old.shape[1:]), dtype=old.dtype)
            new[:cap] = old
            setattr(self, name, new)

    def add(self, obs, next_obs, action, reward, done, infos) -> None:  # noqa: D102
        if not self.full:
            self._grow_to(self.pos + 1)
        super().add(obs, next_obs, action, reward, done, infos)

    def extend(
        self,
        observations: np.ndarray,
        next_observations: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        timeouts: np.ndarray,
    ) -> None:
        """Append a block of transitions (actions already scaled to [-1, 1])."""
        n = len(observations)
        columns = (observations, next_observations, actions, rewards, dones, timeouts)
        start = 0
        while start < n:
            if not self.full:
                self._grow_to(min(self.buffer_size, self.pos + (n - start)))
            k = min(n - start, self.buffer_size - self.pos)
            for name, column in zip(_FIELDS, columns, strict=True):
                block = np.asarray(column[start : start + k], dtype=np.float32)
                getattr(self, name)[self.pos : self.pos + k] = block.reshape(
                    k, *getattr(self, name).shape[1:]
                )
            self.pos += k
            start += k
            if self.pos == self.buffer_size:
                self.full, self.pos = True, 0


class StateBuffer:
    """D_init: a bounded FIFO of initial observations, float32, growing as filled."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.capacity = int(capacity)
        self._data = np.zeros((min(1024, self.capacity), obs_dim), dtype=np.float32)
        self.pos = 0
        self.full = False

    def __len__(self) -> int:
        return self.capacity if self.full else self.pos

    def add(self, obs: np.ndarray) -> None:
        if not self.full and self.pos == len(self._data) and len(self._data) < self.capacity:
            grown = np.zeros(
                (min(self.capacity, 2 * len(self._data)), self._data.shape[1]), np.float32
            )
            grown[: self.pos] = self._data[: self.pos]
            self._data = grown
        self._data[self.pos] = obs
        self.pos += 1
        if self.pos == self.capacity:
            self.full, self.pos = True, 0

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` states drawn uniformly with replacement (all of them if fewer are stored)."""
        size = len(self)
        if size == 0:
            raise ValueError("D_init is empty: no initial state has been collected yet")
        if size <= n:
            return self._data[:size].copy()
        return self._data[rng.integers(0, size, size=n)]


class MixedSampler:
    """Samples a share of each batch from a second buffer (Luck et al.: 10 % from D_pop).

    Stands in for an algorithm's ``replay_buffer``: SB3's ``train()`` only calls ``sample``.
    """

    def __init__(
        self, primary: ReplayBuffer, secondary: ReplayBuffer, secondary_share: float
    ) -> None:
        self.primary, self.secondary, self.secondary_share = primary, secondary, secondary_share

    def size(self) -> int:
        return self.primary.size()

    def sample(self, batch_size: int, env=None) -> ReplayBufferSamples:
        k = int(round(batch_size * self.secondary_share)) if self.secondary.size() else 0
        a = self.primary.sample(batch_size - k, env)
        if k == 0:
            return a
        b = self.secondary.sample(k, env)
        # Optional fields (e.g. SB3's n-step discounts) are None in both.
        return ReplayBufferSamples(
            *(None if x is None else th.cat([x, y]) for x, y in zip(a, b, strict=True))
        )
