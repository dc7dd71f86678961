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

Each rule is one class, a subclass of :class:`BetaRule` registered by name with
:func:`register_rule`; its docstring gives the equation it implements:

=============  =================  ==========================================================
name           class              what it implements
=============  =================  ==========================================================
``derived``    :class:`Derived`   Eq. 13 with the run's best finished design as the target and
                                  its return changes as the scale (default)
``relative``   :class:`Relative`  Eq. 13's terms in units of the design's own returns, added to
                                  a fixed base (the default up to 0.2.0)
``paper``      :class:`Paper`     Eq. 13 as written, for a hand-set ``target_return``
``zhao``       :class:`Zhao`      Zhao et al. (2022)'s adaptive BC rule
``official``   :class:`Official`  the official C2 code's reading of Eq. 13
``fixed``      :class:`Fixed`     beta never moves (the paper's "Fixed Term" ablation)
=============  =================  ==========================================================

:data:`RULES` (name -> one-line summary) is what configuration code validates against
(``RunConfig.beta_rule``), :data:`RULE_CLASSES` (name -> class) what :class:`BetaController`
builds; :func:`register_rule` fills both, so a new rule is one class (with a docstring that
gives its equation)::

    @register_rule
    class Halving(BetaRule):
        name = "halving"
        summary = "beta halves after every episode"

        def update(self, episode_return):
            return self.controller.beta / 2

after which ``BetaController(rule="halving")``, ``RunConfig(beta_rule="halving")`` and
``benchmarks/beta_terms.py --rule halving`` use it.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

__all__ = [
    "RULES",
    "RULE_CLASSES",
    "BetaController",
    "BetaRule",
    "Derived",
    "Fixed",
    "Official",
    "Paper",
    "Relative",
    "Zhao",
    "register_rule",
]

RULES: dict[str, str] = {}
"""Name -> one-line summary of every registered rule (filled by :func:`register_rule`)."""
RULE_CLASSES: dict[str, type[BetaRule]] = {}
"""Name -> class of every registered rule (filled by :func:`register_rule`)."""

# Constructor arguments of BetaController, as stored by state_dict().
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
# Running state that every rule shares, as stored by state_dict(); a rule adds its state_keys.
_STATE_KEYS = ("beta", "last_return", "n_updates")


class BetaRule:
    """One rule of the BC weight: what a finished episode's return does to beta.

    A subclass sets the class attributes below and implements :meth:`update`; registered with
    :func:`register_rule`, it is a ``rule`` of :class:`BetaController`. The controller owns the
    settings (``kp``, ``kd``, ``target_return``, ``beta_init``, ``ema_coef``, ...) and the state
    that every rule shares (``beta``, ``last_return``, ``n_updates``); a rule reads them from
    :attr:`controller` and keeps its own running state as attributes, set in ``__init__`` and
    named in :attr:`state_keys` (so that ``state_dict()``, pickle and checkpoints carry them;
    they read as attributes of the controller too, e.g. ``controller.run_best``).

    Attributes:
        name: the rule's name (``BetaController(rule=name)``, ``RunConfig.beta_rule``).
        summary: one line, the value of :data:`RULES`.
        default_gains: ``(Kp, Kd)`` when the controller is given none.
        needs_target: whether the rule compares returns with a hand-set ``target_return``.
        additive: whether beta is ``beta_init + P + D`` (Eq. 13's two terms added to a fixed
            base), so that a run's beta splits exactly into the two terms
            (``benchmarks/beta_terms.py``).
        remembers_the_run: whether a new design keeps what the rule learnt (then
            :meth:`start_design` is called; otherwise the controller resets, rule included).
        state_keys: the names of the rule's own running state.
        controller: the :class:`BetaController` that applies the rule.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    default_gains: ClassVar[tuple[float, float]] = (0.0, 0.0)
    needs_target: ClassVar[bool] = False
    additive: ClassVar[bool] = False
    remembers_the_run: ClassVar[bool] = False
    state_keys: ClassVar[tuple[str, ...]] = ()

    def __init__(self, controller: BetaController) -> None:
        self.controller = controller

    def update(self, episode_return: float) -> float:
        """The new beta after a finished episode's (finite) return.

        Called before the controller records the return (``controller.last_return`` is still
        the previous episode's, None on a design's first episode); the controller clips the
        result to ``[beta_min, beta_max]``.
        """
        raise NotImplementedError

    def start_design(self) -> None:
        """A new design starts (only for rules that remember the run)."""


def register_rule(rule: type[BetaRule], *, overwrite: bool = False) -> type[BetaRule]:
    """Add a :class:`BetaRule` subclass to :data:`RULE_CLASSES` and :data:`RULES` (a decorator).

    Raises:
        ValueError: when the rule has no name, or the name is taken and ``overwrite`` is false.
    """
    if not rule.name:
        raise ValueError(f"{rule.__name__}.name must be a non-empty string")
    if rule.name in RULE_CLASSES and not overwrite:
        raise ValueError(f"beta rule {rule.name!r} is already registered")
    RULE_CLASSES[rule.name] = rule
    RULES[rule.name] = rule.summary
    return rule


def _eq13_step(controller: BetaController, episode_return: float) -> float:
    """Eq. 13's step in return units: ``Kp (R - R_target) + Kd max(0, R_last - R)``, the
    derivative term 0 on a design's first update (there is no last return yet)."""
    c = controller
    derivative = 0.0 if c.last_return is None else max(0.0, c.last_return - episode_return)
    return c.kp * (episode_return - c.target_return) + c.kd * derivative


@register_rule
class Derived(BetaRule):
    """``"derived"`` (default): Eq. 13, accumulated once per episode as written, with a target
    and a scale that the run provides, so that it works unchanged on any robot and reward scale.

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

    State: ``spread`` and ``spread_weight`` (the scale's moving average and the weight of its
    bias correction), ``run_best`` (the best return of the finished designs) and
    ``design_best`` (of the current one).
    """

    name = "derived"
    summary = (
        "Eq. 13 with the run's best finished design as target and its return changes as "
        "scale (default)"
    )
    default_gains = (0.1, 0.1)
    remembers_the_run = True
    state_keys = ("spread", "spread_weight", "run_best", "design_best")

    def __init__(self, controller: BetaController) -> None:
        super().__init__(controller)
        self.spread = 0.0
        self.spread_weight = 0.0
        self.run_best: float | None = None
        self.design_best: float | None = None

    def update(self, episode_return: float) -> float:
        c = self.controller
        coef, last = c.ema_coef, c.last_return
        if last is not None:
            self.spread = (1.0 - coef) * self.spread + coef * abs(episode_return - last)
            self.spread_weight = (1.0 - coef) * self.spread_weight + coef
        scale = self.spread / self.spread_weight if self.spread_weight > 0.0 else 0.0
        # A drop counts beyond one ordinary move, as a return within one move of the best counts
        # as reached: neither term reacts to episode-to-episode noise.
        drop = 0.0 if last is None else max(0.0, last - episode_return - scale)
        if self.run_best is None:
            error = -1.0  # no near-optimal level yet: the first design has to be improved
        else:
            error = _scaled_tanh(episode_return - (self.run_best - scale), scale)
        step = c.kp * error + c.kd * _scaled_tanh(drop, scale)
        if self.design_best is None or episode_return > self.design_best:
            self.design_best = episode_return
        return c.beta + step

    def start_design(self) -> None:
        """The finished design's best return joins the run's; the scale is kept."""
        if self.design_best is not None:
            self.run_best = (
                self.design_best if self.run_best is None else max(self.run_best, self.design_best)
            )
        self.design_best = None


@register_rule
class Relative(BetaRule):
    """``"relative"`` (the default up to 0.2.0; the committed runs made with it name it in their
    saved config): Eq. 13's two terms in units of the design's own returns, applied to a fixed
    base instead of accumulated.

    ``R_target`` is the design's running reference ``m`` (an exponential moving average of its
    returns, coefficient ``ema_coef``, seeded with the first return), the scale ``s`` a running
    mean absolute deviation of the returns from ``m`` (the same average, bias corrected,
    including the current deviation), and::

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
    (0.15, 0.95)). The gains are dimensionless; the official C2 code's fixed base
    ``beta = 0.4 + Kp(...) + Kd(...)`` is the same shape in absolute units, unbounded.

    State: ``reference`` (``m``, in return units), ``spread`` and ``spread_weight`` (the
    scale's moving average and the weight of its bias correction).
    """

    name = "relative"
    summary = "Eq. 13's terms in units of the design's own returns, tanh-bounded"
    default_gains = (0.25, 0.3)
    additive = True
    state_keys = ("reference", "spread", "spread_weight")

    def __init__(self, controller: BetaController) -> None:
        super().__init__(controller)
        self.reference: float | None = None
        self.spread = 0.0
        self.spread_weight = 0.0

    def update(self, episode_return: float) -> float:
        c = self.controller
        if self.reference is None:  # the first return sets the reference, beta stays
            self.reference = episode_return
            return c.beta
        coef, beta = c.ema_coef, c.beta
        self.spread = (1.0 - coef) * self.spread + coef * abs(episode_return - self.reference)
        self.spread_weight = (1.0 - coef) * self.spread_weight + coef
        scale = self.spread / self.spread_weight
        if scale > 0.0:
            error = (episode_return - self.reference) / scale
            drop = max(0.0, c.last_return - episode_return) / scale
            beta = c.beta_init + c.kp * math.tanh(error) + c.kd * math.tanh(drop)
        self.reference = (1.0 - coef) * self.reference + coef * episode_return
        return beta


@register_rule
class Paper(BetaRule):
    """``"paper"``: Eq. 13 as written, for an explicit ``target_return``::

        beta <- clip(beta + Kp * (R_current - R_target) + Kd * max(0, R_last - R_current),
                     beta_min, beta_max)

    beta accumulates the step once per episode; the derivative term is 0 on the first update
    (there is no last return yet). Gains ``Kp`` 3e-5, ``Kd`` 8e-5 (the paper's).
    """

    name = "paper"
    summary = "Eq. 13 as written: beta accumulates Kp (R - R_target) + Kd max(0, R_last - R)"
    default_gains = (3e-5, 8e-5)
    needs_target = True

    def update(self, episode_return: float) -> float:
        return self.controller.beta + _eq13_step(self.controller, episode_return)


@register_rule
class Zhao(BetaRule):
    """``"zhao"``: Zhao et al. (2022), "Adaptive Behavior Cloning Regularization for Stable
    Offline-to-Online Policy Learning", as in their reference code (Eq. 13's shape on
    normalised returns).

    Returns (and the target) are divided by ``return_scale``; the step is multiplied by the
    episode length ``T``; the proportional and derivative terms use an exponential moving
    average of past returns in place of ``R_last`` (``ema <- (1 - ema_coef) * ema + ema_coef *
    R`` after each update, seeded with the first return)::

        beta <- clip(beta + T * (Kp * (ema - R_target) + Kd * max(0, ema - R)), beta_min,
                     beta_max)

    (Zhao clips to ``[0, beta_max]``, the default ``beta_min``.) Gains as :class:`Paper`.

    State: ``reference`` (the moving average ``ema``, in return units).
    """

    name = "zhao"
    summary = "Zhao et al. 2022: normalised returns, moving average, step x episode length"
    default_gains = (3e-5, 8e-5)
    needs_target = True
    state_keys = ("reference",)

    def __init__(self, controller: BetaController) -> None:
        super().__init__(controller)
        self.reference: float | None = None

    def update(self, episode_return: float) -> float:
        c = self.controller
        ema = episode_return if self.reference is None else self.reference
        scale = c.return_scale
        step = (
            c.kp * (ema - c.target_return) / scale + c.kd * max(0.0, ema - episode_return) / scale
        )
        self.reference = (1.0 - c.ema_coef) * ema + c.ema_coef * episode_return
        return c.beta + c.episode_length * step


@register_rule
class Official(BetaRule):
    """``"official"``: the official C2 code's reading of Eq. 13, its two terms added to the
    fixed base ``beta_init`` instead of accumulated::

        beta = clip(beta_init + Kp * (R_current - R_target) + Kd * max(0, R_last - R_current),
                    beta_min, beta_max)

    (the derivative term 0 on the first update), in absolute return units with an explicit
    ``target_return`` (the code's HalfCheetah setting: ``R_target`` = 10000 with the paper's
    gains, so beta is about 0.1-0.37 at returns of 0-9000). The code recomputes it at every
    gradient step from the latest two episodes' returns, which is the same as once per
    episode; it never clips, and beta < 0 would reward moving away from the data, so here it is
    clipped to ``[beta_min, beta_max]`` as in the other rules. Gains as :class:`Paper`.
    """

    name = "official"
    summary = "the official C2 code: Eq. 13's terms added to the fixed base beta_init"
    default_gains = (3e-5, 8e-5)
    needs_target = True
    additive = True

    def update(self, episode_return: float) -> float:
        return self.controller.beta_init + _eq13_step(self.controller, episode_return)


@register_rule
class Fixed(BetaRule):
    """``"fixed"``: beta never moves, ``beta = beta_init`` (the paper's "Fixed Term" ablation
    of Eq. 12's weight); returns are still recorded."""

    name = "fixed"
    summary = "beta never moves (the paper's fixed BC term ablation)"

    def update(self, episode_return: float) -> float:
        return self.controller.beta


class BetaController:
    """Controller of the behaviour-cloning weight beta, updated once per episode.

    It validates the settings, holds beta and applies its rule (a :class:`BetaRule` looked up
    by name in :data:`RULE_CLASSES`) to each finished episode's return. The rule's own running
    state reads as attributes of the controller (``controller.run_best`` of ``"derived"``,
    ``controller.reference`` of ``"relative"`` and ``"zhao"``).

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
        # Everything is checked before anything is assigned (load_state_dict relies on it).
        if rule not in RULE_CLASSES:
            raise ValueError(f"rule must be one of {sorted(RULES)}, got {rule!r}")
        rule_class = RULE_CLASSES[rule]
        default_kp, default_kd = rule_class.default_gains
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
        if target_return is None and rule_class.needs_target:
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
        self._rule_class = rule_class
        self.reset()

    def reset(self) -> None:
        """Back to ``beta_init`` with no return history at all (a new run)."""
        self.beta = self.beta_init
        self.last_return: float | None = None
        self.n_updates = 0
        self._rule = self._rule_class(self)

    def start_design(self) -> None:
        """A new design starts: beta back to ``beta_init``, no last return.

        A rule that remembers the run (``"derived"``: the best return of the finished designs,
        now including the one just finished, and the scale of the returns) keeps it; every
        other rule forgets its history, as :meth:`reset`.
        """
        if not self._rule.remembers_the_run:
            self.reset()
            return
        self._rule.start_design()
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
        beta = self._rule.update(episode_return)
        self.last_return = episode_return
        self.beta = min(max(beta, self.beta_min), self.beta_max)
        self.n_updates += 1
        return self.beta

    def state_dict(self) -> dict[str, Any]:
        """Configuration and state (the rule's included), as plain Python values."""
        state = {key: getattr(self, key) for key in _CONFIG_KEYS + _STATE_KEYS}
        state.update({key: getattr(self._rule, key) for key in self._rule.state_keys})
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the configuration is re-validated).

        Args:
            state: a dict from :meth:`state_dict` (or a pickle of an older version, which keeps
                every rule's state: the keys of other rules are ignored).
        """
        # __init__ validates the whole configuration before it replaces anything.
        self.__init__(**{key: state[key] for key in _CONFIG_KEYS})
        for key in _STATE_KEYS:
            if key in state:
                setattr(self, key, state[key])
        for key in self._rule.state_keys:
            # Older states lack the "relative" rule's fields: they keep the reset values.
            if key in state:
                setattr(self._rule, key, state[key])

    def __getattr__(self, name: str) -> Any:
        # Called only when the ordinary lookup fails: the rule's running state.
        rule = self.__dict__.get("_rule")
        if rule is not None and name in rule.state_keys:
            return getattr(rule, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __getstate__(self) -> dict[str, Any]:
        return self.state_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state)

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
