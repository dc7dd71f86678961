"""The actor's output squashing: ``tanh``, or ``tanh`` with inward gradients.

A deterministic actor ends in ``a = tanh(z)``. Once ``|z|`` is large, ``tanh``'s derivative
underflows to exactly 0 in float32 and the actor stops following its critic, even where the
critic asks for a smaller action: the actor stays saturated at +-1 ("bang-bang"). On
C2Quadruped-v0, whose actions are CPG phase offsets, short TD3 runs end that way (82-89 % of the
action components within 0.05 of +-1; see the env's docstring and
``benchmarks/quadruped_td3.py``).

``"inward"`` keeps ``tanh`` in the forward pass (a saved model acts exactly as with ``"tanh"``)
and changes its backward pass: a gradient that moves ``a`` back into (-1, 1) passes at full
strength (derivative 1), the others are damped as by ``tanh`` (derivative ``1 - a^2``). This is
the idea of Hausknecht & Stone's "inverting gradients" (ICLR 2016) for bounded actions, on the
pre-squash side.
"""

from __future__ import annotations

import torch as th
from torch import nn

__all__ = ["ACTOR_SQUASHES", "InwardTanh", "inward_tanh"]

ACTOR_SQUASHES: dict[str, str] = {
    "tanh": "tanh (SB3's actor)",
    "inward": "tanh forward; gradients towards the inside of (-1, 1) pass at full strength",
}


class _InwardTanh(th.autograd.Function):
    @staticmethod
    def forward(ctx, z: th.Tensor) -> th.Tensor:  # noqa: ANN001
        action = th.tanh(z.float())  # float32 under bf16 autocast: 1 - a^2 needs the digits
        ctx.save_for_backward(action)
        return action

    @staticmethod
    def backward(ctx, grad: th.Tensor) -> th.Tensor:  # noqa: ANN001
        (action,) = ctx.saved_tensors
        # Gradient descent moves the action by -grad: inwards where grad and a share a sign.
        inward = grad * action > 0
        return grad * th.where(inward, th.ones_like(action), 1.0 - action * action)


def inward_tanh(z: th.Tensor) -> th.Tensor:
    """``tanh(z)`` (float32) whose gradient passes unattenuated where it pulls the output inwards."""
    return _InwardTanh.apply(z)


class InwardTanh(nn.Module):
    """:func:`inward_tanh` as a module, in place of the ``nn.Tanh`` that ends an SB3 actor."""

    def forward(self, z: th.Tensor) -> th.Tensor:
        return inward_tanh(z)
