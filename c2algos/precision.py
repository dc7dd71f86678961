"""Mixed precision and a lean gradient step for the c2algos algorithms.

``precision="bf16"`` runs the networks' matrix products under ``torch.autocast`` in bfloat16
(on CUDA, and on CPUs with bf16 instructions: AVX512-BF16 or AMX), while everything that needs
range or accuracy stays in float32:

* master weights, gradients and Adam's moments (autocast casts a weight per use, the gradient
  flows back to the float32 parameter);
* the output layers (:func:`keep_output_layers_fp32`: Q-values, action means and log-stds, the
  VAE's latent codes), products too thin to gain from bf16, whose float32 outputs keep
  Q-values, actions and log-probabilities at full precision;
* losses, TD targets and the actor loss's ``mean|Q|`` normaliser, computed from those float32
  outputs.

The input layers run in bf16: their inputs (observations, designs) are rounded to bf16's 8
significant bits (e.g. steps of 1/128 for a design coordinate in [1, 2)), far below the noise of
any learned value, while keeping them in fp32 would add a full-size cast of their output.

Where bf16 is requested and not supported, :func:`resolve_precision` warns and falls back to
fp32 (:func:`effective_precision` says which will run, without the warning, e.g. for a run's
saved config). The requested setting is an attribute of the model, so SB3's
``save``/``load`` keep it; the one that runs is its ``compute_precision``.

Both precisions share the cheaper per-step machinery of :class:`PrecisionMixin`: a fused (or
foreach) Adam, the Polyak update of all target networks in one ``torch._foreach_lerp_`` call,
each linear layer and its ReLU as one module (:func:`fuse_linear_relu`: the ReLU in place, and
fused into oneDNN's bf16 product where no gradient is needed), and losses kept as tensors until
the end of ``train()`` (no per-step ``.item()``).
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Iterable, Iterator
from typing import Any

import torch as th
from torch import nn
from torch.nn import functional as F

__all__ = [
    "PRECISIONS",
    "FP32Linear",
    "LinearReLU",
    "PrecisionMixin",
    "bf16_supported",
    "effective_precision",
    "foreach_polyak_update",
    "fuse_linear_relu",
    "keep_output_layers_fp32",
    "resolve_precision",
]

PRECISIONS: dict[str, str] = {
    "fp32": "float32 everywhere (the default)",
    "bf16": "bfloat16 autocast for the matmuls (output layers fp32); fp32 weights, losses, targets",
}

# Layers with at most this many outputs (Q-values, action means, latent codes) stay in float32.
OUTPUT_LAYER_WIDTH = 32


@functools.cache
def _cpu_flags() -> frozenset[str]:
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def bf16_supported(device: th.device | str) -> bool:
    """Whether ``device`` multiplies bf16 matrices natively (CUDA with bf16, CPU AVX512-BF16/AMX).

    On CPUs the flags come from ``/proc/cpuinfo`` (Linux); elsewhere the CPU counts as
    unsupported, so bf16 falls back to fp32 with a warning rather than running emulated.
    """
    device = th.device(device)
    if device.type == "cuda":
        return th.cuda.is_available() and th.cuda.is_bf16_supported()
    if device.type == "cpu":
        return bool({"avx512_bf16", "amx_bf16"} & _cpu_flags())
    return False


def _check_precision(precision: str) -> None:
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {sorted(PRECISIONS)}, got {precision!r}")


def effective_precision(precision: str, device: th.device | str) -> str:
    """The precision a model asked for ``precision`` on ``device`` runs in: ``precision``, or
    ``"fp32"`` where bf16 is asked for and ``device`` has none (no warning: see
    :func:`resolve_precision`). ``device`` may be ``"auto"`` (CUDA if available, else the CPU).

    Raises:
        ValueError: for an unknown ``precision``.
    """
    _check_precision(precision)
    if str(device) == "auto":
        device = "cuda" if th.cuda.is_available() else "cpu"
    if precision == "bf16" and not bf16_supported(device):
        return "fp32"
    return precision


def resolve_precision(precision: str, device: th.device | str) -> str:
    """The precision that will run: ``precision``, or ``"fp32"`` with a warning without bf16.

    Args:
        precision: a key of :data:`PRECISIONS`.
        device: the model's device.

    Raises:
        ValueError: for an unknown ``precision``.
    """
    if effective_precision(precision, device) != precision:
        warnings.warn(
            f"precision='bf16' requested but {th.device(device)} has no native bf16 matrix "
            "multiply (CPU: avx512_bf16 or amx_bf16; CUDA: compute capability >= 8.0); "
            "running in fp32",
            RuntimeWarning,
            stacklevel=3,
        )
        return "fp32"
    return precision


class FP32Linear(nn.Linear):
    """An ``nn.Linear`` that computes in float32 (and returns float32) inside bf16 autocast."""

    def forward(self, inputs: th.Tensor) -> th.Tensor:
        with th.autocast(inputs.device.type, enabled=False):
            return F.linear(inputs.float(), self.weight, self.bias)


def keep_output_layers_fp32(module: nn.Module, width: int = OUTPUT_LAYER_WIDTH) -> int:
    """Swap, in place, every ``nn.Linear`` with at most ``width`` outputs for an
    :class:`FP32Linear` holding the *same* parameters (optimisers and ``state_dict`` keys are
    unaffected). Returns how many layers were swapped.

    Args:
        module: the network (e.g. a policy).
        width: the largest output size of a layer kept in float32.
    """
    swapped = 0
    for parent in module.modules():
        for name, child in parent.named_children():
            if type(child) is nn.Linear and child.out_features <= width:
                thin = FP32Linear(
                    child.in_features, child.out_features, bias=child.bias is not None
                )
                thin.weight, thin.bias = child.weight, child.bias
                setattr(parent, name, thin)
                swapped += 1
    return swapped


@functools.cache
def _fused_linear_relu_supported() -> bool:
    """Whether oneDNN's linear with a fused ReLU post-op runs and agrees with linear + ReLU."""
    op = getattr(getattr(th.ops, "mkldnn", None), "_linear_pointwise", None)
    if op is None or not th.backends.mkldnn.is_available():
        return False
    x, w, b = (th.randn(*shape).bfloat16() for shape in ((8, 16), (32, 16), (32,)))
    try:
        fused = op(x, w, b, "relu", [None], "")
    except (RuntimeError, TypeError):
        return False
    return bool(th.equal(fused, F.relu(F.linear(x, w, b))))


