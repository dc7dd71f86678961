"""Replay storage for the co-design loop: float32, growing with what is filled.

The paper's capacities (D_pop 1e7, D_ind 1e6, D_init 1e6) would cost tens of GB if allocated
up front as SB3's :class:`~stable_baselines3.common.buffers.ReplayBuffer` does (in the
observation space's dtype, float64 for MuJoCo). :class:`GrowingReplayBuffer` is an SB3
``ReplayBuffer``, so any SB3 off-policy algorithm trains from it unchanged, but stores float32
and doubles its arrays only as transitions arrive; sampling makes the batch's tensors straight
from the float32 rows (no dtype casts, no second copy).

The rows also live as torch tensors on the run's device (:attr:`GrowingReplayBuffer.device`):
on the CPU these are views of the NumPy arrays (no second copy), on a GPU a copy in its memory
written once per stored block of transitions. A sample draws its indices from NumPy's global
generator exactly as SB3 does (:meth:`GrowingReplayBuffer.draw_indices`, so a CPU run samples
the same rows as before), moves those indices to the device and gathers the batch there
(:meth:`GrowingReplayBuffer.gather`): no per-column copies, no casts. The buffers and
:class:`MixedSampler` (which joins its two shares on the device) are block samplers
(:class:`~c2algos.batches.BlockSampler`), so the algorithms' ``train()`` draws all of its
gradient steps' indices first and copies them to the device once
(:func:`c2algos.batches.step_batches`): a gradient step moves no data between host and device.
:class:`StateBuffer` (D_init) keeps its states on the device likewise.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

import c2algos._sb3 as _sb3
from c2algos.offline import DATASET_KEYS

# The arrays of a transition, as SB3's ReplayBuffer names them, in the order extend() takes them.
TRANSITION_KEYS = (*DATASET_KEYS, "timeouts")


class GrowingReplayBuffer(_sb3.BufferHooks, ReplayBuffer):
    """An SB3 ``ReplayBuffer`` (one env, float32) whose arrays grow up to ``buffer_size`` rows.

    SB3's own invariant holds throughout: the attribute ``buffer_size`` is the length of the
    arrays (the capacity allocated so far, :attr:`capacity_allocated`), and ``full`` means that
    :attr:`max_size` transitions are stored; from then on the oldest are overwritten, as in SB3.

    Args:
        buffer_size: the most transitions kept (:attr:`max_size`).
        observation_space: the observation space (stored as float32).
        action_space: the action space.
        device: device of the sampled tensors.
        initial_capacity: rows allocated at first.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        device: th.device | str = "auto",
        initial_capacity: int = 4096,
    ) -> None:
        if buffer_size < 1 or initial_capacity < 1:
            raise ValueError(
                "buffer_size and initial_capacity must be >= 1, "
                f"got {buffer_size}, {initial_capacity}"
            )
        self.max_size = int(buffer_size)
        storage_space = spaces.Box(-np.inf, np.inf, observation_space.shape, np.float32)
        super().__init__(
            min(int(initial_capacity), self.max_size),
            storage_space,
            action_space,
            device,
            n_envs=1,
            optimize_memory_usage=False,
            handle_timeout_termination=True,
        )
        self.observation_space = observation_space
        # dones * (1 - timeouts): SB3's TD-target mask, computed once per stored row.
        self.terminals = np.zeros_like(self.dones)
        self._make_device_columns()

    _COLUMNS = ("observations", "actions", "next_observations", "terminals", "rewards")

    def _shares_host_memory(self) -> bool:
        """Whether the device tensors are views of the NumPy arrays (on the CPU)."""
        return self.device.type == "cpu"

    def _make_device_columns(self, keep: int = 0) -> None:
        """The device tensors of the sampled columns, 2-D ``(rows, width)``: views of the NumPy
        arrays on the CPU; on another device new tensors holding the first ``keep`` rows of
        the old ones."""
        old = getattr(self, "_device_columns", {})
        columns = {}
        for name in self._COLUMNS:
            array = getattr(self, name)
            view = th.from_numpy(array.reshape(len(array), -1))
            if self._shares_host_memory():
                columns[name] = view
            else:
                tensor = th.zeros(view.shape, dtype=view.dtype, device=self.device)
                if keep:
                    tensor[:keep] = old[name][:keep]
                columns[name] = tensor
        self._device_columns = columns

    def _store_on_device(self, start: int, stop: int) -> None:
        """Copy rows ``start:stop`` of the NumPy arrays to the device tensors (not on a CPU)."""
        if self._shares_host_memory():
            return
        for name, tensor in self._device_columns.items():
            array = getattr(self, name)[start:stop]
            tensor[start:stop] = th.from_numpy(array.reshape(stop - start, -1)).to(self.device)

    @property
    def capacity_allocated(self) -> int:
        """Rows allocated so far (SB3's ``buffer_size``)."""
        return self.buffer_size

    def _reserve(self, n: int) -> None:
        """Grow (by doubling at least) so that ``n`` more transitions fit without wrapping."""
        needed = self.pos + n + 1  # pos must stay below buffer_size until max_size is reached
        if self.full or needed <= self.buffer_size or self.buffer_size == self.max_size:
            return
        capacity = min(self.max_size, max(needed, 2 * self.buffer_size))
        for name in (*TRANSITION_KEYS, "terminals"):
            old = getattr(self, name)
            new = np.zeros((capacity, *old.shape[1:]), dtype=old.dtype)
            new[: self.pos] = old[: self.pos]
            setattr(self, name, new)
        self.buffer_size = capacity
        self._make_device_columns(keep=self.pos)

    def add(self, obs, next_obs, action, reward, done, infos) -> None:  # noqa: D102
        self._reserve(1)
        pos = self.pos
        super().add(obs, next_obs, action, reward, done, infos)
        self.terminals[pos] = self.dones[pos] * (1.0 - self.timeouts[pos])
        self._store_on_device(pos, pos + 1)

    def extend(
        self,
        observations: np.ndarray,
        next_observations: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        timeouts: np.ndarray,
    ) -> None:
        """Append a block of transitions (actions already scaled to [-1, 1]).

        Args:
            observations: ``(n, *obs_shape)`` states.
            next_observations: ``(n, *obs_shape)`` next states.
            actions: ``(n, action_dim)`` actions in ``[-1, 1]``.
            rewards: ``(n,)`` rewards.
            dones: ``(n,)`` episode ends (termination or truncation, as SB3 stores them).
            timeouts: ``(n,)`` truncations (SB3 masks them out of the TD target's ``done``).
        """
        n = len(observations)
        columns = (observations, next_observations, actions, rewards, dones, timeouts)
        start = 0
        while start < n:
            self._reserve(n - start)
            k = min(n - start, self.buffer_size - self.pos)
            for name, column in zip(TRANSITION_KEYS, columns, strict=True):
                array = getattr(self, name)
                block = np.asarray(column[start : start + k], dtype=np.float32)
                array[self.pos : self.pos + k] = block.reshape(k, *array.shape[1:])
            rows = slice(self.pos, self.pos + k)
            self.terminals[rows] = self.dones[rows] * (1.0 - self.timeouts[rows])
            self._store_on_device(self.pos, self.pos + k)
            self.pos += k
            start += k
            if self.pos == self.buffer_size:
                self.full, self.pos = True, 0

    def draw_indices(self, batch_size: int) -> np.ndarray:
        """The row indices SB3's ``sample(batch_size)`` draws: uniform over the stored rows, from
        NumPy's global generator (one env, so no env index is drawn)."""
        return np.random.randint(0, self.size(), size=batch_size)

    def gather(self, index: th.Tensor) -> ReplayBufferSamples:
        """The batch of the rows ``index`` (an int64 tensor on :attr:`device`), gathered there."""
        return ReplayBufferSamples(
            *(self._device_columns[name].index_select(0, index) for name in self._COLUMNS)
        )

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """SB3's ``sample``: ``batch_size`` rows drawn uniformly (:meth:`draw_indices`), gathered
        on the device (:meth:`gather`); with a ``VecNormalize`` ``env``, SB3's host path."""
        if env is not None:
            return super().sample(batch_size, env)
        return self.gather(th.as_tensor(self.draw_indices(batch_size), device=self.device))

    def _samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> ReplayBufferSamples:
        if env is not None:  # VecNormalize: SB3's normalisation of the NumPy rows
            columns = (
                _sb3.normalize_obs(self, self.observations[batch_inds, 0], env),
                self.actions[batch_inds, 0],
                _sb3.normalize_obs(self, self.next_observations[batch_inds, 0], env),
                self.terminals[batch_inds],
                _sb3.normalize_reward(self, self.rewards[batch_inds], env),
            )
            return ReplayBufferSamples(*(self.to_torch(column, copy=False) for column in columns))
        return self.gather(th.as_tensor(batch_inds, device=self.device))


