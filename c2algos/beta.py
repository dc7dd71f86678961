"""Adaptive weight of the behaviour-cloning term (the paper's Eq. 13).

The individual network's actor loss (Eq. 12) carries ``beta * (pi(s) - a)^2``; ``beta`` is moved
once per finished episode by a proportional-derivative rule on the episode return::

    dbeta = Kp * (R_current - R_target) + Kd * max(0, R_last - R_current)

Reading of the sign (``Kp, Kd >= 0``): a return above the target means the policy inherited from
the population network is already good, so beta *grows* and the policy stays close to its data;
a return below the target lowers beta and frees the RL term to improve the policy. A drop of the
return since the last episode (derivative term) always raises beta, to stabilise a collapsing
policy. This is the paper's intuition ("alpha should be high when the policy ... is already
near-optimal").

Three rules are offered, selected by ``rule``:

``"paper"``
    Eq. 13 as written: beta accumulates ``dbeta`` once per episode; the derivative term is 0 on
    the first update (there is no last return yet); beta is clipped to ``[beta_min, beta_max]``.
``"zhao"``
    Zhao et al. (2022), "Adaptive Behavior Cloning Regularization for Stable Offline-to-Online
    Policy Learning", as in their reference code: returns (and the target) are divided by
    ``return_scale``; the step is multiplied by the episode length ``T``; the proportional and
    derivative terms use an exponential moving average of past returns in place of ``R_last``
    (``ema <- (1 - ema_coef) * ema + ema_coef * R`` after each update, seeded with the first
    return), i.e. ``dbeta = T * (Kp * (ema - R_target) + Kd * max(0, ema - R))``; beta is clipped
    to ``[beta_min, beta_max]`` (Zhao: ``[0, beta_max]``, the default ``beta_min``).
``"fixed"``
    beta never moves (the paper's "Fixed Term" ablation); returns are still recorded.

The official C2 code recomputes ``beta = 0.4 + Kp(...) + Kd(...)`` from a fixed base at every
gradient step and never clips it; that variant is not offered (it can go negative).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["BetaController"]

RULES = ("paper", "zhao", "fixed")
# Constructor arguments, as stored by state_dict().
_CONFIG_KEYS = (
    "kp",
    "kd",
    "target_return",
    "beta_init",
    "beta_min",
    "beta_max",
    "rule",
    "episode_length",
    "ema_coef",
    "return_scale",
)


class BetaController:
    """PD controller of the behaviour-cloning weight beta (Eq. 13), updated once per episode.

    :param kp: proportional gain ``Kp`` (>= 0), paper: 3e-5.
    :param kd: derivative gain ``Kd`` (>= 0), paper: 8e-5.
    :param target_return: ``R_target``, in the env's return units (task-specific, set by hand).
    :param beta_init: initial beta, in ``[beta_min, beta_max]``; 0.4 as the population's alpha.
    :param beta_min: lower clip of beta.
    :param beta_max: upper clip of beta.
    :param rule: ``"paper"``, ``"zhao"`` or ``"fixed"`` (see the module docstring).
    :param episode_length: ``T`` of the ``"zhao"`` rule (> 0).
    :param ema_coef: weight of the newest return in the ``"zhao"`` moving average, in (0, 1].
    :param return_scale: divisor of returns and target in the ``"zhao"`` rule (> 0), e.g. the
        maximum return ``R_max * T`` of the task.
    """

    def __init__(
        self,
        *,
        kp: float = 3e-5,
        kd: float = 8e-5,
        target_return: float,
        beta_init: float = 0.4,
        beta_min: float = 0.0,
        beta_max: float = 1.0,
        rule: str = "paper",
        episode_length: int = 1000,
        ema_coef: float = 0.05,
        return_scale: float = 1.0,
    ) -> None:
        if rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
        for name, gain in (("kp", kp), ("kd", kd)):
            if not gain >= 0.0:
                raise ValueError(f"{name} must be >= 0 (in [0, inf)), got {gain}")
        if not beta_min <= beta_max:
            raise ValueError(
                f"beta_min must be <= beta_max, got beta_min={beta_min} > beta_max={beta_max}"
            )
        if not beta_min <= beta_init <= beta_max:
            raise ValueError(
                f"beta_init must be in [beta_min, beta_max] = [{beta_min}, {beta_max}], got {beta_init}"
            )
        if not math.isfinite(target_return):
            raise ValueError(f"target_return must be a finite number, got {target_return}")
        if episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {episode_length}")
        if not 0.0 < ema_coef <= 1.0:
            raise ValueError(f"ema_coef must be in (0, 1], got {ema_coef}")
        if not return_scale > 0.0:
            raise ValueError(f"return_scale must be > 0 (in (0, inf)), got {return_scale}")
        self.kp = float(kp)
        self.kd = float(kd)
        self.target_return = float(target_return)
        self.beta_init = float(beta_init)
        self.beta_min = float(beta_min)
        self.beta_max = float(beta_max)
        self.rule = rule
        self.episode_length = int(episode_length)
        self.ema_coef = float(ema_coef)
        self.return_scale = float(return_scale)
        self.reset()

    def reset(self) -> None:
        """Back to ``beta_init`` with no return history (e.g. for a new design)."""
        self.beta = self.beta_init
        # Raw units for every rule; the "zhao" rule keeps its moving average here.
        self.last_return: float | None = None
        self.n_updates = 0

    def update(self, episode_return: float) -> float:
        """Apply the rule to one finished episode's return and return the new beta."""
        episode_return = float(episode_return)
        if not math.isfinite(episode_return):
            raise ValueError(f"episode_return must be a finite number, got {episode_return}")
        if self.rule == "paper":
            derivative = (
                0.0 if self.last_return is None else max(0.0, self.last_return - episode_return)
            )
            self.beta += self.kp * (episode_return - self.target_return) + self.kd * derivative
            self.last_return = episode_return
        elif self.rule == "zhao":
            ema = episode_return if self.last_return is None else self.last_return
            scale = self.return_scale
            step = (
                self.kp * (ema - self.target_return) / scale
                + self.kd * max(0.0, ema - episode_return) / scale
            )
            self.beta += self.episode_length * step
            self.last_return = (1.0 - self.ema_coef) * ema + self.ema_coef * episode_return
        else:
            self.last_return = episode_return
        self.beta = min(max(self.beta, self.beta_min), self.beta_max)
        self.n_updates += 1
        return self.beta

    def state_dict(self) -> dict[str, Any]:
        """Configuration and state, as plain Python values."""
        return dict(vars(self))

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the configuration is re-validated)."""
        # Building a fresh controller re-validates the configuration before anything is replaced.
        vars(self).update(vars(BetaController(**{key: state[key] for key in _CONFIG_KEYS})))
        self.beta = float(state["beta"])
        self.last_return = None if state["last_return"] is None else float(state["last_return"])
        self.n_updates = int(state["n_updates"])

    def __repr__(self) -> str:
        return (
            f"BetaController(rule={self.rule!r}, beta={self.beta:.6g}, last_return={self.last_return}, "
            f"target_return={self.target_return}, kp={self.kp}, kd={self.kd})"
        )