class LinearReLU(nn.Linear):
    """``ReLU(Linear(x))`` as one module; without autograd on a bf16 CPU path, one oneDNN call.

    With gradients, or in float32, it is ``F.relu(F.linear(x), inplace=True)``: the in-place
    ReLU is safe for autograd (a linear layer's backward needs its input and weight, not its
    output). Without gradients (TD targets, action selection, the Q-surrogate) in bf16 on CPU,
    oneDNN applies the ReLU inside the matrix product (a post-op), which saves a pass over the
    activations; bf16 element-wise kernels run at a fraction of the matrix units' speed.
    """

    def forward(self, inputs: th.Tensor) -> th.Tensor:
        if not th.is_grad_enabled() and inputs.device.type == "cpu":
            dtype = inputs.dtype
            if th.is_autocast_enabled("cpu"):
                dtype = th.get_autocast_dtype("cpu")
            if dtype == th.bfloat16 and _fused_linear_relu_supported():
                bias = None if self.bias is None else self.bias.to(dtype)
                return th.ops.mkldnn._linear_pointwise(
                    inputs.to(dtype), self.weight.to(dtype), bias, "relu", [None], ""
                )
        return F.relu(super().forward(inputs), inplace=True)


def fuse_linear_relu(module: nn.Module) -> int:
    """Swap, in place, every ``nn.Linear`` directly followed by an ``nn.ReLU`` in an
    ``nn.Sequential`` for a :class:`LinearReLU` holding the *same* parameters, and the ReLU for
    ``nn.Identity`` (indices and ``state_dict`` keys are unchanged). Returns how many.

    Args:
        module: the network (e.g. a policy).
    """
    fused = 0
    for sequential in list(module.modules()):
        if not isinstance(sequential, nn.Sequential):
            continue
        for index in range(len(sequential) - 1):
            linear, relu = sequential[index], sequential[index + 1]
            if type(linear) is nn.Linear and isinstance(relu, nn.ReLU):
                # Its discarded initial weights are drawn from torch's RNG, as for any
                # nn.Linear; the committed runs depend on that random stream: keep it.
                pair = LinearReLU(
                    linear.in_features, linear.out_features, bias=linear.bias is not None
                )
                pair.weight, pair.bias = linear.weight, linear.bias
                sequential[index], sequential[index + 1] = pair, nn.Identity()
                fused += 1
    return fused


def foreach_polyak_update(
    params: list[th.Tensor], target_params: list[th.Tensor], tau: float
) -> None:
    """``target <- (1 - tau) * target + tau * param`` for every pair, in one foreach call.

    The same update as SB3's ``polyak_update``, without its Python loop over tensors.
    """
    with th.no_grad():
        th._foreach_lerp_(target_params, params, tau)


@functools.cache
def _fused_adam_supported(device_type: str) -> bool:
    try:
        th.optim.Adam([nn.Parameter(th.zeros(1, device=device_type))], fused=True)
    except (RuntimeError, TypeError, ValueError):
        return False
    return True