class StateBuffer:
    """D_init: a bounded FIFO of initial observations, float32, growing as filled.

    Args:
        capacity: the most states kept.
        obs_dim: size of an observation.
        device: where the states are kept (a torch device).
    """

    def __init__(self, capacity: int, obs_dim: int, device: th.device | str = "cpu") -> None:
        self.capacity = int(capacity)
        self.device = th.device(device)
        self._data = th.zeros(
            (min(1024, self.capacity), obs_dim), dtype=th.float32, device=self.device
        )
        self.pos = 0
        self.full = False

    def __len__(self) -> int:
        return self.capacity if self.full else self.pos

    def add(self, obs: np.ndarray) -> None:
        if not self.full and self.pos == len(self._data) and len(self._data) < self.capacity:
            rows = min(self.capacity, 2 * len(self._data))
            grown = th.zeros((rows, self._data.shape[1]), dtype=th.float32, device=self.device)
            grown[: self.pos] = self._data[: self.pos]
            self._data = grown
        self._data[self.pos] = th.as_tensor(np.asarray(obs, np.float32), device=self.device)
        self.pos += 1
        if self.pos == self.capacity:
            self.full, self.pos = True, 0

    def sample_tensor(self, n: int, rng: np.random.Generator) -> th.Tensor:
        """:meth:`sample` as a float32 tensor on the buffer's device (the same draws)."""
        size = len(self)
        if size == 0:
            raise ValueError("D_init is empty: no initial state has been collected yet")
        if size <= n:
            return self._data[:size].clone()
        index = th.as_tensor(rng.integers(0, size, size=n), device=self.device)
        return self._data.index_select(0, index)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` states drawn uniformly with replacement (all of them if fewer are stored).

        Args:
            n: how many states.
            rng: the generator to draw with.

        Returns:
            ``[n, obs_dim]`` float32 NumPy array (:meth:`sample_tensor`: the same on the device).

        Raises:
            ValueError: when no state is stored yet.
        """
        return self.sample_tensor(n, rng).cpu().numpy()


class MixedSampler:
    """Samples a share of each batch from a second buffer (Luck et al.: 10 % from D_pop).

    Stands in for an algorithm's ``replay_buffer``: SB3's ``train()`` only calls ``sample``,
    c2algos' ``train()`` :meth:`draw_indices` and :meth:`gather` (through
    :func:`c2algos.batches.step_batches`). A batch's first rows come from ``primary``, its last
    ``round(batch_size * secondary_share)`` from ``secondary`` (none while it is empty), drawn
    in that order.

    Args:
        primary: the buffer most of each batch comes from (D_ind).
        secondary: the buffer of the other share (D_pop), on the same device.
        secondary_share: share of each batch drawn from ``secondary``, in [0, 1).
    """

    def __init__(
        self,
        primary: GrowingReplayBuffer,
        secondary: GrowingReplayBuffer,
        secondary_share: float,
    ) -> None:
        self.primary, self.secondary, self.secondary_share = primary, secondary, secondary_share

    @property
    def device(self) -> th.device:
        """The buffers' device."""
        return self.primary.device

    def size(self) -> int:
        return self.primary.size()

    def _secondary_rows(self, batch_size: int) -> int:
        """How many of a batch's rows come from ``secondary``."""
        return int(round(batch_size * self.secondary_share)) if self.secondary.size() else 0

    def draw_indices(self, batch_size: int) -> np.ndarray:
        """The primary's share of the row indices, then the secondary's, as :meth:`sample`
        draws them."""
        k = self._secondary_rows(batch_size)
        a = self.primary.draw_indices(batch_size - k)
        return a if k == 0 else np.concatenate([a, self.secondary.draw_indices(k)])

    def gather(self, index: th.Tensor) -> ReplayBufferSamples:
        """The batch of the rows ``index`` names (:meth:`draw_indices`'s layout), on the device."""
        k = self._secondary_rows(len(index))
        a = self.primary.gather(index[: len(index) - k])
        return a if k == 0 else _joined(a, self.secondary.gather(index[len(index) - k :]))

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        k = self._secondary_rows(batch_size)
        a = self.primary.sample(batch_size - k, env)
        return a if k == 0 else _joined(a, self.secondary.sample(k, env))


def _joined(a: ReplayBufferSamples, b: ReplayBufferSamples) -> ReplayBufferSamples:
    """The rows of ``a`` then those of ``b``; optional fields (e.g. SB3's n-step discounts) are
    None in both."""
    return ReplayBufferSamples(
        *(None if x is None else th.cat([x, y]) for x, y in zip(a, b, strict=True))
    )
