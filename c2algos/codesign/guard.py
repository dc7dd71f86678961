"""Design-side pessimism: guards of the Q-surrogate's design search (issue 47).

The population's TD3+BC critic is conservative in the *action* it rates, not in the *design* it
is asked about: along a direction its data never varies (on the Ant, overall size) it
extrapolates almost linearly, and GP-UCB, which rewards uncertainty, walks to the box's corner.
A guard changes what a surrogate-based search (``bo``: GP-UCB and the other Optuna samplers;
``pso``) sees, so that a design the data does not support cannot win; searches that read no
surrogate (``random``, ``sequence``) are never guarded. The config's ``design_guard`` names one
of :data:`DESIGN_GUARDS`:

======================  ======================================  ===============================
guard                   what the search sees                     guards against
======================  ======================================  ===============================
none                    the surrogate, Q1 (paper Eq. 10)         nothing (the paper's search)
twin-lcb                mean - k * spread of the critic heads    designs on which the twin
                        (``guard_lcb_k``; k = 1: the min)        critics disagree
trust-region            the surrogate inside a box around the    designs far from the best one
                        best design trained on (TuRBO)           trained on
twin-lcb+trust-region   both                                     both
======================  ======================================  ===============================

**twin-lcb** (:func:`lcb_objective`): the score of a design is ``mean_j F_j - k * std_j F_j``
over the critic heads ``j`` (TD3's and SAC's twin critics, :meth:`QSurrogate.heads
<c2algos.codesign.surrogate.QSurrogate.heads>`; with two heads ``std`` is half their gap, so
k = 1 is their minimum, TD3's clipped double-Q of Fujimoto et al. 2018). A lower confidence bound
over an ensemble of value estimates is the pessimism of offline RL's ensemble methods (An et al.
2021, "Uncertainty-Based Offline Reinforcement Learning with Diversified Q-Ensemble") and of
offline model-based optimisation, where a design the data does not cover must score low
(Trabucco et al. 2021, "Conservative Objective Models for Effective Offline Model-Based
Optimization"). The twins are the ensemble we have for free: a bootstrap ensemble of population
critics would multiply the population's updates (the run's second largest cost) by its size, for
a spread that, trained on the same designs, need not grow faster off the data; it is not built
here. Measured on a short Ant run (``benchmarks/surrogate_diagonal.py``), the twins do agree off
the data: they differ by 0.1-0.2 where Q1 rises by 11 along the box's diagonal, so this guard
alone leaves GP-UCB at the corner there; the pilot (``benchmarks/experiments/guard.toml``) says
whether it helps in whole runs.

**trust-region** (:class:`TrustRegion`): TuRBO's trust region (Eriksson et al. 2019, "Scalable
Global Optimization via Local Bayesian Optimization", Algorithm 1): the search runs in a box of
side ``length`` (a share of the design box, in its unit cube) centred on the incumbent, the
best-evaluated design so far, clipped to the design box. After each guarded design is evaluated
the box doubles after ``trust_region_successes`` consecutive successes (a new best evaluation
return) and halves after ``trust_region_failures`` consecutive failures, within
[:data:`MIN_LENGTH`, :data:`MAX_LENGTH`] (TuRBO restarts below its minimum; with a dozen later
designs there is no restart here, the box stays at its minimum). So the search moves out from
the data only as fast as the data supports it. Its state is part of the loop's ``state_dict``
(``progress.trust_region``): a resumed run repeats the uninterrupted one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from c2algos.codesign.registry import register

__all__ = [
    "DESIGN_GUARDS",
    "MAX_LENGTH",
    "MIN_LENGTH",
    "GuardSpec",
    "TrustRegion",
    "describe_guards",
    "lcb_objective",
    "register_guard",
]

BatchObjective = Callable[[np.ndarray], np.ndarray]

#: TuRBO's limits of the trust region's side, in the unit cube (Eriksson et al. 2019: 0.5**7
#: and 1.6). 2.0 lets a box centred anywhere cover the whole design box.
MIN_LENGTH = 0.5**7
MAX_LENGTH = 2.0


@dataclass(frozen=True)
class GuardSpec:
    """A design guard of :data:`DESIGN_GUARDS`.

    Args:
        name: its key (the config's ``design_guard``).
        description: one line for help texts.
        lcb: whether the search scores designs by the twin-critic lower bound.
        trust_region: whether the search runs in the trust region's box.
    """

    name: str
    description: str
    lcb: bool = False
    trust_region: bool = False


DESIGN_GUARDS: dict[str, GuardSpec] = {}


def register_guard(spec: GuardSpec, *, overwrite: bool = False) -> GuardSpec:
    """Add ``spec`` to :data:`DESIGN_GUARDS` (a config may then name it)."""
    return register(DESIGN_GUARDS, spec, "design guard", overwrite)


for _guard in (
    GuardSpec("none", "the surrogate as it is (paper Eq. 10)"),
    GuardSpec(
        "twin-lcb",
        "mean - guard_lcb_k * spread of the critic heads (k = 1: the min of the twins)",
        lcb=True,
    ),
    GuardSpec(
        "trust-region",
        "search a TuRBO box around the best design trained on, grown on success, shrunk on failure",
        trust_region=True,
    ),
    GuardSpec("twin-lcb+trust-region", "both", lcb=True, trust_region=True),
):
    register_guard(_guard)


def describe_guards() -> str:
    """One ``name  description`` line per registered guard, for help text."""
    width = max(len(name) for name in DESIGN_GUARDS)
    return "\n".join(f"{n:<{width}}  {s.description}" for n, s in DESIGN_GUARDS.items())


def get_guard(name: str) -> GuardSpec:
    """The registered guard ``name``; ``ValueError`` naming the allowed ones otherwise."""
    if name not in DESIGN_GUARDS:
        raise ValueError(f"design_guard = {name!r} must be one of {list(DESIGN_GUARDS)}")
    return DESIGN_GUARDS[name]


def lcb_objective(surrogate: Any, k: float) -> BatchObjective:
    """The lower confidence bound ``mean - k * std`` over the heads of ``surrogate``.

    Guards against designs the data does not support, where the critic heads disagree (An et
    al. 2021; Fujimoto et al. 2018 for k = 1 on twins, their minimum).

    Args:
        surrogate: anything with ``heads(designs[K, d]) -> scores[K, H]`` (a
            :class:`~c2algos.codesign.surrogate.QSurrogate`).
        k: the bound's width in standard deviations of the heads (population std, ddof 0).
    """

    def objective(designs: np.ndarray) -> np.ndarray:
        heads = np.asarray(surrogate.heads(designs), dtype=np.float64)
        return heads.mean(axis=1) - k * heads.std(axis=1)

    return objective


@dataclass
class TrustRegion:
    """TuRBO's trust region (Eriksson et al. 2019) over a design box, in its unit cube.

    Guards against a search that leaves the data: designs are proposed inside a box of side
    ``length`` around the incumbent, grown after ``success_tolerance`` consecutive successes,
    shrunk after ``failure_tolerance`` consecutive failures (see the module docstring).

    Args:
        length: the box's side, a share of the design box's (each coordinate).
        success_tolerance: consecutive successes that double ``length``.
        failure_tolerance: consecutive failures that halve it.
        successes: the current run of successes.
        failures: the current run of failures.
        pending: whether a design proposed in the box awaits its evaluation (:meth:`update`).
    """

    length: float
    success_tolerance: int
    failure_tolerance: int
    successes: int = 0
    failures: int = 0
    pending: bool = False

    @classmethod
    def from_config(cls, config: Any) -> TrustRegion:
        """A fresh region of the config's ``trust_region_*`` settings."""
        return cls(
            length=float(config.trust_region_length),
            success_tolerance=int(config.trust_region_successes),
            failure_tolerance=int(config.trust_region_failures),
        )

    def box(
        self, center: np.ndarray | None, low: np.ndarray, high: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The box of side ``length`` around ``center`` (None: the design box's centre),
        clipped to ``[low, high]``, in design units."""
        low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        span = high - low
        unit = 0.5 if center is None else (np.asarray(center, np.float64) - low) / span
        unit = np.clip(unit, 0.0, 1.0) * np.ones_like(span)
        half = self.length / 2.0
        lo, hi = np.clip(unit - half, 0.0, 1.0), np.clip(unit + half, 0.0, 1.0)
        return low + lo * span, low + hi * span

    def update(self, improved: bool) -> None:
        """Count the evaluated design's outcome and grow or shrink the box (TuRBO's rule)."""
        self.pending = False
        if improved:
            self.successes, self.failures = self.successes + 1, 0
        else:
            self.successes, self.failures = 0, self.failures + 1
        if self.successes >= self.success_tolerance:
            self.length, self.successes = min(2.0 * self.length, MAX_LENGTH), 0
        elif self.failures >= self.failure_tolerance:
            self.length, self.failures = max(0.5 * self.length, MIN_LENGTH), 0

    def state_dict(self) -> dict[str, Any]:
        """Plain values (``torch.load(weights_only=True)`` reads them)."""
        return dataclasses.asdict(self)


def guarded_search(
    guard: str, objective: BatchObjective, low: np.ndarray, high: np.ndarray, **context: Any
) -> tuple[BatchObjective, np.ndarray, np.ndarray]:
    """What a surrogate-based search sees under ``guard``: ``(objective, low, high)``.

    Args:
        guard: a key of :data:`DESIGN_GUARDS`.
        objective: the surrogate (with ``heads`` for an LCB guard).
        low: the design box's lower bounds.
        high: its upper bounds.
        context: ``k`` (the LCB's width), ``region`` (a :class:`TrustRegion`), ``incumbent``
            (the best-evaluated design, or None) where the guard needs them.
    """
    spec = get_guard(guard)
    if spec.lcb:
        objective = lcb_objective(objective, context["k"])
    if spec.trust_region:
        low, high = context["region"].box(context.get("incumbent"), low, high)
    return objective, low, high