class PrecisionMixin:
    """``precision`` and a lean gradient step for an SB3 off-policy algorithm.

    Goes before the SB3 class (and :class:`c2algos._sb3.AlgorithmHooks`) in the bases. The
    host's ``__init__`` calls :meth:`_init_precision` before SB3's ``_setup_model``, and the host
    lists its (online, target) network pairs in :meth:`_target_pairs`; the mixin's
    ``_build_model`` (SB3's ``_setup_model``, through the hooks) builds the
    policy with a fused Adam, then swaps the output layers and collects the tensors of the
    Polyak update (:meth:`_setup_precision`). ``train()`` wraps forward passes in
    :meth:`autocast`, takes
    the actor's gradients only for ``_actor_params`` (``backward(inputs=...)``: the critic's
    weight gradients of the actor loss are never computed) and updates the targets with
    :meth:`update_targets`.
    """

    precision: str
    tau: float

    def _init_precision(self, precision: str) -> None:
        _check_precision(precision)
        self.precision = precision

    def _fast_optimizer_kwargs(self, policy_kwargs: dict[str, Any]) -> dict[str, Any]:
        """``policy_kwargs`` with a fused Adam (foreach where fused is unavailable).

        Only the default optimiser (Adam) with no ``fused``/``foreach`` choice of the user's is
        changed.
        """
        if policy_kwargs.get("optimizer_class", th.optim.Adam) is not th.optim.Adam:
            return policy_kwargs
        optimizer_kwargs = dict(policy_kwargs.get("optimizer_kwargs") or {})
        if "fused" not in optimizer_kwargs and "foreach" not in optimizer_kwargs:
            if _fused_adam_supported(self.device.type):  # type: ignore[attr-defined]
                optimizer_kwargs["fused"] = True
            else:
                optimizer_kwargs["foreach"] = True
        return {**policy_kwargs, "optimizer_kwargs": optimizer_kwargs}

    def _build_model(self) -> None:
        # The fast optimiser is built, not saved: policy_kwargs stay the user's.
        user_policy_kwargs = self.policy_kwargs  # type: ignore[has-type]
        self.policy_kwargs = self._fast_optimizer_kwargs(user_policy_kwargs)
        try:
            super()._build_model()  # type: ignore[misc]
        finally:
            self.policy_kwargs = user_policy_kwargs
        self._setup_precision()

    def _setup_precision(self) -> None:
        self._compute_precision = resolve_precision(self.precision, self.device)  # type: ignore[attr-defined]
        fuse_linear_relu(self.policy)  # type: ignore[attr-defined]
        if self._compute_precision == "bf16":
            keep_output_layers_fp32(self.policy)  # type: ignore[attr-defined]
        pairs = self._target_pairs()
        self._polyak_params = [p for online, _ in pairs for p in online.parameters()]
        self._polyak_targets = [p for _, target in pairs for p in target.parameters()]
        self._actor_params = list(self.policy.actor.parameters())  # type: ignore[attr-defined]

    def _target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        """The (online, target) networks that :meth:`update_targets` moves."""
        raise NotImplementedError

    @property
    def compute_precision(self) -> str:
        """The precision that runs: ``precision``, unless bf16 fell back to fp32."""
        return self._compute_precision

    def autocast(self) -> contextlib.AbstractContextManager:
        """bf16 autocast on the model's device in ``bf16``, a no-op context in ``fp32``."""
        if self._compute_precision == "bf16":
            return th.autocast(self.device.type, dtype=th.bfloat16)  # type: ignore[attr-defined]
        return contextlib.nullcontext()

    def update_targets(self) -> None:
        """Polyak-average every target network towards its online network (one foreach call)."""
        foreach_polyak_update(self._polyak_params, self._polyak_targets, self.tau)

    def _unsaved_attributes(self) -> list[str]:
        # Rebuilt by _setup_precision; the tensors are saved with the policy.
        return [
            *super()._unsaved_attributes(),  # type: ignore[misc]
            "_compute_precision",
            "_polyak_params",
            "_polyak_targets",
            "_actor_params",
        ]


def mean_of(values: Iterable[th.Tensor]) -> float:
    """Mean of a list of scalar tensors, read back once (no per-step host sync)."""
    values = list(values)
    return float(th.stack(values).mean()) if values else float("nan")


def iter_optimizers(module: nn.Module) -> Iterator[th.optim.Optimizer]:
    """The optimisers SB3 policies attach to their sub-networks (``net.optimizer``)."""
    for child in module.modules():
        optimizer = getattr(child, "optimizer", None)
        if isinstance(optimizer, th.optim.Optimizer):
            yield optimizer
