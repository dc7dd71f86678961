"""Adaptive weight of the behaviour-cloning term (the paper's Eq. 13, at any reward scale).

The individual network's actor loss (Eq. 12) carries ``beta * (pi(s) - a)^2``; ``beta`` moves
once per finished episode with the episode's return. The paper's rule (Eq. 13) is a
proportional-derivative step on the return::

    dbeta = Kp * (R_current - R_target) + Kd * max(0, R_last - R_current)

Its intent, in the paper's words: the weight should be low "when the policy has to be
significantly improved" and high when the policy inherited from the population network "is
already near-optimal", so that it stays close to its data. ``R_target`` stands for
"near-optimal": a return far below it lowers beta and frees the RL term to improve the policy;
a return at it raises beta. A drop of the return since the last episode (derivative term)
always raises beta, to stabilise a collapsing policy.

Eq. 13 is in absolute return units: ``Kp``, ``Kd`` and ``R_target`` must be set by hand for
each task, reward scale and budget (the paper's R_target is 5000 for HalfCheetah, the official
code's 10000). Hence the default rule, ``"derived"``, which takes the target and the scale from
the run itself.

The rules (:data:`RULES`, the registry that configuration code validates against):

``"derived"`` (default)
    Eq. 13, accumulated once per episode as written, with a target and a scale that the run
    provides, so that it works unchanged on any robot and reward scale:

    * the scale ``s`` is a running mean absolute change of the return from one episode to the
      next on the same design (an exponential moving average, coefficient ``ema_coef``, bias
      corrected, kept over the whole run): the size of an ordinary episode-to-episode move;
    * the near-optimal level is the best return of any *finished* design, and
      ``R_target = best - s``: a return within one ordinary move of the best counts as
      "reached". The current design's own returns do not raise the target while it trains:
      on the first design every improving return would be the best so far and would read as
      near-optimal. Before any design has finished no near-optimal level is known, and the
      first design starts from an untrained population network, which has to be improved:
      its returns count as far below the target.

    ::

        e = tanh((R_current - R_target) / s)        (-1 before any design has finished)
        d = tanh(max(0, R_last - R_current - s) / s)    (0 on a design's first update)
        beta <- clip(beta + Kp * e + Kd * d, beta_min, beta_max)

    A drop counts beyond one ordinary move ``s``, as a return within one move of the best
    counts as reached: neither term reacts to the returns' episode-to-episode noise (without
    that dead band, noise alone, a drop in every other episode, pushes beta up). ``tanh`` keeps
    a step within ``Kp + Kd`` whatever the returns (Eq. 13's raw difference in return units has
    no bound); the gains are dimensionless, per episode: ``Kp`` 0.1, ``Kd`` 0.1 by default, so
    a design whose returns stay far below the best of the run takes beta from ``beta_init`` =
    0.4 to 0 in four episodes, and one at the best climbs by about 0.076 per episode. Replayed on
    the returns of the committed ``tenth`` c2 runs on HalfCheetah (``benchmarks/beta_terms.py
    --rule derived``), its mean beta is 0.29, against 0.15 for ``"official"`` and 0.56 for
    ``"relative"``. :meth:`BetaController.start_design` puts beta back to ``beta_init`` for a new
    design and keeps the run's best and scale. An affine change of the rewards
    (``R -> a R + b``, ``a > 0``) gives the same beta trajectory.
``"relative"``
    (the default up to 0.2.0; the committed runs made with it name it in their saved config)
    Eq. 13's two terms in units of the design's own returns, applied to a fixed base instead of
    accumulated. ``R_target`` is the design's running reference ``m`` (an exponential moving
    average of its returns, coefficient ``ema_coef``, seeded with the first return), the scale
    ``s`` a running mean absolute deviation of the returns from ``m`` (the same average, bias
    corrected, including the current deviation), and::

        e = (R_current - m) / s,     d = max(0, R_last - R_current) / s
        beta = clip(beta_init + Kp * tanh(e) + Kd * tanh(d), beta_min, beta_max)

    (``e = d = 0`` while every return so far is equal; the first episode leaves ``beta_init``.)
    Above the design's recent level, beta rises; below it, beta falls; a drop since the last
    episode raises it. The reference lags the returns, so while a policy improves its returns
    mostly sit above it and beta rises above ``beta_init``: the rule reads "improving" where
    Eq. 13 reads "still below the target", the opposite of Eq. 13's intent (replayed on the
    ``tenth`` sweep's c2 returns its mean beta is 0.57, against 0.13 for ``"official"``)
    (``benchmarks/beta_terms.py`` splits a run's beta into the two terms). Nothing has units:
    an affine change of the rewards (``R -> a R + b``, ``a > 0``) gives the same beta
    trajectory, and no target is set by hand. Not accumulating, beta does not drift with the
    number of episodes a design gets; ``tanh`` bounds it to ``(beta_init - Kp, beta_init + Kp +
    Kd)``, inside (0, 1) with the defaults (``beta_init`` 0.4, ``Kp`` 0.25, ``Kd`` 0.3: beta in
    (0.15, 0.95)). The gains are dimensionless; the official C2 code's fixed base ``beta = 0.4 + Kp(...) + Kd(...)`` is the
    same shape in absolute units, unbounded.
``"paper"``
    Eq. 13 as written, for an explicit ``target_return``: beta accumulates ``dbeta`` once per
    episode; the derivative term is 0 on the first update (there is no last return yet); beta is
    clipped to ``[beta_min, beta_max]``. Gains ``Kp`` 3e-5, ``Kd`` 8e-5 (the paper's).
``"zhao"``
    Zhao et al. (2022), "Adaptive Behavior Cloning Regularization for Stable Offline-to-Online
    Policy Learning", as in their reference code: returns (and the target) are divided by
    ``return_scale``; the step is multiplied by the episode length ``T``; the proportional and
    derivative terms use an exponential moving average of past returns in place of ``R_last``
    (``ema <- (1 - ema_coef) * ema + ema_coef * R`` after each update, seeded with the first
    return), i.e. ``dbeta = T * (Kp * (ema - R_target) + Kd * max(0, ema - R))``; beta is clipped
    to ``[beta_min, beta_max]`` (Zhao: ``[0, beta_max]``, the default ``beta_min``). Gains as
    ``"paper"``.
``"official"``
    The official C2 code's reading of Eq. 13: its two terms added to the fixed base
    ``beta_init`` instead of accumulated, ``beta = beta_init + Kp * (R_current - R_target) +
    Kd * max(0, R_last - R_current)`` (the derivative term 0 on the first update), in absolute
    return units with an explicit ``target_return`` (the code's HalfCheetah setting:
    ``R_target`` = 10000 with the paper's gains, so beta is about 0.1-0.37 at returns of
    0-9000). The code recomputes it at every gradient step from the latest two episodes' returns,
    which is the same as once per episode; it never clips, and beta < 0 would reward moving away
    from the data, so here it is clipped to ``[beta_min, beta_max]`` as in the other rules.
    Gains as ``"paper"``.
``"fixed"``
    beta never moves (the paper's "Fixed Term" ablation); returns are still recorded.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["RULES", "BetaController"]

RULES: dict[str, str] = {
    "derived": "Eq. 13 with the run's best finished design as target and its return changes as "
    "scale (default)",
    "relative": "Eq. 13's terms in units of the design's own returns, tanh-bounded",
    "paper": "Eq. 13 as written: beta accumulates Kp (R - R_target) + Kd max(0, R_last - R)",
    "zhao": "Zhao et al. 2022: normalised returns, moving average, step x episode length",
    "official": "the official C2 code: Eq. 13's terms added to the fixed base beta_init",
    "fixed": "beta never moves (the paper's fixed BC term ablation)",
}
# Rules that compare returns with a hand-set target_return.
_TARGET_RULES = ("paper", "zhao", "official")
# Default (Kp, Kd) of each rule: dimensionless for "derived" and "relative", per return unit
# otherwise.
_DEFAULT_GAINS = {
    "derived": (0.1, 0.1),
    "relative": (0.25, 0.3),
    "paper": (3e-5, 8e-5),
    "zhao": (3e-5, 8e-5),
    "official": (3e-5, 8e-5),
}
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
# Running state, as stored by state_dict().
_STATE_KEYS = (
    "beta",
    "last_return",
    "reference",
    "spread",
    "spread_weight",
    "n_updates",
    "run_best",
    "design_best",
)


class BetaController:
    """Controller of the behaviour-cloning weight beta, updated once per episode.

    Args:
        kp: proportional gain ``Kp`` (>= 0); None: the rule's default (``"derived"`` 0.1 and
            ``"relative"`` 0.25, dimensionless; ``"paper"``/``"zhao"``/``"official"`` 3e-5 per
            return unit, the paper's).
        kd: derivative gain ``Kd`` (>= 0); None: the rule's default (0.1, 0.3; the paper's 8e-5).
        target_return: ``R_target`` in the env's return units, required by ``"paper"``,
            ``"zhao"`` and ``"official"``, unused by ``"derived"``, ``"relative"`` and
            ``"fixed"``.
        beta_init: initial beta (the fixed base of ``"relative"`` and ``"official"``), in
            ``[beta_min, beta_max]``; 0.4 as the population's alpha.
        beta_min: lower clip of beta.
        beta_max: upper clip of beta.
        rule: a key of :data:`RULES` (see the module docstring); ``"derived"`` by default.
        episode_length: ``T`` of the ``"zhao"`` rule (>= 1).
        ema_coef: weight of the newest value in the moving averages of ``"derived"``,
            ``"relative"`` and ``"zhao"``, in (0, 1].
        return_scale: divisor of returns and target in the ``"zhao"`` rule (> 0), e.g. the
            maximum return ``R_max * T`` of the task.

    Raises:
        ValueError: naming the first invalid argument and its allowed range.
    """

    def __init__(
        self,
        *,
        kp: float | None = None,
        kd: float | None = None,
        target_return: float | None = None,
        beta_init: float = 0.4,
        beta_min: float = 0.0,
        beta_max: float = 1.0,
        rule: str = "derived",
        episode_length: int = 1000,
        ema_coef: float = 0.05,
        return_scale: float = 1.0,
    ) -> None:
        if rule not in RULES:
            raise ValueError(f"rule must be one of {sorted(RULES)}, got {rule!r}")
        default_kp, default_kd = _DEFAULT_GAINS.get(rule, (0.0, 0.0))
        kp = default_kp if kp is None else kp
        kd = default_kd if kd is None else kd
        for name, gain in (("kp", kp), ("kd", kd)):
            if not gain >= 0.0:
                raise ValueError(f"{name} must be >= 0 (in [0, inf)), got {gain}")
        if not beta_min <= beta_max:
            raise ValueError(
                f"beta_min must be <= beta_max, got beta_min={beta_min} > beta_max={beta_max}"
            )
        if not beta_min <= beta_init <= beta_max:
            raise ValueError(
                f"beta_init must be in [beta_min, beta_max] = [{beta_min}, {beta_max}], "
                f"got {beta_init}"
            )
        if target_return is None and rule in _TARGET_RULES:
            raise ValueError(f"target_return (a finite number) is required by rule={rule!r}")
        if target_return is not None and not math.isfinite(target_return):
            raise ValueError(f"target_return must be a finite number, got {target_return}")
        if episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {episode_length}")
        if not 0.0 < ema_coef <= 1.0:
            raise ValueError(f"ema_coef must be in (0, 1], got {ema_coef}")
        if not return_scale > 0.0:
            raise ValueError(f"return_scale must be > 0 (in (0, inf)), got {return_scale}")
        self.kp = float(kp)
        self.kd = float(kd)
        self.target_return = None if target_return is None else float(target_return)
        self.beta_init = float(beta_init)
        self.beta_min = float(beta_min)
        self.beta_max = float(beta_max)
        self.rule = rule
        self.episode_length = int(episode_length)
        self.ema_coef = float(ema_coef)
        self.return_scale = float(return_scale)
        self.reset()

    def reset(self) -> None:
        """Back to ``beta_init`` with no return history at all (a new run)."""
        self.beta = self.beta_init
        self.last_return: float | None = None
        # Moving average of the returns ("relative", "zhao"), raw units.
        self.reference: float | None = None
        # Running mean absolute deviation ("relative": from the reference; "derived": from the
        # last return), as the sum and the weight of its bias correction.
        self.spread = 0.0
        self.spread_weight = 0.0
        self.n_updates = 0
        # "derived": the best return of the finished designs and of the current one.
        self.run_best: float | None = None
        self.design_best: float | None = None

    def start_design(self) -> None:
        """A new design starts: beta back to ``beta_init``, no last return.

        ``"derived"`` keeps what it has learnt of the run (the best return of the finished
        designs, now including the one just finished, and the scale of the returns); every other
        rule forgets its history, as :meth:`reset`.
        """
        if self.rule != "derived":
            self.reset()
            return
        if self.design_best is not None:
            self.run_best = (
                self.design_best if self.run_best is None else max(self.run_best, self.design_best)
            )
        self.design_best = None
        self.beta = self.beta_init
        self.last_return = None

    def update(self, episode_return: float) -> float:
        """Apply the rule to one finished episode's return and return the new beta.

        Args:
            episode_return: the (undiscounted) return of the episode, in the env's units.

        Raises:
            ValueError: for a non-finite return (the controller is left unchanged).
        """
        episode_return = float(episode_return)
        if not math.isfinite(episode_return):
            raise ValueError(f"episode_return must be a finite number, got {episode_return}")
        if self.rule == "derived":
            self._derived(episode_return)
        elif self.rule == "relative":
            self._relative(episode_return)
        elif self.rule in ("paper", "official"):
            derivative = (
                0.0 if self.last_return is None else max(0.0, self.last_return - episode_return)
            )
            step = self.kp * (episode_return - self.target_return) + self.kd * derivative
            # Eq. 13 accumulates the step; the official code adds it to the fixed base.
            self.beta = (self.beta if self.rule == "paper" else self.beta_init) + step
        elif self.rule == "zhao":
            ema = episode_return if self.reference is None else self.reference
            scale = self.return_scale
            step = (
                self.kp * (ema - self.target_return) / scale
                + self.kd * max(0.0, ema - episode_return) / scale
            )
            self.beta += self.episode_length * step
            self.reference = (1.0 - self.ema_coef) * ema + self.ema_coef * episode_return
        self.last_return = episode_return
        self.beta = min(max(self.beta, self.beta_min), self.beta_max)
        self.n_updates += 1
        return self.beta

    def _derived(self, episode_return: float) -> None:
        c, last = self.ema_coef, self.last_return
        if last is not None:
            self.spread = (1.0 - c) * self.spread + c * abs(episode_return - last)
            self.spread_weight = (1.0 - c) * self.spread_weight + c
        scale = self.spread / self.spread_weight if self.spread_weight > 0.0 else 0.0
        # A drop counts beyond one ordinary move, as a return within one move of the best counts
        # as reached: neither term reacts to episode-to-episode noise.
        drop = 0.0 if last is None else max(0.0, last - episode_return - scale)
        if self.run_best is None:
            error = -1.0  # no near-optimal level yet: the first design has to be improved
        else:
            error = _scaled_tanh(episode_return - (self.run_best - scale), scale)
        step = self.kp * error + self.kd * _scaled_tanh(drop, scale)
        self.beta += step
        if self.design_best is None or episode_return > self.design_best:
            self.design_best = episode_return

    def _relative(self, episode_return: float) -> None:
        if self.reference is None:  # the first return sets the reference, beta stays
            self.reference = episode_return
            return
        c = self.ema_coef
        self.spread = (1.0 - c) * self.spread + c * abs(episode_return - self.reference)
        self.spread_weight = (1.0 - c) * self.spread_weight + c
        scale = self.spread / self.spread_weight
        if scale > 0.0:
            error = (episode_return - self.reference) / scale
            drop = max(0.0, self.last_return - episode_return) / scale
            self.beta = self.beta_init + self.kp * math.tanh(error) + self.kd * math.tanh(drop)
        self.reference = (1.0 - c) * self.reference + c * episode_return

    def state_dict(self) -> dict[str, Any]:
        """Configuration and state, as plain Python values."""
        return dict(vars(self))

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the configuration is re-validated).

        Args:
            state: a dict from :meth:`state_dict`.
        """
        # Building a fresh controller re-validates the configuration before anything is replaced.
        vars(self).update(vars(BetaController(**{key: state[key] for key in _CONFIG_KEYS})))
        for key in _STATE_KEYS:
            # Older states lack the "relative" rule's fields: they keep the reset values.
            if key in state:
                setattr(self, key, state[key])

    def __repr__(self) -> str:
        return (
            f"BetaController(rule={self.rule!r}, beta={self.beta:.6g}, "
            f"last_return={self.last_return}, target_return={self.target_return}, "
            f"kp={self.kp}, kd={self.kd})"
        )


def _scaled_tanh(value: float, scale: float) -> float:
    """``tanh(value / scale)``; its limit, the sign of ``value``, for a zero scale (all returns
    so far equal)."""
    if scale > 0.0:
        return math.tanh(value / scale)
    return float((value > 0) - (value < 0))
