"""The batches of a ``train()`` call's gradient steps, drawn a block at a time.

A replay buffer that splits its ``sample`` in two (:class:`BlockSampler`, e.g. the co-design
buffers D_ind and D_pop and their mixed sampler) lets :func:`step_batches` move no data between
host and device inside the steps: it draws the row indices of every step of the call first, on
the host, from NumPy's global generator, in the order the step-by-step ``sample`` calls draw
them (step after step; within a step model after model; within a mixed batch its first buffer's
share, then its second's), copies them to the device in one tensor, and gathers each step's
batches there from that tensor's slices. Nothing else draws from NumPy's generator while a
``train()`` call runs (target noises come from torch's) and the buffers do not change during
it, so drawing first gives the same indices, the same rows and the same generator state after
the call as sampling step by step: a CPU run's records are unchanged.

Other buffers (SB3's own, the offline datasets' ``ReplayBuffer``) and ``VecNormalize``-wrapped
envs (whose normalisation runs on the host rows) are sampled step by step with ``sample``, as
SB3 does.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.type_aliases import ReplayBufferSamples

import c2algos._sb3 as _sb3

__all__ = ["BlockSampler", "step_batches"]


@runtime_checkable
class BlockSampler(Protocol):
    """A replay buffer whose ``sample(n)`` is ``gather(indices drawn by draw_indices(n))``."""

    @property
    def device(self) -> th.device:
        """Where the rows are gathered (the index tensor goes there)."""
        ...

    def draw_indices(self, batch_size: int) -> np.ndarray:
        """A batch's row indices, drawn on the host from NumPy's global generator."""
        ...

    def gather(self, index: th.Tensor) -> ReplayBufferSamples:
        """The batch of the rows ``index`` (an int64 tensor on :attr:`device`) names."""
        ...


def step_batches(
    models: Sequence[BaseAlgorithm], gradient_steps: int, batch_size: int
) -> Iterator[list[ReplayBufferSamples]]:
    """Each gradient step's batch of every model, from its ``replay_buffer``.

    When every model's buffer is a :class:`BlockSampler` on one device and no model normalises
    with ``VecNormalize``, the indices of all ``gradient_steps`` steps are drawn when the first
    batch is asked for, as described in the module docstring, and copied to the device once;
    otherwise each step calls each buffer's ``sample``. Either way the draws from NumPy's
    generator, and so the batches, are those of ``[m.replay_buffer.sample(batch_size) for m in
    models]`` once per step.

    Args:
        models: the models whose buffers to sample, in the order their step-by-step samples draw.
        gradient_steps: how many steps.
        batch_size: rows in each model's batch.

    Yields:
        Per step, the models' batches in the order of ``models``.
    """
    buffers = [model.replay_buffer for model in models]
    envs = [_sb3.vec_normalize_env(model) for model in models]
    blockwise = (
        all(isinstance(buffer, BlockSampler) for buffer in buffers)
        and all(env is None for env in envs)
        and len({buffer.device for buffer in buffers}) == 1  # type: ignore[union-attr]
    )
    if not blockwise:
        for _ in range(gradient_steps):
            yield [b.sample(batch_size, env=e) for b, e in zip(buffers, envs, strict=True)]  # type: ignore[union-attr]
        return
    drawn = np.empty((gradient_steps, len(buffers), batch_size), dtype=np.int64)
    for step in range(gradient_steps):
        for k, buffer in enumerate(buffers):
            drawn[step, k] = buffer.draw_indices(batch_size)  # type: ignore[union-attr]
    index = th.as_tensor(drawn, device=buffers[0].device)  # type: ignore[union-attr]
    for step_index in index:
        yield [
            buffer.gather(rows)  # type: ignore[union-attr]
            for buffer, rows in zip(buffers, step_index, strict=True)
        ]
